/* dtsim tests: rainflow counting against the worked example of ASTM
 * E1049-85 (Fig. 6 / Table 4: history -2, 1, -3, 5, -1, 3, -4, 4, -2 gives
 * ranges 3 x 0.5, 4 x 1.5, 6 x 0.5, 8 x 1.0, 9 x 0.5), reversals, Miner's
 * damage worked by hand, window statistics. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdlib.h>

#include <cmocka.h>

#include "analysis/dt_rainflow.h"

static const double astm[] = {-2, 1, -3, 5, -1, 3, -4, 4, -2};

/* total count per range 0..10 */
static void count_by_range(const dtRfCycle *c, long n, double *by) {
  for (int r = 0; r <= 10; r++) by[r] = 0;
  for (long i = 0; i < n; i++) {
    int r = (int)lround(c[i].range);
    assert_true(fabs(c[i].range - r) < 1e-12);
    assert_true(r >= 0 && r <= 10);
    by[r] += c[i].count;
  }
}

static void test_astm_example(void **state) {
  (void)state;
  dtRfCycle *c;
  long n;
  dtError err;
  assert_int_equal(dt_rainflow(astm, 9, 1, &c, &n, &err), 0);
  double by[11];
  count_by_range(c, n, by);
  const double want[11] = {0, 0, 0, 0.5, 1.5, 0, 0.5, 0, 1.0, 0.5, 0};
  for (int r = 0; r <= 10; r++) assert_float_equal(by[r], want[r], 0);
  /* the full cycle is E-F (-1, 3): mean 1 */
  int full = 0;
  for (long i = 0; i < n; i++)
    if (c[i].count == 1.0) {
      full++;
      assert_float_equal(c[i].range, 4, 0);
      assert_float_equal(c[i].mean, 1, 0);
    }
  assert_int_equal(full, 1);
  free(c);
}

/* the same history sampled finely (points between the reversals, a plateau)
 * counts the same: only reversals matter */
static void test_sampled_history(void **state) {
  (void)state;
  double x[200];
  long k = 0;
  for (int i = 0; i + 1 < 9; i++)
    for (int s = 0; s < 10; s++) x[k++] = astm[i] + (astm[i + 1] - astm[i]) * s / 10.0;
  x[k++] = -2;
  x[k++] = -2; /* a plateau at the end */
  double *rv = malloc((size_t)k * sizeof *rv);
  long nr = dt_reversals(x, k, 1, rv);
  assert_int_equal(nr, 9);
  for (int i = 0; i < 9; i++) assert_float_equal(rv[i], astm[i], 1e-12);
  free(rv);
  /* strided: the column of a row-major table */
  double t2[18];
  for (int i = 0; i < 9; i++) t2[2 * i] = i, t2[2 * i + 1] = astm[i];
  dtRfCycle *c;
  long n;
  dtError err;
  assert_int_equal(dt_rainflow(t2 + 1, 9, 2, &c, &n, &err), 0);
  double by[11];
  count_by_range(c, n, by);
  assert_float_equal(by[4], 1.5, 0);
  assert_float_equal(by[9], 0.5, 0);
  free(c);
  double bad[3] = {0, NAN, 1};
  assert_int_equal(dt_rainflow(bad, 3, 1, &c, &n, &err), DT_ERR_INPUT);
}

/* D = sum n_i (S_i / S_ref)^m / N_ref by hand for the ASTM cycles, m = 3,
 * N_ref = 1000, S_ref = 10: (0.5 27 + 1.5 64 + 0.5 216 + 1 512 + 0.5 729) / 1e6
 * = 1.094e-3 with S the range, 1/8 of it with S the amplitude. */
static void test_miner(void **state) {
  (void)state;
  dtRfCycle *c;
  long n;
  dtError err;
  assert_int_equal(dt_rainflow(astm, 9, 1, &c, &n, &err), 0);
  assert_float_equal(dt_miner_damage(c, n, 3, 1000, 10, 0), 1.094e-3, 1e-15);
  assert_float_equal(dt_miner_damage(c, n, 3, 1000, 10, 1), 1.094e-3 / 8, 1e-15);
  free(c);
  /* constant amplitude: 1000 cycles of amplitude S_ref are 1000 / N_ref */
  double *x = malloc(2002 * sizeof *x);
  for (int i = 0; i < 2002; i++) x[i] = i % 2 ? 300 : -300;
  assert_int_equal(dt_rainflow(x, 2002, 1, &c, &n, &err), 0);
  double d = dt_miner_damage(c, n, 6, 1e6, 300, 1);
  /* 2001 ranges of 600: 1000 full cycles and one half cycle */
  assert_float_equal(d, 1000.5 / 1e6, 1e-15);
  free(c);
  free(x);
}

static void test_window_stats(void **state) {
  (void)state;
  /* time, x: x = t - 2 on t = 0..4 */
  double v[10];
  for (int i = 0; i < 5; i++) v[2 * i] = i, v[2 * i + 1] = i - 2.0;
  long i0, i1;
  assert_int_equal(dt_window_rows(v, 5, 2, 1, 3, &i0, &i1), 3);
  assert_int_equal(i0, 1);
  assert_int_equal(i1, 4);
  assert_float_equal(dt_stat_rows(v, 2, 1, i0, i1, DT_STAT_ABS_MAX), 1, 0);
  assert_float_equal(dt_stat_rows(v, 2, 1, 0, 5, DT_STAT_ABS_MAX), 2, 0);
  assert_float_equal(dt_stat_rows(v, 2, 1, 0, 5, DT_STAT_MIN), -2, 0);
  assert_float_equal(dt_stat_rows(v, 2, 1, 0, 5, DT_STAT_P2P), 4, 0);
  assert_float_equal(dt_stat_rows(v, 2, 1, 0, 5, DT_STAT_MEAN), 0, 0);
  assert_float_equal(dt_stat_rows(v, 2, 1, 0, 5, DT_STAT_RMS), sqrt(2.0), 1e-15);
  assert_true(isnan(dt_stat_rows(v, 2, 1, 2, 2, DT_STAT_MAX)));
  assert_int_equal(dt_stat_parse("p2p"), DT_STAT_P2P);
  assert_int_equal(dt_stat_parse("peak"), -1);
  double q[5] = {5, 1, 4, 2, 3};
  assert_float_equal(dt_quantile(q, 5, 0.5), 3, 0);
  assert_float_equal(dt_quantile(q, 5, 0.25), 2, 0);
  assert_float_equal(dt_quantile(q, 5, 0.95), 4.8, 1e-12);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_astm_example),
      cmocka_unit_test(test_sampled_history),
      cmocka_unit_test(test_miner),
      cmocka_unit_test(test_window_stats),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
