/* Fitting (analysis/dt_fit.c, analysis/dt_residual.c): the noise estimator
 * on white, signal-contaminated and quantised noise; parameter transforms;
 * recovery of known parameters from a synthetic recording (the model
 * simulated with changed parameters plus deterministic pseudo-noise) with
 * sane standard errors; the statistics; recordings that must be refused. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#define DT_TEST_NAME "test_fit.yaml"
#include "tests/dt_test_util.h"

#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "analysis/dt_fit.h"
#include "analysis/dt_residual.h"
#include "models/dt_loader.h"
#include "models/dt_param.h"
#include "solver/dt_sim.h"

/* ------------------------------------------------------------------ helpers */

/* The value of a parameter of the compiled model (fails the test when absent). */
static double param_value(const dtModel *m, const char *path) {
  dtParam h;
  dtError err;
  if (dt_param_find(m, path, &h, &err)) fail_msg("%s: %s", path, err.msg);
  return dt_param_get(m, &h);
}

/* Deterministic pseudo-noise (tests/dt_test_util.h), one sequence per file. */

static uint64_t rng_state = 88172645463325252ULL;
static double grand(void) { return dt_test_grand(&rng_state); }

/* Two inertias, a shaft, a damper to ground, a harmonic drive torque. */
static const char *small_yaml =
    "model: small\n"
    "inertias:\n"
    "  motor: {J: 0.02}\n"
    "  load:  {J: 0.1}\n"
    "elements:\n"
    "  sh:   {type: shaft, from: motor, to: load, k: 1.0e4, c: 3.0}\n"
    "  drag: {type: damper, from: load, to: ground, c: 0.2}\n"
    "loads:\n"
    "  - {on: motor, torque: {mean: 10.0, harmonics: [{freq: 25.0, amp: 5.0, phase: 0.0},\n"
    "                                                 {freq: 110.0, amp: 2.0, phase: 0.5}]}}\n"
    "sensors:\n"
    "  motor_speed: {quantity: speed, of: motor}\n"
    "  sh_torque:   {quantity: torque, of: sh}\n"
    "simulation: {t_end: 1.0, dt_out: 1.0e-3, rtol: 1.0e-8, atol: 1.0e-10}\n"
    "initial: {speed: 20.0}\n";

/* Simulate doc and write time + sensors with Gaussian noise sigma[c] to path. */
static void write_recording(const dtDoc *doc, const char *path, const double *sigma, double t_from) {
  dtModel *m = compile_doc(doc);
  dtError err;
  dt_error_clear(&err);
  dtData *d = dt_data_new(m, &err);
  assert_non_null(d);
  dtResult r;
  assert_int_equal(dt_simulate(m, d, NULL, &r, &err), 0);
  FILE *f = fopen(path, "w");
  assert_non_null(f);
  fprintf(f, "time");
  for (int s = 0; s < m->nsensor; s++) fprintf(f, ",%s", m->sensor[s].name);
  fprintf(f, "\n");
  for (long i = 0; i < r.nrow; i++) {
    const double *row = r.v + (size_t)i * (size_t)r.ncol;
    if (row[0] < t_from - 1e-12) continue;
    fprintf(f, "%.10g", row[0]);
    for (int s = 0; s < m->nsensor; s++) fprintf(f, ",%.12g", row[1 + s] + sigma[s] * grand());
    fprintf(f, "\n");
  }
  fclose(f);
  dt_result_free(&r);
  dt_data_free(d);
  dt_model_free(m);
}

static void write_text(const char *path, const char *text) {
  FILE *f = fopen(path, "w");
  assert_non_null(f);
  fputs(text, f);
  fclose(f);
}

/* ---------------------------------------------------- noise estimator */

static void test_noise_white(void **state) {
  (void)state;
  const long n = 10000;
  double *x = malloc((size_t)n * sizeof *x);
  assert_non_null(x);
  for (int trial = 0; trial < 5; trial++) {
    double sigma = 0.01 * pow(10.0, trial);
    for (long i = 0; i < n; i++) x[i] = sigma * grand();
    double q, s = dt_noise_sigma(x, n, 1, &q);
    assert_true(fabs(s / sigma - 1) < 0.10);
    assert_true(q == 0);
  }
  free(x);
}

