/* Planetary gear stages (elements/planetary.c, planet_mesh.c):
 * - kinematics and statics of the six fixed-member combinations (one of
 *   sun, ring, carrier on ground, one driven by a torque T_in, one dragged
 *   by a damper), ideal and compliant: in steady rotation
 *   w_out / w_in = -c_in / c_out and T_out = (c_out / c_in) T_in for the
 *   Willis coefficients (c_s, c_r, c_c) = (z_s, z_r, -(z_s + z_r)) (e.g. fixed
 *   ring, sun in: w_c / w_s = z_s / (z_s + z_r), |T_c| = (1 + z_r / z_s) |T_s|),
 *   to 1e-9 at the operating point, and a simulation started there stays;
 * - free vibration of a compliant purely torsional stage with N equally
 *   spaced identical planets (Lin and Parker, J. Vib. Acoust. 121, 1999):
 *   the planet modes have multiplicity N - 1 and leave sun, ring and carrier
 *   still, the other modes are distinct, and every frequency equals a dense
 *   eigen-solution (LAPACKE dsygv) of mass and stiffness matrices assembled
 *   here from the mesh geometry, independently of the library;
 * - energy conservation of an undamped compliant stage with backlash
 *   (planets rattling in their meshes);
 * - the operating point of a stage with backlash on both meshes of every
 *   planet on the loaded flank (either load direction), its modes those of
 *   the stage without backlash, and the planetary mesh order in campbell;
 * - the analytic Jacobian against central differences for the variants the
 *   conformance harness (test_registry, one example per type) does not
 *   reach: an ideal stage with spin and orbit inertias, compliant stages
 *   with the carrier, the sun or the ring on ground, unequal planet phases. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#define DT_TEST_NAME "test_planetary.yaml"
#include "tests/dt_test_util.h"

#include <lapacke.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "analysis/dt_campbell.h"
#include "analysis/dt_linear.h"
#include "models/dt_model_api.h"
#include "solver/dt_sim.h"

static int inertia(const dtModel *m, const char *name) {
  int i = dt_model_inertia(m, name);
  if (i < 0) fail_msg("no inertia '%s'", name);
  return i;
}

static int elem(const dtModel *m, const char *name) {
  int e = dt_model_elem(m, name);
  if (e < 0) fail_msg("no element '%s'", name);
  return e;
}

static void near_rel(double got, double want, double rel, const char *what) {
  if (!(fabs(got - want) <= rel * fabs(want)))
    fail_msg("%s: %.15g, expected %.15g (relative %.3g > %.3g)", what, got, want,
             fabs(got - want) / fabs(want), rel);
}

static void op_of(const dtModel *m, dtOpPoint *op) {
  dtError err;
  dt_error_clear(&err);
  dtOpOptions oo = {.load_scale = 1.0, .speed = NAN};
  char buf[2048];
  if (dt_operating_point(m, &oo, op, &err))
    fail_msg("operating point: %s", dt_error_format(&err, buf, sizeof buf));
}

static double op_speed(const dtOpPoint *op, int i) { return op->ratio[i] * op->comp_speed[op->comp_of[i]]; }

/* ------------------------------------------------ six fixed-member combinations */

static const char *const member[3] = {"sun", "ring", "carrier"};

