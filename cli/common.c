/* dtsim CLI: shared helpers. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "commands.h"

int dt_cli_report(const dtError *err) {
  char buf[2048];
  fprintf(stderr, "%s\n", dt_error_format(err, buf, sizeof buf));
  return err->code ? err->code : 1;
}

int dt_cli_double(const char *cmd, const char *opt, const char *s, double *out) {
  char *end = NULL;
  if (!s) {
    fprintf(stderr, "dtsim %s: option %s needs a value\n", cmd, opt);
    return 2;
  }
  *out = strtod(s, &end);
  if (!*s || *end || !isfinite(*out)) {
    fprintf(stderr, "dtsim %s: option %s expects a number, got '%s'\n", cmd, opt, s);
    return 2;
  }
  return 0;
}

int dt_cli_missing_value(const char *cmd, const char *usage, const char *const *valued, int argc, char **argv,
                         int i) {
  if (i + 1 < argc) return 0;
  for (int k = 0; valued[k]; k++)
    if (strcmp(argv[i], valued[k]) == 0) {
      fprintf(stderr, "dtsim %s: %s needs a value\n%s", cmd, argv[i], usage);
      return 1;
    }
  return 0;
}

int dt_cli_write_text(const char *path, const char *text) {
  return dt_out_write_text(NULL, path, text) ? -1 : 0;
}
