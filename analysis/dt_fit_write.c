/* dtsim: writers of a fit (analysis/dt_fit_write.h): the report of `dtsim
 * fit`, its JSON document and the fitted model.  Moved from cli/cmd_fit.c;
 * the bytes written are unchanged. */
#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../core/dt_file_write.h"
#include "dt_fit_write.h"

/* What MINPACK lmder's info code says. */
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

int dt_fit_print(const dtFitReport *rp, FILE *out, dtError *err) {
  const dtRecording *rec = rp->rec;
  const dtFitResult *res = rp->res;
  const dtFitParam *par = rp->par;
  const char *model = rp->model, *data = rp->data, *out_path = rp->fitted;
  int nfree = rp->nfree;
  long i0 = rp->i0, i1 = rp->i1;
  fprintf(out, "dtsim fit: %s vs %s: %d channels x %ld rows (t = %g .. %g s), N = %ld residuals\n", model,
          data, rec->nch, i1 - i0, rec->t[i0], rec->t[i1 - 1], res->nobs);
  fprintf(out, "noise sigma (from the data, differences estimator):");
  for (int c = 0; c < rec->nch; c++)
    fprintf(out, "  %s %.4g%s", rec->name[c], rec->sigma[c], rec->qstep[c] > 0 ? " (quantised)" : "");
  fprintf(out, "\n");
  int noff = dt_fit_noffset(rec);
  for (int c = 0; c < rec->nch; c++) {
    if (!rec->offset[c]) continue;
    if (isinf(rec->tau[c]))
      fprintf(out, "offset of %s profiled out (an angle's zero is arbitrary)\n", rec->name[c]);
    else
      fprintf(out, "offset of %s: prior N(0, %.3g^2) (20 ppm of its mean), marginalised\n", rec->name[c],
              rec->tau[c]);
  }
  fprintf(out, "\n%-34s %13s %13s %11s %8s\n", "parameter", "start", "estimate", "std.error", "rel.err");
  for (int k = 0; k < nfree; k++) {
    double v = dt_fit_report_value(&par[k], res->theta[k]);
    fprintf(out, "%-34s %13.6g %13.6g %11.3g %7.2f%%%s\n", par[k].path, par[k].start, v, res->se[k],
            100 * res->se[k] / fabs(v), res->at_bound[k] ? "  (at a bound)" : "");
  }
  dt_fit_print_uncertainty(out, res, par);
  if (rp->ident) dt_fit_print_ident(out, rp->ident, par, res);
  if (nfree > 1) {
    fprintf(out, "\ncorrelations\n%-34s", "");
    for (int b = 0; b < nfree; b++) fprintf(out, " %8d", b + 1);
    fprintf(out, "\n");
    for (int a = 0; a < nfree; a++) {
      fprintf(out, "%3d %-30.30s", a + 1, par[a].path);
      for (int b = 0; b < nfree; b++) fprintf(out, " %8.3f", res->corr[a * nfree + b]);
      fprintf(out, "\n");
    }
  }
  fprintf(out, "\n%-24s %12s %12s %8s %8s\n", "channel", "NRMSE start", "NRMSE fit", "fit %", "sigma");
  for (int c = 0; c < rec->nch; c++)
    fprintf(out, "%-24s %12.4f %12.4f %8.2f %8.3g\n", rec->name[c], res->nrmse_start[c], res->nrmse[c],
            100 * (1 - res->nrmse[c]), rec->sigma[c]);
  fprintf(out, "\n%-24s %16s %16s\n", "", "start", "fitted");
  fprintf(out, "%-24s %16.2f %16.2f\n", "log-likelihood", res->loglik_start, res->loglik);
  fprintf(out, "%-24s %16.2f %16.2f\n", "AIC", res->aic_start, res->aic);
  fprintf(out, "%-24s %16.2f %16.2f\n", "BIC", res->bic_start, res->bic);
  fprintf(out, "%-24s %16.4f %16.4f\n", "chi2/(N-k)", res->chi2_start / (double)(res->nobs - noff), res->s2);
  fprintf(out, "k = %d (%d parameters + %d free offsets), N = %ld residuals\n", res->k, nfree, noff,
          res->nobs);
  fprintf(
      out,
      "\nminimiser: MINPACK lmder (%s, info %d), %d evaluations, %d Jacobians; %ld simulations in %.2f s\n",
      minpack_info(res->info), res->info, res->nfev, res->njev, res->nsim, res->wall);
  fprintf(out, "fitted model: %s\n", out_path);
  fflush(out); /* a full device shows only when the buffer is written */
  return ferror(out) ? dt_error_set(err, DT_ERR_IO, NULL, 0, 0, NULL, "cannot write the report") : 0;
}

