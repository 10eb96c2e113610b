/* Tests of the spline-joint displacement function G (Kahraman 2001, eq. 9b
 * exact, eq. 10-13 approximate), elements/spline_g.c. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "elements/spline_g.h"

/* deterministic xorshift generator, so failures are reproducible */
static double urand(uint64_t *st) {
  *st ^= *st << 13;
  *st ^= *st >> 7;
  *st ^= *st << 17;
  return (double)(*st >> 11) / 9007199254740992.0;
}

static void init_ok(dtSplineG *g, int n, dtGKind kind, dtSpacingKind se, double step, const double *vals,
                    int m) {
  dtError err;
  memset(&err, 0, sizeof err);
  int rc = dt_spline_g_init(g, n, kind, se, step, vals, m, &err);
  if (rc != 0) print_message("init failed: %s\n", err.msg);
  assert_int_equal(rc, 0);
}

/* eq. (13), n teeth, linear pattern alpha_i = (i-1)*al */
static double eq13(int n, double al, double x) {
  double ax = fabs(x), sgn = x < 0 ? -1.0 : 1.0, e = ax - 1.0;
  if (ax < 1.0) return 0.0;
  if (ax >= (n - 1) * al + 1.0) return sgn * (n * e - n * (n + 1) * al / 2.0 + n * al);
  return sgn * (e * e / (2.0 * al) + e / 2.0);
}

static void test_figure6_exact_values(void **state) {
  (void)state;
  dtSplineG g;
  init_ok(&g, 5, DT_G_EXACT, DT_SE_LINEAR, 0.5, NULL, 0);
  assert_float_equal(dt_spline_g_eval(&g, 1.25, NULL), 0.25, 1e-14);
  assert_float_equal(dt_spline_g_eval(&g, 2.0, NULL), 1.5, 1e-14);
  assert_float_equal(dt_spline_g_eval(&g, 3.0, NULL), 5.0, 1e-14);
  assert_float_equal(dt_spline_g_eval(&g, 0.5, NULL), 0.0, 0.0);
  assert_float_equal(dt_spline_g_eval(&g, -2.0, NULL), -1.5, 1e-14);
  /* full contact: n(x-1) - sum alpha = 5*3 - 5 */
  assert_float_equal(dt_spline_g_eval(&g, 4.0, NULL), 10.0, 1e-13);
  dt_spline_g_free(&g);
}

static void check_odd(const dtSplineG *g, double xmax) {
  for (int i = 0; i <= 2000; i++) {
    double x = xmax * i / 2000.0, d1, d2;
    double gp = dt_spline_g_eval(g, x, &d1), gm = dt_spline_g_eval(g, -x, &d2);
    assert_float_equal(gm, -gp, 1e-12 * (1.0 + fabs(gp)));
  }
}

static void test_odd_symmetry(void **state) {
  (void)state;
  /* symmetric under alpha -> max alpha - alpha */
  const double sym[5] = {0.0, 1.7, 0.3, 2.0, 1.0};
  for (int kind = DT_G_EXACT; kind <= DT_G_APPROX; kind++) {
    dtSplineG g;
    init_ok(&g, 5, (dtGKind)kind, DT_SE_LINEAR, 0.5, NULL, 0);
    check_odd(&g, 5.0);
    dt_spline_g_free(&g);
    init_ok(&g, 7, (dtGKind)kind, DT_SE_NONE, 0.0, NULL, 0);
    check_odd(&g, 5.0);
    dt_spline_g_free(&g);
    init_ok(&g, 5, (dtGKind)kind, DT_SE_VALUES, 0.0, sym, 5);
    check_odd(&g, 5.0);
    dt_spline_g_free(&g);
  }
}

