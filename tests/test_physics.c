/* Physics tests of the whole simulator (YAML model -> dt_model_compile ->
 * dt_simulate): every test compares simulated numbers with an independent
 * analytic or semi-analytic solution computed here.
 *
 * Conventions (core/dt_model.h): phi = theta_from - theta_to; an element's
 * torque T acts +T on `to`, -T on `from`; result rows are time followed by
 * the sensors in model order. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#define DT_TEST_NAME "test_physics.yaml"
#include "tests/dt_test_util.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/dt_model.h"
#include "core/dt_node.h"
#include "elements/spline_g.h"
#include "models/dt_loader.h"
#include "solver/dt_sim.h"

/* ------------------------------------------------------------------ helpers */

/* Simulate with the given tolerances (0 = model's), asserting success. */
static void simulate(const dtModel *m, double rtol, double atol, dtResult *res, dtStats *st) {
  dtError err;
  dt_error_clear(&err);
  dtData *d = dt_data_new(m, &err);
  assert_non_null(d);
  dtSimOptions o = {0};
  o.rtol = rtol;
  o.atol = atol;
  int rc = dt_simulate(m, d, &o, res, &err);
  if (rc) {
    char buf[2048];
    dt_data_free(d);
    fail_msg("simulation failed: %s", dt_error_format(&err, buf, sizeof buf));
  }
  assert_int_equal(res->complete, 1);
  if (st) *st = *dt_data_stats(d);
  dt_data_free(d);
}

/* Column of a sensor in the result rows (time is column 0). */
static int col(const dtModel *m, const char *sensor) {
  for (int s = 0; s < m->nsensor; s++)
    if (strcmp(m->sensor[s].name, sensor) == 0) return 1 + s;
  fail_msg("no sensor '%s'", sensor);
  return -1;
}

static double val(const dtResult *r, long row, int c) {
  return r->v[(size_t)row * (size_t)r->ncol + (size_t)c];
}

/* Times of the sign changes of column c (linear interpolation between rows). */
static int zero_crossings(const dtResult *r, int c, double *tz, int maxz) {
  int nz = 0;
  for (long i = 1; i < r->nrow && nz < maxz; i++) {
    double a = val(r, i - 1, c), b = val(r, i, c);
    if ((a < 0 && b >= 0) || (a > 0 && b <= 0)) {
      double ta = val(r, i - 1, 0), tb = val(r, i, 0);
      tz[nz++] = ta + (tb - ta) * a / (a - b);
    }
  }
  return nz;
}

/* -------------------------------------------- (a) two-inertia ring frequency */

/* J1 = 211.4, J2 = 8.3 kg.m2 on a shaft k = 9.775e6 N.m/rad, undamped: the
 * relative angle rings at f = sqrt(k (1/J1 + 1/J2)) / (2 pi) = 176.08 Hz.  The
 * free response starts from an angle offset of J2 and a speed offset. */
static void test_ring_frequency(void **state) {
  (void)state;
  const double J1 = 211.4, J2 = 8.3, k = 9.775e6;
  const char *yaml =
      "model: ring\n"
      "inertias:\n"
      "  big:   {J: 211.4, speed: 10.0}\n"
      "  small: {J: 8.3, angle: 1.0e-4, speed: 10.05}\n"
      "elements:\n"
      "  s: {type: shaft, from: big, to: small, k: 9.775e6}\n"
      "sensors:\n"
      "  phi: {quantity: relative_angle, of: s}\n"
      "  w1: {quantity: speed, of: big}\n"
      "  w2: {quantity: speed, of: small}\n"
      "  T: {quantity: torque, of: s}\n"
      "simulation: {t_end: 0.5, dt_out: 1.0e-5, rtol: 1.0e-9, atol: 1.0e-12}\n";
  dtModel *m = compile_yaml(yaml);
  dtResult r;
  simulate(m, 0, 0, &r, NULL);
  int cphi = col(m, "phi"), c1 = col(m, "w1"), c2 = col(m, "w2"), cT = col(m, "T");
  double tz[1000];
  int nz = zero_crossings(&r, cphi, tz, 1000);
  double f_an = sqrt(k * (1.0 / J1 + 1.0 / J2)) / (2.0 * M_PI);
  /* nz - 1 half periods between the first and the last crossing */
  double f = (nz - 1) / (2.0 * (tz[nz - 1] - tz[0]));
  print_message("ring: %d zero crossings, f = %.6f Hz (analytic %.6f Hz)\n", nz, f, f_an);
  assert_true(nz >= 170); /* > 85 periods in 0.5 s */
  assert_float_equal(f_an, 176.08, 0.005);
  assert_float_equal(f, 176.1, 0.1);
  assert_float_equal(f, f_an, 1e-3);
  /* momentum conserved, shaft torque = k*phi, undamped amplitude kept */
  double p0 = J1 * val(&r, 0, c1) + J2 * val(&r, 0, c2), maxdp = 0, amp_last = 0, maxT = 0;
  /* the offset angle of `small` gives phi(0) = -1e-4 and a relative speed of
   * -0.05 rad/s: amplitude sqrt(phi0^2 + (w_rel/omega)^2) */
  double om = 2 * M_PI * f_an, amp = hypot(1e-4, 0.05 / om);
  for (long i = 0; i < r.nrow; i++) {
    double p = J1 * val(&r, i, c1) + J2 * val(&r, i, c2);
    maxdp = fmax(maxdp, fabs(p - p0));
    maxT = fmax(maxT, fabs(val(&r, i, cT) - k * val(&r, i, cphi)));
    if (val(&r, i, 0) > 0.5 - 1.0 / f_an) amp_last = fmax(amp_last, fabs(val(&r, i, cphi)));
  }
  assert_float_equal(val(&r, 0, cphi), -1e-4, 1e-18);
  print_message("ring: momentum drift %.3g, amplitude last period %.9g (expected %.9g)\n", maxdp / fabs(p0),
                amp_last, amp);
  assert_true(maxdp < 1e-9 * fabs(p0));
  assert_true(maxT < 1e-6);
  /* BDF is slightly dissipative: measured -1.3e-3 relative after 88 periods */
  assert_true(amp_last <= amp * (1 + 1e-6));
  assert_float_equal(amp_last, amp, 5e-3 * amp);
  dt_result_free(&r);
  dt_model_free(m);
}

/* ----------------------------------- exact G and its potential, for the tests */

