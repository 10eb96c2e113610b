/* Operating point and modes (analysis/dt_linear.h): published natural
 * frequencies (Friswell et al., Dynamics of Rotating Machines, 2010, ch. 9,
 * as reproduced by the openTorsion test suite), closed-form frequencies and
 * damping, the load-dependent stiffness of a spline (teeth coming into
 * contact), steady and accelerating operating points, massless nodes, the
 * banded solver against the dense one. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#define DT_TEST_NAME "test_modes.yaml"
#include "tests/dt_test_util.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "analysis/dt_linear.h"

static void op_and_modes(const dtModel *m, double scale, dtModesOptions *mo, dtOpPoint *op, dtModes *md) {
  dtError err;
  dt_error_clear(&err);
  dtOpOptions oo = {.load_scale = scale, .speed = NAN};
  char buf[2048];
  if (dt_operating_point(m, &oo, op, &err))
    fail_msg("operating point: %s", dt_error_format(&err, buf, sizeof buf));
  if (dt_modes(m, op, mo, md, &err)) fail_msg("modes: %s", dt_error_format(&err, buf, sizeof buf));
}

/* non-rigid frequencies, ascending */
static int elastic(const dtModes *md, double *f, int cap) {
  int k = 0;
  for (int i = 0; i < md->nmodes && k < cap; i++)
    if (!md->rigid[i]) f[k++] = md->freq_hz[i];
  return k;
}

static double round_to(double x, int digits) {
  double s = pow(10.0, digits);
  return round(x * s) / s;
}

static void check_published(const char *yaml, const double *want, int nwant, int digits, int nrigid) {
  dtModel *m = compile_yaml(yaml);
  dtOpPoint op;
  dtModes md;
  op_and_modes(m, 1.0, NULL, &op, &md);
  double f[32];
  int nr = 0;
  for (int i = 0; i < md.nmodes; i++) nr += md.rigid[i];
  assert_int_equal(nr, nrigid);
  int n = elastic(&md, f, 32);
  assert_int_equal(n, nwant);
  for (int i = 0; i < n; i++) {
    if (fabs(round_to(f[i], digits) - want[i]) > 0.5 * pow(10.0, -digits))
      fail_msg("mode %d: %.*f Hz, published %.*f Hz", i + 1, digits + 3, f[i], digits, want[i]);
  }
  dt_modes_free(&md);
  dt_op_free(&op);
  dt_model_free(m);
}

#define TAIL "sensors: {s: {quantity: speed, of: %s}}\nsimulation: {t_end: 0.1, dt_out: 1.0e-3}\n"

/* openTorsion test_shaft: 211.4 and 8.3 kg.m2 on 9.775e6 N.m/rad: 176.1 Hz */
static void test_two_inertias(void **state) {
  (void)state;
  static const char y[] =
      "model: two\ninertias: {a: {J: 211.4}, b: {J: 8.3}}\n"
      "elements: {k: {type: shaft, from: a, to: b, k: 9.775e6}}\n"
      "sensors: {s: {quantity: speed, of: a}}\nsimulation: {t_end: 0.1, dt_out: 1.0e-3}\n";
  const double want[] = {176.1};
  check_published(y, want, 1, 1, 1);
}

/* Friswell example 9.7.1: five-inertia chain 81.21, 141.21, 378.95, 536.36 Hz */
static void test_friswell_971(void **state) {
  (void)state;
  static const char y[] =
      "model: ex971\ninertias:\n  d1: {J: 3.5e-3}\n  d2: {J: 3.5e-3}\n  d3: {J: 3.5e-3}\n"
      "  d4: {J: 0.15}\n  d5: {J: 0.05}\nelements:\n"
      "  k1: {type: shaft, from: d1, to: d2, k: 12e3}\n  k2: {type: shaft, from: d2, to: d3, k: 12e3}\n"
      "  k3: {type: shaft, from: d3, to: d4, k: 14e3}\n  k4: {type: shaft, from: d4, to: d5, k: 10e3}\n"
      "sensors: {s: {quantity: speed, of: d1}}\nsimulation: {t_end: 0.1, dt_out: 1.0e-3}\n";
  const double want[] = {81.21, 141.21, 378.95, 536.36};
  check_published(y, want, 4, 2, 1);
}

/* Friswell geared system (openTorsion test_friswell_pagex): motor, a 1:1
 * gear pair, two rotors: 425.4, 634.1, 3247.2 Hz */
