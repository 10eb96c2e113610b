/* dtsim fit: what the record determines, as text and JSON: the honest
 * standard errors, the profile intervals of every parameter and the
 * combinations of those it does not determine (see dt_fit_profile.h). */
#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../models/dt_param.h"
#include "dt_fit_profile.h"

int dt_fit_identify(const dtModel *model, const dtRecording *rec, int np, const dtFitParam *par,
                    const dtFitResult *res, const dtFitOptions *fo, dtFitIdent *out, dtError *err) {
  memset(out, 0, sizeof *out);
  out->unit = calloc((size_t)np + 1, sizeof *out->unit);
  if (!out->unit) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  for (int a = 0; a < np; a++) {
    dtParam h;
    if (dt_param_find(model, par[a].path, &h, NULL) == 0)
      snprintf(out->unit[a], sizeof out->unit[a], "%s", dt_param_unit(model, &h));
  }
  int rc = dt_fit_profile(model, rec, np, par, res, fo, NULL, &out->ps, err);
  if (rc) return rc;
  int *und = calloc((size_t)np + 1, sizeof *und);
  const char **names = calloc((size_t)np + 1, sizeof *names), **units = calloc((size_t)np + 1, sizeof *units);
  if (und && names && units && res->jac) {
    for (int a = 0; a < np; a++) {
      const dtProfile *p = dt_profile_of(&out->ps, a);
      und[a] = p && !p->determined;
      names[a] = par[a].path;
      units[a] = out->unit[a];
    }
    out->ncb = dt_fit_combinations(np, par, names, units, out->ps.improved ? out->ps.theta_min : res->theta,
                                   res->jac, res->nobs, res->unc.factor, und, &out->ps, 0, out->cb, 8);
  }
  free(und);
  free(names);
  free(units);
  return 0;
}

void dt_fit_ident_free(dtFitIdent *id) {
  if (!id) return;
  dt_profile_free(&id->ps);
  free(id->unit);
  memset(id, 0, sizeof *id);
}

void dt_fit_print_uncertainty(FILE *f, const dtFitResult *res, const dtFitParam *par) {
  const dtFitUncert *u = &res->unc;
  if (!f || !u->factor) return;
  fprintf(f, "standard errors: chi2/(N-k) = %.4g %s what the noise estimate allows (%.3g)%s", u->s2,
          u->s2_used ? "is above" : "is within", u->s2_allowed,
          u->s2_used ? ": the residual is model error, variances scaled by it" : ": not scaled");
  if (u->tau_max > 1 + 1e-9) {
    fprintf(f, "; residual autocorrelation (prewhitened Newey-West, %ld lags): variance x", u->lags);
    for (int a = 0; a < u->np; a++) fprintf(f, "%s %.3g", a ? "," : "", u->tau[a]);
    fprintf(f, " (effective rows %.0f of %ld)", (double)(res->nobs) / u->tau_max, res->nobs);
  } else {
    fprintf(f, "; the residual is white (no autocorrelation correction)");
  }
  fprintf(f, "\n");
  for (int a = 0; a < u->np; a++)
    if (u->factor[a] > 1 + 1e-9)
      fprintf(f, "  %s: se %.3g (white residual at the noise level: %.3g; %s)\n", par[a].path, res->se[a],
              u->se_white[a], dt_fit_uncert_method(u, a));
}

void dt_fit_print_ident(FILE *f, const dtFitIdent *id, const dtFitParam *par, const dtFitResult *res) {
  if (!f || !id) return;
  const char **units = calloc((size_t)id->ps.np + 1, sizeof *units);
  if (!units) return;
  for (int a = 0; a < id->ps.np; a++) units[a] = id->unit[a];
  fprintf(f, "\nwhat the record determines (profile likelihood, 95 %%; %ld simulations, %.1f s CPU):\n",
          id->ps.nevals, id->ps.cpu_s);
  dt_profile_print(f, &id->ps, par, NULL, units, res->theta, id->cb, id->ncb);
  free(units);
}