/* Stage with `fixed` on ground, `in` driven by T_in, `out` dragged by c. */
static char *stage_yaml(int fixed, int in, int out, int compliant) {
  static const double J[3] = {0.01, 0.3, 0.08};
  char ins[400] = "", nodes[200] = "";
  for (int k = 0; k < 3; k++) {
    size_t l = strlen(ins), ln = strlen(nodes);
    if (k != fixed) snprintf(ins + l, sizeof ins - l, "  %s: {J: %g}\n", member[k], J[k]);
    snprintf(nodes + ln, sizeof nodes - ln, "%s: %s, ", member[k], k == fixed ? "ground" : member[k]);
  }
  const char *mesh = compliant
                         ? ", meshes: {k_sun: 4.0e8, k_ring: 6.0e8, c_sun: 400, c_ring: 600, r_sun: 0.025}"
                         : ", planet_mass: 0.7, orbit_radius: 0.05";
  size_t n = 2048;
  char *y = malloc(n);
  assert_non_null(y);
  snprintf(y, n,
           "model: six\n"
           "inertias:\n%s"
           "elements:\n"
           "  pg: {type: planetary, %steeth_sun: 20, teeth_ring: 76, planets: 4, planet_J: 3.0e-4%s}\n"
           "  drag: {type: damper, from: %s, to: ground, c: 0.4}\n"
           "loads:\n  - {on: %s, torque: 10}\n"
           "sensors:\n"
           "  w_in: {quantity: speed, of: %s}\n"
           "  w_out: {quantity: speed, of: %s}\n"
           "  T_drag: {quantity: torque, of: drag}\n"
           "  T_pg: {quantity: torque, of: pg}\n"
           "simulation: {t_end: 0.2, dt_out: 0.01, rtol: 1.0e-10, atol: 1.0e-12}\n"
           "initial: {speed: 1, at: %s}\n",
           ins, nodes, mesh, member[out], member[in], member[in], member[out], member[in]);
  return y;
}

static void check_combination(int fixed, int in, int out, int compliant) {
  const double zs = 20, zr = 76, cw[3] = {zs, zr, -(zs + zr)}, Tin = 10.0;
  char *y = stage_yaml(fixed, in, out, compliant);
  dtModel *m = compile_yaml(y);
  free(y);
  dtOpPoint op;
  op_of(m, &op);
  char what[200];
  snprintf(what, sizeof what, "%s fixed, %s in, %s out (%s)", member[fixed], member[in], member[out],
           compliant ? "compliant" : "ideal");
  int ii = inertia(m, member[in]), io = inertia(m, member[out]);
  assert_int_equal(op.comp_kind[op.comp_of[ii]], DT_OP_STEADY);
  double w_in = op_speed(&op, ii), w_out = op_speed(&op, io);
  char w1[260];
  snprintf(w1, sizeof w1, "%s: w_out / w_in", what);
  near_rel(w_out / w_in, -cw[in] / cw[out], 1e-9, w1);
  /* the output's torque: what the damper takes, c w_out */
  double T_out = op.torque[elem(m, "drag")];
  snprintf(w1, sizeof w1, "%s: |T_out| / |T_in|", what);
  near_rel(fabs(T_out) / Tin, fabs(cw[out] / cw[in]), 1e-9, w1);
  near_rel(T_out, 0.4 * w_out, 1e-9, w1);
  /* the stage's torque on its ring (lambda z_r, lambda = -T_in / c_in) */
  snprintf(w1, sizeof w1, "%s: torque of the stage on the ring", what);
  near_rel(op.torque[elem(m, "pg")], -Tin * cw[1] / cw[in], 1e-9, w1);
  if (!compliant) {
    /* a simulation started at the operating point stays there */
    dtError err;
    dt_error_clear(&err);
    dtData *d = dt_data_new(m, &err);
    assert_non_null(d);
    dtSimOptions so = {.y0 = op.y};
    dtResult r = {0};
    if (dt_simulate(m, d, &so, &r, &err)) fail_msg("%s: simulation failed: %s", what, err.msg);
    const double *last = r.v + (size_t)(r.nrow - 1) * (size_t)r.ncol;
    snprintf(w1, sizeof w1, "%s: simulated w_out / w_in", what);
    near_rel(last[2] / last[1], -cw[in] / cw[out], 1e-9, w1);
    snprintf(w1, sizeof w1, "%s: simulated output torque", what);
    near_rel(last[3], T_out, 1e-7, w1);
    near_rel(last[4], op.torque[elem(m, "pg")], 1e-7, w1);
    dt_result_free(&r);
    dt_data_free(d);
  }
  dt_op_free(&op);
  dt_model_free(m);
}