static void test_noise_with_signal(void **state) {
  (void)state;
  /* a speed of 150 rad/s with a 60 Hz, 2 rad/s fluctuation sampled at 5 kHz,
   * a ramp and an impact-like kink: the estimate stays within 10 % */
  const long n = 10000;
  const double dt = 2e-4, sigma = 0.01;
  double *x = malloc((size_t)n * sizeof *x);
  assert_non_null(x);
  for (long i = 0; i < n; i++) {
    double t = (double)i * dt;
    x[i] = 150 + 5 * t + 2 * cos(2 * M_PI * 60 * t) + (t > 1.0 ? 0.5 * (t - 1.0) * 100 : 0) + sigma * grand();
  }
  double s = dt_noise_sigma(x, n, 1, NULL);
  assert_true(fabs(s / sigma - 1) < 0.10);
  /* strided access (row-major tables) */
  double *y = calloc((size_t)(3 * n), sizeof *y);
  assert_non_null(y);
  for (long i = 0; i < n; i++) y[3 * i + 1] = x[i];
  assert_true(fabs(dt_noise_sigma(y + 1, n, 3, NULL) - s) < 1e-15);
  free(y);
  free(x);
}

/* A signal with broadband high-frequency content (60 mesh-like lines over
 * the upper 60 % of the band, as a speed-modulated mesh gives) inflates the
 * estimate from the data alone; from the residual of a model that has them
 * it is the noise again. */
static void test_noise_refined(void **state) {
  (void)state;
  const long n = 8192;
  const double dt = 2e-4, sigma = 0.002;
  dtRecording r = {.n = n, .nch = 1};
  double *sig = malloc((size_t)n * sizeof *sig), *y = malloc((size_t)n * sizeof *y);
  double sg = 0, q = 0;
  assert_non_null(sig);
  assert_non_null(y);
  for (long i = 0; i < n; i++) {
    double t = (double)i * dt;
    sig[i] = 80 + 0.5 * cos(2 * M_PI * 37 * t);
    for (int k = 0; k < 60; k++) sig[i] += 0.0015 * cos(2 * M_PI * (1000.0 + 25.0 * k) * t + 0.7 * k * k);
    y[i] = sig[i] + sigma * grand();
  }
  r.y = y;
  r.sigma = &sg;
  r.qstep = &q;
  sg = dt_noise_sigma(y, n, 1, &q);
  double before;
  dt_recording_refine_sigma(&r, sig, n, &before);
  print_message("noise %.4g: from the data %.4g, from the residual %.4g\n", sigma, before, sg);
  assert_true(before > 1.5 * sigma);        /* the impacts inflate it */
  assert_true(fabs(sg / sigma - 1) < 0.05); /* the residual's is the noise */
  /* never raised: a worse model leaves the smaller estimate */
  double keep = sg;
  for (long i = 0; i < n; i++) sig[i] = 0;
  dt_recording_refine_sigma(&r, sig, n, NULL);
  assert_true(sg == keep);
  free(sig);
  free(y);
}

static void test_noise_quantised(void **state) {
  (void)state;
  const long n = 10000;
  double *x = malloc((size_t)n * sizeof *x);
  assert_non_null(x);
  /* fine quantiser (q = sigma): the error is sqrt(sigma^2 + q^2/12) */
  double sigma = 0.02, q = 0.02;
  for (long i = 0; i < n; i++) {
    double v = 100 + 3 * sin(2 * M_PI * (double)i / 2000.0) + sigma * grand();
    x[i] = q * nearbyint(v / q);
  }
  double qs, s = dt_noise_sigma(x, n, 1, &qs);
  double expect = sqrt(sigma * sigma + q * q / 12);
  assert_true(fabs(qs - q) < 1e-9);
  assert_true(fabs(s / expect - 1) < 0.15);
  /* coarse quantiser on a slow signal (a staircase): at least q/sqrt(12) */
  q = 0.5;
  for (long i = 0; i < n; i++) {
    double v = 100 + 3 * sin(2 * M_PI * (double)i / 5000.0) + 0.01 * grand();
    x[i] = q * nearbyint(v / q);
  }
  s = dt_noise_sigma(x, n, 1, &qs);
  assert_true(fabs(qs - q) < 1e-9);
  assert_true(s >= q / sqrt(12) * 0.999 && s < q);
  free(x);
}