static void test_exact_equals_approx_outside(void **state) {
  (void)state;
  const int ns[3] = {2, 5, 17};
  for (int c = 0; c < 3; c++) {
    int n = ns[c];
    double al = 0.5, edge = 1.0 + (n - 1) * al;
    dtSplineG ge, ga;
    init_ok(&ge, n, DT_G_EXACT, DT_SE_LINEAR, al, NULL, 0);
    init_ok(&ga, n, DT_G_APPROX, DT_SE_LINEAR, al, NULL, 0);
    for (int i = 0; i <= 400; i++) {
      double x = -1.0 + 2.0 * i / 400.0; /* backlash, both exactly 0 */
      if (fabs(x) < 1.0) {
        assert_true(dt_spline_g_eval(&ge, x, NULL) == 0.0);
        assert_true(dt_spline_g_eval(&ga, x, NULL) == 0.0);
      }
      double y = edge + 3.0 * i / 400.0; /* full contact */
      for (int s = -1; s <= 1; s += 2) {
        double e = dt_spline_g_eval(&ge, s * y, NULL), a = dt_spline_g_eval(&ga, s * y, NULL);
        assert_float_equal(e, a, 1e-12 * (1.0 + fabs(e)));
      }
    }
    dt_spline_g_free(&ge);
    dt_spline_g_free(&ga);
  }
}

/* max |exact - approx| over 1 < |x| < 1 + (n-1)alpha, sampled on a grid that
 * contains every segment midpoint (where the maximum sits). */
static double max_diff_linear(int n, double al) {
  dtSplineG ge, ga;
  init_ok(&ge, n, DT_G_EXACT, DT_SE_LINEAR, al, NULL, 0);
  init_ok(&ga, n, DT_G_APPROX, DT_SE_LINEAR, al, NULL, 0);
  double md = 0.0;
  int per = 200, tot = per * (n - 1);
  for (int i = 0; i <= tot; i++) {
    double x = 1.0 + (n - 1) * al * i / tot;
    for (int s = -1; s <= 1; s += 2) {
      double d = dt_spline_g_eval(&ge, s * x, NULL) - dt_spline_g_eval(&ga, s * x, NULL);
      md = fmax(md, fabs(d));
    }
  }
  dt_spline_g_free(&ge);
  dt_spline_g_free(&ga);
  return md;
}

/* On segment k (width w = alpha) the exact slope is k and the Hazen slope runs
 * linearly from k-1/2 to k+1/2, so approx - exact = -t/2 + t^2/(2w), zero at
 * both ends and -w/8 at the midpoint: max |exact - approx| = alpha/8 exactly,
 * the same on every segment.  n = 5, alpha = 0.5 (Figure 6): 0.0625.  With the
 * total spread (n-1)alpha = 2 fixed it is 1/(4(n-1)): measured
 * 0.0625, 0.02777777778, 0.01315789474, 0.00641025641 for n = 5, 10, 20, 40. */
static void test_max_diff_and_convergence(void **state) {
  (void)state;
  assert_float_equal(max_diff_linear(5, 0.5), 0.0625, 1e-12);
  const int ns[4] = {5, 10, 20, 40};
  double prev = HUGE_VAL;
  for (int c = 0; c < 4; c++) {
    int n = ns[c];
    double al = 2.0 / (n - 1), md = max_diff_linear(n, al);
    print_message("n = %2d alpha = %.6f  max|exact-approx| = %.10g (alpha/8 = %.10g)\n", n, al, md, al / 8.0);
    assert_float_equal(md, al / 8.0, 1e-12);
    assert_true(md < prev);
    prev = md;
  }
}

