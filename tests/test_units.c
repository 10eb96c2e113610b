/* Tests for core/dt_units.c: "<number> <unit>" to SI with UDUNITS-2. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "core/dt_units.h"

static const double PI = 3.14159265358979323846;

/* |a - b| <= rel * |b| (or an absolute 1e-300 when b is 0). */
static void assert_close(double a, double b, double rel) {
  double tol = fabs(b) * rel;
  if (tol == 0) tol = 1e-300;
  if (!(fabs(a - b) <= tol)) fail_msg("%.17g != %.17g (rel %g)", a, b, rel);
}

static double conv(dtUnits *u, const char *text, const char *si) {
  dtError err;
  double v = NAN;
  dt_error_clear(&err);
  if (dt_units_parse(u, text, si, &v, &err) != 0) fail_msg("'%s' -> %s failed: %s", text, si, err.msg);
  return v;
}

static void test_conversions(void **state) {
  (void)state;
  dtUnits *u = dt_units_new();
  assert_non_null(u);
  /* rpm is rotation/minute, rotation = 2 pi rad, rad dimensionless. */
  double w = conv(u, "1500 rpm", "rad/s");
  assert_close(w, 1500 * 2 * PI / 60, 1e-14);
  assert_close(w, 157.07963267948966, 1e-14);
  assert_close(conv(u, "1500rpm", "rad/s"), 157.07963267948966, 1e-14);
  assert_close(conv(u, "  -60 rpm  ", "rad/s"), -2 * PI, 1e-14);
  assert_close(conv(u, "0.2 mrad", "rad"), 2e-4, 1e-14);
  assert_close(conv(u, "4e5 N.m/rad", "N.m/rad"), 4e5, 1e-14);
  assert_close(conv(u, "1.5e4 N.m/rad", "N.m/rad"), 1.5e4, 1e-14);
  assert_close(conv(u, "100 N.mm/mrad", "N.m/rad"), 100, 1e-14);
  assert_close(conv(u, "2 kg.m2", "kg.m2"), 2, 1e-14);
  assert_close(conv(u, "2 g.cm2", "kg.m2"), 2e-7, 1e-14);
  assert_close(conv(u, "0.5 kN.m", "N.m"), 500, 1e-14);
  assert_close(conv(u, "1 N\xc2\xb7m", "N.m"), 1, 1e-14); /* UTF-8 middle dot */
  assert_close(conv(u, "60 Hz", "Hz"), 60, 1e-14);
  assert_close(conv(u, "3 mm", "m"), 3e-3, 1e-14);
  assert_close(conv(u, "5 ms", "s"), 5e-3, 1e-14);
  assert_close(conv(u, "2 N/mm", "N/m"), 2000, 1e-14);
  assert_close(conv(u, "3 N.m.s/rad", "N.m.s/rad"), 3, 1e-14);
  assert_close(conv(u, "180 arc_degree", "rad"), PI, 1e-14);
  /* Plain numbers are SI and unchanged (exactly). */
  assert_true(conv(u, "2.5", "rad/s") == 2.5);
  assert_true(conv(u, "-1e-3", "m") == -1e-3);
  assert_true(conv(u, "157", "rad/s") == 157.0);
  dt_units_free(u);
  dt_units_free(NULL);
}

