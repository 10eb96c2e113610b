/* Element conformance harness: for every element type (and the solver's
 * combined rows of rigid bodies and stuck friction clusters) the analytic
 * Jacobian dt_jac_eval (CSR on m->rowptr/m->colind) must equal central finite
 * differences of dt_rhs_eval at random states away from kinks, entry by entry
 * over the whole dense matrix (so a nonzero outside the pattern is caught),
 * and every element must carry zero torque at the unloaded state. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#define DT_TEST_NAME "test_jacobian.yaml"
#include "tests/dt_test_util.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/dt_model.h"
#include "core/dt_node.h"
#include "models/dt_loader.h"
#include "solver/dt_sim.h"

/* ------------------------------------------------------------------ helpers */

static double urand(uint64_t *st) {
  *st ^= *st << 13;
  *st ^= *st >> 7;
  *st ^= *st << 17;
  return (double)(*st >> 11) / 9007199254740992.0;
}

static int sensor_index(const dtModel *m, const char *name) {
  for (int s = 0; s < m->nsensor; s++)
    if (strcmp(m->sensor[s].name, name) == 0) return s;
  fail_msg("no sensor '%s'", name);
  return -1;
}

/* A kink of the right-hand side: the relative quantity of an element (its
 * relative_angle sensor: phi for splines, delta for meshes) at which the
 * torque has a corner.  States closer than margin are resampled. */
typedef struct {
  const char *sensor;
  int nk;
  double k[24];
} Kinks;

typedef struct {
  const char *name;
  const char *yaml;
  double ang; /* random body angles in [-ang, ang] [rad] */
  double spd; /* random body speeds in [-spd, spd] [rad/s] */
  int nkinks;
  Kinks kinks[3];
  int expect_bodies;       /* m->nbody */
  const char *mode_sensor; /* mode sensor that must read this after dt_initial_state */
  double mode_value;
  const char *mode_sensor2; /* a second one (NULL: none) */
  double mode_value2;
} Case;

/* Dense analytic Jacobian from the CSR values. */
static void dense_jac(const dtModel *m, const double *vals, double *A) {
  int n = m->nstate;
  memset(A, 0, (size_t)n * (size_t)n * sizeof *A);
  for (int r = 0; r < n; r++)
    for (int k = m->rowptr[r]; k < m->rowptr[r + 1]; k++) A[(size_t)r * n + m->colind[k]] = vals[k];
}

static int near_kink(const Case *c, const dtModel *m, dtData *d, const double *y, double margin, double *sv) {
  if (c->nkinks == 0) return 0;
  dt_sensors_eval(m, d, 0.0, y, sv);
  for (int q = 0; q < c->nkinks; q++) {
    double rel = sv[sensor_index(m, c->kinks[q].sensor)];
    for (int j = 0; j < c->kinks[q].nk; j++)
      if (fabs(rel - c->kinks[q].k[j]) < margin) return 1;
  }
  return 0;
}