static void test_fast_equals_sum(void **state) {
  (void)state;
  const int ns[5] = {1, 2, 7, 100, 1000};
  uint64_t st = 0x9E3779B97F4A7C15ULL;
  for (int c = 0; c < 5; c++) {
    int n = ns[c];
    double *al = malloc(sizeof *al * (size_t)n);
    assert_non_null(al);
    for (int dup = 0; dup < 2; dup++) {
      /* dup: values on a 0.25 grid so that many alphas coincide */
      for (int i = 0; i < n; i++) {
        double v = 0.3 + 3.0 * urand(&st);
        al[i] = dup ? 0.25 * floor(v / 0.25) : v;
      }
      if (n >= 7 && !dup) al[3] = al[5] = al[1];
      dtSplineG g;
      init_ok(&g, n, DT_G_EXACT, DT_SE_VALUES, 0.0, al, n);
      for (int k = 0; k < 3000; k++) {
        double x = -6.0 + 12.0 * urand(&st), d;
        double ref = dt_spline_g_exact_sum(n, al, x), v = dt_spline_g_eval(&g, x, &d);
        assert_float_equal(v, ref, 1e-10 * (1.0 + fabs(ref)));
        /* slope = integer number of teeth in contact (shifted alphas) */
        double lo = al[0], hi = al[0];
        for (int i = 1; i < n; i++) {
          lo = fmin(lo, al[i]);
          hi = fmax(hi, al[i]);
        }
        int r = 0;
        for (int i = 0; i < n; i++) {
          if (x > 0 && al[i] - lo <= x - 1.0) r++;
          if (x < 0 && (hi - al[i]) <= -x - 1.0) r++;
        }
        assert_true(d == (double)r);
      }
      dt_spline_g_free(&g);
    }
    free(al);
  }
}

static void check_fd_slope(const dtSplineG *g, uint64_t *st, double xr) {
  for (int k = 0; k < 2000; k++) {
    double x = -xr + 2.0 * xr * urand(st), lo, hi, d, h = 1e-6;
    dt_spline_g_bracket(g, x, 1.0, &lo, &hi);
    if (x - lo < 10 * h || hi - x < 10 * h) continue; /* too close to a kink */
    dt_spline_g_eval(g, x, &d);
    double fd = (dt_spline_g_eval(g, x + h, NULL) - dt_spline_g_eval(g, x - h, NULL)) / (2 * h);
    assert_float_equal(d, fd, 1e-6 * (1.0 + fabs(d)));
  }
}

static void test_slope_finite_difference(void **state) {
  (void)state;
  uint64_t st = 12345;
  double al[9];
  for (int i = 0; i < 9; i++) al[i] = 2.0 * urand(&st);
  for (int kind = DT_G_EXACT; kind <= DT_G_APPROX; kind++) {
    dtSplineG g;
    init_ok(&g, 5, (dtGKind)kind, DT_SE_LINEAR, 0.5, NULL, 0);
    check_fd_slope(&g, &st, 5.0);
    dt_spline_g_free(&g);
    init_ok(&g, 9, (dtGKind)kind, DT_SE_VALUES, 0.0, al, 9);
    check_fd_slope(&g, &st, 5.0);
    dt_spline_g_free(&g);
  }
  dtSplineG g;
  init_ok(&g, 40, DT_G_APPROX, DT_SE_SAMPLE, 0.0, al, 9);
  check_fd_slope(&g, &st, 5.0);
  dt_spline_g_free(&g);
}

static void test_bracket(void **state) {
  (void)state;
  uint64_t st = 777;
  double al[12], lo, hi, d0, d1, d2;
  for (int i = 0; i < 12; i++) al[i] = 0.5 * floor(6.0 * urand(&st)); /* duplicates */
  dtSplineG g;
  init_ok(&g, 12, DT_G_EXACT, DT_SE_VALUES, 0.0, al, 12);
  for (int k = 0; k < 3000; k++) {
    double x = -6.0 + 12.0 * urand(&st);
    dt_spline_g_bracket(&g, x, 1.0, &lo, &hi);
    assert_true(lo < x && x < hi);
    dt_spline_g_eval(&g, x, &d0);
    if (isfinite(lo)) {
      /* constant slope inside, a jump at lo */
      dt_spline_g_eval(&g, lo + 1e-9, &d1);
      dt_spline_g_eval(&g, lo - 1e-9, &d2);
      assert_true(d1 == d0 && d2 != d1);
    } else {
      assert_true(d0 == 12.0);
    }
    if (isfinite(hi)) {
      dt_spline_g_eval(&g, hi - 1e-9, &d1);
      dt_spline_g_eval(&g, hi + 1e-9, &d2);
      assert_true(d1 == d0 && d2 != d1);
    }
  }
  /* on a kink, dir picks the side of the bracket */
  dt_spline_g_bracket(&g, 1.0, 1.0, &lo, &hi);
  assert_true(lo == 1.0 && hi > 1.0);
  dt_spline_g_bracket(&g, 1.0, -1.0, &lo, &hi);
  assert_true(lo == -1.0 && hi == 1.0);
  dt_spline_g_free(&g);

  init_ok(&g, 5, DT_G_APPROX, DT_SE_LINEAR, 0.5, NULL, 0);
  dt_spline_g_bracket(&g, 2.0, 1.0, &lo, &hi);
  assert_true(lo == 1.0 && hi == 3.0);
  dt_spline_g_bracket(&g, 0.0, 1.0, &lo, &hi);
  assert_true(lo == -1.0 && hi == 1.0);
  dt_spline_g_bracket(&g, -3.0, 1.0, &lo, &hi);
  assert_true(lo == -3.0 && hi == -1.0);
  dt_spline_g_bracket(&g, -3.0, -1.0, &lo, &hi);
  assert_true(isinf(lo) && lo < 0 && hi == -3.0);
  dt_spline_g_bracket(&g, 10.0, 1.0, &lo, &hi);
  assert_true(lo == 3.0 && isinf(hi));
  dt_spline_g_free(&g);

  init_ok(&g, 5, DT_G_LINEAR, DT_SE_NONE, 0.0, NULL, 0);
  dt_spline_g_bracket(&g, 0.3, 1.0, &lo, &hi);
  assert_true(isinf(lo) && isinf(hi) && lo < 0 && hi > 0);
  dt_spline_g_free(&g);
}

