/* dtsim: noise level, whiteness and spectra of recordings and residuals
 * (see dt_residual.h for the estimators). */
#include "dt_residual.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_cdf.h>
#include <gsl/gsl_fft_real.h>
#include <gsl/gsl_statistics_double.h>

/* k-th smallest (0-based; v reordered): GSL's quickselect. */
static double select_k(double *v, long n, long k) { return gsl_stats_select(v, 1, (size_t)n, (size_t)k); }

double dt_median(double *v, long n) { return n > 0 ? gsl_stats_median(v, 1, (size_t)n) : 0; }

/* Values on a grid: the smallest clearly non-zero first difference q0 and
 * (almost) every value a multiple of q0 away from the first.  Differences
 * of the order of the print precision (1e-7 relative) are not a quantiser. */
static double detect_step(const double *a, long n) {
  double scale = 0;
  for (long i = 0; i < n; i++) scale = fmax(scale, fabs(a[i]));
  if (!(scale > 0)) return 0;
  double q0 = HUGE_VAL;
  long nz = 0;
  for (long i = 1; i < n; i++) {
    double d = fabs(a[i] - a[i - 1]);
    if (d > 1e-7 * scale) {
      nz++;
      if (d < q0) q0 = d;
    }
  }
  if (nz < 5 || !isfinite(q0)) return 0;
  long on = 0;
  for (long i = 0; i < n; i++) {
    double r = (a[i] - a[0]) / q0;
    if (fabs(r - nearbyint(r)) < 1e-3) on++;
  }
  return on >= (long)(0.995 * (double)n) ? q0 : 0;
}

double dt_noise_sigma(const double *x, long n, long stride, double *qstep) {
  if (qstep) *qstep = 0;
  if (n < 8) return 0;
  double *a = malloc((size_t)n * sizeof *a), *d = malloc((size_t)n * sizeof *d);
  if (!a || !d) {
    free(a);
    free(d);
    return 0;
  }
  for (long i = 0; i < n; i++) a[i] = x[i * stride];
  double q = detect_step(a, n);
  static const double binom[5] = {1, 2, 6, 20, 70}; /* C(2k,k) */
  double best = HUGE_VAL;
  for (int k = 2; k <= 4; k++) {
    long m = n - k;
    for (long i = 0; i < m; i++) {
      /* k-th difference by the binomial weights */
      double s = 0, c = 1;
      for (int j = 0; j <= k; j++) {
        s += ((j % 2) ? -c : c) * a[i + j];
        c = c * (double)(k - j) / (double)(j + 1);
      }
      d[i] = s;
    }
    double sk;
    if (q > 0) {
      /* trimmed mean square (largest 1 % of |d| left out), corrected to
       * the full Gaussian variance: E[x^2 | |x| < z] = 1 - 2 z phi(z)/0.99 */
      for (long i = 0; i < m; i++) d[i] = d[i] * d[i];
      long keep = (long)(0.99 * (double)m);
      if (keep < 1) keep = 1;
      double lim = select_k(d, m, keep - 1);
      double ss = 0;
      long cnt = 0;
      for (long i = 0; i < m; i++)
        if (d[i] <= lim && cnt < keep) {
          ss += d[i];
          cnt++;
        }
      sk = sqrt(ss / (double)cnt / 0.92475 / binom[k]);
    } else {
      double med = dt_median(d, m);
      for (long i = 0; i < m; i++) d[i] = fabs(d[i] - med);
      sk = 1.482602 * dt_median(d, m) / sqrt(binom[k]);
    }
    if (sk < best) best = sk;
  }
  /* spectral floor: white noise is flat, a signal occupies lines and the
   * low band; the median Welch level over the upper three quarters of the
   * band (the median of chi-square bins is within 1 % of the mean here) */
  if (n >= 256) {
    double *f = NULL, *p = NULL;
    long nf = dt_psd_welch(a, n, 1.0, n / 8 < 256 ? n / 8 : 256, &f, &p);
    if (nf > 16) {
      long k0 = nf / 4, k1 = nf - 1, m = k1 - k0;
      double med = dt_median(p + k0, m);
      double ss = sqrt(med * 0.5); /* P = 2 sigma^2 / fs, fs = 1 */
      if (ss > 0 && ss < best) best = ss;
    }
    free(f);
    free(p);
  }
  if (q > 0) best = fmax(best, q / sqrt(12.0));
  if (qstep) *qstep = q;
  free(a);
  free(d);
  return isfinite(best) ? best : 0;
}

