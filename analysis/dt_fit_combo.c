/* dtsim: the combinations of parameters a record determines when the
 * parameters themselves are not (log-linear, from the eigenvectors of the
 * scaled Fisher information, confirmed along the profile's ridge), and the
 * words of profile intervals (see dt_fit_profile.h). */
#include <lapacke.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dt_fit_profile.h"

#define LEVEL95  3.841458820694124
#define DET_HALF 0.405465108108164 /* ln 1.5: a direction known to better than a factor 1.5 */

/* ln-coordinate parameters: positive, fitted on a log-type scale. */
static int is_log(const dtFitParam *p, double theta) {
  return theta > 0 && (p->tr == DT_TR_LOG || p->tr == DT_TR_LOGISTIC || p->tr == DT_TR_LOGLOGISTIC);
}

/* Exponent as written: halves when within 0.08, else two decimals. */
static double tidy(double e) {
  double h = round(2 * e) / 2;
  return fabs(e - h) <= 0.08 ? h : round(100 * e) / 100;
}

static void append(char *buf, size_t size, const char *s) {
  size_t n = strlen(buf), k = strlen(s);
  if (n + k + 1 > size) k = n + 1 < size ? size - n - 1 : 0;
  memcpy(buf + n, s, k);
  buf[n + k] = '\0';
}

/* "a * b^2 / c" and its unit from the terms' names and units. */
static void name_combo(dtCombination *c, const char *const *names, const char *const *units) {
  char num[256] = "", den[256] = "", unum[128] = "", uden[128] = "";
  int nn = 0, nd = 0, un = 0, ud = 0;
  for (int t = 0; t < c->nterm; t++) {
    double e = c->e[t], ae = fabs(e);
    char term[160], pw[32] = "";
    if (fabs(ae - 1) > 1e-12) snprintf(pw, sizeof pw, "^%g", ae);
    snprintf(term, sizeof term, "%s%s", names[c->idx[t]], pw);
    char *b = e > 0 ? num : den;
    if ((e > 0 ? nn : nd) > 0) append(b, 256, " * ");
    append(b, 256, term);
    *(e > 0 ? &nn : &nd) += 1;
    const char *u = units ? units[c->idx[t]] : NULL;
    if (u && *u && strcmp(u, "1") != 0) {
      char ut[160];
      snprintf(ut, sizeof ut, "%s%s", u, pw);
      char *ub = e > 0 ? unum : uden;
      if ((e > 0 ? un : ud) > 0) append(ub, 128, ".");
      append(ub, 128, ut);
      *(e > 0 ? &un : &ud) += 1;
    }
  }
  snprintf(c->expr, sizeof c->expr, "%s", nn ? num : "1");
  if (nd) {
    append(c->expr, sizeof c->expr, " / ");
    if (nd > 1) append(c->expr, sizeof c->expr, "(");
    append(c->expr, sizeof c->expr, den);
    if (nd > 1) append(c->expr, sizeof c->expr, ")");
  }
  snprintf(c->unit, sizeof c->unit, "%s", un ? unum : "1");
  if (ud) {
    append(c->unit, sizeof c->unit, ud > 1 ? "/(" : "/");
    append(c->unit, sizeof c->unit, uden);
    if (ud > 1) append(c->unit, sizeof c->unit, ")");
  }
}

/* How far the combination moves along the ridge of profile p (the points
 * within its threshold), in ln units; *span: how far the parameter moves. */
static double ridge_spread(const dtCombination *c, const dtProfile *p, int np, double chi2_min,
                           const double *theta, double *span) {
  double v0 = 0, s = 0;
  *span = 0;
  for (int t = 0; t < c->nterm; t++) v0 += c->e[t] * log(theta[c->idx[t]]);
  int seen = 0;
  for (int i = 0; i < p->npt; i++) {
    if (!(p->chi2[i] - chi2_min < p->threshold)) continue;
    const double *th = p->theta + (size_t)i * (size_t)np;
    double v = 0;
    int ok = 1;
    for (int t = 0; t < c->nterm; t++) {
      ok &= th[c->idx[t]] > 0;
      if (ok) v += c->e[t] * log(th[c->idx[t]]);
    }
    if (!ok || !(th[p->param] > 0) || !(theta[p->param] > 0)) continue;
    s = fmax(s, fabs(v - v0));
    *span = fmax(*span, fabs(log(th[p->param] / theta[p->param])));
    seen++;
  }
  return seen > 1 ? s : NAN;
}

