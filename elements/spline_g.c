/* dtsim: the spline-joint displacement function G of Kahraman (2001).
 *
 * Exact G (eq. 9b) is a sum of n ramps.  Rather than summing n terms at every
 * right-hand-side evaluation, the distinct kinks of each flank are sorted once
 * with the cumulative number of teeth engaged past each kink and the prefix
 * sums of their alpha; then G = c_j*(|x|-1) - S_j for the last kink j below
 * |x|-1, found by binary search: O(log n) per call.
 *
 * Approximate G (eq. 10) is n times the integral of a piecewise-linear profile
 * H of the fraction of teeth in contact.  H is stored as points (s_j, h_j) with
 * prefix integrals, so G is also a binary search plus one quadratic: O(log n).
 * With H through the Hazen positions (alpha_(k), (k-1/2)/n) each trapezoid
 * has mean height k/n, the staircase height of the exact G on that interval,
 * so approximate and exact G agree at every alpha_(k) and for full contact
 * (G = n(x-1) - sum alpha); in between the approximation lies below the exact
 * G by at most w/8 on an interval of width w (alpha/8 for the linear pattern).
 */
#include "spline_g.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define DT_G_MAX_TEETH 100000

static int cmp_double(const void *pa, const void *pb) {
  double a = *(const double *)pa, b = *(const double *)pb;
  return (a > b) - (a < b);
}

/* Number of entries of the ascending array a[0..len) that are <= v. */
static int count_le(const double *a, int len, double v) {
  int lo = 0, hi = len;
  while (lo < hi) {
    int mid = lo + (hi - lo) / 2;
    if (a[mid] <= v)
      lo = mid + 1;
    else
      hi = mid;
  }
  return lo;
}

/* Exact kinks of one flank from its ascending alphas: duplicates become one
 * kink carrying all their teeth, so the slope jumps by the multiplicity.
 * Returns the number of distinct kinks. */
static int build_kinks(const double *a, int n, double *ak, int *c, double *s) {
  int nk = 0;
  double sum = 0.0;
  for (int i = 0; i < n; i++) {
    sum += a[i];
    if (nk > 0 && a[i] == ak[nk - 1]) {
      c[nk - 1] = i + 1;
      s[nk - 1] = sum;
    } else {
      ak[nk] = a[i];
      c[nk] = i + 1;
      s[nk] = sum;
      nk++;
    }
  }
  return nk;
}

/* Prefix integrals ip[j] = n * int_0^{s_j} H for a piecewise-linear H. */
static void build_integrals(int n, int nh, const double *s, const double *h, double *ip) {
  ip[0] = 0.0;
  for (int j = 1; j < nh; j++) ip[j] = ip[j - 1] + n * (s[j] - s[j - 1]) * 0.5 * (h[j - 1] + h[j]);
}

/* One flank of the exact G at u = |x| - 1 (>= 0 means engaged). At a kink the
 * slope of the outer segment is returned (farther from x = 0). */
static double side_exact(int nk, const double *ak, const int *c, const double *s, double u, double *slope) {
  if (u < 0.0) {
    *slope = 0.0;
    return 0.0;
  }
  int j = count_le(ak, nk, u) - 1; /* ak[0] == 0 <= u, so j >= 0 */
  *slope = (double)c[j];
  return c[j] * u - s[j];
}

/* One flank of the approximate G: n * int_0^u H, H = 1 beyond the span. */
static double side_approx(int n, int nh, const double *s, const double *h, const double *ip, double span,
                          double sum, double u, double *slope) {
  if (u < 0.0) {
    *slope = 0.0;
    return 0.0;
  }
  if (u >= span) {
    *slope = (double)n;
    return n * u - sum;
  }
  /* s[0] = 0 <= u < s[nh-1], so s[j] <= u < s[j+1] with s[j+1] > s[j]: a
   * vertical step of H (tied alphas) never becomes a zero-width segment. */
  int j = count_le(s, nh, u) - 1;
  double t = u - s[j], w = s[j + 1] - s[j], dh = h[j + 1] - h[j];
  *slope = n * (h[j] + dh * t / w);
  return ip[j] + n * t * (h[j] + 0.5 * dh * t / w);
}

/* Hazen profile of the sorted alphas a[0..n): (a_(k), (k-1/2)/n). */
static void hazen_points(const double *a, int n, double *s, double *h) {
  for (int k = 0; k < n; k++) {
    s[k] = a[k];
    h[k] = (k + 0.5) / n;
  }
}