double dt_chi2_sf(double q, int k) {
  if (k <= 0 || !(q > 0)) return 1;
  return gsl_cdf_chisq_Q(q, (double)k);
}

double dt_ljung_box(const double *x, long n, int L, double *pvalue) {
  if (pvalue) *pvalue = 1;
  if (n < 2 * L + 2 || L < 1) return 0;
  double mean = 0;
  for (long i = 0; i < n; i++) mean += x[i];
  mean /= (double)n;
  double c0 = 0;
  for (long i = 0; i < n; i++) c0 += (x[i] - mean) * (x[i] - mean);
  if (!(c0 > 0)) return 0;
  double Q = 0;
  for (int k = 1; k <= L; k++) {
    double ck = 0;
    for (long i = 0; i + k < n; i++) ck += (x[i] - mean) * (x[i + k] - mean);
    double r = ck / c0;
    Q += r * r / (double)(n - k);
  }
  Q *= (double)n * (double)(n + 2);
  if (pvalue) *pvalue = dt_chi2_sf(Q, L);
  return Q;
}

long dt_psd_welch(const double *x, long n, double dt, long maxseg, double **f, double **p) {
  *f = *p = NULL;
  long seg = 16;
  while (seg * 2 <= maxseg && seg * 2 <= n / 2) seg *= 2;
  if (n < 32 || !(dt > 0)) return 0;
  long nf = seg / 2 + 1, step = seg / 2;
  double *re = malloc((size_t)seg * sizeof *re);
  double *w = malloc((size_t)seg * sizeof *w);
  *f = calloc((size_t)nf, sizeof **f);
  *p = calloc((size_t)nf, sizeof **p);
  if (!re || !w || !*f || !*p) {
    free(re);
    free(w);
    free(*f);
    free(*p);
    *f = *p = NULL;
    return 0;
  }
  double sw2 = 0;
  for (long i = 0; i < seg; i++) {
    w[i] = 0.5 - 0.5 * cos(2 * M_PI * (double)i / (double)seg);
    sw2 += w[i] * w[i];
  }
  long nseg = 0;
  for (long s0 = 0; s0 + seg <= n; s0 += step) {
    double mean = 0;
    for (long i = 0; i < seg; i++) mean += x[s0 + i];
    mean /= (double)seg;
    for (long i = 0; i < seg; i++) re[i] = (x[s0 + i] - mean) * w[i];
    /* GSL's real radix-2 FFT, in place, half-complex: re[k] and re[seg-k]
     * are the real and imaginary parts of bin k (0 < k < seg/2) */
    gsl_fft_real_radix2_transform(re, 1, (size_t)seg);
    (*p)[0] += re[0] * re[0];
    for (long k = 1; k < seg / 2; k++) (*p)[k] += re[k] * re[k] + re[seg - k] * re[seg - k];
    (*p)[seg / 2] += re[seg / 2] * re[seg / 2];
    nseg++;
  }
  double fs = 1.0 / dt;
  for (long k = 0; k < nf; k++) {
    double two = (k == 0 || k == nf - 1) ? 1.0 : 2.0;
    (*p)[k] *= two / ((double)nseg * fs * sw2);
    (*f)[k] = (double)k * fs / (double)seg;
  }
  free(re);
  free(w);
  return nf;
}

double dt_dft_power(const double *x, const double *t, long n, double f) {
  double sc = 0, ss = 0, w = 2 * M_PI * f;
  for (long i = 0; i < n; i++) {
    sc += x[i] * cos(w * t[i]);
    ss += x[i] * sin(w * t[i]);
  }
  return n > 0 ? (sc * sc + ss * ss) / (double)n : 0;
}
