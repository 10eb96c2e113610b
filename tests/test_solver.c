/* Solver driver tests (solver/dt_sim.c): repeatability (no hidden state in
 * dtModel or across dtData), the output grid, repeated compile + simulate
 * with parameter overrides (leaks are caught by the sanitizer build), and
 * the event counter. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#define DT_TEST_NAME "test_solver.yaml"
#include "tests/dt_test_util.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/dt_model.h"
#include "core/dt_node.h"
#include "models/dt_loader.h"
#include "solver/dt_internal.h" /* white-box: dtData's discrete-state array */
#include "solver/dt_sim.h"

/* ------------------------------------------------------------------ helpers */

static void run(const dtModel *m, dtData *d, const dtSimOptions *o, dtResult *r) {
  dtError err;
  dt_error_clear(&err);
  int rc = dt_simulate(m, d, o, r, &err);
  if (rc) {
    char buf[2048];
    fail_msg("simulation failed: %s", dt_error_format(&err, buf, sizeof buf));
  }
  assert_int_equal(r->complete, 1);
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

static void assert_same_result(const dtResult *a, const dtResult *b) {
  assert_int_equal(a->ncol, b->ncol);
  assert_int_equal(a->nrow, b->nrow);
  assert_int_equal(a->complete, b->complete);
  for (long i = 0; i < a->nrow * a->ncol; i++)
    if (memcmp(&a->v[i], &b->v[i], sizeof(double)) != 0)
      fail_msg("row %ld column %ld differs: %.17g vs %.17g", i / a->ncol, i % a->ncol, a->v[i], b->v[i]);
}

/* Everything that has discrete state: exact spline with backlash and
 * spacing errors (brackets), a mesh with backlash, Coulomb friction (stick
 * and slip), signals with breaks (ramp, pulse). */
static const char *busy_yaml =
    "model: busy\n"
    "inertias:\n"
    "  motor:  {J: 0.02}\n"
    "  hub:    {J: 5.0e-4}\n"
    "  pinion: {J: 1.0e-3}\n"
    "  gear:   {J: 8.0e-3}\n"
    "  load:   {J: 0.5}\n"
    "elements:\n"
    "  input_shaft: {type: shaft, from: motor, to: hub, k: 1.5e4, c: 0.3}\n"
    "  sp1: {type: spline, from: hub, to: pinion, teeth: 6, k_tooth: 4.0e5, c: 0.5, backlash: 2.0e-4,\n"
    "        spacing_errors: {pattern: linear, alpha: 0.3}, G: exact}\n"
    "  m1: {type: gear_mesh, from: pinion, to: gear, r_from: 0.03, r_to: 0.09, k: 2.0e8, c: 2.0e3,\n"
    "       backlash: 1.0e-6, teeth_from: 20, stiffness_variation: {amplitude: 0.2, phase: 0.0}}\n"
    "  out_shaft: {type: shaft, from: gear, to: load, k: 4.0e4, c: 1.0}\n"
    "  drag: {type: damper, from: load, to: ground, c: 0.05}\n"
    "  brg:  {type: friction, from: gear, to: ground, torque: 0.5}\n"
    "loads:\n"
    "  - {on: motor, torque: {mean: 5.0, harmonics: [{freq: 60.0, amp: 8.0}], ramp: {height: 5.0, duration: 0.02, t0: 0.01}}}\n"
    "  - {on: load, torque: {pulse: {amp: -3.0, width: 30, period: 0.01, t0: 0.005}}}\n"
    "sensors:\n"
    "  motor_speed: {quantity: speed, of: motor}\n"
    "  load_speed:  {quantity: speed, of: load}\n"
    "  sp1_torque:  {quantity: torque, of: sp1}\n"
    "  sp1_contact: {quantity: teeth_in_contact, of: sp1}\n"
    "  brg_mode:    {quantity: mode, of: brg}\n"
    "  m1_delta:    {quantity: relative_angle, of: m1}\n"
    "simulation: {t_end: 0.05, dt_out: 1.0e-4, rtol: 1.0e-7, atol: 1.0e-10}\n"
    "initial: {speed: 0.0}\n";

/* ------------------------------------------------ (a) no hidden state */

static void test_repeatable(void **state) {
  (void)state;
  dtModel *m = compile_yaml(busy_yaml);
  dtError err;
  dtData *d1 = dt_data_new(m, &err), *d2 = dt_data_new(m, &err);
  assert_non_null(d1);
  assert_non_null(d2);
  dtResult r1, r2, r3, r4;
  run(m, d1, NULL, &r1);
  dtStats s1 = *dt_data_stats(d1);
  run(m, d1, NULL, &r2); /* same dtData again */
  dtStats s2 = *dt_data_stats(d1);
  run(m, d2, NULL, &r3); /* a second dtData on the same model */
  dtStats s3 = *dt_data_stats(d2);
  /* the slipping/sticking and rattling must really be exercised */
  int cm = col(m, "brg_mode"), cc = col(m, "sp1_contact");
  int seen_stuck = 0, seen_slip = 0, seen_free = 0, seen_contact = 0;
  for (long i = 0; i < r1.nrow; i++) {
    seen_stuck |= val(&r1, i, cm) == 0.0;
    seen_slip |= val(&r1, i, cm) != 0.0;
    seen_free |= val(&r1, i, cc) == 0.0;
    seen_contact |= val(&r1, i, cc) > 0.0;
  }
  print_message(
      "busy model: %ld rows, %ld steps, %ld events, %ld reinits; stuck %d slip %d, "
      "free %d contact %d\n",
      r1.nrow, s1.steps, s1.events, s1.reinits, seen_stuck, seen_slip, seen_free, seen_contact);
  assert_true(seen_stuck && seen_slip && seen_free && seen_contact);
  /* kinetic energy of the initial state (public helper): 1/2 sum J w^2 */
  {
    const char *ke_yaml =
        "inertias: {a: {J: 0.02, speed: 3.0}, b: {J: 0.5, speed: -2.0}, c: {J: 0.1}}\n"
        "elements:\n"
        "  sp: {type: spline, from: b, to: c, teeth: 4, k_tooth: 1.0e4, G: rigid}\n"
        "  d1: {type: damper, from: a, to: b, c: 1.0}\n"
        "simulation: {t_end: 0.001, dt_out: 1.0e-4}\n";
    dtModel *mk = compile_yaml(ke_yaml);
    dtData *dk = dt_data_new(mk, &err);
    double yk[4];
    assert_int_equal(mk->nbody, 2);
    assert_int_equal(dt_initial_state(mk, dk, yk, &err), 0);
    assert_float_equal(dt_kinetic_energy(mk, yk), 0.5 * 0.02 * 9.0 + 0.5 * 0.6 * 4.0, 1e-15);
    dt_data_free(dk);
    dt_model_free(mk);
  }
  assert_true(s1.events > 0);
  assert_same_result(&r1, &r2);
  assert_same_result(&r1, &r3);
  assert_int_equal(s1.steps, s2.steps);
  assert_int_equal(s1.events, s2.events);
  assert_int_equal(s1.rhs_evals, s2.rhs_evals);
  assert_int_equal(s1.steps, s3.steps);
  assert_int_equal(s1.events, s3.events);
  assert_int_equal(s1.jac_evals, s3.jac_evals);
  /* a different run in between (other tolerance) leaves nothing behind */
  dtSimOptions o = {0};
  o.rtol = 1e-4;
  dtResult rx;
  run(m, d1, &o, &rx);
  dt_result_free(&rx);
  run(m, d1, NULL, &r4);
  assert_same_result(&r1, &r4);
  /* a freshly compiled model gives the same too */
  dtModel *m2 = compile_yaml(busy_yaml);
  dtData *d3 = dt_data_new(m2, &err);
  dtResult r5;
  run(m2, d3, NULL, &r5);
  assert_same_result(&r1, &r5);
  dt_result_free(&r1);
  dt_result_free(&r2);
  dt_result_free(&r3);
  dt_result_free(&r4);
  dt_result_free(&r5);
  dt_data_free(d1);
  dt_data_free(d2);
  dt_data_free(d3);
  dt_model_free(m);
  dt_model_free(m2);
}

/* --------------------------------------------------- (b) the output grid */

/* One inertia, constant torque T0 = 2, J = 0.5: w = 4 t, theta = 2 t^2, so
 * every row's values also say at which time they were taken. */
static const char *accel_yaml =
    "model: accel\n"
    "inertias: {body: {J: 0.5}, other: {J: 0.1}}\n"
    "elements:\n"
    "  sp: {type: spline, from: body, to: other, teeth: 4, k_tooth: 1.0e3, backlash: 1.0e-3}\n"
    "loads: [{on: body, torque: 2.0}, {on: other, torque: 0.4}]\n"
    "sensors:\n"
    "  w: {quantity: speed, of: body}\n"
    "  th: {quantity: angle, of: body}\n"
    "simulation: {t_end: 0.05, dt_out: 1.0e-3, rtol: 1.0e-10, atol: 1.0e-12}\n";

/* t_end/dt_out: the options (0: the model's), te/dto: the effective values */
static void check_grid(const dtModel *m, double t_end, double dt_out, double te, double dto, long expect_rows,
                       int last_is_t_end) {
  dtError err;
  dtData *d = dt_data_new(m, &err);
  dtSimOptions o = {0};
  o.t_end = t_end;
  o.dt_out = dt_out;
  t_end = te;
  dt_out = dto;
  dtResult r;
  run(m, d, &o, &r);
  int cw = col(m, "w"), cth = col(m, "th");
  print_message("grid t_end %g dt_out %g: %ld rows, last t = %.17g\n", t_end, dt_out, r.nrow,
                val(&r, r.nrow - 1, 0));
  assert_int_equal(r.nrow, expect_rows);
  assert_int_equal(r.ncol, 1 + m->nsensor);
  for (long k = 0; k < r.nrow; k++) {
    double t = val(&r, k, 0);
    if (last_is_t_end && k == r.nrow - 1)
      assert_true(t == t_end);
    else
      assert_true(t == k * dt_out);
    assert_float_equal(val(&r, k, cw), 4.0 * t, 1e-9);
    assert_float_equal(val(&r, k, cth), 2.0 * t * t, 1e-10);
  }
  assert_true(val(&r, r.nrow - 1, 0) <= t_end);
  dt_result_free(&r);
  dt_data_free(d);
}

static void test_output_grid(void **state) {
  (void)state;
  dtModel *m = compile_yaml(accel_yaml);
  check_grid(m, 0, 0, 0.05, 1.0e-3, 51, 1);            /* model settings */
  check_grid(m, 0.05, 3.0e-3, 0.05, 3.0e-3, 17, 0);    /* 16 * 3e-3 = 0.048 < t_end */
  check_grid(m, 0.1, 0.1 / 3.0, 0.1, 0.1 / 3.0, 4, 1); /* t_end / dt_out = 3 within rounding */
  check_grid(m, 0.0123, 1.0e-4, 0.0123, 1.0e-4, 124, 1);
  check_grid(m, 0, 2.5e-3, 0.05, 2.5e-3, 21, 1); /* only dt_out overridden */
  dt_model_free(m);

  /* with many events (a rattling spline) rows stay on the grid, strictly rising */
  const char *rattle =
      "inertias: {hub: {J: 0.01, speed: 5.3}, gear: {J: 0.01, speed: -5.3}}\n"
      "elements:\n"
      "  sp: {type: spline, from: hub, to: gear, teeth: 5, k_tooth: 1.0e5, backlash: 1.0e-3,\n"
      "       spacing_errors: {values: [0.0, 3.0e-4, 9.0e-4, 5.0e-4, 1.4e-3]}}\n"
      "sensors: {n: {quantity: teeth_in_contact, of: sp}}\n"
      "simulation: {t_end: 0.02, dt_out: 7.0e-5}\n";
  m = compile_yaml(rattle);
  dtError err;
  dtData *d = dt_data_new(m, &err);
  dtResult r;
  run(m, d, NULL, &r);
  long expect = (long)floor(0.02 / 7.0e-5) + 1;
  print_message("rattle grid: %ld rows (expected %ld), %ld events\n", r.nrow, expect,
                dt_data_stats(d)->events);
  assert_true(dt_data_stats(d)->events > 20);
  assert_int_equal(r.nrow, expect);
  for (long k = 0; k < r.nrow; k++) assert_true(val(&r, k, 0) == k * 7.0e-5);
  dt_result_free(&r);
  dt_data_free(d);
  dt_model_free(m);
}

/* ------------------------------- (c) one document, 50 overrides and runs */

/* Free drive line (no ground connection): the total angular momentum at
 * t_end is T0 * t_end whatever the joint, so every run has a known answer. */
static const char *param_yaml =
    "model: params\n"
    "inertias:\n"
    "  motor:  {J: 0.02}\n"
    "  hub:    {J: 5.0e-4}\n"
    "  pinion: {J: 1.0e-3}\n"
    "elements:\n"
    "  shaft: {type: shaft, from: motor, to: hub, k: 1.5e4, c: 0.3}\n"
    "  sp: {type: spline, from: hub, to: pinion, teeth: 8, k_tooth: 4.0e5, c: 0.5, backlash: 2.0e-4,\n"
    "       spacing_errors: {pattern: linear, alpha: 0.5}, G: exact}\n"
    "loads:\n"
    "  - {on: motor, torque: 1.0}\n"
    "  - {on: pinion, torque: {harmonics: [{freq: 100.0, amp: 2.0}]}}\n"
    "sensors:\n"
    "  wm: {quantity: speed, of: motor}\n"
    "  wh: {quantity: speed, of: hub}\n"
    "  wp: {quantity: speed, of: pinion}\n"
    "simulation: {t_end: 0.02, dt_out: 1.0e-3, rtol: 1.0e-8, atol: 1.0e-10}\n";

static void test_many_overrides(void **state) {
  (void)state;
  dtDoc *doc = parse_yaml(param_yaml);
  static const char *const kinds[4] = {"exact", "approximate", "linear", "rigid"};
  double prev_wp = -HUGE_VAL;
  long events[4] = {0, 0, 0, 0};
  for (int i = 0; i < 50; i++) {
    char T0[32], Jm[32];
    double torque = 1.0 + 0.25 * i, J = 0.02 * (1.0 + 0.01 * i);
    snprintf(T0, sizeof T0, "%.17g", torque);
    snprintf(Jm, sizeof Jm, "%.17g", J);
    set_path(doc, "loads.0.torque", T0);
    set_path(doc, "motor.J", Jm);
    set_path(doc, "sp.G", kinds[i % 4]);
    set_path(doc, "simulation.t_end", i % 2 ? "0.02" : "0.021");
    dtModel *m = compile_doc(doc);
    assert_float_equal(m->inertia[0].J, J, 0);
    assert_int_equal(m->nbody, i % 4 == 3 ? 2 : 3);
    dtError err;
    dtData *d = dt_data_new(m, &err);
    dtResult r;
    run(m, d, NULL, &r);
    double t_end = i % 2 ? 0.02 : 0.021;
    long last = r.nrow - 1;
    assert_true(val(&r, last, 0) == t_end);
    /* angular momentum: T0 t_end + int_0^t_end 2 cos(2 pi 100 t) dt */
    double L = J * val(&r, last, 1) + 5.0e-4 * val(&r, last, 2) + 1.0e-3 * val(&r, last, 3);
    double Lex = torque * t_end + 2.0 * sin(2 * M_PI * 100.0 * t_end) / (2 * M_PI * 100.0);
    assert_float_equal(L, Lex, 1e-7 * Lex);
    events[i % 4] += dt_data_stats(d)->events;
    /* the pinion ends faster as the motor torque grows (same kind, 4 runs apart) */
    if (i % 4 == 0) {
      assert_true(val(&r, last, 3) > prev_wp || i % 2);
      if (i % 2 == 0) prev_wp = val(&r, last, 3);
    }
    dt_result_free(&r);
    dt_data_free(d);
    dt_model_free(m);
  }
  print_message("50 runs: events exact %ld, approximate %ld, linear %ld, rigid %ld\n", events[0], events[1],
                events[2], events[3]);
  assert_true(events[0] > 0 && events[1] > 0);
  assert_int_equal(events[2], 0);
  assert_int_equal(events[3], 0);
  dt_doc_free(doc);
}

/* ----------------------------------------------------- (d) event counter */

static void test_event_counter(void **state) {
  (void)state;
  const char *base =
      "inertias: {hub: {J: 0.01, speed: 5.3}, gear: {J: 0.01, speed: -5.3}}\n"
      "elements:\n"
      "  sp: {type: spline, from: hub, to: gear, teeth: 5, k_tooth: 1.0e5, backlash: 1.0e-3, G: exact}\n"
      "sensors: {n: {quantity: teeth_in_contact, of: sp}}\n"
      "simulation: {t_end: 0.02, dt_out: 1.0e-4}\n";
  const struct {
    const char *G, *backlash;
    int events;
  } cases[4] = {
      {"exact", "1.0e-3", 1}, {"approximate", "1.0e-3", 1}, {"linear", "0", 0}, {"linear", "1.0e-3", 0}};
  for (int c = 0; c < 4; c++) {
    dtDoc *doc = parse_yaml(base);
    set_path(doc, "sp.G", cases[c].G);
    set_path(doc, "sp.backlash", cases[c].backlash);
    dtModel *m = compile_doc(doc);
    dtError err;
    dtData *d = dt_data_new(m, &err);
    dtResult r;
    run(m, d, NULL, &r);
    const dtStats *st = dt_data_stats(d);
    print_message("G %-11s backlash %s: %ld events, %ld reinits, %ld steps\n", cases[c].G, cases[c].backlash,
                  st->events, st->reinits, st->steps);
    if (cases[c].events) {
      /* an impact every half period at least: one flight across the backlash
       * and back takes < 1 ms here.  (Contact changes are kinks, not
       * discontinuities: CVODE is not restarted there, reinits may be 0.) */
      assert_true(st->events > 20);
    } else {
      assert_int_equal(st->events, 0);
      assert_int_equal(st->reinits, 0);
    }
    dt_result_free(&r);
    dt_data_free(d);
    dt_model_free(m);
    dt_doc_free(doc);
  }
  /* gear mesh: backlash > 0 rattles, backlash = 0 does not */
  const char *mesh =
      "inertias: {pin: {J: 1.0e-3, speed: 3.0}, gear: {J: 8.0e-3}}\n"
      "elements:\n"
      "  m1: {type: gear_mesh, from: pin, to: gear, r_from: 0.03, r_to: 0.09, k: 2.0e8, backlash: 1.0e-4}\n"
      "sensors: {d: {quantity: relative_angle, of: m1}}\n"
      "simulation: {t_end: 0.05, dt_out: 1.0e-4}\n";
  for (int c = 0; c < 2; c++) {
    dtDoc *doc = parse_yaml(mesh);
    if (c) set_path(doc, "m1.backlash", "0");
    dtModel *m = compile_doc(doc);
    dtError err;
    dtData *d = dt_data_new(m, &err);
    dtResult r;
    run(m, d, NULL, &r);
    print_message("mesh backlash %s: %ld events\n", c ? "0" : "1e-4", dt_data_stats(d)->events);
    if (c)
      assert_int_equal(dt_data_stats(d)->events, 0);
    else
      assert_true(dt_data_stats(d)->events > 10);
    dt_result_free(&r);
    dt_data_free(d);
    dt_model_free(m);
    dt_doc_free(doc);
  }
}

/* KLU and the dense LU solve the same Newton systems: same answer to solver
 * accuracy (not bit for bit). */
static void test_dense_matches_klu(void **state) {
  (void)state;
  dtModel *m = compile_yaml(busy_yaml);
  dtError err;
  dtData *d = dt_data_new(m, &err);
  dtResult rk, rd;
  dtSimOptions o = {0};
  o.rtol = 1e-9;
  o.atol = 1e-12;
  run(m, d, &o, &rk);
  o.dense_lsolver = 1;
  run(m, d, &o, &rd);
  assert_int_equal(rk.nrow, rd.nrow);
  int cw = col(m, "load_speed");
  double e = 0, wmax = 0;
  for (long i = 0; i < rk.nrow; i++) {
    e = fmax(e, fabs(val(&rk, i, cw) - val(&rd, i, cw)));
    wmax = fmax(wmax, fabs(val(&rk, i, cw)));
  }
  print_message("dense vs KLU: max |load speed difference| %.3g (max %.3g)\n", e, wmax);
  assert_true(e < 1e-5 * wmax);
  dt_result_free(&rk);
  dt_result_free(&rd);
  dt_data_free(d);
  dt_model_free(m);
}

/* A spline with G: linear (or rigid) keeps no discrete state (nms = 0, no
 * root functions), so nothing may write discrete state for it.  dtData.ms
 * holds m->nms doubles plus one spare, calloc'ed: the spare stays 0.0 unless
 * some element writes outside its own slots.  BUG (solver/dt_sim.c,
 * update_brackets): the type's update callback is called for every
 * non-rigid element that has one, also when el->nms == 0; spline's update
 * writes ms[0] and ms[1] at ms_off[e], i.e. into the next element's slots or
 * past the end of d->ms (heap-buffer-overflow under ASan). */
static void test_linear_spline_keeps_no_discrete_state(void **state) {
  (void)state;
  const char *yamls[2] = {
      /* only a linear spline: nms = 0 */
      "inertias: {a: {J: 0.01, speed: 1.0}, b: {J: 0.02}}\n"
      "elements:\n"
      "  sp: {type: spline, from: a, to: b, teeth: 4, k_tooth: 1.0e4, G: linear}\n"
      "simulation: {t_end: 0.001, dt_out: 1.0e-4}\n",
      /* a linear spline after a shaft (no discrete state either) */
      "inertias: {a: {J: 0.01, speed: 1.0}, b: {J: 0.02}, c: {J: 0.03}}\n"
      "elements:\n"
      "  sh: {type: shaft, from: a, to: b, k: 1.0e3}\n"
      "  sp: {type: spline, from: b, to: c, teeth: 4, k_tooth: 1.0e4, c: 0.1, G: linear}\n"
      "simulation: {t_end: 0.001, dt_out: 1.0e-4}\n"};
  for (int c = 0; c < 2; c++) {
    dtModel *m = compile_yaml(yamls[c]);
    assert_int_equal(m->nms, 0);
    assert_int_equal(m->nroots, 0);
    dtError err;
    dtData *d = dt_data_new(m, &err);
    double y[6];
    assert_non_null(d);
    assert_true(d->ms[m->nms] == 0.0);
    assert_int_equal(dt_initial_state(m, d, y, &err), 0);
    if (d->ms[m->nms] != 0.0)
      fail_msg(
          "model %d: dt_initial_state wrote %g into dtData.ms[%d], beyond the model's %d "
          "discrete-state doubles (a G: linear spline has none)",
          c, d->ms[m->nms], m->nms, m->nms);
    dt_data_free(d);
    dt_model_free(m);
  }
}

/* Dense kinks: a 100-inertia chain with 1000-tooth splines whose kinks are
 * 0.0038 a apart. Turning points land exactly on kinks; without a restart
 * there CVODE stops with "root found at and very near t" (CV_ILL_INPUT at
 * t = 0.00303 s before the fix). */
static void test_dense_kinks_run_through(void **state) {
  (void)state;
  size_t cap = 1 << 16, n = 0;
  char *y = malloc(cap);
  assert_non_null(y);
  n += (size_t)snprintf(y + n, cap - n, "model: dense\ninertias:\n");
  for (int i = 1; i <= 100; i++) n += (size_t)snprintf(y + n, cap - n, "  n%d: {J: 0.002}\n", i);
  n += (size_t)snprintf(y + n, cap - n, "elements:\n");
  for (int i = 1; i < 100; i++) {
    if (i % 10 == 5)
      n += (size_t)snprintf(
          y + n, cap - n,
          "  sp%d: {type: spline, from: n%d, to: n%d, teeth: 1000, k_tooth: 4000.0, c: 2.0, "
          "backlash: 0.0001, spacing_errors: {pattern: linear, alpha: 0.003803803804}, G: exact}\n",
          i, i, i + 1);
    else
      n += (size_t)snprintf(y + n, cap - n, "  s%d: {type: shaft, from: n%d, to: n%d, k: 100000.0, c: 1.0}\n",
                            i, i, i + 1);
  }
  n += (size_t)snprintf(
      y + n, cap - n,
      "  drag: {type: damper, from: n100, to: ground, c: 2.0}\n"
      "loads:\n  - {on: n1, torque: {mean: 100.0, harmonics: [{freq: 50.0, amp: 50.0, phase: 0.0}]}}\n"
      "sensors:\n  w1: {quantity: speed, of: n1}\n"
      "simulation: {t_end: 0.005, dt_out: 0.0001, rtol: 1.0e-06, atol: 1.0e-09}\n");
  assert_true(n < cap);
  dtModel *m = compile_yaml(y);
  free(y);
  dtError err;
  dtData *d = dt_data_new(m, &err);
  dtResult r = {0};
  run(m, d, NULL, &r);
  assert_int_equal(r.nrow, 51);
  assert_true(dt_data_stats(d)->events > 1000);
  dt_result_free(&r);
  dt_data_free(d);
  dt_model_free(m);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_dense_kinks_run_through),
      cmocka_unit_test(test_repeatable),
      cmocka_unit_test(test_output_grid),
      cmocka_unit_test(test_dense_matches_klu),
      /* fails: library bug (update_brackets); under ASan it aborts the run here,
       * so the tests that use G: linear come after it */
      cmocka_unit_test(test_linear_spline_keeps_no_discrete_state),
      cmocka_unit_test(test_many_overrides),
      cmocka_unit_test(test_event_counter),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
