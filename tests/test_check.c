/* dtsim tests: design checks.  A signal limit against the closed-form
 * spin-up w(t) = T/c (1 - exp(-c t / J)) (max, min, p2p, rms over a window,
 * a load case that doubles T), simulations shared between the checks of a
 * load case, a solver failure as an error while the other case still runs,
 * fatigue of a steady sine against Miner's rule by hand,
 * and every bad-input class with its file:line:column and message. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <cmocka.h>

#include "analysis/dt_check.h"

static const char *model_yaml =
    "model: spin_up\n"
    "inertias:\n"
    "  motor: {J: 0.01}\n"
    "elements:\n"
    "  drag: {type: damper, from: motor, to: ground, c: 0.06}\n"
    "loads:\n"
    "  - {on: motor, torque: 1.2}\n"
    "sensors:\n"
    "  w: {quantity: speed, of: motor}\n"
    "simulation: {t_end: 1.0, dt_out: 0.01, rtol: 1.0e-10, atol: 1.0e-12}\n";

static char dir[256];

static const char *write_file(const char *name, const char *text) {
  static char path[2][512];
  static int k;
  char *p = path[k++ % 2];
  snprintf(p, 512, "%s/%s", dir, name);
  FILE *f = fopen(p, "w");
  assert_non_null(f);
  fputs(text, f);
  fclose(f);
  return p;
}

static double w_exact(double t, double T) { return T / 0.06 * (1 - exp(-0.06 * t / 0.01)); }

static const dtCkResult *result(const dtChecks *c, const char *check, const char *lcase) {
  for (int i = 0; i < c->nres; i++)
    if (!strcmp(c->ck[c->res[i].check].name, check) && !strcmp(c->lc[c->res[i].lcase].name, lcase))
      return &c->res[i];
  fail_msg("no result %s [%s]", check, lcase);
  return NULL;
}

static void test_signal_limits(void **state) {
  (void)state;
  const char *m = write_file("m.yaml", model_yaml);
  const char *ck = write_file(
      "c.yaml",
      "load_cases:\n"
      "  heavy: {loads.0.torque: 2.4}\n"
      "checks:\n"
      "  w_max: {signal: w, stat: max, window: [0.2, 1.0], below: 19, load_case: [nominal, heavy]}\n"
      "  w_min: {signal: w, stat: min, window: [0.2, 1.0], above: 5}\n"
      "  w_p2p: {signal: w, stat: p2p, window: [0.2, 1.0], below: \"100 rpm\"}\n"
      "  w_rms: {signal: w, stat: rms, window: [0.2, 1.0], below: 30}\n");
  dtChecks c;
  dtError err;
  dt_error_clear(&err);
  assert_int_equal(dt_checks_load(m, ck, NULL, 0, &c, &err), 0);
  /* four checks read two simulations: nominal and heavy */
  assert_int_equal(c.nunit, 2);
  assert_int_equal(c.nres, 5);
  assert_int_equal(dt_checks_run(&c, 2, &err), 0);
  const dtCkResult *r = result(&c, "w_max", "nominal");
  assert_float_equal(r->value, w_exact(1.0, 1.2), 1e-6);
  assert_int_equal(r->status, DT_CK_FAIL);
  assert_float_equal(r->margin, (19 - w_exact(1.0, 1.2)) / 19, 1e-6);
  assert_non_null(strstr(r->msg, "w max = 19.95"));
  assert_non_null(strstr(r->msg, "limit <= 19"));
  r = result(&c, "w_max", "heavy");
  assert_float_equal(r->value, w_exact(1.0, 2.4), 2e-6);
  r = result(&c, "w_min", "nominal");
  assert_float_equal(r->value, w_exact(0.2, 1.2), 1e-6);
  assert_int_equal(r->status, DT_CK_PASS);
  assert_float_equal(r->margin, (w_exact(0.2, 1.2) - 5) / 5, 1e-6);
  /* 100 rpm = 10.472 rad/s */
  r = result(&c, "w_p2p", "nominal");
  assert_float_equal(r->limit, 100 * 2 * M_PI / 60, 1e-9);
  assert_float_equal(r->value, w_exact(1.0, 1.2) - w_exact(0.2, 1.2), 1e-6);
  assert_int_equal(r->status, DT_CK_PASS);
  /* rms over the output samples t = 0.20, 0.21, ..., 1.00 */
  double s2 = 0;
  for (int i = 20; i <= 100; i++) s2 += pow(w_exact(i * 0.01, 1.2), 2);
  r = result(&c, "w_rms", "nominal");
  assert_float_equal(r->value, sqrt(s2 / 81), 1e-6);
  int p, f, e;
  dt_checks_count(&c, &p, &f, &e);
  assert_int_equal(p, 3);
  assert_int_equal(f, 2);
  assert_int_equal(e, 0);
  /* the writers */
  char js[600], xml[600];
  snprintf(js, sizeof js, "%s/out.json", dir);
  snprintf(xml, sizeof xml, "%s/out.xml", dir);
  assert_int_equal(dt_checks_write_json(&c, js, &err), 0);
  assert_int_equal(dt_checks_write_junit(&c, xml, &err), 0);
  assert_int_equal(dt_checks_write_junit(&c, "/nonexistent/dir/x.xml", &err), DT_ERR_IO);
  dt_checks_free(&c);
}

