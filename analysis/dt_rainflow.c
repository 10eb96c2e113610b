/* dtsim: window statistics, quantiles, rank correlation; rainflow counting
 * (ASTM E1049-85, 5.4.4) and Miner's rule. */
#include "dt_rainflow.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_sort.h>
#include <gsl/gsl_statistics_double.h>

long dt_reversals(const double *x, long n, long stride, double *out) {
  long k = 0;
  for (long i = 0; i < n; i++) {
    double v = x[i * stride];
    if (k > 0 && v == out[k - 1]) continue; /* a plateau is one point */
    /* the previous point is not a reversal when the slope keeps its sign */
    if (k >= 2 && (out[k - 1] - out[k - 2]) * (v - out[k - 1]) > 0) {
      out[k - 1] = v;
      continue;
    }
    out[k++] = v;
  }
  return k;
}

static int push(dtRfCycle **c, long *n, long *cap, double a, double b, double count) {
  if (*n == *cap) {
    long nc = *cap ? 2 * *cap : 64;
    dtRfCycle *p = realloc(*c, (size_t)nc * sizeof *p);
    if (!p) return -1;
    *c = p;
    *cap = nc;
  }
  (*c)[(*n)++] = (dtRfCycle){fabs(a - b), 0.5 * (a + b), count};
  return 0;
}

int dt_rainflow(const double *x, long n, long stride, dtRfCycle **cyc, long *ncyc, dtError *err) {
  *cyc = NULL;
  *ncyc = 0;
  for (long i = 0; i < n; i++)
    if (!isfinite(x[i * stride]))
      return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "rainflow: sample %ld is not finite", i);
  double *r = malloc((size_t)(n > 0 ? n : 1) * sizeof *r);
  /* the stack of reversals not yet discarded; s: index of the starting point S */
  double *st = malloc((size_t)(n > 0 ? n : 1) * sizeof *st);
  long cap = 0, top = 0, s = 0;
  int rc = 0;
  if (!r || !st) goto oom;
  long nr = dt_reversals(x, n, stride, r);
  for (long i = 0; i < nr; i++) {
    st[top++] = r[i]; /* step 1: the next reversal */
    /* steps 2-5: X the most recent range, Y the one before it */
    while (top - s >= 3) {
      double X = fabs(st[top - 1] - st[top - 2]), Y = fabs(st[top - 2] - st[top - 3]);
      if (X < Y) break;
      if (top - 3 == s) {
        /* Y holds the starting point: a half cycle; S moves to Y's second point */
        if (push(cyc, ncyc, &cap, st[s], st[s + 1], 0.5)) goto oom;
        s++;
      } else {
        /* a full cycle: Y's peak and valley are discarded */
        if (push(cyc, ncyc, &cap, st[top - 3], st[top - 2], 1.0)) goto oom;
        st[top - 3] = st[top - 1];
        top -= 2;
      }
    }
  }
  /* step 6: every range not counted is a half cycle */
  for (long i = s; i + 1 < top; i++)
    if (push(cyc, ncyc, &cap, st[i], st[i + 1], 0.5)) goto oom;
  goto done;
oom:
  rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  free(*cyc);
  *cyc = NULL;
  *ncyc = 0;
done:
  free(r);
  free(st);
  return rc;
}

double dt_miner_damage(const dtRfCycle *cyc, long ncyc, double m, double N_ref, double S_ref, int amplitude) {
  double d = 0;
  for (long i = 0; i < ncyc; i++) {
    double S = amplitude ? 0.5 * cyc[i].range : cyc[i].range;
    if (S > 0) d += cyc[i].count * pow(S / S_ref, m) / N_ref;
  }
  return d;
}

/* ---------------------------------------------------------------- statistics */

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
