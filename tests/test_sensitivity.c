/* dtsim tests: the study's statistics against analytic values: Sobol
 * first-order and total indices (Saltelli rows) of the Ishigami function,
 * Spearman's rho of a bivariate normal (6/pi asin(rho/2)), the designs
 * (Latin hypercube strata, per-row streams, Sobol points), the inverse
 * CDFs of the distributions. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>
#include <gsl/gsl_cdf.h>
#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>

#include "analysis/dt_rainflow.h"
#include "analysis/dt_study.h"

/* Ishigami, a = 7, b = 0.1, x uniform on [-pi, pi]^3 */
static double ishigami(const double *x) {
  return sin(x[0]) + 7 * pow(sin(x[1]), 2) + 0.1 * pow(x[2], 4) * sin(x[0]);
}

static void ishigami_exact(double s1[3], double st[3]) {
  const double a = 7, b = 0.1, p4 = pow(M_PI, 4), p8 = pow(M_PI, 8);
  double V1 = 0.5 * pow(1 + b * p4 / 5, 2), V2 = a * a / 8, V13 = b * b * p8 * 8.0 / 225.0;
  double V = V1 + V2 + V13;
  s1[0] = V1 / V, s1[1] = V2 / V, s1[2] = 0;
  st[0] = (V1 + V13) / V, st[1] = V2 / V, st[2] = V13 / V;
}

/* Saltelli rows from an n x 6 design: A = columns 0-2, B = 3-5. */
static double *saltelli_rows(const double *U, long n) {
  const int d = 3;
  double *f = malloc((size_t)n * (d + 2) * sizeof *f);
  for (long j = 0; j < n; j++) {
    const double *u = U + j * 2 * d;
    for (int k = 0; k < d + 2; k++) {
      double x[3];
      for (int i = 0; i < d; i++) {
        int fromB = k == 1 || k == 2 + i;
        x[i] = -M_PI + 2 * M_PI * u[fromB ? d + i : i];
      }
      f[j * (d + 2) + k] = ishigami(x);
    }
  }
  return f;
}

static void check_ishigami(int sampling, long n, double tol) {
  double *U = malloc((size_t)n * 6 * sizeof *U);
  dtError err;
  assert_int_equal(dt_design_matrix(sampling, n, 6, 42, U, &err), 0);
  double *f = saltelli_rows(U, n);
  dtSensIndex ix[3];
  assert_int_equal(dt_sobol_indices(f, n, 3, 300, 9, ix), n);
  double s1[3], st[3];
  ishigami_exact(s1, st);
  for (int i = 0; i < 3; i++) {
    assert_float_equal(ix[i].s1, s1[i], tol);
    assert_float_equal(ix[i].st, st[i], tol);
    assert_true(ix[i].s1_lo <= ix[i].s1 && ix[i].s1 <= ix[i].s1_hi);
    assert_true(ix[i].st_lo <= ix[i].st && ix[i].st <= ix[i].st_hi);
    /* the 95 % interval of a random design holds the truth (with a little slack) */
    if (sampling == DT_SAMPLING_MC) {
      assert_true(ix[i].s1_lo - 0.01 <= s1[i] && s1[i] <= ix[i].s1_hi + 0.01);
      assert_true(ix[i].st_lo - 0.01 <= st[i] && st[i] <= ix[i].st_hi + 0.01);
    }
  }
  free(f);
  free(U);
}

static void test_ishigami_sobol(void **state) {
  (void)state;
  check_ishigami(DT_SAMPLING_SOBOL, 8192, 0.02);
  check_ishigami(DT_SAMPLING_MC, 20000, 0.04);
}

/* a failed row drops its group, nothing else */
static void test_failed_rows(void **state) {
  (void)state;
  long n = 2048;
  double *U = malloc((size_t)n * 6 * sizeof *U);
  dtError err;
  assert_int_equal(dt_design_matrix(DT_SAMPLING_SOBOL, n, 6, 1, U, &err), 0);
  double *f = saltelli_rows(U, n);
  f[3 * 5 + 2] = NAN;
  f[100 * 5 + 0] = NAN;
  dtSensIndex ix[3];
  assert_int_equal(dt_sobol_indices(f, n, 3, 0, 1, ix), n - 2);
  assert_true(isfinite(ix[0].s1) && isnan(ix[0].s1_lo));
  free(f);
  free(U);
}

static void test_spearman(void **state) {
  (void)state;
  const long n = 20000;
  const double rho = 0.5;
  double *x = malloc(n * sizeof *x), *y = malloc(n * sizeof *y), *z = malloc(n * sizeof *z);
  gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
  gsl_rng_set(r, 5);
  for (long i = 0; i < n; i++) {
    double a = gsl_ran_ugaussian(r), b = gsl_ran_ugaussian(r);
    x[i] = a;
    y[i] = rho * a + sqrt(1 - rho * rho) * b;
    z[i] = exp(-3 * a); /* monotone decreasing: rho_s = -1 */
  }
  assert_float_equal(dt_spearman(x, y, n), 6 / M_PI * asin(rho / 2), 0.02);
  assert_float_equal(dt_spearman(x, z, n), -1, 1e-12);
  double t1[6] = {1, 2, 2, 3, 4, 4}, t2[6] = {10, 20, 20, 30, 40, 40};
  assert_float_equal(dt_spearman(t1, t2, 6), 1, 1e-12); /* ties: mean ranks */
  double c[4] = {1, 1, 1, 1};
  assert_true(isnan(dt_spearman(c, t1, 4)));
  gsl_rng_free(r);
  free(x);
  free(y);
  free(z);
}