/* the checks section inside the model file, sets on every case */
static void test_in_model(void **state) {
  (void)state;
  char text[2000];
  snprintf(text, sizeof text, "%schecks:\n  top: {signal: w, stat: max, below: 30}\n", model_yaml);
  const char *m = write_file("m2.yaml", text);
  const char *sets[] = {"loads.0.torque=0.6"};
  dtChecks c;
  dtError err;
  assert_int_equal(dt_checks_load(m, NULL, sets, 1, &c, &err), 0);
  assert_int_equal(dt_checks_run(&c, 1, &err), 0);
  assert_float_equal(c.res[0].value, w_exact(1.0, 0.6), 1e-6);
  assert_int_equal(c.res[0].status, DT_CK_PASS);
  dt_checks_free(&c);
}

/* a solver failure: that case's check is an error, the other case runs */
static void test_solver_failure(void **state) {
  (void)state;
  char path[600];
  snprintf(path, sizeof path, "%s/tests/cli/solver_fail.yaml", DT_SOURCE_DIR);
  const char *ck = write_file("c3.yaml",
                              "load_cases:\n"
                              "  calm: {loads.0.torque.step.height: 1.0}\n"
                              "checks:\n"
                              "  tq: {signal: tq, stat: abs_max, below: 1000, load_case: [nominal, calm]}\n");
  dtChecks c;
  dtError err;
  assert_int_equal(dt_checks_load(path, ck, NULL, 0, &c, &err), 0);
  assert_int_equal(dt_checks_run(&c, 2, &err), 0);
  const dtCkResult *r = result(&c, "tq", "nominal");
  assert_int_equal(r->status, DT_CK_ERROR);
  assert_non_null(strstr(r->msg, "simulation of load case 'nominal'"));
  r = result(&c, "tq", "calm");
  assert_int_equal(r->status, DT_CK_PASS);
  dt_checks_free(&c);
}

/* Fatigue of a steady sine: an inertia on a torsion spring to ground (k, c)
 * driven by A sin(w t) carries T = k th + c th' of amplitude
 * a = A |k + i c w| / |k - J w^2 + i c w|; ten periods in the window are ten
 * periods: 19 half-period ranges of 2a (9.5 cycles) and two shorter half
 * cycles at the window's edges, so Miner's damage lies in [9.5, 10.5]
 * (a / S_ref)^m / N_ref, and `hours` scales it by
 * H 3600 s / (window length) exactly. */