static void check_case(void **state) {
  const Case *c = *state;
  dtDoc *doc = parse_yaml(c->yaml);
  dtModel *m = compile_doc(doc);
  dtError err;
  dt_error_clear(&err);
  dtData *d = dt_data_new(m, &err);
  assert_non_null(d);
  int n = m->nstate;
  assert_int_equal(m->nbody, c->expect_bodies);
  assert_int_equal(n, 2 * m->nbody);
  /* the pattern is sane: sorted unique columns, diagonal present */
  for (int r = 0; r < n; r++) {
    assert_true(m->diag[r] >= m->rowptr[r] && m->diag[r] < m->rowptr[r + 1]);
    for (int k = m->rowptr[r] + 1; k < m->rowptr[r + 1]; k++) assert_true(m->colind[k] > m->colind[k - 1]);
  }
  double *y = calloc((size_t)n, sizeof *y), *yp = calloc((size_t)n, sizeof *yp);
  double *f1 = calloc((size_t)n, sizeof *f1), *f2 = calloc((size_t)n, sizeof *f2);
  double *A = calloc((size_t)n * (size_t)n, sizeof *A), *F = calloc((size_t)n * (size_t)n, sizeof *F);
  double *vals = calloc((size_t)m->nnz + 1, sizeof *vals), *sv = calloc((size_t)m->nsensor + 1, sizeof *sv);
  assert_true(y && yp && f1 && f2 && A && F && vals && sv);
  assert_int_equal(dt_initial_state(m, d, y, &err), 0);
  if (c->mode_sensor) {
    dt_sensors_eval(m, d, 0.0, y, sv);
    if (c->mode_sensor) assert_true(sv[sensor_index(m, c->mode_sensor)] == c->mode_value);
    if (c->mode_sensor2) assert_true(sv[sensor_index(m, c->mode_sensor2)] == c->mode_value2);
  }
  uint64_t rng = 0x9E3779B97F4A7C15ull ^ (uint64_t)strlen(c->name) * 1315423911ull;
  double ha = 1e-6 * c->ang, hw = 1e-6 * c->spd, worst = 0;
  int nstates = 0, tries = 0, nfree[3] = {0, 0, 0}, ncontact[3] = {0, 0, 0};
  while (nstates < 40) {
    assert_true(++tries < 10000);
    for (int b = 0; b < m->nbody; b++) {
      y[2 * b] = c->ang * (2 * urand(&rng) - 1);
      y[2 * b + 1] = c->spd * (2 * urand(&rng) - 1);
    }
    /* a perturbation of one angle moves a relative quantity by <= r * ha */
    if (near_kink(c, m, d, y, 20 * ha, sv)) continue;
    nstates++;
    /* coverage: states in the backlash and in contact for every joint */
    for (int q = 0; q < c->nkinks; q++) {
      double rel = fabs(sv[sensor_index(m, c->kinks[q].sensor)]), kmin = HUGE_VAL;
      for (int j = 0; j < c->kinks[q].nk; j++)
        if (c->kinks[q].k[j] != 0.0) kmin = fmin(kmin, fabs(c->kinks[q].k[j])); /* |w| kinks at 0 */
      if (rel < kmin)
        nfree[q]++;
      else
        ncontact[q]++;
    }
    double t = 0.0137 * nstates;
    assert_int_equal(dt_jac_eval(m, d, t, y, vals), 0);
    dense_jac(m, vals, A);
    for (int j = 0; j < n; j++) {
      double h = (j % 2 == 0) ? ha : hw;
      memcpy(yp, y, (size_t)n * sizeof *yp);
      yp[j] = y[j] + h;
      assert_int_equal(dt_rhs_eval(m, d, t, yp, f1), 0);
      yp[j] = y[j] - h;
      assert_int_equal(dt_rhs_eval(m, d, t, yp, f2), 0);
      for (int r = 0; r < n; r++) F[(size_t)r * n + j] = (f1[r] - f2[r]) / (2 * h);
    }
    for (int r = 0; r < n; r++) {
      double norm = 0;
      for (int j = 0; j < n; j++)
        norm = fmax(norm, fmax(fabs(F[(size_t)r * n + j]), fabs(A[(size_t)r * n + j])));
      for (int j = 0; j < n; j++) {
        double a = A[(size_t)r * n + j], fd = F[(size_t)r * n + j], e = fabs(a - fd);
        double rel = norm > 0 ? e / norm : 0;
        if (rel > worst) worst = rel;
        if (!(e <= 1e-5 * norm))
          fail_msg("%s: state %d: J[%d][%d] analytic %.9g, finite differences %.9g (row norm %.3g)", c->name,
                   nstates, r, j, a, fd, norm);
      }
    }
  }
  print_message("%-28s %d bodies, nnz %3d, %d random states (%d drawn): max |J - J_fd| / row norm = %.2g\n",
                c->name, m->nbody, m->nnz, nstates, tries, worst);
  for (int q = 0; q < c->nkinks; q++) {
    print_message("    %s: %d states in the backlash, %d in contact\n", c->kinks[q].sensor, nfree[q],
                  ncontact[q]);
    assert_true(nfree[q] >= 2 && ncontact[q] >= 2);
  }
  free(y);
  free(yp);
  free(f1);
  free(f2);
  free(A);
  free(F);
  free(vals);
  free(sv);
  dt_data_free(d);
  dt_model_free(m);

  /* Unloaded state: no loads, everything at rest (friction stuck), y = 0:
   * every element torque and every acceleration is exactly zero. */
  dt_node_map_remove(doc->root, "loads");
  dt_node_map_remove(doc->root, "initial");
  dtNode *ins = dt_node_get(doc->root, "inertias");
  for (size_t i = 0; i < ins->n; i++) {
    dt_node_map_remove(ins->items[i], "speed");
    dt_node_map_remove(ins->items[i], "angle");
  }
  m = compile_doc(doc);
  d = dt_data_new(m, &err);
  assert_non_null(d);
  n = m->nstate;
  y = calloc((size_t)n, sizeof *y);
  f1 = calloc((size_t)n, sizeof *f1);
  sv = calloc((size_t)m->nsensor + 1, sizeof *sv);
  assert_int_equal(dt_initial_state(m, d, y, &err), 0);
  for (int j = 0; j < n; j++) assert_true(y[j] == 0.0);
  assert_int_equal(dt_rhs_eval(m, d, 0.0, y, f1), 0);
  for (int j = 0; j < n; j++) assert_true(f1[j] == 0.0);
  assert_int_equal(dt_sensors_eval(m, d, 0.0, y, sv), 0);
  int ntq = 0;
  for (int s = 0; s < m->nsensor; s++)
    if (m->sensor[s].q == DT_Q_TORQUE) {
      ntq++;
      if (sv[s] != 0.0)
        fail_msg("%s: sensor '%s' = %g at the unloaded state", c->name, m->sensor[s].name, sv[s]);
    }
  assert_true(ntq > 0);
  free(y);
  free(f1);
  free(sv);
  dt_data_free(d);
  dt_model_free(m);
  dt_doc_free(doc);
}

