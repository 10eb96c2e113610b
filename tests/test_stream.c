/* Streaming and bounded work of dt_simulate (solver/dt_sim.c, dt_run.c,
 * dt_init.c): rows handed to a row sink as they are computed, identical to
 * the rows kept in memory and to the analytic solution, with a dtResult that
 * stays empty (memory does not grow with the rows); a sink or progress
 * callback that stops the run; the wall-clock limit; what cannot finish
 * refused before any row (t_end / max_step beyond the step cap, an initial
 * speed whose products overflow); a Jacobian that overflows and a stalled
 * integration ended at once with the element named; no nan in messages. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#define DT_TEST_NAME "test_stream.yaml"
#include "tests/dt_test_util.h"

#include <malloc.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/dt_model.h"
#include "models/dt_loader.h"
#include "solver/dt_sim.h"

/* J theta'' = -k theta, theta(0) = 0, w(0) = w0: w = w0 cos(omega t),
 * omega = sqrt(k / J) = 20 rad/s. */
static const char *osc_yaml =
    "inertias: {a: {J: 0.25}}\n"
    "elements: {s: {type: shaft, from: a, to: ground, k: 100.0}}\n"
    "sensors: {w: {quantity: speed, of: a}, T: {quantity: torque, of: s}}\n"
    "simulation: {t_end: 2.0, dt_out: 1.0e-3, rtol: 1.0e-10, atol: 1.0e-12}\n"
    "initial: {speed: 3.0}\n";

/* A sink that copies the rows into a buffer it owns and can stop. */
typedef struct Sink {
  double *v;
  long n, cap, stop_at; /* stop_at > 0: return 1 at that row */
  int ncol;
  size_t heap_at_100, heap_last; /* heap in use at row 100 and at the last row */
} Sink;

static int sink_row(void *ctx, const double *row, int ncol) {
  Sink *s = ctx;
  if (s->n == s->cap) {
    s->cap = s->cap ? 2 * s->cap : 4096;
    s->v = realloc(s->v, (size_t)s->cap * (size_t)ncol * sizeof *s->v);
    assert_non_null(s->v);
  }
  memcpy(s->v + (size_t)s->n * (size_t)ncol, row, (size_t)ncol * sizeof *row);
  s->ncol = ncol;
  s->n++;
  /* the library's heap, without the sink's own buffer */
  size_t inuse = mallinfo2().uordblks - (size_t)s->cap * (size_t)ncol * sizeof *s->v;
  if (s->n == 100) s->heap_at_100 = inuse;
  s->heap_last = inuse;
  return s->stop_at > 0 && s->n >= s->stop_at;
}

static int simulate(const dtModel *m, const dtSimOptions *o, dtResult *r, dtError *err) {
  dtData *d = dt_data_new(m, err);
  assert_non_null(d);
  dt_error_clear(err);
  int rc = dt_simulate(m, d, o, r, err);
  dt_data_free(d);
  return rc;
}

static dtModel *load_example(const char *rel, const char *set) {
  char path[1024];
  snprintf(path, sizeof path, "%s/%s", DT_SOURCE_DIR, rel);
  const char *sets[1] = {set};
  dtError err;
  dt_error_clear(&err);
  dtModel *m = dt_model_load(path, sets, set ? 1 : 0, &err);
  if (!m) fail_msg("cannot load %s: %s", path, err.msg);
  return m;
}

/* ------------------------------------------------------------ row sink */

static void test_sink_rows_match_memory_and_physics(void **state) {
  (void)state;
  dtModel *m = compile_yaml(osc_yaml);
  dtError err;
  dtResult mem, str;
  assert_int_equal(simulate(m, NULL, &mem, &err), 0);
  Sink s = {0};
  dtSimOptions o = {.row = sink_row, .row_ctx = &s};
  assert_int_equal(simulate(m, &o, &str, &err), 0);
  /* the dtResult stays empty: the rows went to the sink only */
  assert_int_equal(str.complete, 1);
  assert_null(str.v);
  assert_int_equal(str.cap, 0);
  assert_int_equal(str.nrow, 2001);
  assert_int_equal(dt_sim_rows(m, NULL), 2001);
  assert_int_equal(s.n, 2001);
  assert_int_equal(s.ncol, 3);
  assert_int_equal(mem.nrow, s.n);
  assert_memory_equal(mem.v, s.v, (size_t)s.n * 3 * sizeof(double));
  double maxerr = 0;
  for (long i = 0; i < s.n; i++) {
    double t = s.v[3 * i], w = s.v[3 * i + 1], T = s.v[3 * i + 2];
    assert_float_equal(t, (double)i * 1e-3, 1e-12);
    maxerr = fmax(maxerr, fabs(w - 3.0 * cos(20.0 * t)));
    /* shaft torque k theta on `to` (ground) = k (w0/omega) sin(omega t) */
    assert_float_equal(T, 100.0 * 0.15 * sin(20.0 * t), 1e-5);
  }
  assert_true(maxerr < 1e-6);
  /* memory does not grow with the rows (glibc's heap; 0 under ASan) */
  assert_true(s.heap_last <= s.heap_at_100 + 4096);
  free(s.v);
  dt_result_free(&mem);
  dt_model_free(m);
}