/* Quantile of the fitted distribution (points t, F with F strictly rising). */
static double fit_quantile(const double *t, const double *F, int np, double p) {
  int j = count_le(F, np, p) - 1;
  if (j < 0) return t[0];
  if (j >= np - 1) return t[np - 1];
  return t[j] + (p - F[j]) / (F[j + 1] - F[j]) * (t[j + 1] - t[j]);
}

/* Sample of m inspected teeth: continuous CDF F through the Hazen positions
 * (v_(k), (k-1/2)/m), extended linearly by half a step to 0 and 1.  The n
 * teeth are taken to follow F; their smallest clearance (alpha = 0 by the
 * definition of a) is placed at the Hazen position 1/(2n) of F, so that, as in
 * the tooth-values profile, H(0+) = 1/(2n) and for m = n the profile reduces
 * to the values profile on [0, alpha_max].  The back flank mirrors about the
 * largest tooth, F^-1(1 - 1/(2n)).  The result is independent of the origin
 * of the sample values.  Fills m + 2 points per flank. */
static void sample_points(const double *v, int m, int n, double *t, double *F, double *s, double *h,
                          double *sb, double *hb) {
  t[0] = v[0] - 0.5 * (v[1] - v[0]);
  F[0] = 0.0;
  for (int k = 0; k < m; k++) {
    t[k + 1] = v[k];
    F[k + 1] = (k + 0.5) / m;
  }
  t[m + 1] = v[m - 1] + 0.5 * (v[m - 1] - v[m - 2]);
  F[m + 1] = 1.0;
  double qlo = fit_quantile(t, F, m + 2, 0.5 / n);
  double qhi = fit_quantile(t, F, m + 2, 1.0 - 0.5 / n);
  s[0] = 0.0;
  h[0] = 0.5 / n;
  sb[0] = 0.0;
  hb[0] = 0.5 / n;
  for (int j = 1; j <= m + 1; j++) {
    s[j] = fmax(t[j] - qlo, 0.0);
    h[j] = F[j];
    sb[j] = fmax(qhi - t[m + 1 - j], 0.0);
    hb[j] = 1.0 - F[m + 1 - j];
  }
}

/* Errors of G carry no file position; the caller adds the element context. */
#define G_FAIL(err, code, ...) dt_error_set((err), (code), "", 0, 0, "", __VA_ARGS__)

