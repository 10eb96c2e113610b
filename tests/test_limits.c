/* Tests for the bounds on hostile model files and for linear-time loading
 * (core/dt_yaml.c, core/dt_node.c, core/dt_hash.c, models/dt_model.c):
 * alias copies bounded in bytes relative to the file, big models and dense
 * alias-free files never refused by that bound, hashed map keys and names,
 * `x-...` keys as user metadata. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define DT_TEST_NAME "limits.yaml"
#include "dt_test_util.h"
#include "models/dt_model_api.h"

/* A growing string. */
typedef struct {
  char *s;
  size_t n, cap;
} Buf;

__attribute__((format(printf, 2, 3))) static void put(Buf *b, const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  int k = vsnprintf(NULL, 0, fmt, ap);
  va_end(ap);
  assert_true(k >= 0);
  if (b->n + (size_t)k + 1 > b->cap) {
    b->cap = 2 * (b->n + (size_t)k + 1);
    b->s = realloc(b->s, b->cap);
    assert_non_null(b->s);
  }
  va_start(ap, fmt);
  vsnprintf(b->s + b->n, b->cap - b->n, fmt, ap);
  va_end(ap);
  b->n += (size_t)k;
}

static const char *write_file(const char *name, const char *text) {
  FILE *f = fopen(name, "w");
  assert_non_null(f);
  assert_int_equal(fputs(text, f) >= 0, 1);
  assert_int_equal(fclose(f), 0);
  return name;
}

/* Issue 14 item 1: a 200 KB scalar aliased 100 x 100 (a 206 KB file that
 * expands to 2 GB) is refused with a clear message after copying a few MB. */
static void test_alias_bomb_bytes(void **state) {
  (void)state;
  Buf b = {0};
  put(&b, "a: &a '");
  for (int i = 0; i < 200000; i++) put(&b, "x");
  put(&b, "'\nb: &b [");
  for (int i = 0; i < 100; i++) put(&b, "%s*a", i ? ", " : "");
  put(&b, "]\nc: [");
  for (int i = 0; i < 100; i++) put(&b, "%s*b", i ? ", " : "");
  put(&b, "]\n");
  assert_true(b.n > 200000 && b.n < 210000);
  dtError err;
  dt_error_clear(&err);
  dtDoc *d = dt_doc_load(write_file("test_limits_bomb.yaml", b.s), &err);
  assert_null(d);
  assert_int_equal(err.code, DT_ERR_INPUT);
  assert_string_equal(err.file, "test_limits_bomb.yaml");
  char want[300];
  snprintf(want, sizeof want,
           "aliases expand the document beyond 16 times the file's size (%zu bytes from a %zu-byte file): "
           "refused as an alias bomb; write repeated parts out or use fewer aliases",
           16 * b.n + (1u << 20), b.n);
  assert_string_equal(err.msg, want);
  assert_int_equal(err.line, 2); /* at the alias (in b, 100 x 200 KB) whose copy would cross the bound */
  free(b.s);
}

/* Dense files without aliases (up to a node per byte) are never refused
 * by the bound, however large: only copies through aliases count against it. */
static void test_dense_without_aliases(void **state) {
  (void)state;
  /* flow map of keys with empty values, digits, empty lists, block items */
  const char *open[] = {"k: {", "k: [", "k: [", "k:\n", NULL};
  const char *item[] = {"%d", "%d", "[]", "-\n", NULL};
  const char *sep[] = {",", ",", ",", "", NULL};
  const char *close[] = {"}\n", "]\n", "]\n", "", NULL};
  for (int f = 0; open[f]; f++) {
    Buf b = {0};
    put(&b, "%s", open[f]);
    for (int i = 0; i < 300000; i++) {
      put(&b, "%s", i ? sep[f] : "");
      put(&b, item[f], f == 0 ? i : i % 10);
    }
    put(&b, "%s", close[f]);
    dtError err;
    dt_error_clear(&err);
    dtDoc *d = dt_doc_load_string(b.s, "dense.yaml", ".", &err);
    if (!d) fail_msg("form %d refused: %s", f, err.msg);
    assert_int_equal(dt_node_get(d->root, "k")->n, 300000);
    dt_doc_free(d);
    free(b.s);
  }
}