static void test_sink_stops_after_n_rows(void **state) {
  (void)state;
  dtModel *m = compile_yaml(osc_yaml);
  dtError err;
  dtResult r;
  Sink s = {.stop_at = 10};
  dtSimOptions o = {.row = sink_row, .row_ctx = &s};
  assert_int_equal(simulate(m, &o, &r, &err), DT_ERR_STOPPED);
  assert_int_equal(err.code, DT_ERR_STOPPED);
  assert_int_equal(s.n, 10);
  assert_int_equal(r.nrow, 10);
  assert_int_equal(r.complete, 0);
  assert_null(r.v);
  assert_float_equal(r.t_fail, 9e-3, 1e-15);
  assert_string_equal(err.msg, "stopped by the caller at t = 0.009 s after 10 rows");
  free(s.v);
  dt_model_free(m);
}

/* ------------------------------------------------------------ progress */

typedef struct Prog {
  int calls, stop_at;
  double last_t, t_end;
  long last_rows;
  int backwards;
} Prog;

static int on_progress(void *ctx, const dtProgress *p) {
  Prog *g = ctx;
  g->calls++;
  if (p->t < g->last_t || p->rows < g->last_rows || p->t > p->t_end || p->wall_s < 0) g->backwards = 1;
  g->last_t = p->t;
  g->last_rows = p->rows;
  g->t_end = p->t_end;
  return g->stop_at > 0 && g->calls >= g->stop_at;
}

static void test_progress_reports_and_stops(void **state) {
  (void)state;
  dtModel *m = compile_yaml(osc_yaml);
  dtError err;
  dtResult r;
  Prog g = {0};
  /* every check (16 steps): no dependence on the machine's speed */
  dtSimOptions o = {.progress = on_progress, .progress_ctx = &g, .progress_s = 1e-12};
  assert_int_equal(simulate(m, &o, &r, &err), 0);
  assert_true(g.calls > 3);
  assert_false(g.backwards);
  assert_float_equal(g.t_end, 2.0, 0.0);
  dt_result_free(&r);
  Prog h = {.stop_at = 3};
  o.progress_ctx = &h;
  assert_int_equal(simulate(m, &o, &r, &err), DT_ERR_STOPPED);
  assert_int_equal(h.calls, 3);
  assert_int_equal(r.complete, 0);
  assert_true(r.nrow >= 1 && r.nrow < 2001);
  assert_non_null(strstr(err.msg, "stopped by the caller at t = "));
  dt_result_free(&r);
  dt_model_free(m);
}

/* ------------------------------------------------------------ wall clock */

static void test_wall_limit_ends_like_a_solver_failure(void **state) {
  (void)state;
  dtModel *m = compile_yaml(osc_yaml);
  dtError err;
  dtResult r;
  dtSimOptions o = {.max_wall_s = 1e-9};
  assert_int_equal(simulate(m, &o, &r, &err), DT_ERR_SOLVER);
  assert_int_equal(r.wall_limit, 1);
  assert_int_equal(r.complete, 0);
  assert_true(r.nrow >= 1); /* rows kept */
  assert_non_null(strstr(err.msg, "wall-clock limit of 1e-09 s reached at t = "));
  dt_result_free(&r);
  dt_model_free(m);
  /* simulation.max_wall_s in the model; the option overrides it */
  dtDoc *doc = parse_yaml(osc_yaml);
  set_path(doc, "simulation.max_wall_s", "1e-9");
  m = compile_doc(doc);
  assert_float_equal(m->sim.max_wall_s, 1e-9, 0.0);
  assert_int_equal(simulate(m, NULL, &r, &err), DT_ERR_SOLVER);
  assert_int_equal(r.wall_limit, 1);
  dt_result_free(&r);
  o.max_wall_s = 1000;
  assert_int_equal(simulate(m, &o, &r, &err), 0);
  assert_int_equal(r.wall_limit, 0);
  assert_int_equal(r.nrow, 2001);
  dt_result_free(&r);
  dt_model_free(m);
  dt_doc_free(doc);
}

/* ------------------------------------------------------------ refused up front */