/* The Hazen profile of the linear pattern is the straight line of eq. (11),
 * so G from tooth values (any order, any origin) is eq. (13). */
static void test_values_linear_is_eq13(void **state) {
  (void)state;
  const int n = 5;
  const double al = 0.5, vals[5] = {2.7, 0.7, 1.7, 1.2, 2.2}; /* 0.7 + (i-1)*0.5 */
  dtSplineG gv, gl;
  init_ok(&gv, n, DT_G_APPROX, DT_SE_VALUES, 0.0, vals, n);
  init_ok(&gl, n, DT_G_APPROX, DT_SE_LINEAR, al, NULL, 0);
  for (int i = 0; i <= 1600; i++) {
    double x = -4.0 + 8.0 * i / 1600.0, ref = eq13(n, al, x);
    assert_float_equal(dt_spline_g_eval(&gv, x, NULL), ref, 1e-12);
    assert_float_equal(dt_spline_g_eval(&gl, x, NULL), ref, 1e-12);
  }
  dt_spline_g_free(&gv);
  dt_spline_g_free(&gl);
}

/* Approximate G from random values: continuous, equal to exact G at every
 * kink 1 + alpha_(k) and beyond full contact; below it by at most w/8. */
static void test_values_approx_properties(void **state) {
  (void)state;
  uint64_t st = 4242;
  const int n = 30;
  double al[30], maxw = 0.0, s[30];
  for (int i = 0; i < n; i++) al[i] = 3.0 * urand(&st);
  al[7] = al[8]; /* a tie */
  dtSplineG ge, ga;
  init_ok(&ge, n, DT_G_EXACT, DT_SE_VALUES, 0.0, al, n);
  init_ok(&ga, n, DT_G_APPROX, DT_SE_VALUES, 0.0, al, n);
  memcpy(s, al, sizeof s);
  for (int i = 0; i < n; i++)
    for (int j = i + 1; j < n; j++)
      if (s[j] < s[i]) {
        double t = s[i];
        s[i] = s[j];
        s[j] = t;
      }
  for (int i = 0; i + 1 < n; i++) maxw = fmax(maxw, s[i + 1] - s[i]);
  for (int i = 0; i < n; i++) {
    double x = 1.0 + s[i] - s[0];
    assert_float_equal(dt_spline_g_eval(&ge, x, NULL), dt_spline_g_eval(&ga, x, NULL), 1e-11);
  }
  for (int i = 0; i <= 20000; i++) {
    double x = -6.0 + 12.0 * i / 20000.0;
    double e = dt_spline_g_eval(&ge, x, NULL), a = dt_spline_g_eval(&ga, x, NULL);
    assert_true(fabs(e - a) <= maxw / 8.0 + 1e-12);
    if (fabs(x) >= 1.0 + s[n - 1] - s[0]) assert_float_equal(e, a, 1e-11);
    /* continuity: no jump across the sampled points */
    double ah = dt_spline_g_eval(&ga, x + 1e-9, NULL);
    assert_true(fabs(ah - a) <= 1e-9 * n * 1.01);
  }
  dt_spline_g_free(&ge);
  dt_spline_g_free(&ga);
}

