/* dtsim fit: weighted least-squares fit of model parameters to a recording
 * (analysis/dt_fit.h).  Prints estimates with standard errors and
 * correlations, per-channel NRMSE, log-likelihood, AIC and BIC; writes the
 * fitted model as YAML that `dtsim run` accepts. */
#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../analysis/dt_fit.h"
#include "../analysis/dt_fit_profile.h"
#include "../models/dt_loader.h"
#include "../models/dt_param.h"
#include "commands.h"

static const char fit_usage[] =
    "usage: dtsim fit MODEL.yaml --data REC.csv --free PATH[,PATH...] [--bounds PATH=LO:HI[,...]]\n"
    "                 [--set PATH=VALUE]... [-o FITTED.yaml] [--json OUT.json] [--window T0:T1]\n"
    "                 [--threads N] [--max-evals N] [--rtol X] [--atol X] [--profile] [--quiet]\n";

/* Split a comma-separated list into a NULL-terminated array of strdup'd items. */
static int split_list(const char *s, char ***items, int *n) {
  char *buf = strdup(s);
  if (!buf) return -1;
  for (char *tok = strtok(buf, ","); tok; tok = strtok(NULL, ",")) {
    while (*tok == ' ') tok++;
    if (!*tok) continue;
    char **ni = realloc(*items, (size_t)(*n + 2) * sizeof *ni);
    if (!ni) {
      free(buf);
      return -1;
    }
    *items = ni;
    (*items)[*n] = strdup(tok);
    if (!(*items)[*n]) {
      free(buf);
      return -1;
    }
    (*n)++;
    (*items)[*n] = NULL;
  }
  free(buf);
  return 0;
}

static void free_list(char **items, int n) {
  for (int i = 0; i < n; i++) free(items[i]);
  free(items);
}

static char *default_output(const char *model, const char *suffix) {
  const char *base = strrchr(model, '/');
  base = base ? base + 1 : model;
  size_t len = strlen(base);
  const char *dot = strrchr(base, '.');
  if (dot && (strcmp(dot, ".yaml") == 0 || strcmp(dot, ".yml") == 0)) len = (size_t)(dot - base);
  char *s = malloc(len + strlen(suffix) + 1);
  if (!s) return NULL;
  memcpy(s, base, len);
  strcpy(s + len, suffix);
  return s;
}

static const char *minpack_info(int info) {
  switch (info) {
    case 1: return "converged: relative reduction of chi2 < ftol";
    case 2: return "converged: relative change of parameters < xtol";
    case 3: return "converged: chi2 and parameters";
    case 4: return "converged: gradient orthogonal to residuals";
    case 5: return "stopped: evaluation limit reached";
    case 6:
    case 7:
    case 8: return "stopped: no further reduction possible at this tolerance";
    case -1: return "stopped: the model failed to simulate";
    default: return "";
  }
}

