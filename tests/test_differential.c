/* Differentials (elements/differential.c, limited_slip.c):
 * - open: w_case = i (w_L + w_R) / 2 at every output row, the two outputs
 *   receive equal torques T_d (each hub's J a + its half-shaft's torque) and
 *   the case -2 T_d / i (its J a less the propeller shaft's torque), in a
 *   transient with unequal drags; the initial speed of the engine turns the
 *   differential as one block (w_L = w_R = w_case / i);
 * - limited slip on split mu (left wheel in mud: a damper, right wheel held
 *   by its grip: a friction to ground), at steady slip under the case torque
 *   T: open, both wheels get i T / 2; with a preload P the wheels' torques
 *   differ by P; with a bias ratio B (no preload) T_R / T_L = B; a preload
 *   above i T locks the outputs (the mud wheel stands); a commanded locking
 *   torque stops the spinning wheel when it comes;
 * - the operating point of an EV drive with an open differential whose
 *   wheels are tied to the car only by tyres modelled as dampers (two free
 *   rotations: the steady speeds from the balance of the dampers), against
 *   the closed form: each wheel takes R T / 2, the car c_v w_v = R T, every
 *   tyre slips by R T / (2 c_t); its modes (three rigid-body modes) and the
 *   campbell mesh order from the operating point's speeds;
 * - the Jacobian of a slipping torque-sensing clutch (its capacity follows
 *   the torque on the case, through a propeller shaft) against central
 *   differences at the state a simulation left it in. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#define DT_TEST_NAME "test_differential.yaml"
#include "tests/dt_test_util.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "analysis/dt_campbell.h"
#include "analysis/dt_linear.h"
#include "models/dt_model_api.h"
#include "solver/dt_sim.h"

static void simulate(const dtModel *m, dtResult *r) {
  dtError err;
  dt_error_clear(&err);
  dtData *d = dt_data_new(m, &err);
  assert_non_null(d);
  dtSimOptions so = {.rtol = 1e-10, .atol = 1e-12};
  memset(r, 0, sizeof *r);
  char buf[2048];
  if (dt_simulate(m, d, &so, r, &err))
    fail_msg("simulation failed: %s", dt_error_format(&err, buf, sizeof buf));
  assert_int_equal(r->complete, 1);
  dt_data_free(d);
}

static int col(const dtModel *m, const char *sensor) {
  for (int s = 0; s < m->nsensor; s++)
    if (strcmp(m->sensor[s].name, sensor) == 0) return 1 + s;
  fail_msg("no sensor '%s'", sensor);
  return -1;
}

static double val(const dtResult *r, long row, int c) {
  return r->v[(size_t)row * (size_t)r->ncol + (size_t)c];
}

static void near_abs(double got, double want, double tol, const char *what) {
  if (!(fabs(got - want) <= tol))
    fail_msg("%s: %.12g, expected %.12g (tolerance %.3g)", what, got, want, tol);
}

static const char *open_yaml =
    "model: open_diff\n"
    "inertias:\n"
    "  engine: {J: 0.2}\n"
    "  case: {J: 0.05}\n"
    "  hubL: {J: 0.01}\n"
    "  hubR: {J: 0.015}\n"
    "  wheelL: {J: 1.0}\n"
    "  wheelR: {J: 1.2}\n"
    "elements:\n"
    "  prop: {type: shaft, from: engine, to: case, k: 5.0e3, c: 2}\n"
    "  diff: {type: differential, case: case, left: hubL, right: hubR, ratio: 3.5}\n"
    "  axleL: {type: shaft, from: hubL, to: wheelL, k: 8.0e3, c: 3}\n"
    "  axleR: {type: shaft, from: hubR, to: wheelR, k: 6.0e3, c: 3}\n"
    "  dragL: {type: damper, from: wheelL, to: ground, c: 1.0}\n"
    "  dragR: {type: damper, from: wheelR, to: ground, c: 3.0}\n"
    "loads:\n"
    "  - {on: engine, torque: {mean: 100, harmonics: [{freq: 7, amp: 40, phase: 0}]}}\n"
    "sensors:\n"
    "  wc: {quantity: speed, of: case}\n"
    "  wL: {quantity: speed, of: hubL}\n"
    "  wR: {quantity: speed, of: hubR}\n"
    "  ac: {quantity: acceleration, of: case}\n"
    "  aL: {quantity: acceleration, of: hubL}\n"
    "  aR: {quantity: acceleration, of: hubR}\n"
    "  Tp: {quantity: torque, of: prop}\n"
    "  TL: {quantity: torque, of: axleL}\n"
    "  TR: {quantity: torque, of: axleR}\n"
    "  Td: {quantity: torque, of: diff}\n"
    "simulation: {t_end: 2.0, dt_out: 1.0e-3}\n"
    "initial: {speed: 35}\n";

static void test_open(void **state) {
  (void)state;
  dtModel *m = compile_yaml(open_yaml);
  dtResult r;
  simulate(m, &r);
  const double i = 3.5, Jc = 0.05, JL = 0.01, JR = 0.015;
  int cwc = col(m, "wc"), cwl = col(m, "wL"), cwr = col(m, "wR"), cac = col(m, "ac"), cal = col(m, "aL"),
      car = col(m, "aR"), ctp = col(m, "Tp"), ctl = col(m, "TL"), ctr = col(m, "TR"), ctd = col(m, "Td");
  near_abs(val(&r, 0, cwl), 10.0, 1e-12, "initial left speed (one block: w_case / i)");
  near_abs(val(&r, 0, cwr), 10.0, 1e-12, "initial right speed");
  double ekin = 0, etq = 0, ecase = 0, erep = 0, Tmax = 0, dwmax = 0;
  for (long k = 0; k < r.nrow; k++) {
    double wc = val(&r, k, cwc), wl = val(&r, k, cwl), wr = val(&r, k, cwr);
    ekin = fmax(ekin, fabs(wc - i * (wl + wr) / 2) / fmax(1.0, fabs(wc)));
    double TdL = JL * val(&r, k, cal) + val(&r, k, ctl), TdR = JR * val(&r, k, car) + val(&r, k, ctr);
    double Tcase = Jc * val(&r, k, cac) - val(&r, k, ctp); /* the differential's torque on the case */
    Tmax = fmax(Tmax, fabs(TdR));
    etq = fmax(etq, fabs(TdL - TdR));
    ecase = fmax(ecase, fabs(Tcase + 2 * TdR / i));
    erep = fmax(erep, fabs(val(&r, k, ctd) - TdR));
    dwmax = fmax(dwmax, fabs(wl - wr));
  }
  print_message(
      "open differential: kinematics %.3g (relative), |T_L - T_R| %.3g, case %.3g, reported %.3g N.m "
      "(torques up to %.4g N.m, outputs' speeds differ by up to %.4g rad/s)\n",
      ekin, etq, ecase, erep, Tmax, dwmax);
  assert_true(ekin < 1e-12);
  assert_true(Tmax > 100.0 && dwmax > 10.0); /* loaded, and the outputs do differ */
  assert_true(etq < 1e-7 * Tmax);
  assert_true(ecase < 1e-7 * Tmax);
  assert_true(erep < 1e-7 * Tmax);
  dt_result_free(&r);
  dt_model_free(m);
}

