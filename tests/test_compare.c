/* Tests of dtsim compare (analysis/dt_compare.c) and campbell
 * (analysis/dt_campbell.c) on models with closed-form frequencies:
 *   three inertias J1 -shaft k1- J2 =spline ks= J3 (free, drag on J3):
 *     rigid spline: one mode, w^2 = k1 (J1 + J23) / (J1 J23), J23 = J2 + J3;
 *     linear spline (ks = n k_t): w^4 - w^2 [k1 (1/J1 + 1/J2) + ks (1/J2 + 1/J3)]
 *                                 + k1 ks (J1 + J2 + J3) / (J1 J2 J3) = 0;
 *   two inertias J1 -k- J2: w^2 = k (J1 + J2) / (J1 J2), interference at
 *   rpm = 60 f / order; a mesh's order is teeth_from * |w_from / w_shaft|. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define DT_TEST_NAME "test_compare.yaml"
#include "dt_test_util.h"

#include "analysis/dt_campbell.h"
#include "analysis/dt_linear.h"
#include "analysis/dt_compare.h"

static const double J1 = 0.02, J2 = 0.01, J3 = 0.03, K1 = 1.0e4;

/* The three-inertia model with a spline of 10 teeth of stiffness kt. */
static char *three_inertia(double kt, double c, const char *extra_spline, const char *G) {
  char *s = malloc(4096);
  snprintf(s, 4096,
           "inertias:\n"
           "  j1: {J: %g}\n  j2: {J: %g}\n  j3: {J: %g}\n"
           "elements:\n"
           "  k1: {type: shaft, from: j1, to: j2, k: %g, c: 0.2}\n"
           "  sp1: {type: spline, from: j2, to: j3, teeth: 10, k_tooth: %g, c: %g,\n"
           "        backlash: 1.0e-4, G: %s%s}\n"
           "  drag: {type: damper, from: j3, to: ground, c: 0.5}\n"
           "loads:\n"
           "  - {on: j1, torque: {mean: 10.0, harmonics: [{freq: 20.0, amp: 5.0, phase: 0.0}]}}\n"
           "sensors:\n"
           "  w3: {quantity: speed, of: j3}\n"
           "  tq: {quantity: torque, of: k1}\n"
           "simulation: {t_end: 1.0, dt_out: 1.0e-3, rtol: 1.0e-7, atol: 1.0e-9}\n"
           "initial: {speed: 20.0}\n",
           J1, J2, J3, K1, kt, c, G, extra_spline ? extra_spline : "");
  return s;
}

static char tmpdir[256];

static int setup(void **state) {
  (void)state;
  const char *base = getenv("TMPDIR");
  snprintf(tmpdir, sizeof tmpdir, "%s/dtsim_cmp_XXXXXX", base && base[0] ? base : "/tmp");
  return mkdtemp(tmpdir) ? 0 : -1;
}

static int teardown(void **state) {
  (void)state;
  char cmd[512];
  snprintf(cmd, sizeof cmd, "rm -rf '%s'", tmpdir);
  return system(cmd) == 0 ? 0 : -1;
}

static void write_model(const char *name, const char *yaml, char *path, size_t n) {
  snprintf(path, n, "%s/%s", tmpdir, name);
  FILE *f = fopen(path, "w");
  assert_non_null(f);
  fputs(yaml, f);
  fclose(f);
}

static void run_compare(const char *path, const int *assume, int nassume, dtCompare *c) {
  dtCompareOptions o = {0};
  o.steady_from = NAN;
  o.nassume = nassume;
  for (int k = 0; k < nassume; k++) o.assume[k] = assume[k];
  dtError err;
  dt_error_clear(&err);
  int rc = dt_compare_run(path, &o, c, &err);
  if (rc) {
    char buf[2048];
    fail_msg("compare failed: %s", dt_error_format(&err, buf, sizeof buf));
  }
}

/* Frequencies [Hz] of a free chain Ja -ka- Jb -kb- Jc (lower, upper). */
static void chain3(double Ja, double Jb, double Jc, double ka, double kb, double *lo, double *hi) {
  double a = ka * (1 / Ja + 1 / Jb) + kb * (1 / Jb + 1 / Jc);
  double b = ka * kb * (Ja + Jb + Jc) / (Ja * Jb * Jc);
  double d = sqrt(a * a - 4 * b);
  *lo = sqrt(0.5 * (a - d)) / (2 * M_PI);
  *hi = sqrt(0.5 * (a + d)) / (2 * M_PI);
}

static void chain_freqs(double ks, double *lo, double *hi) { chain3(J1, J2, J3, K1, ks, lo, hi); }

