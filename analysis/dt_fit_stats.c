/* dtsim: the objective and its statistics: weighted residuals with the
 * channels' offsets, chi2, log-likelihood, NRMSE, covariance of the
 * parameters (see dt_fit.h). */
#include <lapacke.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dt_fit.h"

/* ================================================================ statistics */

int dt_fit_noffset(const dtRecording *rec) {
  int k = 0;
  for (int c = 0; c < rec->nch; c++) k += isinf(rec->tau[c]);
  return k;
}

long dt_fit_nres(const dtRecording *rec, long len) {
  long n = (long)rec->nch * len;
  for (int c = 0; c < rec->nch; c++) n += rec->tau[c] > 0 && isfinite(rec->tau[c]);
  return n;
}

double dt_fit_chi2(const dtRecording *rec, const double *yhat, long i0, long i1, double *r, double *chi2c) {
  const int nch = rec->nch;
  long len = i1 - i0, kdc = (long)nch * len;
  double chi2 = 0;
  for (int c = 0; c < nch; c++) {
    double m = 0;
    int off = rec->tau[c] > 0 && len > 0;
    if (off) {
      for (long i = i0; i < i1; i++)
        m += rec->y[(size_t)i * (size_t)nch + (size_t)c] - yhat[(size_t)i * (size_t)nch + (size_t)c];
      m /= (double)len;
    }
    double w = 1.0 / rec->sigma[c], cc = 0;
    for (long i = i0; i < i1; i++) {
      double v =
          (rec->y[(size_t)i * (size_t)nch + (size_t)c] - yhat[(size_t)i * (size_t)nch + (size_t)c] - m) * w;
      if (r) r[(size_t)c * (size_t)len + (size_t)(i - i0)] = v;
      cc += v * v;
    }
    if (off && isfinite(rec->tau[c])) {
      /* the DC part, against its prior and the noise of a mean of len rows */
      double sdc = sqrt(rec->sigma[c] * rec->sigma[c] / (double)len + rec->tau[c] * rec->tau[c]);
      double v = m / sdc;
      if (r) r[kdc] = v;
      kdc++;
      cc += v * v;
    }
    if (chi2c) chi2c[c] = cc;
    chi2 += cc;
  }
  return chi2;
}

double dt_fit_loglik(const dtRecording *rec, long i0, long i1, double chi2) {
  double ll = -0.5 * chi2;
  long len = i1 - i0;
  for (int c = 0; c < rec->nch; c++) {
    double s2 = rec->sigma[c] * rec->sigma[c];
    ll -= 0.5 * (double)len * log(2 * M_PI * s2);
    if (rec->tau[c] > 0 && isfinite(rec->tau[c]))
      ll -= 0.5 * log(1 + (double)len * rec->tau[c] * rec->tau[c] / s2);
  }
  return ll;
}

void dt_fit_nrmse(const dtRecording *rec, const double *yhat, long i0, long i1, double *nrmse) {
  const int nch = rec->nch;
  long len = i1 - i0;
  for (int c = 0; c < nch; c++) {
    double my = 0, off = 0;
    for (long i = i0; i < i1; i++) {
      double y = rec->y[(size_t)i * (size_t)nch + (size_t)c];
      my += y;
      off += y - yhat[(size_t)i * (size_t)nch + (size_t)c];
    }
    my /= (double)(len > 0 ? len : 1);
    /* NRMSE as in system identification (fit % = 100 (1 - NRMSE)); only the
     * arbitrary zero of an angle is taken out */
    off = isinf(rec->tau[c]) ? off / (double)(len > 0 ? len : 1) : 0;
    double num = 0, den = 0;
    for (long i = i0; i < i1; i++) {
      double y = rec->y[(size_t)i * (size_t)nch + (size_t)c];
      double e = y - yhat[(size_t)i * (size_t)nch + (size_t)c] - off;
      num += e * e;
      den += (y - my) * (y - my);
    }
    nrmse[c] = den > 0 ? sqrt(num / den) : (num > 0 ? HUGE_VAL : 0);
  }
}

int dt_fit_covariance(int np, const dtFitParam *par, const double *theta, const double *jac, long m,
                      double s2, double *se, double *corr, int *at_bound) {
  int rank = 0;
  double *A = calloc((size_t)np * (size_t)np, sizeof *A), *w = calloc((size_t)np, sizeof *w);
  double *dsc = calloc((size_t)np, sizeof *dsc), *cx = calloc((size_t)np * (size_t)np, sizeof *cx);
  if (!A || !w || !dsc || !cx) goto done;
  for (int a = 0; a < np; a++)
    for (int b = 0; b <= a; b++) {
      double s = 0;
      const double *ja = jac + (size_t)a * (size_t)m, *jb = jac + (size_t)b * (size_t)m;
      for (long i = 0; i < m; i++) s += ja[i] * jb[i];
      A[a * np + b] = A[b * np + a] = s;
    }
  for (int a = 0; a < np; a++) dsc[a] = A[a * np + a] > 0 ? 1.0 / sqrt(A[a * np + a]) : 0;
  for (int a = 0; a < np; a++)
    for (int b = 0; b < np; b++) A[a * np + b] *= dsc[a] * dsc[b];
  if (LAPACKE_dsyev(LAPACK_ROW_MAJOR, 'V', 'U', np, A, np, w) != 0) goto done;
  double wmax = 0;
  for (int a = 0; a < np; a++) wmax = fmax(wmax, w[a]);
  /* pseudo-inverse of the scaled normal matrix: cx = V diag(1/w) V^T */
  for (int e = 0; e < np; e++) {
    if (!(w[e] > 1e-10 * wmax) || !(wmax > 0)) continue;
    rank++;
    for (int a = 0; a < np; a++)
      for (int b = 0; b < np; b++) cx[a * np + b] += A[a * np + e] * A[b * np + e] / w[e];
  }
  for (int a = 0; a < np; a++) {
    double x = dt_fit_to_internal(&par[a], theta[a]);
    double g = dt_fit_dtheta_dx(&par[a], x);
    double v = cx[a * np + a] * dsc[a] * dsc[a] * s2;
    se[a] = (dsc[a] > 0 && v > 0) ? fabs(g) * sqrt(v) : NAN;
    at_bound[a] = 0;
    if (par[a].tr == DT_TR_LOGISTIC || par[a].tr == DT_TR_LOGLOGISTIC) {
      double s = 1.0 / (1.0 + exp(-x)); /* where the logistic transform saturates */
      at_bound[a] = s < 1e-4 || s > 1 - 1e-4;
    }
  }
  for (int a = 0; a < np; a++)
    for (int b = 0; b < np; b++) {
      double caa = cx[a * np + a], cbb = cx[b * np + b];
      corr[a * np + b] = (caa > 0 && cbb > 0) ? cx[a * np + b] / sqrt(caa * cbb) : (a == b ? 1 : NAN);
    }
  if (rank < np)
    for (int a = 0; a < np; a++) {
      /* a direction without curvature: parameters in it are not identifiable */
      double in_null = 0;
      for (int e = 0; e < np; e++)
        if (!(w[e] > 1e-10 * wmax)) in_null += A[a * np + e] * A[a * np + e];
      if (in_null > 0.1) se[a] = NAN;
    }
done:
  free(A);
  free(w);
  free(dsc);
  free(cx);
  return rank;
}