static void test_friswell_geared(void **state) {
  (void)state;
  static const char y[] =
      "model: geared\ninertias:\n  m: {J: 400e-6}\n  g1: {J: 25e-6}\n  g2: {J: 25e-6}\n"
      "  r1: {J: 700e-6}\n  r2: {J: 700e-6}\nelements:\n"
      "  km: {type: shaft, from: m, to: g1, k: 10000}\n"
      "  mesh: {type: ideal_gear, from: g1, to: g2, ratio: -1}\n"
      "  kr1: {type: shaft, from: g2, to: r1, k: 5000}\n  kr2: {type: shaft, from: g1, to: r2, k: 5000}\n"
      "sensors: {s: {quantity: speed, of: m}}\nsimulation: {t_end: 0.1, dt_out: 1.0e-3}\n";
  const double want[] = {425.4, 634.1, 3247.2};
  check_published(y, want, 3, 1, 1);
}

/* Friswell example 9.6.3: branched geared system, shafts from dimensions
 * (G = 68 GPa, massless): 10.304, 20.479, 24.423 Hz */
static void test_friswell_963(void **state) {
  (void)state;
  double G = 68e9;
  double k1 = G * M_PI * pow(0.2, 4) / 32 / 2.5, k2 = G * M_PI * pow(0.25, 4) / 32 / 3.5;
  char y[2048];
  snprintf(
      y, sizeof y,
      "model: ex963\ninertias:\n  d0: {J: 3200}\n  g1: {J: 200}\n  g2: {J: 200}\n  g3: {J: 800}\n"
      "  g4: {J: 800}\n  d5: {J: 450}\n  d6: {J: 450}\nelements:\n"
      "  s1: {type: shaft, from: d0, to: g1, k: %.17g}\n"
      "  p12: {type: ideal_gear, from: g1, to: g2, teeth: [50, 50]}\n"
      "  p13: {type: ideal_gear, from: g1, to: g3, ratio: -1.6}\n"
      "  p24: {type: ideal_gear, from: g2, to: g4, ratio: -1.6}\n"
      "  s2: {type: shaft, from: g3, to: d5, k: %.17g}\n  s3: {type: shaft, from: g4, to: d6, k: %.17g}\n"
      "sensors: {s: {quantity: speed, of: d0}}\nsimulation: {t_end: 0.1, dt_out: 1.0e-3}\n",
      k1, k2, k2);
  const double want[] = {10.304, 20.479, 24.423};
  check_published(y, want, 3, 3, 1);
}

/* spline between a grounded shaft and a loaded inertia: the teeth in
 * contact and the natural frequencies step with the load as the spacing
 * errors let one tooth after another take load */
static void test_spline_stiffness_steps(void **state) {
  (void)state;
  const double ks = 2e4, kt = 1e4, a = 1e-3, al = 0.5, J1 = 0.01, J2 = 0.02;
  const int n = 5;
  double fprev = 0.0;
  for (int r = 1; r <= n; r++) {
    double x = 1 + (r - 0.5) * al, G = 0;
    for (int i = 1; i <= r; i++) G += x - 1 - (i - 1) * al;
    double T = kt * a * G;
    char y[2048];
    snprintf(y, sizeof y,
             "model: steps\ninertias: {j1: {J: %g}, j2: {J: %g}}\nelements:\n"
             "  base: {type: shaft, from: j1, to: ground, k: %g}\n"
             "  sp: {type: spline, from: j1, to: j2, teeth: %d, k_tooth: %g, c: 0, backlash: %g,\n"
             "       spacing_errors: {pattern: linear, alpha: %g}, G: exact}\n"
             "loads: [{on: j2, torque: %.17g}]\n"
             "sensors: {s: {quantity: speed, of: j1}}\nsimulation: {t_end: 0.1, dt_out: 1.0e-3}\n",
             J1, J2, ks, n, kt, a, al, -T);
    dtModel *m = compile_yaml(y);
    dtOpPoint op;
    dtModes md;
    op_and_modes(m, 1.0, NULL, &op, &md);
    int sp = dt_model_elem(m, "sp");
    assert_int_equal(op.comp_kind[0], DT_OP_STATIC);
    assert_true(fabs(op.torque[sp] - T) < 1e-9 * T);
    assert_true(fabs(op.rel[sp] - x * a) < 1e-9 * a);
    assert_int_equal((int)op.contact[sp], r);
    /* 2-DOF: K = [[ks + kr, -kr], [-kr, kr]], kr = r kt */
    double kr = r * kt, A = J1 * J2, B = -((ks + kr) * J2 + kr * J1), C = ks * kr;
    double l1 = (-B - sqrt(B * B - 4 * A * C)) / (2 * A), l2 = (-B + sqrt(B * B - 4 * A * C)) / (2 * A);
    double f[4];
    assert_int_equal(elastic(&md, f, 4), 2);
    assert_true(fabs(f[0] - sqrt(l1) / (2 * M_PI)) < 1e-9 * f[0]);
    assert_true(fabs(f[1] - sqrt(l2) / (2 * M_PI)) < 1e-9 * f[1]);
    assert_true(f[1] > fprev * 1.05); /* a visible step per tooth */
    fprev = f[1];
    dt_modes_free(&md);
    dt_op_free(&op);
    dt_model_free(m);
  }
}

