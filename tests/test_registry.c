/* Conformance of every registered element type, by walking the registry
 * (elements/registry.c): a type is tested by being registered, with the
 * valid instance its table entry gives (dtElemType.example):
 * - the analytic Jacobian equals central finite differences of the
 *   right-hand side at random states away from kinks (a state counts when
 *   the differences with steps h and h/2 agree), entry by entry over the
 *   dense matrix, so a nonzero outside the pattern is caught;
 * - zero torque at the unloaded state (at rest, no load);
 * - parse -> write -> parse gives the same parameters and the same run;
 * - every parameter the type declares is found by its path and has the
 *   declared unit; a clone simulates as the original;
 * - a type that admits changes (diagnose) makes them in a tree that compiles. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#define DT_TEST_NAME "test_registry.yaml"
#include "tests/dt_test_util.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "elements/dt_element.h"
#include "models/dt_param.h"
#include "solver/dt_sim.h"

/* The example placed between inertias a and b (or a and ground; a third
 * node, a support or carrier, on c), a torque on a, and sensors of the
 * element's torque and relative motion. */
static char *model_of(const dtElemType *t) {
  static const char *fmt =
      "inertias:\n  a: {J: 0.01}\n  b: {J: 0.02}\n  c: {J: 0.015}\n"
      "elements:\n  e: %s\n  guide: {type: damper, from: b, to: ground, c: 0.05}\n"
      "  guide_c: {type: damper, from: c, to: ground, c: 0.03}\n"
      "loads:\n  - {on: a, torque: {mean: 0.5, harmonics: [{freq: 35, amp: 3.0, phase: 0.2}]}}\n"
      "sensors:\n  T: {quantity: torque, of: e}\n  rel: {quantity: relative_angle, of: e}\n"
      "  wa: {quantity: speed, of: a}\n"
      "simulation: {t_end: 0.05, dt_out: 1.0e-3, rtol: 1.0e-8, atol: 1.0e-10}\n";
  size_t n = strlen(fmt) + strlen(t->example) + 16;
  char *s = malloc(n);
  assert_non_null(s);
  snprintf(s, n, fmt, t->example);
  return s;
}

static dtModel *model_for(const dtElemType *t, dtDoc **docp) {
  char *y = model_of(t);
  dtDoc *doc = parse_yaml(y);
  free(y);
  dtModel *m = compile_doc(doc);
  if (docp)
    *docp = doc;
  else
    dt_doc_free(doc);
  return m;
}

static double urand(uint64_t *s) { return dt_test_urand(s); }

/* Analytic Jacobian against central differences at random states. */
static void check_jacobian(const dtElemType *t, const dtModel *m) {
  dtError err;
  dtData *d = dt_data_new(m, &err);
  assert_non_null(d);
  int n = m->nstate;
  double *y = malloc((size_t)n * sizeof *y), *y0 = malloc((size_t)n * sizeof *y0);
  double *f1 = malloc((size_t)n * sizeof *f1), *f2 = malloc((size_t)n * sizeof *f2);
  double *vals = malloc((size_t)(m->nnz + 1) * sizeof *vals), *J = malloc((size_t)n * (size_t)n * sizeof *J);
  assert_true(y && y0 && f1 && f2 && vals && J);
  assert_int_equal(dt_initial_state(m, d, y0, &err), 0);
  uint64_t seed = 12345;
  int accepted = 0;
  for (int trial = 0; trial < 400 && accepted < 12; trial++) {
    for (int i = 0; i < n; i++) y[i] = (i % 2 ? 20.0 : 0.004) * (2 * urand(&seed) - 1);
    double tt = 0.02 + 0.01 * urand(&seed);
    if (dt_jac_eval(m, d, tt, y, vals)) continue;
    memset(J, 0, (size_t)n * (size_t)n * sizeof *J);
    for (int r = 0; r < n; r++)
      for (int k = m->rowptr[r]; k < m->rowptr[r + 1]; k++) J[(size_t)r * n + m->colind[k]] = vals[k];
    int smooth = 1;
    double worst = 0;
    for (int c = 0; c < n && smooth; c++) {
      double col[2][64];
      for (int pass = 0; pass < 2 && n <= 64; pass++) {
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
        if (fabs(col[0][r] - col[1][r]) > 1e-4 * scale) smooth = 0; /* a kink between the steps */
        worst = fmax(worst, fabs(J[(size_t)r * n + c] - col[1][r]) / (fabs(col[1][r]) + 1e-3));
      }
    }
    if (!smooth) continue;
    accepted++;
    if (worst > 1e-4)
      fail_msg("%s: Jacobian differs from finite differences by %.3g (relative)", t->name, worst);
  }
  if (accepted < 12) fail_msg("%s: only %d smooth states found for the Jacobian check", t->name, accepted);
  free(y);
  free(y0);
  free(f1);
  free(f2);
  free(vals);
  free(J);
  dt_data_free(d);
}

/* At rest without load every element carries zero torque. */
static void check_unloaded(const dtElemType *t, const dtModel *m) {
  dtError err;
  dtData *d = dt_data_new(m, &err);
  assert_non_null(d);
  double *y = calloc((size_t)m->nstate + 1, sizeof *y), *T = calloc((size_t)m->nelem + 1, sizeof *T);
  assert_true(y && T);
  dtDrive dr = {.load_scale = 0.0, .x_inertia = -1};
  assert_int_equal(dt_data_set_drive(d, &dr, &err), 0);
  assert_int_equal(dt_elem_torques(m, d, 0.0, y, T), 0);
  for (int e = 0; e < m->nelem; e++)
    if (fabs(T[e]) > 1e-12) fail_msg("%s: torque %g at rest without load", t->name, T[e]);
  free(y);
  free(T);
  dt_data_free(d);
}