/* ---------------------------------------------------------------- the cases */

#define SIM "simulation: {t_end: 0.01, dt_out: 1.0e-3}\n"

static const Case c_shaft = {
    .name = "shaft",
    .yaml =
        "inertias: {a: {J: 0.02}, b: {J: 0.005}}\n"
        "elements:\n"
        "  s1: {type: shaft, from: a, to: b, k: 1.5e4, c: 0.3}\n"
        "  s2: {type: shaft, from: b, to: ground, k: 4.0e3, c: 0.05}\n"
        "sensors: {T1: {quantity: torque, of: s1}, T2: {quantity: torque, of: s2}}\n" SIM,
    .ang = 0.1,
    .spd = 10,
    .expect_bodies = 2};

static const Case c_damper = {
    .name = "damper",
    .yaml =
        "inertias: {a: {J: 0.02}, b: {J: 0.005}, c: {J: 0.1}}\n"
        "elements:\n"
        "  d1: {type: damper, from: a, to: b, c: 0.7}\n"
        "  d2: {type: damper, from: c, to: ground, c: 0.05}\n"
        "  s1: {type: shaft, from: b, to: c, k: 1.0e3}\n"
        "sensors: {T1: {quantity: torque, of: d1}, T2: {quantity: torque, of: d2}}\n" SIM,
    .ang = 0.1,
    .spd = 10,
    .expect_bodies = 3};

/* exact G, values alpha = (0, .3, .9, .5, 1.4), a = 1e-3: kinks at phi/a =
 * 1 + alpha and -(1 + (1.4 - alpha)); a second spline to ground without errors */
static const Case c_spline_exact = {
    .name = "spline exact",
    .yaml =
        "inertias: {hub: {J: 5.0e-4}, pin: {J: 1.0e-3}}\n"
        "elements:\n"
        "  sp: {type: spline, from: hub, to: pin, teeth: 5, k_tooth: 4.0e5, c: 1.0, backlash: 1.0e-3,\n"
        "       spacing_errors: {values: [0.0, 3.0e-4, 9.0e-4, 5.0e-4, 1.4e-3]}, G: exact}\n"
        "  sg: {type: spline, from: pin, to: ground, teeth: 3, k_tooth: 1.0e5, backlash: 5.0e-4}\n"
        "sensors:\n"
        "  phi: {quantity: relative_angle, of: sp}\n"
        "  phg: {quantity: relative_angle, of: sg}\n"
        "  T1: {quantity: torque, of: sp}\n"
        "  T2: {quantity: torque, of: sg}\n" SIM,
    .ang = 3e-3,
    .spd = 10,
    .nkinks = 2,
    .kinks = {{"phi",
               10,
               {1.0e-3, 1.3e-3, 1.5e-3, 1.9e-3, 2.4e-3, -1.0e-3, -1.5e-3, -1.9e-3, -2.1e-3, -2.4e-3}},
              {"phg", 2, {5.0e-4, -5.0e-4}}},
    .expect_bodies = 2};