int dt_fit_combinations(int np, const dtFitParam *par, const char *const *names, const char *const *units,
                        const double *theta, const double *jac, long m, const double *factor,
                        const int *undetermined, const dtProfileSet *ps, double level, dtCombination *out,
                        int max) {
  if (level <= 0) level = LEVEL95;
  int ix[DT_COMBO_MAXP], n = 0, nout = 0;
  for (int a = 0; a < np && n < DT_COMBO_MAXP; a++)
    if (is_log(&par[a], theta[a])) ix[n++] = a;
  int any = 0;
  for (int k = 0; k < n; k++) any |= undetermined[ix[k]];
  if (n < 2 || !any || !jac || max <= 0) return 0;
  /* Fisher information in u = ln theta, scaled by the largest honest factor */
  double F[DT_COMBO_MAXP * DT_COMBO_MAXP], w[DT_COMBO_MAXP], f = 1;
  double *Ju = malloc((size_t)m * (size_t)n * sizeof *Ju);
  if (!Ju) return 0;
  for (int k = 0; k < n; k++) {
    int a = ix[k];
    double x = dt_fit_to_internal(&par[a], theta[a]), dth = dt_fit_dtheta_dx(&par[a], x);
    double g = dth != 0 ? theta[a] / dth : 0; /* dx/du */
    for (long i = 0; i < m; i++)
      Ju[(size_t)k * (size_t)m + (size_t)i] = jac[(size_t)a * (size_t)m + (size_t)i] * g;
    if (factor && factor[a] > f) f = factor[a];
  }
  for (int k = 0; k < n; k++)
    for (int l = 0; l <= k; l++) {
      double s = 0;
      for (long i = 0; i < m; i++)
        s += Ju[(size_t)k * (size_t)m + (size_t)i] * Ju[(size_t)l * (size_t)m + (size_t)i];
      F[k * n + l] = F[l * n + k] = s / f;
    }
  free(Ju);
  if (LAPACKE_dsyev(LAPACK_ROW_MAJOR, 'V', 'U', n, F, n, w) != 0) return 0;
  /* the determined subspace: eigen-directions with a 95 % half-width below ln 1.5 */
  int det[DT_COMBO_MAXP], ndet = 0;
  for (int e = 0; e < n; e++) {
    det[e] = w[e] > 0 && sqrt(level / w[e]) < DET_HALF;
    ndet += det[e];
  }
  if (ndet == 0 || ndet == n) return 0;
  for (int k = 0; k < n && nout < max; k++) {
    if (!undetermined[ix[k]]) continue;
    /* the projection of this parameter's axis on the determined subspace */
    double e[DT_COMBO_MAXP] = {0}, big = 0;
    for (int v = 0; v < n; v++)
      if (det[v])
        for (int l = 0; l < n; l++) e[l] += F[k * n + v] * F[l * n + v];
    for (int l = 0; l < n; l++) big = fmax(big, fabs(e[l]));
    if (!(big > 0.1)) continue;
    /* canonical: the largest exponent 1 in size, the first term's positive */
    double sg = 0;
    for (int l = 0; l < n && sg == 0; l++)
      if (fabs(e[l]) >= 0.05 * big) sg = e[l] > 0 ? 1 : -1;
    dtCombination c = {0};
    for (int l = 0; l < n; l++) {
      double t = tidy(sg * e[l] / big);
      if (fabs(t) < 0.05 || c.nterm >= DT_COMBO_MAXP) continue;
      c.idx[c.nterm] = ix[l];
      c.e[c.nterm++] = t;
    }
    if (c.nterm < 2) continue;
    int dup = 0;
    for (int q = 0; q < nout && !dup; q++) {
      int same = out[q].nterm == c.nterm;
      for (int t = 0; same && t < c.nterm; t++)
        same = out[q].idx[t] == c.idx[t] && fabs(out[q].e[t] - c.e[t]) < 1e-9;
      dup = same;
    }
    if (dup) continue;
    /* variance of ln c from the determined directions */
    double var = 0, lv = 0;
    for (int v = 0; v < n; v++) {
      if (!det[v]) continue;
      double pr = 0;
      for (int t = 0; t < c.nterm; t++)
        for (int l = 0; l < n; l++)
          if (ix[l] == c.idx[t]) pr += c.e[t] * F[l * n + v];
      var += pr * pr / w[v];
    }
    for (int t = 0; t < c.nterm; t++) lv += c.e[t] * log(theta[c.idx[t]]);
    double half = sqrt(level * var);
    c.value = exp(lv);
    c.lo = exp(lv - half);
    c.hi = exp(lv + half);
    name_combo(&c, names, units);
    /* confirmed: the profile of the undetermined parameter keeps it (its
     * ridge moves the combination by little against the parameter itself) */
    c.ridge_spread = NAN;
    const dtProfile *p = dt_profile_of(ps, ix[k]);
    if (p) {
      double span;
      c.ridge_spread = ridge_spread(&c, p, np, ps->chi2_min, theta, &span);
      c.confirmed = isfinite(c.ridge_spread) && span > 0 && c.ridge_spread <= 2 * half + 0.05 * span;
    }
    out[nout++] = c;
  }
  return nout;
}