/* one degree of freedom: zeta = c / (2 sqrt(k J)), f_d = f sqrt(1 - zeta^2) */
static void test_damping_ratio(void **state) {
  (void)state;
  dtModel *m = compile_yaml(
      "model: sdof\ninertias: {j: {J: 2}}\n"
      "elements: {k: {type: shaft, from: j, to: ground, k: 800, c: 4}}\n"
      "sensors: {s: {quantity: speed, of: j}}\nsimulation: {t_end: 0.1, dt_out: 1.0e-3}\n");
  dtOpPoint op;
  dtModes md;
  op_and_modes(m, 1.0, NULL, &op, &md);
  assert_int_equal(md.nmodes, 1);
  double f = sqrt(400.0) / (2 * M_PI), z = 4 / (2 * sqrt(1600.0));
  assert_true(fabs(md.freq_hz[0] - f) < 1e-12 * f);
  assert_true(fabs(md.zeta[0] - z) < 1e-10);
  assert_true(fabs(md.dfreq_hz[0] - f * sqrt(1 - z * z)) < 1e-10 * f);
  assert_string_equal(md.damped_method, "state-space dgeev");
  dt_modes_free(&md);
  dt_op_free(&op);
  dt_model_free(m);
}

/* steady rotation: drive T balanced by viscous drag c and Coulomb bearing
 * friction Tf: w = (T - Tf) / c, every shaft carries its share */
static void test_steady_operating_point(void **state) {
  (void)state;
  dtModel *m = compile_yaml(
      "model: steady\ninertias: {motor: {J: 0.02}, load: {J: 0.5}}\nelements:\n"
      "  sh: {type: shaft, from: motor, to: load, k: 1.5e4, c: 0.3}\n"
      "  drag: {type: damper, from: load, to: ground, c: 0.05}\n"
      "  brg: {type: friction, from: load, to: ground, torque: 2.0}\n"
      "loads: [{on: motor, torque: {mean: 12.0, harmonics: [{freq: 60, amp: 30, phase: 0}]}}]\n"
      "sensors: {s: {quantity: speed, of: motor}}\nsimulation: {t_end: 0.1, dt_out: 1.0e-3}\n"
      "initial: {speed: 10}\n");
  dtOpPoint op;
  dtModes md;
  op_and_modes(m, 1.0, NULL, &op, &md);
  assert_int_equal(op.ncomp, 1);
  assert_int_equal(op.comp_kind[0], DT_OP_STEADY);
  double w = (12.0 - 2.0) / 0.05;
  assert_true(fabs(op.comp_speed[0] - w) < 1e-9 * w);
  int sh = dt_model_elem(m, "sh");
  assert_true(fabs(op.torque[sh] - 12.0) < 1e-9);
  assert_true(fabs(op.rel[sh] - 12.0 / 1.5e4) < 1e-12);
  /* the y of the operating point is a state the simulator accepts */
  assert_true(fabs(op.y[1] - w) < 1e-9 * w && fabs(op.y[3] - w) < 1e-9 * w);
  dt_modes_free(&md);
  dt_op_free(&op);
  dt_model_free(m);
}

/* no drag: the chain accelerates uniformly, A = T / sum J; each shaft
 * carries the inertia torque of what lies behind it */