/* Issue 10 item 6: a 100,000-inertia shaft chain (9 MB of YAML) loads and
 * compiles (main refused it: "more than 1000000 nodes after expanding
 * aliases"), and names resolve through the index. */
static void test_big_chain_loads(void **state) {
  (void)state;
  const int n = 100000;
  Buf b = {0};
  put(&b, "model: chain\ninertias:\n");
  for (int i = 1; i <= n; i++) put(&b, "  n%d: {J: 2.0e-3}\n", i);
  put(&b, "elements:\n");
  for (int i = 1; i < n; i++)
    put(&b, "  s%d: {type: shaft, from: n%d, to: n%d, k: 1.0e5, c: 1.0}\n", i, i, i + 1);
  put(&b, "  drag: {type: damper, from: n%d, to: ground, c: 2.0}\n", n);
  put(&b, "loads:\n  - {on: n1, torque: 100.0}\n");
  put(&b, "sensors:\n  last: {quantity: speed, of: n%d}\n  mid: {quantity: torque, of: s%d}\n", n, n / 2);
  put(&b, "simulation: {t_end: 1.0e-6, dt_out: 1.0e-6}\n");
  assert_true(b.n > 6000000);
  dtDoc *d = parse_yaml(b.s);
  dtModel *m = compile_doc(d);
  assert_int_equal(m->ninertia, n);
  assert_int_equal(m->nelem, n);
  assert_int_equal(dt_model_inertia(m, "n1"), 0);
  assert_int_equal(dt_model_inertia(m, "n77777"), 77776);
  assert_int_equal(dt_model_inertia(m, "n100001"), -1);
  assert_int_equal(dt_model_elem(m, "drag"), n - 1);
  assert_int_equal(dt_model_elem(m, "s5"), 4);
  assert_int_equal(dt_model_elem(m, "n5"), -1);
  assert_int_equal(m->sensor[0].index, n - 1);
  assert_int_equal(m->sensor[1].index, n / 2 - 1);
  assert_int_equal(m->elem[12344].node[0], 12344);
  assert_int_equal(m->elem[12344].node[1], 12345);
  dt_model_free(m);
  dt_doc_free(d);
  free(b.s);
}

/* Nesting is bounded, also through aliases: an alias adds the height of
 * its anchored node where it is used (copies must not recurse deeper). */
static void test_nesting_bound(void **state) {
  (void)state;
  Buf b = {0};
  put(&b, "a: ");
  for (int i = 0; i < 450; i++) put(&b, "[");
  for (int i = 0; i < 450; i++) put(&b, "]");
  put(&b, "\n");
  dtError err;
  dt_error_clear(&err);
  assert_null(dt_doc_load_string(b.s, "deep.yaml", ".", &err));
  assert_string_equal(err.msg, "nesting deeper than 400 levels");
  assert_int_equal(err.column, 3 + 401); /* the 401st "[" */
  free(b.s);
  /* 300 levels anchored, used 300 levels deep: 600 > 400 */
  Buf c = {0};
  put(&c, "a: &x ");
  for (int i = 0; i < 300; i++) put(&c, "[");
  for (int i = 0; i < 300; i++) put(&c, "]");
  put(&c, "\nb: ");
  for (int i = 0; i < 300; i++) put(&c, "[");
  put(&c, "*x");
  for (int i = 0; i < 300; i++) put(&c, "]");
  put(&c, "\n");
  dt_error_clear(&err);
  assert_null(dt_doc_load_string(c.s, "deep.yaml", ".", &err));
  assert_string_equal(err.msg, "nesting deeper than 400 levels");
  assert_int_equal(err.line, 2);
  assert_int_equal(err.column, 4 + 300); /* at the alias */
  free(c.s);
}