static void test_fatigue_sine(void **state) {
  (void)state;
  const char *m = write_file("sine.yaml",
                             "inertias:\n  m: {J: 0.01}\n"
                             "elements:\n  sp: {type: shaft, from: m, to: ground, k: 1000.0, c: 0.5}\n"
                             "loads:\n  - {on: m, torque: {sine: {amp: 10.0, freq: 5.0}}}\n"
                             "sensors:\n  T: {quantity: torque, of: sp}\n"
                             "simulation: {t_end: 3.0, dt_out: 0.0005, rtol: 1.0e-9, atol: 1.0e-11}\n");
  char mp[600];
  snprintf(mp, sizeof mp, "%s", m);
  const char *ck = write_file(
      "cf.yaml",
      "checks:\n"
      "  life: {signal: T, window: [1.0, 3.0], rainflow: {m: 3, N_ref: 1.0e6, S_ref: 5.0}, max_damage: 1}\n"
      "  duty: {signal: T, window: [1.0, 3.0], rainflow: {m: 3, N_ref: 1.0e6, S_ref: 5.0, hours: 2},"
      " max_damage: 1.0e-2}\n");
  dtChecks c;
  dtError err;
  assert_int_equal(dt_checks_load(mp, ck, NULL, 0, &c, &err), 0);
  assert_int_equal(c.nunit, 1);
  assert_int_equal(dt_checks_run(&c, 1, &err), 0);
  double w = 2 * M_PI * 5, k = 1000, cc = 0.5, J = 0.01;
  double a = 10 * hypot(k, cc * w) / hypot(k - J * w * w, cc * w);
  double d1 = pow(a / 5.0, 3) / 1e6; /* one cycle */
  const dtCkResult *life = result(&c, "life", "nominal"), *duty = result(&c, "duty", "nominal");
  /* 19 full half-period ranges (9.5 cycles) and two partial ones at the edges */
  assert_true(life->value >= 9.5 * d1 * (1 - 1e-3) && life->value <= 10.5 * d1 * (1 + 1e-3));
  assert_int_equal(life->status, DT_CK_PASS);
  assert_float_equal(duty->value / life->value, 2 * 3600 / 2.0, 1e-9);
  assert_int_equal(duty->status, duty->value <= 1e-2 ? DT_CK_PASS : DT_CK_FAIL);
  dt_checks_free(&c);
}

/* Modal margin and damping, as campbell judges it: two inertias on a shaft,
 * one mode f = sqrt(k (1/J1 + 1/J2)) / 2 pi = 194.9 Hz with zeta =
 * c / (2 sqrt(k J1 J2 / (J1 + J2))); order 2 meets it at 60 f / 2 = 5847 rpm
 * inside 600-6000 rpm.  Lightly damped (c = 0.01, zeta 6e-4): margin 0, fail.
 * c = 6 (zeta 0.367 >= the default max_zeta 0.3): the mode is left out, as
 * campbell leaves out its interference point: passes with "no elastic mode
 * with a damping ratio below"; with max_zeta: 0.5 it is judged again. */
static void test_modal_damping(void **state) {
  (void)state;
  const double f = sqrt(1.0e4 * (1 / 0.01 + 1 / 0.02)) / (2 * M_PI);
  const char *cs[] = {"0.01", "6", "6"};
  const char *mz[] = {"", "", ", max_zeta: 0.5"};
  for (int t = 0; t < 3; t++) {
    char text[1200];
    snprintf(text, sizeof text,
             "inertias:\n  a: {J: 0.01}\n  b: {J: 0.02}\n"
             "elements:\n  sh: {type: shaft, from: a, to: b, k: 1.0e4, c: %s}\n"
             "sensors:\n  wa: {quantity: speed, of: a}\n"
             "simulation: {t_end: 0.01, dt_out: 0.001}\n"
             "checks:\n  clear: {mode_margin: {orders: [2], rpm: [600, 6000], min_margin: 0.1%s}}\n"
             "  low: {mode_margin: {orders: [1], rpm: [600, 6000], min_margin: 0.1%s}}\n",
             cs[t], mz[t], mz[t]);
    const char *m = write_file("zeta.yaml", text);
    dtChecks c;
    dtError err;
    dt_error_clear(&err);
    assert_int_equal(dt_checks_load(m, NULL, NULL, 0, &c, &err), 0);
    assert_int_equal(dt_checks_run(&c, 1, &err), 0);
    const dtCkResult *r = result(&c, "clear", "nominal"), *l = result(&c, "low", "nominal");
    if (t == 1) {
      assert_int_equal(r->status, DT_CK_PASS);
      assert_non_null(
          strstr(r->msg, "no elastic mode with a damping ratio below max_zeta = 0.3 (1 left out)"));
      assert_int_equal(l->status, DT_CK_PASS);
    } else {
      assert_int_equal(r->status, DT_CK_FAIL);
      assert_float_equal(r->value, 0, 0);
      char at[64];
      snprintf(at, sizeof at, "order 2 at %.0f rpm", 60 * f / 2);
      assert_non_null(strstr(r->msg, at));
      /* order 1 reaches 100 Hz at 6000 rpm: (f - 100) / 100 */
      assert_int_equal(l->status, DT_CK_PASS);
      assert_float_equal(l->value, (f - 100) / 100, 1e-3);
    }
    dt_checks_free(&c);
  }
}