static void test_six_combinations(void **state) {
  (void)state;
  int n = 0;
  for (int compliant = 0; compliant < 2; compliant++)
    for (int fixed = 0; fixed < 3; fixed++)
      for (int in = 0; in < 3; in++) {
        if (in == fixed) continue;
        check_combination(fixed, in, 3 - fixed - in, compliant);
        n++;
      }
  assert_int_equal(n, 12);
}

/* ------------------------------------------------ Lin and Parker free vibration */

#define LP_N 4

static const char *lp_yaml =
    "model: lin_parker\n"
    "inertias:\n"
    "  sun: {J: 2.0e-3}\n"
    "  ring: {J: 0.12}\n"
    "  carrier: {J: 0.04}\n"
    "elements:\n"
    "  pg: {type: planetary, sun: sun, ring: ring, carrier: carrier, teeth_sun: 27, teeth_ring: 81, planets: 4,\n"
    "       planet_J: 5.0e-4, planet_mass: 0.9, orbit_radius: 0.054,\n"
    "       meshes: {k_sun: 5.0e8, k_ring: 7.0e8, r_sun: 0.027}}\n"
    "  sun_support: {type: shaft, from: sun, to: ground, k: 1.0e4}\n"
    "  ring_support: {type: shaft, from: ring, to: ground, k: 3.0e7}\n"
    "  carrier_support: {type: shaft, from: carrier, to: ground, k: 2.0e5}\n"
    "sensors:\n"
    "  ws: {quantity: speed, of: sun}\n"
    "simulation: {t_end: 0.1, dt_out: 0.01}\n";

/* M and K over (sun, ring, carrier, planet 1..N), absolute angles: a sun
 * mesh deflects r_s (th_s - th_c) + r_p (th_p - th_c), a ring mesh
 * r_r (th_r - th_c) - r_p (th_p - th_c). */
static void lp_matrices(double *M, double *K) {
  const int n = 3 + LP_N;
  const double zs = 27, zr = 81, zp = 0.5 * (zr - zs), rs = 0.027, rr = rs * zr / zs, rp = rs * zp / zs;
  const double ks = 5.0e8, kr = 7.0e8, Jp = 5.0e-4, mp = 0.9, ra = 0.054;
  memset(M, 0, sizeof(double) * n * n);
  memset(K, 0, sizeof(double) * n * n);
  M[0] = 2.0e-3;
  M[1 * n + 1] = 0.12;
  M[2 * n + 2] = 0.04 + LP_N * mp * ra * ra;
  for (int i = 0; i < LP_N; i++) M[(3 + i) * n + 3 + i] = Jp;
  K[0] += 1.0e4;
  K[1 * n + 1] += 3.0e7;
  K[2 * n + 2] += 2.0e5;
  for (int i = 0; i < LP_N; i++) {
    double g[2][7] = {{0}};
    g[0][0] = rs;
    g[0][2] = -rs - rp;
    g[0][3 + i] = rp;
    g[1][1] = rr;
    g[1][2] = -rr + rp;
    g[1][3 + i] = -rp;
    for (int s = 0; s < 2; s++)
      for (int a = 0; a < n; a++)
        for (int b = 0; b < n; b++) K[a * n + b] += (s ? kr : ks) * g[s][a] * g[s][b];
  }
}

