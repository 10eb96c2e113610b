/* dtsim CLI: shared helpers. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "commands.h"

int dt_cli_report(const dtError *err) {
  char buf[2048], out[4 * sizeof buf];
  dt_error_format(err, buf, sizeof buf);
  /* A model's text can hold control characters (YAML escapes such as
   * "\e[2J"): a message never sends them to the terminal raw. */
  size_t o = 0;
  for (const unsigned char *p = (const unsigned char *)buf; *p && o + 5 < sizeof out; p++)
    o += (*p < 0x20 && *p != '\n' && *p != '\t') || *p == 0x7f
             ? (size_t)snprintf(out + o, sizeof out - o, "\\x%02x", *p)
             : (size_t)snprintf(out + o, sizeof out - o, "%c", *p);
  fprintf(stderr, "%s\n", out);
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

static int data_path_add(dtCliDataPath *p, const char *cmd, const char *dir) {
  if (p->n == DT_CLI_MAX_DATA) {
    fprintf(stderr, "dtsim %s: at most %d data paths (--data-path and DTSIM_DATA_PATH)\n", cmd, DT_CLI_MAX_DATA);
    return 2;
  }
  p->dir[p->n++] = dir;
  return 0;
}

int dt_cli_data_path_opt(dtCliDataPath *p, const char *cmd, int argc, char **argv, int *i, int *status) {
  const char *a = argv[*i];
  if (strncmp(a, "--data-path=", 12) == 0) {
    *status = a[12] ? data_path_add(p, cmd, a + 12) : 2;
  } else if (strcmp(a, "--data-path") == 0) {
    *status = *i + 1 < argc && argv[*i + 1][0] ? data_path_add(p, cmd, argv[++*i]) : 2;
  } else {
    return 0;
  }
  if (*status == 2 && p->n < DT_CLI_MAX_DATA)
    fprintf(stderr, "dtsim %s: --data-path needs a directory name\n", cmd);
  return 1;
}

int dt_cli_data_path_env(dtCliDataPath *p, const char *cmd) {
  const char *env = getenv("DTSIM_DATA_PATH");
  if (p->env_done || !env) return 0;
  p->env_done = 1;
  if (strlen(env) >= sizeof p->env) {
    fprintf(stderr, "dtsim %s: DTSIM_DATA_PATH is longer than %zu bytes\n", cmd, sizeof p->env - 1);
    return 2;
  }
  strcpy(p->env, env);
  for (char *s = p->env, *colon; s; s = colon ? colon + 1 : NULL) {
    colon = strchr(s, ':');
    if (colon) *colon = '\0';
    if (*s && data_path_add(p, cmd, s)) return 2;
  }
  return 0;
}
