/* dtsim: honest uncertainty of fitted parameters: the level of the residual
 * against what the noise estimate allows (chi2/(N-k)) and its correlation in
 * time (a Newey-West sandwich of the per-row scores), see dt_fit.h. */
#include <gsl/gsl_cdf.h>
#include <lapacke.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dt_fit.h"

/* Pseudo-inverse of J'J, with null[a] = 1 when parameter a lies (more than
 * 10 %) in a direction without curvature (null may be NULL). */
static int normal_pinv(int np, const double *jac, long m, double *hinv, int *null) {
  int rank = -1;
  double *A = calloc((size_t)np * (size_t)np + 1, sizeof *A), *w = calloc((size_t)np + 1, sizeof *w);
  double *dsc = calloc((size_t)np + 1, sizeof *dsc);
  if (!A || !w || !dsc) goto done;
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
  memset(hinv, 0, (size_t)np * (size_t)np * sizeof *hinv);
  if (np > 0 && LAPACKE_dsyev(LAPACK_ROW_MAJOR, 'V', 'U', np, A, np, w) != 0) goto done;
  double wmax = 0;
  for (int a = 0; a < np; a++) wmax = fmax(wmax, w[a]);
  rank = 0;
  for (int e = 0; e < np; e++) {
    if (!(w[e] > 1e-10 * wmax) || !(wmax > 0)) continue;
    rank++;
    for (int a = 0; a < np; a++)
      for (int b = 0; b < np; b++) hinv[a * np + b] += A[a * np + e] * A[b * np + e] / w[e] * dsc[a] * dsc[b];
  }
  for (int a = 0; null && a < np; a++) {
    double in_null = 0;
    for (int e = 0; e < np; e++)
      if (!(w[e] > 1e-10 * wmax)) in_null += A[a * np + e] * A[a * np + e];
    null[a] = dsc[a] == 0 || in_null > 0.1;
  }
done:
  free(A);
  free(w);
  free(dsc);
  return rank;
}

int dt_fit_normal_pinv(int np, const double *jac, long m, double *hinv) {
  return normal_pinv(np, jac, m, hinv, NULL);
}

/* Andrews (1991) bandwidth for the Bartlett kernel from AR(1) fits of each
 * score component: 1.1447 (alpha n)^(1/3), at most n/4. */
static long andrews_lags(const double *g, long n, int np) {
  double num = 0, den = 0;
  for (int a = 0; a < np; a++) {
    double s00 = 0, s01 = 0;
    for (long i = 0; i + 1 < n; i++) {
      s00 += g[(size_t)i * (size_t)np + (size_t)a] * g[(size_t)i * (size_t)np + (size_t)a];
      s01 += g[(size_t)i * (size_t)np + (size_t)a] * g[(size_t)(i + 1) * (size_t)np + (size_t)a];
    }
    if (!(s00 > 0)) continue;
    double rho = fmin(fmax(s01 / s00, -0.99), 0.9999), e2 = 0;
    for (long i = 0; i + 1 < n; i++) {
      double e = g[(size_t)(i + 1) * (size_t)np + (size_t)a] - rho * g[(size_t)i * (size_t)np + (size_t)a];
      e2 += e * e;
    }
    double s4 = (e2 / (double)(n - 1)) * (e2 / (double)(n - 1));
    num += 4 * rho * rho * s4 / (pow(1 - rho, 6) * (1 + rho) * (1 + rho));
    den += s4 / pow(1 - rho, 4);
  }
  if (!(den > 0)) return 0;
  double L = 1.1447 * cbrt(num / den * (double)n);
  if (!(L < (double)n / 4)) L = (double)n / 4;
  return (long)ceil(L);
}

/* Bartlett long-run variance S (np x np) of the series g (n x np) with
 * Andrews' bandwidth; returns the lags. */
static long bartlett(const double *g, long n, int np, double *S) {
  long L = andrews_lags(g, n, np);
  memset(S, 0, (size_t)np * (size_t)np * sizeof *S);
  for (long lag = 0; lag <= L; lag++) {
    double w = lag == 0 ? 1.0 : 1.0 - (double)lag / (double)(L + 1);
    for (long i = 0; i + lag < n; i++) {
      const double *x = g + (size_t)i * (size_t)np, *y = g + (size_t)(i + lag) * (size_t)np;
      for (int a = 0; a < np; a++)
        for (int b = 0; b < np; b++) {
          double v = w * x[a] * y[b];
          S[a * np + b] += v;
          if (lag > 0) S[b * np + a] += v;
        }
    }
  }
  return L;
}

