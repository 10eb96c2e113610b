/* Tests for core/dt_error.c and models/dt_node.c: YAML loading with
 * positions, error messages, path overrides and the YAML writer. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <errno.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "core/dt_error.h"
#include "core/dt_node.h"

static const char MODEL[] =
    "simulation:\n"                     /* 1 */
    "  t_end: 2.5\n"                    /* 2 */
    "  name: 'run one'\n"               /* 3 */
    "inertias:\n"                       /* 4 */
    "  motor: {J: 0.02}\n"              /* 5 */
    "  load: {J: 0.5}\n"                /* 6 */
    "elements:\n"                       /* 7 */
    "  sp1:\n"                          /* 8 */
    "    type: spline\n"                /* 9 */
    "    k: 4e5 N.m/rad\n"              /* 10 */
    "    G: \"exact\"\n"                /* 11 */
    "    spacing_errors:\n"             /* 12 */
    "      alpha: [0, 1, 2]\n"          /* 13 */
    "loads:\n"                          /* 14 */
    "  - torque: {mean: 100, amp: 5}\n" /* 15 */
    "  - torque: {mean: 200}\n";        /* 16 */

static dtDoc *load_ok(const char *text) {
  dtError err;
  dt_error_clear(&err);
  dtDoc *d = dt_doc_load_string(text, "m.yaml", "/models", &err);
  if (!d) fail_msg("unexpected load error: %s", err.msg);
  return d;
}

/* Load text that must fail; return the formatted "file:line:col: msg". */
static const char *load_fail(const char *text, dtError *err) {
  static char buf[1200];
  dt_error_clear(err);
  dtDoc *d = dt_doc_load_string(text, "m.yaml", NULL, err);
  assert_null(d);
  assert_int_equal(err->code, DT_ERR_INPUT);
  return dt_error_format(err, buf, sizeof buf);
}

static void assert_scalar(const dtNode *n, const char *s, int quoted, int line, int col) {
  assert_non_null(n);
  assert_int_equal(n->kind, DT_NODE_SCALAR);
  assert_string_equal(n->str, s);
  assert_int_equal(n->quoted, quoted);
  assert_int_equal(n->line, line);
  assert_int_equal(n->column, col);
}

/* Structural equality (kinds, texts, quoting, key order). */
static int node_equal(const dtNode *a, const dtNode *b, int check_quoted) {
  if (!a || !b) return a == b;
  if (a->kind != b->kind || a->n != b->n) return 0;
  if (a->kind == DT_NODE_SCALAR)
    return strcmp(a->str, b->str) == 0 && (!check_quoted || a->quoted == b->quoted);
  for (size_t i = 0; i < a->n; i++) {
    if (a->kind == DT_NODE_MAP && !node_equal(a->keys[i], b->keys[i], check_quoted)) return 0;
    if (!node_equal(a->items[i], b->items[i], check_quoted)) return 0;
  }
  return 1;
}

static void test_error_format(void **state) {
  (void)state;
  dtError e;
  char buf[1200];
  dt_error_clear(&e);
  assert_int_equal(e.code, DT_OK);
  assert_int_equal(dt_error_set(&e, DT_ERR_SOLVER, "a.yaml", 3, 7, "sp1", "bad %s %d", "x", 2),
                   DT_ERR_SOLVER);
  assert_string_equal(dt_error_format(&e, buf, sizeof buf), "a.yaml:3:7: bad x 2");
  assert_string_equal(e.element, "sp1");
  dt_error_set(&e, DT_ERR_INPUT, "a.yaml", 3, 0, NULL, "m");
  assert_string_equal(dt_error_format(&e, buf, sizeof buf), "a.yaml:3: m");
  dt_error_set(&e, DT_ERR_INPUT, "a.yaml", 0, 0, NULL, "m");
  assert_string_equal(dt_error_format(&e, buf, sizeof buf), "a.yaml: m");
  dt_error_set(&e, DT_ERR_INPUT, NULL, 0, 0, NULL, "m");
  assert_string_equal(dt_error_format(&e, buf, sizeof buf), "m");
  assert_string_equal(e.element, "");
  /* Adding context to an earlier message from the same struct. */
  dt_error_set(&e, DT_ERR_INPUT, NULL, 0, 0, NULL, "--set: %s", e.msg);
  assert_string_equal(e.msg, "--set: m");
  assert_int_equal(dt_error_set(NULL, DT_ERR_IO, NULL, 0, 0, NULL, "x"), DT_ERR_IO);
  dt_error_format(&e, buf, 5);
  assert_string_equal(buf, "--se");
}