/* ------------------------------------------------ limited slip on split mu */

static const char *split_yaml =
    "model: split_mu\n"
    "inertias:\n"
    "  case: {J: 0.1}\n"
    "  wL: {J: 0.5}\n"
    "  wR: {J: 0.5}\n"
    "elements:\n"
    "  diff: {type: differential, case: case, left: wL, right: wR, ratio: 3, lsd: {preload: 0, bias_ratio: 1}}\n"
    "  mud: {type: damper, from: wL, to: ground, c: 20}\n"
    "  grip: {type: friction, from: wR, to: ground, torque: 1000}\n"
    "loads:\n"
    "  - {on: case, torque: 50}\n"
    "sensors:\n"
    "  wL: {quantity: speed, of: wL}\n"
    "  wR: {quantity: speed, of: wR}\n"
    "  T_mud: {quantity: torque, of: mud}\n"
    "  T_grip: {quantity: torque, of: grip}\n"
    "  mode: {quantity: mode, of: diff.lsd}\n"
    "simulation: {t_end: 1.5, dt_out: 0.01}\n";

/* steady wheel torques (left: the mud's, right: the grip's) with --set paths */
static void split(const char *yaml, const char *const *sets, int n, double *TL, double *TR, double *wL,
                  double *mode) {
  dtDoc *doc = parse_yaml(yaml);
  for (int k = 0; k < n; k += 2) set_path(doc, sets[k], sets[k + 1]);
  dtModel *m = compile_doc(doc);
  dt_doc_free(doc);
  dtResult r;
  simulate(m, &r);
  long last = r.nrow - 1;
  *TL = val(&r, last, col(m, "T_mud"));
  *TR = val(&r, last, col(m, "T_grip")); /* what the wheel drives into the ground (grip: wR to ground) */
  *wL = val(&r, last, col(m, "wL"));
  *mode = val(&r, last, col(m, "mode"));
  near_abs(val(&r, last, col(m, "wR")), 0.0, 1e-12, "the gripping wheel stands");
  dt_result_free(&r);
  dt_model_free(m);
}

