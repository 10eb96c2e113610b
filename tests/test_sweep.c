/* Stepped-sine sweep tests (analysis/dt_sweep.c):
 * (1) a linear 2-inertia grounded model: amplitudes and phases equal the
 *     analytic frequency response (K - w^2 M + i w C)^-1 F within 1 %;
 * (2) the eq. (9a) spline oscillator (one inertia on a spline with backlash
 *     and linear spacing errors to ground, mean preload + harmonic torque):
 *     up and down sweeps differ in a band whose edges (the jump frequencies)
 *     agree with an independent first-harmonic balance of the piecewise-
 *     linear G within 3 %;
 * (3) parallel runs equal the serial run bit for bit;
 * (4) bad options are rejected; a point that cannot settle is flagged. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#define DT_TEST_NAME "test_sweep.yaml"
#include "tests/dt_test_util.h"

#include <complex.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "analysis/dt_sweep.h"

static int sensor(const dtModel *m, const char *name) {
  for (int s = 0; s < m->nsensor; s++)
    if (strcmp(m->sensor[s].name, name) == 0) return s;
  fail_msg("no sensor %s", name);
  return -1;
}

static void sweep_ok(const dtModel *m, const dtSweepOptions *o, dtSweepResult *r) {
  dtError err;
  dt_error_clear(&err);
  int rc = dt_sweep(m, o, r, &err);
  if (rc) {
    char buf[2048];
    fail_msg("sweep failed: %s", dt_error_format(&err, buf, sizeof buf));
  }
}

/* ------------------------------------------------ (1) linear FRF, 2 inertias */

/* ground -s0- a -sp (linear spline)- b -d2- ground; the file's load has a
 * 33 Hz harmonic that the sweep must ignore (loads at their means). */
static const char *linear_yaml =
    "inertias:\n"
    "  a: {J: 0.01}\n"
    "  b: {J: 0.02}\n"
    "elements:\n"
    "  s0: {type: shaft, from: a, to: ground, k: 1.0e4, c: 0.5}\n"
    "  sp: {type: spline, from: a, to: b, teeth: 10, k_tooth: 2.0e3, c: 0.2, G: linear}\n"
    "  d2: {type: damper, from: b, to: ground, c: 0.3}\n"
    "loads:\n"
    "  - {on: a, torque: {mean: 2.0, harmonics: [{freq: 33.0, amp: 1.0}]}}\n"
    "sensors:\n"
    "  wa: {quantity: speed, of: a}\n"
    "  wb: {quantity: speed, of: b}\n"
    "  tq: {quantity: torque, of: sp}\n"
    "  thb: {quantity: angle, of: b}\n"
    "simulation: {t_end: 1.0, dt_out: 1.0e-3, rtol: 1.0e-8, atol: 1.0e-10}\n";

/* Phasors of theta_a, theta_b for F = A e^{iwt} on a. */
static void frf2(double w, double A, double complex *xa, double complex *xb) {
  double ka = 1.0e4, ks = 10 * 2.0e3, ca = 0.5, cs = 0.2, cb = 0.3, Ja = 0.01, Jb = 0.02;
  double complex z11 = ka + ks - w * w * Ja + I * w * (ca + cs);
  double complex z12 = -ks - I * w * cs;
  double complex z22 = ks - w * w * Jb + I * w * (cs + cb);
  double complex det = z11 * z22 - z12 * z12;
  *xa = A * z22 / det;
  *xb = -A * z12 / det;
}

static double wrap(double a) {
  while (a > M_PI) a -= 2 * M_PI;
  while (a < -M_PI) a += 2 * M_PI;
  return a;
}

/* With the linear start (default) a linear model starts on its periodic
 * orbit; without it (no_guess) every point settles from the static state. */