int dt_spline_g_init(dtSplineG *g, int n, dtGKind kind, dtSpacingKind se, double step, const double *vals,
                     int m, dtError *err) {
  memset(g, 0, sizeof *g);
  if (n < 1 || n > DT_G_MAX_TEETH)
    return G_FAIL(err, DT_ERR_INPUT,
                  "spline joint: number of teeth n = %d is out of range "
                  "(expected 1 <= n <= %d)",
                  n, DT_G_MAX_TEETH);
  if ((int)kind < 0 || (int)kind > (int)DT_G_RIGID)
    return G_FAIL(err, DT_ERR_INPUT,
                  "spline joint: unknown G kind %d (expected exact, "
                  "approximate, linear or rigid)",
                  (int)kind);
  if ((int)se < 0 || (int)se > (int)DT_SE_SAMPLE)
    return G_FAIL(err, DT_ERR_INPUT, "spline joint: unknown spacing-error kind %d", (int)se);
  if (se == DT_SE_LINEAR && !(step >= 0.0 && isfinite(step * (n - 1)) && isfinite(step)))
    return G_FAIL(err, DT_ERR_INPUT,
                  "spline joint: spacing-error step alpha = %g must be a "
                  "finite number >= 0 (in units of the smallest clearance a)",
                  step);
  if (se == DT_SE_VALUES && m != n)
    return G_FAIL(err, DT_ERR_INPUT,
                  "spline joint: %d tooth spacing errors given for n = %d "
                  "teeth; values needs one per tooth (n values)",
                  m, n);
  /* eq. (9b) needs every alpha_i; a sample only fixes a distribution (eq. 10) */
  if (se == DT_SE_SAMPLE && kind == DT_G_EXACT)
    return G_FAIL(err, DT_ERR_INPUT,
                  "spline joint: exact G needs the spacing error of every "
                  "tooth (values: n = %d values); a sample of %d inspected teeth allows "
                  "G: approximate only",
                  n, m);
  if (se == DT_SE_SAMPLE && (m < 2 || m >= n))
    return G_FAIL(err, DT_ERR_INPUT,
                  "spline joint: a sample needs 2 <= m < n inspected "
                  "teeth (got m = %d for n = %d); with every tooth known give values",
                  m, n);
  if (se == DT_SE_VALUES || se == DT_SE_SAMPLE) {
    if (!vals) return G_FAIL(err, DT_ERR_INPUT, "spline joint: no spacing-error values given");
    for (int i = 0; i < m; i++)
      if (!isfinite(vals[i]))
        return G_FAIL(err, DT_ERR_INPUT,
                      "spline joint: spacing error %d of %d is not a "
                      "finite number",
                      i + 1, m);
  }
  g->n = n;
  g->kind = kind;
  /* linear and rigid joints ignore the spacing errors: G = n*x. */
  if (kind == DT_G_LINEAR || kind == DT_G_RIGID) return DT_OK;

  int na = (se == DT_SE_SAMPLE) ? m : n;
  double *a = malloc(sizeof *a * (size_t)na);
  double *b = malloc(sizeof *b * (size_t)na);
  if (!a || !b) goto oom;
  for (int i = 0; i < na; i++) a[i] = (se == DT_SE_LINEAR) ? i * step : (se == DT_SE_NONE) ? 0.0 : vals[i];
  qsort(a, (size_t)na, sizeof *a, cmp_double);
  if (se != DT_SE_SAMPLE) { /* shift so min alpha = 0; back flank alpha' = max - alpha */
    double lo = a[0], hi = a[na - 1] - lo;
    for (int i = 0; i < na; i++) a[i] -= lo;
    for (int i = 0; i < na; i++) b[i] = fmax(hi - a[na - 1 - i], 0.0);
    b[0] = 0.0;
  }

  if (kind == DT_G_EXACT) {
    g->ap = malloc(sizeof(double) * (size_t)n);
    g->sp = malloc(sizeof(double) * (size_t)n);
    g->an = malloc(sizeof(double) * (size_t)n);
    g->sn = malloc(sizeof(double) * (size_t)n);
    g->cp = malloc(sizeof(int) * (size_t)n);
    g->cn = malloc(sizeof(int) * (size_t)n);
    if (!g->ap || !g->sp || !g->an || !g->sn || !g->cp || !g->cn) goto oom;
    g->nkp = build_kinks(a, n, g->ap, g->cp, g->sp);
    g->nkn = build_kinks(b, n, g->an, g->cn, g->sn);
    g->span_p = g->ap[g->nkp - 1];
    g->sum_p = g->sp[g->nkp - 1];
    g->span_n = g->an[g->nkn - 1];
    g->sum_n = g->sn[g->nkn - 1];
  } else {
    /* linear pattern: the two end points of eq. (11) give eq. (12)-(13) in
     * closed form; otherwise one point per tooth (m + 2 for a sample). */
    int lin = (se == DT_SE_LINEAR && step > 0.0 && n > 1);
    int nh = lin ? 2 : (se == DT_SE_SAMPLE) ? m + 2 : n;
    size_t sz = sizeof(double) * (size_t)nh;
    g->sp_s = malloc(sz);
    g->sp_h = malloc(sz);
    g->sp_i = malloc(sz);
    g->sn_s = malloc(sz);
    g->sn_h = malloc(sz);
    g->sn_i = malloc(sz);
    if (!g->sp_s || !g->sp_h || !g->sp_i || !g->sn_s || !g->sn_h || !g->sn_i) goto oom;
    g->nhp = g->nhn = nh;
    if (lin) {
      g->sp_s[0] = 0.0;
      g->sp_h[0] = 0.5 / n;
      g->sp_s[1] = (n - 1) * step;
      g->sp_h[1] = (n - 0.5) / n;
      memcpy(g->sn_s, g->sp_s, sz);
      memcpy(g->sn_h, g->sp_h, sz);
    } else if (se == DT_SE_SAMPLE) {
      double *t = malloc(sz), *F = malloc(sz);
      if (!t || !F) {
        free(t);
        free(F);
        goto oom;
      }
      sample_points(a, m, n, t, F, g->sp_s, g->sp_h, g->sn_s, g->sn_h);
      free(t);
      free(F);
    } else {
      hazen_points(a, n, g->sp_s, g->sp_h);
      hazen_points(b, n, g->sn_s, g->sn_h);
    }
    build_integrals(n, nh, g->sp_s, g->sp_h, g->sp_i);
    build_integrals(n, nh, g->sn_s, g->sn_h, g->sn_i);
    /* full contact: G = n*u - sum; sum = n * int_0^span (1 - H), i.e. sum of
     * alpha (values, linear) or n * mean of the fitted distribution (sample). */
    g->span_p = g->sp_s[nh - 1];
    g->sum_p = n * g->span_p - g->sp_i[nh - 1];
    g->span_n = g->sn_s[nh - 1];
    g->sum_n = n * g->span_n - g->sn_i[nh - 1];
  }
  free(a);
  free(b);
  return DT_OK;
oom:
  free(a);
  free(b);
  dt_spline_g_free(g);
  return G_FAIL(err, DT_ERR_MEMORY, "spline joint: out of memory building G for n = %d teeth", n);
}