static void test_designs(void **state) {
  (void)state;
  const long n = 64;
  const int d = 3;
  double *U = malloc(n * d * sizeof *U), *V = malloc(2 * n * d * sizeof *V);
  dtError err;
  /* Latin hypercube: every stratum of 1/n once per dimension */
  assert_int_equal(dt_design_matrix(DT_SAMPLING_LHS, n, d, 3, U, &err), 0);
  for (int k = 0; k < d; k++) {
    int seen[64] = {0};
    for (long i = 0; i < n; i++) {
      double u = U[i * d + k];
      assert_true(u > 0 && u < 1);
      seen[(int)(u * n)]++;
    }
    for (int b = 0; b < 64; b++) assert_int_equal(seen[b], 1);
  }
  /* Monte Carlo: row i from its own stream, whatever n; the seed matters */
  assert_int_equal(dt_design_matrix(DT_SAMPLING_MC, n, d, 3, U, &err), 0);
  assert_int_equal(dt_design_matrix(DT_SAMPLING_MC, 2 * n, d, 3, V, &err), 0);
  assert_memory_equal(U, V, n * d * sizeof *U);
  assert_int_equal(dt_design_matrix(DT_SAMPLING_MC, n, d, 4, V, &err), 0);
  assert_true(memcmp(U, V, n * d * sizeof *U) != 0);
  /* Sobol: GSL's first point is (0.5, 0.5, 0.5), then (0.75, 0.25, 0.25) */
  assert_int_equal(dt_design_matrix(DT_SAMPLING_SOBOL, n, d, 3, U, &err), 0);
  for (int k = 0; k < d; k++) assert_float_equal(U[k], 0.5, 0);
  assert_float_equal(U[d], 0.75, 0);
  assert_float_equal(U[d + 1], 0.25, 0);
  assert_int_equal(dt_design_matrix(DT_SAMPLING_SOBOL, 4, 41, 3, V, &err), DT_ERR_INPUT);
  assert_non_null(strstr(err.msg, "40"));
  free(U);
  free(V);
}

static void test_quantiles(void **state) {
  (void)state;
  dtStudyParam p = {.dist = DT_DIST_NORMAL, .mean = 10, .sd = 2};
  assert_float_equal(dt_study_quantile(&p, 0.5), 10, 1e-12);
  assert_float_equal(dt_study_quantile(&p, 0.8413447460685429), 12, 1e-9);
  p = (dtStudyParam){.dist = DT_DIST_UNIFORM, .lo = 1, .hi = 3};
  assert_float_equal(dt_study_quantile(&p, 0.25), 1.5, 1e-15);
  p = (dtStudyParam){.dist = DT_DIST_TRUNCNORM, .mean = 0, .sd = 1, .lo = -0.5, .hi = 2};
  for (int i = 1; i < 100; i++) {
    double x = dt_study_quantile(&p, i / 100.0);
    assert_true(x >= -0.5 && x <= 2);
  }
  /* the median of N(0,1) on [-0.5, 2]: Phi^-1((Phi(-0.5) + Phi(2)) / 2) */
  assert_float_equal(dt_study_quantile(&p, 0.5),
                     gsl_cdf_ugaussian_Pinv((gsl_cdf_ugaussian_P(-0.5) + gsl_cdf_ugaussian_P(2)) / 2), 1e-12);
  assert_float_equal(dt_study_quantile(&p, 0.5), 0.36620, 1e-5);
  /* far in the upper tail, N(0,1) on [10, 11]: P(10) and P(11) are both 1 in
   * double, the upper tail probabilities Q are not; the median solves
   * Q(x) = (Q(10) + Q(11)) / 2 (x = 10.068409..., by bisection of erfc) */
  p = (dtStudyParam){.dist = DT_DIST_TRUNCNORM, .mean = 0, .sd = 1, .lo = 10, .hi = 11};
  double med = dt_study_quantile(&p, 0.5);
  assert_true(med > 10 && med < 11);
  assert_float_equal(gsl_cdf_ugaussian_Q(med) / ((gsl_cdf_ugaussian_Q(10) + gsl_cdf_ugaussian_Q(11)) / 2), 1,
                     1e-9);
  assert_float_equal(med, 10.0684094, 1e-6);
  assert_true(dt_study_quantile(&p, 0.01) > 10 && dt_study_quantile(&p, 0.01) < med);
  /* the same interval mirrored below the mean */
  p = (dtStudyParam){.dist = DT_DIST_TRUNCNORM, .mean = 0, .sd = 1, .lo = -11, .hi = -10};
  assert_float_equal(dt_study_quantile(&p, 0.5), -med, 1e-9);
  assert_float_equal(dt_study_truncnorm_mass(&p), gsl_cdf_ugaussian_Q(10) - gsl_cdf_ugaussian_Q(11), 1e-35);
  p = (dtStudyParam){.dist = DT_DIST_TRUNCNORM, .mean = 0, .sd = 1, .lo = 300, .hi = 400};
  assert_true(dt_study_truncnorm_mass(&p) == 0);
  double g[3] = {1, 2, 3};
  p = (dtStudyParam){.dist = DT_DIST_GRID, .nval = 3, .val = g};
  assert_float_equal(dt_study_quantile(&p, 0.1), 1, 0);
  assert_float_equal(dt_study_quantile(&p, 0.5), 2, 0);
  assert_float_equal(dt_study_quantile(&p, 0.99), 3, 0);
  assert_int_not_equal(dt_study_stream(1, 2, 3, 4), dt_study_stream(1, 2, 3, 5));
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_ishigami_sobol), cmocka_unit_test(test_failed_rows),
      cmocka_unit_test(test_spearman),       cmocka_unit_test(test_designs),
      cmocka_unit_test(test_quantiles),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