/* ------------------------------------------------------------ words */

const char *dt_profile_words(const dtProfile *p, const char *unit, char *buf, size_t size) {
  const char *u = unit && *unit && strcmp(unit, "1") != 0 ? unit : "";
  const char *sp = *u ? " " : "";
  int lo_ok = isfinite(p->lo), hi_ok = isfinite(p->hi);
  if (p->determined)
    snprintf(buf, size, "95 %% [%.4g, %.4g]%s%s", p->lo, p->hi, sp, u);
  else if (lo_ok && hi_ok)
    snprintf(buf, size, "not determined (only bounded: any value from %.3g to %.3g%s%s fits, a factor %.3g)",
             p->lo, p->hi, sp, u, p->lo > 0 ? p->hi / p->lo : NAN);
  else if (!lo_ok && !hi_ok)
    snprintf(buf, size, "not determined (any value from %.3g to %.3g%s%s fits equally%s)", p->range_lo,
             p->range_hi, sp, u, p->lo_cut || p->hi_cut ? "; profile stopped early" : "");
  else if (p->hi_open)
    snprintf(buf, size, "not determined (any value above %.3g%s%s fits equally, checked up to %.3g)", p->lo,
             sp, u, p->range_hi);
  else if (p->lo_open)
    snprintf(buf, size, "not determined (any value below %.3g%s%s fits equally, checked down to %.3g)", p->hi,
             sp, u, p->range_lo);
  else if (lo_ok) /* the upper side stopped (points or time) before closing */
    snprintf(buf, size, "95 %% [%.4g, > %.4g]%s%s (profile stopped early)", p->lo, p->range_hi, sp, u);
  else
    snprintf(buf, size, "95 %% [< %.4g, %.4g]%s%s (profile stopped early)", p->range_lo, p->hi, sp, u);
  return buf;
}

void dt_profile_print(FILE *f, const dtProfileSet *s, const dtFitParam *par, const char *const *names,
                      const char *const *units, const double *theta, const dtCombination *cb, int ncb) {
  if (!f || !s) return;
  /* what is determined first */
  for (int pass = 0; pass < 2; pass++)
    for (int k = 0; k < s->nprof; k++) {
      const dtProfile *p = &s->prof[k];
      if (p->determined != !pass) continue;
      int a = p->param;
      char w[256];
      fprintf(f, "  %s = %.5g: %s (profile, chi2 threshold %.3g)\n", names ? names[a] : par[a].path,
              dt_fit_report_value(&par[a], theta[a]),
              dt_profile_words(p, units ? units[a] : NULL, w, sizeof w), p->threshold);
    }
  for (int q = 0; q < ncb; q++)
    fprintf(f, "  determined combination: %s = %.4g%s%s, 95 %% [%.4g, %.4g]%s\n", cb[q].expr, cb[q].value,
            strcmp(cb[q].unit, "1") ? " " : "", strcmp(cb[q].unit, "1") ? cb[q].unit : "", cb[q].lo, cb[q].hi,
            cb[q].confirmed ? " (constant along the profile's ridge)" : "");
  if (s->improved)
    fprintf(f, "  the profiles found a better fit (chi2 %.2f against %.2f at the estimate)\n", s->chi2_min,
            s->chi2_opt);
}