static void test_nodes(void **state) {
  (void)state;
  static const char model[] =
      "elements:\n"
      "  sp1:\n"
      "    k: 3 mm\n"       /* 3: value at column 8 */
      "    c: 3 xyz\n"      /* 4 */
      "    w: '1500 rpm'\n" /* 5 */
      "    t: 0.25\n"       /* 6 */
      "    m: {a: 1}\n"     /* 7 */
      "    s: abc\n"        /* 8 */
      "    e:\n"            /* 9 */
      "    r: [1]\n"        /* 10 */
      "    i: inf rpm\n";   /* 11 */
  dtError err;
  char buf[1200];
  dtDoc *d = dt_doc_load_string(model, "m.yaml", NULL, &err);
  assert_non_null(d);
  dtNode *sp1 = dt_node_get(dt_node_get(d->root, "elements"), "sp1");
  dtUnits *u = dt_units_new();
  double v = -1;

  assert_int_equal(dt_units_value(u, dt_node_get(sp1, "k"), "N.m/rad", &v, "'k'", "sp1", &err), DT_ERR_INPUT);
  assert_string_equal(dt_error_format(&err, buf, sizeof buf),
                      "m.yaml:3:8: 'k' has unit 'mm', which is not convertible to 'N.m/rad'");
  assert_int_equal(err.line, 3);
  assert_int_equal(err.column, 8);
  assert_string_equal(err.element, "sp1");
  assert_true(v == -1);
  /* A bare name is quoted the same way. */
  dt_units_value(u, dt_node_get(sp1, "k"), "rad/s", &v, "k", "sp1", &err);
  assert_string_equal(err.msg, "'k' has unit 'mm', which is not convertible to 'rad/s'");

  dt_units_value(u, dt_node_get(sp1, "c"), "N.m.s/rad", &v, "'c'", "sp1", &err);
  assert_string_equal(dt_error_format(&err, buf, sizeof buf),
                      "m.yaml:4:8: 'c': unknown unit 'xyz' in '3 xyz'");

  assert_int_equal(dt_units_value(u, dt_node_get(sp1, "w"), "rad/s", &v, "'w'", "sp1", &err), 0);
  assert_close(v, 157.07963267948966, 1e-14);
  assert_int_equal(dt_units_value(u, dt_node_get(sp1, "t"), "s", &v, "'t'", "sp1", &err), 0);
  assert_true(v == 0.25);

  dt_units_value(u, dt_node_get(sp1, "m"), "s", &v, "'m'", "sp1", &err);
  assert_string_equal(dt_error_format(&err, buf, sizeof buf), "m.yaml:7:8: 'm' must be a number, got a map");
  dt_units_value(u, dt_node_get(sp1, "r"), "s", &v, "'r'", "sp1", &err);
  assert_string_equal(err.msg, "'r' must be a number, got a sequence");
  dt_units_value(u, dt_node_get(sp1, "s"), "s", &v, "'s'", "sp1", &err);
  assert_string_equal(dt_error_format(&err, buf, sizeof buf), "m.yaml:8:8: 's' must be a number, got 'abc'");
  dt_units_value(u, dt_node_get(sp1, "e"), "s", &v, "'e'", "sp1", &err);
  assert_string_equal(err.msg, "'e' must be a number, got an empty value");
  dt_units_value(u, dt_node_get(sp1, "i"), "rad/s", &v, "'i'", "sp1", &err);
  assert_string_equal(err.msg, "'i' must be a number, got 'inf rpm'");
  dt_units_value(u, NULL, "s", &v, "'t_end'", NULL, &err);
  assert_string_equal(dt_error_format(&err, buf, sizeof buf), "missing 't_end'");

  /* Without a context plain numbers still work; unit strings do not. */
  assert_int_equal(dt_units_value(NULL, dt_node_get(sp1, "t"), "s", &v, "'t'", "sp1", &err), 0);
  assert_true(v == 0.25);
  assert_int_equal(dt_units_value(NULL, dt_node_get(sp1, "w"), "rad/s", &v, "'w'", "sp1", &err),
                   DT_ERR_INPUT);
  assert_string_equal(err.msg, "'w': units are not allowed here, got '1500 rpm'");
  dt_units_free(u);
  dt_doc_free(d);
}

static void test_parse_errors(void **state) {
  (void)state;
  dtUnits *u = dt_units_new();
  dtError err;
  char buf[1200];
  double v = -1;
  assert_int_equal(dt_units_parse(u, "3 mm", "rad/s", &v, &err), DT_ERR_INPUT);
  assert_string_equal(dt_error_format(&err, buf, sizeof buf),
                      "value has unit 'mm', which is not convertible to 'rad/s'");
  assert_int_equal(err.line, 0);
  assert_string_equal(err.file, "");
  assert_int_equal(dt_units_parse(u, "1 kg", "N.m/rad", &v, &err), DT_ERR_INPUT);
  assert_string_equal(err.msg, "value has unit 'kg', which is not convertible to 'N.m/rad'");
  assert_int_equal(dt_units_parse(u, "3 furlongz", "m", &v, &err), DT_ERR_INPUT);
  assert_string_equal(err.msg, "value: unknown unit 'furlongz' in '3 furlongz'");
  assert_int_equal(dt_units_parse(u, "rpm", "rad/s", &v, &err), DT_ERR_INPUT);
  assert_string_equal(err.msg, "value must be a number, got 'rpm'");
  assert_int_equal(dt_units_parse(u, "", "rad/s", &v, &err), DT_ERR_INPUT);
  assert_string_equal(err.msg, "value must be a number, got ''");
  assert_int_equal(dt_units_parse(u, "1e999", "m", &v, &err), DT_ERR_INPUT);
  assert_string_equal(err.msg, "value must be a number, got '1e999' (out of range)");
  assert_int_equal(dt_units_parse(u, "2.5.3 rad", "rad", &v, &err), DT_ERR_INPUT);
  assert_string_equal(err.msg, "value must be a number, got '2.5.3 rad'");
  assert_int_equal(dt_units_parse(u, "1 2", "rad", &v, &err), DT_ERR_INPUT);
  assert_string_equal(err.msg, "value must be a number, got '1 2'");
  assert_int_equal(dt_units_parse(u, "0x10 m", "m", &v, &err), DT_ERR_INPUT);
  assert_string_equal(err.msg, "value: unknown unit 'x10 m' in '0x10 m'");
  assert_int_equal(dt_units_parse(u, "nan", "m", &v, &err), DT_ERR_INPUT);
  assert_string_equal(err.msg, "value must be a number, got 'nan'");
  assert_int_equal(dt_units_parse(u, "1 m", "not_a_unit", &v, &err), DT_ERR_INPUT);
  assert_string_equal(err.msg, "value: internal error: bad SI unit 'not_a_unit'");
  assert_true(v == -1);
  dt_units_free(u);

  /* A context that never sees a unit never loads the database. */
  u = dt_units_new();
  assert_int_equal(dt_units_parse(u, "42", "m", &v, &err), 0);
  assert_true(v == 42);
  dt_units_free(u);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_conversions),
      cmocka_unit_test(test_nodes),
      cmocka_unit_test(test_parse_errors),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
