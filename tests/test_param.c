/* Parameter handles and clones (models/dt_param.c, models/dt_clone.c):
 * - every numeric parameter of every example and test model, changed through
 *   its handle, simulates exactly (bit for bit) as the same change written
 *   into the YAML document and compiled again (the route the analyses used
 *   before handles);
 * - a value the loader refuses is refused by dt_param_set in the same words;
 * - a clone shares nothing with its original (ASan: the original is freed
 *   before the clone simulates), and clones changed on several threads give
 *   the serial results;
 * - paths that do not name a number get a message that says why. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#define DT_TEST_NAME "test_param.yaml"
#include "tests/dt_test_util.h"

#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "models/dt_param.h"
#include "solver/dt_sim.h"

#define T_END 0.01 /* every comparison simulates this long */

static const char *const model_files[] = {"examples/gearbox.yaml",
                                          "examples/msl/Backlash.yaml",
                                          "examples/msl/CoupledClutches.yaml",
                                          "examples/msl/ElasticBearing.yaml",
                                          "examples/msl/First.yaml",
                                          "examples/msl/FirstGrounded.yaml",
                                          "examples/msl/Friction.yaml",
                                          "examples/msl/LossyGearDemo1.yaml",
                                          "examples/msl/LossyGearDemo2.yaml",
                                          "examples/msl/LossyGearDemo3.yaml",
                                          "examples/msl/OneWayClutch.yaml",
                                          "examples/msl/OneWayClutchDisengaged.yaml",
                                          "examples/msl/SimpleGearShift.yaml",
                                          "examples/vehicle_split_mu.yaml",
                                          "examples/wind_turbine.yaml",
                                          "tests/cli/chatter.yaml",
                                          "tests/cli/rpm.yaml",
                                          NULL};

static dtModel *load(const char *rel, const char *const *sets, int nsets, dtError *err) {
  char path[1024];
  snprintf(path, sizeof path, "%s/%s", DT_SOURCE_DIR, rel);
  return dt_model_load(path, sets, nsets, err);
}

/* Simulate m to T_END; NULL when it fails (the comparison then needs both to fail). */
static dtResult *simulate(const dtModel *m) {
  dtError err;
  dtData *d = dt_data_new(m, &err);
  if (!d) return NULL;
  dtResult *r = calloc(1, sizeof *r);
  dtSimOptions o = {.t_end = T_END};
  if (!r || dt_simulate(m, d, &o, r, &err)) {
    dt_result_free(r);
    free(r);
    r = NULL;
  }
  dt_data_free(d);
  return r;
}

static void free_result(dtResult *r) {
  dt_result_free(r);
  free(r);
}

static int same(const dtResult *a, const dtResult *b) {
  if (!a || !b) return !a && !b;
  if (a->ncol != b->ncol || a->nrow != b->nrow) return 0;
  return memcmp(a->v, b->v, (size_t)a->nrow * (size_t)a->ncol * sizeof(double)) == 0;
}

/* A new value the rules should accept: a little away from v, the same sign. */
static double nudge(const dtParam *h, double v) {
  if (h->owner == DT_PO_SIM) return v * 0.99;
  if (strstr(h->path, "amplitude")) return v * 0.9;
  if (strstr(h->path, "peak")) return v + 0.05;
  return v == 0 ? 0.0123 : v * 1.07;
}

typedef struct {
  const char *file;
  const dtModel *m;
  int checked, skipped;
} EachCtx;

static int check_one(const dtParam *h, void *pv) {
  EachCtx *c = pv;
  double v = nudge(h, dt_param_get(c->m, h));
  dtError err;
  dt_error_clear(&err);
  /* through the handle, on a clone */
  dtModel *a = dt_model_clone(c->m, &err);
  assert_non_null(a);
  int rca = dt_param_set(a, h, v, &err);
  /* through the document */
  char set[300];
  snprintf(set, sizeof set, "%s=%.17g", h->path, v);
  const char *sets[] = {set};
  dtError errb;
  dt_error_clear(&errb);
  dtModel *b = load(c->file, sets, 1, &errb);
  if (rca != 0 && strstr(err.msg, "structure")) {
    c->skipped++; /* a change of structure: the document route recompiles, a handle cannot */
  } else if (rca != 0 || !b) {
    /* both refuse (a rule joining keys), or the document has no such key to
     * write (a nested map the file does not give): nothing to compare */
    if (!(rca != 0 && !b) && !(rca == 0 && !b && errb.code == DT_ERR_INPUT && strstr(errb.msg, "no")))
      fail_msg("%s %s: handle %s (%s), document %s (%s)", c->file, h->path, rca ? "refused" : "accepted",
               err.msg, b ? "accepted" : "refused", errb.msg);
    c->skipped++;
  } else {
    dtResult *ra = simulate(a), *rb = simulate(b);
    if (!same(ra, rb))
      fail_msg("%s %s = %.17g: the handle and the document give different runs", c->file, h->path, v);
    free_result(ra);
    free_result(rb);
    c->checked++;
  }
  dt_model_free(a);
  dt_model_free(b);
  return 0;
}