/* A hashed map stays consistent through set, remove, copy and metadata. */
static void test_map_index(void **state) {
  (void)state;
  dtNode *m = dt_node_new_map("f", 1, 1);
  char k[32];
  for (int i = 0; i < 1000; i++) {
    snprintf(k, sizeof k, "key%d", i);
    dtNode *v = dt_node_new_scalar(k, "f", i + 1, 1);
    assert_int_equal(dt_node_map_set(m, k, v), 0);
  }
  assert_int_equal(dt_node_map_remove(m, "key10"), 1);
  assert_int_equal(dt_node_map_remove(m, "key10"), 0);
  assert_int_equal(m->n, 999);
  dtNode *c = dt_node_copy(m);
  for (int i = 0; i < 1000; i++) {
    snprintf(k, sizeof k, "key%d", i);
    for (int w = 0; w < 2; w++) {
      dtNode *v = dt_node_get(w ? c : m, k);
      if (i == 10) {
        assert_null(v);
      } else {
        assert_non_null(v);
        assert_string_equal(v->str, k);
      }
    }
  }
  /* replacing keeps the position */
  dtNode *v = dt_node_new_scalar("new", "f", 1, 1);
  assert_int_equal(dt_node_map_set(m, "key500", v), 0);
  assert_ptr_equal(m->items[499], v);
  assert_null(dt_node_get(m, "x-notes"));
  dt_node_free(c);
  dt_node_free(m);
}

/* Issue 11 item 9: keys starting with x- are user metadata, ignored anywhere
 * (main: "unknown key 'x-notes' in the model file"); the writer keeps them. */
static void test_x_keys_ignored(void **state) {
  (void)state;
  static const char yaml[] =
      "x-notes: top level, with a list [1, 2]\n"
      "model: meta\n"
      "inertias:\n"
      "  x-source: {sheet: 4}\n"
      "  a: {J: 0.5, x-unit-check: ok}\n"
      "  b: {J: 0.5}\n"
      "elements:\n"
      "  x-notes: the element section\n"
      "  s: {type: shaft, from: a, to: b, k: 1.0e4, c: 1.0, x-notes: measured 2024}\n"
      "  d: {type: damper, from: b, to: ground, c: 0.5, x-by: {who: me}}\n"
      "loads:\n"
      "  - {on: a, torque: {mean: 10, x-why: test, step: {t0: 0.1, height: 2, x-c: 1}}, x-l: 1}\n"
      "sensors:\n"
      "  x-group: speeds\n"
      "  wb: {quantity: speed, of: b, x-plot: yes}\n"
      "simulation: {t_end: 0.2, dt_out: 0.1, x-ci: fast}\n"
      "initial: {speed: 0, x-any: [1]}\n";
  dtDoc *d = parse_yaml(yaml);
  dtModel *m = compile_doc(d);
  assert_int_equal(m->ninertia, 2);
  assert_int_equal(m->nelem, 2);
  assert_int_equal(m->nsensor, 1);
  assert_int_equal(m->load[0].torque.n, 2);
  assert_string_equal(dt_node_get(d->root, "x-notes")->str, "top level, with a list [1, 2]");
  assert_int_equal(d->root->n, 7); /* loops over the keys do not see it */
  dtNode *els = dt_node_get(d->root, "elements");
  assert_int_equal(els->n, 2);
  /* written back, and read again the same */
  char *text = dt_doc_write_string(d);
  assert_non_null(text);
  assert_non_null(strstr(text, "x-notes: measured 2024"));
  assert_non_null(strstr(text, "x-source:"));
  dtDoc *d2 = parse_yaml(text);
  assert_string_equal(dt_node_get(dt_node_get(dt_node_get(d2->root, "elements"), "s"), "x-notes")->str,
                      "measured 2024");
  /* a duplicate metadata key is still a duplicate key */
  dtError err;
  dt_error_clear(&err);
  assert_null(dt_doc_load_string("x-a: 1\nx-a: 2\n", "m.yaml", ".", &err));
  assert_string_equal(err.msg, "duplicate key 'x-a' (first at line 1)");
  free(text);
  dt_doc_free(d2);
  dt_model_free(m);
  dt_doc_free(d);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_alias_bomb_bytes), cmocka_unit_test(test_dense_without_aliases),
      cmocka_unit_test(test_big_chain_loads),  cmocka_unit_test(test_map_index),
      cmocka_unit_test(test_x_keys_ignored),   cmocka_unit_test(test_nesting_bound),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
