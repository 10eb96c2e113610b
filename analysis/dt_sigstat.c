/* dtsim: window statistics, quantiles and rank correlation. */
#include "dt_sigstat.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_sort.h>
#include <gsl/gsl_statistics_double.h>

static const char *const stat_names[DT_NSTAT] = {"abs_max", "max", "min", "rms", "p2p", "mean"};

const char *dt_stat_name(int stat) { return stat >= 0 && stat < DT_NSTAT ? stat_names[stat] : "?"; }

int dt_stat_parse(const char *s) {
  for (int i = 0; i < DT_NSTAT; i++)
    if (s && strcmp(s, stat_names[i]) == 0) return i;
  return -1;
}

long dt_window_rows(const double *v, long nrow, int ncol, double t0, double t1, long *i0, long *i1) {
  long a = 0;
  /* a tolerance of a part in 1e9 of the output step keeps a window edge on a sample */
  double tol = 1e-9 * (nrow > 1 ? fabs(v[ncol] - v[0]) : 0);
  while (a < nrow && v[(size_t)a * (size_t)ncol] < t0 - tol) a++;
  long b = a;
  while (b < nrow && v[(size_t)b * (size_t)ncol] <= t1 + tol) b++;
  *i0 = a;
  *i1 = b;
  return b - a;
}

double dt_stat_rows(const double *v, int ncol, int col, long i0, long i1, int stat) {
  if (i1 <= i0) return NAN;
  double mx = -INFINITY, mn = INFINITY, s = 0, s2 = 0;
  for (long i = i0; i < i1; i++) {
    double x = v[(size_t)i * (size_t)ncol + (size_t)col];
    if (x > mx) mx = x;
    if (x < mn) mn = x;
    s += x;
    s2 += x * x;
  }
  double n = (double)(i1 - i0);
  switch (stat) {
  case DT_STAT_ABS_MAX: return fmax(fabs(mx), fabs(mn));
  case DT_STAT_MAX: return mx;
  case DT_STAT_MIN: return mn;
  case DT_STAT_RMS: return sqrt(s2 / n);
  case DT_STAT_P2P: return mx - mn;
  case DT_STAT_MEAN: return s / n;
  default: return NAN;
  }
}

double dt_quantile(double *x, long n, double q) {
  if (n <= 0) return NAN;
  gsl_sort(x, 1, (size_t)n);
  return gsl_stats_quantile_from_sorted_data(x, 1, (size_t)n, q);
}

double dt_spearman(const double *x, const double *y, long n) {
  if (n < 3) return NAN;
  double *w = malloc(2 * (size_t)n * sizeof *w);
  if (!w) return NAN;
  double r = gsl_stats_spearman(x, 1, y, 1, (size_t)n, w);
  free(w);
  return isfinite(r) ? r : NAN;
}
