/* Operating point (analysis/dt_linear.h) of drives whose parts are joined
 * by dampers: one component in steady rotation at the speeds of the
 * analytic balance (tyres as dampers slip), one uniform acceleration shared
 * through a damper, and the torque of a locked clutch from the same balance
 * as the mesh behind it (and as a simulation's mean at that point). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#define DT_TEST_NAME "test_oppoint.yaml"
#include "tests/dt_test_util.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "analysis/dt_linear.h"
#include "models/dt_model_api.h"
#include "solver/dt_sim.h"

static dtModel *load_ev(void) {
  dtError err;
  dt_error_clear(&err);
  dtModel *m = dt_model_load(DT_SOURCE_DIR "/tests/models/ev_drive.yaml", NULL, 0, &err);
  if (!m) {
    char buf[2048];
    fail_msg("ev_drive.yaml: %s", dt_error_format(&err, buf, sizeof buf));
  }
  return m;
}

static void op_of(const dtModel *m, dtOpPoint *op) {
  dtError err;
  dt_error_clear(&err);
  dtOpOptions oo = {.load_scale = 1.0, .speed = NAN};
  char buf[2048];
  if (dt_operating_point(m, &oo, op, &err))
    fail_msg("operating point: %s", dt_error_format(&err, buf, sizeof buf));
}

static int inertia(const dtModel *m, const char *name) {
  int i = dt_model_inertia(m, name);
  assert_true(i >= 0);
  return i;
}

static int elem(const dtModel *m, const char *name) {
  int e = dt_model_elem(m, name);
  assert_true(e >= 0);
  return e;
}

static void near_rel(double got, double want, double rel, const char *what) {
  if (!(fabs(got - want) <= rel * fabs(want)))
    fail_msg("%s: %.12g, expected %.12g (relative %.3g > %.3g)", what, got, want,
             fabs(got - want) / fabs(want), rel);
}

/* The EV drive: drive T on the rotor through the overall ratio R = 9 to the
 * wheels, two tyres (dampers c_t) to the vehicle, drag c_b on the rotor and
 * c_v on the vehicle, grade load T_g.  Steady state:
 *   T - c_b R w_w = 2 c_t (w_w - w_v) / R       (rotor side, power through R)
 *   2 c_t (w_w - w_v) + T_g = c_v w_v            (vehicle)
 * a 2x2 linear system for the wheel and vehicle speeds. */
static void test_ev_one_steady_component(void **state) {
  (void)state;
  dtModel *m = load_ev();
  dtOpPoint op;
  op_of(m, &op);
  assert_int_equal(op.ncomp, 1);
  assert_int_equal(op.comp_kind[0], DT_OP_STEADY);
  for (int i = 0; i < m->ninertia; i++) assert_int_equal(op.comp_of[i], 0);
  const double T = 150.0, Tg = -300.0, cb = 0.01, ct = 2000.0, cv = 20.0;
  const double R = (0.075 / 0.025) * (0.09 / 0.03);
  /* [cb R + 2 ct / R, -2 ct / R; 2 ct, -(2 ct + cv)] [w_w; w_v] = [T; -Tg] */
  double a11 = cb * R + 2 * ct / R, a12 = -2 * ct / R, a21 = 2 * ct, a22 = -(2 * ct + cv);
  double det = a11 * a22 - a12 * a21;
  double ww = (T * a22 - a12 * (-Tg)) / det, wv = (a11 * (-Tg) - a21 * T) / det;
  int rotor = inertia(m, "rotor"), ref = op.comp_ref[0];
  double wref = op.comp_speed[0];
  near_rel(wref * op.ratio[rotor], R * ww, 1e-9, "rotor speed");
  near_rel(wref * op.ratio[inertia(m, "wheel_l")], ww, 1e-9, "wheel_l speed");
  near_rel(wref * op.ratio[inertia(m, "wheel_r")], ww, 1e-9, "wheel_r speed");
  near_rel(wref * op.ratio[inertia(m, "vehicle")], wv, 1e-9, "vehicle speed");
  /* the state agrees: the speed of the vehicle's body in y */
  const dtInertia *veh = &m->inertia[inertia(m, "vehicle")];
  near_rel(veh->s * op.y[2 * veh->body + 1], wv, 1e-9, "vehicle speed in y");
  assert_string_equal(m->inertia[ref].name, "rotor");
  /* each tyre carries c_t times its slip, the road drag c_v w_v */
  near_rel(op.torque[elem(m, "tyre_l")], ct * (ww - wv), 1e-9, "tyre_l torque");
  near_rel(op.torque[elem(m, "road_drag")], cv * wv, 1e-9, "road_drag torque");
  dt_op_free(&op);
  dt_model_free(m);
}

/* The locked clutch carries what the mesh behind it delivers to the ring
 * gear (nothing else acts on the ring in steady rotation), each half-shaft
 * half of it; a simulation started at the operating point has the same mean
 * clutch torque within 0.1 % (measured 1.8e-5; the meshes' stiffness variation and backlash
 * make the simulated torque fluctuate about the mean-stiffness balance). */
