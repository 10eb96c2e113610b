/* Allocation-failure injection (issue 14 item 8): the library's malloc,
 * calloc, realloc and strdup are wrapped at link time
 * (-Wl,--wrap=..., tests/CMakeLists.txt) so that the k-th allocation fails,
 * for every k from 1 to the number a small model's load, compile and run
 * make.  Every k must end in a clean error (DT_ERR_MEMORY with a message) or
 * in the same result as without failure (an allocation that only speeds
 * things up, like a hash index, may fail silently); under ASan/LSan no
 * crash and no leak.  Allocations inside shared libraries (libyaml,
 * SUNDIALS, KLU, libc) are not wrapped: only dtsim's own paths are tested. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <math.h>

#include "analysis/dt_compare.h"
#include "core/dt_csv.h"
#include "models/dt_loader.h"
#include "models/dt_model_api.h"
#include "solver/dt_sim.h"

/* The injector's state: a test needs it global (the wrappers have no
 * context); the library itself has none. */
static long g_count, g_fail_at;

void *__real_malloc(size_t n);
void *__real_calloc(size_t k, size_t n);
void *__real_realloc(void *p, size_t n);
char *__real_strdup(const char *s);

static int fail_now(void) { return g_fail_at != 0 && ++g_count == g_fail_at; }
void *__wrap_malloc(size_t n) { return fail_now() ? NULL : __real_malloc(n); }
void *__wrap_calloc(size_t k, size_t n) { return fail_now() ? NULL : __real_calloc(k, n); }
void *__wrap_realloc(void *p, size_t n) { return fail_now() ? NULL : __real_realloc(p, n); }
char *__wrap_strdup(const char *s) { return fail_now() ? NULL : __real_strdup(s); }

#define DIR "test_alloc_fail_dir"

/* Every section and the element kinds with their own allocations: a spline
 * (G tables), a gear mesh, a clutch with an engagement signal, a table load,
 * sensors of each quantity, x- metadata, many inertias (a hashed map). */
static const char MODEL[] =
    "model: oom\n"
    "x-notes: {a: [1, 2]}\n"
    "inertias:\n"
    "  motor: {J: 0.02, speed: 10}\n"
    "  hub: {J: 0.01}\n"
    "  gear: {J: 0.03}\n"
    "  load: {J: 0.5}\n"
    "  i1: {J: 0.1}\n  i2: {J: 0.1}\n  i3: {J: 0.1}\n  i4: {J: 0.1}\n  i5: {J: 0.1}\n"
    "  i6: {J: 0.1}\n  i7: {J: 0.1}\n  i8: {J: 0.1}\n  i9: {J: 0.1}\n"
    "elements:\n"
    "  sp1: {type: spline, from: motor, to: hub, teeth: 6, k_tooth: 1.0e5, c: 1.0, backlash: 1.0e-3,\n"
    "        spacing_errors: {pattern: linear, alpha: 0.2}, G: exact}\n"
    "  m1: {type: gear_mesh, from: hub, to: gear, r_from: 0.02, r_to: 0.04, k: 1.0e7, c: 10, backlash: 1.0e-5}\n"
    "  cl: {type: clutch, from: gear, to: load, fn_max: 1000, mu: 0.3, cgeo: 0.1,\n"
    "       engage: {ramp: {height: 1, duration: 0.01}}}\n"
    "  drag: {type: damper, from: load, to: ground, c: 1.0}\n"
    "  s1: {type: shaft, from: load, to: i1, k: 1.0e4, c: 1}\n"
    "  s2: {type: shaft, from: i1, to: i2, k: 1.0e4, c: 1}\n"
    "  s3: {type: shaft, from: i2, to: i3, k: 1.0e4, c: 1}\n"
    "  s4: {type: shaft, from: i3, to: i4, k: 1.0e4, c: 1}\n"
    "  s5: {type: shaft, from: i4, to: i5, k: 1.0e4, c: 1}\n"
    "  s6: {type: shaft, from: i5, to: i6, k: 1.0e4, c: 1}\n"
    "  s7: {type: shaft, from: i6, to: i7, k: 1.0e4, c: 1}\n"
    "  s8: {type: shaft, from: i7, to: i8, k: 1.0e4, c: 1}\n"
    "  s9: {type: shaft, from: i8, to: i9, k: 1.0e4, c: 1}\n"
    "loads:\n"
    "  - {on: motor, torque: {mean: 5, harmonics: [{freq: 50, amp: 1}]}}\n"
    "  - {on: load, torque: {table: t.csv, column: tq}}\n"
    "sensors:\n"
    "  w: {quantity: speed, of: load}\n"
    "  t: {quantity: torque, of: sp1}\n"
    "  n: {quantity: teeth_in_contact, of: sp1}\n"
    "  mode: {quantity: mode, of: cl}\n"
    "simulation: {t_end: 0.004, dt_out: 0.001}\n";

/* Load, compile and run; 0 and the last row's values in last[], or the
 * error code (err filled). */