static void linear_frf(int no_guess) {
  dtModel *m = compile_yaml(linear_yaml);
  dtSweepOptions o = {.excite = dt_model_inertia(m, "a"),
                      .amp = 0.7,
                      .f0 = 40,
                      .f1 = 400,
                      .points = 31,
                      .threads = 2,
                      .no_guess = no_guess};
  dtSweepResult r;
  sweep_ok(m, &o, &r);
  int swa = sensor(m, "wa"), swb = sensor(m, "wb"), stq = sensor(m, "tq"), sth = sensor(m, "thb");
  double worst = 0, worst_ph = 0, fworst = 0;
  for (int i = 0; i < r.npts; i++) {
    assert_true(r.converged[i]);
    double f = r.freq[i], w = 2 * M_PI * f;
    double complex xa, xb;
    frf2(w, 0.7, &xa, &xb);
    double complex ex[4] = {I * w * xa, I * w * xb, (10 * 2.0e3 + I * w * 0.2) * (xa - xb), xb};
    int sid[4] = {swa, swb, stq, sth};
    for (int k = 0; k < 4; k++) {
      double a = r.amp[dt_sweep_idx(&r, i, sid[k], 0)], e = cabs(ex[k]);
      double rel = fabs(a - e) / e;
      if (rel > worst) {
        worst = rel;
        fworst = f;
      }
      double dph = fabs(wrap(r.phase[dt_sweep_idx(&r, i, sid[k], 0)] - carg(ex[k])));
      if (dph > worst_ph) worst_ph = dph;
      /* a linear response has no harmonics */
      assert_true(r.amp[dt_sweep_idx(&r, i, sid[k], 1)] < 1e-3 * e);
    }
  }
  print_message(
      "linear FRF (%s): max relative amplitude error %.3g (at %.1f Hz), max phase error "
      "%.3g rad, over %d points 40..400 Hz (modes 82.4, 307.5 Hz); %ld steps, %.3f s\n",
      no_guess ? "from the static state" : "linear start", worst, fworst, worst_ph, r.npts, r.steps,
      r.wall_s);
  assert_true(worst < 0.01);
  assert_true(worst_ph < 0.01);
  /* the mean of the torque is the mean load through the spline: 2 N.m * ks/(ka+ks)... at
     equilibrium b carries no static torque (damper to ground), so the mean torque is 0 */
  assert_true(fabs(r.mean[(long)0 * r.nsensor + stq]) < 1e-6 + 1e-3 * r.p2p[stq]);
  dt_sweep_free(&r);
  dt_model_free(m);
}

static void test_linear_frf(void **state) {
  (void)state;
  linear_frf(0);
  linear_frf(1);
}

/* A floating drive (no shaft to ground): motor -shaft- load -drag- ground,
 * 5 N.m on the motor: it runs at 5 / 0.01 = 500 rad/s.  The sweep starts
 * at the operating point and keeps the angles small by re-gauging; the
 * speed amplitudes equal the analytic response of the floating system. */
static const char *floating_yaml =
    "inertias:\n"
    "  motor: {J: 0.02}\n"
    "  load: {J: 0.1}\n"
    "elements:\n"
    "  sh: {type: shaft, from: motor, to: load, k: 2.0e4, c: 0.5}\n"
    "  drag: {type: damper, from: load, to: ground, c: 0.01}\n"
    "loads:\n"
    "  - {on: motor, torque: 5.0}\n"
    "sensors:\n"
    "  wm: {quantity: speed, of: motor}\n"
    "  wl: {quantity: speed, of: load}\n"
    "  tq: {quantity: torque, of: sh}\n"
    "  thm: {quantity: angle, of: motor}\n"
    "simulation: {t_end: 1.0, dt_out: 1.0e-3, rtol: 1.0e-7, atol: 1.0e-9}\n";

static void test_floating_from_operating_point(void **state) {
  (void)state;
  dtModel *m = compile_yaml(floating_yaml);
  dtSweepOptions o = {.excite = 0, .amp = 0.5, .f0 = 20, .f1 = 200, .points = 7};
  dtSweepResult r;
  sweep_ok(m, &o, &r);
  assert_int_equal(r.start_used, DT_SWEEP_START_OP);
  int swm = sensor(m, "wm"), swl = sensor(m, "wl"), stq = sensor(m, "tq"), sth = sensor(m, "thm");
  double worst = 0;
  for (int i = 0; i < r.npts; i++) {
    assert_true(r.converged[i]);
    double w = 2 * M_PI * r.freq[i], k = 2.0e4, c = 0.5, cd = 0.01, J1 = 0.02, J2 = 0.1;
    double complex z11 = k - w * w * J1 + I * w * c, z12 = -k - I * w * c;
    double complex z22 = k - w * w * J2 + I * w * (c + cd), det = z11 * z22 - z12 * z12;
    double complex x1 = 0.5 * z22 / det, x2 = -0.5 * z12 / det;
    /* the motor angle grows at 500 rad/s: its harmonics are those less the drift */
    double e[4] = {cabs(I * w * x1), cabs(I * w * x2), cabs((k + I * w * c) * (x1 - x2)), cabs(x1)};
    int sid[4] = {swm, swl, stq, sth};
    for (int q = 0; q < 4; q++) worst = fmax(worst, fabs(r.amp[dt_sweep_idx(&r, i, sid[q], 0)] / e[q] - 1));
    assert_true(fabs(r.mean[(long)i * r.nsensor + swm] - 500.0) < 1e-3);
  }
  print_message(
      "floating drive at 500 rad/s from the operating point: max relative amplitude "
      "error %.3g over %d points; %.2f periods per point on average\n",
      worst, r.npts, (double)(r.periods[0] + r.periods[r.npts - 1]) / 2);
  assert_true(worst < 0.01);
  dt_sweep_free(&r);
  dt_model_free(m);
}