/* approximate G: linear pattern n = 6, alpha = 0.4 (span 2) and tooth values */
static const Case c_spline_approx = {
    .name = "spline approximate",
    .yaml =
        "inertias: {hub: {J: 5.0e-4}, pin: {J: 1.0e-3}}\n"
        "elements:\n"
        "  sp: {type: spline, from: hub, to: pin, teeth: 6, k_tooth: 4.0e5, c: 1.0, backlash: 1.0e-3,\n"
        "       spacing_errors: {pattern: linear, alpha: 0.4}, G: approximate}\n"
        "  sg: {type: spline, from: pin, to: ground, teeth: 4, k_tooth: 1.0e5, backlash: 5.0e-4,\n"
        "       spacing_errors: {values: [0.0, 2.0e-4, 1.0e-4, 4.0e-4]}, G: approximate}\n"
        "sensors:\n"
        "  phi: {quantity: relative_angle, of: sp}\n"
        "  phg: {quantity: relative_angle, of: sg}\n"
        "  T1: {quantity: torque, of: sp}\n"
        "  T2: {quantity: torque, of: sg}\n" SIM,
    .ang = 3e-3,
    .spd = 10,
    .nkinks = 2,
    .kinks = {{"phi", 4, {1.0e-3, 3.0e-3, -1.0e-3, -3.0e-3}},
              /* values profile: corners of H at every sorted alpha (0, .2, .4, .8) */
              {"phg", 8, {5.0e-4, 6.0e-4, 7.0e-4, 9.0e-4, -5.0e-4, -6.0e-4, -7.0e-4, -9.0e-4}}},
    .expect_bodies = 2};

static const Case c_spline_linear = {
    .name = "spline linear",
    .yaml =
        "inertias: {hub: {J: 5.0e-4}, pin: {J: 1.0e-3}}\n"
        "elements:\n"
        "  sp: {type: spline, from: hub, to: pin, teeth: 12, k_tooth: 4.0e5, c: 1.0, G: linear}\n"
        "  sg: {type: shaft, from: pin, to: ground, k: 1.0e4}\n"
        "sensors: {T1: {quantity: torque, of: sp}}\n" SIM,
    .ang = 3e-3,
    .spd = 10,
    .expect_bodies = 2};

/* gear mesh with backlash b = 2e-5 m and 30 % stiffness variation (depends
 * on theta_from): kinks at delta = +-b */
static const Case c_gear_mesh = {
    .name = "gear_mesh",
    .yaml =
        "inertias: {pin: {J: 1.0e-3}, gear: {J: 8.0e-3}}\n"
        "elements:\n"
        "  m1: {type: gear_mesh, from: pin, to: gear, r_from: 0.03, r_to: 0.09, k: 2.0e8, c: 2.0e3,\n"
        "       backlash: 2.0e-5, teeth_from: 20, stiffness_variation: {amplitude: 0.3, phase: 0.4}}\n"
        "  s1: {type: shaft, from: gear, to: ground, k: 4.0e4, c: 1.0}\n"
        "sensors:\n"
        "  delta: {quantity: relative_angle, of: m1}\n"
        "  T1: {quantity: torque, of: m1}\n" SIM,
    .ang = 1e-3,
    .spd = 10,
    .nkinks = 1,
    .kinks = {{"delta", 2, {2.0e-5, -2.0e-5}}},
    .expect_bodies = 2};

/* friction slipping: a faster than b (f1 forward), c spinning backward
 * against friction to ground (f2 backward); modes stay as set at the start */
static const Case c_friction_slip = {
    .name = "friction slipping",
    .yaml =
        "inertias: {a: {J: 0.02, speed: 50.0}, b: {J: 0.005, speed: 10.0}, c: {J: 0.01, speed: -20.0}}\n"
        "elements:\n"
        "  f1: {type: friction, from: a, to: b, torque: 1.5}\n"
        "  f2: {type: friction, from: c, to: ground, torque: 0.5}\n"
        "  s1: {type: shaft, from: b, to: c, k: 2.0e3, c: 0.1}\n"
        "  s2: {type: shaft, from: a, to: ground, k: 1.0e3}\n"
        "sensors:\n"
        "  mode1: {quantity: mode, of: f1}\n"
        "  mode2: {quantity: mode, of: f2}\n"
        "  T1: {quantity: torque, of: f1}\n"
        "  T2: {quantity: torque, of: f2}\n" SIM,
    .ang = 0.1,
    .spd = 10,
    .expect_bodies = 3,
    .mode_sensor = "mode1",
    .mode_value = 1.0,
    .mode_sensor2 = "mode2",
    .mode_value2 = -1.0};