static void test_stats_helpers(void **state) {
  (void)state;
  double v[7] = {5, 1, 4, 2, 3, 7, 6};
  assert_true(dt_median(v, 7) == 4);
  double w[4] = {4, 1, 3, 2};
  assert_true(dt_median(w, 4) == 2.5);
  /* chi-square tail: median of chi2(20) is about 19.34 */
  assert_true(fabs(dt_chi2_sf(19.337, 20) - 0.5) < 0.01);
  assert_true(dt_chi2_sf(50, 20) < 0.001);
  /* Welch PSD of a pure tone (on a bin): all of its power A^2/2 in the bins
   * around it (Hann: within one bin), at the right frequency */
  {
    double tone[4096], *ft, *pt;
    for (int i = 0; i < 4096; i++) tone[i] = 2.0 * cos(2 * M_PI * 125.0 * i * 1e-3);
    long nt = dt_psd_welch(tone, 4096, 1e-3, 512, &ft, &pt);
    assert_int_equal(nt, 257);
    double pw = 0, df = ft[1] - ft[0];
    long kmax = 0;
    for (long k = 0; k < nt; k++) {
      if (pt[k] > pt[kmax]) kmax = k;
      if (fabs(ft[k] - 125.0) <= 2 * df) pw += pt[k] * df;
    }
    assert_true(fabs(ft[kmax] - 125.0) < 1e-9);
    /* a density (Parseval): the bins around it integrate to A^2/2 = 2 */
    assert_true(fabs(pw / 2.0 - 1) < 1e-9);
    free(ft);
    free(pt);
  }
  /* Welch PSD of white noise: level 2 sigma^2 / fs */
  const long n = 16384;
  double *x = malloc((size_t)n * sizeof *x);
  assert_non_null(x);
  for (long i = 0; i < n; i++) x[i] = 0.5 * grand();
  double *f, *p;
  long nf = dt_psd_welch(x, n, 1e-3, 1024, &f, &p);
  assert_int_equal(nf, 513);
  double mean = 0;
  for (long k = 10; k < nf - 10; k++) mean += p[k];
  mean /= (double)(nf - 20);
  assert_true(fabs(mean / (2 * 0.25 / 1000.0) - 1) < 0.05);
  assert_true(fabs(f[512] - 500) < 1e-9);
  /* Ljung-Box: white passes, a random walk does not */
  double pv;
  dt_ljung_box(x, n, 20, &pv);
  assert_true(pv > 1e-3);
  for (long i = 1; i < n; i++) x[i] += 0.9 * x[i - 1];
  dt_ljung_box(x, n, 20, &pv);
  assert_true(pv < 1e-6);
  free(f);
  free(p);
  free(x);
}

