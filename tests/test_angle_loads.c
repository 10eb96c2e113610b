/* Loads that follow a shaft's angle (core/dt_signal.h): an order harmonic
 * amp cos(order theta_of + phase) and a table of torque against angle
 * (periodic over its span) evaluated at the state's angle, not at the time;
 * their means in the operating point; no stiffness in the modes; the bad
 * inputs of the new keys with their messages. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#define DT_TEST_NAME "test_angle_loads.yaml"
#include "tests/dt_test_util.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "analysis/dt_linear.h"
#include "models/dt_model_api.h"
#include "solver/dt_sim.h"

#define TABLE DT_SOURCE_DIR "/tests/models/combustion_torque.csv"
#define SIM   "simulation: {t_end: 0.05, dt_out: 1.0e-4, rtol: 1.0e-10, atol: 1.0e-12}\n"

/* The synthetic combustion torque of tests/models/combustion_torque.csv. */
static double combustion(double th) {
  return 80 + 250 * cos(2 * th + 0.3) + 90 * cos(4 * th + 0.8) + 30 * cos(6 * th + 1.1) +
         15 * cos(0.5 * th + 0.2);
}

/* A free rotor with the slot ripple 3 cos(24 theta + 0.5): its acceleration
 * sensor is 3 cos(24 theta + 0.5) / J at every output row, with theta the
 * row's angle (a time harmonic at the mean speed would drift away from it). */
static void test_order_follows_the_angle(void **state) {
  (void)state;
  dtModel *m = compile_yaml(
      "inertias: {rotor: {J: 0.05}}\n"
      "loads: [{on: rotor, torque: {harmonics: [{order: 24, amp: 3, phase: 0.5, of: rotor}]}}]\n"
      "sensors: {th: {quantity: angle, of: rotor}, a: {quantity: acceleration, of: rotor}}\n"
      "initial: {speed: 100}\n" SIM);
  dtError err;
  dt_error_clear(&err);
  dtData *d = dt_data_new(m, &err);
  dtResult res = {0};
  assert_int_equal(dt_simulate(m, d, NULL, &res, &err), 0);
  double worst = 0, drift = 0;
  for (long r = 0; r < res.nrow; r++) {
    double t = res.v[r * res.ncol], th = res.v[r * res.ncol + 1], a = res.v[r * res.ncol + 2];
    worst = fmax(worst, fabs(a - 3 * cos(24 * th + 0.5) / 0.05));
    drift = fmax(drift, fabs(th - 100 * t));
  }
  print_message("order load: max |a - 3 cos(24 th + 0.5)/J| = %.3g, the angle drifts %.3g rad from 100 t\n",
                worst, drift);
  assert_true(worst <= 1e-9 * 60);
  assert_true(drift > 1e-4); /* the ripple moves the angle: a harmonic of time would not follow it */
  dt_result_free(&res);
  dt_data_free(d);
  dt_model_free(m);
}

/* The table of torque against crank angle: the rhs at angle theta is
 * T(theta) / J, periodic over 720 deg, the table's rows exactly, linear in
 * between; its mean is the cycle average (80 N.m): a drag c = 2 turns the
 * operating point at 40 rad/s. */