static void test_split_mu(void **state) {
  (void)state;
  const double Tin = 3 * 50.0; /* the torque the differential delivers */
  double TL, TR, wL, mode;
  const char *open[] = {"elements.diff.lsd.bias_ratio", "1"};
  split(split_yaml, open, 2, &TL, &TR, &wL, &mode);
  near_abs(TL, Tin / 2, 1e-6, "open: mud wheel torque");
  near_abs(TR, Tin / 2, 1e-6, "open: gripping wheel torque");
  near_abs(wL, Tin / 2 / 20, 1e-6, "open: mud wheel speed");
  const char *pre[] = {"elements.diff.lsd.preload", "20"};
  split(split_yaml, pre, 2, &TL, &TR, &wL, &mode);
  near_abs(TR - TL, 20.0, 1e-6, "preload: the wheels' torques differ by the locking torque");
  near_abs(TR + TL, Tin, 1e-6, "preload: total");
  assert_true(mode != 0.0);
  const char *bias[] = {"elements.diff.lsd.bias_ratio", "3"};
  split(split_yaml, bias, 2, &TL, &TR, &wL, &mode);
  near_abs(TR / TL, 3.0, 1e-7, "bias ratio: T_high / T_low");
  near_abs(TR + TL, Tin, 1e-6, "bias ratio: total");
  const char *lock[] = {"elements.diff.lsd.preload", "200"};
  split(split_yaml, lock, 2, &TL, &TR, &wL, &mode);
  near_abs(wL, 0.0, 1e-12, "preload above the torque: the mud wheel stands");
  near_abs(TR, Tin, 1e-6, "preload above the torque: all of it on the gripping wheel");
  assert_true(mode == 0.0);
  /* a commanded locking torque at t = 0.5 s stops the spinning wheel */
  char *y = strdup(split_yaml), *at = strstr(y, "lsd: {preload: 0, bias_ratio: 1}}");
  assert_non_null(at);
  size_t n = strlen(y) + 64;
  char *y2 = malloc(n);
  assert_non_null(y2);
  *at = 0;
  snprintf(y2, n, "%slocking: {step: {t0: 0.5, height: 1000}}}%s", y,
           at + strlen("lsd: {preload: 0, bias_ratio: 1}}"));
  split(y2, NULL, 0, &TL, &TR, &wL, &mode);
  free(y);
  free(y2);
  near_abs(wL, 0.0, 1e-12, "locking: the mud wheel stands");
  near_abs(TR, Tin, 1e-6, "locking: all of the torque on the gripping wheel");
  assert_true(mode == 0.0);
}

static const char *ev_yaml =
    "model: ev_open_diff\n"
    "inertias:\n"
    "  motor: {J: 0.05}\n"
    "  gear: {J: 0.3}\n"
    "  hubL: {J: 0.02}\n"
    "  hubR: {J: 0.02}\n"
    "  wheelL: {J: 1.1}\n"
    "  wheelR: {J: 1.1}\n"
    "  car: {J: 150}\n"
    "elements:\n"
    "  m1: {type: gear_mesh, from: motor, to: gear, r_from: 0.02, r_to: 0.18, k: 3.0e8, c: 500, teeth_from: 17}\n"
    "  diff: {type: differential, case: gear, left: hubL, right: hubR}\n"
    "  axleL: {type: shaft, from: hubL, to: wheelL, k: 7.0e3, c: 5}\n"
    "  axleR: {type: shaft, from: hubR, to: wheelR, k: 5.0e3, c: 5}\n"
    "  tyreL: {type: damper, from: wheelL, to: car, c: 400}\n"
    "  tyreR: {type: damper, from: wheelR, to: car, c: 2500}\n"
    "  air: {type: damper, from: car, to: ground, c: 12}\n"
    "loads:\n"
    "  - {on: motor, torque: 60}\n"
    "sensors:\n"
    "  wL: {quantity: speed, of: wheelL}\n"
    "simulation: {t_end: 1.0, dt_out: 0.01}\n"
    "initial: {speed: 100}\n";

