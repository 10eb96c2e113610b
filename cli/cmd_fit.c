/* dtsim fit: weighted least-squares fit of model parameters to a recording
 * (analysis/dt_fit.h).  The report (estimates with standard errors and
 * correlations, per-channel NRMSE, log-likelihood, AIC and BIC), the JSON
 * and the fitted model (YAML that `dtsim run` accepts) are written by
 * analysis/dt_fit_write.h. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../analysis/dt_fit_write.h"
#include "../models/dt_loader.h"
#include "../models/dt_param.h"
#include "commands.h"

enum {
  O_DATA,
  O_FREE,
  O_BOUNDS,
  O_SET,
  O_OUT,
  O_JSON,
  O_WINDOW,
  O_THREADS,
  O_MAXEV,
  O_RTOL,
  O_ATOL,
  O_QUIET,
  O_PROFILE,
  O_DATAPATH,
  O_N
};

static const dtArgOpt fit_opts[O_N] = {
    [O_DATA] = {"data", 0, DT_ARG_STRING, "REC.csv", NULL,
                "the recording: a time column and columns named as the model's sensors (inputs such as a "
                "measured torque come in as table loads)",
                .required = 1},
    [O_FREE] = {"free", 0, DT_ARG_LIST, "PATH[,PATH...]", NULL,
                "the parameters to fit, by --set path: sp1.backlash, m1.k, motor.J", .required = 1,
                .split = 1},
    [O_BOUNDS] =
        {"bounds", 0, DT_ARG_LIST, "PATH=LO:HI[,...]", NULL,
         "bounds of --free parameters in SI (fitted on a logistic scale within them; default: positive, "
         "on a log scale)",
         .split = 1},
    [O_SET] = {"set", 0, DT_ARG_LIST, "PATH=VALUE", NULL, "override a model parameter (as for run)"},
    [O_OUT] =
        {"output", 'o', DT_ARG_STRING, "FITTED.yaml", NULL,
         "the fitted model, runnable by dtsim run (default: MODEL.fitted.yaml in the working directory)"},
    [O_JSON] = {"json", 0, DT_ARG_STRING, "OUT.json", NULL,
                "estimates, standard errors, correlations, NRMSE, log-likelihood, AIC, BIC as JSON"},
    [O_WINDOW] = {"window", 0, DT_ARG_STRING, "T0:T1", "s",
                  "fit only the recorded rows with T0 <= t <= T1 (at least 20)"},
    [O_THREADS] = {"threads", 0, DT_ARG_INT, "N", NULL,
                   "threads simulating the Jacobian columns (default 2, at most 64)", .lo_rule = DT_ARG_GE,
                   .lo = 1},
    [O_MAXEV] = {"max-evals", 0, DT_ARG_INT, "N", NULL,
                 "function evaluations of MINPACK lmder before it stops (default 60, at most 100000)",
                 .lo_rule = DT_ARG_GE, .lo = 1},
    [O_RTOL] = {"rtol", 0, DT_ARG_NUMBER, "X", NULL,
                "relative tolerance of every simulation (default: the model's simulation.rtol)",
                .lo_rule = DT_ARG_GT},
    [O_ATOL] = {"atol", 0, DT_ARG_NUMBER, "X", NULL,
                "absolute tolerance of every simulation (default: the model's simulation.atol)",
                .lo_rule = DT_ARG_GT},
    [O_QUIET] = {"quiet", 0, DT_ARG_FLAG, NULL, NULL,
                 "print nothing on standard output (the fitted model and --json are still written)"},
    [O_PROFILE] = {"profile", 0, DT_ARG_FLAG, NULL, NULL,
                   "profile-likelihood 95 % intervals of every parameter (the others re-optimised; open when "
                   "the record does not determine it) and the combinations it determines instead"},
    [O_DATAPATH] = DT_CLI_DATA_PATH_OPT,
};

const dtArgSpec dt_fit_spec = {
    "fit",
    "MODEL.yaml",
    "weighted least-squares fit of parameters to a recording; writes the fitted model",
    "Weights 1/sigma^2 from each channel's noise level estimated from the data alone; MINPACK "
    "Levenberg-Marquardt on transformed variables, finite-difference Jacobian columns simulated in parallel. "
    "Reports estimates with standard errors and correlations, per-channel NRMSE and fit %, log-likelihood, "
    "AIC and BIC.",
    fit_opts,
    O_N};

static char *default_output(const char *model, const char *suffix) {
  const char *base = strrchr(model, '/');
  base = base ? base + 1 : model;
  size_t len = strlen(base);
  const char *dot = strrchr(base, '.');
  if (dot && (strcmp(dot, ".yaml") == 0 || strcmp(dot, ".yml") == 0)) len = (size_t)(dot - base);
  size_t slen = strlen(suffix);
  char *s = malloc(len + slen + 1);
  if (!s) return NULL;
  memcpy(s, base, len);
  memcpy(s + len, suffix, slen);
  s[len + slen] = '\0';
  return s;
}

/* The --free parameters with their start values (parameter handles of m) and --bounds.
 * 0, or the exit status (message printed). */