static void test_angle_table(void **state) {
  (void)state;
  dtModel *m = compile_yaml(
      "inertias: {crank: {J: 0.5}}\n"
      "elements: {drag: {type: damper, from: crank, to: ground, c: 2.0}}\n"
      "loads: [{on: crank, torque: {table: " TABLE
      ", column: torque, of: crank,\n"
      "                          angle_column: crank_deg, angle_unit: deg}}]\n"
      "sensors: {w: {quantity: speed, of: crank}}\n" SIM);
  dtError err;
  dt_error_clear(&err);
  dtData *d = dt_data_new(m, &err);
  double y[2], f[2];
  assert_int_equal(dt_initial_state(m, d, y, &err), 0);
  for (int k = 0; k <= 360; k += 7) {
    double th = 2.0 * k * M_PI / 180.0; /* a table row */
    for (int cyc = -2; cyc <= 2; cyc++) {
      y[0] = th + cyc * 4 * M_PI;
      y[1] = 0.0;
      assert_int_equal(dt_rhs_eval(m, d, 0.0, y, f), 0);
      if (fabs(f[1] * 0.5 - combustion(th)) > 1e-5)
        fail_msg("T(%g deg + %d cycles) = %.9g, table %.9g", 2.0 * k, cyc, f[1] * 0.5, combustion(th));
    }
  }
  /* between rows 10 and 12 deg: linear */
  y[0] = 11.5 * M_PI / 180;
  y[1] = 0;
  assert_int_equal(dt_rhs_eval(m, d, 0.0, y, f), 0);
  double t10 = combustion(10 * M_PI / 180), t12 = combustion(12 * M_PI / 180);
  assert_true(fabs(f[1] * 0.5 - (t10 + 0.75 * (t12 - t10))) < 1e-5);
  double mean = dt_signal_mean(&m->load[0].torque);
  print_message("table mean %.12g N.m\n", mean);
  assert_true(fabs(mean - 80.0) < 1e-6);
  dtOpOptions oo = {.load_scale = 1.0, .speed = NAN};
  dtOpPoint op;
  assert_int_equal(dt_operating_point(m, &oo, &op, &err), 0);
  assert_int_equal(op.comp_kind[0], DT_OP_STEADY);
  assert_true(fabs(op.comp_speed[0] - mean / 2.0) < 1e-9 * 40);
  dt_op_free(&op);
  dt_data_free(d);
  dt_model_free(m);
}

/* Modes with and without a slot ripple on a shaft chain: the ripple's
 * stiffness averages out over a revolution, the frequencies are the same
 * bit for bit, and the note says how the load entered. */
static void test_modes_unchanged(void **state) {
  (void)state;
  const char *base =
      "inertias: {a: {J: 0.02}, b: {J: 0.01}, c: {J: 0.3}}\n"
      "elements: {s1: {type: shaft, from: a, to: b, k: 1.0e4, c: 0.2},\n"
      "           s2: {type: shaft, from: b, to: c, k: 5.0e3, c: 0.1},\n"
      "           drag: {type: damper, from: c, to: ground, c: 0.5}}\n"
      "sensors: {w: {quantity: speed, of: a}}\n" SIM;
  char y1[2048], y2[2048];
  snprintf(y1, sizeof y1, "%sloads: [{on: a, torque: 20.0}]\n", base);
  snprintf(y2, sizeof y2,
           "%sloads: [{on: a, torque: {mean: 20.0, harmonics: [{order: 8, amp: 5, of: a}]}}]\n", base);
  dtModel *m1 = compile_yaml(y1), *m2 = compile_yaml(y2);
  dtOpOptions oo = {.load_scale = 1.0, .speed = NAN};
  dtOpPoint o1, o2;
  dtModes d1, d2;
  dtError err;
  dt_error_clear(&err);
  assert_int_equal(dt_operating_point(m1, &oo, &o1, &err), 0);
  assert_int_equal(dt_operating_point(m2, &oo, &o2, &err), 0);
  assert_true(o1.comp_speed[0] == o2.comp_speed[0]); /* the ripple's mean is 0 */
  assert_int_equal(dt_modes(m1, &o1, NULL, &d1, &err), 0);
  assert_int_equal(dt_modes(m2, &o2, NULL, &d2, &err), 0);
  assert_int_equal(d1.nmodes, d2.nmodes);
  for (int k = 0; k < d1.nmodes; k++) assert_true(d1.freq_hz[k] == d2.freq_hz[k]);
  assert_string_equal(d1.note, "");
  assert_string_equal(
      d2.note,
      "load terms of a shaft's angle (order 8 of a on a) enter at their mean over a revolution and "
      "add no stiffness (their slope averages out)");
  dt_modes_free(&d1);
  dt_modes_free(&d2);
  dt_op_free(&o1);
  dt_op_free(&o2);
  dt_model_free(m1);
  dt_model_free(m2);
}

