/* dtsim diagnose: locate and explain the mismatch between a model and a
 * recording (analysis/dt_diagnose.h): noise test, localisation, hypotheses
 * fitted and ranked by BIC gain with held-out validation, verdict, JSON,
 * augmented model and report plots. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../analysis/dt_diagnose.h"
#include "../models/dt_loader.h"
#include "commands.h"

static const char diag_usage[] =
    "usage: dtsim diagnose MODEL.yaml --data REC.csv [--validate REC2.csv] [--json OUT.json]\n"
    "                      [--report DIR] [-o AUGMENTED.yaml] [--free PATH[,PATH...]]\n"
    "                      [--set PATH=VALUE]... [--threads N] [--budget SECONDS] [--max-fits N]\n"
    "                      [--quiet | --verbose]\n";

int dt_cmd_diagnose(int argc, char **argv) {
  dtDiagOptions o = {.nthreads = 2, .out = stdout, .log = stderr};
  const char **sets = calloc((size_t)argc + 1, sizeof *sets);
  const char **freep = calloc((size_t)argc + 1, sizeof *freep);
  char *freebuf[64] = {0};
  int nsets = 0, nfree = 0, nbuf = 0, status = 0;
  const char *model = NULL;
  dtDoc *doc = NULL;
  dtError err;
  dt_error_clear(&err);
  if (!sets || !freep) {
    free(sets);
    free(freep);
    return 5;
  }
  static const char *const valued[] = {"--data",    "--validate", "--json",     "--report",
                                       "-o",        "--output",   "--free",     "--set",
                                       "--threads", "--budget",   "--max-fits", NULL};
  dtCliDataPath dpath = {.n = 0};
  for (int i = 1; i < argc; i++) {
    int dps;
    if (dt_cli_data_path_opt(&dpath, "diagnose", argc, argv, &i, &dps)) {
      if ((status = dps)) goto done;
      continue;
    }
    const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
    if (dt_cli_missing_value("diagnose", diag_usage, valued, argc, argv, i)) {
      status = 2;
      goto done;
    }
    if (strcmp(a, "--data") == 0)
      o.data_path = argv[++i];
    else if (strcmp(a, "--validate") == 0)
      o.validate_path = argv[++i];
    else if (strcmp(a, "--json") == 0)
      o.json_path = argv[++i];
    else if (strcmp(a, "--report") == 0)
      o.report_dir = argv[++i];
    else if (strcmp(a, "-o") == 0 || strcmp(a, "--output") == 0)
      o.augmented_path = argv[++i];
    else if (strcmp(a, "--set") == 0)
      sets[nsets++] = argv[++i];
    else if (strcmp(a, "--free") == 0) {
      char *b = strdup(argv[++i]);
      if (!b || nbuf >= 64) {
        free(b);
        status = 5;
        goto done;
      }
      freebuf[nbuf++] = b;
      for (char *t = strtok(b, ","); t; t = strtok(NULL, ","))
        if (*t) freep[nfree++] = t;
    } else if (strcmp(a, "--threads") == 0 || strcmp(a, "--budget") == 0 || strcmp(a, "--max-fits") == 0) {
      double x;
      if ((status = dt_cli_double("diagnose", a, v, &x))) goto done;
      i++;
      if (!(x > 0)) {
        fprintf(stderr, "dtsim diagnose: %s must be > 0\n", a);
        status = 2;
        goto done;
      }
      if (a[2] == 't')
        o.nthreads = (int)fmin(x, 64);
      else if (a[2] == 'b')
        o.budget_s = x;
      else
        o.max_fits = (int)fmin(x, 1000);
    } else if (strcmp(a, "--quiet") == 0) {
      o.log = NULL;
    } else if (strcmp(a, "--verbose") == 0) {
      o.verbose = 1;
    } else if (a[0] == '-' && a[1]) {
      fprintf(stderr, "dtsim diagnose: unknown option '%s'\n%s", a, diag_usage);
      status = 2;
      goto done;
    } else if (!model) {
      model = a;
    } else {
      fprintf(stderr, "dtsim diagnose: unexpected argument '%s' (one model file)\n%s", a, diag_usage);
      status = 2;
      goto done;
    }
  }
  if (!model || !o.data_path) {
    fprintf(stderr, "dtsim diagnose: %s\n%s", !model ? "missing MODEL.yaml" : "missing --data REC.csv",
            diag_usage);
    status = 2;
    goto done;
  }
  o.model_path = model;
  o.free_paths = freep;
  o.nfree = nfree;
  if ((status = dt_cli_data_path_env(&dpath, "diagnose"))) goto done;
  doc = dt_doc_load_paths(model, dpath.dir, dpath.n, &err);
  if (!doc || dt_doc_apply_sets(doc, sets, nsets, &err)) {
    status = dt_cli_report(&err);
    goto done;
  }
  int rc = dt_diagnose(doc, &o, &err);
  if (rc) status = dt_cli_report(&err);
done:
  dt_doc_free(doc);
  for (int k = 0; k < nbuf; k++) free(freebuf[k]);
  free(sets);
  free(freep);
  return status;
}
