/* Sweeps of parametrically excited and speed-synchronous drives
 * (analysis/dt_sweep.h):
 * (1) a mesh whose stiffness varies with its angle: the response is
 *     quasi-periodic, every point converges by the statistics of the
 *     response (today: none within 100 periods), the first harmonics agree
 *     with the same drive without the variation (the mesh frequency is far
 *     above the forcing: its sidebands do not fall on f);
 * (2) a forcing frequency commensurate with the mesh frequency (f_m / f =
 *     200 / 3): converged over the common period of 3 forcing periods;
 * (3) --order: each point at the speed 2 pi f / order, excited by
 *     amp cos(order theta): the response equals the linear frequency
 *     response at f;
 * (4) the default amplitude: 10 % of the largest mean load referred to the
 *     excited inertia (a grade load behind a 9:1 gear is 1/9 at the motor);
 * (5) bad order options. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#define DT_TEST_NAME "test_sweep_param.yaml"
#include "tests/dt_test_util.h"

#include <complex.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "analysis/dt_sweep.h"
#include "models/dt_model_api.h"

static const char *par_yaml =
    "model: parametric_mesh\n"
    "inertias: {motor: {J: 0.01}, pinion: {J: 0.002}, gear: {J: 0.02}}\n"
    "elements:\n"
    "  shaft: {type: shaft, from: motor, to: pinion, k: 2.0e4, c: 2.0}\n"
    "  mesh:  {type: gear_mesh, from: pinion, to: gear, r_from: 0.02, r_to: 0.06, k: 2.0e7, c: 400.0,\n"
    "          teeth_from: 15, stiffness_variation: {amplitude: %g, phase: 0.0}}\n"
    "  drag:  {type: damper, from: gear, to: ground, c: 0.05}\n"
    "loads: [{on: motor, torque: 10.0}]\n"
    "sensors:\n"
    "  motor_speed:  {quantity: speed, of: motor}\n"
    "  shaft_torque: {quantity: torque, of: shaft}\n"
    "  mesh_torque:  {quantity: torque, of: mesh}\n"
    "simulation: {t_end: 1.0, dt_out: 1.0e-4}\n";

static dtModel *par_model(double amplitude) {
  char y[2048];
  snprintf(y, sizeof y, par_yaml, amplitude);
  return compile_yaml(y);
}

static void sweep_ok(const dtModel *m, const dtSweepOptions *o, dtSweepResult *r) {
  dtError err;
  dt_error_clear(&err);
  if (dt_sweep(m, o, r, &err)) {
    char buf[2048];
    fail_msg("sweep failed: %s", dt_error_format(&err, buf, sizeof buf));
  }
}

/* The mesh frequency at the operating point: the gear turns at 3 x 10 N.m /
 * 0.05 = 600 rad/s, the pinion at 1800 rad/s, 15 teeth. */
static const double f_mesh = 15 * 1800.0 / (2 * M_PI);

static void test_parametric_converges(void **state) {
  (void)state;
  dtModel *m = par_model(0.2), *m0 = par_model(0.0);
  dtSweepOptions o = {.excite = 0, .f0 = 20, .f1 = 200, .points = 4, .max_periods = 100, .threads = 2};
  dtSweepResult r, r0;
  sweep_ok(m, &o, &r);
  sweep_ok(m0, &o, &r0);
  assert_int_equal(r.nparam, 1);
  assert_true(fabs(r.fpar[0] - f_mesh) <= 1e-9 * f_mesh);
  assert_int_equal(r0.nparam, 0); /* amplitude 0: no parametric excitation */
  for (int i = 0; i < r.npts; i++) {
    assert_int_equal(r.converged[i], 1);
    assert_int_equal(r.criterion[i], DT_SWEEP_STATS);
    assert_int_equal(r0.criterion[i], DT_SWEEP_PERIODIC);
    for (int s = 0; s < m->nsensor; s++) {
      double a = r.amp[dt_sweep_idx(&r, i, s, 0)], a0 = r0.amp[dt_sweep_idx(&r0, i, s, 0)];
      print_message("%6.1f Hz %-12s periods %3d: first harmonic %.6g, without the variation %.6g (%+.2e)\n",
                    r.freq[i], m->sensor[s].name, r.periods[i], a, a0, a / a0 - 1);
      assert_true(fabs(a / a0 - 1) < 5e-4); /* measured: at most 6.3e-5 */
    }
  }
  dt_sweep_free(&r);
  dt_sweep_free(&r0);
  dt_model_free(m);
  dt_model_free(m0);
}