/* Long-run variance of the scores with VAR(1) prewhitening (Andrews and
 * Monahan 1992): g_i = A g_{i-1} + e_i (singular values of A at most
 * 0.97), S = (I - A)^-1 S_e (I - A)^-T with S_e the Bartlett estimate of
 * the whitened e.  A strongly correlated residual (a model error) then
 * needs no long bandwidth.  Returns the lags, -1 on failure. */
static long long_run(const double *g, long n, int np, double *S) {
  if (n < 8) return bartlett(g, n, np, S);
  double *Sxx = calloc((size_t)np * (size_t)np, sizeof *Sxx),
         *Sxy = calloc((size_t)np * (size_t)np, sizeof *Sxy);
  double *A = calloc((size_t)np * (size_t)np, sizeof *A),
         *e = malloc((size_t)(n - 1) * (size_t)np * sizeof *e);
  double *sv = malloc((size_t)np * sizeof *sv), *U = malloc((size_t)np * (size_t)np * sizeof *U);
  double *VT = malloc((size_t)np * (size_t)np * sizeof *VT), *sup = malloc((size_t)np * sizeof *sup);
  double *B = calloc((size_t)np * (size_t)np, sizeof *B), *Se = calloc((size_t)np * (size_t)np, sizeof *Se);
  lapack_int *piv = malloc((size_t)np * sizeof *piv);
  long L = -1;
  if (!Sxx || !Sxy || !A || !e || !sv || !U || !VT || !sup || !B || !Se || !piv) goto done;
  for (long i = 1; i < n; i++) {
    const double *x = g + (size_t)(i - 1) * (size_t)np, *y = g + (size_t)i * (size_t)np;
    for (int a = 0; a < np; a++)
      for (int b = 0; b < np; b++) {
        Sxx[a * np + b] += x[a] * x[b];
        Sxy[a * np + b] += x[a] * y[b];
      }
  }
  /* A' = Sxx^-1 Sxy (row major: solve Sxx X = Sxy, A = X') */
  for (int a = 0; a < np; a++) Sxx[a * np + a] *= 1 + 1e-12;
  if (LAPACKE_dgesv(LAPACK_ROW_MAJOR, np, np, Sxx, np, piv, Sxy, np) != 0) {
    L = bartlett(g, n, np, S);
    goto done;
  }
  for (int a = 0; a < np; a++)
    for (int b = 0; b < np; b++) A[a * np + b] = Sxy[b * np + a];
  /* singular values of A at most 0.97: (I - A) stays invertible */
  memcpy(B, A, (size_t)np * (size_t)np * sizeof *B);
  if (LAPACKE_dgesvd(LAPACK_ROW_MAJOR, 'A', 'A', np, np, B, np, sv, U, np, VT, np, sup) != 0) {
    L = bartlett(g, n, np, S);
    goto done;
  }
  for (int a = 0; a < np; a++)
    for (int b = 0; b < np; b++) {
      double v = 0;
      for (int k = 0; k < np; k++) v += U[a * np + k] * fmin(sv[k], 0.97) * VT[k * np + b];
      A[a * np + b] = v;
    }
  for (long i = 1; i < n; i++)
    for (int a = 0; a < np; a++) {
      double v = g[(size_t)i * (size_t)np + (size_t)a];
      for (int b = 0; b < np; b++) v -= A[a * np + b] * g[(size_t)(i - 1) * (size_t)np + (size_t)b];
      e[(size_t)(i - 1) * (size_t)np + (size_t)a] = v;
    }
  L = bartlett(e, n - 1, np, Se);
  /* B = (I - A)^-1 */
  memset(B, 0, (size_t)np * (size_t)np * sizeof *B);
  for (int a = 0; a < np; a++) {
    B[a * np + a] = 1;
    for (int b = 0; b < np; b++) Sxx[a * np + b] = (a == b) - A[a * np + b];
  }
  if (LAPACKE_dgesv(LAPACK_ROW_MAJOR, np, np, Sxx, np, piv, B, np) != 0) {
    L = bartlett(g, n, np, S);
    goto done;
  }
  for (int a = 0; a < np; a++)
    for (int b = 0; b < np; b++) {
      double v = 0;
      for (int k = 0; k < np; k++)
        for (int l = 0; l < np; l++) v += B[a * np + k] * Se[k * np + l] * B[b * np + l];
      S[a * np + b] = v;
    }
done:
  free(Sxx);
  free(Sxy);
  free(A);
  free(e);
  free(sv);
  free(U);
  free(VT);
  free(sup);
  free(B);
  free(Se);
  free(piv);
  return L;
}

void dt_fit_uncert_free(dtFitUncert *u) {
  if (!u) return;
  free(u->tau);
  free(u->factor);
  free(u->se_white);
  memset(u, 0, sizeof *u);
}