/* rigid spline: hub and pinion are one body; the shaft before it, the mesh
 * after it and a damper across the rigid pair (same body at both ends) */
static const Case c_rigid = {
    .name = "rigid spline body",
    .yaml =
        "inertias: {motor: {J: 0.02}, hub: {J: 5.0e-4}, pin: {J: 1.0e-3}, gear: {J: 8.0e-3}}\n"
        "elements:\n"
        "  sh: {type: shaft, from: motor, to: hub, k: 1.5e4, c: 0.3}\n"
        "  sp: {type: spline, from: hub, to: pin, teeth: 24, k_tooth: 4.0e5, G: rigid}\n"
        "  dd: {type: damper, from: pin, to: hub, c: 0.2}\n"
        "  m1: {type: gear_mesh, from: pin, to: gear, r_from: 0.03, r_to: 0.09, k: 2.0e8, c: 2.0e3}\n"
        "  s2: {type: shaft, from: gear, to: ground, k: 4.0e4, c: 1.0}\n"
        "loads: [{on: motor, torque: 5.0}]\n"
        "sensors:\n"
        "  Tsp: {quantity: torque, of: sp}\n"
        "  Tm: {quantity: torque, of: m1}\n" SIM,
    .ang = 1e-3,
    .spd = 10,
    .expect_bodies = 3};

/* stuck friction across two inertias (same initial speed, small load): the
 * pair a-b is one cluster whose rows combine both bodies' forces.  (The
 * initial speed is not propagated through a friction element, so a gets its
 * own.) */
static const Case c_stuck = {
    .name = "stuck friction cluster",
    .yaml =
        "inertias: {a: {J: 0.02, speed: 30.0}, b: {J: 0.005}, c: {J: 0.01}, d: {J: 0.03}}\n"
        "elements:\n"
        "  fr: {type: friction, from: a, to: b, torque: 5.0}\n"
        "  s1: {type: shaft, from: a, to: ground, k: 1.0e3, c: 0.02}\n"
        "  s2: {type: shaft, from: b, to: c, k: 3.0e3, c: 0.1}\n"
        "  g1: {type: gear_mesh, from: c, to: d, r_from: 0.02, r_to: 0.05, k: 1.0e6, c: 10.0}\n"
        "loads: [{on: a, torque: 0.1}]\n"
        "initial: {speed: 30.0, at: b}\n"
        "sensors:\n"
        "  mode: {quantity: mode, of: fr}\n"
        "  Tfr: {quantity: torque, of: fr}\n" SIM,
    .ang = 0.1,
    .spd = 10,
    .expect_bodies = 4,
    .mode_sensor = "mode",
    .mode_value = 0.0};

/* everything at rest: a-b stuck together, d stuck to ground (its rows are
 * zero), a-b-c-d chained by a shaft and a mesh */
static const Case c_stuck_ground = {
    .name = "stuck to ground + pair",
    .yaml =
        "inertias: {a: {J: 0.02}, b: {J: 0.005}, c: {J: 0.01}, d: {J: 0.03}}\n"
        "elements:\n"
        "  fr: {type: friction, from: a, to: b, torque: 5.0}\n"
        "  s1: {type: shaft, from: a, to: ground, k: 1.0e3, c: 0.02}\n"
        "  s2: {type: shaft, from: b, to: c, k: 3.0e3, c: 0.1}\n"
        "  g1: {type: gear_mesh, from: c, to: d, r_from: 0.02, r_to: 0.05, k: 1.0e6, c: 10.0}\n"
        "  fg: {type: friction, from: d, to: ground, torque: 100.0}\n"
        "  f3: {type: friction, from: c, to: d, torque: 3.0}\n"
        "loads: [{on: a, torque: 0.1}]\n"
        "sensors:\n"
        "  mode: {quantity: mode, of: fr}\n"
        "  modeg: {quantity: mode, of: fg}\n"
        "  Tfr: {quantity: torque, of: fr}\n"
        "  Tfg: {quantity: torque, of: fg}\n" SIM,
    .ang = 0.1,
    .spd = 10,
    .expect_bodies = 4,
    .mode_sensor = "modeg",
    .mode_value = 0.0,
    .mode_sensor2 = "mode",
    .mode_value2 = 0.0};