static void test_common_period(void **state) {
  (void)state;
  dtModel *m = par_model(0.2);
  double f = 3 * f_mesh / 200; /* f_mesh / f = 200 / 3 */
  dtSweepOptions o = {.excite = 0, .f0 = f, .f1 = 1.37 * f, .points = 2, .max_periods = 200, .threads = 1};
  dtSweepResult r;
  sweep_ok(m, &o, &r);
  print_message("f %.6g Hz: %s (%d periods, common %d), at 1.37 f: %s\n", r.freq[0],
                dt_sweep_criterion_name(r.criterion[0]), r.periods[0], r.common[0],
                dt_sweep_criterion_name(r.criterion[1]));
  assert_int_equal(r.criterion[0], DT_SWEEP_COMMON);
  assert_int_equal(r.common[0], 3);
  assert_int_equal(r.criterion[1], DT_SWEEP_STATS);
  dt_sweep_free(&r);
  dt_model_free(m);
}

/* rotor -shaft- load ~drag~ ground: speed w = T / c; order 8 at f: the
 * rotor turns at 2 pi f / 8 (loads scaled by that / 100 rad/s), the
 * response to 0.5 cos(8 theta) = the linear response to 0.5 cos(2 pi f t). */
static void test_order_sweep(void **state) {
  (void)state;
  dtModel *m = compile_yaml(
      "inertias: {rotor: {J: 0.05}, load: {J: 0.2}}\n"
      "elements: {shaft: {type: shaft, from: rotor, to: load, k: 5.0e3, c: 1.0},\n"
      "           drag: {type: damper, from: load, to: ground, c: 0.2}}\n"
      "loads: [{on: rotor, torque: 20.0}]\n"
      "sensors: {w: {quantity: speed, of: rotor}, T: {quantity: torque, of: shaft}}\n"
      "simulation: {t_end: 1.0, dt_out: 1.0e-3}\n");
  dtSweepOptions o = {.excite = 0, .f0 = 50, .f1 = 200, .points = 4, .amp = 0.5, .order = 8, .threads = 2};
  dtSweepResult r;
  sweep_ok(m, &o, &r);
  for (int i = 0; i < r.npts; i++) {
    double f = r.freq[i], w = 2 * M_PI * f;
    assert_true(fabs(r.speed[i] - w / 8) <= 1e-9 * w / 8);
    assert_true(fabs(r.load_scale[i] - w / 8 / 100.0) <= 1e-9 * r.load_scale[i]);
    /* (K - w^2 M + i w C) X = (0.5, 0); the rotor's speed i w X_0 */
    double complex a11 = 5e3 - w * w * 0.05 + I * w * 1.0, a12 = -5e3 - I * w * 1.0;
    double complex a22 = 5e3 - w * w * 0.2 + I * w * 1.2, det = a11 * a22 - a12 * a12;
    double complex x0 = 0.5 * a22 / det, x1 = -0.5 * a12 / det;
    double want_w = cabs(I * w * x0), want_T = cabs((5e3 + I * w * 1.0) * (x0 - x1));
    double got_w = r.amp[dt_sweep_idx(&r, i, 0, 0)], got_T = r.amp[dt_sweep_idx(&r, i, 1, 0)];
    print_message("order 8 at %5.0f Hz (%.4g rad/s, loads x %.4g): w %.6g (linear %.6g), T %.6g (%.6g)\n", f,
                  r.speed[i], r.load_scale[i], got_w, want_w, got_T, want_T);
    assert_true(fabs(got_w / want_w - 1) < 1e-3 && fabs(got_T / want_T - 1) < 1e-3);
    assert_int_equal(r.converged[i], 1);
  }
  dt_sweep_free(&r);
  dt_model_free(m);
}