/* 8 of 40 teeth of a linear pattern inspected: fitted CDF -> approximate G. */
static double sample_max_err(const int *idx, int m, double *gerr_full) {
  const int n = 40;
  const double al = 2.0 / 39.0;
  double all[40], smp[40];
  for (int i = 0; i < n; i++) all[i] = i * al;
  for (int j = 0; j < m; j++) smp[j] = all[idx[j]];
  dtSplineG ge, gs;
  init_ok(&ge, n, DT_G_EXACT, DT_SE_VALUES, 0.0, all, n);
  init_ok(&gs, n, DT_G_APPROX, DT_SE_SAMPLE, 0.0, smp, m);
  double md = 0.0;
  for (int i = 0; i <= 8000; i++) {
    double x = -4.0 + 8.0 * i / 8000.0;
    md = fmax(md, fabs(dt_spline_g_eval(&ge, x, NULL) - dt_spline_g_eval(&gs, x, NULL)));
  }
  *gerr_full = fabs(dt_spline_g_eval(&ge, 4.0, NULL) - dt_spline_g_eval(&gs, 4.0, NULL));
  dt_spline_g_free(&ge);
  dt_spline_g_free(&gs);
  return md;
}

static void test_sample(void **state) {
  (void)state;
  /* every 5th tooth: the fitted CDF is the Hazen line of all 40 teeth, except
   * that it reaches 1 half a step past the last tooth; max error alpha/8 =
   * 1/156 = 0.00641 inside, 0.00641 in full contact (measured 0.006410256). */
  const int every5[8] = {2, 7, 12, 17, 22, 27, 32, 37};
  const int uneven[8] = {1, 4, 9, 15, 22, 26, 31, 38};
  double full, md = sample_max_err(every5, 8, &full);
  print_message("sample every 5th: max|exact-approx| = %.10g, at full contact %.10g\n", md, full);
  assert_true(md <= 0.0065 && full <= 0.0065);
  /* uneven sample (end gaps of 3 and 7 teeth): measured max 6.137 at full
   * contact on the back flank (front: 2.022), i.e. 7.7% of |G(-4)| = 80.  It is
   * the estimate of the largest tooth, F^-1(1 - 1/80) = 40.8 alpha against the
   * true 39 alpha, times n = 40: a sample cannot do better at the extremes.
   * Asserted: max <= 6.2 and <= 8% of max|G| on [-4, 4]. */
  md = sample_max_err(uneven, 8, &full);
  print_message("sample uneven:    max|exact-approx| = %.10g, at full contact %.10g\n", md, full);
  assert_true(md <= 6.2 && md <= 0.08 * 80.0 && full <= 6.2);
}