static double rigid_freq(void) {
  double J23 = J2 + J3;
  return sqrt(K1 * (J1 + J23) / (J1 * J23)) / (2 * M_PI);
}

/* A soft spline: rigid shifts mode 1 by the closed-form amount and loses
 * mode 2; the verdict says compliant. */
static void test_soft_spline_verdict(void **state) {
  (void)state;
  const double kt = 500.0, ks = 10 * kt;
  char *yaml = three_inertia(kt, 0.1, NULL, "exact");
  char path[512];
  write_model("soft.yaml", yaml, path, sizeof path);
  free(yaml);
  const int as[2] = {DT_G_RIGID_A, DT_G_LINEAR_A};
  dtCompare c;
  run_compare(path, as, 2, &c);
  assert_int_equal(c.nspline, 1);
  const dtCmpSpline *s = &c.sp[0];
  assert_int_equal(s->nvar, 2);
  assert_int_equal(s->var[s->ref].assume, DT_G_LINEAR_A);
  const dtCmpRun *R = &c.run[s->var[s->ref].run], *V = &c.run[s->var[0].run];
  assert_int_equal(R->modes_status, 0);
  assert_int_equal(V->modes_status, 0);
  double lo, hi, fr = rigid_freq();
  chain_freqs(ks, &lo, &hi);
  assert_int_equal(R->nfreq, 2);
  assert_int_equal(V->nfreq, 1);
  assert_true(fabs(R->freq[0] - lo) < 1e-6 * lo);
  assert_true(fabs(R->freq[1] - hi) < 1e-6 * hi);
  assert_true(fabs(V->freq[0] - fr) < 1e-6 * fr);
  assert_int_equal(s->nverdict, 1);
  const dtCmpVerdict *vd = &s->verdict[0];
  assert_int_equal(vd->assume, DT_G_RIGID_A);
  assert_int_equal(vd->mode, 0);
  double shift = (fr - lo) / lo * 100.0;
  assert_true(fabs(vd->shift_pct - shift) < 1e-4 * fabs(shift));
  assert_int_equal(vd->removed, 1); /* the spline mode at hi < 500 Hz disappears */
  assert_true(vd->compliant);
  assert_non_null(strstr(vd->text, "model it compliant"));
  assert_non_null(strstr(vd->text, "sp1: rigid shifts mode 1"));
  /* rigid and linear splines: every tooth in contact, all the time */
  for (int v = 0; v < 2; v++) {
    const dtCmpRun *X = &c.run[s->var[v].run];
    assert_true(X->c_full[0] == 1.0 && X->c_partial[0] == 0.0 && X->c_sep[0] == 0.0);
    assert_true(X->c_min[0] == 10.0 && X->c_max[0] == 10.0);
  }
  /* a JSON report and plots */
  char jp[600], pd[600];
  snprintf(jp, sizeof jp, "%s/soft.json", tmpdir);
  snprintf(pd, sizeof pd, "%s/plots", tmpdir);
  dtError err;
  dt_error_clear(&err);
  assert_int_equal(dt_compare_write_json(&c, jp, &err), 0);
  int nfiles = 0;
  assert_int_equal(dt_compare_plot(&c, pd, &nfiles, &err), 0);
  assert_int_equal(nfiles, 7); /* time: 2 sensors + torque + contact; spectra: not of the
                                  constant contact (every tooth, rigid and linear) */
  FILE *f = fopen(jp, "r");
  assert_non_null(f);
  char buf[8192];
  size_t n = fread(buf, 1, sizeof buf - 1, f);
  buf[n] = '\0';
  fclose(f);
  assert_non_null(strstr(buf, "\"verdicts\""));
  assert_non_null(strstr(buf, "\"compliant\":\ttrue"));
  dt_compare_free(&c);
}

/* A stiff spline: rigid agrees with linear (the spline mode lies far above
 * the output's band); the verdict says adequate. */
static void test_stiff_spline_adequate(void **state) {
  (void)state;
  const double kt = 1.0e6, ks = 10 * kt;
  char *yaml = three_inertia(kt, 20.0, NULL, "exact");
  char path[512];
  write_model("stiff.yaml", yaml, path, sizeof path);
  free(yaml);
  const int as[2] = {DT_G_RIGID_A, DT_G_LINEAR_A};
  dtCompare c;
  run_compare(path, as, 2, &c);
  const dtCmpSpline *s = &c.sp[0];
  assert_int_equal(s->nverdict, 1);
  const dtCmpVerdict *vd = &s->verdict[0];
  double lo, hi;
  chain_freqs(ks, &lo, &hi);
  assert_true(hi > c.band_hz);
  double shift = (rigid_freq() - lo) / lo * 100.0;
  assert_true(fabs(shift) < 0.05);
  assert_true(fabs(vd->shift_pct - shift) < 1e-3);
  assert_int_equal(vd->removed, 0);
  assert_int_equal(vd->above_band, 1);
  assert_true(fabs(vd->torque_pct) < 1.0);
  assert_false(vd->compliant);
  assert_non_null(strstr(vd->text, "rigid is adequate here"));
  dt_compare_free(&c);
}