const char *dt_fit_uncert_method(const dtFitUncert *u, int a) {
  int ac = u->tau && a >= 0 && a < u->np && u->tau[a] > 1.0 + 1e-9;
  if (u->s2_used) return ac ? "chi2/(N-k) and autocorrelation" : "chi2/(N-k)";
  return ac ? "autocorrelation" : "noise estimate";
}

int dt_fit_uncertainty(const dtRecording *rec, long i0, long i1, const double *r, const double *jac, long m,
                       int np, const dtFitParam *par, const double *theta, double chi2, int k,
                       dtFitUncert *u) {
  memset(u, 0, sizeof *u);
  const int nch = rec->nch;
  const long len = i1 - i0;
  u->np = np;
  u->s2 = m > k ? chi2 / (double)(m - k) : NAN;
  u->s2_allowed = 1.0 + DT_NOISE_TOL + (m > k ? 3.0 * sqrt(2.0 / (double)(m - k)) : 0);
  u->s2_used = u->s2 > u->s2_allowed;
  u->tau = malloc((size_t)np * sizeof *u->tau + 1);
  u->factor = malloc((size_t)np * sizeof *u->factor + 1);
  u->se_white = malloc((size_t)np * sizeof *u->se_white + 1);
  double *g = calloc((size_t)(len > 0 ? len : 1) * (size_t)np + 1, sizeof *g);
  double *S = calloc((size_t)np * (size_t)np + 1, sizeof *S),
         *hinv = calloc((size_t)np * (size_t)np + 1, sizeof *hinv);
  double *V = calloc((size_t)np * (size_t)np + 1, sizeof *V);
  int *null = calloc((size_t)np + 1, sizeof *null);
  int rc = 0;
  if (!u->tau || !u->factor || !u->se_white || !g || !S || !hinv || !V || !null) {
    rc = DT_ERR_MEMORY;
    goto done;
  }
  if (normal_pinv(np, jac, m, hinv, null) < 0) {
    rc = DT_ERR_MEMORY;
    goto done;
  }
  /* per-row scores: the channels of one row are one observation (a model
   * error shows in all of them at once) */
  for (int a = 0; a < np; a++) {
    const double *ja = jac + (size_t)a * (size_t)m;
    for (int c = 0; c < nch; c++)
      for (long i = 0; i < len; i++) {
        size_t q = (size_t)c * (size_t)len + (size_t)i;
        g[(size_t)i * (size_t)np + (size_t)a] += ja[q] * r[q];
      }
  }
  long L = long_run(g, len, np, S);
  if (L < 0) {
    rc = DT_ERR_MEMORY;
    goto done;
  }
  u->lags = L;
  /* the DC residuals of the speed channels: one independent row each */
  for (long q = (long)nch * len; q < m; q++)
    for (int a = 0; a < np; a++)
      for (int b = 0; b < np; b++)
        S[a * np + b] +=
            jac[(size_t)a * (size_t)m + (size_t)q] * r[q] * jac[(size_t)b * (size_t)m + (size_t)q] * r[q];
  /* V = H^-1 S H^-1 (diagonal only needed) */
  for (int a = 0; a < np; a++) {
    double v = 0;
    for (int b = 0; b < np; b++)
      for (int c = 0; c < np; c++) v += hinv[a * np + b] * S[b * np + c] * hinv[c * np + a];
    V[a * np + a] = v;
  }
  u->tau_max = 1;
  for (int a = 0; a < np; a++) {
    double white = hinv[a * np + a];
    double t = (white > 0 && u->s2 > 0) ? V[a * np + a] / (u->s2 * white) : 1.0;
    u->tau[a] = isfinite(t) && t > 1 ? t : 1.0;
    u->tau_max = fmax(u->tau_max, u->tau[a]);
    /* few independent rows: Student's t with the effective sample size */
    double df = (double)len / u->tau[a] - k, z = 1.959963984540054, q = 1;
    if (u->tau[a] > 1 && df < 1e6) q = pow(gsl_cdf_tdist_Pinv(0.975, fmax(df, 1.0)) / z, 2);
    u->factor[a] = (u->s2_used ? u->s2 : 1.0) * u->tau[a] * q;
    double x = dt_fit_to_internal(&par[a], theta[a]);
    u->se_white[a] = (!null[a] && white > 0) ? fabs(dt_fit_dtheta_dx(&par[a], x)) * sqrt(white) : NAN;
  }
done:
  free(g);
  free(S);
  free(hinv);
  free(V);
  free(null);
  if (rc) dt_fit_uncert_free(u);
  return rc;
}