/* Exact G of eq. (9b) summed tooth by tooth (alpha shifted to min 0,
 * alpha' = max alpha - alpha), its slope (teeth in contact) and its potential
 * V(x) = int_0^x G = sum_i [0.5 max(0, x-1-alpha_i)^2 + 0.5 max(0, -x-1-alpha'_i)^2]. */
typedef struct {
  int n;
  double al[64], alp[64];
} ToothSet;

static void teeth_init(ToothSet *ts, int n, const double *alpha) {
  double lo = alpha[0], hi = alpha[0];
  for (int i = 1; i < n; i++) {
    lo = fmin(lo, alpha[i]);
    hi = fmax(hi, alpha[i]);
  }
  ts->n = n;
  for (int i = 0; i < n; i++) {
    ts->al[i] = alpha[i] - lo;
    ts->alp[i] = (hi - lo) - ts->al[i];
  }
}

static double teeth_G(const ToothSet *ts, double x, double *slope) {
  double G = 0, s = 0;
  for (int i = 0; i < ts->n; i++) {
    double up = x - 1.0 - ts->al[i], dn = -x - 1.0 - ts->alp[i];
    if (up > 0) {
      G += up;
      s += 1;
    }
    if (dn > 0) {
      G -= dn;
      s += 1;
    }
  }
  if (slope) *slope = s;
  return G;
}

static double teeth_V(const ToothSet *ts, double x) {
  double V = 0;
  for (int i = 0; i < ts->n; i++) {
    double up = fmax(0.0, x - 1.0 - ts->al[i]), dn = fmax(0.0, -x - 1.0 - ts->alp[i]);
    V += 0.5 * up * up + 0.5 * dn * dn;
  }
  return V;
}