/* ideal gear with a support inertia: the output flange `out` is a massless
 * node fixed by shaft and housing (two coordinates), a spring from it to the
 * load, the housing on a spring-damper to ground, and a damper from `out` to
 * ground and one from shaft to load */
static const Case c_supported = {
    .name = "supported gear (massless out)",
    .yaml =
        "inertias: {shaft: {J: 1.0}, out: {J: 0}, load: {J: 5.0}, housing: {J: 0.5}}\n"
        "elements:\n"
        "  g: {type: ideal_gear, from: shaft, to: out, support: housing, ratio: 3}\n"
        "  sp: {type: shaft, from: out, to: load, k: 1.0e3, c: 0.5}\n"
        "  sd: {type: shaft, from: housing, to: ground, k: 1.0e5, c: 5}\n"
        "  d1: {type: damper, from: out, to: ground, c: 0.3}\n"
        "  d2: {type: damper, from: shaft, to: load, c: 0.2}\n"
        "loads: [{on: shaft, torque: 3.0}]\n"
        "sensors:\n"
        "  Tg: {quantity: torque, of: g}\n"
        "  Tsp: {quantity: torque, of: sp}\n" SIM,
    .ang = 0.1,
    .spd = 10,
    .expect_bodies = 3};

/* supported gear whose output has inertia (a dense 2 x 2 mass block of
 * shaft and housing), the housing stuck by friction to a third inertia (the
 * group joins the block and the cluster), a mesh on the output */
static const Case c_supported_block = {
    .name = "supported gear (mass block + cluster)",
    .yaml =
        "inertias: {shaft: {J: 0.2, speed: 5.0}, out: {J: 0.3}, housing: {J: 0.5, speed: 1.0},\n"
        "           x: {J: 0.1, speed: 1.0}, load: {J: 0.4}}\n"
        "elements:\n"
        "  g: {type: ideal_gear, from: shaft, to: out, support: housing, ratio: -2.5}\n"
        "  fr: {type: friction, from: housing, to: x, torque: 50.0}\n"
        "  sx: {type: shaft, from: x, to: ground, k: 2.0e3, c: 0.1}\n"
        "  m1: {type: gear_mesh, from: out, to: load, r_from: 0.05, r_to: 0.1, k: 1.0e6, c: 10.0}\n"
        "  sl: {type: shaft, from: load, to: ground, k: 3.0e2, c: 0.05}\n"
        "  ss: {type: shaft, from: shaft, to: ground, k: 1.0e2}\n"
        "loads: [{on: shaft, torque: 1.0}]\n"
        "initial: {speed: 5.0, at: shaft}\n"
        "sensors:\n"
        "  mode: {quantity: mode, of: fr}\n"
        "  Tg: {quantity: torque, of: g}\n"
        "  Tfr: {quantity: torque, of: fr}\n" SIM,
    .ang = 0.01,
    .spd = 10,
    .expect_bodies = 4,
    .mode_sensor = "mode",
    .mode_value = 0.0};

/* two lossy gears rolling in one body (a 2 x 2 loss system), speed-dependent
 * tables, a shaft from the body to another inertia (so tau_a depends on that
 * body's state too); kinks: |w| at the table breakpoints and 0 */