static void test_large_x_and_kinds(void **state) {
  (void)state;
  const double vals[4] = {0.4, 0.0, 1.1, 0.4};
  const double sum = 0.4 + 1.1 + 0.4, sump = 0.7 + 1.1 + 0.7 + 0.0; /* alpha' = 1.1 - alpha */
  for (int kind = DT_G_EXACT; kind <= DT_G_APPROX; kind++) {
    dtSplineG g;
    init_ok(&g, 4, (dtGKind)kind, DT_SE_VALUES, 0.0, vals, 4);
    assert_float_equal(dt_spline_g_eval(&g, 1e6, NULL), 4 * (1e6 - 1) - sum, 1e-8);
    assert_float_equal(dt_spline_g_eval(&g, -1e6, NULL), -(4 * (1e6 - 1) - sump), 1e-8);
    double d;
    dt_spline_g_eval(&g, 50.0, &d);
    assert_true(d == 4.0);
    dt_spline_g_free(&g);
  }
  for (int kind = DT_G_LINEAR; kind <= DT_G_RIGID; kind++) {
    dtSplineG g;
    double d;
    init_ok(&g, 6, (dtGKind)kind, DT_SE_LINEAR, 0.5, NULL, 0);
    assert_float_equal(dt_spline_g_eval(&g, 0.5, &d), 3.0, 1e-15);
    assert_true(d == 6.0);
    dt_spline_g_free(&g);
  }
  dtSplineG g;
  init_ok(&g, 1, DT_G_APPROX, DT_SE_LINEAR, 0.5, NULL, 0); /* one tooth: no spread */
  assert_float_equal(dt_spline_g_eval(&g, 3.0, NULL), 2.0, 1e-15);
  assert_float_equal(dt_spline_g_eval(&g, -3.0, NULL), -2.0, 1e-15);
  dt_spline_g_free(&g);
}

static void expect_err(int n, dtGKind kind, dtSpacingKind se, double step, const double *v, int m,
                       const char *needle) {
  dtSplineG g;
  dtError err;
  memset(&err, 0, sizeof err);
  int rc = dt_spline_g_init(&g, n, kind, se, step, v, m, &err);
  assert_int_equal(rc, DT_ERR_INPUT);
  assert_int_equal(err.code, DT_ERR_INPUT);
  if (!strstr(err.msg, needle)) print_message("message: %s\n", err.msg);
  assert_non_null(strstr(err.msg, needle));
  dt_spline_g_free(&g); /* safe after a failed init */
}

static void test_errors(void **state) {
  (void)state;
  double v[5] = {0.0, 0.1, 0.2, 0.3, 0.4};
  expect_err(0, DT_G_EXACT, DT_SE_NONE, 0.0, NULL, 0, "number of teeth");
  expect_err(100001, DT_G_APPROX, DT_SE_NONE, 0.0, NULL, 0, "out of range");
  expect_err(5, DT_G_EXACT, DT_SE_LINEAR, -0.1, NULL, 0, ">= 0");
  expect_err(5, DT_G_EXACT, DT_SE_LINEAR, NAN, NULL, 0, ">= 0");
  expect_err(5, DT_G_EXACT, DT_SE_VALUES, 0.0, v, 4, "n values");
  expect_err(5, DT_G_EXACT, DT_SE_SAMPLE, 0.0, v, 3, "approximate");
  expect_err(5, DT_G_EXACT, DT_SE_SAMPLE, 0.0, v, 3, "values: n");
  expect_err(5, DT_G_APPROX, DT_SE_SAMPLE, 0.0, v, 5, "m < n");
  expect_err(5, DT_G_APPROX, DT_SE_SAMPLE, 0.0, v, 1, "2 <= m");
  expect_err(5, DT_G_APPROX, DT_SE_VALUES, 0.0, NULL, 5, "no spacing-error values");
  v[2] = NAN;
  expect_err(5, DT_G_EXACT, DT_SE_VALUES, 0.0, v, 5, "finite");
  /* the largest n is accepted */
  dtSplineG g;
  init_ok(&g, 100000, DT_G_EXACT, DT_SE_LINEAR, 1e-4, NULL, 0);
  assert_float_equal(dt_spline_g_eval(&g, 1.5, NULL), dt_spline_g_eval(&g, 1.5, NULL), 0);
  dt_spline_g_free(&g);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_figure6_exact_values),
      cmocka_unit_test(test_odd_symmetry),
      cmocka_unit_test(test_exact_equals_approx_outside),
      cmocka_unit_test(test_max_diff_and_convergence),
      cmocka_unit_test(test_fast_equals_sum),
      cmocka_unit_test(test_slope_finite_difference),
      cmocka_unit_test(test_bracket),
      cmocka_unit_test(test_values_linear_is_eq13),
      cmocka_unit_test(test_values_approx_properties),
      cmocka_unit_test(test_sample),
      cmocka_unit_test(test_large_x_and_kinds),
      cmocka_unit_test(test_errors),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