static int cmp_dbl(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

/* Distinct kinks of G, ascending. */
static int teeth_kinks(const ToothSet *ts, double *K) {
  double tmp[128];
  int nk = 0, nd = 0;
  for (int i = 0; i < ts->n; i++) {
    tmp[nk++] = 1.0 + ts->al[i];
    tmp[nk++] = -(1.0 + ts->alp[i]);
  }
  qsort(tmp, (size_t)nk, sizeof *tmp, cmp_dbl);
  for (int i = 0; i < nk; i++)
    if (nd == 0 || tmp[i] != K[nd - 1]) K[nd++] = tmp[i];
  return nd;
}

/* ------------------------------- (b) energy conservation with a backlash spline */

/* Two inertias on an undamped exact spline with spacing errors, started with
 * opposite speeds: the joint rattles through the backlash and engages all
 * teeth on both flanks.  E = 1/2 sum J w^2 + k_tooth a^2 V(phi/a) is conserved. */
static void test_spline_energy(void **state) {
  (void)state;
  const double J1 = 0.01, J2 = 0.01, kt = 1.0e5, a = 1.0e-3;
  const double alpha[5] = {0.0, 0.3, 0.9, 0.5, 1.4};
  const char *yaml =
      "model: rattle\n"
      "inertias:\n"
      "  hub:  {J: 0.01, speed: 5.3}\n"
      "  gear: {J: 0.01, speed: -5.3}\n"
      "elements:\n"
      "  sp: {type: spline, from: hub, to: gear, teeth: 5, k_tooth: 1.0e5, backlash: 1.0e-3,\n"
      "       spacing_errors: {values: [0.0, 3.0e-4, 9.0e-4, 5.0e-4, 1.4e-3]}, G: exact}\n"
      "sensors:\n"
      "  th1: {quantity: angle, of: hub}\n"
      "  th2: {quantity: angle, of: gear}\n"
      "  w1:  {quantity: speed, of: hub}\n"
      "  w2:  {quantity: speed, of: gear}\n"
      "  n:   {quantity: teeth_in_contact, of: sp}\n"
      "  T:   {quantity: torque, of: sp}\n"
      "simulation: {t_end: 0.08, dt_out: 1.0e-5}\n";
  ToothSet ts;
  teeth_init(&ts, 5, alpha);
  dtModel *m = compile_yaml(yaml);
  dtResult r;
  dtStats st;
  simulate(m, 1e-9, 1e-13, &r, &st);
  int c1 = col(m, "th1"), c2 = col(m, "th2"), cw1 = col(m, "w1"), cw2 = col(m, "w2");
  int cn = col(m, "n"), cT = col(m, "T");
  double E0 = 0, maxdE = 0, maxn = 0, maxTerr = 0;
  long rows_contact = 0, rows_free = 0, engagements = 0;
  int prev_in = 0;
  for (long i = 0; i < r.nrow; i++) {
    double phi = val(&r, i, c1) - val(&r, i, c2), x = phi / a, w1 = val(&r, i, cw1), w2 = val(&r, i, cw2);
    double E = 0.5 * J1 * w1 * w1 + 0.5 * J2 * w2 * w2 + kt * a * a * teeth_V(&ts, x);
    if (i == 0) E0 = E;
    maxdE = fmax(maxdE, fabs(E - E0));
    double slope, G = teeth_G(&ts, x, &slope), n = val(&r, i, cn);
    maxTerr = fmax(maxTerr, fabs(val(&r, i, cT) - kt * a * G));
    if (n > 0)
      rows_contact++;
    else
      rows_free++;
    maxn = fmax(maxn, n);
    int in = n > 0 && x > 0; /* engaged on the loaded flank */
    if (in && !prev_in) engagements++;
    prev_in = in;
  }
  print_message(
      "rattle: E0 = %.9g J, max rel drift %.3g, %ld loaded-flank engagements, "
      "max teeth %g, rows in contact %ld / free %ld, events %ld\n",
      E0, maxdE / E0, engagements, maxn, rows_contact, rows_free, st.events);
  assert_float_equal(E0, 0.5 * (J1 + J2) * 5.3 * 5.3, 1e-12);
  assert_true(engagements >= 50); /* >= 50 periods */
  assert_true(rows_contact > 0 && rows_free > 0);
  assert_true(maxn >= 4); /* several teeth engaged, not just the first */
  assert_true(maxdE / E0 < 1e-5);
  assert_true(maxTerr < 1e-9 * kt * a); /* reported torque = k_tooth a G(phi/a) */
  dt_result_free(&r);
  dt_model_free(m);
}

/* ------------------------- (c) single-DOF spline oscillator, eq. (9a), to ground */

/* Piecewise-analytic reference: within a linear segment of G (G = g1 x + g0)
 * x'' = -(kt/J)(g1 x + g0) is a harmonic oscillator (g1 > 0) or free flight
 * (the backlash, g1 = g0 = 0); the exit time of each segment is solved in
 * closed form (acos of the boundary over the amplitude). */
typedef struct {
  double t0, x0, v0, g1, g0, om, xc, dur;
} Seg;

typedef struct {
  Seg *seg;
  int nseg;
} RefSol;

static void ref_build(RefSol *rs, const ToothSet *ts, double kt, double J, double x0, double v0,
                      double t_end) {
  double K[130];
  int nk = teeth_kinks(ts, K);
  int cap = 4096;
  rs->seg = malloc((size_t)cap * sizeof *rs->seg);
  rs->nseg = 0;
  assert_non_null(rs->seg);
  /* segment s spans [K[s-1], K[s]] (K[-1] = -inf, K[nk] = +inf), s = 0..nk */
  int s = 0;
  while (s < nk && K[s] <= x0) s++;
  int start = 0; /* 0: interior, -1: at the lower boundary, +1: at the upper one */
  double t = 0.0, x = x0, v = v0;
  while (t < t_end) {
    double lo = s > 0 ? K[s - 1] : -HUGE_VAL, hi = s < nk ? K[s] : HUGE_VAL;
    double xm = isinf(lo) ? hi - 1.0 : isinf(hi) ? lo + 1.0 : 0.5 * (lo + hi);
    double g1, Gm = teeth_G(ts, xm, &g1), g0 = Gm - g1 * xm;
    Seg sg = {.t0 = t, .x0 = x, .v0 = v, .g1 = g1, .g0 = g0};
    double dt = HUGE_VAL, xe = 0;
    int exit_dir = 0;
    if (g1 == 0.0) {
      assert_true(fabs(g0) < 1e-12);
      if (v > 0) {
        dt = (hi - x) / v;
        xe = hi;
        exit_dir = 1;
      } else {
        dt = (lo - x) / v;
        xe = lo;
        exit_dir = -1;
      }
      sg.om = 0;
    } else {
      double om = sqrt(kt * g1 / J), xc = -g0 / g1, u0 = x - xc;
      double R = hypot(u0, v / om), ph0 = atan2(-v / om, u0);
      sg.om = om;
      sg.xc = xc;
      for (int b = -1; b <= 1; b += 2) {
        double xb = b < 0 ? lo : hi;
        if (isinf(xb)) continue;
        double ub = xb - xc;
        if (fabs(ub) > R) continue;
        double c = acos(fmax(-1.0, fmin(1.0, ub / R)));
        double cand[2], dist[2];
        for (int q = 0; q < 2; q++) {
          double ph = q ? 2 * M_PI - c : c;
          double d = fmod(ph - ph0 + 4 * M_PI, 2 * M_PI);
          cand[q] = d / om;
          dist[q] = fmin(d, 2 * M_PI - d);
        }
        for (int q = 0; q < 2; q++) {
          if (start == b && dist[q] <= dist[1 - q]) continue; /* the trivial root at t = 0 */
          if (cand[q] < dt) {
            dt = cand[q];
            xe = xb;
            exit_dir = b;
          }
        }
      }
      assert_true(isfinite(dt));
    }
    sg.dur = dt;
    if (rs->nseg == cap) {
      cap *= 2;
      rs->seg = realloc(rs->seg, (size_t)cap * sizeof *rs->seg);
      assert_non_null(rs->seg);
    }
    rs->seg[rs->nseg++] = sg;
    /* state at the exit */
    if (sg.om == 0) {
      v = sg.v0;
    } else {
      double u0 = sg.x0 - sg.xc, th = sg.om * dt;
      v = -u0 * sg.om * sin(th) + sg.v0 * cos(th);
    }
    x = xe;
    t += dt;
    s += exit_dir;
    start = -exit_dir; /* entering the next segment through its opposite boundary */
  }
}

static void ref_eval(const RefSol *rs, int *hint, double t, double *x, double *v) {
  int i = *hint;
  while (i + 1 < rs->nseg && rs->seg[i + 1].t0 <= t) i++;
  *hint = i;
  const Seg *s = &rs->seg[i];
  double tau = t - s->t0;
  if (s->om == 0) {
    *x = s->x0 + s->v0 * tau;
    *v = s->v0;
  } else {
    double u0 = s->x0 - s->xc, th = s->om * tau;
    *x = s->xc + u0 * cos(th) + s->v0 / s->om * sin(th);
    *v = -u0 * s->om * sin(th) + s->v0 * cos(th);
  }
}

/* max over the record of |theta - theta_ref| / max|theta_ref| and the same for
 * the speed; the larger of the two. */
static double oscillator_error(double rtol, double atol, const RefSol *rs, double a, int *nseg_seen,
                               long *events) {
  const char *yaml =
      "model: eq9a\n"
      "inertias:\n"
      "  gear: {J: 0.01, speed: 8.0}\n"
      "elements:\n"
      "  sp: {type: spline, from: gear, to: ground, teeth: 4, k_tooth: 1.0e5, backlash: 1.0e-3,\n"
      "       spacing_errors: {values: [0.0, 4.0e-4, 1.0e-3, 7.0e-4]}, G: exact}\n"
      "sensors:\n"
      "  th: {quantity: angle, of: gear}\n"
      "  w:  {quantity: speed, of: gear}\n"
      "simulation: {t_end: 0.05, dt_out: 1.0e-5}\n";
  dtModel *m = compile_yaml(yaml);
  dtResult r;
  dtStats st;
  simulate(m, rtol, atol, &r, &st);
  *events = st.events;
  int cth = col(m, "th"), cw = col(m, "w"), hint = 0;
  double eth = 0, ew = 0, thmax = 0, wmax = 0;
  for (long i = 0; i < r.nrow; i++) {
    double x, v;
    ref_eval(rs, &hint, val(&r, i, 0), &x, &v);
    eth = fmax(eth, fabs(val(&r, i, cth) - a * x));
    ew = fmax(ew, fabs(val(&r, i, cw) - a * v));
    thmax = fmax(thmax, fabs(a * x));
    wmax = fmax(wmax, fabs(a * v));
  }
  *nseg_seen = hint + 1;
  dt_result_free(&r);
  dt_model_free(m);
  return fmax(eth / thmax, ew / wmax);
}

static void test_spline_oscillator_eq9a(void **state) {
  (void)state;
  const double alpha[4] = {0.0, 0.4, 1.0, 0.7}, kt = 1.0e5, J = 0.01, a = 1.0e-3;
  ToothSet ts;
  teeth_init(&ts, 4, alpha);
  RefSol rs;
  ref_build(&rs, &ts, kt, J, 0.0, 8.0 / a, 0.06);
  /* reference sanity: energy of the reference at its segment starts */
  double E0 = 0.5 * J * 8.0 * 8.0, maxdE = 0, xmax = 0;
  for (int i = 0; i < rs.nseg; i++) {
    double x = rs.seg[i].x0, v = rs.seg[i].v0 * a;
    maxdE = fmax(maxdE, fabs(0.5 * J * v * v + kt * a * a * teeth_V(&ts, x) - E0));
    xmax = fmax(xmax, fabs(x));
  }
  assert_true(maxdE < 1e-12 * E0);
  int nseen6, nseen9;
  long ev6, ev9;
  double e6 = oscillator_error(1e-6, 1e-9, &rs, a, &nseen6, &ev6);
  double e9 = oscillator_error(1e-9, 1e-12, &rs, a, &nseen9, &ev9);
  /* kink crossings of the reference in (0, t_end]: each must be located once */
  long ncross = 0;
  for (int i = 1; i < rs.nseg; i++) ncross += rs.seg[i].t0 <= 0.05;
  print_message(
      "eq9a: %ld kink crossings in 0.05 s (events: %ld at rtol 1e-6, %ld at 1e-9), "
      "error rtol 1e-6: %.3g, rtol 1e-9: %.3g (ratio %.1f)\n",
      ncross, ev6, ev9, e6, e9, e6 / e9);
  assert_true(ncross > 100);
  assert_int_equal(ev9, ncross);
  assert_true(labs(ev6 - ncross) <= 1); /* a crossing near t_end may move with the phase error */
  /* measured 1.4e-2 and 5.2e-6: the error is the phase drift accumulated
   * over ~25 cycles and ~460 kink crossings (each one a solver restart) */
  assert_true(e6 < 5e-2);
  assert_true(e9 < 2e-5);
  assert_true(e9 < e6 / 10);
  free(rs.seg);
}

/* ------------------------------------------------ (d) linear -> rigid spline */

static const char *drive_yaml =
    "model: drive\n"
    "inertias:\n"
    "  motor:  {J: 0.02}\n"
    "  hub:    {J: 5.0e-4}\n"
    "  pinion: {J: 1.0e-3}\n"
    "elements:\n"
    "  shaft: {type: shaft, from: motor, to: hub, k: 1.5e4, c: 0.3}\n"
    "  sp: {type: spline, from: hub, to: pinion, teeth: 10, k_tooth: 1.0e4, c: 2.0, G: linear}\n"
    "loads:\n"
    "  - {on: motor, torque: {mean: 20.0, harmonics: [{freq: 50.0, amp: 10.0}]}}\n"
    "  - {on: pinion, torque: {mean: -10.0, harmonics: [{freq: 80.0, amp: 4.0, phase: 0.5}]}}\n"
    "sensors:\n"
    "  wp:  {quantity: speed, of: pinion}\n"
    "  ap:  {quantity: acceleration, of: pinion}\n"
    "  ah:  {quantity: acceleration, of: hub}\n"
    "  Tsp: {quantity: torque, of: sp}\n"
    "  Tsh: {quantity: torque, of: shaft}\n"
    "simulation: {t_end: 0.2, dt_out: 1.0e-4, rtol: 1.0e-9, atol: 1.0e-10}\n"
    "initial: {speed: 100.0}\n";

static double pinion_load(double t) { return -10.0 + 4.0 * cos(2 * M_PI * 80.0 * t + 0.5); }

static void test_linear_tends_to_rigid(void **state) {
  (void)state;
  const double Jp = 1.0e-3, Jh = 5.0e-4;
  dtDoc *doc = parse_yaml(drive_yaml);
  set_path(doc, "sp.G", "rigid");
  dtModel *mr = compile_doc(doc);
  assert_int_equal(mr->nbody, 2); /* hub and pinion merged */
  dtResult rr;
  simulate(mr, 0, 0, &rr, NULL);
  int cw = col(mr, "wp"), cap = col(mr, "ap"), cah = col(mr, "ah"), cT = col(mr, "Tsp"), cS = col(mr, "Tsh");
  /* rigid: the reported torque is what the joint transmits: pinion J_p*alpha_p
   * = T + L(t), hub J_h*alpha_h = T_shaft - T */
  double e_to = 0, e_from = 0, Tmax = 0, wref = 0;
  for (long i = 0; i < rr.nrow; i++) {
    double t = val(&rr, i, 0), T = val(&rr, i, cT);
    e_to = fmax(e_to, fabs(T - (Jp * val(&rr, i, cap) - pinion_load(t))));
    e_from = fmax(e_from, fabs(T - (val(&rr, i, cS) - Jh * val(&rr, i, cah))));
    Tmax = fmax(Tmax, fabs(T));
    wref = fmax(wref, fabs(val(&rr, i, cw)));
    assert_true(val(&rr, i, cap) == val(&rr, i, cah));
  }
  print_message(
      "rigid spline: max |T - (Jp ap - L)| = %.3g, |T - (T_shaft - Jh ah)| = %.3g, "
      "max |T| = %.3g N.m\n",
      e_to, e_from, Tmax);
  assert_true(Tmax > 5.0);
  assert_true(e_to < 1e-9 * Tmax);
  assert_true(e_from < 1e-9 * Tmax);
  const char *kts[4] = {"1.0e4", "1.0e5", "1.0e6", "1.0e7"};
  double prev = HUGE_VAL, err[4];
  set_path(doc, "sp.G", "linear");
  for (int c = 0; c < 4; c++) {
    set_path(doc, "sp.k_tooth", kts[c]);
    dtModel *ml = compile_doc(doc);
    assert_int_equal(ml->nbody, 3);
    dtResult rl;
    simulate(ml, 0, 0, &rl, NULL);
    assert_int_equal(rl.nrow, rr.nrow);
    double e = 0;
    for (long i = 0; i < rl.nrow; i++) e = fmax(e, fabs(val(&rl, i, cw) - val(&rr, i, cw)));
    err[c] = e / wref;
    print_message("k_tooth = %s: max |w_pinion(linear) - w_pinion(rigid)| / max|w| = %.3g\n", kts[c], err[c]);
    assert_true(err[c] < prev);
    prev = err[c];
    dt_result_free(&rl);
    dt_model_free(ml);
  }
  assert_true(err[3] < 1e-4);
  assert_true(err[3] < err[0] / 30);
  dt_result_free(&rr);
  dt_model_free(mr);
  dt_doc_free(doc);
}

/* ---------------------------------------------- (e) approximate -> exact G */

/* Linear spacing errors of fixed total spread S = 2 (alpha = S/(n-1)) and
 * fixed total stiffness (k_tooth = K/n): the approximate G differs from the
 * exact one by alpha/8 at most, so the responses converge as n grows. */
static double run_spline_G(int n, const char *G, dtResult *r) {
  char yaml[1024];
  snprintf(yaml, sizeof yaml,
           "model: conv\n"
           "inertias:\n"
           "  gear: {J: 0.01, speed: 4.5}\n"
           "elements:\n"
           "  sp: {type: spline, from: gear, to: ground, teeth: %d, k_tooth: %.17g, backlash: 1.0e-3,\n"
           "       spacing_errors: {pattern: linear, alpha: %.17g}, G: %s}\n"
           "sensors:\n"
           "  th: {quantity: angle, of: gear}\n"
           "  n:  {quantity: teeth_in_contact, of: sp}\n"
           "simulation: {t_end: 0.03, dt_out: 1.0e-5, rtol: 1.0e-10, atol: 1.0e-13}\n",
           n, 4.0e5 / n, 2.0 / (n - 1), G);
  dtModel *m = compile_yaml(yaml);
  simulate(m, 0, 0, r, NULL);
  double maxn = 0;
  for (long i = 0; i < r->nrow; i++) maxn = fmax(maxn, val(r, i, 2));
  dt_model_free(m);
  return maxn;
}

static void test_approximate_tends_to_exact(void **state) {
  (void)state;
  const int ns[4] = {5, 10, 20, 40};
  double prev = HUGE_VAL, d[4];
  for (int c = 0; c < 4; c++) {
    dtResult re, ra;
    double ne = run_spline_G(ns[c], "exact", &re);
    double na = run_spline_G(ns[c], "approximate", &ra);
    assert_int_equal(re.nrow, ra.nrow);
    double dm = 0, thmax = 0;
    for (long i = 0; i < re.nrow; i++) {
      dm = fmax(dm, fabs(val(&re, i, 1) - val(&ra, i, 1)));
      thmax = fmax(thmax, fabs(val(&re, i, 1)));
    }
    d[c] = dm / thmax;
    print_message(
        "n = %2d: max |theta_exact - theta_approx| / max|theta| = %.4g (max teeth in "
        "contact %g exact, %.3f approx, amplitude x = %.3f)\n",
        ns[c], d[c], ne, na, thmax / 1e-3);
    /* partial contact only: the amplitude stays inside 1 < x < 1 + S */
    assert_true(thmax / 1e-3 > 1.5 && thmax / 1e-3 < 3.0);
    assert_true(ne < ns[c]);
    assert_true(d[c] < prev);
    prev = d[c];
    dt_result_free(&re);
    dt_result_free(&ra);
  }
  assert_true(d[3] < d[0] / 10);
}

/* ------------------------------------------------------ (f) Coulomb friction */

/* Ramp load T = r t on J with Coulomb friction Tc to ground: stuck (w = 0
 * exactly, friction torque = r t) until t_b = Tc / r, then
 * J w' = r t - Tc, w(t) = (r (t^2 - t_b^2)/2 - Tc (t - t_b)) / J = r (t - t_b)^2 / (2 J). */
static void test_friction_breakaway(void **state) {
  (void)state;
  const double J = 0.5, Tc = 2.345, rate = 10.0, tb = Tc / rate;
  const char *yaml =
      "model: breakaway\n"
      "inertias:\n"
      "  body: {J: 0.5}\n"
      "elements:\n"
      "  fr: {type: friction, from: body, to: ground, torque: 2.345}\n"
      "loads:\n"
      "  - {on: body, torque: {ramp: {height: 10.0, duration: 1.0}}}\n"
      "sensors:\n"
      "  w:    {quantity: speed, of: body}\n"
      "  th:   {quantity: angle, of: body}\n"
      "  mode: {quantity: mode, of: fr}\n"
      "  T:    {quantity: torque, of: fr}\n"
      "simulation: {t_end: 0.5, dt_out: 1.0e-3, rtol: 1.0e-9, atol: 1.0e-12}\n";
  dtModel *m = compile_yaml(yaml);
  dtResult r;
  dtStats st;
  simulate(m, 0, 0, &r, &st);
  int cw = col(m, "w"), cth = col(m, "th"), cm = col(m, "mode"), cT = col(m, "T");
  long nstuck = 0, nslip = 0;
  double ew = 0, etb = 0, eT = 0;
  for (long i = 0; i < r.nrow; i++) {
    double t = val(&r, i, 0), w = val(&r, i, cw);
    if (t < tb) {
      nstuck++;
      assert_true(w == 0.0); /* exactly: no creep */
      assert_true(val(&r, i, cth) == 0.0);
      assert_true(val(&r, i, cm) == 0.0);
      eT = fmax(eT, fabs(val(&r, i, cT) - rate * t)); /* holds the load */
    } else {
      nslip++;
      double wex = rate * (t - tb) * (t - tb) / (2 * J);
      assert_true(w > 0);
      assert_true(val(&r, i, cm) == 1.0);
      assert_float_equal(val(&r, i, cT), Tc, 1e-12);
      ew = fmax(ew, fabs(w - wex) / fmax(wex, 1e-3));
      if (t > tb + 0.01) etb = fmax(etb, fabs(t - sqrt(2 * J * w / rate) - tb) / tb);
    }
  }
  print_message(
      "breakaway: %ld stuck rows, %ld slipping rows, max rel error of w %.3g, of the "
      "breakaway time (from w) %.3g, events %ld\n",
      nstuck, nslip, ew, etb, st.events);
  assert_int_equal(nstuck, 235); /* rows t = 0 .. 0.234 */
  assert_int_equal(nslip, 266);
  assert_true(eT < 1e-9);
  assert_true(ew < 1e-6);
  assert_true(etb < 1e-6);
  assert_true(st.events >= 1);
  dt_result_free(&r);
  dt_model_free(m);
}

/* Loads below the friction limit: nothing moves, not even by 1 ulp.  To
 * ground (fluctuating load |L| <= 2.3 < 2.345) and between two inertias
 * (the pair accelerates as one; the friction carries L J_b/(J_a+J_b)). */
static void test_friction_holds(void **state) {
  (void)state;
  const char *yaml =
      "model: hold\n"
      "inertias:\n"
      "  body: {J: 0.5}\n"
      "  a: {J: 0.3}\n"
      "  b: {J: 0.1}\n"
      "  hub:    {J: 0.2}\n"
      "  pinion: {J: 0.05}\n"
      "  disc:   {J: 0.15}\n"
      "  hub2:   {J: 0.2}\n"
      "  pin2:   {J: 0.05}\n"
      "elements:\n"
      "  fr: {type: friction, from: body, to: ground, torque: 2.345}\n"
      "  cl: {type: friction, from: a, to: b, torque: 1.0}\n"
      "  spr: {type: spline, from: hub, to: pinion, teeth: 10, k_tooth: 1.0e5, G: rigid}\n"
      "  cd:  {type: friction, from: pinion, to: disc, torque: 3.0}\n"
      "  sp2: {type: spline, from: hub2, to: pin2, teeth: 10, k_tooth: 1.0e5, G: rigid}\n"
      "  fg2: {type: friction, from: pin2, to: ground, torque: 5.0}\n"
      "loads:\n"
      "  - {on: body, torque: {mean: -1.5, harmonics: [{freq: 7.0, amp: 0.8}]}}\n"
      "  - {on: a, torque: {mean: 2.0, harmonics: [{freq: 3.0, amp: 1.9}]}}\n"
      "  - {on: hub, torque: {sine: {amp: 4.0, freq: 5.0}}}\n"
      "  - {on: hub2, torque: {sine: {amp: 4.5, freq: 4.0, phase: 1.0}}}\n"
      "sensors:\n"
      "  w:   {quantity: speed, of: body}\n"
      "  th:  {quantity: angle, of: body}\n"
      "  T:   {quantity: torque, of: fr}\n"
      "  wa:  {quantity: speed, of: a}\n"
      "  wr:  {quantity: relative_speed, of: cl}\n"
      "  Tcl: {quantity: torque, of: cl}\n"
      "  mcl: {quantity: mode, of: cl}\n"
      "  Tspr: {quantity: torque, of: spr}\n"
      "  Tcd: {quantity: torque, of: cd}\n"
      "  wd:  {quantity: speed, of: disc}\n"
      "  wh:  {quantity: speed, of: hub}\n"
      "  w2:  {quantity: speed, of: hub2}\n"
      "  Tsp2: {quantity: torque, of: sp2}\n"
      "  Tfg2: {quantity: torque, of: fg2}\n"
      "simulation: {t_end: 1.0, dt_out: 1.0e-3, rtol: 1.0e-9, atol: 1.0e-12}\n";
  dtModel *m = compile_yaml(yaml);
  dtResult r;
  simulate(m, 0, 0, &r, NULL);
  int cw = col(m, "w"), cth = col(m, "th"), cT = col(m, "T"), cwa = col(m, "wa");
  int cwr = col(m, "wr"), cTc = col(m, "Tcl"), cmc = col(m, "mcl");
  int cTs = col(m, "Tspr"), cTd = col(m, "Tcd"), cwd = col(m, "wd"), cwh = col(m, "wh");
  int cw2 = col(m, "w2"), cTs2 = col(m, "Tsp2"), cTf2 = col(m, "Tfg2");
  double eT = 0, eTc = 0, ewa = 0, echain = 0;
  for (long i = 0; i < r.nrow; i++) {
    double t = val(&r, i, 0);
    /* hub =rigid= pinion -stuck- disc, sine load on hub: one body of
     * J = 0.4; the spline carries (J_p + J_d) alpha, the friction J_d alpha */
    double Lh = 4.0 * sin(2 * M_PI * 5.0 * t), al = Lh / 0.4;
    assert_true(val(&r, i, cwd) == val(&r, i, cwh));
    echain = fmax(echain, fmax(fabs(val(&r, i, cTs) - 0.2 * al), fabs(val(&r, i, cTd) - 0.15 * al)));
    /* hub2 =rigid= pin2 -stuck to ground-: held; both links carry the load */
    double L2 = 4.5 * sin(2 * M_PI * 4.0 * t + 1.0);
    assert_true(val(&r, i, cw2) == 0.0);
    echain = fmax(echain, fmax(fabs(val(&r, i, cTs2) - L2), fabs(val(&r, i, cTf2) - L2)));
    assert_true(val(&r, i, cw) == 0.0);
    assert_true(val(&r, i, cth) == 0.0);
    assert_true(val(&r, i, cwr) == 0.0);
    assert_true(val(&r, i, cmc) == 0.0);
    double L = -1.5 + 0.8 * cos(2 * M_PI * 7.0 * t), La = 2.0 + 1.9 * cos(2 * M_PI * 3.0 * t);
    eT = fmax(eT, fabs(val(&r, i, cT) - L));
    eTc = fmax(eTc, fabs(val(&r, i, cTc) - La * 0.1 / 0.4));
    /* w_a = int La / 0.4 */
    double wa = (2.0 * t + 1.9 * sin(2 * M_PI * 3.0 * t) / (2 * M_PI * 3.0)) / 0.4;
    ewa = fmax(ewa, fabs(val(&r, i, cwa) - wa));
  }
  print_message(
      "hold: max |T_fr - L| = %.3g, |T_cl - L J_b/(J_a+J_b)| = %.3g, |w_a - exact| = %.3g, "
      "rigid+stuck chain torques %.3g\n",
      eT, eTc, ewa, echain);
  assert_true(echain < 1e-12);
  assert_true(eT < 1e-12);
  assert_true(eTc < 1e-9);
  assert_true(ewa < 1e-6);
  dt_result_free(&r);
  dt_model_free(m);
}

/* Slip -> stick: (1) J = 0.5 at w0 = 1 against Tc = 2 with a load 0.5 < Tc
 * decelerates at (Tc - L)/J = 3 to rest at t = 1/3 and then stays exactly at
 * rest (the friction holds L), at theta = w0^2/(2*3) = 1/6; (2) with a load
 * -3 (|L| > Tc) it stops at t = 0.1 and runs backward at (|L| - Tc)/J = 2;
 * (3) a clutch between J_a = 0.3 at 10 rad/s and J_b = 0.1 at rest slips
 * until the speeds meet at t = 10/(1/0.3 + 1/0.1) = 0.75 s and then stays
 * locked at the momentum speed 3/0.4 = 7.5 rad/s. */
static void test_friction_stop_and_lockup(void **state) {
  (void)state;
  const char *yaml =
      "model: stop\n"
      "inertias:\n"
      "  s:  {J: 0.5, speed: 1.0}\n"
      "  rv: {J: 0.5, speed: 1.0}\n"
      "  a:  {J: 0.3, speed: 10.0}\n"
      "  b:  {J: 0.1, speed: 0.0}\n"
      "elements:\n"
      "  fs: {type: friction, from: s, to: ground, torque: 2.0}\n"
      "  fr: {type: friction, from: rv, to: ground, torque: 2.0}\n"
      "  cl: {type: friction, from: a, to: b, torque: 1.0}\n"
      "loads:\n"
      "  - {on: s, torque: 0.5}\n"
      "  - {on: rv, torque: -3.0}\n"
      "sensors:\n"
      "  ws:  {quantity: speed, of: s}\n"
      "  ths: {quantity: angle, of: s}\n"
      "  Ts:  {quantity: torque, of: fs}\n"
      "  ms:  {quantity: mode, of: fs}\n"
      "  wr:  {quantity: speed, of: rv}\n"
      "  mr:  {quantity: mode, of: fr}\n"
      "  wa:  {quantity: speed, of: a}\n"
      "  wb:  {quantity: speed, of: b}\n"
      "  mc:  {quantity: mode, of: cl}\n"
      "  Tc:  {quantity: torque, of: cl}\n"
      "simulation: {t_end: 1.0, dt_out: 1.0e-3, rtol: 1.0e-10, atol: 1.0e-12}\n";
  dtModel *m = compile_yaml(yaml);
  dtResult r;
  dtStats st;
  simulate(m, 0, 0, &r, &st);
  int cws = col(m, "ws"), cths = col(m, "ths"), cTs = col(m, "Ts"), cms = col(m, "ms");
  int cwr = col(m, "wr"), cmr = col(m, "mr"), cwa = col(m, "wa"), cwb = col(m, "wb");
  int cmc = col(m, "mc"), cTc = col(m, "Tc");
  double e1 = 0, e2 = 0, e3 = 0, emom = 0, th_stop = -1;
  for (long i = 0; i < r.nrow; i++) {
    double t = val(&r, i, 0);
    /* (1) */
    if (t < 1.0 / 3.0 - 1e-9) {
      e1 = fmax(e1, fabs(val(&r, i, cws) - (1.0 - 3.0 * t)));
      assert_true(val(&r, i, cms) == 1.0);
      assert_float_equal(val(&r, i, cTs), 2.0, 1e-12);
    } else if (t > 1.0 / 3.0 + 1e-9) {
      assert_true(val(&r, i, cws) == 0.0);
      assert_true(val(&r, i, cms) == 0.0);
      assert_float_equal(val(&r, i, cTs), 0.5, 1e-12);
      if (th_stop < 0) th_stop = val(&r, i, cths);
      assert_true(val(&r, i, cths) == th_stop); /* no creep at all */
    }
    /* (2) */
    double wrex = t < 0.1 ? 1.0 - 10.0 * t : -2.0 * (t - 0.1);
    e2 = fmax(e2, fabs(val(&r, i, cwr) - wrex));
    if (t < 0.1 - 1e-9) assert_true(val(&r, i, cmr) == 1.0);
    if (t > 0.1 + 1e-9) assert_true(val(&r, i, cmr) == -1.0);
    /* (3) */
    double wa = val(&r, i, cwa), wb = val(&r, i, cwb);
    emom = fmax(emom, fabs(0.3 * wa + 0.1 * wb - 3.0));
    if (t < 0.75 - 1e-9) {
      e3 = fmax(e3, fmax(fabs(wa - (10.0 - t / 0.3)), fabs(wb - t / 0.1)));
      assert_true(val(&r, i, cmc) == 1.0);
    } else if (t > 0.75 + 1e-9) {
      assert_true(wa == wb); /* locked: relative speed exactly 0 */
      assert_true(val(&r, i, cmc) == 0.0);
      assert_true(fabs(val(&r, i, cTc)) < 1e-12); /* nothing to transmit */
      e3 = fmax(e3, fabs(wa - 7.5));
    }
  }
  print_message(
      "stop/lock-up: decel error %.3g, stop angle %.15g (1/6), reversal error %.3g, "
      "clutch error %.3g, momentum error %.3g, events %ld\n",
      e1, th_stop, e2, e3, emom, st.events);
  assert_true(e1 < 1e-9);
  assert_float_equal(th_stop, 1.0 / 6.0, 1e-9);
  assert_true(e2 < 1e-9);
  assert_true(e3 < 1e-9);
  assert_true(emom < 1e-12);
  dt_result_free(&r);
  dt_model_free(m);
}

/* ----------------------------------------------------------- (g) gear ratio */

/* Pinion driven by Tm, gear braked by a damper c_d to ground, stiff damped
 * mesh: w_gear / w_pinion = r_from / r_to from the first row on (initial
 * speeds propagated through the ratio) and in the steady state
 * F = Tm / r_p, w_g = r_g F / c_d, mesh deflection delta = F / k. */
static void test_gear_ratio(void **state) {
  (void)state;
  const double rp = 0.03, rg = 0.09, Tm = 10.0, cd = 0.85, k = 2.0e8;
  const double F = Tm / rp, wg = rg * F / cd, wp = wg * rg / rp;
  char yaml[1500];
  snprintf(
      yaml, sizeof yaml,
      "model: gears\n"
      "inertias:\n"
      "  pinion: {J: 1.0e-3}\n"
      "  gear:   {J: 8.0e-3}\n"
      "elements:\n"
      "  mesh: {type: gear_mesh, from: pinion, to: gear, r_from: 0.03, r_to: 0.09, k: 2.0e8, c: 2000.0}\n"
      "  drag: {type: damper, from: gear, to: ground, c: 0.85}\n"
      "loads:\n"
      "  - {on: pinion, torque: 10.0}\n"
      "sensors:\n"
      "  wp: {quantity: speed, of: pinion}\n"
      "  wg: {quantity: speed, of: gear}\n"
      "  delta: {quantity: relative_angle, of: mesh}\n"
      "  Tm: {quantity: torque, of: mesh}\n"
      "simulation: {t_end: 0.6, dt_out: 1.0e-3, rtol: 1.0e-10, atol: 1.0e-12}\n"
      "initial: {speed: %.17g}\n",
      wp);
  dtModel *m = compile_yaml(yaml);
  dtResult r;
  simulate(m, 0, 0, &r, NULL);
  int cp = col(m, "wp"), cg = col(m, "wg"), cd_ = col(m, "delta"), cT = col(m, "Tm");
  assert_float_equal(val(&r, 0, cp), wp, 1e-12 * wp);
  assert_float_equal(val(&r, 0, cg) / val(&r, 0, cp), rp / rg, 1e-15);
  long last = r.nrow - 1;
  double ratio = val(&r, last, cg) / val(&r, last, cp);
  print_message(
      "gears: steady w_p = %.12g (%.12g), w_g = %.12g (%.12g), ratio %.15g, delta = %.6g m "
      "(%.6g), mesh torque %.9g (%.9g)\n",
      val(&r, last, cp), wp, val(&r, last, cg), wg, ratio, val(&r, last, cd_), F / k, val(&r, last, cT),
      rg * F);
  assert_float_equal(ratio, rp / rg, 1e-9);
  assert_float_equal(val(&r, last, cg), wg, 1e-7 * wg);
  assert_float_equal(val(&r, last, cp), wp, 1e-7 * wp);
  assert_float_equal(val(&r, last, cd_), F / k, 1e-6 * F / k);
  assert_float_equal(val(&r, last, cT), rg * F, 1e-6 * rg * F);
  dt_result_free(&r);
  dt_model_free(m);
  /* the same, the initial speed given at the gear (propagated backward
   * through the mesh: w_p = w_g r_to / r_from) */
  dtDoc *doc = parse_yaml(yaml);
  char ws[40];
  snprintf(ws, sizeof ws, "%.17g", wg);
  set_path(doc, "initial.speed", ws);
  set_path(doc, "initial.at", "gear");
  m = compile_doc(doc);
  dt_doc_free(doc);
  simulate(m, 0, 0, &r, NULL);
  assert_float_equal(val(&r, 0, cg), wg, 1e-12 * wg);
  assert_float_equal(val(&r, 0, cp), wp, 1e-12 * wp);
  last = r.nrow - 1;
  assert_float_equal(val(&r, last, cg) / val(&r, last, cp), rp / rg, 1e-9);
  assert_float_equal(val(&r, last, cg), wg, 1e-7 * wg);
  dt_result_free(&r);
  dt_model_free(m);
}

/* Undamped gear pair with backlash b (no stiffness variation): the pinion
 * starts faster than the ratio allows, the teeth rattle across the backlash;
 * E = 1/2 sum J w^2 + 1/2 k gb(delta)^2 is conserved and the line-of-action
 * momentum-like invariant J_p w_p / r_p + J_g w_g / r_g is too (the mesh force
 * acts with -r_p F and +r_g F). */
static void test_mesh_energy(void **state) {
  (void)state;
  const double Jp = 1.0e-3, Jg = 8.0e-3, rp = 0.03, rg = 0.09, k = 2.0e7, b = 5.0e-5;
  const char *yaml =
      "model: mesh_rattle\n"
      "inertias:\n"
      "  pin:  {J: 1.0e-3, speed: 4.0}\n"
      "  gear: {J: 8.0e-3, speed: 0.0}\n"
      "elements:\n"
      "  m1: {type: gear_mesh, from: pin, to: gear, r_from: 0.03, r_to: 0.09, k: 2.0e7, backlash: 5.0e-5}\n"
      "sensors:\n"
      "  wp: {quantity: speed, of: pin}\n"
      "  wg: {quantity: speed, of: gear}\n"
      "  delta: {quantity: relative_angle, of: m1}\n"
      "  c: {quantity: teeth_in_contact, of: m1}\n"
      "  T: {quantity: torque, of: m1}\n"
      "simulation: {t_end: 0.05, dt_out: 1.0e-5}\n";
  dtModel *m = compile_yaml(yaml);
  dtResult r;
  dtStats st;
  simulate(m, 1e-9, 1e-13, &r, &st);
  int cp = col(m, "wp"), cg = col(m, "wg"), cd = col(m, "delta"), cc = col(m, "c"), cT = col(m, "T");
  double E0 = 0.5 * Jp * 16.0, P0 = Jp * 4.0 / rp, maxdE = 0, maxdP = 0, eT = 0;
  long ncontact = 0, nfree = 0, impacts = 0;
  int prev = 0;
  for (long i = 0; i < r.nrow; i++) {
    double wp = val(&r, i, cp), wg = val(&r, i, cg), dl = val(&r, i, cd);
    double gb = dl > b ? dl - b : dl < -b ? dl + b : 0.0;
    double E = 0.5 * Jp * wp * wp + 0.5 * Jg * wg * wg + 0.5 * k * gb * gb;
    maxdE = fmax(maxdE, fabs(E - E0));
    maxdP = fmax(maxdP, fabs(Jp * wp / rp + Jg * wg / rg - P0));
    eT = fmax(eT, fabs(val(&r, i, cT) - rg * k * gb));
    int in = val(&r, i, cc) > 0;
    assert_true(in == (gb != 0.0));
    ncontact += in;
    nfree += !in;
    impacts += in && !prev;
    prev = in;
  }
  print_message(
      "mesh rattle: %ld impacts, rows in contact %ld / free %ld, events %ld, rel energy "
      "drift %.3g, invariant drift %.3g\n",
      impacts, ncontact, nfree, st.events, maxdE / E0, maxdP / P0);
  assert_true(impacts >= 20);
  assert_true(nfree > 0 && ncontact > 0);
  assert_true(maxdE / E0 < 1e-5);
  assert_true(maxdP / P0 < 1e-9);
  assert_true(eT < 1e-9 * rg * k * b);
  dt_result_free(&r);
  dt_model_free(m);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_ring_frequency),
      cmocka_unit_test(test_spline_energy),
      cmocka_unit_test(test_spline_oscillator_eq9a),
      cmocka_unit_test(test_approximate_tends_to_exact),
      cmocka_unit_test(test_friction_breakaway),
      cmocka_unit_test(test_friction_holds),
      cmocka_unit_test(test_friction_stop_and_lockup),
      cmocka_unit_test(test_gear_ratio),
      cmocka_unit_test(test_mesh_energy),
      /* last: G linear trips the update_brackets overflow under ASan (see test_solver) */
      cmocka_unit_test(test_linear_tends_to_rigid),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