static void test_parse_good(void **state) {
  (void)state;
  dtDoc *d = load_ok(MODEL);
  assert_string_equal(d->file, "m.yaml");
  assert_string_equal(d->dir, "/models");
  dtNode *r = d->root;
  assert_int_equal(r->kind, DT_NODE_MAP);
  assert_int_equal(r->n, 4);
  assert_string_equal(r->keys[0]->str, "simulation");
  assert_string_equal(r->keys[3]->str, "loads");
  assert_ptr_equal(r->file, d->file);

  dtNode *sim = dt_node_get(r, "simulation");
  assert_scalar(dt_node_get(sim, "t_end"), "2.5", 0, 2, 10);
  assert_scalar(dt_node_get(sim, "name"), "run one", 1, 3, 9);
  /* Flow style map inside block style. */
  dtNode *motor = dt_node_get(dt_node_get(r, "inertias"), "motor");
  assert_int_equal(motor->kind, DT_NODE_MAP);
  assert_int_equal(motor->line, 5);
  assert_int_equal(motor->column, 10);
  assert_int_equal(motor->keys[0]->line, 5);
  assert_int_equal(motor->keys[0]->column, 11);
  assert_scalar(dt_node_get(motor, "J"), "0.02", 0, 5, 14);
  dtNode *sp1 = dt_node_get(dt_node_get(r, "elements"), "sp1");
  assert_int_equal(sp1->line, 9);
  assert_int_equal(sp1->column, 5);
  assert_scalar(dt_node_get(sp1, "k"), "4e5 N.m/rad", 0, 10, 8);
  assert_scalar(dt_node_get(sp1, "G"), "exact", 1, 11, 8);
  dtNode *alpha = dt_node_get(dt_node_get(sp1, "spacing_errors"), "alpha");
  assert_int_equal(alpha->kind, DT_NODE_SEQ);
  assert_int_equal(alpha->n, 3);
  assert_null(alpha->keys);
  assert_scalar(alpha->items[2], "2", 0, 13, 21);
  assert_ptr_equal(alpha->items[2]->file, d->file);
  dtNode *loads = dt_node_get(r, "loads");
  assert_int_equal(loads->kind, DT_NODE_SEQ);
  assert_int_equal(loads->n, 2);
  assert_int_equal(loads->items[0]->line, 15);
  assert_int_equal(loads->items[0]->column, 5);
  assert_scalar(dt_node_get(dt_node_get(loads->items[0], "torque"), "mean"), "100", 0, 15, 20);
  assert_null(dt_node_get(sp1, "nope"));
  assert_null(dt_node_get(alpha, "0")); /* not a map */
  dt_doc_free(d);

  /* Empty values, escapes, literal blocks, default name/dir. */
  dtError err;
  d = dt_doc_load_string("a:\nb: \"t\\tx\"\nc: |\n  l1\n  l2\n", NULL, NULL, &err);
  assert_non_null(d);
  assert_string_equal(d->file, "<string>");
  assert_string_equal(d->dir, ".");
  assert_scalar(dt_node_get(d->root, "a"), "", 0, 1, 3);
  assert_string_equal(dt_node_get(d->root, "b")->str, "t\tx");
  assert_string_equal(dt_node_get(d->root, "c")->str, "l1\nl2\n");
  dt_doc_free(d);
}

static void test_aliases(void **state) {
  (void)state;
  dtDoc *d = load_ok(
      "base: &b {k: 1, G: [2]}\n"
      "sp1: *b\n"
      "sp2: {<<: *b, k: 3}\n");
  dtNode *base = dt_node_get(d->root, "base"), *sp1 = dt_node_get(d->root, "sp1");
  assert_true(node_equal(base, sp1, 1));
  assert_ptr_not_equal(base, sp1); /* a copy, not shared */
  assert_ptr_not_equal(dt_node_get(base, "G"), dt_node_get(sp1, "G"));
  assert_int_equal(sp1->line, 1);   /* the copy keeps the anchored node position */
  assert_int_equal(sp1->column, 7); /* libyaml starts a node at its anchor */
  /* Changing the copy leaves the original alone. */
  dtError err;
  assert_int_equal(dt_doc_set_path(d, "sp1.k", "5", 0, &err), 0);
  assert_string_equal(dt_node_get(base, "k")->str, "1");
  /* YAML 1.1 merge keys are not expanded: "<<" is an ordinary key (so an
   * element parser reports it as an unknown key). */
  dtNode *sp2 = dt_node_get(d->root, "sp2");
  assert_int_equal(sp2->n, 2);
  assert_string_equal(sp2->keys[0]->str, "<<");
  assert_true(node_equal(sp2->items[0], base, 1));
  dt_doc_free(d);

  assert_string_equal(load_fail("a: &x [1, *x]\n", &err),
                      "m.yaml:1:4: alias refers to a node that contains it (recursive structure)");
  assert_string_equal(load_fail("a: *nope\n", &err), "m.yaml:1:4: YAML syntax error: found undefined alias");
  /* Exponential alias expansion is bounded. */
  char big[2000] = "a0: &a0 [x, x, x, x, x, x, x, x, x, x]\n";
  for (int i = 1; i < 8; i++) {
    char line[100];
    snprintf(line, sizeof line,
             "a%d: &a%d [*a%d, *a%d, *a%d, *a%d, *a%d, *a%d, *a%d, *a%d, "
             "*a%d, *a%d]\n",
             i, i, i - 1, i - 1, i - 1, i - 1, i - 1, i - 1, i - 1, i - 1, i - 1, i - 1);
    strcat(big, line);
  }
  const char *msg = load_fail(big, &err);
  assert_non_null(strstr(msg, "aliases expand the document beyond 16 times the file's size"));
}

