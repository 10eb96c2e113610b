/* What a record determines (analysis/dt_fit_profile.c, dt_fit_combo.c,
 * dt_fit_uncert.c): profile-likelihood intervals against the analytic ones
 * of a quadratic chi2 (a residual linear in the parameters, in the engine
 * and through a model whose outputs are affine in two load means); a model
 * in which only a ratio is identifiable (a harmonic torque on a free inertia:
 * the speed depends on amp/J alone): both factors flagged not determined,
 * the combination amp / J found with its interval; honest uncertainty: the
 * coverage of the 95 % profile interval over repeated noise seeds on white
 * noise and on a record with model error (an unmeasured coloured
 * disturbance), where the white-noise interval under-covers. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#define DT_TEST_NAME "test_profile.yaml"
#include "tests/dt_test_util.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "analysis/dt_fit.h"
#include "analysis/dt_fit_profile.h"
#include "models/dt_loader.h"
#include "models/dt_param.h"
#include "solver/dt_sim.h"

#define LEVEL95 3.841458820694124

static uint64_t rng_state = 0x2545F4914F6CDD1DULL;
static double grand(void) { return dt_test_grand(&rng_state); }

/* ------------------------------------------------ an analytic objective */

/* r = A theta - b (m x np, column major): chi2 exactly quadratic */
typedef struct {
  long m;
  int np;
  const double *A, *b;
  long calls;
} Lin;

static void lin_fn(void *ctx, int npt, const double *theta, double *const *r, int *ok) {
  Lin *L = ctx;
  for (int k = 0; k < npt; k++) {
    const double *th = theta + (size_t)k * (size_t)L->np;
    for (long i = 0; i < L->m; i++) {
      double v = -L->b[i];
      for (int a = 0; a < L->np; a++) v += L->A[(size_t)a * (size_t)L->m + (size_t)i] * th[a];
      r[k][i] = v;
    }
    ok[k] = 1;
  }
  __atomic_add_fetch(&L->calls, npt, __ATOMIC_RELAXED);
}

/* Least squares of the linear objective: estimate, chi2 and (A'A)^-1. */
static void lin_solve(const Lin *L, double *th, double *chi2, double C[2][2]) {
  double H[2][2] = {{0}}, g[2] = {0};
  for (int a = 0; a < 2; a++) {
    for (int c = 0; c < 2; c++)
      for (long i = 0; i < L->m; i++) H[a][c] += L->A[a * L->m + i] * L->A[c * L->m + i];
    for (long i = 0; i < L->m; i++) g[a] += L->A[a * L->m + i] * L->b[i];
  }
  double det = H[0][0] * H[1][1] - H[0][1] * H[1][0];
  C[0][0] = H[1][1] / det;
  C[1][1] = H[0][0] / det;
  C[0][1] = C[1][0] = -H[0][1] / det;
  th[0] = C[0][0] * g[0] + C[0][1] * g[1];
  th[1] = C[1][0] * g[0] + C[1][1] * g[1];
  *chi2 = 0;
  for (long i = 0; i < L->m; i++) {
    double v = L->A[i] * th[0] + L->A[L->m + i] * th[1] - L->b[i];
    *chi2 += v * v;
  }
}