static int scenario(double *last, int *ncol, dtError *err) {
  dt_error_clear(err);
  const char *sets[] = {"m1.k=2e7", "simulation.rtol=1e-7"};
  dtModel *m = dt_model_load(DIR "/m.yaml", sets, 2, err);
  if (!m) return err->code;
  dtData *d = dt_data_new(m, err);
  dtResult res = {0};
  dtSimOptions opt = {0};
  int rc = d ? dt_simulate(m, d, &opt, &res, err) : err->code;
  if (rc == 0) {
    *ncol = res.ncol;
    memcpy(last, res.v + (size_t)(res.nrow - 1) * (size_t)res.ncol, (size_t)res.ncol * sizeof *last);
  }
  dt_result_free(&res);
  dt_data_free(d);
  dt_model_free(m);
  return rc;
}

static void test_every_allocation_fails_once(void **state) {
  (void)state;
  assert_int_equal(system("rm -rf " DIR " && mkdir " DIR), 0);
  FILE *f = fopen(DIR "/m.yaml", "w");
  assert_non_null(f);
  fputs(MODEL, f);
  fclose(f);
  f = fopen(DIR "/t.csv", "w");
  assert_non_null(f);
  fputs("time,tq\n0,-1\n0.002,-2\n1,-2\n", f);
  fclose(f);
  double ref[16], got[16];
  int nref = 0, n = 0;
  dtError err;
  g_count = 0;
  g_fail_at = -1; /* count only */
  if (scenario(ref, &nref, &err)) fail_msg("the model does not run: %s", err.msg);
  long total = g_count;
  assert_true(total > 100);
  long failed = 0, silent = 0, bad = 0;
  for (long k = 1; k <= total + 1; k++) {
    g_count = 0;
    g_fail_at = k;
    int rc = scenario(got, &n, &err);
    g_fail_at = 0;
    const char *why = NULL;
    if (rc) {
      failed++;
      if (rc != DT_ERR_MEMORY || err.code != DT_ERR_MEMORY || !strstr(err.msg, "out of memory"))
        why = "not reported as out of memory";
    } else {
      silent++;
      int same = n == nref;
      for (int c = 0; same && c < n; c++) same = got[c] == ref[c];
      if (!same) why = "absorbed, but the result changed";
    }
    if (why && bad++ < 40)
      print_error("allocation %ld of %ld: %s (code %d: '%s')\n", k, total, why, rc, err.msg);
  }
  if (bad) fail_msg("%ld of %ld allocation failures handled wrongly", bad, total);
  print_message("%ld allocations: %ld failures reported as out of memory, %ld absorbed (same result)\n",
                total, failed, silent);
  assert_true(failed > total / 2);
}

/* Issue 14 item 8: dt_compare_plot with each of its allocations failing
 * (main freed xs[nv]/ys[nv] twice when one of them failed: ASan reports the
 * double free). */
static void test_compare_plot_out_of_memory(void **state) {
  (void)state;
  assert_int_equal(system("rm -rf " DIR "c && mkdir " DIR "c"), 0);
  FILE *f = fopen(DIR "c/m.yaml", "w");
  assert_non_null(f);
  fputs(
      "inertias: {a: {J: 0.01}, b: {J: 0.02}}\n"
      "elements:\n"
      "  sp: {type: spline, from: a, to: b, teeth: 4, k_tooth: 1.0e5, c: 1, backlash: 1.0e-3, G: exact}\n"
      "  d: {type: damper, from: b, to: ground, c: 0.1}\n"
      "loads: [{on: a, torque: {mean: 1, harmonics: [{freq: 40, amp: 2}]}}]\n"
      "sensors: {w: {quantity: speed, of: b}}\n"
      "simulation: {t_end: 0.05, dt_out: 0.001}\n",
      f);
  fclose(f);
  dtCompareOptions o = {.nassume = 2, .assume = {DT_G_RIGID_A, DT_G_EXACT_A}, .steady_from = NAN};
  dtCompare c;
  memset(&c, 0, sizeof c);
  dtError err;
  dt_error_clear(&err);
  if (dt_compare_run(DIR "c/m.yaml", &o, &c, &err)) fail_msg("compare: %s", err.msg);
  int nfiles = 0;
  g_count = 0;
  g_fail_at = -1;
  assert_int_equal(dt_compare_plot(&c, DIR "c/plots", &nfiles, &err), 0);
  long total = g_count;
  assert_true(total >= 4 && nfiles > 0);
  for (long k = 1; k <= total; k++) {
    g_count = 0;
    g_fail_at = k;
    dt_error_clear(&err);
    int rc = dt_compare_plot(&c, DIR "c/plots", &nfiles, &err);
    g_fail_at = 0;
    if (rc && (rc != DT_ERR_MEMORY || !strstr(err.msg, "out of memory")))
      fail_msg("plot allocation %ld of %ld: code %d '%s'", k, total, rc, err.msg);
  }
  dt_compare_free(&c);
}

int main(void) {
  const struct CMUnitTest tests[] = {cmocka_unit_test(test_every_allocation_fails_once),
                                     cmocka_unit_test(test_compare_plot_out_of_memory)};
  return cmocka_run_group_tests(tests, NULL, NULL);
}