static void test_syntax_errors(void **state) {
  (void)state;
  dtError err;
  assert_string_equal(load_fail("a: b: c\n", &err),
                      "m.yaml:1:5: YAML syntax error: mapping values are not allowed in this context");
  assert_int_equal(err.line, 1);
  assert_int_equal(err.column, 5);
  assert_string_equal(load_fail("a: [1, 2\nb: 3\n", &err),
                      "m.yaml:2:2: YAML syntax error: did not find expected ',' or ']' "
                      "(while parsing a flow sequence)");
  assert_string_equal(load_fail("a:\n\tb: 1\n", &err),
                      "m.yaml:2:1: YAML syntax error: found character that cannot start any "
                      "token (while scanning for the next token)");
  assert_string_equal(load_fail("a: \xff\n", &err),
                      "m.yaml:1:4: YAML syntax error: invalid leading UTF-8 octet");
  assert_string_equal(load_fail("a:\n  b: 1\n  b: 2\n", &err),
                      "m.yaml:3:3: duplicate key 'b' (first at line 2)");
  assert_string_equal(load_fail("x: 1\n? [1]\n: 2\n", &err), "m.yaml:2:3: map keys must be scalars");
  assert_string_equal(load_fail("", &err), "m.yaml: empty model file");
  assert_string_equal(load_fail("# only a comment\n", &err), "m.yaml: empty model file");
  assert_string_equal(load_fail("---\n", &err), "m.yaml: empty model file");
  assert_string_equal(load_fail("a: 1\n---\nb: 2\n", &err),
                      "m.yaml:2:1: more than one YAML document in the file (a model is one "
                      "document)");
}

static void test_load_file(void **state) {
  (void)state;
  dtError err;
  char buf[1200];
  dtDoc *d = dt_doc_load("/nonexistent/dir/model.yaml", &err);
  assert_null(d);
  assert_int_equal(err.code, DT_ERR_INPUT);
  char want[600];
  snprintf(want, sizeof want, "cannot open model file '/nonexistent/dir/model.yaml': %s", strerror(ENOENT));
  assert_string_equal(dt_error_format(&err, buf, sizeof buf), want);

  char path[] = "/tmp/dt_test_node_XXXXXX";
  int fd = mkstemp(path);
  assert_true(fd >= 0);
  FILE *f = fdopen(fd, "w");
  fputs("a:\n  b: [1, 2]\n  c: 'x'\n", f);
  fclose(f);
  d = dt_doc_load(path, &err);
  assert_non_null(d);
  assert_string_equal(d->file, path);
  assert_string_equal(d->dir, "/tmp");
  assert_ptr_equal(dt_node_get(d->root, "a")->file, d->file);
  assert_scalar(dt_node_get(dt_node_get(d->root, "a"), "c"), "x", 1, 3, 6);
  dt_doc_free(d);
  /* A syntax error in a file names that file. */
  f = fopen(path, "w");
  fputs("a: b: c\n", f);
  fclose(f);
  assert_null(dt_doc_load(path, &err));
  snprintf(want, sizeof want,
           "%s:1:5: YAML syntax error: mapping values are not allowed in "
           "this context",
           path);
  assert_string_equal(dt_error_format(&err, buf, sizeof buf), want);
  assert_string_equal(err.file, path);
  unlink(path);
}

static void test_node_api(void **state) {
  (void)state;
  dtNode *m = dt_node_new_map("f", 1, 2);
  assert_int_equal(dt_node_map_set(m, "a", dt_node_new_scalar("1", "f", 3, 4)), 0);
  assert_int_equal(dt_node_map_set(m, "b", dt_node_new_seq("f", 5, 6)), 0);
  assert_int_equal(dt_node_map_set(m, "a", dt_node_new_scalar("2", NULL, 0, 0)), 0);
  assert_int_equal(m->n, 2);
  assert_string_equal(dt_node_get(m, "a")->str, "2");
  assert_int_equal(m->keys[0]->line, 3); /* key keeps where it was first set */
  dtNode *seq = dt_node_get(m, "b");
  for (int i = 0; i < 10; i++) {
    char s[8];
    snprintf(s, sizeof s, "%d", i);
    assert_int_equal(dt_node_seq_append(seq, dt_node_new_scalar(s, NULL, 0, 0)), 0);
  }
  assert_int_equal(seq->n, 10);
  assert_string_equal(seq->items[9]->str, "9");
  dtNode *bad = dt_node_new_scalar("x", NULL, 0, 0);
  assert_int_equal(dt_node_seq_append(m, bad), DT_ERR_INPUT); /* caller keeps it */
  assert_int_equal(dt_node_map_set(seq, "k", bad), DT_ERR_INPUT);
  dtNode *c = dt_node_copy(m);
  assert_true(node_equal(m, c, 1));
  assert_ptr_equal(c->file, m->file);
  assert_int_equal(dt_node_map_remove(c, "a"), 1);
  assert_int_equal(dt_node_map_remove(c, "a"), 0);
  assert_int_equal(c->n, 1);
  assert_string_equal(c->keys[0]->str, "b");
  assert_false(node_equal(m, c, 1));
  dtNode *empty = dt_node_new_scalar(NULL, NULL, 0, 0);
  assert_string_equal(empty->str, "");
  dt_node_free(empty);
  dt_node_free(bad);
  dt_node_free(c);
  dt_node_free(m);
  dt_node_free(NULL);
}