static void test_profile_quadratic(void **state) {
  (void)state;
  enum { M = 400 };
  double *A = malloc(2 * M * sizeof *A), *b = malloc(M * sizeof *b);
  assert_non_null(A);
  assert_non_null(b);
  /* two correlated regressors (correlation about 0.9) */
  for (long i = 0; i < M; i++) {
    double t = (double)i / M;
    A[i] = sin(6 * t) + 0.3;
    A[M + i] = sin(6 * t + 0.45) + 0.1 * t;
    b[i] = 2.0 * A[i] - 1.5 * A[M + i] + 0.05 * grand();
  }
  /* unit noise scale: divide by 0.05 */
  for (long i = 0; i < 2 * M; i++) A[i] /= 0.05;
  for (long i = 0; i < M; i++) b[i] /= 0.05;
  Lin L = {.m = M, .np = 2, .A = A, .b = b};
  double th[2], chi2, C[2][2];
  lin_solve(&L, th, &chi2, C);
  dtFitParam par[2];
  dtError err;
  dt_error_clear(&err);
  /* `mean` is fitted on a linear scale: the profile walks in theta itself */
  assert_int_equal(dt_fit_param_init(&par[0], "loads.0.torque.mean", th[0], NULL, NULL, &err), 0);
  assert_int_equal(dt_fit_param_init(&par[1], "loads.1.torque.mean", th[1], NULL, NULL, &err), 0);
  for (int pass = 0; pass < 2; pass++) {
    /* pass 1: an honest factor of 2.5 widens the interval by sqrt(2.5) */
    double fac[2] = {pass ? 2.5 : 1.0, pass ? 2.5 : 1.0};
    dtProfileOptions po = {.factor = fac};
    dtProfileSet ps;
    assert_int_equal(dt_profile_run(lin_fn, &L, M, 2, par, th, chi2, NULL, NULL, NULL, 0, &po, &ps, &err), 0);
    assert_int_equal(ps.nprof, 2);
    for (int a = 0; a < 2; a++) {
      const dtProfile *p = dt_profile_of(&ps, a);
      assert_non_null(p);
      double half = sqrt(LEVEL95 * fac[a] * C[a][a]);
      print_message("param %d: %.6g, profile [%.8g, %.8g], analytic [%.8g, %.8g], %d points\n", a, th[a],
                    p->lo, p->hi, th[a] - half, th[a] + half, p->npt);
      assert_true(p->determined);
      /* exact for a quadratic chi2 (the others re-optimised: the marginal
       * variance C_aa, not the conditional 1/H_aa) */
      assert_true(fabs(p->lo - (th[a] - half)) < 1e-6 * half);
      assert_true(fabs(p->hi - (th[a] + half)) < 1e-6 * half);
      /* each side of a quadratic profile is found from one or two points */
      assert_true(p->npt <= 5);
    }
    assert_false(ps.improved);
    dt_profile_free(&ps);
  }
  /* a log-scale parameter on the same (in theta quadratic) objective: the
   * interpolation in the signed root is then approximate */
  dtFitParam pl[2];
  assert_int_equal(dt_fit_param_init(&pl[0], "sh.k", th[0], NULL, NULL, &err), 0);
  pl[1] = par[1];
  dtProfileSet ps;
  assert_int_equal(dt_profile_run(lin_fn, &L, M, 2, pl, th, chi2, NULL, NULL, NULL, 0, NULL, &ps, &err), 0);
  const dtProfile *p = dt_profile_of(&ps, 0);
  double half = sqrt(LEVEL95 * C[0][0]);
  print_message("log scale: profile [%.6g, %.6g], analytic [%.6g, %.6g]\n", p->lo, p->hi, th[0] - half,
                th[0] + half);
  assert_true(fabs(p->lo - (th[0] - half)) < 0.01 * half && fabs(p->hi - (th[0] + half)) < 0.01 * half);
  dt_profile_free(&ps);
  free(A);
  free(b);
}

/* ------------------------------------------------ models */

/* Simulate yaml and write the sensors with noise sigma[c] from row `from` on. */
static void record(const char *yaml, const char *csv, const double *sigma, double t_from) {
  dtModel *m = compile_yaml(yaml);
  dtError err;
  dt_error_clear(&err);
  dtData *d = dt_data_new(m, &err);
  assert_non_null(d);
  dtResult r;
  assert_int_equal(dt_simulate(m, d, NULL, &r, &err), 0);
  FILE *f = fopen(csv, "w");
  assert_non_null(f);
  fprintf(f, "time");
  for (int s = 0; s < m->nsensor; s++) fprintf(f, ",%s", m->sensor[s].name);
  fprintf(f, "\n");
  for (long i = 0; i < r.nrow; i++) {
    const double *row = r.v + (size_t)i * (size_t)r.ncol;
    if (row[0] < t_from - 1e-12) continue;
    fprintf(f, "%.10g", row[0]);
    for (int s = 0; s < m->nsensor; s++) fprintf(f, ",%.15g", row[1 + s] + sigma[s] * grand());
    fprintf(f, "\n");
  }
  fclose(f);
  dt_result_free(&r);
  dt_data_free(d);
  dt_model_free(m);
}

static dtRecording *load_rec(const char *csv, const dtModel *m) {
  dtError err;
  dt_error_clear(&err);
  dtRecording *rec = dt_recording_load(csv, m, NULL, 20, &err);
  if (!rec) fail_msg("%s: %s", csv, err.msg);
  return rec;
}

static void fit(const dtModel *m, const dtRecording *rec, int np, dtFitParam *par, const char *const *paths,
                const double *start, dtFitResult *res) {
  dtError err;
  dt_error_clear(&err);
  for (int a = 0; a < np; a++)
    assert_int_equal(dt_fit_param_init(&par[a], paths[a], start[a], NULL, NULL, &err), 0);
  dtFitOptions fo = {.nthreads = 2, .covariance = 1, .max_fev = 40};
  if (dt_fit_run(m, rec, np, par, &fo, res, &err)) fail_msg("fit: %s", err.msg);
}