static cJSON *interval(double lo, double hi) {
  cJSON *a = cJSON_CreateArray();
  cJSON_AddItemToArray(a, isfinite(lo) ? cJSON_CreateNumber(lo) : cJSON_CreateNull());
  cJSON_AddItemToArray(a, isfinite(hi) ? cJSON_CreateNumber(hi) : cJSON_CreateNull());
  return a;
}

static void num(cJSON *o, const char *k, double v) {
  if (isfinite(v))
    cJSON_AddNumberToObject(o, k, v);
  else
    cJSON_AddNullToObject(o, k);
}

void dt_fit_json_ident(cJSON *j, const dtFitResult *res, const dtFitParam *par, const dtFitIdent *id) {
  const dtFitUncert *u = &res->unc;
  if (!j) return;
  if (u->factor) {
    cJSON *o = cJSON_AddObjectToObject(j, "uncertainty");
    num(o, "chi2_per_dof", u->s2);
    num(o, "chi2_per_dof_allowed", u->s2_allowed);
    cJSON_AddBoolToObject(o, "scaled_by_chi2_per_dof", u->s2_used);
    cJSON_AddNumberToObject(o, "newey_west_lags", (double)u->lags);
    num(o, "effective_rows", (double)res->nobs / u->tau_max);
  }
  cJSON *pa = cJSON_GetObjectItem(j, "parameters");
  for (int a = 0; a < res->np && pa; a++) {
    cJSON *p = cJSON_GetArrayItem(pa, a);
    if (!p) break;
    if (u->factor) {
      num(p, "se_white", u->se_white[a]);
      num(p, "factor", u->factor[a]);
      cJSON_AddStringToObject(p, "uncertainty_method", dt_fit_uncert_method(u, a));
    }
    const dtProfile *pr = id ? dt_profile_of(&id->ps, a) : NULL;
    if (!pr) continue;
    cJSON *d = cJSON_AddObjectToObject(p, "determination");
    cJSON_AddBoolToObject(d, "determined", pr->determined);
    cJSON_AddItemToObject(d, "interval", interval(pr->lo, pr->hi));
    cJSON_AddStringToObject(d, "method", "profile");
    num(d, "threshold", pr->threshold);
    cJSON_AddItemToObject(d, "range", interval(pr->range_lo, pr->range_hi));
    cJSON_AddBoolToObject(d, "open_below", pr->lo_open);
    cJSON_AddBoolToObject(d, "open_above", pr->hi_open);
    cJSON_AddBoolToObject(d, "stopped_below", pr->lo_cut);
    cJSON_AddBoolToObject(d, "stopped_above", pr->hi_cut);
    cJSON *pts = cJSON_AddArrayToObject(d, "points");
    for (int i = 0; i < pr->npt; i++) {
      cJSON *q = cJSON_CreateArray();
      cJSON_AddItemToArray(q, cJSON_CreateNumber(pr->value[i]));
      cJSON_AddItemToArray(q, cJSON_CreateNumber(pr->chi2[i]));
      cJSON_AddItemToArray(pts, q);
    }
  }
  if (!id) return;
  cJSON *cs = cJSON_AddArrayToObject(j, "combinations");
  for (int q = 0; q < id->ncb; q++) {
    cJSON *c = cJSON_CreateObject();
    cJSON_AddStringToObject(c, "expr", id->cb[q].expr);
    cJSON_AddStringToObject(c, "unit", id->cb[q].unit);
    num(c, "value", id->cb[q].value);
    cJSON_AddItemToObject(c, "interval", interval(id->cb[q].lo, id->cb[q].hi));
    cJSON_AddBoolToObject(c, "confirmed_by_profile", id->cb[q].confirmed);
    cJSON_AddItemToArray(cs, c);
  }
  if (id->ps.improved) {
    cJSON *b = cJSON_AddObjectToObject(j, "profile_better_fit");
    num(b, "chi2", id->ps.chi2_min);
    cJSON *t = cJSON_AddObjectToObject(b, "parameters");
    for (int a = 0; a < res->np; a++) num(t, par[a].path, dt_fit_report_value(&par[a], id->ps.theta_min[a]));
  }
}