static void test_did_you_mean(void **state) {
  (void)state;
  assert_int_equal(dt_edit_distance("kitten", "sitting"), 3);
  assert_int_equal(dt_edit_distance("", "abc"), 3);
  assert_int_equal(dt_edit_distance("abc", "abc"), 0);
  assert_int_equal(dt_edit_distance("flaw", "lawn"), 2);
  const char *const keys[] = {"type", "k", "G", "spacing_errors", "clearance", NULL};
  assert_string_equal(dt_did_you_mean("kk", keys), "k");
  assert_string_equal(dt_did_you_mean("tpye", keys), "type");
  assert_string_equal(dt_did_you_mean("spacing_eror", keys), "spacing_errors");
  assert_string_equal(dt_did_you_mean("clerance", keys), "clearance");
  /* 14 chars: up to 4 edits allowed; 5 is too far. */
  assert_string_equal(dt_did_you_mean("spacingXXXXors", keys), "spacing_errors");
  assert_null(dt_did_you_mean("spacXXXXXrrors", keys));
  assert_null(dt_did_you_mean("stiffness", keys));
  assert_null(dt_did_you_mean("k", NULL));
}

static void test_check_keys(void **state) {
  (void)state;
  dtDoc *d = load_ok("elements:\n  sp1: {type: spline, k: 1, kk: 2}\n  sp2: {zzz: 1}\n  sp3: 5\n");
  dtNode *els = dt_node_get(d->root, "elements");
  const char *const allowed[] = {"type", "k", "G", NULL};
  dtError err;
  char buf[1200];
  assert_int_equal(
      dt_node_check_keys(dt_node_get(els, "sp1"), allowed, "element 'sp1' (spline)", "sp1", &err),
      DT_ERR_INPUT);
  assert_string_equal(err.msg,
                      "unknown key 'kk' in element 'sp1' (spline) (did you mean 'k'?); "
                      "expected one of: type, k, G");
  assert_int_equal(err.line, 2);
  assert_int_equal(err.column, 29);
  assert_string_equal(err.element, "sp1");
  assert_string_equal(err.file, "m.yaml");
  dt_node_check_keys(dt_node_get(els, "sp2"), allowed, "element 'sp2' (spline)", "sp2", &err);
  assert_string_equal(dt_error_format(&err, buf, sizeof buf),
                      "m.yaml:3:9: unknown key 'zzz' in element 'sp2' (spline); expected one of: "
                      "type, k, G");
  assert_int_equal(
      dt_node_check_keys(dt_node_get(els, "sp3"), allowed, "element 'sp3' (spline)", "sp3", &err),
      DT_ERR_INPUT);
  assert_string_equal(err.msg, "element 'sp3' (spline) must be a map");
  const char *const all[] = {"type", "k", "kk", NULL};
  assert_int_equal(dt_node_check_keys(dt_node_get(els, "sp1"), all, "x", "sp1", &err), 0);
  dt_doc_free(d);
}