/* Exact G with backlash under a load that reverses: contact shares of the
 * steady window sum to 1 and match a count over the model's own sensor;
 * a sampled spline cannot be exact (skipped, with the reason). */
static void test_contact_shares_and_sample(void **state) {
  (void)state;
  const char *yaml =
      "inertias:\n  a: {J: 0.01}\n  b: {J: 0.01}\n"
      "elements:\n"
      "  sp1: {type: spline, from: a, to: b, teeth: 8, k_tooth: 2.0e4, c: 0.05, backlash: 1.0e-3,\n"
      "        spacing_errors: {pattern: linear, alpha: 0.5}}\n"
      "  drag: {type: damper, from: b, to: ground, c: 0.02}\n"
      "loads:\n  - {on: a, torque: {mean: 0.5, harmonics: [{freq: 15.0, amp: 8.0, phase: 0.0}]}}\n"
      "sensors:\n  n: {quantity: teeth_in_contact, of: sp1}\n"
      "simulation: {t_end: 0.6, dt_out: 5.0e-4}\n";
  char path[512];
  write_model("contact.yaml", yaml, path, sizeof path);
  const int as[2] = {DT_G_RIGID_A, DT_G_EXACT_A};
  dtCompare c;
  run_compare(path, as, 2, &c);
  const dtCmpSpline *s = &c.sp[0];
  const dtCmpRun *R = &c.run[s->var[1].run];
  assert_int_equal(R->status, 0);
  assert_true(fabs(R->c_partial[0] + R->c_sep[0] + R->c_full[0] - 1.0) < 1e-12);
  assert_true(R->c_sep[0] > 0.0 && R->c_partial[0] > 0.0);
  long np = 0, ns = 0, cnt = 0;
  int nc = 1 + c.ncol;
  for (long q = R->steady0; q < R->nrow; q++) {
    double x = R->v[q * nc + 1]; /* the model's sensor n */
    cnt++;
    if (x <= 1e-9 * 8)
      ns++;
    else if (x < 8 - 1e-9 * 8)
      np++;
  }
  assert_true(fabs(R->c_partial[0] - (double)np / cnt) < 1e-12);
  assert_true(fabs(R->c_sep[0] - (double)ns / cnt) < 1e-12);
  assert_true(R->v[R->steady0 * nc] >= 0.3 - 1e-9);
  dt_compare_free(&c);

  /* spacing errors as a sample: exact is skipped for that spline */
  char *y2 =
      three_inertia(2.0e4, 0.1, ",\n        spacing_errors: {sample: [0.0, 2.0e-5, 5.0e-5]}", "approximate");
  write_model("sample.yaml", y2, path, sizeof path);
  free(y2);
  const int as2[2] = {DT_G_APPROX_A, DT_G_EXACT_A};
  run_compare(path, as2, 2, &c);
  s = &c.sp[0];
  assert_int_equal(s->var[1].assume, DT_G_EXACT_A);
  assert_true(s->var[1].skipped);
  assert_non_null(strstr(s->var[1].why, "sample"));
  assert_int_equal(s->var[s->ref].assume, DT_G_APPROX_A);
  dt_compare_free(&c);
}

