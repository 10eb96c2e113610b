/* dtsim CLI: shared helpers. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../models/dt_model_api.h"
#include "commands.h"

int dt_cli_report(const dtError *err) {
  char buf[2048];
  fprintf(stderr, "%s\n", dt_error_format(err, buf, sizeof buf));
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