static void test_transforms(void **state) {
  (void)state;
  dtError err;
  dtFitParam p;
  assert_int_equal(dt_fit_param_init(&p, "sh.k", 1e4, NULL, NULL, &err), 0);
  assert_int_equal(p.tr, DT_TR_LOG);
  assert_true(fabs(dt_fit_to_physical(&p, dt_fit_to_internal(&p, 3.3e4)) / 3.3e4 - 1) < 1e-12);
  assert_int_equal(dt_fit_param_init(&p, "m1.stiffness_variation.amplitude", 0, NULL, NULL, &err), 0);
  assert_int_equal(p.tr, DT_TR_LOGISTIC);
  assert_true(p.start > 0 && p.start < 0.95);
  assert_int_equal(dt_fit_param_init(&p, "loads.0.torque.harmonics.0.phase", 0.3, NULL, NULL, &err), 0);
  assert_int_equal(p.tr, DT_TR_ANGLE);
  assert_true(fabs(dt_fit_report_value(&p, 0.3 + 4 * M_PI) - 0.3) < 1e-12);
  double lo = 1e-6, hi = 1e-2;
  assert_int_equal(dt_fit_param_init(&p, "sp1.backlash", 2e-4, &lo, &hi, &err), 0);
  assert_int_equal(p.tr, DT_TR_LOGLOGISTIC);
  double x = dt_fit_to_internal(&p, 2e-4);
  assert_true(fabs(dt_fit_to_physical(&p, x) / 2e-4 - 1) < 1e-9);
  double h = 1e-6;
  double num = (dt_fit_to_physical(&p, x + h) - dt_fit_to_physical(&p, x - h)) / (2 * h);
  assert_true(fabs(num / dt_fit_dtheta_dx(&p, x) - 1) < 1e-6);
  assert_true(dt_fit_to_physical(&p, 50) <= hi && dt_fit_to_physical(&p, -50) >= lo);
  /* log scale needs a positive start */
  assert_int_equal(dt_fit_param_init(&p, "sp1.backlash", 0, NULL, NULL, &err), DT_ERR_INPUT);
  assert_non_null(strstr(err.msg, "start value > 0"));
}

/* ---------------------------------------------------- recovery */