static void test_accelerating_operating_point(void **state) {
  (void)state;
  dtModel *m = compile_yaml(
      "model: accel\ninertias: {a: {J: 1}, b: {J: 2}, c: {J: 3}}\nelements:\n"
      "  ab: {type: shaft, from: a, to: b, k: 1e4}\n"
      "  bc: {type: spline, from: b, to: c, teeth: 10, k_tooth: 1e3, c: 0, backlash: 1e-3, G: exact}\n"
      "loads: [{on: a, torque: 60}]\n"
      "sensors: {s: {quantity: speed, of: a}}\nsimulation: {t_end: 0.1, dt_out: 1.0e-3}\n");
  dtOpPoint op;
  dtModes md;
  op_and_modes(m, 1.0, NULL, &op, &md);
  assert_int_equal(op.comp_kind[0], DT_OP_ACCEL);
  assert_true(fabs(op.comp_accel[0] - 10.0) < 1e-9);
  assert_true(fabs(op.torque[dt_model_elem(m, "ab")] - 50.0) < 1e-9);
  int bc = dt_model_elem(m, "bc");
  assert_true(fabs(op.torque[bc] - 30.0) < 1e-9);
  assert_int_equal((int)op.contact[bc], 10);
  /* spline: T = n kt (phi - a) with all teeth loaded */
  assert_true(fabs(op.rel[bc] - (1e-3 + 30.0 / 1e4)) < 1e-12);
  /* half the load scale halves the torques */
  dt_modes_free(&md);
  dt_op_free(&op);
  op_and_modes(m, 0.5, NULL, &op, &md);
  assert_true(fabs(op.torque[bc] - 15.0) < 1e-9);
  dt_modes_free(&md);
  dt_op_free(&op);
  dt_model_free(m);
}

/* a supported gear (housing on a spring) with a massless output node:
 * theta_out = theta_s / 3 + 2 theta_h / 3, so K = k v v' + k_h e_h e_h' with
 * v = (1/3, 2/3, -1); every frequency found must be a root of
 * det(K - w^2 M) (computed here by the 3x3 rule), one mode is rigid.
 * A gear mesh's frequency is sqrt(k (r1^2/J1 + r2^2/J2)) with its stiffness
 * variation averaged out. */
static double det3(const double a[9]) {
  return a[0] * (a[4] * a[8] - a[5] * a[7]) - a[1] * (a[3] * a[8] - a[5] * a[6]) +
         a[2] * (a[3] * a[7] - a[4] * a[6]);
}

static void test_massless_and_mesh(void **state) {
  (void)state;
  dtModel *m = compile_yaml(
      "model: bearing\ninertias: {s: {J: 1}, out: {J: 0}, h: {J: 5}, l: {J: 50}}\nelements:\n"
      "  g: {type: ideal_gear, from: s, to: out, support: h, ratio: 3}\n"
      "  k: {type: shaft, from: out, to: l, k: 1000}\n  kh: {type: shaft, from: h, to: ground, k: 1e5}\n"
      "sensors: {s: {quantity: speed, of: s}}\nsimulation: {t_end: 0.1, dt_out: 1.0e-3}\n");
  dtOpPoint op;
  dtModes md;
  op_and_modes(m, 1.0, NULL, &op, &md);
  assert_int_equal(md.nmodes, 3);
  assert_int_equal(md.rigid[0], 1);
  const double v[3] = {1.0 / 3, 2.0 / 3, -1}, Md[3] = {1, 5, 50};
  for (int q = 1; q < 3; q++) {
    double l = pow(2 * M_PI * md.freq_hz[q], 2), A[9], A0[9];
    for (int i = 0; i < 3; i++)
      for (int j = 0; j < 3; j++) {
        A0[3 * i + j] = 1000 * v[i] * v[j] + (i == 1 && j == 1 ? 1e5 : 0);
        A[3 * i + j] = A0[3 * i + j] - (i == j ? l * Md[i] : 0);
      }
    /* relative to the size of the determinant's terms */
    double scale = fabs(l * Md[0] * l * Md[1] * l * Md[2]) + fabs(det3(A0)) + 1e5 * 1000 * l * 50;
    assert_true(fabs(det3(A)) < 1e-9 * scale);
  }
  dt_modes_free(&md);
  dt_op_free(&op);
  dt_model_free(m);
  m = compile_yaml(
      "model: mesh\ninertias: {p: {J: 1e-3}, g: {J: 8e-3}}\nelements:\n"
      "  m1: {type: gear_mesh, from: p, to: g, r_from: 0.03, r_to: 0.09, k: 2e8, c: 0, backlash: 1e-5,\n"
      "       teeth_from: 20, stiffness_variation: {amplitude: 0.3, phase: 0.4}}\n"
      "  tie: {type: shaft, from: g, to: ground, k: 1e3}\n"
      "loads: [{on: p, torque: 5}]\n"
      "sensors: {s: {quantity: speed, of: p}}\nsimulation: {t_end: 0.1, dt_out: 1.0e-3}\n");
  op_and_modes(m, 1.0, NULL, &op, &md);
  int m1 = dt_model_elem(m, "m1");
  assert_true(op.contact[m1] > 0);
  /* K = [[k r1^2, -k r1 r2], [-k r1 r2, k r2^2 + kt]] */
  double k = 2e8, r1 = 0.03, r2 = 0.09, kt = 1e3, J1 = 1e-3, J2 = 8e-3;
  double A = J1 * J2, B = -(k * r1 * r1 * J2 + (k * r2 * r2 + kt) * J1), C = k * r1 * r1 * kt;
  double l2 = (-B + sqrt(B * B - 4 * A * C)) / (2 * A), l1 = C / (A * l2);
  assert_true(fabs(md.freq_hz[0] - sqrt(l1) / (2 * M_PI)) < 1e-8 * md.freq_hz[0]);
  assert_true(fabs(md.freq_hz[1] - sqrt(l2) / (2 * M_PI)) < 1e-8 * md.freq_hz[1]);
  /* the mesh governs the high mode */
  assert_int_equal(md.govern[1], m1);
  double s = 0;
  for (int e = 0; e < md.nelem; e++) s += md.energy[md.nelem + e];
  assert_true(fabs(s - 1.0) < 1e-12);
  dt_modes_free(&md);
  dt_op_free(&op);
  dt_model_free(m);
}