static void test_int(void **state) {
  (void)state;
  dtDoc *d = load_ok(
      "a: 0\nb: 2.5\nc: abc\nd: 12x\ne: {x: 1}\nf: 42\ng: -7\nh: ' 5'\n"
      "i: 99999999999999999999999\nj: 0x10\nk:\nl: [1]\n");
  dtNode *r = d->root;
  dtError err;
  char buf[1200];
  long v = -1;
  assert_int_equal(dt_node_int(dt_node_get(r, "a"), &v, 1, 100000, "'teeth'", "sp1", &err), DT_ERR_INPUT);
  assert_string_equal(dt_error_format(&err, buf, sizeof buf),
                      "m.yaml:1:4: 'teeth' must be an integer >= 1 and <= 100000, got 0");
  assert_string_equal(err.element, "sp1");
  assert_int_equal(v, -1);
  dt_node_int(dt_node_get(r, "b"), &v, 1, 100000, "'teeth'", NULL, &err);
  assert_string_equal(err.msg, "'teeth' must be an integer >= 1 and <= 100000, got '2.5'");
  dt_node_int(dt_node_get(r, "c"), &v, 1, 100000, "'teeth'", NULL, &err);
  assert_string_equal(err.msg, "'teeth' must be an integer >= 1 and <= 100000, got 'abc'");
  dt_node_int(dt_node_get(r, "d"), &v, LONG_MIN, LONG_MAX, "'n'", NULL, &err);
  assert_string_equal(err.msg, "'n' must be an integer, got '12x'");
  dt_node_int(dt_node_get(r, "e"), &v, 0, LONG_MAX, "'n'", NULL, &err);
  assert_string_equal(err.msg, "'n' must be an integer >= 0, got a map");
  assert_int_equal(err.line, 5);
  assert_int_equal(err.column, 4);
  dt_node_int(dt_node_get(r, "l"), &v, LONG_MIN, 3, "n", NULL, &err); /* bare name: quoted */
  assert_string_equal(err.msg, "'n' must be an integer <= 3, got a sequence");
  dt_node_int(dt_node_get(r, "h"), &v, 0, 9, "'n'", NULL, &err);
  assert_string_equal(err.msg, "'n' must be an integer >= 0 and <= 9, got ' 5'");
  dt_node_int(dt_node_get(r, "i"), &v, LONG_MIN, LONG_MAX, "'n'", NULL, &err);
  assert_string_equal(err.msg, "'n' must be an integer, got 99999999999999999999999");
  dt_node_int(dt_node_get(r, "j"), &v, LONG_MIN, LONG_MAX, "'n'", NULL, &err);
  assert_string_equal(err.msg, "'n' must be an integer, got '0x10'");
  dt_node_int(dt_node_get(r, "k"), &v, LONG_MIN, LONG_MAX, "'n'", NULL, &err);
  assert_string_equal(err.msg, "'n' must be an integer, got an empty value");
  dt_node_int(NULL, &v, 1, 2, "'teeth'", "sp1", &err);
  assert_string_equal(dt_error_format(&err, buf, sizeof buf), "missing 'teeth'");
  assert_int_equal(dt_node_int(dt_node_get(r, "f"), &v, 1, 100000, "'teeth'", NULL, &err), 0);
  assert_int_equal(v, 42);
  assert_int_equal(dt_node_int(dt_node_get(r, "g"), &v, -7, -7, "'n'", NULL, &err), 0);
  assert_int_equal(v, -7);
  dt_doc_free(d);
}

static void test_number_string(void **state) {
  (void)state;
  dtDoc *d = load_ok(
      "a: abc\nb: {x: 1}\nc: 1.5e4\nd: nan\ne: .inf\nf: 1e999\ng: ''\n"
      "h: -.5\ni: 3 mm\nj: '7'\nk: 0x1p3\nl: [1]\nm: 5.\n");
  dtNode *r = d->root;
  dtError err;
  char buf[1200];
  double x = -1;
  const char *s = NULL;
  assert_int_equal(dt_node_number(dt_node_get(r, "a"), &x, "'k'", "sp1", &err), DT_ERR_INPUT);
  assert_string_equal(dt_error_format(&err, buf, sizeof buf), "m.yaml:1:4: 'k' must be a number, got 'abc'");
  assert_true(x == -1);
  dt_node_number(dt_node_get(r, "b"), &x, "'k'", NULL, &err);
  assert_string_equal(err.msg, "'k' must be a number, got a map");
  dt_node_number(dt_node_get(r, "l"), &x, "'k'", NULL, &err);
  assert_string_equal(err.msg, "'k' must be a number, got a sequence");
  const char *bad[] = {"d", "e", "f", "i", "k"};
  const char *got[] = {"'nan'", "'.inf'", "'1e999'", "'3 mm'", "'0x1p3'"};
  for (int i = 0; i < 5; i++) {
    char want[100];
    assert_int_equal(dt_node_number(dt_node_get(r, bad[i]), &x, "'k'", NULL, &err), DT_ERR_INPUT);
    snprintf(want, sizeof want, "'k' must be a number, got %s", got[i]);
    assert_string_equal(err.msg, want);
  }
  dt_node_number(dt_node_get(r, "g"), &x, "'k'", NULL, &err);
  assert_string_equal(err.msg, "'k' must be a number, got an empty value");
  assert_int_equal(dt_node_number(dt_node_get(r, "c"), &x, "'k'", NULL, &err), 0);
  assert_true(x == 15000.0);
  assert_int_equal(dt_node_number(dt_node_get(r, "h"), &x, "'k'", NULL, &err), 0);
  assert_true(x == -0.5);
  assert_int_equal(dt_node_number(dt_node_get(r, "j"), &x, "'k'", NULL, &err), 0);
  assert_true(x == 7.0);
  assert_int_equal(dt_node_number(dt_node_get(r, "m"), &x, "'k'", NULL, &err), 0);
  assert_true(x == 5.0);
  assert_int_equal(dt_node_string(dt_node_get(r, "i"), &s, "'file'", NULL, &err), 0);
  assert_string_equal(s, "3 mm");
  assert_int_equal(dt_node_string(dt_node_get(r, "b"), &s, "'file'", "x", &err), DT_ERR_INPUT);
  assert_string_equal(dt_error_format(&err, buf, sizeof buf),
                      "m.yaml:2:4: 'file' must be a string, got a map");
  assert_int_equal(dt_node_error(dt_node_get(r, "c"), &err, "e1", "custom %d", 5), DT_ERR_INPUT);
  assert_string_equal(dt_error_format(&err, buf, sizeof buf), "m.yaml:3:4: custom 5");
  assert_string_equal(err.element, "e1");
  dt_doc_free(d);
}

