/* dtsim run: simulate a model file and write the sensor table. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "../models/dt_loader.h"
#include "../solver/dt_sim.h"
#include "args.h"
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

enum { O_OUT, O_SET, O_STATS, O_RTOL, O_ATOL, O_TEND, O_DENSE, O_N };

static const dtArgOpt run_opts[O_N] = {
    [O_OUT] =
        {"output", 'o', DT_ARG_STRING, "OUT.csv", NULL,
         "write the table to OUT.csv (default: standard output); written to a temporary name and renamed, "
         "so a failed run leaves no partial OUT.csv"},
    [O_SET] = {"set", 0, DT_ARG_LIST, "PATH=VALUE", NULL,
               "override a parameter before the model is validated: sp1.G=rigid, m1.k=1.5e8, "
               "motor.J=\"30 g.m2\", simulation.t_end=0.5, loads.0.torque.mean=40"},
    [O_STATS] =
        {"stats", 0, DT_ARG_FLAG, NULL, NULL,
         "print the solver statistics on standard error: steps, rhs_evals, jac_evals, events, reinits, "
         "err_test_fails, conv_fails, wall_time_s"},
    [O_RTOL] = {"rtol", 0, DT_ARG_NUMBER, "X", NULL,
                "relative tolerance (default: simulation.rtol of the model)", .lo_rule = DT_ARG_GT},
    [O_ATOL] = {"atol", 0, DT_ARG_NUMBER, "X", NULL,
                "absolute tolerance (default: simulation.atol of the model)", .lo_rule = DT_ARG_GT},
    [O_TEND] = {"t-end", 0, DT_ARG_NUMBER, "T", "s", "end time (default: simulation.t_end of the model)",
                .lo_rule = DT_ARG_GT},
    [O_DENSE] = {"dense", 0, DT_ARG_FLAG, NULL, NULL,
                 "SUNDIALS' dense LU instead of KLU (for the benchmark comparison only)"},
};

const dtArgSpec dt_run_spec = {
    "run",
    "MODEL.yaml",
    "simulate; writes time,<sensor>,... at every dt_out (standard output without -o)",
    "One column per sensor, in the order of the model file, from 0 to t_end; t_end/dt_out of the model may "
    "give at most 5e7 rows. On a solver failure the rows computed so far are kept in OUT.incomplete.csv "
    "(first line '# INCOMPLETE ...'); exit status 3.",
    run_opts,
    O_N};

int dt_cmd_run(int argc, char **argv) {
  dtArgs a;
  int status = dt_args_parse(&dt_run_spec, argc, argv, &a);
  if (status) {
    dt_args_free(&a);
    return status == DT_ARGS_HELP ? 0 : status;
  }
  const char *model = a.pos, *out = a.v[O_OUT].str;
  const char *const *sets = a.v[O_SET].items;
  int nsets = a.v[O_SET].nitems, stats = a.v[O_STATS].set > 0;
  dtSimOptions opt = {.rtol = a.v[O_RTOL].num,
                      .atol = a.v[O_ATOL].num,
                      .t_end = a.v[O_TEND].num,
                      .dense_lsolver = a.v[O_DENSE].set > 0};
  dtError err;
  dt_error_clear(&err);
  dtModel *m = dt_model_load(model, sets, nsets, &err);
  if (!m) {
    dt_args_free(&a);
    return dt_cli_report(&err);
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
  dt_args_free(&a);
  return status;
}