static void test_fit_recovers(void **state) {
  (void)state;
  /* truth: k = 1.3e4 (nominal 1.0e4), drag c = 0.5 (nominal 0.2); the
   * recording starts at t = 0.2 s (after the run-up) */
  dtDoc *truth = parse_yaml(small_yaml);
  dtError err;
  dt_error_clear(&err);
  assert_int_equal(dt_doc_set_number(truth, "sh.k", 1.3e4, 0, &err), 0);
  assert_int_equal(dt_doc_set_number(truth, "drag.c", 0.5, 0, &err), 0);
  const double sig[2] = {0.01, 0.05};
  write_recording(truth, "test_fit_rec.csv", sig, 0.2);
  dt_doc_free(truth);

  dtDoc *doc = parse_yaml(small_yaml);
  dtModel *m = compile_doc(doc);
  dtRecording *rec = dt_recording_load("test_fit_rec.csv", m, doc, 20, &err);
  assert_non_null(rec);
  assert_int_equal(rec->nch, 2);
  assert_int_equal(rec->offset[0], 1); /* speed: an offset with a 20 ppm prior */
  assert_true(rec->tau[0] > 0 && isfinite(rec->tau[0]));
  assert_int_equal(rec->offset[1], 0); /* torque: compared as is */
  assert_true(rec->tau[1] == 0);
  assert_true(fabs(rec->t[0] - 0.2) < 1e-12);
  for (int c = 0; c < 2; c++) {
    print_message("sigma %d: %g (noise %g)\n", c, rec->sigma[c], sig[c]);
    assert_true(fabs(rec->sigma[c] / sig[c] - 1) < 0.15);
  }
  dtFitParam par[2];
  double v;
  v = param_value(m, "sh.k");
  assert_int_equal(dt_fit_param_init(&par[0], "sh.k", v, NULL, NULL, &err), 0);
  v = param_value(m, "drag.c");
  assert_int_equal(dt_fit_param_init(&par[1], "drag.c", v, NULL, NULL, &err), 0);
  dtFitOptions o = {.nthreads = 2, .covariance = 1};
  dtFitResult res;
  int rc = dt_fit_run(m, rec, 2, par, &o, &res, &err);
  if (rc) {
    char buf[2048];
    fail_msg("fit failed: %s", dt_error_format(&err, buf, sizeof buf));
  }
  const double truev[2] = {1.3e4, 0.5};
  for (int a = 0; a < 2; a++) {
    double e = res.theta[a] - truev[a];
    print_message("param %d: %.6g (true %.6g) se %.3g, s2 %.3f, nsim %ld, info %d\n", a, res.theta[a],
                  truev[a], res.se[a], res.s2, res.nsim, res.info);
    /* within 2 % and within 4 standard errors; the standard error is sane
     * (positive, below 5 % of the value) */
    assert_true(fabs(e) / truev[a] < 0.02);
    assert_true(res.se[a] > 0 && res.se[a] / truev[a] < 0.05);
    assert_true(fabs(e) < 4 * res.se[a]);
  }
  assert_true(fabs(res.corr[1]) <= 1.0 && fabs(res.corr[0] - 1) < 1e-9);
  /* at the optimum the residuals are the noise: chi2/(N-k) near 1 */
  assert_true(res.s2 > 0.7 && res.s2 < 1.3);
  assert_true(res.chi2 < 0.01 * res.chi2_start);
  assert_true(res.nrmse[0] < res.nrmse_start[0] && res.nrmse[1] < res.nrmse_start[1]);
  /* AIC/BIC from the log-likelihood */
  assert_int_equal(res.k, 2); /* the speed offset has a prior: marginalised, not counted */
  assert_true(fabs(res.aic - (2 * 2 - 2 * res.loglik)) < 1e-6);
  assert_true(fabs(res.bic - (2 * log((double)res.nobs) - 2 * res.loglik)) < 1e-6);
  assert_true(res.nsim > 3);
  /* determination: -+10 % of each parameter raises chi2 on both sides, by at
   * least what the standard error implies (a conditional change: the other
   * parameter held, so at least (0.1 theta / se)^2, up to the correlation) */
  double dc[4];
  long ns = dt_fit_determination(m, rec, 2, par, res.theta, 2, 0, rec->n, 0.1, 0.15, res.chi2, NULL, 2, dc);
  assert_int_equal(ns, 4);
  for (int a = 0; a < 2; a++) {
    double q = pow(0.1 * res.theta[a] / res.se[a], 2);
    print_message("param %d: dchi2 -10 %% %.1f, +10 %% %.1f, (0.1 theta/se)^2 %.1f\n", a, dc[2 * a],
                  dc[2 * a + 1], q);
    assert_true(dc[2 * a] > 0.5 * q && dc[2 * a + 1] > 0.5 * q);
    assert_true(dc[2 * a] < 3.0 * q / (1 - res.corr[1] * res.corr[1]) &&
                dc[2 * a + 1] < 3.0 * q / (1 - res.corr[1] * res.corr[1]));
  }
  double ll = dt_fit_loglik(rec, 0, rec->n, res.chi2);
  assert_true(fabs(ll - res.loglik) < 1e-6);

  /* the fitted model written back runs and reproduces the fit */
  dtDoc *fd = dt_doc_clone(doc);
  assert_non_null(fd);
  for (int a = 0; a < 2; a++) assert_int_equal(dt_doc_set_number(fd, par[a].path, res.theta[a], 0, &err), 0);
  assert_int_equal(dt_fit_write_doc(fd, "test_fit_fitted.yaml", &err), 0);
  dt_doc_free(fd);
  dtModel *fm = dt_model_load("test_fit_fitted.yaml", NULL, 0, &err);
  assert_non_null(fm);
  dt_model_free(fm);
  dt_fit_result_free(&res);
  dt_recording_free(rec);
  dt_model_free(m);
  dt_doc_free(doc);
  remove("test_fit_fitted.yaml");
  remove("test_fit_rec.csv");
}

/* A parameter the record does not resolve: a spline clearance whose load
 * never reaches the second tooth (penetration < alpha backlash) makes the
 * spacing error alpha invisible, on both sides of its value, while the
 * backlash is resolved; a local covariance cannot tell (the first tooth's
 * kink), the determination check must. */
