/* dtsim: statistics of recordings and residuals, from the data alone.
 *
 * Noise level.  The noise standard deviation of a sampled channel is
 * estimated from its high-frequency part: the k-th differences
 * D_k x_i = sum_j (-1)^j C(k,j) x_{i+j} of white noise of variance s^2 have
 * variance C(2k,k) s^2 (6, 20, 70 for k = 2, 3, 4), while a smooth signal's
 * k-th differences shrink as (2 pi f dt)^k.  sigma_k = 1.4826 MAD(D_k x) /
 * sqrt(C(2k,k)) (robust to kinks and impacts); the estimate is the smallest
 * of k = 2, 3, 4 (the one least contaminated by the signal).  A signal that
 * is not much oversampled (a harmonic at fs/10) still leaks into every
 * difference, so a spectral estimate is taken too: white noise has the flat
 * Welch level 2 s^2/fs, a signal occupies lines and the low band, and the
 * median level over the upper three quarters of the band gives s (index
 * spacing taken as uniform; n >= 256).  Each estimate can only be inflated
 * by the signal, so the smaller is used.  When the values
 * lie on a grid (encoder or ADC quantisation, step q) the MAD of the
 * differences is itself quantised, so a trimmed RMS of the differences is
 * used instead, and the estimate is at least q/sqrt(12), the error of the
 * quantiser.
 *
 * Whiteness: Ljung-Box statistic over the first L autocorrelations, with a
 * chi-square(L) p-value (Wilson-Hilferty).
 *
 * Spectra: Welch periodogram (Hann window, 50 % overlap, power-of-two
 * segments), one-sided, in units^2/Hz; white noise of variance s^2 has the
 * level 2 s^2 / fs. */
#ifndef DT_RESIDUAL_H
#define DT_RESIDUAL_H

/* Noise standard deviation of x[0], x[stride], ..., n values (see above).
 * qstep (may be NULL) receives the detected quantisation step (0: none).
 * Returns 0 when n < 8. */
double dt_noise_sigma(const double *x, long n, long stride, double *qstep);

/* Median of n values (the array is reordered). */
double dt_median(double *v, long n);

/* Ljung-Box statistic of x (mean removed) over lags 1..L, and its p-value. */
double dt_ljung_box(const double *x, long n, int L, double *pvalue);
/* Upper tail of chi-square with k degrees of freedom at q (GSL). */
double dt_chi2_sf(double q, int k);

/* Welch PSD of x (n samples at sampling interval dt).  Segment length is the
 * largest power of two <= min(maxseg, n/2) (at least 16).  Returns the
 * number of frequency bins nf (segment/2 + 1) and mallocs *f and *p (caller
 * frees); 0 on failure (too short, out of memory). */
long dt_psd_welch(const double *x, long n, double dt, long maxseg, double **f, double **p);

/* Periodogram power |sum x_i exp(-2 pi i f t_i)|^2 / n at one frequency. */
double dt_dft_power(const double *x, const double *t, long n, double f);

#endif