/* a chain of 300 inertias: the banded solver (forced by a low dense limit)
 * gives the dense solver's frequencies and shapes */
static void test_banded_equals_dense(void **state) {
  (void)state;
  int N = 300;
  size_t cap = (size_t)N * 160 + 512;
  char *y = malloc(cap);
  assert_non_null(y);
  size_t o = (size_t)snprintf(y, cap, "model: chain\ninertias:\n");
  for (int i = 0; i < N; i++)
    o += (size_t)snprintf(y + o, cap - o, "  j%d: {J: %g}\n", i, 0.01 * (1 + (i % 7)));
  o += (size_t)snprintf(y + o, cap - o, "elements:\n");
  for (int i = 0; i + 1 < N; i++)
    o += (size_t)snprintf(y + o, cap - o, "  k%d: {type: shaft, from: j%d, to: j%d, k: %g, c: 0.1}\n", i, i,
                          i + 1, 1e4 * (1 + (i % 3)));
  snprintf(y + o, cap - o, TAIL, "j0");
  dtModel *m = compile_yaml(y);
  free(y);
  dtOpPoint op;
  dtModes dense, band;
  dtModesOptions md = {.max_shapes = 6}, mb = {.max_shapes = 6, .dense_limit = 10};
  op_and_modes(m, 1.0, &md, &op, &dense);
  dt_op_free(&op);
  op_and_modes(m, 1.0, &mb, &op, &band);
  assert_true(strncmp(band.method, "banded", 6) == 0);
  assert_int_equal(band.nmodes, dense.nmodes);
  for (int k = 0; k < N; k++) {
    assert_int_equal(band.rigid[k], dense.rigid[k]);
    if (!dense.rigid[k] && fabs(band.freq_hz[k] - dense.freq_hz[k]) > 1e-8 * dense.freq_hz[k])
      fail_msg("mode %d: banded %.12g Hz, dense %.12g Hz", k + 1, band.freq_hz[k], dense.freq_hz[k]);
  }
  for (int k = 1; k < 6; k++) {
    double dmax = 0;
    for (int i = 0; i < N; i++) {
      double d = fabs(band.shape[k * N + i] - dense.shape[k * N + i]);
      if (d > dmax) dmax = d;
    }
    assert_true(dmax < 1e-6);
    assert_true(fabs(band.zeta[k] - dense.zeta[k]) < 1e-3 * dense.zeta[k] + 1e-9);
  }
  dt_modes_free(&dense);
  dt_modes_free(&band);
  dt_op_free(&op);
  dt_model_free(m);
}

/* a rigid spline still reports its torque at the operating point; with one
 * body fewer the modes lose the spline's mode */