static void test_lin_parker(void **state) {
  (void)state;
  dtModel *m = compile_yaml(lp_yaml);
  dtOpPoint op;
  op_of(m, &op);
  dtModes md;
  dtError err;
  dt_error_clear(&err);
  dtModesOptions mo = {0};
  char buf[2048];
  if (dt_modes(m, &op, &mo, &md, &err)) fail_msg("modes: %s", dt_error_format(&err, buf, sizeof buf));
  const int n = 3 + LP_N;
  assert_int_equal(md.nmodes, n);
  assert_int_equal(md.nrigid, 0);
  double M[49], K[49], lam[7];
  lp_matrices(M, K);
  assert_int_equal(LAPACKE_dsygv(LAPACK_ROW_MAJOR, 1, 'N', 'U', n, K, n, M, n, lam), 0);
  double worst = 0;
  for (int k = 0; k < n; k++) {
    double f = sqrt(lam[k]) / (2 * M_PI);
    worst = fmax(worst, fabs(md.freq_hz[k] - f) / f);
  }
  /* multiplicities: one frequency N - 1 times, the others once */
  int mult[7], nrep = 0, rep = -1;
  for (int k = 0; k < n; k++) {
    mult[k] = 0;
    for (int j = 0; j < n; j++) mult[k] += fabs(md.freq_hz[j] - md.freq_hz[k]) <= 1e-8 * md.freq_hz[k];
    if (mult[k] > 1) {
      nrep++;
      rep = k;
      assert_int_equal(mult[k], LP_N - 1);
    }
  }
  assert_int_equal(nrep, LP_N - 1);
  for (int k = 0; k < n; k++)
    if (mult[k] == 1)
      for (int j = 0; j < n; j++)
        if (j != k && fabs(md.freq_hz[j] - md.freq_hz[k]) <= 1e-3 * md.freq_hz[k])
          fail_msg("modes %d and %d not distinct: %.9g, %.9g Hz", k, j, md.freq_hz[k], md.freq_hz[j]);
  /* the planet modes: sun, ring and carrier still, the planets' angles sum to 0 */
  double still = 0, sum = 0;
  const int central[3] = {inertia(m, "sun"), inertia(m, "ring"), inertia(m, "carrier")};
  for (int k = 0; k < md.nshape; k++) {
    if (mult[k] == 1) continue;
    const double *s = md.shape + (size_t)k * md.ninertia;
    for (int c = 0; c < 3; c++) still = fmax(still, fabs(s[central[c]]));
    double sk = 0;
    for (int i = 0; i < LP_N; i++) {
      char nm[40];
      snprintf(nm, sizeof nm, "pg.planet.%d", i + 1);
      sk += s[inertia(m, nm)];
    }
    sum = fmax(sum, fabs(sk));
  }
  print_message(
      "Lin-Parker N=%d: planet mode %.6f Hz x%d; frequencies vs dense dsygv: max rel error %.3g; "
      "central members in planet modes %.3g\n",
      LP_N, md.freq_hz[rep], LP_N - 1, worst, still);
  assert_true(md.nshape == n);
  assert_true(worst < 1e-9);
  assert_true(still < 1e-8);
  assert_true(sum < 1e-8);
  dt_modes_free(&md);
  dt_op_free(&op);
  dt_model_free(m);
}

/* ------------------------------------------------ energy with backlash */