/* ---------------------------------- (2) eq. (9a) oscillator: jump, hysteresis */

/* x'' + 2 zeta x' + G(x) = F_m + F_a cos(Omega tau) with tau = w_n t,
 * x = theta/a: J = 0.01, k_t = 1000 (w_n = 316.23 rad/s, 50.33 Hz), a = 1e-3,
 * so F = T [N.m]; zeta = 0.05 (c = 2 zeta J w_n); n = 5 teeth, linear
 * spacing errors alpha = 0.5 (Figure 6's spline); F_m = 10 puts the static
 * point at x = 4 (all teeth in contact), F_a = 0.6 makes the orbit lose
 * teeth near resonance: a softening response. */
#define OSC_J    0.01
#define OSC_KT   1000.0
#define OSC_A    1.0e-3
#define OSC_ZETA 0.05
#define OSC_FM   10.0
#define OSC_FA   0.6
static const char *osc_yaml =
    "inertias:\n"
    "  m: {J: 0.01, angle: 4.0e-3}\n"
    "elements:\n"
    "  sp: {type: spline, from: m, to: ground, teeth: 5, k_tooth: 1000.0, backlash: 1.0e-3,\n"
    "       c: 0.316227766016838, spacing_errors: {pattern: linear, alpha: 0.5}, G: exact}\n"
    "loads:\n"
    "  - {on: m, torque: 10.0}\n"
    "sensors:\n"
    "  x: {quantity: relative_angle, of: sp}\n"
    "  w: {quantity: speed, of: m}\n"
    "  teeth: {quantity: teeth_in_contact, of: sp}\n"
    "simulation: {t_end: 1.0, dt_out: 1.0e-3, rtol: 1.0e-9, atol: 1.0e-12}\n";

/* Eq. (9b) for n = 5, alpha_i = 0.5 (i-1), alpha'_i = 2 - alpha_i. */
static double G9b(double x) {
  double g = 0;
  for (int i = 0; i < 5; i++) {
    double al = 0.5 * i, alp = 2.0 - al;
    g += fmax(0.0, x - 1 - al) - fmax(0.0, -x - 1 - alp);
  }
  return g;
}

/* First-harmonic balance of x = x0 + X cos(th): mean <G> = F_m (x0 by
 * bisection), k_eq = (1/(pi X)) int G cos; then
 * (k_eq - W^2)^2 + (2 zeta W)^2 = (F_a / X)^2 gives W(X) on two branches.
 * The turning points of W along the curve are the jump frequencies (W in
 * units of w_n): *w_up (the lower branch ends: jump up when sweeping up),
 * *w_down (the upper branch ends: jump down when sweeping down). */