static void test_find_path(void **state) {
  (void)state;
  dtDoc *d = load_ok(MODEL);
  dtError err;
  dtNode *n = dt_doc_find_path(d, "sp1.k", &err);
  assert_scalar(n, "4e5 N.m/rad", 0, 10, 8);
  assert_scalar(dt_doc_find_path(d, "sp1.spacing_errors.alpha.1", &err), "1", 0, 13, 18);
  assert_scalar(dt_doc_find_path(d, "motor.J", &err), "0.02", 0, 5, 14);
  assert_scalar(dt_doc_find_path(d, "simulation.t_end", &err), "2.5", 0, 2, 10);
  assert_scalar(dt_doc_find_path(d, "elements.sp1.G", &err), "exact", 1, 11, 8);
  assert_scalar(dt_doc_find_path(d, "loads.1.torque.mean", &err), "200", 0, 16, 20);
  assert_ptr_equal(dt_doc_find_path(d, "sp1", &err), dt_node_get(dt_node_get(d->root, "elements"), "sp1"));

  struct {
    const char *path, *msg;
  } bad[] = {
      {"sp1.kk", "no parameter 'sp1.kk' (did you mean 'sp1.k'?)"},
      {"sp1.spacing_eror.alpha",
       "no parameter 'sp1.spacing_eror.alpha' (did you mean "
       "'sp1.spacing_errors.alpha'?)"},
      {"motr.J", "no parameter 'motr.J' (did you mean 'motor.J'?)"},
      {"simulaton.t_end", "no parameter 'simulaton.t_end' (did you mean 'simulation.t_end'?)"},
      {"sp1.stiffness", "no parameter 'sp1.stiffness'"},
      {"loads.2.torque", "no parameter 'loads.2.torque'"},
      {"loads.x", "no parameter 'loads.x'"},
      {"sp1.k.x", "no parameter 'sp1.k.x'"},
      {"sp1..k", "invalid parameter path 'sp1..k'"},
      {"", "invalid parameter path ''"},
  };
  for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
    dt_error_clear(&err);
    assert_null(dt_doc_find_path(d, bad[i].path, &err));
    assert_int_equal(err.code, DT_ERR_INPUT);
    assert_string_equal(err.msg, bad[i].msg);
    assert_int_equal(err.line, 0);
  }
  dt_doc_free(d);
}

static void test_set_path(void **state) {
  (void)state;
  dtDoc *d = load_ok(MODEL);
  dtError err;
  assert_int_equal(dt_doc_set_path(d, "sp1.k", "1.5e4 N.m/rad", 0, &err), 0);
  assert_scalar(dt_doc_find_path(d, "sp1.k", &err), "1.5e4 N.m/rad", 0, 10, 8);
  assert_int_equal(dt_doc_set_path(d, "loads.0.torque.amp", "7", 0, &err), 0);
  assert_string_equal(dt_doc_find_path(d, "loads.0.torque.amp", &err)->str, "7");
  assert_int_equal(dt_doc_set_path(d, "sp1.G", "approximate", 0, &err), 0);
  assert_scalar(dt_doc_find_path(d, "sp1.G", &err), "approximate", 1, 11, 8);
  /* Missing final key: error without create, added with it. */
  assert_int_equal(dt_doc_set_path(d, "motor.c", "0.1", 0, &err), DT_ERR_INPUT);
  assert_string_equal(err.msg, "no parameter 'motor.c' (did you mean 'motor.J'?)");
  assert_int_equal(dt_doc_set_path(d, "motor.c", "0.1", 1, &err), 0);
  dtNode *c = dt_doc_find_path(d, "motor.c", &err);
  assert_scalar(c, "0.1", 0, 5, 10); /* placed at its map */
  assert_ptr_equal(c->file, d->file);
  assert_int_equal(dt_node_get(dt_node_get(d->root, "inertias"), "motor")->n, 2);
  assert_int_equal(dt_doc_set_path(d, "solver", "cvode", 1, &err), 0);
  assert_string_equal(dt_node_get(d->root, "solver")->str, "cvode");
  /* Only the last component may be created, and only in a map. */
  assert_int_equal(dt_doc_set_path(d, "sp9.k", "1", 1, &err), DT_ERR_INPUT);
  assert_string_equal(err.msg, "no parameter 'sp9.k' (did you mean 'sp1.k'?)");
  assert_int_equal(dt_doc_set_path(d, "sp1.kk", "1", 0, &err), DT_ERR_INPUT);
  assert_string_equal(err.msg, "no parameter 'sp1.kk' (did you mean 'sp1.k'?)");
  assert_int_equal(dt_doc_set_path(d, "sp1.spacing_errors.alpha.3", "1", 1, &err), DT_ERR_INPUT);
  assert_string_equal(err.msg, "no parameter 'sp1.spacing_errors.alpha.3'");
  assert_int_equal(dt_doc_set_path(d, "sp1.spacing_errors", "1", 1, &err), DT_ERR_INPUT);
  assert_string_equal(err.msg, "parameter 'sp1.spacing_errors' is a map, not a value");
  assert_int_equal(dt_doc_set_path(d, "loads", "1", 0, &err), DT_ERR_INPUT);
  assert_string_equal(err.msg, "parameter 'loads' is a sequence, not a value");
  dt_doc_free(d);
}