static void test_backlash_energy(void **state) {
  (void)state;
  const double Js = 2.0e-3, Jr = 0.05, Jc = 0.03, Jp = 4.0e-4, ks = 2.0e7, kr = 3.0e7, bs = 4.0e-5,
               br = 6.0e-5;
  const char *yaml =
      "model: rattle\n"
      "inertias:\n"
      "  sun: {J: 2.0e-3, speed: 3.0}\n"
      "  ring: {J: 0.05, speed: 0}\n"
      "  carrier: {J: 0.03, speed: 0.5}\n"
      "elements:\n"
      "  pg: {type: planetary, sun: sun, ring: ring, carrier: carrier, teeth_sun: 20, teeth_ring: 60, planets: 3,\n"
      "       planet_J: 4.0e-4, meshes: {k_sun: 2.0e7, k_ring: 3.0e7, r_sun: 0.02, backlash_sun: 4.0e-5,\n"
      "       backlash_ring: 6.0e-5}}\n"
      "sensors:\n"
      "  ws: {quantity: speed, of: sun}\n"
      "  wr: {quantity: speed, of: ring}\n"
      "  wc: {quantity: speed, of: carrier}\n"
      "  w1: {quantity: speed, of: pg.planet.1}\n"
      "  w2: {quantity: speed, of: pg.planet.2}\n"
      "  w3: {quantity: speed, of: pg.planet.3}\n"
      "  ds1: {quantity: relative_angle, of: pg.sun.1}\n"
      "  ds2: {quantity: relative_angle, of: pg.sun.2}\n"
      "  ds3: {quantity: relative_angle, of: pg.sun.3}\n"
      "  dr1: {quantity: relative_angle, of: pg.ring.1}\n"
      "  dr2: {quantity: relative_angle, of: pg.ring.2}\n"
      "  dr3: {quantity: relative_angle, of: pg.ring.3}\n"
      "  c1: {quantity: teeth_in_contact, of: pg.sun.1}\n"
      "simulation: {t_end: 0.05, dt_out: 1.0e-5}\n";
  dtModel *m = compile_yaml(yaml);
  dtError err;
  dt_error_clear(&err);
  dtData *d = dt_data_new(m, &err);
  assert_non_null(d);
  dtSimOptions so = {.rtol = 1e-10, .atol = 1e-14};
  dtResult r = {0};
  if (dt_simulate(m, d, &so, &r, &err)) fail_msg("simulation failed: %s", err.msg);
  /* initial speeds as given: planets from the tie of each mesh (sun known) */
  double E0 = NAN, maxdE = 0, L0 = NAN, maxdL = 0;
  long impacts = 0, freerows = 0;
  int prev = 1;
  const double J[6] = {Js, Jr, Jc, Jp, Jp, Jp};
  for (long i = 0; i < r.nrow; i++) {
    const double *v = r.v + (size_t)i * (size_t)r.ncol;
    double E = 0, L = 0;
    for (int k = 0; k < 6; k++) {
      E += 0.5 * J[k] * v[1 + k] * v[1 + k];
      L += J[k] * v[1 + k];
    }
    for (int k = 0; k < 6; k++) {
      double dl = v[7 + k], b = k < 3 ? bs : br, kk = k < 3 ? ks : kr;
      double gb = dl > b ? dl - b : dl < -b ? dl + b : 0.0;
      E += 0.5 * kk * gb * gb;
    }
    if (i == 0) {
      E0 = E;
      L0 = L;
    }
    maxdE = fmax(maxdE, fabs(E - E0));
    maxdL = fmax(maxdL, fabs(L - L0));
    int in = v[13] > 0;
    impacts += in && !prev;
    freerows += !in;
    prev = in;
  }
  print_message(
      "planetary rattle: %ld sun-planet-1 impacts, %ld rows free, events %ld, rel energy drift %.3g, "
      "angular momentum drift %.3g\n",
      impacts, freerows, dt_data_stats(d)->events, maxdE / E0, maxdL / fabs(L0));
  assert_true(impacts >= 5);
  assert_true(freerows > 0);
  assert_true(maxdE / E0 < 1e-5);
  /* no element to ground: the total angular momentum is conserved too */
  assert_true(maxdL / fabs(L0) < 1e-8);
  dt_result_free(&r);
  dt_data_free(d);
  dt_model_free(m);
}

/* ------------------------------------------------ loaded flank, mesh orders */