static void harmonic_balance(double *w_up, double *w_down) {
  enum { NT = 1024, NX = 1200 };
  static double c[NT];
  for (int k = 0; k < NT; k++) c[k] = cos(2 * M_PI * (k + 0.5) / NT);
  double Wprev = NAN, Wpp = NAN;
  int nturn = 0;
  double turns[4] = {0};
  for (int ix = 1; ix <= NX; ix++) {
    double X = 6.0 * ix / NX, lo = -20, hi = 20;
    for (int it = 0; it < 50; it++) {
      double x0 = 0.5 * (lo + hi), g = 0;
      for (int k = 0; k < NT; k++) g += G9b(x0 + X * c[k]);
      if (g / NT > OSC_FM)
        hi = x0;
      else
        lo = x0;
    }
    double x0 = 0.5 * (lo + hi), g1 = 0;
    for (int k = 0; k < NT; k++) g1 += G9b(x0 + X * c[k]) * c[k];
    double keq = 2.0 * g1 / NT / X, rr = (OSC_FA / X) * (OSC_FA / X);
    double b = 4 * OSC_ZETA * OSC_ZETA - 2 * keq, cc = keq * keq - rr, disc = b * b - 4 * cc;
    /* the lower-frequency root carries the softening fold */
    double W2 = disc >= 0 ? (-b - sqrt(disc)) / 2 : NAN;
    double W = W2 > 0 ? sqrt(W2) : NAN;
    if (isfinite(W) && isfinite(Wprev) && isfinite(Wpp) && (W - Wprev) * (Wprev - Wpp) < 0 && nturn < 4)
      turns[nturn++] = Wprev;
    Wpp = Wprev;
    Wprev = W;
  }
  assert_int_equal(nturn, 2);
  *w_up = fmax(turns[0], turns[1]);
  *w_down = fmin(turns[0], turns[1]);
}

/* no_guess = 0: each down/up step starts from the previous orbit moved by
 * the change of the linear response (the predictor); 1: from the previous
 * orbit itself.  Both must find the same branches. */
static void spline_jump(int no_guess) {
  double wu, wd;
  harmonic_balance(&wu, &wd);
  double fn = sqrt(OSC_KT / OSC_J) / (2 * M_PI);
  double f_up_hb = wu * fn, f_down_hb = wd * fn;
  dtModel *m = compile_yaml(osc_yaml);
  dtSweepOptions o = {.excite = 0,
                      .amp = OSC_FA,
                      .f0 = 96,
                      .f1 = 112,
                      .points = 33,
                      .up_down = 1,
                      .start = DT_SWEEP_START_INITIAL,
                      .no_guess = no_guess};
  dtSweepResult r;
  sweep_ok(m, &o, &r);
  int sx = sensor(m, "x");
  int nconv = 0;
  for (int i = 0; i < r.npts; i++) nconv += r.converged[i];
  double flo, fhi;
  int band = dt_sweep_band(&r, sx, 0.2, &flo, &fhi);
  assert_int_equal(band, 1);
  /* inside the band the branches differ strongly (upper ~2.8 a, lower < 1.4 a) */
  double maxratio = 0;
  for (int k = 0; k < r.npts / 2; k++) {
    double a = r.amp[dt_sweep_idx(&r, k, sx, 0)], b = r.amp[dt_sweep_idx(&r, r.npts - 1 - k, sx, 0)];
    maxratio = fmax(maxratio, b / a);
  }
  print_message(
      "eq. (9a) oscillator (%s): jump up (sweeping up) %.2f Hz, harmonic balance %.2f Hz "
      "(%+.2f %%); jump down (sweeping down) %.2f Hz, harmonic balance %.2f Hz "
      "(%+.2f %%); frequency step 0.5 Hz; largest down/up amplitude ratio %.2f; "
      "%d/%d points converged; %ld steps, %.2f s\n",
      no_guess ? "plain continuation" : "linear predictor", fhi, f_up_hb, 100 * (fhi / f_up_hb - 1), flo,
      f_down_hb, 100 * (flo / f_down_hb - 1), maxratio, nconv, r.npts, r.steps, r.wall_s);
  assert_true(maxratio > 2.0);
  assert_true(fabs(fhi / f_up_hb - 1) < 0.03);
  assert_true(fabs(flo / f_down_hb - 1) < 0.03);
  assert_true(nconv >= r.npts - 2);
  dt_sweep_free(&r);
  dt_model_free(m);
}

static void test_spline_jump(void **state) {
  (void)state;
  spline_jump(0);
  spline_jump(1);
}

/* ---------------------------------------------- (3) parallel == serial */