/* motor =9:1 gear= wheel ~road~ ground, drive 150 N.m, grade -300 N.m at
 * the wheel: at the motor the grade load is 300/9 = 33.3 N.m, so the
 * default is 15 N.m (10 % of the drive), at the vehicle (wheel speed) 135 N.m (10 % of the
 * drive times 9, larger than the grade's 300). */
static void test_default_amp_referred(void **state) {
  (void)state;
  dtModel *m = compile_yaml(
      "inertias: {motor: {J: 0.05}, wheel: {J: 2.0}, vehicle: {J: 150.0}}\n"
      "elements: {gear: {type: ideal_gear, from: motor, to: wheel, ratio: 9},\n"
      "           hs: {type: shaft, from: wheel, to: vehicle, k: 2.0e4, c: 50.0},\n"
      "           road: {type: damper, from: vehicle, to: ground, c: 20.0}}\n"
      "loads: [{on: motor, torque: 150.0}, {on: vehicle, torque: -300.0}]\n"
      "sensors: {w: {quantity: speed, of: motor}}\n"
      "simulation: {t_end: 1.0, dt_out: 1.0e-3}\n");
  dtSweepOptions o = {
      .excite = dt_model_inertia(m, "motor"), .f0 = 5, .f1 = 10, .points = 2, .max_periods = 4};
  dtSweepResult r;
  sweep_ok(m, &o, &r);
  print_message("motor: %s\n", r.amp_note);
  assert_true(fabs(r.amp_used - 15.0) < 1e-12);
  dt_sweep_free(&r);
  o.excite = dt_model_inertia(m, "vehicle");
  sweep_ok(m, &o, &r);
  print_message("vehicle: %s\n", r.amp_note);
  assert_true(fabs(r.amp_used - 135.0) < 1e-9);
  assert_non_null(strstr(r.amp_note, "referred to 'vehicle' (150 N.m on 'motor' = 1350 N.m at 'vehicle')"));
  dt_sweep_free(&r);
  dt_model_free(m);
}

static void bad(const dtModel *m, const dtSweepOptions *o, const char *want) {
  dtSweepResult r;
  dtError err;
  dt_error_clear(&err);
  int rc = dt_sweep(m, o, &r, &err);
  char buf[2048];
  dt_error_format(&err, buf, sizeof buf);
  if (rc != DT_ERR_INPUT || !strstr(buf, want)) fail_msg("rc %d, message '%s', expected '%s'", rc, buf, want);
  dt_sweep_free(&r);
}

static void test_bad_order(void **state) {
  (void)state;
  dtModel *m = par_model(0.0);
  dtSweepOptions o = {.excite = 0, .f0 = 20, .f1 = 200, .points = 2, .order = 4, .up_down = 1};
  bad(m, &o,
      "sweep: an order sweep (every point at its own speed) runs independent points from their operating "
      "points: not with --up-down");
  o.up_down = 0;
  o.start = DT_SWEEP_START_INITIAL;
  bad(m, &o, "not with start: initial");
  o.start = DT_SWEEP_START_AUTO;
  o.order = -1;
  bad(m, &o, "sweep: the order must be > 0, got -1");
  dt_model_free(m);
  dtModel *m2 = compile_yaml(
      "inertias: {a: {J: 0.05}}\n"
      "elements: {d: {type: damper, from: a, to: ground, c: 0.2}}\n"
      "sensors: {w: {quantity: speed, of: a}}\nsimulation: {t_end: 1.0, dt_out: 1.0e-3}\n");
  dtSweepOptions o2 = {.excite = 0, .f0 = 20, .f1 = 200, .points = 2, .order = 4};
  bad(m2, &o2,
      "sweep: an order sweep sets each point's speed of 'a' by scaling the mean loads, but the mean loads "
      "leave it at rest");
  dt_model_free(m2);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_parametric_converges),
      cmocka_unit_test(test_common_period),
      cmocka_unit_test(test_order_sweep),
      cmocka_unit_test(test_default_amp_referred),
      cmocka_unit_test(test_bad_order),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