static const char *drive_yaml =
    "model: pg_drive\n"
    "inertias:\n"
    "  motor: {J: 0.05}\n"
    "  sun: {J: 2.0e-3}\n"
    "  carrier: {J: 0.05}\n"
    "  load: {J: 2.0}\n"
    "elements:\n"
    "  in_shaft: {type: shaft, from: motor, to: sun, k: 2.0e4, c: 1.0}\n"
    "  pg: {type: planetary, sun: sun, ring: ground, carrier: carrier, teeth_sun: 24, teeth_ring: 72,\n"
    "       planets: 3, planet_J: 4.0e-4,\n"
    "       meshes: {k_sun: 3.0e8, k_ring: 4.0e8, c_sun: 300, c_ring: 400, r_sun: 0.03}}\n"
    "  out_shaft: {type: shaft, from: carrier, to: load, k: 1.0e5, c: 5.0}\n"
    "  drag: {type: damper, from: load, to: ground, c: 2.0}\n"
    "loads:\n"
    "  - {on: motor, torque: 50}\n"
    "sensors:\n"
    "  wm: {quantity: speed, of: motor}\n"
    "simulation: {t_end: 1.0, dt_out: 0.01}\n"
    "initial: {speed: 100}\n";

static dtModel *drive(const char *sets) {
  dtDoc *doc = parse_yaml(drive_yaml);
  char *s = sets ? strdup(sets) : NULL, *save = NULL;
  for (char *tok = s ? strtok_r(s, ";", &save) : NULL; tok; tok = strtok_r(NULL, ";", &save)) {
    char *eq = strchr(tok, '=');
    *eq = 0;
    set_path(doc, tok, eq + 1);
  }
  free(s);
  dtModel *m = compile_doc(doc);
  dt_doc_free(doc);
  return m;
}

static void test_loaded_flank(void **state) {
  (void)state;
  dtModel *m0 = drive(NULL);
  dtOpPoint op0;
  op_of(m0, &op0);
  dtModes md0;
  dtError err;
  dt_error_clear(&err);
  dtModesOptions mo = {0};
  assert_int_equal(dt_modes(m0, &op0, &mo, &md0, &err), 0);
  for (int sign = 0; sign < 2; sign++) {
    dtModel *m =
        drive(sign ? "elements.pg.meshes.backlash_sun=2.0e-5;elements.pg.meshes.backlash_ring=3.0e-5;"
                     "loads.0.torque=-50"
                   : "elements.pg.meshes.backlash_sun=2.0e-5;elements.pg.meshes.backlash_ring=3.0e-5");
    dtOpPoint op;
    op_of(m, &op);
    double s = sign ? -1.0 : 1.0;
    /* F = T_s / (N r_s) on every sun mesh, beyond the backlash */
    const double F = 50.0 / (3 * 0.03);
    for (int i = 1; i <= 3; i++) {
      char nm[40];
      snprintf(nm, sizeof nm, "pg.sun.%d", i);
      int e = elem(m, nm);
      near_rel(op.rel[e], s * (2.0e-5 + F / 3.0e8), 1e-9, "sun mesh deflection beyond the backlash");
      assert_true(op.contact[e] == 1.0);
      snprintf(nm, sizeof nm, "pg.ring.%d", i);
      e = elem(m, nm);
      near_rel(op.rel[e], s * (3.0e-5 + F / 4.0e8), 1e-9, "ring mesh deflection beyond the backlash");
    }
    near_rel(op_speed(&op, inertia(m, "motor")), s * 400.0, 1e-9, "motor speed (drag 2 N.m.s, ratio 4)");
    dtModes md;
    assert_int_equal(dt_modes(m, &op, &mo, &md, &err), 0);
    assert_int_equal(md.nmodes, md0.nmodes);
    for (int k = 0; k < md.nmodes; k++)
      if (!md.rigid[k]) near_rel(md.freq_hz[k], md0.freq_hz[k], 1e-9, "frequency on the loaded flank");
    dt_modes_free(&md);
    dt_op_free(&op);
    dt_model_free(m);
  }
  /* planet modes N - 1 = 2 at one frequency */
  int pairs = 0;
  for (int k = 0; k + 1 < md0.nmodes; k++)
    pairs += fabs(md0.freq_hz[k + 1] - md0.freq_hz[k]) < 1e-8 * md0.freq_hz[k];
  assert_int_equal(pairs, 1);
  dt_modes_free(&md0);
  dt_op_free(&op0);
  dt_model_free(m0);
}