static void test_open_operating_point(void **state) {
  (void)state;
  dtModel *m = compile_yaml(ev_yaml);
  dtError err;
  dt_error_clear(&err);
  dtOpOptions oo = {.load_scale = 1.0, .speed = NAN};
  dtOpPoint op;
  char buf[2048];
  if (dt_operating_point(m, &oo, &op, &err))
    fail_msg("operating point: %s", dt_error_format(&err, buf, sizeof buf));
  const double R = 9.0, T = 60.0, Tw = R * T / 2, wv = R * T / 12.0, wL = wv + Tw / 400, wR = wv + Tw / 2500;
  double w[4];
  const char *nm[4] = {"wheelL", "wheelR", "car", "motor"};
  const double want[4] = {wL, wR, wv, R * (wL + wR) / 2};
  for (int k = 0; k < 4; k++) {
    int i = dt_model_inertia(m, nm[k]);
    w[k] = op.ratio[i] * op.comp_speed[op.comp_of[i]];
    if (!(fabs(w[k] - want[k]) <= 1e-9 * want[k]))
      fail_msg("%s: %.12g rad/s, expected %.12g", nm[k], w[k], want[k]);
  }
  near_abs(op.torque[dt_model_elem(m, "axleL")], Tw, 1e-9 * Tw, "left half-shaft");
  near_abs(op.torque[dt_model_elem(m, "axleR")], Tw, 1e-9 * Tw, "right half-shaft");
  assert_true(op.comp_kind[op.comp_of[dt_model_inertia(m, "wheelL")]] == DT_OP_STEADY);
  dtModes md;
  dtModesOptions mo = {0};
  if (dt_modes(m, &op, &mo, &md, &err)) fail_msg("modes: %s", dt_error_format(&err, buf, sizeof buf));
  assert_int_equal(md.nrigid, 3); /* the differential's two free rotations and the car */
  assert_int_equal(md.nmodes - md.nrigid, 3);
  dt_modes_free(&md);
  dt_op_free(&op);
  /* campbell: the mesh order per revolution of the left wheel from the operating point's speeds */
  dtCampbellOptions co = {
      .shaft = dt_model_inertia(m, "wheelL"), .rpm0 = 100, .rpm1 = 5000, .mesh_orders = 1};
  dtCampbell cb;
  if (dt_campbell(m, &co, &cb, &err)) fail_msg("campbell: %s", dt_error_format(&err, buf, sizeof buf));
  int found = 0;
  for (int k = 0; k < cb.norder; k++)
    if (strcmp(cb.ord[k].label, "m1 mesh") == 0) {
      near_abs(cb.ord[k].order, 17 * want[3] / wL, 1e-9 * 17 * want[3] / wL,
               "mesh order per left-wheel revolution");
      found = 1;
    }
  assert_true(found);
  dt_campbell_free(&cb);
  dt_model_free(m);
}