/* Write, re-parse, compare; and writing the re-parsed tree gives the same text. */
static void round_trip(const char *text) {
  dtDoc *d = load_ok(text);
  char *out = dt_doc_write_string(d);
  assert_non_null(out);
  dtDoc *d2 = load_ok(out);
  if (!node_equal(d->root, d2->root, 1)) fail_msg("round trip differs:\n%s\n--\n%s", text, out);
  char *out2 = dt_doc_write_string(d2);
  assert_string_equal(out, out2);
  free(out2);
  free(out);
  dt_doc_free(d2);
  dt_doc_free(d);
}

static void test_write(void **state) {
  (void)state;
  round_trip(MODEL);
  round_trip(
      "a: \"\\x01 tab\\t\"\nb: 'it''s'\nc:\nd: |\n  l1\n  l2\ne: \xce\xa9\nf: {}\ng: []\n"
      "h: '123'\n\"k y\": [[1, 2], []]\ni: '  lead'\nj: 'a: b'\n'': x\nl: \"\"\n"
      "m: 'yes'\nn: no\no: [a, {b: c, d: [e]}]\np: \"multi\\nline\"\nq: a#b\n");
  round_trip("- 1\n- [2, 3]\n- {a: 4}\n");
  round_trip("just a scalar\n");

  dtDoc *d = load_ok("x: {J: 0.02, name: 'motor one'}\ny: [1, 2]\n");
  char *out = dt_doc_write_string(d);
  /* Unchanged: the text as the user wrote it. */
  assert_string_equal(out, "x: {J: 0.02, name: 'motor one'}\ny: [1, 2]\n");
  free(out);
  /* Without its source (a document built in memory): block style. */
  free(d->src);
  d->src = NULL;
  d->srclen = 0;
  out = dt_doc_write_string(d);
  assert_string_equal(out, "x:\n  J: 0.02\n  name: 'motor one'\ny:\n- 1\n- 2\n");
  free(out);
  /* Values set through the API: strings that cannot be plain get quoted. */
  const char *odd[] = {"a: b", "- x", "", "#c", " lead", "[x]", "*y", "%z", "\"q\"", "x\ny"};
  for (size_t i = 0; i < sizeof odd / sizeof odd[0]; i++) {
    dtError err;
    assert_int_equal(dt_doc_set_path(d, "x.name", odd[i], 0, &err), 0);
    assert_int_equal(dt_doc_set_path(d, "x.plain", odd[i], 1, &err), 0);
    out = dt_doc_write_string(d);
    dtDoc *d2 = load_ok(out);
    assert_true(node_equal(d->root, d2->root, 0));
    assert_string_equal(dt_doc_find_path(d2, "x.plain", &err)->str, odd[i]);
    dt_doc_free(d2);
    free(out);
  }
  /* To a file and back. */
  char path[] = "/tmp/dt_test_write_XXXXXX";
  int fd = mkstemp(path);
  assert_true(fd >= 0);
  close(fd);
  dtError err;
  assert_int_equal(dt_doc_write(d, path, &err), 0);
  dtDoc *d3 = dt_doc_load(path, &err);
  assert_non_null(d3);
  assert_true(node_equal(d->root, d3->root, 0));
  dt_doc_free(d3);
  /* Onto a symlink: its target is written, the link stays. */
  char target[64], link[64];
  snprintf(target, sizeof target, "%s.target", path);
  snprintf(link, sizeof link, "%s.link", path);
  assert_int_equal(symlink(target, link), 0);
  assert_int_equal(dt_doc_write(d, link, &err), 0);
  struct stat lsb;
  assert_int_equal(lstat(link, &lsb), 0);
  assert_true(S_ISLNK(lsb.st_mode));
  d3 = dt_doc_load(target, &err);
  assert_non_null(d3);
  assert_true(node_equal(d->root, d3->root, 0));
  dt_doc_free(d3);
  unlink(link);
  unlink(target);
  unlink(path);
  char buf[1200], want[600];
  assert_int_equal(dt_doc_write(d, "/nonexistent/dir/out.yaml", &err), DT_ERR_IO);
  snprintf(want, sizeof want, "cannot write '/nonexistent/dir/out.yaml': %s", strerror(ENOENT));
  assert_string_equal(dt_error_format(&err, buf, sizeof buf), want);
  /* Invalid UTF-8 cannot be written. */
  assert_int_equal(dt_doc_set_path(d, "x.name", "bad \xff", 0, &err), 0);
  assert_null(dt_doc_write_string(d));
  assert_int_equal(dt_doc_write(d, path, &err), DT_ERR_IO);
  assert_true(strncmp(err.msg, "cannot write YAML: ", 19) == 0);
  assert_int_equal(access(path, F_OK), -1); /* no half-written file */
  dt_doc_free(d);
}