static const Case c_lossy = {
    .name = "lossy gears rolling",
    .yaml =
        "inertias: {a: {J: 0.5, speed: 10.0}, b: {J: 0.3}, c: {J: 0.8}, d: {J: 0.2}}\n"
        "elements:\n"
        "  g1: {type: lossy_gear, from: a, to: b, ratio: 2,\n"
        "       loss_table: [[0, 0.8, 0.7, 0.1, 0.2], [4, 0.9, 0.8, 0.3, 0.5], [12, 0.95, 0.9, 0.4, 0.6]]}\n"
        "  g2: {type: lossy_gear, from: b, to: c, ratio: -1.5,\n"
        "       loss_table: [[0, 0.6, 0.9, 0.5, 0.05], [3, 0.7, 0.85, 0.2, 0.1]]}\n"
        "  s1: {type: shaft, from: c, to: d, k: 2.0e3, c: 0.5}\n"
        "  s2: {type: shaft, from: d, to: ground, k: 1.0e3}\n"
        "  sa: {type: shaft, from: a, to: d, k: 5.0e2, c: 0.2}\n"
        "  dd: {type: damper, from: a, to: ground, c: 0.3}\n"
        "loads: [{on: a, torque: 2.0}, {on: d, torque: -1.0}]\n"
        "initial: {speed: 10.0, at: a}\n"
        "sensors:\n"
        "  wa: {quantity: speed, of: a}\n"
        "  wb: {quantity: speed, of: b}\n"
        "  m1: {quantity: mode, of: g1}\n"
        "  m2: {quantity: mode, of: g2}\n"
        "  T1: {quantity: torque, of: g1}\n"
        "  T2: {quantity: torque, of: g2}\n" SIM,
    .ang = 10,
    .spd = 20,
    .nkinks = 2,
    .kinks = {{"wa", 5, {0.0, 4.0, -4.0, 12.0, -12.0}}, {"wb", 3, {0.0, 3.0, -3.0}}},
    .expect_bodies = 2,
    .mode_sensor = "m1",
    .mode_value = 1.0,
    .mode_sensor2 = "m2",
    .mode_value2 = 1.0};

/* a lossy gear rolling backward whose body is stuck by a clutch to another
 * body (the loss torque acts on the cluster), with bearing friction */
static const Case c_lossy_cluster = {
    .name = "lossy gear in a stuck cluster",
    .yaml =
        "inertias: {a: {J: 0.5, speed: -6.0}, b: {J: 0.3}, c: {J: 0.4, speed: -3.0}, d: {J: 0.2}}\n"
        "elements:\n"
        "  g: {type: lossy_gear, from: a, to: b, ratio: 2,\n"
        "      loss_table: [[0, 0.8, 0.6, 0.3, 0.2], [10, 0.9, 0.7, 0.5, 0.4]]}\n"
        "  cl: {type: clutch, from: b, to: c, fn_max: 100, mu: 0.5}\n"
        "  s1: {type: shaft, from: c, to: d, k: 2.0e3, c: 0.5}\n"
        "  s2: {type: shaft, from: d, to: ground, k: 1.0e3}\n"
        "  sa: {type: shaft, from: a, to: ground, k: 1.0e2}\n"
        "loads: [{on: a, torque: -1.0}]\n"
        "initial: {speed: -6.0, at: a}\n"
        "sensors:\n"
        "  wa: {quantity: speed, of: a}\n"
        "  m: {quantity: mode, of: g}\n"
        "  mc: {quantity: mode, of: cl}\n"
        "  T: {quantity: torque, of: g}\n"
        "  Tc: {quantity: torque, of: cl}\n" SIM,
    .ang = 10,
    .spd = 20,
    .nkinks = 1,
    .kinks = {{"wa", 5, {0.0, 10.0, -10.0}}},
    .expect_bodies = 3,
    .mode_sensor = "m",
    .mode_value = -1.0,
    .mode_sensor2 = "mc",
    .mode_value2 = 0.0};

/* loads that follow a shaft's angle: an order harmonic of the massless
 * output of a supported gear (its angle depends on two coordinates), a
 * table of torque against the load's angle (a measured combustion torque,
 * periodic over 720 deg) on the shaft, a harmonic of the angle of a body in
 * a stuck friction cluster; the load's dependence on the angles are entries
 * outside the elements' own */