static void test_sensed_jacobian(void **state) {
  (void)state;
  const char *yaml =
      "inertias:\n  engine: {J: 0.2}\n  case: {J: 0.1}\n  wL: {J: 0.5}\n  wR: {J: 0.5}\n"
      "elements:\n  prop: {type: shaft, from: engine, to: case, k: 3.0e3, c: 2}\n"
      "  diff: {type: differential, case: case, left: wL, right: wR, ratio: 3,\n"
      "         lsd: {preload: 10, bias_ratio: 2.5}}\n"
      "  mud: {type: damper, from: wL, to: ground, c: 20}\n"
      "  grip: {type: friction, from: wR, to: ground, torque: 1000}\n"
      "loads:\n  - {on: engine, torque: 50}\n"
      "sensors:\n  m: {quantity: mode, of: diff.lsd}\n"
      "simulation: {t_end: 1.0, dt_out: 0.1}\n";
  dtModel *m = compile_yaml(yaml);
  dtError err;
  dt_error_clear(&err);
  dtData *d = dt_data_new(m, &err);
  assert_non_null(d);
  dtResult r = {0};
  assert_int_equal(dt_simulate(m, d, NULL, &r, &err), 0);
  assert_true(r.v[(size_t)(r.nrow - 1) * (size_t)r.ncol + 1] != 0.0); /* slipping at the end */
  dt_result_free(&r);
  int n = m->nstate;
  double y[16], yc[16], f1[16], f2[16], t, worst = 0;
  assert_true(n <= 16);
  assert_int_equal(dt_data_final_state(d, yc, &t), 0);
  double *vals = malloc((size_t)(m->nnz + 1) * sizeof *vals), J[256];
  assert_non_null(vals);
  uint64_t seed = 5;
  for (int trial = 0; trial < 8; trial++) {
    for (int i = 0; i < n; i++) y[i] = yc[i] + (i % 2 ? 0.05 : 1e-4) * (2 * dt_test_urand(&seed) - 1);
    assert_int_equal(dt_jac_eval(m, d, t, y, vals), 0);
    memset(J, 0, sizeof J);
    for (int rr = 0; rr < n; rr++)
      for (int k = m->rowptr[rr]; k < m->rowptr[rr + 1]; k++) J[rr * n + m->colind[k]] = vals[k];
    for (int c = 0; c < n; c++) {
      double h = c % 2 ? 1e-5 : 1e-8, keep = y[c];
      y[c] = keep + h;
      dt_rhs_eval(m, d, t, y, f1);
      y[c] = keep - h;
      dt_rhs_eval(m, d, t, y, f2);
      y[c] = keep;
      for (int rr = 0; rr < n; rr++) {
        double fd = (f1[rr] - f2[rr]) / (2 * h);
        worst = fmax(worst, fabs(J[rr * n + c] - fd) / (fabs(fd) + 1e-3));
      }
    }
  }
  print_message("slipping torque-sensing clutch: Jacobian vs differences %.3g (relative)\n", worst);
  assert_true(worst < 1e-5);
  free(vals);
  dt_data_free(d);
  dt_model_free(m);
}

/* The speed balance takes the parts joined to the differential by dampers,
 * not an unrelated part that accelerates (a flywheel driven without drag). */
static void test_open_beside_accelerating_part(void **state) {
  (void)state;
  dtModel *m = compile_yaml(
      "inertias:\n  engine: {J: 0.2}\n  case: {J: 0.05}\n  wL: {J: 1.0}\n  wR: {J: 1.0}\n  flywheel: {J: 2.0}\n"
      "elements:\n  prop: {type: shaft, from: engine, to: case, k: 5.0e3, c: 2}\n"
      "  diff: {type: differential, case: case, left: wL, right: wR}\n"
      "  dragL: {type: damper, from: wL, to: ground, c: 1.0}\n"
      "  dragR: {type: damper, from: wR, to: ground, c: 3.0}\n"
      "loads:\n  - {on: engine, torque: 100}\n  - {on: flywheel, torque: 5}\n"
      "sensors:\n  w: {quantity: speed, of: wL}\n"
      "simulation: {t_end: 1.0, dt_out: 0.1}\n");
  dtError err;
  dt_error_clear(&err);
  dtOpOptions oo = {.load_scale = 1.0, .speed = NAN};
  dtOpPoint op;
  char buf[2048];
  if (dt_operating_point(m, &oo, &op, &err))
    fail_msg("operating point: %s", dt_error_format(&err, buf, sizeof buf));
  int iL = dt_model_inertia(m, "wL"), iR = dt_model_inertia(m, "wR"), iF = dt_model_inertia(m, "flywheel");
  near_abs(op.ratio[iL] * op.comp_speed[op.comp_of[iL]], 50.0, 1e-9 * 50, "left wheel (50 N.m / 1)");
  near_abs(op.ratio[iR] * op.comp_speed[op.comp_of[iR]], 50.0 / 3, 1e-9 * 50, "right wheel (50 N.m / 3)");
  assert_int_equal(op.comp_kind[op.comp_of[iL]], DT_OP_STEADY);
  assert_int_equal(op.comp_kind[op.comp_of[iF]], DT_OP_ACCEL);
  near_abs(op.comp_accel[op.comp_of[iF]], 2.5, 1e-9, "flywheel acceleration");
  dt_op_free(&op);
  dt_model_free(m);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_open),
      cmocka_unit_test(test_split_mu),
      cmocka_unit_test(test_open_operating_point),
      cmocka_unit_test(test_open_beside_accelerating_part),
      cmocka_unit_test(test_sensed_jacobian),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