static void test_refused_before_any_row(void **state) {
  (void)state;
  dtError err;
  dtResult r;
  Sink s = {0};
  dtSimOptions o = {.row = sink_row, .row_ctx = &s};
  /* an initial speed whose angle over t_end overflows */
  dtDoc *doc = parse_yaml(osc_yaml);
  set_path(doc, "initial.speed", "1e308");
  dtModel *m = compile_doc(doc);
  assert_int_equal(simulate(m, &o, &r, &err), DT_ERR_INPUT);
  assert_string_equal(err.msg,
                      "initial state: inertia 'a' at 1e+308 rad/s cannot be simulated: the angle it reaches "
                      "by t_end (|speed| x t_end) overflows the range of doubles (1.8e308); give a smaller "
                      "initial speed");
  assert_int_equal(s.n, 0);
  dt_model_free(m);
  /* 1e160 rad/s: the angle is a number, J w^2 is not */
  set_path(doc, "initial.speed", "1e160");
  m = compile_doc(doc);
  assert_int_equal(simulate(m, &o, &r, &err), DT_ERR_INPUT);
  assert_non_null(strstr(err.msg, "its kinetic energy J speed^2 overflows"));
  dt_model_free(m);
  /* t_end from the options beyond what max_step allows within the step cap */
  set_path(doc, "initial.speed", "3");
  set_path(doc, "simulation.max_step", "1e-7");
  m = compile_doc(doc);
  o.t_end = 100.0;
  assert_int_equal(simulate(m, &o, &r, &err), DT_ERR_INPUT);
  assert_string_equal(err.msg,
                      "t_end / max_step = 1e+09 steps is beyond the solver's cap of 100000000 steps: "
                      "max_step must be >= 1e-06 s for t_end = 100 s");
  assert_int_equal(s.n, 0);
  dt_model_free(m);
  /* the loader refuses the same in the model file, at the key */
  set_path(doc, "simulation.max_step", "5.0e-324");
  dt_error_clear(&err);
  assert_null(dt_model_compile(doc, &err));
  assert_int_equal(err.code, DT_ERR_INPUT);
  assert_string_equal(err.msg,
                      "'simulation': t_end/max_step = inf steps is beyond the solver's cap of 100000000 "
                      "steps: 'max_step' must be 0 (none) or >= 2e-08 s");
  set_path(doc, "simulation.max_step", "0");
  set_path(doc, "simulation.max_wall_s", "-1");
  dt_error_clear(&err);
  assert_null(dt_model_compile(doc, &err));
  assert_string_equal(err.msg, "'simulation': 'max_wall_s' must be >= 0, got -1");
  dt_doc_free(doc);
  free(s.v);
}

/* ------------------------------------------------------------ ended at once */

static void test_overflowing_jacobian_names_the_element(void **state) {
  (void)state;
  dtModel *m = load_example("examples/gearbox.yaml", "sp1.k_tooth=1e308");
  dtError err;
  dtResult r;
  Sink s = {0};
  dtSimOptions o = {.row = sink_row, .row_ctx = &s};
  assert_int_equal(simulate(m, &o, &r, &err), DT_ERR_SOLVER);
  assert_string_equal(err.element, "sp1");
  assert_non_null(strstr(err.msg, "(Jacobian not finite): element 'sp1' (spline): its torque slope (1e+308)"));
  assert_true(r.t_fail > 0 && r.t_fail < 1e-3);
  assert_int_equal(r.nrow, s.n);
  assert_true(s.n >= 1);
  free(s.v);
  dt_model_free(m);
}

static void test_stall_is_a_solver_failure(void **state) {
  (void)state;
  /* finite but absurd: the steps shrink to the round-off of t at the
   * spline's first contact */
  dtModel *m = load_example("examples/gearbox.yaml", "sp1.k_tooth=1e50");
  dtError err;
  dtResult r;
  assert_int_equal(simulate(m, NULL, &r, &err), DT_ERR_SOLVER);
  assert_non_null(strstr(err.msg, "solver stalled at t = 0.000484"));
  assert_non_null(strstr(err.msg, "; the stiffest element is 'sp1' (spline): time scale 2.24e-27 s"));
  assert_int_equal(r.complete, 0);
  assert_int_equal(r.nrow, 3); /* t = 0, 2e-4, 4e-4 */
  dt_result_free(&r);
  dt_model_free(m);
}

static void test_failure_message_has_no_nan(void **state) {
  (void)state;
  /* 1e300 N.m on 1e-10 kg.m2 at t = 0.05 s: the acceleration overflows */
  dtModel *m = load_example("tests/cli/solver_fail.yaml", NULL);
  dtError err;
  dtResult r;
  assert_int_equal(simulate(m, NULL, &r, &err), DT_ERR_SOLVER);
  assert_null(strstr(err.msg, "nan"));
  assert_string_equal(err.msg,
                      "solver failure at t = 0.05 s (CV_CONV_FAILURE): element 's1' (shaft) was changing "
                      "fastest (|dT/dt| is not finite: the speed of inertia 'a' overflows)");
  assert_int_equal(r.nrow, 51);
  dt_result_free(&r);
  dt_model_free(m);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_sink_rows_match_memory_and_physics),
      cmocka_unit_test(test_sink_stops_after_n_rows),
      cmocka_unit_test(test_progress_reports_and_stops),
      cmocka_unit_test(test_wall_limit_ends_like_a_solver_failure),
      cmocka_unit_test(test_refused_before_any_row),
      cmocka_unit_test(test_overflowing_jacobian_names_the_element),
      cmocka_unit_test(test_stall_is_a_solver_failure),
      cmocka_unit_test(test_failure_message_has_no_nan),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