void dt_spline_g_free(dtSplineG *g) {
  if (!g) return;
  free(g->ap);
  free(g->sp);
  free(g->cp);
  free(g->an);
  free(g->sn);
  free(g->cn);
  free(g->sp_s);
  free(g->sp_h);
  free(g->sp_i);
  free(g->sn_s);
  free(g->sn_h);
  free(g->sn_i);
  memset(g, 0, sizeof *g);
}

double dt_spline_g_eval(const dtSplineG *g, double x, double *dgdx) {
  double slope = 0.0, G;
  if (isnan(x)) {
    G = slope = NAN;
  } else if (g->kind == DT_G_LINEAR || g->kind == DT_G_RIGID) {
    slope = g->n;
    G = g->n * x;
  } else if (g->kind == DT_G_EXACT) {
    /* "0.0 - side": the backlash gives +0, not -0, for x < 0 */
    G = (x >= 0.0) ? side_exact(g->nkp, g->ap, g->cp, g->sp, x - 1.0, &slope)
                   : 0.0 - side_exact(g->nkn, g->an, g->cn, g->sn, -x - 1.0, &slope);
  } else {
    G = (x >= 0.0)
            ? side_approx(g->n, g->nhp, g->sp_s, g->sp_h, g->sp_i, g->span_p, g->sum_p, x - 1.0, &slope)
            : 0.0 -
                  side_approx(g->n, g->nhn, g->sn_s, g->sn_h, g->sn_i, g->span_n, g->sum_n, -x - 1.0, &slope);
  }
  if (dgdx) *dgdx = slope;
  return G;
}

double dt_spline_g_exact_sum(int n, const double *alpha, double x) {
  /* shifted so min alpha = 0, as dt_spline_g_init does for VALUES */
  double lo = alpha[0], hi = alpha[0], G = 0.0;
  for (int i = 1; i < n; i++) {
    lo = fmin(lo, alpha[i]);
    hi = fmax(hi, alpha[i]);
  }
  for (int i = 0; i < n; i++) {
    double ai = alpha[i] - lo, bi = (hi - lo) - ai;
    G += fmax(0.0, x - 1.0 - ai) - fmax(0.0, -x - 1.0 - bi);
  }
  return G;
}

/* The kinks of G ascending in x, as a virtual array (no extra storage):
 * exact: -(1+an[nkn-1]) .. -(1+an[0]) = -1, 1 = 1+ap[0] .. 1+ap[nkp-1];
 * approximate: -(1+span_n), -1, 1, 1+span_p (a zero span adds no kink). */
static int kink_count(const dtSplineG *g) {
  if (g->kind == DT_G_EXACT) return g->nkn + g->nkp;
  if (g->kind == DT_G_APPROX) return 2 + (g->span_n > 0.0) + (g->span_p > 0.0);
  return 0;
}

static double kink_at(const dtSplineG *g, int i) {
  if (g->kind == DT_G_EXACT) return i < g->nkn ? -(1.0 + g->an[g->nkn - 1 - i]) : 1.0 + g->ap[i - g->nkn];
  if (g->span_n > 0.0) {
    if (i == 0) return -(1.0 + g->span_n);
    i--;
  }
  return i == 0 ? -1.0 : i == 1 ? 1.0 : 1.0 + g->span_p;
}

void dt_spline_g_bracket(const dtSplineG *g, double x, double dir, double *lo, double *hi) {
  int K = kink_count(g);
  if (isnan(x)) {
    *lo = *hi = NAN;
    return;
  }
  /* cnt = number of kinks <= x, by binary search over the virtual array */
  int l = 0, r = K;
  while (l < r) {
    int mid = l + (r - l) / 2;
    if (kink_at(g, mid) <= x)
      l = mid + 1;
    else
      r = mid;
  }
  int below = l - 1, above = l, on = -1;
  double tol = 1e-12 * (1.0 + fabs(x));
  if (below >= 0 && x - kink_at(g, below) <= tol)
    on = below;
  else if (above < K && kink_at(g, above) - x <= tol)
    on = above;
  if (on >= 0) {
    /* on a kink: dir picks the side; dir == 0 keeps the bracket strict */
    below = dir > 0.0 ? on : on - 1;
    above = dir < 0.0 ? on : on + 1;
  }
  *lo = below >= 0 ? kink_at(g, below) : -HUGE_VAL;
  *hi = above < K ? kink_at(g, above) : HUGE_VAL;
}