int dt_cmd_fit(int argc, char **argv) {
  const char *model = NULL, *data = NULL, *out = NULL, *json = NULL;
  char **freep = NULL, **bounds = NULL;
  int nfree = 0, nbounds = 0, nsets = 0, status = 0, quiet = 0, profile = 0;
  const char **sets = calloc((size_t)argc + 1, sizeof *sets);
  double w0 = -1, w1 = -1;
  dtFitOptions fo = {.nthreads = 2, .covariance = 1};
  char *outbuf = NULL;
  dtDoc *doc = NULL;
  dtModel *m = NULL;
  dtRecording *rec = NULL;
  dtFitParam *par = NULL;
  dtFitResult res = {0};
  dtFitIdent ident = {0};
  dtError err;
  dt_error_clear(&err);
  if (!sets) return 5;
  for (int i = 1; i < argc; i++) {
    const char *a = argv[i];
    const char *v = i + 1 < argc ? argv[i + 1] : NULL;
#define NEED_VALUE()                                                    \
  do {                                                                  \
    if (!v) {                                                           \
      fprintf(stderr, "dtsim fit: %s needs a value\n%s", a, fit_usage); \
      status = 2;                                                       \
      goto done;                                                        \
    }                                                                   \
    i++;                                                                \
  } while (0)
    if (strcmp(a, "--data") == 0) {
      NEED_VALUE();
      data = v;
    } else if (strcmp(a, "--free") == 0) {
      NEED_VALUE();
      if (split_list(v, &freep, &nfree)) {
        status = 5;
        goto done;
      }
    } else if (strcmp(a, "--bounds") == 0) {
      NEED_VALUE();
      if (split_list(v, &bounds, &nbounds)) {
        status = 5;
        goto done;
      }
    } else if (strcmp(a, "--set") == 0) {
      NEED_VALUE();
      sets[nsets++] = v;
    } else if (strcmp(a, "-o") == 0 || strcmp(a, "--output") == 0) {
      NEED_VALUE();
      out = v;
    } else if (strcmp(a, "--json") == 0) {
      NEED_VALUE();
      json = v;
    } else if (strcmp(a, "--quiet") == 0)
      quiet = 1;
    else if (strcmp(a, "--profile") == 0)
      profile = 1;
    else if (strcmp(a, "--window") == 0) {
      NEED_VALUE();
      char *end;
      w0 = strtod(v, &end);
      if (*end != ':' || (w1 = strtod(end + 1, &end), *end) || !(w1 > w0)) {
        fprintf(stderr, "dtsim fit: --window expects T0:T1 with T1 > T0, got '%s'\n", v);
        status = 2;
        goto done;
      }
    } else if (strcmp(a, "--threads") == 0 || strcmp(a, "--max-evals") == 0 || strcmp(a, "--rtol") == 0 ||
               strcmp(a, "--atol") == 0) {
      double x;
      if ((status = dt_cli_double("fit", a, v, &x))) goto done;
      i++;
      if (!(x > 0)) {
        fprintf(stderr, "dtsim fit: %s must be > 0\n", a);
        status = 2;
        goto done;
      }
      if (a[2] == 't')
        fo.nthreads = (int)fmin(x, 64);
      else if (a[2] == 'm')
        fo.max_fev = (int)fmin(x, 100000);
      else if (a[2] == 'r')
        fo.rtol = x;
      else
        fo.atol = x;
    } else if (a[0] == '-' && a[1]) {
      fprintf(stderr, "dtsim fit: unknown option '%s'\n%s", a, fit_usage);
      status = 2;
      goto done;
    } else if (!model) {
      model = a;
    } else {
      fprintf(stderr, "dtsim fit: unexpected argument '%s' (one model file)\n%s", a, fit_usage);
      status = 2;
      goto done;
    }
  }
  if (!model || !data || nfree == 0) {
    fprintf(stderr, "dtsim fit: %s\n%s",
            !model  ? "missing MODEL.yaml"
            : !data ? "missing --data REC.csv"
                    : "missing --free PATH[,PATH...]",
            fit_usage);
    status = 2;
    goto done;
  }
  doc = dt_doc_load(model, &err);
  if (!doc || dt_doc_apply_sets(doc, sets, nsets, &err)) {
    status = dt_cli_report(&err);
    goto done;
  }
  m = dt_model_compile(doc, &err);
  if (!m) {
    status = dt_cli_report(&err);
    goto done;
  }
  rec = dt_recording_load(data, m, doc, 20, &err);
  if (!rec) {
    status = dt_cli_report(&err);
    goto done;
  }
  if (rec->note[0]) fprintf(stderr, "dtsim fit: %s: %s\n", data, rec->note);
  /* parameters */
  par = calloc((size_t)nfree, sizeof *par);
  if (!par) {
    status = 5;
    goto done;
  }
  for (int k = 0; k < nfree; k++) {
    for (int q = 0; q < k; q++)
      if (strcmp(freep[q], freep[k]) == 0) {
        fprintf(stderr, "dtsim fit: parameter '%s' given twice in --free\n", freep[k]);
        status = 2;
        goto done;
      }
    double start;
    dtParam hp;
    if (dt_param_find(m, freep[k], &hp, &err) == 0)
      start = dt_param_get(m, &hp);
    else {
      char buf[1400];
      fprintf(stderr, "dtsim fit: --free %s: %s\n", freep[k], dt_error_format(&err, buf, sizeof buf));
      status = 2;
      goto done;
    }
    double lo, hi;
    int hasb = 0;
    for (int b = 0; b < nbounds; b++) {
      const char *eq = strchr(bounds[b], '=');
      if (!eq || (size_t)(eq - bounds[b]) != strlen(freep[k]) ||
          strncmp(bounds[b], freep[k], (size_t)(eq - bounds[b])))
        continue;
      char *end;
      lo = strtod(eq + 1, &end);
      if (*end != ':' || (hi = strtod(end + 1, &end), *end) || !isfinite(lo) || !isfinite(hi)) {
        fprintf(stderr, "dtsim fit: --bounds expects PATH=LO:HI (numbers in SI), got '%s'\n", bounds[b]);
        status = 2;
        goto done;
      }
      hasb = 1;
    }
    if (dt_fit_param_init(&par[k], freep[k], start, hasb ? &lo : NULL, hasb ? &hi : NULL, &err)) {
      status = dt_cli_report(&err);
      goto done;
    }
  }
  for (int b = 0; b < nbounds; b++) {
    const char *eq = strchr(bounds[b], '=');
    int found = 0;
    for (int k = 0; k < nfree && eq; k++)
      found |= (size_t)(eq - bounds[b]) == strlen(freep[k]) &&
               strncmp(bounds[b], freep[k], (size_t)(eq - bounds[b])) == 0;
    if (!found) {
      fprintf(stderr, "dtsim fit: --bounds '%s' is not for a --free parameter (PATH=LO:HI)\n", bounds[b]);
      status = 2;
      goto done;
    }
  }
  if (w0 >= 0) {
    long i0 = 0, i1 = 0;
    while (i0 < rec->n && rec->t[i0] < w0) i0++;
    i1 = i0;
    while (i1 < rec->n && rec->t[i1] <= w1) i1++;
    if (i1 - i0 < 20) {
      fprintf(stderr, "dtsim fit: --window %g:%g holds %ld rows of the recording (at least 20 needed)\n", w0,
              w1, i1 - i0);
      status = 2;
      goto done;
    }
    fo.i0 = i0;
    fo.i1 = i1;
  }
  long i0 = fo.i0, i1 = fo.i1 > 0 ? fo.i1 : rec->n;
  int rc = dt_fit_run(m, rec, nfree, par, &fo, &res, &err);
  if (rc) {
    if (rc == DT_ERR_SOLVER) fprintf(stderr, "dtsim fit: the model fails to simulate at the start values\n");
    status = dt_cli_report(&err);
    goto done;
  }
  if (profile && (rc = dt_fit_identify(m, rec, nfree, par, &res, &fo, &ident, &err))) {
    status = dt_cli_report(&err);
    goto done;
  }
  /* fitted model */
  if (!out) out = outbuf = default_output(model, ".fitted.yaml");
  {
    dtDoc *fd = dt_doc_clone(doc);
    int wrc = fd ? 0 : DT_ERR_MEMORY;
    for (int k = 0; k < nfree && !wrc; k++)
      wrc = dt_doc_set_number(fd, par[k].path, dt_fit_report_value(&par[k], res.theta[k]), 1, &err);
    if (!wrc) wrc = dt_fit_write_doc(fd, out, &err);
    dt_doc_free(fd);
    if (wrc) {
      status = dt_cli_report(&err);
      if (status == 2 || status == 1) status = 4;
      goto done;
    }
  }
  if (!quiet) {
    printf("dtsim fit: %s vs %s: %d channels x %ld rows (t = %g .. %g s), N = %ld residuals\n", model, data,
           rec->nch, i1 - i0, rec->t[i0], rec->t[i1 - 1], res.nobs);
    printf("noise sigma (from the data, differences estimator):");
    for (int c = 0; c < rec->nch; c++)
      printf("  %s %.4g%s", rec->name[c], rec->sigma[c], rec->qstep[c] > 0 ? " (quantised)" : "");
    printf("\n");
    int noff = dt_fit_noffset(rec);
    for (int c = 0; c < rec->nch; c++) {
      if (!rec->offset[c]) continue;
      if (isinf(rec->tau[c]))
        printf("offset of %s profiled out (an angle's zero is arbitrary)\n", rec->name[c]);
      else
        printf("offset of %s: prior N(0, %.3g^2) (20 ppm of its mean), marginalised\n", rec->name[c],
               rec->tau[c]);
    }
    printf("\n%-34s %13s %13s %11s %8s\n", "parameter", "start", "estimate", "std.error", "rel.err");
    for (int k = 0; k < nfree; k++) {
      double v = dt_fit_report_value(&par[k], res.theta[k]);
      printf("%-34s %13.6g %13.6g %11.3g %7.2f%%%s\n", par[k].path, par[k].start, v, res.se[k],
             100 * res.se[k] / fabs(v), res.at_bound[k] ? "  (at a bound)" : "");
    }
    dt_fit_print_uncertainty(stdout, &res, par);
    if (profile) dt_fit_print_ident(stdout, &ident, par, &res);
    if (nfree > 1) {
      printf("\ncorrelations\n%-34s", "");
      for (int b = 0; b < nfree; b++) printf(" %8d", b + 1);
      printf("\n");
      for (int a = 0; a < nfree; a++) {
        printf("%3d %-30.30s", a + 1, par[a].path);
        for (int b = 0; b < nfree; b++) printf(" %8.3f", res.corr[a * nfree + b]);
        printf("\n");
      }
    }
    printf("\n%-24s %12s %12s %8s %8s\n", "channel", "NRMSE start", "NRMSE fit", "fit %", "sigma");
    for (int c = 0; c < rec->nch; c++)
      printf("%-24s %12.4f %12.4f %8.2f %8.3g\n", rec->name[c], res.nrmse_start[c], res.nrmse[c],
             100 * (1 - res.nrmse[c]), rec->sigma[c]);
    printf("\n%-24s %16s %16s\n", "", "start", "fitted");
    printf("%-24s %16.2f %16.2f\n", "log-likelihood", res.loglik_start, res.loglik);
    printf("%-24s %16.2f %16.2f\n", "AIC", res.aic_start, res.aic);
    printf("%-24s %16.2f %16.2f\n", "BIC", res.bic_start, res.bic);
    printf("%-24s %16.4f %16.4f\n", "chi2/(N-k)", res.chi2_start / (double)(res.nobs - noff), res.s2);
    printf("k = %d (%d parameters + %d free offsets), N = %ld residuals\n", res.k, nfree, noff, res.nobs);
    printf(
        "\nminimiser: MINPACK lmder (%s, info %d), %d evaluations, %d Jacobians; %ld simulations in %.2f s\n",
        minpack_info(res.info), res.info, res.nfev, res.njev, res.nsim, res.wall);
    printf("fitted model: %s\n", out);
  }
  if (json) {
    cJSON *j = cJSON_CreateObject();
    cJSON_AddStringToObject(j, "model", model);
    cJSON_AddStringToObject(j, "data", data);
    cJSON *nr = cJSON_AddObjectToObject(j, "noise_rms");
    for (int c = 0; c < rec->nch; c++) cJSON_AddNumberToObject(nr, rec->name[c], rec->sigma[c]);
    cJSON *pa = cJSON_AddArrayToObject(j, "parameters");
    for (int k = 0; k < nfree; k++) {
      cJSON *p = cJSON_CreateObject();
      double v = dt_fit_report_value(&par[k], res.theta[k]);
      cJSON_AddStringToObject(p, "path", par[k].path);
      cJSON_AddNumberToObject(p, "start", par[k].start);
      cJSON_AddNumberToObject(p, "estimate", v);
      if (isfinite(res.se[k]))
        cJSON_AddNumberToObject(p, "se", res.se[k]);
      else
        cJSON_AddNullToObject(p, "se");
      cJSON_AddBoolToObject(p, "at_bound", res.at_bound[k]);
      cJSON_AddItemToArray(pa, p);
    }
    cJSON *co = cJSON_AddArrayToObject(j, "correlation");
    for (int a = 0; a < nfree; a++) {
      cJSON *row = cJSON_CreateArray();
      for (int b = 0; b < nfree; b++) {
        double v = res.corr[a * nfree + b];
        cJSON_AddItemToArray(row, isfinite(v) ? cJSON_CreateNumber(v) : cJSON_CreateNull());
      }
      cJSON_AddItemToArray(co, row);
    }
    cJSON *n0 = cJSON_AddObjectToObject(j, "nrmse_start"), *n1 = cJSON_AddObjectToObject(j, "nrmse");
    cJSON *fp = cJSON_AddObjectToObject(j, "fit_percent");
    for (int c = 0; c < rec->nch; c++) {
      cJSON_AddNumberToObject(n0, rec->name[c], res.nrmse_start[c]);
      cJSON_AddNumberToObject(n1, rec->name[c], res.nrmse[c]);
      cJSON_AddNumberToObject(fp, rec->name[c], 100 * (1 - res.nrmse[c]));
    }
    cJSON_AddNumberToObject(j, "loglik_start", res.loglik_start);
    cJSON_AddNumberToObject(j, "loglik", res.loglik);
    cJSON_AddNumberToObject(j, "aic", res.aic);
    cJSON_AddNumberToObject(j, "bic", res.bic);
    cJSON_AddNumberToObject(j, "aic_start", res.aic_start);
    cJSON_AddNumberToObject(j, "bic_start", res.bic_start);
    cJSON_AddNumberToObject(j, "n_obs", (double)res.nobs);
    cJSON_AddNumberToObject(j, "k", res.k);
    cJSON_AddNumberToObject(j, "minpack_info", res.info);
    cJSON_AddNumberToObject(j, "simulations", (double)res.nsim);
    cJSON_AddNumberToObject(j, "wall_s", res.wall);
    cJSON_AddStringToObject(j, "fitted_model", out);
    dt_fit_json_ident(j, &res, par, profile ? &ident : NULL);
    char *s = cJSON_Print(j);
    cJSON_Delete(j);
    FILE *f = s ? fopen(json, "w") : NULL;
    int ok = f && fputs(s, f) >= 0 && fputc('\n', f) != EOF;
    if (f && fclose(f)) ok = 0;
    free(s);
    if (!ok) {
      fprintf(stderr, "dtsim fit: cannot write '%s'\n", json);
      status = 4;
    }
  }
done:
  dt_fit_ident_free(&ident);
  dt_fit_result_free(&res);
  free(par);
  dt_recording_free(rec);
  dt_model_free(m);
  dt_doc_free(doc);
  free_list(freep, nfree);
  free_list(bounds, nbounds);
  free(sets);
  free(outbuf);
  return status;
}