/* Campbell: the mesh order of the stage per revolution of the motor,
 * z_r (w_r - w_c) / w_m = z_s (w_s - w_c) / w_m = 72 / 4 = 24 (1 - 1/4) = 18. */
static void test_mesh_order(void **state) {
  (void)state;
  dtModel *m = drive(NULL);
  dtError err;
  dt_error_clear(&err);
  dtCampbellOptions co = {.shaft = -1};
  co.rpm0 = 500;
  co.rpm1 = 4000;
  co.mesh_orders = 1;
  dtCampbell cb;
  char buf[2048];
  if (dt_campbell(m, &co, &cb, &err)) fail_msg("campbell: %s", dt_error_format(&err, buf, sizeof buf));
  int found = 0;
  for (int k = 0; k < cb.norder; k++) {
    if (!strstr(cb.ord[k].label, "pg")) continue;
    double want = strstr(cb.ord[k].label, "x2") ? 36.0 : 18.0;
    near_rel(cb.ord[k].order, want, 1e-12, cb.ord[k].label);
    found++;
  }
  assert_int_equal(found, 2);
  dt_campbell_free(&cb);
  dt_model_free(m);
}

/* ------------------------------------------------ Jacobians of the variants */

static void check_jacobian(const char *what, const dtModel *m) {
  dtError err;
  dt_error_clear(&err);
  dtData *d = dt_data_new(m, &err);
  assert_non_null(d);
  int n = m->nstate;
  double *y = malloc((size_t)n * sizeof *y), *y0 = malloc((size_t)n * sizeof *y0);
  double *f1 = malloc((size_t)n * sizeof *f1), *f2 = malloc((size_t)n * sizeof *f2);
  double *vals = malloc((size_t)(m->nnz + 1) * sizeof *vals), *J = malloc((size_t)n * (size_t)n * sizeof *J);
  assert_true(y && y0 && f1 && f2 && vals && J && n <= 64);
  assert_int_equal(dt_initial_state(m, d, y0, &err), 0);
  uint64_t seed = 987;
  int accepted = 0;
  double worst = 0;
  for (int trial = 0; trial < 600 && accepted < 12; trial++) {
    for (int i = 0; i < n; i++) y[i] = (i % 2 ? 20.0 : 0.002) * (2 * dt_test_urand(&seed) - 1);
    double tt = 0.02 + 0.01 * dt_test_urand(&seed);
    if (dt_jac_eval(m, d, tt, y, vals)) continue;
    memset(J, 0, (size_t)n * (size_t)n * sizeof *J);
    for (int r = 0; r < n; r++)
      for (int k = m->rowptr[r]; k < m->rowptr[r + 1]; k++) J[(size_t)r * n + m->colind[k]] = vals[k];
    int smooth = 1;
    double w = 0;
    for (int c = 0; c < n && smooth; c++) {
      double col[2][64];
      for (int pass = 0; pass < 2; pass++) {
        double h = (c % 2 ? 1e-4 : 1e-8) * (pass ? 0.5 : 1.0), keep = y[c];
        y[c] = keep + h;
        dt_rhs_eval(m, d, tt, y, f1);
        y[c] = keep - h;
        dt_rhs_eval(m, d, tt, y, f2);
        y[c] = keep;
        for (int r = 0; r < n; r++) col[pass][r] = (f1[r] - f2[r]) / (2 * h);
      }
      for (int r = 0; r < n; r++) {
        double scale = fabs(col[0][r]) + fabs(col[1][r]) + 1e-6;
        if (fabs(col[0][r] - col[1][r]) > 1e-4 * scale) smooth = 0;
        w = fmax(w, fabs(J[(size_t)r * n + c] - col[1][r]) / (fabs(col[1][r]) + 1e-3));
      }
    }
    if (!smooth) continue;
    accepted++;
    worst = fmax(worst, w);
  }
  print_message("%s: %d states, Jacobian vs differences %.3g (relative)\n", what, accepted, worst);
  if (accepted < 12) fail_msg("%s: only %d smooth states", what, accepted);
  if (worst > 1e-4) fail_msg("%s: Jacobian differs from finite differences by %.3g", what, worst);
  free(y);
  free(y0);
  free(f1);
  free(f2);
  free(vals);
  free(J);
  dt_data_free(d);
}