static void test_determination_flat(void **state) {
  (void)state;
  const char *y =
      "model: one_tooth\n"
      "inertias:\n"
      "  motor: {J: 0.01}\n"
      "  hub:   {J: 1.0e-3}\n"
      "  load:  {J: 0.05}\n"
      "elements:\n"
      "  sh:   {type: shaft, from: motor, to: hub, k: 2.0e3, c: 0.5}\n"
      "  sp:   {type: spline, from: hub, to: load, teeth: 20, k_tooth: 2.0e4, c: 0.5, G: exact,\n"
      "         backlash: 1.0e-3, spacing_errors: {pattern: linear, alpha: 0.8}}\n"
      "  drag: {type: damper, from: load, to: ground, c: 0.1}\n"
      "loads:\n"
      "  - {on: motor, torque: {mean: 2.0, harmonics: [{freq: 30.0, amp: 4.0, phase: 0.0}]}}\n"
      "sensors:\n"
      "  motor_speed: {quantity: speed, of: motor}\n"
      "  sp_torque:   {quantity: torque, of: sp}\n"
      "simulation: {t_end: 0.6, dt_out: 5.0e-4, rtol: 1.0e-8, atol: 1.0e-10}\n"
      "initial: {speed: 20.0}\n";
  dtDoc *doc = parse_yaml(y);
  const double sig[2] = {0.002, 0.01};
  write_recording(doc, "test_fit_det.csv", sig, 0.1);
  dtModel *m = compile_doc(doc);
  dtError err;
  dt_error_clear(&err);
  dtRecording *rec = dt_recording_load("test_fit_det.csv", m, doc, 20, &err);
  assert_non_null(rec);
  dtFitParam par[2];
  assert_int_equal(dt_fit_param_init(&par[0], "sp.backlash", 1.0e-3, NULL, NULL, &err), 0);
  assert_int_equal(dt_fit_param_init(&par[1], "sp.spacing_errors.alpha", 0.8, NULL, NULL, &err), 0);
  const double th[2] = {1.0e-3, 0.8};
  double *yh = malloc((size_t)rec->n * (size_t)rec->nch * sizeof *yh);
  assert_non_null(yh);
  dtSimJob j = {.model = m, .np = 2, .par = par, .theta = th, .rec = rec, .nrows = rec->n, .yhat = yh};
  assert_int_equal(dt_sim_jobs(&j, 1, 1), 0);
  double chi2 = dt_fit_chi2(rec, yh, 0, rec->n, NULL, NULL);
  double dc[4];
  assert_int_equal(dt_fit_determination(m, rec, 2, par, th, 2, 0, rec->n, 0.1, 0.15, chi2, NULL, 2, dc), 4);
  print_message("backlash: %.3g / %.3g, alpha: %.3g / %.3g\n", dc[0], dc[1], dc[2], dc[3]);
  assert_true(dc[0] > 100 && dc[1] > 100);               /* the backlash is resolved */
  assert_true(fabs(dc[2]) < 1e-3 && fabs(dc[3]) < 1e-3); /* alpha: flat on both sides */
  free(yh);
  dt_recording_free(rec);
  dt_model_free(m);
  dt_doc_free(doc);
  remove("test_fit_det.csv");
}

/* small_yaml, its compiled model, a noisy recording of it at path (read
 * back) and the parameter sh.k at 1e4: the set-up of the simulation-job tests. */
static dtRecording *small_recording(const char *path, dtDoc **doc, dtModel **m, dtFitParam *par) {
  *doc = parse_yaml(small_yaml);
  *m = compile_doc(*doc);
  const double sig[2] = {0.01, 0.05};
  write_recording(*doc, path, sig, 0);
  dtError err;
  dt_error_clear(&err);
  dtRecording *rec = dt_recording_load(path, *m, *doc, 20, &err);
  assert_non_null(rec);
  assert_int_equal(dt_fit_param_init(par, "sh.k", 1e4, NULL, NULL, &err), 0);
  return rec;
}