/* Mode matching by MAC picks the shape, not the order. */
static void test_match_modes(void **state) {
  (void)state;
  const double fa[3] = {10, 20, 30}, sa[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  const double fb[2] = {31, 11}, sb[6] = {0, 0.1, 1, 1, 0.1, 0};
  int match[3];
  dt_compare_match_modes(3, fa, sa, 2, fb, sb, 3, match);
  assert_int_equal(match[0], 1);
  assert_int_equal(match[1], -1);
  assert_int_equal(match[2], 0);
  dt_compare_match_modes(3, fa, NULL, 2, fb, NULL, 3, match);
  assert_int_equal(match[0], 0);
  assert_int_equal(match[1], 1);
  assert_int_equal(match[2], -1);
}

/* The spectrum of a sine on a bin: its frequency and amplitude. */
static void test_spectrum(void **state) {
  (void)state;
  enum { N = 3000 };
  static double x[N];
  const double dt = 1e-3, f0 = 62.5, A = 1.7; /* f0 = 128 / (2048 dt): on a bin */
  for (int i = 0; i < N; i++) x[i] = 3.0 + A * sin(2 * M_PI * f0 * i * dt);
  double *f = NULL, *a = NULL;
  long nf = 0;
  dtError err;
  dt_error_clear(&err);
  assert_int_equal(dt_compare_spectrum(x, N, 1, dt, &f, &a, &nf, &err), 0);
  assert_int_equal(nf, 1025); /* the last 2048 samples */
  long best = 0;
  for (long k = 1; k < nf; k++)
    if (a[k] > a[best]) best = k;
  assert_true(fabs(f[best] - f0) < 1e-9);
  assert_true(fabs(a[best] - A) < 1e-3 * A);
  assert_true(a[0] < 1e-9); /* mean removed */
  free(f);
  free(a);
  assert_int_equal(dt_compare_spectrum(x, 5, 1, dt, &f, &a, &nf, &err), DT_ERR_INPUT);
}

/* Campbell: interference rpm = 60 f / order; mesh order = teeth * ratio. */
static void test_campbell(void **state) {
  (void)state;
  const double Ja = 0.02, Jb = 0.005, k = 2.0e4;
  char yaml[2048];
  snprintf(yaml, sizeof yaml,
           "inertias:\n  motor: {J: %g}\n  pinion: {J: %g}\n  gear: {J: 0.1}\n"
           "elements:\n"
           "  sh: {type: shaft, from: motor, to: pinion, k: %g}\n"
           "  m1: {type: gear_mesh, from: pinion, to: gear, r_from: 0.02, r_to: 0.06, k: 1.0e9,\n"
           "       teeth_from: 17}\n"
           "  drag: {type: damper, from: motor, to: ground, c: 0.5}\n"
           "loads:\n  - {on: motor, torque: 5.0}\n  - {on: gear, torque: -3.0}\n"
           "simulation: {t_end: 1.0, dt_out: 1.0e-3}\n",
           Ja, Jb, k);
  dtModel *m = compile_yaml(yaml);
  const double orders[2] = {1.0, 3.0};
  dtCampbellOptions o = {
      .orders = orders, .norders = 2, .rpm0 = 100, .rpm1 = 60000, .shaft = -1, .mesh_orders = 1};
  dtCampbell c;
  dtError err;
  dt_error_clear(&err);
  int rc = dt_campbell(m, &o, &c, &err);
  if (rc) {
    char buf[2048];
    fail_msg("campbell: %s", dt_error_format(&err, buf, sizeof buf));
  }
  assert_string_equal(c.shaft, "motor");
  assert_int_equal(c.norder, 4);
  /* w_pinion / w_motor = 1: order 17 and 34 */
  assert_true(fabs(c.ord[2].order - 17.0) < 1e-9);
  assert_true(fabs(c.ord[3].order - 34.0) < 1e-9);
  assert_string_equal(c.ord[2].label, "m1 mesh");
  assert_string_equal(c.ord[3].label, "m1 mesh x2");
  /* in pinion coordinates the gear is J/9 behind a spring r_from^2 k_mesh */
  double flo, fhi;
  chain3(Ja, Jb, 0.1 / 9.0, k, 0.02 * 0.02 * 1.0e9, &flo, &fhi);
  assert_int_equal(c.nmode, 2);
  assert_true(fabs(c.mode[0].freq_hz - flo) < 1e-6 * flo);
  assert_true(fabs(c.mode[1].freq_hz - fhi) < 1e-6 * fhi);
  assert_string_equal(c.mode[0].govern_name, "sh");
  assert_string_equal(c.mode[1].govern_name, "m1");
  int found = 0;
  for (int p = 0; p < c.npoint; p++) {
    const dtCampbellPoint *pt = &c.pt[p];
    double want = 60.0 * c.mode[pt->mode].freq_hz / c.ord[pt->order].order;
    assert_true(fabs(pt->rpm - want) < 1e-9 * want);
    assert_true(pt->rpm >= 100 && pt->rpm <= 60000);
    if (pt->mode == 0 && pt->order == 1) found++;
    if (pt->mode == 1 && pt->order == 2) found++;
  }
  assert_int_equal(found, 2); /* 60 flo / 3 and 60 fhi / 17 lie in the range */
  char dir[600], png[700];
  snprintf(dir, sizeof dir, "%s/campbell", tmpdir);
  assert_int_equal(dt_campbell_plot(&c, dir, &err), 0);
  snprintf(png, sizeof png, "%s/campbell.png", dir);
  FILE *pf = fopen(png, "rb");
  assert_non_null(pf);
  fseek(pf, 0, SEEK_END);
  assert_true(ftell(pf) > 1000);
  fclose(pf);
  dt_campbell_free(&c);
  /* referred to the gear (3x slower): the mesh order is 17 * 3 */
  o.shaft = dt_model_inertia(m, "gear");
  rc = dt_campbell(m, &o, &c, &err);
  assert_int_equal(rc, 0);
  assert_true(fabs(c.ord[2].order - 51.0) < 1e-9);
  dt_campbell_free(&c);
  /* bad range and no orders */
  o.rpm0 = 500;
  o.rpm1 = 400;
  assert_int_equal(dt_campbell(m, &o, &c, &err), DT_ERR_INPUT);
  dt_campbell_free(&c);
  o.rpm0 = 0;
  o.rpm1 = 400;
  o.norders = 0;
  o.mesh_orders = 0;
  assert_int_equal(dt_campbell(m, &o, &c, &err), DT_ERR_INPUT);
  assert_non_null(strstr(err.msg, "no excitation orders"));
  dt_campbell_free(&c);
  dt_model_free(m);
}

/* Campbell with a load law: the spline's stiffness rises with the load as
 * teeth take it, so its mode line bends; every crossing found must satisfy
 * f_mode(rpm) = q rpm / 60 at an operating point solved independently at
 * that speed's load. */
static void test_campbell_load_law(void **state) {
  (void)state;
  dtModel *m = compile_yaml(
      "inertias:\n  motor: {J: 0.02}\n  hub: {J: 0.005}\n  load: {J: 0.1}\n"
      "elements:\n"
      "  sh: {type: shaft, from: motor, to: hub, k: 2.0e4}\n"
      "  sp: {type: spline, from: hub, to: load, teeth: 5, k_tooth: 1.0e5, c: 0, backlash: 1.0e-3,\n"
      "       spacing_errors: {pattern: linear, alpha: 0.5}, G: exact}\n"
      "  drag: {type: damper, from: load, to: ground, c: 0.5}\n"
      "loads:\n  - {on: motor, torque: 400.0}\n"
      "simulation: {t_end: 1.0, dt_out: 1.0e-3}\n");
  const double orders[2] = {1.0, 2.0};
  dtCampbellOptions o = {.orders = orders,
                         .norders = 2,
                         .rpm0 = 100,
                         .rpm1 = 20000,
                         .shaft = -1,
                         .mesh_orders = 1,
                         .points = 41,
                         .load_exp = 2.0};
  dtCampbell c;
  dtError err;
  dt_error_clear(&err);
  int rc = dt_campbell(m, &o, &c, &err);
  if (rc) {
    char buf[2048];
    fail_msg("campbell: %s", dt_error_format(&err, buf, sizeof buf));
  }
  assert_non_null(c.fgrid);
  assert_true(c.rpm_ref == 20000);
  /* the spline mode (the higher one) rises with speed: more teeth loaded */
  double f_lo = c.fgrid[1 * c.points + 1], f_hi = c.fgrid[1 * c.points + c.points - 1];
  assert_true(f_hi > 1.5 * f_lo);
  assert_true(c.npoint >= 2);
  for (int p = 0; p < c.npoint; p++) {
    const dtCampbellPoint *pt = &c.pt[p];
    double q = c.ord[pt->order].order, scale = pow(pt->rpm / 20000.0, 2.0);
    dtOpOptions oo = {.load_scale = scale, .speed = NAN};
    dtOpPoint op;
    dtModes md;
    assert_int_equal(dt_operating_point(m, &oo, &op, &err), 0);
    assert_int_equal(dt_modes(m, &op, NULL, &md, &err), 0);
    int e = 0;
    double f = NAN;
    for (int k = 0; k < md.nmodes; k++)
      if (!md.rigid[k] && e++ == pt->mode) f = md.freq_hz[k];
    assert_true(fabs(f - q * pt->rpm / 60.0) < 1e-6 * f);
    dt_modes_free(&md);
    dt_op_free(&op);
  }
  dt_campbell_free(&c);
  o.load_exp = NAN;
  assert_int_equal(dt_campbell(m, &o, &c, &err), DT_ERR_INPUT);
  dt_campbell_free(&c);
  dt_model_free(m);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_soft_spline_verdict),
      cmocka_unit_test(test_stiff_spline_adequate),
      cmocka_unit_test(test_contact_shares_and_sample),
      cmocka_unit_test(test_match_modes),
      cmocka_unit_test(test_spectrum),
      cmocka_unit_test(test_campbell),
      cmocka_unit_test(test_campbell_load_law),
  };
  return cmocka_run_group_tests(tests, setup, teardown);
}