/* Two inertias with dampers to ground and a soft shaft; the drive means M1
 * (on a) and M2 (on b) enter the outputs affinely: chi2 is quadratic. */
static const char *affine_yaml =
    "inertias: {a: {J: 0.05}, b: {J: 0.08}}\n"
    "elements:\n"
    "  sh: {type: shaft, from: a, to: b, k: 40.0, c: 0.05}\n"
    "  da: {type: damper, from: a, to: ground, c: 0.4}\n"
    "  db: {type: damper, from: b, to: ground, c: 0.3}\n"
    "loads:\n"
    "  - {on: a, torque: {mean: 2.0, harmonics: [{freq: 3.0, amp: 1.0, phase: 0.0}]}}\n"
    "  - {on: b, torque: {mean: -1.0, harmonics: [{freq: 7.0, amp: 1.0, phase: 0.3}]}}\n"
    "sensors:\n"
    "  wa: {quantity: speed, of: a}\n"
    "  T: {quantity: torque, of: sh}\n"
    "simulation: {t_end: 1.5, dt_out: 2.0e-3, rtol: 1.0e-11, atol: 1.0e-13}\n"
    "initial: {speed: 0.0}\n";

static void test_profile_model_affine(void **state) {
  (void)state;
  const double sig[2] = {0.02, 0.02};
  record(affine_yaml, "tprof_affine.csv", sig, 0);
  dtModel *m = compile_yaml(affine_yaml);
  dtRecording *rec = load_rec("tprof_affine.csv", m);
  const char *paths[2] = {"loads.0.torque.mean", "loads.1.torque.mean"};
  const double start[2] = {1.5, -0.5};
  dtFitParam par[2];
  dtFitResult res;
  fit(m, rec, 2, par, paths, start, &res);
  /* the analytic interval: the outputs are affine in (M1, M2), so three
   * simulations give the exact Jacobian of the residual */
  long nres = dt_fit_nres(rec, rec->n);
  double *r[3], th3[3][2] = {{0, 0}, {1, 0}, {0, 1}};
  double *y = malloc((size_t)rec->n * (size_t)rec->nch * sizeof *y);
  assert_non_null(y);
  for (int k = 0; k < 3; k++) {
    r[k] = malloc((size_t)nres * sizeof *r[k]);
    assert_non_null(r[k]);
    dtSimJob j = {.model = m, .np = 2, .par = par, .theta = th3[k], .rec = rec, .nrows = rec->n, .yhat = y};
    assert_int_equal(dt_sim_jobs(&j, 1, 1), 0);
    dt_fit_chi2(rec, y, 0, rec->n, r[k], NULL);
  }
  double H[2][2] = {{0}}, g[2] = {0};
  for (long i = 0; i < nres; i++) {
    double j0 = r[1][i] - r[0][i], j1 = r[2][i] - r[0][i];
    H[0][0] += j0 * j0;
    H[0][1] += j0 * j1;
    H[1][1] += j1 * j1;
    g[0] += j0 * r[0][i];
    g[1] += j1 * r[0][i];
  }
  H[1][0] = H[0][1];
  double det = H[0][0] * H[1][1] - H[0][1] * H[0][1];
  double C[2][2] = {{H[1][1] / det, -H[0][1] / det}, {-H[0][1] / det, H[0][0] / det}};
  double ls[2] = {-(C[0][0] * g[0] + C[0][1] * g[1]), -(C[1][0] * g[0] + C[1][1] * g[1])};
  print_message("fit %.6f %.6f, least squares %.6f %.6f, correlation %.3f, s2 %.3f, tau %.3f %.3f\n",
                res.theta[0], res.theta[1], ls[0], ls[1], C[0][1] / sqrt(C[0][0] * C[1][1]), res.unc.s2,
                res.unc.tau[0], res.unc.tau[1]);
  for (int a = 0; a < 2; a++) assert_true(fabs(res.theta[a] - ls[a]) < 1e-4 * sqrt(C[a][a]) + 1e-9);
  /* white noise at the estimated level: no correction applied */
  assert_int_equal(res.unc.s2_used, 0);
  dtError err;
  dt_error_clear(&err);
  dtFitOptions fo = {.nthreads = 2};
  double one[2] = {1, 1};
  dtProfileOptions po = {.factor = one};
  dtProfileSet ps;
  assert_int_equal(dt_fit_profile(m, rec, 2, par, &res, &fo, &po, &ps, &err), 0);
  for (int a = 0; a < 2; a++) {
    const dtProfile *p = dt_profile_of(&ps, a);
    double half = sqrt(LEVEL95 * C[a][a]);
    print_message("M%d: profile [%.7f, %.7f] (%d points, %ld simulations), analytic [%.7f, %.7f]\n", a + 1,
                  p->lo, p->hi, p->npt, p->nevals, ls[a] - half, ls[a] + half);
    assert_true(p->determined);
    assert_true(fabs(p->lo - (ls[a] - half)) < 2e-3 * half);
    assert_true(fabs(p->hi - (ls[a] + half)) < 2e-3 * half);
  }
  dt_profile_free(&ps);
  for (int k = 0; k < 3; k++) free(r[k]);
  free(y);
  dt_fit_result_free(&res);
  dt_recording_free(rec);
  dt_model_free(m);
  remove("tprof_affine.csv");
}

