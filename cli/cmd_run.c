/* dtsim run: simulate a model file and write the sensor table. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "../models/dt_loader.h"
#include "../solver/dt_sim.h"
#include "commands.h"

static int write_csv(FILE *f, const dtModel *m, const dtResult *r, const char *banner) {
  if (banner) fprintf(f, "# %s\n", banner);
  fputs("time", f);
  for (int s = 0; s < m->nsensor; s++) fprintf(f, ",%s", m->sensor[s].name);
  fputc('\n', f);
  for (long i = 0; i < r->nrow; i++) {
    const double *row = r->v + (size_t)i * (size_t)r->ncol;
    fprintf(f, "%.10g", row[0]);
    for (int c = 1; c < r->ncol; c++) fprintf(f, ",%.12g", row[c]);
    fputc('\n', f);
  }
  return ferror(f) ? -1 : 0;
}

/* Write to a temporary file next to path, then rename: no partial file. */
static int write_file(const char *path, const dtModel *m, const dtResult *r, const char *banner) {
  size_t n = strlen(path) + 32;
  char *tmp = malloc(n);
  if (!tmp) return -1;
  snprintf(tmp, n, "%s.tmp%ld", path, (long)getpid());
  FILE *f = fopen(tmp, "w");
  int rc = f ? write_csv(f, m, r, banner) : -1;
  if (f && fclose(f)) rc = -1;
  if (rc == 0 && rename(tmp, path)) rc = -1;
  if (rc) remove(tmp);
  free(tmp);
  return rc;
}

static char *incomplete_name(const char *path) {
  size_t n = strlen(path) + 32;
  char *s = malloc(n);
  if (!s) return NULL;
  const char *dot = strrchr(path, '.'), *slash = strrchr(path, '/');
  if (dot && (!slash || dot > slash))
    snprintf(s, n, "%.*s.incomplete%s", (int)(dot - path), path, dot);
  else
    snprintf(s, n, "%s.incomplete", path);
  return s;
}

int dt_cmd_run(int argc, char **argv) {
  const char *model = NULL, *out = NULL;
  const char **sets = calloc((size_t)argc + 1, sizeof *sets);
  int nsets = 0, stats = 0, status = 0;
  dtSimOptions opt = {0};
  if (!sets) return 5;
  dtCliDataPath dpath = {.n = 0};
  for (int i = 1; i < argc; i++) {
    int dps;
    if (dt_cli_data_path_opt(&dpath, "run", argc, argv, &i, &dps)) {
      if ((status = dps)) goto done;
      continue;
    }
    const char *a = argv[i];
    if (strcmp(a, "-o") == 0 || strcmp(a, "--output") == 0) {
      if (i + 1 >= argc) {
        fprintf(stderr, "dtsim run: %s needs a file name\n", a);
        status = 2;
        goto done;
      }
      out = argv[++i];
    } else if (strcmp(a, "--set") == 0) {
      if (i + 1 >= argc) {
        fprintf(stderr, "dtsim run: --set needs PATH=VALUE\n");
        status = 2;
        goto done;
      }
      sets[nsets++] = argv[++i];
    } else if (strncmp(a, "--set=", 6) == 0) {
      sets[nsets++] = a + 6;
    } else if (strcmp(a, "--stats") == 0) {
      stats = 1;
    } else if (strcmp(a, "--dense") == 0) {
      opt.dense_lsolver = 1;
    } else if (strcmp(a, "--rtol") == 0 || strcmp(a, "--atol") == 0 || strcmp(a, "--t-end") == 0) {
      double v;
      if ((status = dt_cli_double("run", a, i + 1 < argc ? argv[i + 1] : NULL, &v))) goto done;
      i++;
      if (!(v > 0)) {
        fprintf(stderr, "dtsim run: %s must be > 0\n", a);
        status = 2;
        goto done;
      }
      if (a[2] == 'r')
        opt.rtol = v;
      else if (a[2] == 'a')
        opt.atol = v;
      else
        opt.t_end = v;
    } else if (a[0] == '-' && a[1]) {
      fprintf(stderr, "dtsim run: unknown option '%s'\n", a);
      status = 2;
      goto done;
    } else if (!model) {
      model = a;
    } else {
      fprintf(stderr, "dtsim run: unexpected argument '%s' (one model file)\n", a);
      status = 2;
      goto done;
    }
  }
  if (!model) {
    fprintf(
        stderr,
        "dtsim run: missing MODEL.yaml\nusage: dtsim run MODEL.yaml [-o OUT.csv] [--set PATH=VALUE]... [--stats]\n");
    status = 2;
    goto done;
  }
  dtError err;
  dt_error_clear(&err);
  if ((status = dt_cli_data_path_env(&dpath, "run"))) goto done;
  dtModel *m = dt_model_load_paths(model, sets, nsets, dpath.dir, dpath.n, &err);
  if (!m) {
    status = dt_cli_report(&err);
    goto done;
  }
  dtData *d = dt_data_new(m, &err);
  dtResult res = {0};
  int rc = d ? dt_simulate(m, d, &opt, &res, &err) : err.code;
  if (rc == 0) {
    int wrc = out ? write_file(out, m, &res, NULL) : write_csv(stdout, m, &res, NULL);
    if (wrc) {
      fprintf(stderr, "dtsim run: cannot write '%s'\n", out ? out : "stdout");
      status = 4;
    }
  } else {
    status = dt_cli_report(&err);
    if (rc == DT_ERR_SOLVER && res.nrow > 0) {
      char banner[1400], ebuf[1200];
      snprintf(banner, sizeof banner, "INCOMPLETE: solver failed at t = %.9g s: %s", res.t_fail,
               dt_error_format(&err, ebuf, sizeof ebuf));
      if (out) {
        char *inc = incomplete_name(out);
        if (inc && write_file(inc, m, &res, banner) == 0)
          fprintf(stderr, "dtsim run: the %ld rows computed so far are in '%s'\n", res.nrow, inc);
        free(inc);
      } else {
        write_csv(stdout, m, &res, banner);
      }
    }
  }
  if (stats && d) {
    const dtStats *st = dt_data_stats(d);
    fprintf(stderr,
            "steps: %ld\nrhs_evals: %ld\njac_evals: %ld\nevents: %ld\nreinits: %ld\n"
            "err_test_fails: %ld\nconv_fails: %ld\nwall_time_s: %.6f\n",
            st->steps, st->rhs_evals, st->jac_evals, st->events, st->reinits, st->err_fails, st->conv_fails,
            st->wall_s);
  }
  dt_result_free(&res);
  dt_data_free(d);
  dt_model_free(m);
done:
  free(sets);
  return status;
}