static int fit_params(const dtModel *m, const char *const *freep, int nfree, const char *const *bounds,
                      int nbounds, dtFitParam *par, dtError *err) {
  for (int k = 0; k < nfree; k++) {
    for (int q = 0; q < k; q++)
      if (strcmp(freep[q], freep[k]) == 0) {
        fprintf(stderr, "dtsim fit: parameter '%s' given twice in --free\n", freep[k]);
        return 2;
      }
    double start;
    dtParam hp;
    if (dt_param_find(m, freep[k], &hp, err) == 0)
      start = dt_param_get(m, &hp);
    else {
      char buf[1400];
      fprintf(stderr, "dtsim fit: --free %s: %s\n", freep[k], dt_error_format(err, buf, sizeof buf));
      return 2;
    }
    double lo, hi;
    int hasb = 0;
    for (int b = 0; b < nbounds; b++) {
      const char *eq = strchr(bounds[b], '=');
      if (!eq || (size_t)(eq - bounds[b]) != strlen(freep[k]) ||
          strncmp(bounds[b], freep[k], (size_t)(eq - bounds[b])) != 0)
        continue;
      char *end;
      lo = strtod(eq + 1, &end);
      if (*end != ':' || (hi = strtod(end + 1, &end), *end) || !isfinite(lo) || !isfinite(hi)) {
        fprintf(stderr, "dtsim fit: --bounds expects PATH=LO:HI (numbers in SI), got '%s'\n", bounds[b]);
        return 2;
      }
      hasb = 1;
    }
    if (dt_fit_param_init(&par[k], freep[k], start, hasb ? &lo : NULL, hasb ? &hi : NULL, err))
      return dt_cli_report(err);
  }
  for (int b = 0; b < nbounds; b++) {
    const char *eq = strchr(bounds[b], '=');
    int found = 0;
    for (int k = 0; k < nfree && eq; k++)
      found |= (size_t)(eq - bounds[b]) == strlen(freep[k]) &&
               strncmp(bounds[b], freep[k], (size_t)(eq - bounds[b])) == 0;
    if (!found) {
      fprintf(stderr, "dtsim fit: --bounds '%s' is not for a --free parameter (PATH=LO:HI)\n", bounds[b]);
      return 2;
    }
  }
  return 0;
}

/* --window T0:T1 as rows [fo->i0, fo->i1) of rec.  0 or 2 (message printed). */
static int window_rows(dtArgs *a, const dtRecording *rec, dtFitOptions *fo) {
  double w[2];
  if (!a->v[O_WINDOW].set) return 0;
  if (dt_args_range(a, O_WINDOW, 2, w) || !(w[1] > w[0])) {
    fprintf(stderr, "dtsim fit: --window expects T0:T1 with T1 > T0, got '%s'\n", a->v[O_WINDOW].str);
    return 2;
  }
  long i0 = 0, i1 = 0;
  while (i0 < rec->n && rec->t[i0] < w[0]) i0++;
  i1 = i0;
  while (i1 < rec->n && rec->t[i1] <= w[1]) i1++;
  if (i1 - i0 < 20) {
    fprintf(stderr, "dtsim fit: --window %g:%g holds %ld rows of the recording (at least 20 needed)\n", w[0],
            w[1], i1 - i0);
    return 2;
  }
  fo->i0 = i0;
  fo->i1 = i1;
  return 0;
}