/* Parallel simulation jobs give the same answer as serial ones. */
static void test_jobs_parallel(void **state) {
  (void)state;
  dtDoc *doc;
  dtModel *m;
  dtFitParam par;
  dtRecording *rec = small_recording("test_fit_jobs.csv", &doc, &m, &par);
  dtError err;
  dt_error_clear(&err);
  double th[4] = {1e4, 1.1e4, 1.2e4, 1.3e4};
  dtSimJob jobs[4], one[4];
  double *y[8];
  for (int k = 0; k < 8; k++) y[k] = malloc((size_t)rec->n * 2 * sizeof(double));
  for (int k = 0; k < 4; k++) {
    jobs[k] = (dtSimJob){
        .model = m, .np = 1, .par = &par, .theta = &th[k], .rec = rec, .nrows = rec->n, .yhat = y[k]};
    one[k] = jobs[k];
    one[k].yhat = y[4 + k];
  }
  assert_int_equal(dt_sim_jobs(jobs, 4, 2), 0);
  for (int k = 0; k < 4; k++) assert_int_equal(dt_sim_jobs(&one[k], 1, 1), 0);
  for (int k = 0; k < 4; k++) assert_memory_equal(y[k], y[4 + k], (size_t)rec->n * 2 * sizeof(double));
  /* different parameters, different outputs */
  assert_true(memcmp(y[0], y[1], (size_t)rec->n * 2 * sizeof(double)) != 0);
  for (int k = 0; k < 8; k++) free(y[k]);
  dt_recording_free(rec);
  dt_model_free(m);
  dt_doc_free(doc);
  remove("test_fit_jobs.csv");
}

/* The shared simulation pool: batches from two caller threads at once, and
 * a fit through it, give the same answers as serial runs. */
typedef struct {
  dtSimPool *pool;
  dtSimJob *jobs;
  int n;
  int nfail;
} PoolCaller;

static void *pool_caller(void *arg) {
  PoolCaller *c = arg;
  c->nfail = dt_sim_pool_run(c->pool, c->jobs, c->n, 1);
  return NULL;
}

static void test_sim_pool(void **state) {
  (void)state;
  dtDoc *doc;
  dtModel *m;
  dtFitParam par;
  dtRecording *rec = small_recording("test_fit_pool.csv", &doc, &m, &par);
  dtError err;
  dt_error_clear(&err);
  enum { NJ = 6 };
  double th[NJ];
  dtSimJob jobs[NJ], one[NJ];
  double *y[2 * NJ];
  for (int k = 0; k < 2 * NJ; k++) y[k] = malloc((size_t)rec->n * 2 * sizeof(double));
  for (int k = 0; k < NJ; k++) {
    th[k] = 1e4 * (1 + 0.05 * k);
    jobs[k] = (dtSimJob){
        .model = m, .np = 1, .par = &par, .theta = &th[k], .rec = rec, .nrows = rec->n, .yhat = y[k]};
    one[k] = jobs[k];
    one[k].yhat = y[NJ + k];
  }
  dtSimPool *pool = dt_sim_pool_new(2);
  assert_non_null(pool);
  assert_int_equal(dt_sim_pool_threads(pool), 2);
  PoolCaller a = {.pool = pool, .jobs = jobs, .n = 2}, b = {.pool = pool, .jobs = jobs + 2, .n = NJ - 2};
  pthread_t ta;
  assert_int_equal(pthread_create(&ta, NULL, pool_caller, &a), 0);
  pool_caller(&b);
  pthread_join(ta, NULL);
  assert_int_equal(a.nfail + b.nfail, 0);
  assert_int_equal(dt_sim_pool_run(NULL, one, NJ, 1), 0); /* no pool: dt_sim_jobs */
  for (int k = 0; k < NJ; k++) assert_memory_equal(y[k], y[NJ + k], (size_t)rec->n * 2 * sizeof(double));
  assert_int_equal(dt_sim_pool_run(pool, jobs, 0, 1), 0);
  /* a fit on the pool: the same estimate as without it */
  dtFitParam fp;
  assert_int_equal(dt_fit_param_init(&fp, "sh.k", 1.3e4, NULL, NULL, &err), 0);
  dtFitOptions o1 = {.nthreads = 2, .max_fev = 20}, o2 = o1;
  o2.pool = pool;
  dtFitResult r1, r2;
  assert_int_equal(dt_fit_run(m, rec, 1, &fp, &o1, &r1, &err), 0);
  assert_int_equal(dt_fit_run(m, rec, 1, &fp, &o2, &r2, &err), 0);
  assert_true(r1.theta[0] == r2.theta[0]);
  assert_true(r1.chi2 == r2.chi2);
  assert_int_equal(r1.nsim, r2.nsim);
  dt_fit_result_free(&r1);
  dt_fit_result_free(&r2);
  dt_sim_pool_free(pool);
  dt_sim_pool_free(NULL);
  for (int k = 0; k < 2 * NJ; k++) free(y[k]);
  dt_recording_free(rec);
  dt_model_free(m);
  dt_doc_free(doc);
  remove("test_fit_pool.csv");
}

