/* dtsim CLI: shared helpers. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../models/dt_model_api.h"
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

int dt_cli_no_inertia(const char *cmd, const char *opt, const dtModel *m, const char *name) {
  const char **names = calloc((size_t)m->ninertia + 1, sizeof *names);
  for (int i = 0; names && i < m->ninertia; i++) names[i] = m->inertia[i].name;
  const char *dym = names ? dt_did_you_mean(name, names) : NULL;
  fprintf(stderr, "dtsim %s: %s: no inertia '%s' in %s", cmd, opt, name, m->file ? m->file : "the model");
  if (dym)
    fprintf(stderr, " (did you mean '%s'?)", dym);
  else if (dt_model_elem(m, name) >= 0)
    fprintf(stderr, " ('%s' is an element; %s names an inertia)", name, opt);
  fprintf(stderr, "; inertias:");
  for (int i = 0; i < m->ninertia; i++) fprintf(stderr, "%s %s", i ? "," : "", m->inertia[i].name);
  fputc('\n', stderr);
  free(names);
  return 2;
}

static int data_path_add(dtCliDataPath *p, const char *cmd, const char *dir) {
  if (p->n == DT_CLI_MAX_DATA) {
    fprintf(stderr, "dtsim %s: at most %d data paths (--data-path and DTSIM_DATA_PATH)\n", cmd, DT_CLI_MAX_DATA);
    return 2;
  }
  p->dir[p->n++] = dir;
  return 0;
}

int dt_cli_data_paths(dtCliDataPath *p, const char *cmd, const char *const *items, int nitems) {
  p->n = 0;
  for (int i = 0; i < nitems; i++)
    if (data_path_add(p, cmd, items[i])) return 2;
  const char *env = getenv("DTSIM_DATA_PATH");
  if (!env) return 0;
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