/* A harmonic torque on a free inertia: w = w0 + amp/(J 2 pi f) sin(2 pi f t):
 * only amp/J is in the record. */
static const char *ratio_yaml =
    "inertias: {a: {J: 0.1}}\n"
    "elements: {}\n"
    "loads:\n"
    "  - {on: a, torque: {mean: 0.0, harmonics: [{freq: 4.0, amp: 5.0, phase: 0.0}]}}\n"
    "sensors: {wa: {quantity: speed, of: a}, qa: {quantity: angle, of: a}}\n"
    "simulation: {t_end: 1.0, dt_out: 2.0e-3, rtol: 1.0e-10, atol: 1.0e-12}\n"
    "initial: {speed: 10.0}\n";

static void test_product_identifiable(void **state) {
  (void)state;
  const double sig[2] = {0.05, 0.002};
  record(ratio_yaml, "tprof_ratio.csv", sig, 0);
  dtModel *m = compile_yaml(ratio_yaml);
  dtRecording *rec = load_rec("tprof_ratio.csv", m);
  const char *paths[2] = {"loads.0.torque.harmonics.0.amp", "a.J"};
  const double start[2] = {3.0, 0.08};
  dtFitParam par[2];
  dtFitResult res;
  fit(m, rec, 2, par, paths, start, &res);
  double ratio = res.theta[0] / res.theta[1];
  print_message("amp %.4g, J %.4g, amp/J %.5g (true 50), se %.3g %.3g\n", res.theta[0], res.theta[1], ratio,
                res.se[0], res.se[1]);
  assert_true(fabs(ratio / 50 - 1) < 0.01);
  dtError err;
  dt_error_clear(&err);
  dtFitOptions fo = {.nthreads = 2};
  dtProfileSet ps;
  assert_int_equal(dt_fit_profile(m, rec, 2, par, &res, &fo, NULL, &ps, &err), 0);
  int und[2];
  for (int a = 0; a < 2; a++) {
    const dtProfile *p = dt_profile_of(&ps, a);
    char w[256];
    print_message("%s: %s (%d points)\n", paths[a], dt_profile_words(p, NULL, w, sizeof w), p->npt);
    /* flat along the ridge: open on both sides over the whole range (x100) */
    assert_false(p->determined);
    assert_true(p->lo_open && p->hi_open);
    assert_true(p->range_hi / p->range_lo > 1e3);
    und[a] = 1;
  }
  const char *names[2] = {"amp", "J"}, *units[2] = {"N.m", "kg.m2"};
  dtCombination cb[4];
  int nc = dt_fit_combinations(2, par, names, units, res.theta, res.jac, res.nobs, res.unc.factor, und, &ps,
                               0, cb, 4);
  assert_int_equal(nc, 1);
  print_message("combination %s = %.6g %s, 95 %% [%.6g, %.6g], confirmed %d, ridge spread %.2g\n", cb[0].expr,
                cb[0].value, cb[0].unit, cb[0].lo, cb[0].hi, cb[0].confirmed, cb[0].ridge_spread);
  assert_string_equal(cb[0].expr, "amp / J");
  assert_string_equal(cb[0].unit, "N.m/kg.m2");
  assert_true(fabs(cb[0].value / ratio - 1) < 1e-9);
  assert_true(cb[0].lo < 50 && cb[0].hi > 50 && cb[0].hi / cb[0].lo < 1.05);
  assert_true(cb[0].confirmed);
  dt_profile_free(&ps);
  dt_fit_result_free(&res);
  dt_recording_free(rec);
  dt_model_free(m);
  remove("tprof_ratio.csv");
}

/* ------------------------------------------------ coverage over seeds */

/* An inertia with a damper to ground driven by a known torque; the damper's
 * torque is measured.  With model error, an unmeasured coloured disturbance
 * torque (random sines, 2-30 Hz, a new draw per seed) acts too. */