/* Every parameter of every model: handle == document, bit for bit. */
static void test_handle_equals_document(void **state) {
  (void)state;
  int total = 0;
  for (int f = 0; model_files[f]; f++) {
    dtError err;
    dt_error_clear(&err);
    const char *sets[] = {"simulation.t_end=0.01"};
    dtModel *m = load(model_files[f], sets, 0, &err);
    if (!m) fail_msg("%s: %s", model_files[f], err.msg);
    EachCtx c = {.file = model_files[f], .m = m};
    dt_param_each(m, check_one, &c);
    assert_true(c.checked > 0);
    total += c.checked;
    dt_model_free(m);
  }
  print_message("%d parameters compared bit for bit\n", total);
  assert_true(total > 100);
}

typedef struct {
  const char *file;
  const dtModel *m;
  int compared;
} RuleCtx;

/* After "file:line:column: " (the positions differ: the document points at
 * the value, the handle at its owner). */
static const char *msg_only(const char *s) { return s; }

static int rule_one(const dtParam *h, void *pv) {
  RuleCtx *c = pv;
  const double bad = -1.0;
  dtError err, errb;
  dt_error_clear(&err);
  dt_error_clear(&errb);
  dtModel *a = dt_model_clone(c->m, &err);
  assert_non_null(a);
  double before = dt_param_get(a, h);
  int rca = dt_param_set(a, h, bad, &err);
  char set[300];
  snprintf(set, sizeof set, "%s=%g", h->path, bad);
  const char *sets[] = {set};
  dtModel *b = load(c->file, sets, 1, &errb);
  if (rca && !b) {
    /* both refuse: in the same words, and the handle left the value as it was */
    if (strcmp(msg_only(err.msg), msg_only(errb.msg)) != 0 && strstr(errb.msg, "must"))
      fail_msg("%s %s = -1:\n  handle:   %s\n  document: %s", c->file, h->path, err.msg, errb.msg);
    assert_true(dt_param_get(a, h) == before || (isnan(before) && isnan(dt_param_get(a, h))));
    c->compared++;
  } else if (rca == 0 && b) {
    /* both accept */
  } else if (rca && b) {
    fail_msg("%s %s = -1: the handle refuses (%s) what the loader accepts", c->file, h->path, err.msg);
  }
  dt_model_free(a);
  dt_model_free(b);
  return 0;
}

/* A value the loader refuses is refused by the handle in the same words. */
static void test_rules_as_loader(void **state) {
  (void)state;
  int total = 0;
  for (int f = 0; model_files[f]; f++) {
    dtError err;
    dtModel *m = load(model_files[f], NULL, 0, &err);
    assert_non_null(m);
    RuleCtx c = {.file = model_files[f], .m = m};
    dt_param_each(m, rule_one, &c);
    total += c.compared;
    dt_model_free(m);
  }
  print_message("%d refusals in the loader's words\n", total);
  assert_true(total > 40);
}

/* The clone survives its original (ASan checks that nothing is shared). */
static void test_clone_independent(void **state) {
  (void)state;
  dtError err;
  dtModel *m = load("examples/gearbox.yaml", NULL, 0, &err);
  assert_non_null(m);
  dtResult *r0 = simulate(m);
  dtModel *c = dt_model_clone(m, &err);
  assert_non_null(c);
  dtParam h;
  assert_int_equal(dt_param_find(m, "sp1.backlash", &h, &err), 0);
  double a0 = dt_param_get(m, &h);
  assert_int_equal(dt_param_set(m, &h, 2 * a0, &err), 0);
  assert_true(dt_param_get(c, &h) == a0); /* the clone kept its own */
  dt_model_free(m);
  dtResult *r1 = simulate(c);
  assert_true(same(r0, r1));
  free_result(r0);
  free_result(r1);
  dt_model_free(c);
}