static void test_rigid_spline_torque(void **state) {
  (void)state;
  static const char y[] =
      "model: rig\ninertias: {a: {J: 0.02}, b: {J: 5e-4}, c: {J: 0.5}}\nelements:\n"
      "  s1: {type: shaft, from: a, to: b, k: 1.5e4}\n"
      "  sp: {type: spline, from: b, to: c, teeth: 24, k_tooth: 4e5, c: 1, backlash: 2e-4, G: %s}\n"
      "  drag: {type: damper, from: c, to: ground, c: 0.05}\n"
      "loads: [{on: a, torque: 50}]\n"
      "sensors: {s: {quantity: speed, of: a}}\nsimulation: {t_end: 0.1, dt_out: 1.0e-3}\n";
  char buf[1024];
  snprintf(buf, sizeof buf, y, "rigid");
  dtModel *m = compile_yaml(buf);
  dtOpPoint op;
  dtModes md;
  op_and_modes(m, 1.0, NULL, &op, &md);
  int sp = dt_model_elem(m, "sp");
  assert_true(fabs(op.torque[sp] - 50.0) < 1e-9);
  assert_int_equal(md.nmodes, 2);
  dt_modes_free(&md);
  dt_op_free(&op);
  dt_model_free(m);
  snprintf(buf, sizeof buf, y, "linear");
  m = compile_yaml(buf);
  op_and_modes(m, 1.0, NULL, &op, &md);
  assert_true(fabs(op.torque[sp] - 50.0) < 1e-9);
  assert_int_equal(md.nmodes, 3);
  dt_modes_free(&md);
  dt_op_free(&op);
  dt_model_free(m);
}

/* a drive below the Coulomb friction to ground cannot start the train: the
 * friction holds it (its inertia is then fixed), the shaft carries the
 * drive statically and the only mode is J1 on the shaft; above the friction
 * it slips and the train turns steadily against the drag */
static void test_friction_held(void **state) {
  (void)state;
  static const char y[] =
      "model: held\ninertias: {a: {J: 0.01}, b: {J: 0.5}}\nelements:\n"
      "  sh: {type: shaft, from: a, to: b, k: 4000}\n"
      "  brg: {type: friction, from: b, to: ground, torque: 2.0}\n"
      "  drag: {type: damper, from: b, to: ground, c: 0.1}\n"
      "loads: [{on: a, torque: %g}]\n"
      "sensors: {s: {quantity: speed, of: a}}\nsimulation: {t_end: 0.1, dt_out: 1.0e-3}\n";
  char buf[1024];
  snprintf(buf, sizeof buf, y, 1.5);
  dtModel *m = compile_yaml(buf);
  dtOpPoint op;
  dtModes md;
  op_and_modes(m, 1.0, NULL, &op, &md);
  int sh = dt_model_elem(m, "sh"), brg = dt_model_elem(m, "brg");
  assert_int_equal(op.comp_kind[0], DT_OP_STATIC);
  assert_int_equal(op.locked[brg], 1);
  assert_true(fabs(op.torque[sh] - 1.5) < 1e-9);
  assert_true(fabs(op.rel[sh] - 1.5 / 4000) < 1e-12);
  assert_int_equal(md.nmodes, 1);
  assert_true(fabs(md.freq_hz[0] - sqrt(4000 / 0.01) / (2 * M_PI)) < 1e-9 * md.freq_hz[0]);
  dt_modes_free(&md);
  dt_op_free(&op);
  dt_model_free(m);
  snprintf(buf, sizeof buf, y, 3.0);
  m = compile_yaml(buf);
  op_and_modes(m, 1.0, NULL, &op, &md);
  assert_int_equal(op.comp_kind[0], DT_OP_STEADY);
  assert_int_equal(op.locked[brg], 0);
  assert_true(fabs(op.comp_speed[0] - (3.0 - 2.0) / 0.1) < 1e-9);
  assert_int_equal(md.nmodes, 2);
  assert_int_equal(md.rigid[0], 1);
  dt_modes_free(&md);
  dt_op_free(&op);
  dt_model_free(m);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_two_inertias),           cmocka_unit_test(test_friswell_971),
      cmocka_unit_test(test_friswell_geared),        cmocka_unit_test(test_friswell_963),
      cmocka_unit_test(test_spline_stiffness_steps), cmocka_unit_test(test_damping_ratio),
      cmocka_unit_test(test_steady_operating_point), cmocka_unit_test(test_accelerating_operating_point),
      cmocka_unit_test(test_massless_and_mesh),      cmocka_unit_test(test_banded_equals_dense),
      cmocka_unit_test(test_rigid_spline_torque),    cmocka_unit_test(test_friction_held),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