static void test_ev_locked_clutch_torque(void **state) {
  (void)state;
  dtModel *m = load_ev();
  dtOpPoint op;
  op_of(m, &op);
  int cl = elem(m, "disconnect");
  assert_int_equal(op.locked[cl], 1);
  double Tm2 = op.torque[elem(m, "m2")];
  near_rel(op.torque[cl], Tm2, 1e-9, "clutch torque against the mesh m2");
  near_rel(op.torque[elem(m, "hs_l")], 0.5 * Tm2, 1e-9, "hs_l torque");
  near_rel(op.torque[elem(m, "hs_r")], 0.5 * Tm2, 1e-9, "hs_r torque");
  dtError err;
  dt_error_clear(&err);
  dtData *d = dt_data_new(m, &err);
  assert_non_null(d);
  dtSimOptions so = {.t_end = 0.2, .dt_out = 1e-4, .y0 = op.y};
  dtResult res = {0};
  char buf[2048];
  if (dt_simulate(m, d, &so, &res, &err)) fail_msg("simulation: %s", dt_error_format(&err, buf, sizeof buf));
  int col = -1;
  for (int s = 0; s < m->nsensor; s++)
    if (strcmp(m->sensor[s].name, "clutch_torque") == 0) col = 1 + s;
  assert_true(col > 0);
  double sum = 0;
  long n = 0;
  for (long r = 0; r < res.nrow; r++)
    if (res.v[r * res.ncol] >= 0.05) {
      sum += res.v[r * res.ncol + col];
      n++;
    }
  assert_true(n > 1000);
  near_rel(sum / n, op.torque[cl], 1e-3, "mean simulated clutch torque");
  dt_result_free(&res);
  dt_data_free(d);
  dt_op_free(&op);
  dt_model_free(m);
}

/* Two inertias joined only by a damper, driven on one, no drag: they
 * accelerate together at T / (J_a + J_b) and the damper carries J_b a. */
static void test_damper_group_accelerates(void **state) {
  (void)state;
  dtModel *m = compile_yaml(
      "inertias: {a: {J: 2.0}, b: {J: 3.0}}\n"
      "elements: {d: {type: damper, from: a, to: b, c: 10.0}}\n"
      "loads: [{on: a, torque: 5.0}]\n"
      "sensors: {s: {quantity: speed, of: a}}\nsimulation: {t_end: 1, dt_out: 0.01}\n"
      "initial: {speed: 100, at: a}\n");
  dtOpPoint op;
  op_of(m, &op);
  assert_int_equal(op.ncomp, 1);
  assert_int_equal(op.comp_kind[0], DT_OP_ACCEL);
  near_rel(op.comp_accel[0], 1.0, 1e-12, "common acceleration");
  near_rel(op.torque[0], 3.0, 1e-12, "damper torque");
  near_rel(op.comp_speed[0], 100.0, 1e-12, "speed of a");
  /* b lags by the damper's slip J_b a / c */
  near_rel(op.y[3], 100.0 - 0.3, 1e-12, "speed of b");
  dt_op_free(&op);
  dt_model_free(m);
}

/* A damper to a part that a shaft ties to ground is a drag: steady at
 * w = T / c, the grounded part static (two components). */
static void test_damper_to_grounded_part(void **state) {
  (void)state;
  dtModel *m = compile_yaml(
      "inertias: {a: {J: 2.0}, h: {J: 1.0}}\n"
      "elements: {d: {type: damper, from: a, to: h, c: 4.0},\n"
      "           s: {type: shaft, from: h, to: ground, k: 1.0e4}}\n"
      "loads: [{on: a, torque: 8.0}]\n"
      "sensors: {w: {quantity: speed, of: a}}\nsimulation: {t_end: 1, dt_out: 0.01}\n");
  dtOpPoint op;
  op_of(m, &op);
  assert_int_equal(op.ncomp, 2);
  int ca = op.comp_of[0], ch = op.comp_of[1];
  assert_int_equal(op.comp_kind[ca], DT_OP_STEADY);
  assert_int_equal(op.comp_kind[ch], DT_OP_STATIC);
  near_rel(op.comp_speed[ca], 2.0, 1e-9, "speed of a");
  near_rel(op.torque[1], 8.0, 1e-9, "shaft torque");
  dt_op_free(&op);
  dt_model_free(m);
}

/* Every inertia held by its friction to ground (no coordinate left): one
 * part at rest, the friction carrying the load, and modes of nothing. */
static void test_all_held(void **state) {
  (void)state;
  dtModel *m = compile_yaml(
      "inertias:\n  a: {J: 1}\nelements:\n  f: {type: friction, from: a, to: ground, torque: 10}\n"
      "loads:\n  - {on: a, torque: 1}\nsensors:\n  w: {quantity: speed, of: a}\n"
      "simulation: {t_end: 1, dt_out: 0.1}\n");
  dtOpPoint op;
  op_of(m, &op);
  assert_int_equal(op.ncomp, 1);
  assert_int_equal(op.comp_kind[0], DT_OP_STATIC);
  assert_int_equal(op.locked[elem(m, "f")], 1);
  near_rel(op.torque[elem(m, "f")], 1.0, 1e-12, "friction torque");
  dtModes md;
  dtError err;
  dt_error_clear(&err);
  dtModesOptions mo = {0};
  assert_int_equal(dt_modes(m, &op, &mo, &md, &err), 0);
  assert_int_equal(md.nmodes, 0);
  dt_modes_free(&md);
  dt_op_free(&op);
  dt_model_free(m);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_ev_one_steady_component),
      cmocka_unit_test(test_ev_locked_clutch_torque),
      cmocka_unit_test(test_damper_group_accelerates),
      cmocka_unit_test(test_damper_to_grounded_part),
      cmocka_unit_test(test_all_held),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