static char *coverage_yaml(double c, int disturb, uint64_t *rs) {
  static const char head[] =
      "inertias: {a: {J: 0.05}}\n"
      "elements: {d: {type: damper, from: a, to: ground, c: %.17g}}\n"
      "loads:\n"
      "  - {on: a, torque: {mean: 0.0, harmonics: [{freq: 2.0, amp: 1.0, phase: 0.0},\n"
      "       {freq: 5.0, amp: 0.7, phase: 1.0}, {freq: 11.0, amp: 0.5, phase: 2.0}]}}\n";
  static const char tail[] =
      "sensors: {Td: {quantity: torque, of: d}}\n"
      "simulation: {t_end: 2.0, dt_out: 2.0e-3, rtol: 1.0e-8, atol: 1.0e-10}\n"
      "initial: {speed: 0.0}\n";
  size_t cap = 8192;
  char *y = malloc(cap);
  assert_non_null(y);
  int n = snprintf(y, cap, head, c);
  if (disturb) {
    n += snprintf(y + n, cap - (size_t)n, "  - {on: a, torque: {mean: 0.0, harmonics: [");
    for (int k = 0; k < 20; k++)
      n += snprintf(y + n, cap - (size_t)n, "%s{freq: %.6f, amp: %.6f, phase: %.6f}", k ? ", " : "",
                    2.0 + 28.0 * dt_test_urand(rs), 0.06 * dt_test_urand(rs), 2 * M_PI * dt_test_urand(rs));
    n += snprintf(y + n, cap - (size_t)n, "]}}\n");
  }
  snprintf(y + n, cap - (size_t)n, "%s", tail);
  return y;
}

/* Coverage of c_true by the 95 % profile interval (honest) and by the
 * white-noise Wald interval over nseed records. */
static void coverage(int disturb, int nseed, double *cov_profile, double *cov_white, double *factor) {
  const double c_true = 0.5, sig = 0.004;
  uint64_t rs = disturb ? 0x853C49E6748FEA9BULL : 0xDA3E39CB94B95BDBULL;
  char *nom = coverage_yaml(c_true, 0, &rs);
  dtModel *m = compile_yaml(nom);
  int inside = 0, inside_w = 0;
  double fsum = 0;
  for (int s = 0; s < nseed; s++) {
    char *ty = coverage_yaml(c_true, disturb, &rs);
    const double sg[1] = {sig};
    record(ty, "tprof_cov.csv", sg, 0);
    free(ty);
    dtRecording *rec = load_rec("tprof_cov.csv", m);
    const char *paths[1] = {"d.c"};
    const double start[1] = {0.4};
    dtFitParam par[1];
    dtFitResult res;
    fit(m, rec, 1, par, paths, start, &res);
    dtError err;
    dt_error_clear(&err);
    dtFitOptions fo = {.nthreads = 1};
    dtProfileSet ps;
    assert_int_equal(dt_fit_profile(m, rec, 1, par, &res, &fo, NULL, &ps, &err), 0);
    const dtProfile *p = dt_profile_of(&ps, 0);
    inside += p->determined && p->lo <= c_true && c_true <= p->hi;
    inside_w += fabs(res.theta[0] - c_true) <= 1.959964 * res.unc.se_white[0];
    fsum += res.unc.factor[0];
    dt_profile_free(&ps);
    dt_fit_result_free(&res);
    dt_recording_free(rec);
  }
  *cov_profile = (double)inside / nseed;
  *cov_white = (double)inside_w / nseed;
  *factor = fsum / nseed;
  free(nom);
  dt_model_free(m);
  remove("tprof_cov.csv");
}

static void test_coverage_white(void **state) {
  (void)state;
  double cp, cw, f;
  coverage(0, 200, &cp, &cw, &f);
  print_message("white noise: coverage %.3f (profile), %.3f (white Wald), mean factor %.3f\n", cp, cw, f);
  assert_true(cp >= 0.90 && cp <= 0.99);
  assert_true(f < 1.5);
}

static void test_coverage_model_error(void **state) {
  (void)state;
  double cp, cw, f;
  coverage(1, 200, &cp, &cw, &f);
  print_message("model error: coverage %.3f (profile, honest), %.3f (white Wald), mean factor %.3g\n", cp, cw,
                f);
  assert_true(cp >= 0.90 && cp <= 0.99);
  assert_true(cw < 0.5); /* the white-noise interval is far too narrow there */
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_profile_quadratic),    cmocka_unit_test(test_profile_model_affine),
      cmocka_unit_test(test_product_identifiable), cmocka_unit_test(test_coverage_white),
      cmocka_unit_test(test_coverage_model_error),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