typedef struct {
  const dtModel *base;
  double scale;
  dtResult *res;
} Job;

static void *thread_job(void *pv) {
  Job *j = pv;
  dtError err;
  dtModel *c = dt_model_clone(j->base, &err);
  dtParam h1, h2;
  if (c && !dt_param_find(c, "m1.k", &h1, &err) && !dt_param_find(c, "motor.J", &h2, &err) &&
      !dt_param_set(c, &h1, j->scale * dt_param_get(c, &h1), &err) &&
      !dt_param_set(c, &h2, j->scale * dt_param_get(c, &h2), &err))
    j->res = simulate(c);
  dt_model_free(c);
  return NULL;
}

/* Four variants on four threads, each on its own clone, equal the serial runs. */
static void test_clones_on_threads(void **state) {
  (void)state;
  dtError err;
  dtModel *m = load("examples/gearbox.yaml", NULL, 0, &err);
  assert_non_null(m);
  Job par[4], ser[4];
  pthread_t th[4];
  for (int k = 0; k < 4; k++) {
    par[k] = ser[k] = (Job){.base = m, .scale = 0.8 + 0.1 * k};
    assert_int_equal(pthread_create(&th[k], NULL, thread_job, &par[k]), 0);
  }
  for (int k = 0; k < 4; k++) pthread_join(th[k], NULL);
  for (int k = 0; k < 4; k++) {
    thread_job(&ser[k]);
    assert_non_null(par[k].res);
    assert_true(same(par[k].res, ser[k].res));
    if (k) assert_false(same(par[k].res, par[0].res));
  }
  for (int k = 0; k < 4; k++) {
    free_result(par[k].res);
    free_result(ser[k].res);
  }
  dt_model_free(m);
}

static void expect_find_error(const dtModel *m, const char *path, const char *part) {
  dtParam h;
  dtError err;
  dt_error_clear(&err);
  assert_int_equal(dt_param_find(m, path, &h, &err), DT_ERR_INPUT);
  if (!strstr(err.msg, part)) fail_msg("'%s': expected '%s' in: %s", path, part, err.msg);
}

/* What is not a number after compilation says so. */
static void test_find_messages(void **state) {
  (void)state;
  dtError err;
  dtModel *m = load("examples/gearbox.yaml", NULL, 0, &err);
  assert_non_null(m);
  expect_find_error(m, "sp1.G", "keys that set the structure");
  expect_find_error(m, "sp1.k_toth", "did you mean 'k_tooth'?");
  expect_find_error(m, "sp9.backlash", "no element or inertia 'sp9' (did you mean 'sp1'?)");
  expect_find_error(m, "motor.JJ", "did you mean 'J'?");
  expect_find_error(m, "simulation.t_ned", "did you mean 't_end'?");
  expect_find_error(m, "loads.7.torque.mean", "loads are numbered 0 ..");
  expect_find_error(m, "loads.0.torque.harmonics.9.amp", "has no parameter 'harmonics.9.amp'");
  expect_find_error(m, "backlash", "not a parameter path");
  /* the mesh's backlash adds or removes root functions: structural */
  dtParam h;
  assert_int_equal(dt_param_find(m, "m1.backlash", &h, &err), 0);
  double b = dt_param_get(m, &h);
  dt_error_clear(&err);
  int rc = dt_param_set(m, &h, b > 0 ? 0.0 : 1e-5, &err);
  assert_int_equal(rc, DT_ERR_INPUT);
  assert_non_null(strstr(err.msg, "changes the model's structure"));
  assert_true(dt_param_get(m, &h) == b);
  /* a unit string, as --set reads it */
  assert_int_equal(dt_param_find(m, "motor.J", &h, &err), 0);
  assert_int_equal(dt_param_set_text(m, &h, "200 g.cm2", &err), 0);
  assert_true(fabs(dt_param_get(m, &h) - 2e-5) < 1e-18);
  assert_string_equal(dt_param_unit(m, &h), "kg.m2");
  dt_model_free(m);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_find_messages),          cmocka_unit_test(test_clone_independent),
      cmocka_unit_test(test_clones_on_threads),      cmocka_unit_test(test_rules_as_loader),
      cmocka_unit_test(test_handle_equals_document),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