static const Case c_angle_loads = {
    .name = "loads of a shaft's angle",
    .yaml =
        "inertias: {shaft: {J: 1.0, speed: 3.0}, out: {J: 0}, load: {J: 5.0}, housing: {J: 0.5},\n"
        "           a: {J: 0.2, speed: 2.0}, b: {J: 0.3, speed: 2.0}}\n"
        "elements:\n"
        "  g: {type: ideal_gear, from: shaft, to: out, support: housing, ratio: 3}\n"
        "  sp: {type: shaft, from: out, to: load, k: 1.0e3, c: 0.5}\n"
        "  sd: {type: shaft, from: housing, to: ground, k: 1.0e5, c: 5}\n"
        "  d1: {type: damper, from: out, to: ground, c: 0.3}\n"
        "  fr: {type: friction, from: a, to: b, torque: 50.0}\n"
        "  sa: {type: shaft, from: load, to: a, k: 2.0e3, c: 0.1}\n"
        "loads:\n"
        "  - {on: load, torque: {mean: 1.0, harmonics: [{order: 3, amp: 2.0, phase: 0.4, of: out}]}}\n"
        "  - {on: shaft, torque: {table: " DT_SOURCE_DIR
        "/tests/models/combustion_torque.csv,\n"
        "                         column: torque, of: load, angle_column: crank_deg, angle_unit: deg}}\n"
        "  - {on: b, torque: {harmonics: [{order: 24, amp: 0.7, of: a}, {freq: 5, amp: 1}]}}\n"
        "sensors:\n"
        "  Tg: {quantity: torque, of: g}\n"
        "  m: {quantity: mode, of: fr}\n"
        "  Tsp: {quantity: torque, of: sp}\n" SIM,
    .ang = 0.5,
    .spd = 10,
    .expect_bodies = 5,
    .mode_sensor = "m",
    .mode_value = 0.0};

/* A stuck cluster: the combined rows, and the cluster moving as one. */
static void test_stuck_cluster_rows(void **state) {
  (void)state;
  dtDoc *doc = parse_yaml(c_stuck.yaml);
  dtModel *m = compile_doc(doc);
  dtError err;
  dtData *d = dt_data_new(m, &err);
  double y[8], f[8], sv[8];
  assert_int_equal(dt_initial_state(m, d, y, &err), 0);
  assert_int_equal(dt_sensors_eval(m, d, 0.0, y, sv), 0);
  print_message("stuck: mode fr %g, speeds %g %g %g %g\n", sv[0], y[1], y[3], y[5], y[7]);
  assert_true(sv[0] == 0.0); /* fr stuck */
  assert_true(y[1] == y[3]); /* a and b at one speed */
  y[0] = 0.01;
  y[2] = -0.02;
  y[4] = 0.03;
  y[6] = 0.001;
  assert_int_equal(dt_rhs_eval(m, d, 0.0, y, f), 0);
  assert_true(f[1] == f[3]); /* and one acceleration */
  /* that acceleration: (sum of the forces on a and b) / (J_a + J_b) */
  double Fa = 0.1 - 1.0e3 * 0.01 - 0.02 * y[1], Fb = 3.0e3 * (0.03 - (-0.02)) + 0.1 * (y[5] - y[3]);
  print_message("stuck: alpha %.12g, expected %.12g\n", f[1], (Fa + Fb) / 0.025);
  assert_float_equal(f[1], (Fa + Fb) / 0.025, 1e-9 * fabs(f[1]));
  dt_data_free(d);
  dt_model_free(m);
  dt_doc_free(doc);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test_prestate(check_case, (void *)&c_shaft),
      cmocka_unit_test_prestate(check_case, (void *)&c_damper),
      cmocka_unit_test_prestate(check_case, (void *)&c_spline_exact),
      cmocka_unit_test_prestate(check_case, (void *)&c_spline_approx),
      cmocka_unit_test_prestate(check_case, (void *)&c_gear_mesh),
      cmocka_unit_test_prestate(check_case, (void *)&c_friction_slip),
      cmocka_unit_test_prestate(check_case, (void *)&c_rigid),
      cmocka_unit_test_prestate(check_case, (void *)&c_stuck),
      cmocka_unit_test_prestate(check_case, (void *)&c_stuck_ground),
      cmocka_unit_test_prestate(check_case, (void *)&c_supported),
      cmocka_unit_test_prestate(check_case, (void *)&c_supported_block),
      cmocka_unit_test_prestate(check_case, (void *)&c_lossy),
      cmocka_unit_test_prestate(check_case, (void *)&c_lossy_cluster),
      cmocka_unit_test_prestate(check_case, (void *)&c_angle_loads),
      cmocka_unit_test(test_stuck_cluster_rows),
      /* last: G linear trips the update_brackets overflow under ASan (see test_solver) */
      cmocka_unit_test_prestate(check_case, (void *)&c_spline_linear),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