/* The JSON text (malloc'd) or NULL. */
static char *json_text(const dtFitReport *rp) {
  const dtRecording *rec = rp->rec;
  const dtFitResult *res = rp->res;
  const dtFitParam *par = rp->par;
  const char *model = rp->model, *data = rp->data, *out_path = rp->fitted;
  int nfree = rp->nfree;
  cJSON *j = cJSON_CreateObject();
  cJSON_AddStringToObject(j, "model", model);
  cJSON_AddStringToObject(j, "data", data);
  cJSON *nr = cJSON_AddObjectToObject(j, "noise_rms");
  for (int c = 0; c < rec->nch; c++) cJSON_AddNumberToObject(nr, rec->name[c], rec->sigma[c]);
  cJSON *pa = cJSON_AddArrayToObject(j, "parameters");
  for (int k = 0; k < nfree; k++) {
    cJSON *p = cJSON_CreateObject();
    double v = dt_fit_report_value(&par[k], res->theta[k]);
    cJSON_AddStringToObject(p, "path", par[k].path);
    cJSON_AddNumberToObject(p, "start", par[k].start);
    cJSON_AddNumberToObject(p, "estimate", v);
    if (isfinite(res->se[k]))
      cJSON_AddNumberToObject(p, "se", res->se[k]);
    else
      cJSON_AddNullToObject(p, "se");
    cJSON_AddBoolToObject(p, "at_bound", res->at_bound[k]);
    cJSON_AddItemToArray(pa, p);
  }
  cJSON *co = cJSON_AddArrayToObject(j, "correlation");
  for (int a = 0; a < nfree; a++) {
    cJSON *row = cJSON_CreateArray();
    for (int b = 0; b < nfree; b++) {
      double v = res->corr[a * nfree + b];
      cJSON_AddItemToArray(row, isfinite(v) ? cJSON_CreateNumber(v) : cJSON_CreateNull());
    }
    cJSON_AddItemToArray(co, row);
  }
  cJSON *n0 = cJSON_AddObjectToObject(j, "nrmse_start"), *n1 = cJSON_AddObjectToObject(j, "nrmse");
  cJSON *fp = cJSON_AddObjectToObject(j, "fit_percent");
  for (int c = 0; c < rec->nch; c++) {
    cJSON_AddNumberToObject(n0, rec->name[c], res->nrmse_start[c]);
    cJSON_AddNumberToObject(n1, rec->name[c], res->nrmse[c]);
    cJSON_AddNumberToObject(fp, rec->name[c], 100 * (1 - res->nrmse[c]));
  }
  cJSON_AddNumberToObject(j, "loglik_start", res->loglik_start);
  cJSON_AddNumberToObject(j, "loglik", res->loglik);
  cJSON_AddNumberToObject(j, "aic", res->aic);
  cJSON_AddNumberToObject(j, "bic", res->bic);
  cJSON_AddNumberToObject(j, "aic_start", res->aic_start);
  cJSON_AddNumberToObject(j, "bic_start", res->bic_start);
  cJSON_AddNumberToObject(j, "n_obs", (double)res->nobs);
  cJSON_AddNumberToObject(j, "k", res->k);
  cJSON_AddNumberToObject(j, "minpack_info", res->info);
  cJSON_AddNumberToObject(j, "simulations", (double)res->nsim);
  cJSON_AddNumberToObject(j, "wall_s", res->wall);
  cJSON_AddStringToObject(j, "fitted_model", out_path);
  dt_fit_json_ident(j, res, par, rp->ident);
  char *s = cJSON_Print(j);
  cJSON_Delete(j);
  return s;
}

int dt_fit_write_json(const dtFitReport *rp, const char *path, dtError *err) {
  char *s = json_text(rp);
  size_t n = s ? strlen(s) : 0;
  char *t = s ? realloc(s, n + 2) : NULL;
  if (!t) {
    free(s);
    return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory for '%s'", path);
  }
  /* the file ends with a newline (cJSON_Print's text does not) */
  t[n] = '\n';
  t[n + 1] = '\0';
  int rc = dt_file_write_text(path, t, err);
  free(t);
  return rc;
}

int dt_fit_write_fitted(const dtDoc *doc, int nfree, const dtFitParam *par, const double *theta,
                        const char *path, dtError *err) {
  dtDoc *fd = dt_doc_clone(doc);
  int rc = fd ? 0 : dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  for (int k = 0; k < nfree && !rc; k++)
    rc = dt_doc_set_number(fd, par[k].path, dt_fit_report_value(&par[k], theta[k]), 1, err);
  if (!rc) rc = dt_fit_write_doc(fd, path, err);
  dt_doc_free(fd);
  return rc;
}