static void test_jacobians(void **state) {
  (void)state;
  static const char *const stage[] = {
      /* ideal, spin and orbit inertias */
      "sun: s, ring: r, carrier: c, teeth_sun: 20, teeth_ring: 70, planets: 4, planet_J: 2.0e-4, planet_mass: 0.3, "
      "orbit_radius: 0.04",
      /* compliant, star (carrier on ground: a fixed axis, not framed) */
      "sun: s, ring: r, carrier: ground, teeth_sun: 20, teeth_ring: 70, planets: 3, planet_J: 2.0e-4, meshes: "
      "{k_sun: 2.0e7, k_ring: 3.0e7, c_sun: 50, c_ring: 80, r_sun: 0.02, backlash_sun: 1.0e-5, "
      "stiffness_variation_sun: {amplitude: 0.1, phase: 0.3}, stiffness_variation_ring: {amplitude: 0.2, phase: 1}}",
      /* compliant, sun on ground, unequal planet phases */
      "sun: ground, ring: r, carrier: c, teeth_sun: 20, teeth_ring: 70, planets: 3, planet_J: 2.0e-4, "
      "planet_phases: [0, 2.0, 4.3], meshes: {k_sun: 2.0e7, k_ring: 3.0e7, c_sun: 50, c_ring: 80, r_sun: 0.02, "
      "backlash_ring: 1.0e-5, stiffness_variation_sun: {amplitude: 0.1, phase: 0.3}, stiffness_variation_ring: "
      "{amplitude: 0.2, phase: 1}}",
      /* compliant, everything free */
      "sun: s, ring: r, carrier: c, teeth_sun: 20, teeth_ring: 70, teeth_planet: 24, planets: 2, planet_J: 2.0e-4, "
      "meshes: {k_sun: 2.0e7, k_ring: 3.0e7, c_sun: 50, c_ring: 80, r_sun: 0.02, stiffness_variation_sun: "
      "{amplitude: 0.1, phase: 0.3}, stiffness_variation_ring: {amplitude: 0.2, phase: 1}}",
  };
  for (size_t k = 0; k < sizeof stage / sizeof *stage; k++) {
    char y[2048];
    snprintf(y, sizeof y,
             "inertias:\n  s: {J: 0.002}\n  r: {J: 0.05}\n  c: {J: 0.02}\n  a: {J: 0.01}\n"
             "elements:\n  pg: {type: planetary, %s}\n"
             "  in: {type: shaft, from: a, to: s, k: 2.0e3, c: 0.3}\n"
             "  rs: {type: shaft, from: r, to: ground, k: 5.0e4, c: 2}\n"
             "  cd: {type: damper, from: c, to: ground, c: 0.4}\n"
             "loads:\n  - {on: a, torque: 2}\n"
             "sensors:\n  w: {quantity: speed, of: a}\n"
             "simulation: {t_end: 0.01, dt_out: 1.0e-3}\n",
             stage[k]);
    dtModel *m = compile_yaml(y);
    char what[40];
    snprintf(what, sizeof what, "planetary variant %zu", k + 1);
    check_jacobian(what, m);
    dt_model_free(m);
  }
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_six_combinations), cmocka_unit_test(test_lin_parker),
      cmocka_unit_test(test_backlash_energy),  cmocka_unit_test(test_loaded_flank),
      cmocka_unit_test(test_mesh_order),       cmocka_unit_test(test_jacobians),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