/* ---------------------------------------------------- bad recordings */

static void expect_refused(const char *csv, const char *needle) {
  dtDoc *doc = parse_yaml(small_yaml);
  dtModel *m = compile_doc(doc);
  write_text("test_fit_bad.csv", csv);
  dtError err;
  dt_error_clear(&err);
  dtRecording *rec = dt_recording_load("test_fit_bad.csv", m, doc, 20, &err);
  if (rec) fail_msg("recording accepted; expected an error containing '%s'", needle);
  assert_int_equal(err.code, DT_ERR_INPUT);
  if (!strstr(err.msg, needle)) fail_msg("message '%s' does not contain '%s'", err.msg, needle);
  dt_model_free(m);
  dt_doc_free(doc);
  remove("test_fit_bad.csv");
}

static char *rows_csv(const char *header, int n, int bad_row, const char *bad) {
  size_t cap = (size_t)n * 64 + 256;
  char *s = malloc(cap);
  size_t len = (size_t)snprintf(s, cap, "%s\n", header);
  for (int i = 0; i < n; i++) {
    if (i == bad_row)
      len += (size_t)snprintf(s + len, cap - len, "%s\n", bad);
    else
      len += (size_t)snprintf(s + len, cap - len, "%g,%g,%g\n", 0.001 * i, 20.0 + 0.01 * i, 1.0);
  }
  return s;
}

static void test_bad_recordings(void **state) {
  (void)state;
  char *s = rows_csv("time,foo,bar", 100, -1, NULL);
  expect_refused(s, "no column of the recording matches");
  free(s);
  s = rows_csv("time,motor_sped,sh_torque", 100, -1, NULL);
  expect_refused(s, "did you mean 'motor_speed'");
  free(s);
  s = rows_csv("time,motor_speed,sh_torque", 100, 50, "0.01,20,1");
  expect_refused(s, "not strictly increasing");
  free(s);
  s = rows_csv("time,motor_speed,sh_torque", 100, 50, "0.05,nan,1");
  expect_refused(s, "");
  free(s);
  s = rows_csv("time,motor_speed,sh_torque", 5, -1, NULL);
  expect_refused(s, "too short");
  free(s);
  s = rows_csv("t,motor_speed,sh_torque", 100, -1, NULL);
  expect_refused(s, "no 'time' column");
  free(s);
  s = rows_csv("time,motor_speed,sh_torque", 100, 0, "-0.001,20,1");
  expect_refused(s, "negative");
  free(s);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_noise_white),        cmocka_unit_test(test_noise_with_signal),
      cmocka_unit_test(test_noise_quantised),    cmocka_unit_test(test_noise_refined),
      cmocka_unit_test(test_stats_helpers),      cmocka_unit_test(test_transforms),
      cmocka_unit_test(test_fit_recovers),       cmocka_unit_test(test_jobs_parallel),
      cmocka_unit_test(test_sim_pool),           cmocka_unit_test(test_bad_recordings),
      cmocka_unit_test(test_determination_flat),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