/* Fit, then write the fitted model, the report and the JSON.  0 or the exit status. */
static int fit(dtArgs *a, const dtDoc *doc, const dtModel *m, const dtRecording *rec, dtFitParam *par,
               dtFitOptions *fo, dtError *err) {
  const char *model = a->pos, *out = a->v[O_OUT].str, *json = a->v[O_JSON].str;
  int nfree = a->v[O_FREE].nitems, status = 0;
  char *outbuf = NULL;
  dtFitResult res = {0};
  dtFitIdent ident = {0};
  int rc = dt_fit_run(m, rec, nfree, par, fo, &res, err);
  if (rc) {
    if (rc == DT_ERR_SOLVER) fprintf(stderr, "dtsim fit: the model fails to simulate at the start values\n");
    status = dt_cli_report(err);
    goto done;
  }
  if (a->v[O_PROFILE].set && dt_fit_identify(m, rec, nfree, par, &res, fo, &ident, err)) {
    status = dt_cli_report(err);
    goto done;
  }
  if (!out) out = outbuf = default_output(model, ".fitted.yaml");
  if (!out) {
    status = 5;
    goto done;
  }
  if (dt_fit_write_fitted(doc, nfree, par, res.theta, out, err)) {
    status = dt_cli_report(err);
    if (status == 2 || status == 1) status = 4;
    goto done;
  }
  dtFitReport rp = {model,  a->v[O_DATA].str,
                    out,    rec,
                    fo->i0, fo->i1 > 0 ? fo->i1 : rec->n,
                    nfree,  par,
                    &res,   a->v[O_PROFILE].set ? &ident : NULL};
  if (!a->v[O_QUIET].set && dt_fit_print(&rp, stdout, err)) {
    fprintf(stderr, "dtsim fit: %s\n", err->msg);
    status = 4;
  }
  if (json && dt_fit_write_json(&rp, json, err)) {
    fprintf(stderr, "dtsim fit: %s\n", err->msg);
    status = 4;
  }
done:
  dt_fit_ident_free(&ident);
  dt_fit_result_free(&res);
  free(outbuf);
  return status;
}

int dt_cmd_fit(int argc, char **argv) {
  dtArgs a;
  dtFitOptions fo = {.nthreads = 2, .covariance = 1};
  dtDoc *doc = NULL;
  dtModel *m = NULL;
  dtRecording *rec = NULL;
  dtFitParam *par = NULL;
  dtError err;
  dt_error_clear(&err);
  int status = dt_args_parse(&dt_fit_spec, argc, argv, &a);
  if (status) goto done;
  const dtArgVal *v = a.v;
  const char *data = v[O_DATA].str;
  if (v[O_THREADS].set) fo.nthreads = v[O_THREADS].i < 64 ? v[O_THREADS].i : 64;
  if (v[O_MAXEV].set) fo.max_fev = v[O_MAXEV].i < 100000 ? v[O_MAXEV].i : 100000;
  fo.rtol = v[O_RTOL].num;
  fo.atol = v[O_ATOL].num;
  dtCliDataPath dp;
  if ((status = dt_cli_data_paths(&dp, "fit", v[O_DATAPATH].items, v[O_DATAPATH].nitems))) goto done;
  doc = dt_doc_load_paths(a.pos, dp.dir, dp.n, &err);
  if (!doc || dt_doc_apply_sets(doc, v[O_SET].items, v[O_SET].nitems, &err)) {
    status = dt_cli_report(&err);
    goto done;
  }
  m = dt_model_compile(doc, &err);
  rec = m ? dt_recording_load(data, m, doc, 20, &err) : NULL;
  if (!rec) {
    status = dt_cli_report(&err);
    goto done;
  }
  if (rec->note[0]) fprintf(stderr, "dtsim fit: %s: %s\n", data, rec->note);
  int nfree = v[O_FREE].nitems;
  par = calloc((size_t)nfree, sizeof *par);
  if (!par) {
    status = 5;
    goto done;
  }
  if ((status = fit_params(m, v[O_FREE].items, nfree, v[O_BOUNDS].items, v[O_BOUNDS].nitems, par, &err)) ||
      (status = window_rows(&a, rec, &fo)))
    goto done;
  status = fit(&a, doc, m, rec, par, &fo, &err);
done:
  free(par);
  dt_recording_free(rec);
  dt_model_free(m);
  dt_doc_free(doc);
  dt_args_free(&a);
  return status == DT_ARGS_HELP ? 0 : status;
}