static dtResult run(const dtModel *m) {
  dtError err;
  dtData *d = dt_data_new(m, &err);
  assert_non_null(d);
  dtResult r = {0};
  if (dt_simulate(m, d, NULL, &r, &err)) fail_msg("simulation failed: %s", err.msg);
  dt_data_free(d);
  return r;
}

static void assert_same_run(const char *what, const dtResult *a, const dtResult *b) {
  assert_int_equal(a->nrow, b->nrow);
  assert_int_equal(a->ncol, b->ncol);
  if (memcmp(a->v, b->v, (size_t)a->nrow * (size_t)a->ncol * sizeof(double)) != 0)
    fail_msg("%s: the runs differ", what);
}

typedef struct {
  const dtModel *m, *other;
  const char *type;
} Cmp;

static int same_param(const dtParam *h, void *pv) {
  const Cmp *c = pv;
  dtParam h2;
  dtError err;
  if (dt_param_find(c->other, h->path, &h2, &err)) fail_msg("%s: '%s' lost: %s", c->type, h->path, err.msg);
  double a = dt_param_get(c->m, h), b = dt_param_get(c->other, &h2);
  if (!(a == b)) fail_msg("%s: '%s' is %.17g, written and read back %.17g", c->type, h->path, a, b);
  return 0;
}

/* parse -> write -> parse: the same parameters and the same run; clones too. */
static void check_round_trip(const dtElemType *t, const dtModel *m, const dtDoc *doc) {
  char *text = dt_doc_write_string(doc);
  assert_non_null(text);
  dtDoc *doc2 = parse_yaml(text);
  free(text);
  dtModel *m2 = compile_doc(doc2);
  Cmp c = {.m = m, .other = m2, .type = t->name};
  dt_param_each(m, same_param, &c);
  dtResult r1 = run(m), r2 = run(m2);
  assert_same_run(t->name, &r1, &r2);
  dtError err;
  dtModel *cl = dt_model_clone(m, &err);
  assert_non_null(cl);
  dtResult r3 = run(cl);
  assert_same_run(t->name, &r1, &r3);
  dt_result_free(&r1);
  dt_result_free(&r2);
  dt_result_free(&r3);
  dt_model_free(m2);
  dt_model_free(cl);
  dt_doc_free(doc2);
}

/* The declared parameters are reachable by path, with their units. */
static void check_params(const dtElemType *t, const dtModel *m) {
  const dtElem *e = &m->elem[dt_model_elem(m, "e")];
  for (int k = 0; k < t->nparams; k++) {
    const dtParamDesc *d = &t->params[k];
    char path[200], why[200] = "";
    if (d->kind == DT_PD_SIGNAL) continue; /* reached through the signal's own paths */
    if (d->kind == DT_PD_ARRAY) {
      if (!t->param_len || t->param_len(e, d) == 0) continue;
      snprintf(path, sizeof path, "e.%s.0", d->key);
    } else {
      if (t->param_ptr && !t->param_ptr((dtElem *)e, d, 0, why, sizeof why)) continue;
      snprintf(path, sizeof path, "e.%s", d->key);
    }
    dtParam h;
    dtError err;
    if (dt_param_find(m, path, &h, &err))
      fail_msg("%s: declared parameter '%s' not found: %s", t->name, path, err.msg);
    assert_string_equal(dt_param_unit(m, &h), d->unit);
    assert_true(isfinite(dt_param_get(m, &h)));
  }
}

/* Changes a diagnosis may make leave a tree that compiles. */
static void check_changes(const dtElemType *t, const dtModel *m, const dtDoc *doc) {
  const dtElem *e = &m->elem[dt_model_elem(m, "e")];
  int admits = t->changes ? t->changes(e) : 0;
  dtChangeHints hi = {.rel_rms = 1e-4, .torque_rms = 2.0, .order = 17};
  for (int kind = DT_CHANGE_CLEARANCE; kind <= DT_CHANGE_COMPLIANCE; kind++) {
    if (!(admits & (1 << kind))) continue;
    dtDoc *c = dt_doc_clone(doc);
    dtNode *node = dt_node_get(dt_node_get(c->root, "elements"), "e");
    dtChange ch;
    assert_int_equal(t->change(e, node, kind, &hi, &ch), 0);
    assert_true(ch.np >= 1);
    dtModel *cm = compile_doc(c);
    for (int k = 0; k < ch.np; k++) {
      char path[200];
      snprintf(path, sizeof path, "e.%s", ch.par[k].key);
      dtParam h;
      dtError err;
      if (dt_param_find(cm, path, &h, &err)) fail_msg("%s change %d: '%s': %s", t->name, kind, path, err.msg);
      assert_true(dt_param_get(cm, &h) == ch.par[k].start);
    }
    dt_model_free(cm);
    dt_doc_free(c);
  }
}

static void test_every_type(void **state) {
  (void)state;
  int n = dt_elem_type_count();
  assert_true(n >= 15);
  for (int i = 0; i < n; i++) {
    const dtElemType *t = dt_elem_type_at(i);
    if (!t->example) fail_msg("element type '%s' has no example instance in its table entry", t->name);
    print_message("%s\n", t->name);
    dtDoc *doc;
    dtModel *m = model_for(t, &doc);
    check_jacobian(t, m);
    check_unloaded(t, m);
    check_round_trip(t, m, doc);
    check_params(t, m);
    check_changes(t, m, doc);
    dt_model_free(m);
    dt_doc_free(doc);
  }
}

int main(void) {
  const struct CMUnitTest tests[] = {cmocka_unit_test(test_every_type)};
  return cmocka_run_group_tests(tests, NULL, NULL);
}