typedef struct {
  const char *checks;
  int line, column;
  const char *msg;
} BadCase;

static void test_bad_input(void **state) {
  (void)state;
  static const BadCase bad[] = {
      {"checks:\n  c1:\n    signal: ww\n    below: 3\n", 3, 13,
       "check 'c1': unknown signal 'ww' (did you mean 'w'?)"},
      {"checks:\n  c1:\n    spline: sp9\n    min_teeth_in_contact: 2\n", 3, 13, "unknown element 'sp9'"},
      {"checks:\n  c1:\n    mesh: drag\n    max_separation_fraction: 0.1\n", 3, 11,
       "'drag' is a damper, not a gear mesh"},
      {"load_cases:\n  heavy: {loads.0.torque: 2}\nchecks:\n  c1:\n    signal: w\n    below: 3\n    load_case: hevy\n",
       7, 16, "unknown load case 'hevy' (did you mean 'heavy'?)"},
      {"checks:\n  c1:\n    signal: w\n    window: [0, 2]\n    below: 3\n", 2, 3, "ends after t_end = 1 s"},
      {"checks:\n  c1:\n    signal: w\n    stat: max\n", 3, 5, "missing the limit"},
      {"checks:\n  c1:\n    signal: w\n    belwo: 3\n", 4, 5, "unknown key 'belwo'"},
      {"checks:\n  c1:\n    signal: w\n    stat: peak\n    below: 3\n", 4, 11, "unknown stat 'peak'"},
      {"checks:\n  c1:\n    signal: w\n    below: 3\n    above: 1\n", 5, 12, "not both"},
      {"checks:\n  c1:\n    signal: w\n    rainflow: {m: 6, N_ref: 1e6}\n    max_damage: 1e-3\n", 4, 15,
       "missing required key 'S_ref'"},
      {"checks:\n  c1:\n    mode_margin: {orders: [1], rpm: [900, 100], min_margin: 0.1}\n", 3, 37,
       "'rpm' needs 0 <= rpm0 < rpm1"},
      {"checks:\n  c1:\n    what: 1\n", 3, 5, "say what it checks"},
      {"checks:\n  c1:\n    mode_margin: {orders: [1], rpm: [100, 900], min_margin: 0.1, max_zeta: 0}\n", 3,
       76, "'max_zeta' must be a damping ratio > 0"},
      {"load_cases:\n  heavy: {loads.0.torqe: 2}\nchecks:\n  c1: {signal: w, below: 3, load_case: heavy}\n",
       2, 3, "load case 'heavy': "},
      {"checkz:\n  c1: {signal: w, below: 3}\n", 1, 1, "unknown key 'checkz'"},
  };
  char m[600];
  snprintf(m, sizeof m, "%s", write_file("m.yaml", model_yaml));
  for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
    const char *ck = write_file("bad.yaml", bad[i].checks);
    dtChecks c;
    dtError err;
    dt_error_clear(&err);
    int rc = dt_checks_load(m, ck, NULL, 0, &c, &err);
    if (rc != DT_ERR_INPUT || err.line != bad[i].line || err.column != bad[i].column ||
        !strstr(err.msg, bad[i].msg))
      fail_msg("case %zu: rc %d at %d:%d '%s', expected %d:%d '%s'", i, rc, err.line, err.column, err.msg,
               bad[i].line, bad[i].column, bad[i].msg);
    assert_non_null(strstr(err.file, "bad.yaml"));
    dt_checks_free(&c);
  }
}

static int setup(void **state) {
  (void)state;
  snprintf(dir, sizeof dir, "%s/dtsim_test_check.XXXXXX", getenv("TMPDIR") ? getenv("TMPDIR") : "/tmp");
  return mkdtemp(dir) ? 0 : -1;
}

static int teardown(void **state) {
  (void)state;
  char cmd[400];
  snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
  return system(cmd) == 0 ? 0 : -1;
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_signal_limits),  cmocka_unit_test(test_in_model),
      cmocka_unit_test(test_solver_failure), cmocka_unit_test(test_fatigue_sine),
      cmocka_unit_test(test_bad_input),      cmocka_unit_test(test_modal_damping),
  };
  return cmocka_run_group_tests(tests, setup, teardown);
}