static void test_parallel_equals_serial(void **state) {
  (void)state;
  dtModel *m = compile_yaml(osc_yaml);
  dtSweepOptions o = {.excite = 0,
                      .amp = OSC_FA,
                      .f0 = 90,
                      .f1 = 115,
                      .points = 7,
                      .threads = 1,
                      .start = DT_SWEEP_START_INITIAL};
  dtSweepResult r1, r2, r3;
  sweep_ok(m, &o, &r1);
  o.threads = 2;
  sweep_ok(m, &o, &r2);
  o.threads = 3;
  sweep_ok(m, &o, &r3);
  assert_int_equal(r1.threads_used, 1);
  assert_int_equal(r2.threads_used, 2);
  size_t na = (size_t)r1.npts * (size_t)r1.nsensor * (size_t)r1.nharm;
  size_t nm = (size_t)r1.npts * (size_t)r1.nsensor;
  for (dtSweepResult *r = &r2; r; r = (r == &r2 ? &r3 : NULL)) {
    assert_memory_equal(r1.amp, r->amp, na * sizeof(double));
    assert_memory_equal(r1.phase, r->phase, na * sizeof(double));
    assert_memory_equal(r1.mean, r->mean, nm * sizeof(double));
    assert_memory_equal(r1.p2p, r->p2p, nm * sizeof(double));
    assert_memory_equal(r1.periods, r->periods, (size_t)r1.npts * sizeof(int));
    assert_memory_equal(r1.converged, r->converged, (size_t)r1.npts * sizeof(int));
  }
  dt_sweep_free(&r1);
  dt_sweep_free(&r2);
  dt_sweep_free(&r3);
  dt_model_free(m);
}

/* ------------------------------------------------- (4) options, flags */

static void test_bad_options(void **state) {
  (void)state;
  dtModel *m = compile_yaml(linear_yaml);
  dtSweepOptions good = {.excite = 0, .amp = 1, .f0 = 10, .f1 = 20, .points = 3};
  struct {
    const char *what;
    dtSweepOptions o;
  } bad[] = {{"inertia", good}, {"inertia", good},   {"range", good},     {"range", good},
             {"points", good},  {"amplitude", good}, {"harmonics", good}, {"tolerance", good},
             {"threads", good}, {"samples", good}};
  bad[0].o.excite = -1;
  bad[1].o.excite = 2;
  bad[2].o.f0 = 30;
  bad[3].o.f0 = 0;
  bad[4].o.points = 1;
  bad[5].o.amp = -1;
  bad[6].o.harmonics = 40;
  bad[7].o.tol = -1;
  bad[8].o.threads = 1000;
  bad[9].o.samples = 4;
  for (size_t k = 0; k < sizeof bad / sizeof bad[0]; k++) {
    dtError err;
    dt_error_clear(&err);
    dtSweepResult r;
    int rc = dt_sweep(m, &bad[k].o, &r, &err);
    assert_int_equal(rc, DT_ERR_INPUT);
    if (!strstr(err.msg, bad[k].what)) fail_msg("message '%s' does not say '%s'", err.msg, bad[k].what);
    dt_sweep_free(&r);
  }
  dt_model_free(m);
}

static void test_not_converged_flagged(void **state) {
  (void)state;
  dtModel *m = compile_yaml(linear_yaml);
  /* 2 periods from rest cannot settle a mode with zeta ~ 0.05 */
  dtSweepOptions o = {.excite = 0,
                      .amp = 1,
                      .f0 = 50,
                      .f1 = 60,
                      .points = 2,
                      .chunk = 2,
                      .max_periods = 2,
                      .tol = 1e-6,
                      .no_guess = 1};
  dtSweepResult r;
  sweep_ok(m, &o, &r);
  for (int i = 0; i < r.npts; i++) {
    assert_int_equal(r.converged[i], 0);
    assert_int_equal(r.periods[i], 2);
    assert_true(r.change[i] > 1e-6);
  }
  /* default amplitude: 10 % of the largest mean load (2 N.m) */
  o.amp = 0;
  dt_sweep_free(&r);
  sweep_ok(m, &o, &r);
  assert_true(fabs(r.amp_used - 0.2) < 1e-15);
  assert_non_null(strstr(r.amp_note, "10 %"));
  dt_sweep_free(&r);
  dt_model_free(m);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_linear_frf),  cmocka_unit_test(test_floating_from_operating_point),
      cmocka_unit_test(test_spline_jump), cmocka_unit_test(test_parallel_equals_serial),
      cmocka_unit_test(test_bad_options), cmocka_unit_test(test_not_converged_flagged),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
