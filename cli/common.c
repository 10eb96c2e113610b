/* dtsim CLI: shared helpers. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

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