/* A document written back keeps the user's comments, layout and quoting;
 * changed values go in place, added pairs join their map in its style,
 * removed pairs take their lines with them. */
static void test_write_keeps_comments(void **state) {
  (void)state;
  const char *src =
      "# gearbox of the rig\n"
      "simulation:\n"
      "  t_end: 2.5   # long enough for the run-up\n"
      "  name: 'run one'\n"
      "inertias:\n"
      "  motor: {J: 0.02, label: \"m\"}  # measured\n"
      "  # the load side\n"
      "  load:\n"
      "    J: 0.5\n"
      "    x-note: keep me\n"
      "elements:\n"
      "  sp1: {type: spline, between: [motor, load], k_tooth: 1.0e8, backlash: 1e-4}\n"
      "  d1:\n"
      "    type: damper\n"
      "    c: 3      # N.m.s/rad\n"
      "    between: [motor, ground]\n";
  dtDoc *d = load_ok(src);
  dtError err;
  assert_int_equal(dt_doc_set_number(d, "simulation.t_end", 4.25, 0, &err), 0);
  assert_int_equal(dt_doc_set_number(d, "motor.J", 0.0125, 0, &err), 0);
  assert_int_equal(dt_doc_set_number(d, "sp1.backlash", 3.5e-4, 0, &err), 0);
  assert_int_equal(dt_doc_set_number(d, "sp1.alpha", 0.25, 1, &err), 0);    /* added to a flow map */
  assert_int_equal(dt_doc_set_number(d, "load.c_ground", 0.5, 1, &err), 0); /* added to a block map */
  assert_int_equal(dt_doc_set_path(d, "simulation.name", "it's two", 0, &err), 0);
  dtNode *d1 = dt_doc_find_path(d, "d1", &err);
  assert_non_null(d1);
  assert_int_equal(dt_node_map_remove(d1, "c"), 1);
  char *out = dt_doc_write_string(d);
  assert_non_null(out);
  /* Numbers as the shortest text that reads back as the value. */
  const char *exp =
      "# gearbox of the rig\n"
      "simulation:\n"
      "  t_end: 4.25   # long enough for the run-up\n"
      "  name: \"it's two\"\n"
      "inertias:\n"
      "  motor: {J: 0.0125, label: \"m\"}  # measured\n"
      "  # the load side\n"
      "  load:\n"
      "    J: 0.5\n"
      "    c_ground: 0.5\n" /* after the map's last pair (metadata keys are not pairs) */
      "    x-note: keep me\n"
      "elements:\n"
      "  sp1: {type: spline, between: [motor, load], k_tooth: 1.0e8, backlash: 0.00035, alpha: 0.25}\n"
      "  d1:\n"
      "    type: damper\n"
      "    between: [motor, ground]\n";
  assert_string_equal(out, exp);
  /* It reads back as the tree it was written from. */
  dtDoc *d2 = load_ok(out);
  assert_true(node_equal(d->root, d2->root, 0));
  dt_doc_free(d2);
  free(out);
  /* A pair replaced by a map is written whole over the old value. */
  dtNode *m = dt_node_new_map("m.yaml", 0, 0);
  assert_int_equal(dt_node_map_set(m, "pattern", dt_node_new_scalar("linear", "m.yaml", 0, 0)), 0);
  dtNode *sp1 = dt_doc_find_path(d, "sp1", &err);
  assert_int_equal(dt_node_map_set(sp1, "spacing_errors", m), 0);
  out = dt_doc_write_string(d);
  assert_non_null(strstr(out, "alpha: 0.25, spacing_errors: {pattern: linear}}\n"));
  assert_non_null(strstr(out, "# the load side\n"));
  d2 = load_ok(out);
  assert_true(node_equal(d->root, d2->root, 0));
  dt_doc_free(d2);
  free(out);
  dt_doc_free(d);
  /* With aliases the copies share text: written plainly, still equal. */
  d = load_ok("a: &A {J: 1}  # c\nb: *A\n");
  assert_int_equal(dt_doc_set_number(d, "b.J", 2, 0, &err), 0);
  out = dt_doc_write_string(d);
  assert_null(strstr(out, "# c"));
  d2 = load_ok(out);
  assert_true(node_equal(d->root, d2->root, 0));
  dt_doc_free(d2);
  free(out);
  dt_doc_free(d);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_error_format), cmocka_unit_test(test_parse_good),
      cmocka_unit_test(test_aliases),      cmocka_unit_test(test_syntax_errors),
      cmocka_unit_test(test_load_file),    cmocka_unit_test(test_node_api),
      cmocka_unit_test(test_did_you_mean), cmocka_unit_test(test_check_keys),
      cmocka_unit_test(test_int),          cmocka_unit_test(test_number_string),
      cmocka_unit_test(test_find_path),    cmocka_unit_test(test_set_path),
      cmocka_unit_test(test_write),        cmocka_unit_test(test_write_keeps_comments),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