/* Every bad input of the new keys: the message with file:line:column. */
static void bad(const char *load, const char *want) {
  char y[2048];
  snprintf(y, sizeof y,
           "inertias: {a: {J: 0.02}, b: {J: 0.01}}\n"
           "elements: {s: {type: shaft, from: a, to: b, k: 1.0e4}}\n"
           "loads:\n  - %s\n"
           "sensors: {w: {quantity: speed, of: a}}\n" SIM,
           load);
  dtDoc *doc = parse_yaml(y);
  dtError err;
  dt_error_clear(&err);
  dtModel *m = dt_model_compile(doc, &err);
  char buf[2048];
  dt_error_format(&err, buf, sizeof buf);
  if (m || !strstr(buf, want))
    fail_msg("load %s: got '%s', expected '%s'", load, m ? "(compiled)" : buf, want);
  assert_int_equal(err.code, DT_ERR_INPUT);
  dt_doc_free(doc);
}

static void test_bad_inputs(void **state) {
  (void)state;
  bad("{on: a, torque: {harmonics: [{order: 3, amp: 1}]}}",
      "test_angle_loads.yaml:4:42: signal 'harmonics': 'order' needs 'of: INERTIA' (the shaft whose angle it follows)");
  bad("{on: a, torque: {harmonics: [{freq: 3, amp: 1, of: b}]}}",
      "test_angle_loads.yaml:4:56: signal 'harmonics': give 'freq' (a harmonic of time) or 'order' and 'of' (of a "
      "shaft's angle), not both");
  bad("{on: a, torque: {harmonics: [{amp: 1, of: b}]}}",
      "test_angle_loads.yaml:4:47: signal 'harmonics': 'of' needs 'order' (events per revolution)");
  bad("{on: a, torque: {harmonics: [{order: -2, amp: 1, of: b}]}}",
      "test_angle_loads.yaml:4:42: signal 'harmonics': 'order' must be > 0, got -2");
  bad("{on: a, torque: {harmonics: [{order: 2, amp: 1, of: rotr}]}}",
      "test_angle_loads.yaml:4:57: load 1: 'of': unknown inertia 'rotr'");
  bad("{on: a, torque: {harmonics: [{order: 2, amp: 1, of: bb}]}}",
      "test_angle_loads.yaml:4:57: load 1: 'of': unknown inertia 'bb' (did you mean 'b'?)");
  bad("{on: a, torque: {mean: 1, of: b}}",
      "test_angle_loads.yaml:4:35: 'of' here needs 'table: FILE' (a table of torque against the angle)");
  bad("{on: a, torque: {table: " TABLE ", column: torque, angle_column: crank_deg}}",
      "'angle_column' needs 'of: INERTIA' (the shaft whose angle the table follows)");
  bad("{on: a, torque: {table: " TABLE ", column: torque, of: b}}",
      "combustion_torque.csv' has no angle column 'angle' (it has: crank_deg, torque)");
  bad("{on: a, torque: {table: " TABLE ", column: torque, of: b, angle_column: theta}}",
      "combustion_torque.csv' has no angle column 'theta' (it has: crank_deg, torque)");
  bad("{on: a, torque: {table: " TABLE ", column: torque, of: b, angle_column: crank_deg, angle_unit: m}}",
      "'angle_unit' must be a unit of angle (rad, deg or degree, rev or revolution), got 'm'");
  /* a clutch's engagement is no torque: it cannot follow an angle */
  dtDoc *doc = parse_yaml(
      "inertias: {a: {J: 0.02}, b: {J: 0.01}}\n"
      "elements: {c: {type: clutch, from: a, to: b, fn_max: 100,\n"
      "               engage: {harmonics: [{order: 2, amp: 1, of: a}]}}}\n"
      "sensors: {w: {quantity: speed, of: a}}\n" SIM);
  dtError err;
  dt_error_clear(&err);
  dtModel *m = dt_model_compile(doc, &err);
  char buf[2048];
  dt_error_format(&err, buf, sizeof buf);
  assert_null(m);
  if (!strstr(buf,
              "test_angle_loads.yaml:3:60: 'of' (a torque that follows a shaft's angle) is allowed only in a "
              "load's torque"))
    fail_msg("clutch: %s", buf);
  dt_doc_free(doc);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_order_follows_the_angle),
      cmocka_unit_test(test_angle_table),
      cmocka_unit_test(test_modes_unchanged),
      cmocka_unit_test(test_bad_inputs),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
