/* dtsim tests: studies on the closed-form spin-up w(t) = T/c (1 - exp(-c t / J)):
 * every sample's metric against the formula with its drawn J, the same file
 * with 1 and 3 threads, a cancelled study resumed equal to an uninterrupted
 * one, a refused sample recorded with its error while the study goes on,
 * Saltelli rows, a modal-margin check per sample on threads against the
 * two-inertia frequency, and the bad-input classes of a study file. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <cmocka.h>

#include "analysis/dt_study.h"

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
    "simulation: {t_end: 0.5, dt_out: 0.01, rtol: 1.0e-10, atol: 1.0e-12}\n"
    "checks:\n"
    "  fast: {signal: w, stat: max, above: 14}\n";

static char dir[256], model[400];

static const char *path_of(const char *name) {
  static char p[32][600];
  static int k;
  char *r = p[k++ % 32];
  snprintf(r, 600, "%s/%s", dir, name);
  return r;
}

static const char *write_file(const char *name, const char *text) {
  const char *p = path_of(name);
  FILE *f = fopen(p, "w");
  assert_non_null(f);
  fputs(text, f);
  fclose(f);
  return p;
}

static char *slurp(const char *path) {
  FILE *f = fopen(path, "rb");
  assert_non_null(f);
  fseek(f, 0, SEEK_END);
  long n = ftell(f);
  fseek(f, 0, SEEK_SET);
  char *b = calloc((size_t)n + 1, 1);
  assert_int_equal(fread(b, 1, (size_t)n, f), n);
  fclose(f);
  return b;
}

static const char *study_yaml =
    "samples: 12\n"
    "seed: 3\n"
    "sampling: latin_hypercube\n"
    "parameters:\n"
    "  motor.J: {dist: uniform, lo: 0.008, hi: 0.016}\n"
    "  loads.0.torque: {dist: truncated_normal, mean: 1.2, sd: 0.02, lo: 1.17, hi: 1.23}\n"
    "metrics:\n"
    "  w_end: {signal: w, stat: max}\n";

static void run_study(const char *sp, const char *out, int threads, int resume, int (*cancel)(void *),
                      void *ctx, dtStudy *s, dtStudyRows *rows) {
  dtError err;
  dt_error_clear(&err);
  if (dt_study_load(model, sp, s, &err))
    fail_msg("study: %s:%d:%d: %s", err.file, err.line, err.column, err.msg);
  dtStudyRunOptions o = {.nthreads = threads, .resume = resume, .cancel = cancel, .cancel_ctx = ctx};
  if (dt_study_run(s, out, &o, rows, &err)) fail_msg("run: %s", err.msg);
}

static void test_closed_form(void **state) {
  (void)state;
  const char *sp = write_file("s.yaml", study_yaml);
  dtStudy s;
  dtStudyRows rows;
  run_study(sp, path_of("r1.csv"), 1, 0, NULL, NULL, &s, &rows);
  assert_int_equal(s.nrow, 12);
  assert_int_equal(rows.ndone, 12);
  assert_int_equal(rows.nfailed, 0);
  /* columns: J, T, fast, w_end, fast.pass */
  assert_int_equal(s.ncol, 5);
  for (long i = 0; i < rows.n; i++) {
    const double *v = rows.v + i * s.ncol;
    double J = v[0], T = v[1];
    assert_true(J >= 0.008 && J <= 0.016 && T >= 1.17 && T <= 1.23);
    double w = T / 0.06 * (1 - exp(-0.06 * 0.5 / J));
    assert_float_equal(v[2], w, 1e-6 * w);
    assert_float_equal(v[3], w, 1e-6 * w);
    assert_float_equal(v[4], w >= 14 ? 1 : 0, 0);
  }
  dtStudySummary sum;
  dtError err;
  assert_int_equal(dt_study_summarize(&s, &rows, &sum, &err), 0);
  /* w_end falls with J, which dominates the spread */
  assert_true(sum.ix[0].rho < -0.8);
  /* results: the model's check first, then the study's metric */
  assert_true(sum.st[0].is_check && sum.st[0].npass + sum.st[0].nfail == 12);
  assert_false(sum.st[1].is_check);
  assert_true(sum.st[1].p5 <= sum.st[1].p50 && sum.st[1].p50 <= sum.st[1].p95 &&
              sum.st[1].p95 <= sum.st[1].p99);
  assert_int_equal(dt_study_write_json(&s, &sum, path_of("s.json"), &err), 0);
  dt_study_summary_free(&sum);
  dt_study_rows_free(&rows);
  dt_study_free(&s);
  /* three threads: the same file, byte for byte */
  run_study(sp, path_of("r3.csv"), 3, 0, NULL, NULL, &s, &rows);
  char *a = slurp(path_of("r1.csv")), *b = slurp(path_of("r3.csv"));
  assert_string_equal(a, b);
  free(a);
  free(b);
  dt_study_rows_free(&rows);
  dt_study_free(&s);
}

static int stop_after(void *ctx) {
  int *n = ctx;
  return (*n)-- <= 0;
}

static void test_resume(void **state) {
  (void)state;
  const char *sp = write_file("s.yaml", study_yaml);
  dtStudy s;
  dtStudyRows rows;
  int left = 5;
  run_study(sp, path_of("part.csv"), 2, 0, stop_after, &left, &s, &rows);
  assert_true(rows.stopped);
  assert_true(rows.ndone >= 5 && rows.ndone < 12);
  long first = rows.ndone;
  dt_study_rows_free(&rows);
  dt_study_free(&s);
  /* a torn line, as a kill -9 in the middle of a write leaves */
  FILE *f = fopen(path_of("part.csv"), "a");
  fputs("7,ok,\"\",0.01", f);
  fclose(f);
  run_study(sp, path_of("part.csv"), 2, 1, NULL, NULL, &s, &rows);
  assert_int_equal(rows.ndone, 12);
  assert_false(rows.stopped);
  dt_study_rows_free(&rows);
  dt_study_free(&s);
  run_study(sp, path_of("whole.csv"), 1, 0, NULL, NULL, &s, &rows);
  dt_study_rows_free(&rows);
  dt_study_free(&s);
  char *a = slurp(path_of("part.csv")), *b = slurp(path_of("whole.csv"));
  assert_string_equal(a, b);
  free(a);
  free(b);
  (void)first;
  /* a results file of another study is refused */
  const char *other = write_file("o.yaml",
                                 "samples: 5\nparameters:\n  motor.J: {dist: list, values: [0.01, 0.02]}\n"
                                 "metrics:\n  w_end: {signal: w, stat: max}\n");
  dtError err;
  assert_int_equal(dt_study_load(model, other, &s, &err), 0);
  dtStudyRunOptions o = {.nthreads = 1, .resume = 1};
  assert_int_equal(dt_study_run(&s, path_of("whole.csv"), &o, &rows, &err), DT_ERR_INPUT);
  assert_non_null(strstr(err.msg, "not of this study"));
  dt_study_rows_free(&rows);
  dt_study_free(&s);
}

/* J = -1 is refused by the model: that sample is a row with the error */
static void test_failed_sample(void **state) {
  (void)state;
  const char *sp =
      write_file("f.yaml",
                 "samples: 20\nseed: 1\nparameters:\n  motor.J: {dist: list, values: [0.01, -1]}\n"
                 "metrics:\n  w_end: {signal: w, stat: max}\n");
  dtStudy s;
  dtStudyRows rows;
  run_study(sp, path_of("f.csv"), 2, 0, NULL, NULL, &s, &rows);
  assert_int_equal(rows.ndone, 20);
  assert_true(rows.nfailed > 0 && rows.nfailed < 20);
  char *txt = slurp(path_of("f.csv"));
  assert_non_null(strstr(txt, ",failed,\""));
  assert_non_null(strstr(txt, "'J' must be > 0"));
  free(txt);
  for (long i = 0; i < rows.n; i++) assert_int_equal(rows.status[i], rows.v[i * s.ncol] < 0 ? 1 : 0);
  dt_study_rows_free(&rows);
  dt_study_free(&s);
}

static void test_saltelli_rows(void **state) {
  (void)state;
  const char *sp =
      write_file("sa.yaml",
                 "samples: 8\nseed: 2\nsampling: sobol\nsensitivity: {sobol: true, bootstrap: 20}\n"
                 "checks: false\nparameters:\n  motor.J: {dist: uniform, lo: 0.008, hi: 0.016}\n"
                 "  drag.c: {dist: normal, mean: 0.06, sd: 0.001}\n"
                 "metrics:\n  w_end: {signal: w, stat: max}\n");
  dtStudy s;
  dtError err;
  assert_int_equal(dt_study_load(model, sp, &s, &err), 0);
  assert_int_equal(s.nrow, 8 * (2 + 2));
  /* base sample j: rows 4j..4j+3 are A, B, AB_J, AB_c; AB_J takes J from
   * B and c from A, AB_c the other way round */
  int differ = 0;
  for (int j = 0; j < 8; j++) {
    double a[2], b[2], ab0[2], ab1[2];
    dt_study_inputs(&s, 4 * j, a);
    dt_study_inputs(&s, 4 * j + 1, b);
    dt_study_inputs(&s, 4 * j + 2, ab0);
    dt_study_inputs(&s, 4 * j + 3, ab1);
    assert_float_equal(ab0[0], b[0], 0);
    assert_float_equal(ab0[1], a[1], 0);
    assert_float_equal(ab1[0], a[0], 0);
    assert_float_equal(ab1[1], b[1], 0);
    differ += a[0] != b[0] && a[1] != b[1];
  }
  /* the first points of a 4-d Sobol sequence repeat dimensions 0-1 in 2-3 */
  assert_true(differ >= 4);
  dt_study_free(&s);
}

/* A modal-margin check per sample on threads: two inertias on a shaft have
 * one mode f = sqrt(k (1/J1 + 1/J2)) / 2 pi above order 1's line over
 * 600-6000 rpm (10-100 Hz), so the margin is (f - 100) / 100. */
static void test_modal_margin_samples(void **state) {
  (void)state;
  const char *m =
      write_file("two.yaml",
                 "inertias:\n  a: {J: 0.01}\n  b: {J: 0.02}\n"
                 "elements:\n  sh: {type: shaft, from: a, to: b, k: 1.0e4, c: 0.01}\n"
                 "sensors:\n  wa: {quantity: speed, of: a}\n"
                 "simulation: {t_end: 0.01, dt_out: 0.001}\n"
                 "checks:\n  clear: {mode_margin: {orders: [1], rpm: [600, 6000], min_margin: 1.0e-1}}\n");
  char mp[600];
  snprintf(mp, sizeof mp, "%s", m);
  const char *sp =
      write_file("two_s.yaml",
                 "samples: 6\nseed: 4\nparameters:\n  sh.k: {dist: uniform, lo: 5.0e3, hi: 2.0e4}\n"
                 "metrics:\n  wa_max: {signal: wa, stat: max}\n");
  dtStudy s;
  dtStudyRows rows;
  dtError err;
  assert_int_equal(dt_study_load(mp, sp, &s, &err), 0);
  dtStudyRunOptions o = {.nthreads = 3};
  assert_int_equal(dt_study_run(&s, path_of("two.csv"), &o, &rows, &err), 0);
  assert_int_equal(rows.nfailed, 0);
  for (long i = 0; i < rows.n; i++) {
    const double *v = rows.v + i * s.ncol;
    double f = sqrt(v[0] * (1 / 0.01 + 1 / 0.02)) / (2 * M_PI);
    assert_float_equal(v[1], (f - 100) / 100, 1e-6);
    assert_float_equal(v[3], 1, 0); /* clear.pass */
  }
  dt_study_rows_free(&rows);
  dt_study_free(&s);
}

typedef struct {
  const char *study;
  int line, column;
  const char *msg;
} Bad;

static void test_bad_study(void **state) {
  (void)state;
  static const Bad bad[] = {
      {"samples: 4\nparameters:\n  motor.K: {dist: uniform, lo: 1, hi: 2}\n", 3, 3, "parameter 'motor.K'"},
      {"samples: 4\nparameters:\n  motor.J:\n    dist: gauss\n", 4, 11, "'dist' must be one of"},
      {"samples: 4\nparameters:\n  motor.J: {dist: normal, mean: 0.01, sd: -1}\n", 3, 43, "'sd' must be > 0"},
      {"parameters:\n  motor.J: {dist: uniform, lo: 1, hi: 2}\n", 1, 1, "missing required key 'samples'"},
      {"samples: 4\nsampling: random\nparameters:\n  motor.J: {dist: uniform, lo: 1, hi: 2}\n", 2, 11,
       "'sampling' must be"},
      {"samples: 4\nspacing_errors:\n  drag: {pattern: random, sigma: 1e-5}\n", 3, 3,
       "'drag' is not a spline"},
      {"samples: 4\nparameters:\n  motor.J: {dist: uniform, lo: 2, hi: 1}\n", 3, 12, "needs lo < hi"},
      {"samples: 4\nmetrics:\n  m: {signal: x, stat: max}\nparameters:\n  motor.J: {dist: list, values: [1]}\n",
       3, 15, "unknown signal 'x'"},
      {"samples: 4\nsampels: 3\n", 2, 1, "unknown key 'sampels'"},
      {"samples: 4\nparameters:\n  motor.J: {dist: truncated_normal, mean: 0.01, sd: 0.001, lo: 0.3, hi: 0.4}\n",
       3, 12, "N(mean, sd) has no probability on [lo, hi] (290 to 390 sd from the mean)"},
  };
  for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
    const char *sp = write_file("bad.yaml", bad[i].study);
    dtStudy s;
    dtError err;
    dt_error_clear(&err);
    int rc = dt_study_load(model, sp, &s, &err);
    if (rc != DT_ERR_INPUT || err.line != bad[i].line || err.column != bad[i].column ||
        !strstr(err.msg, bad[i].msg))
      fail_msg("case %zu: rc %d at %d:%d '%s', expected %d:%d '%s'", i, rc, err.line, err.column, err.msg,
               bad[i].line, bad[i].column, bad[i].msg);
    dt_study_free(&s);
  }
}

static int setup(void **state) {
  (void)state;
  snprintf(dir, sizeof dir, "%s/dtsim_test_study.XXXXXX", getenv("TMPDIR") ? getenv("TMPDIR") : "/tmp");
  if (!mkdtemp(dir)) return -1;
  snprintf(model, sizeof model, "%s", write_file("m.yaml", model_yaml));
  return 0;
}

static int teardown(void **state) {
  (void)state;
  char cmd[400];
  snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
  return system(cmd) == 0 ? 0 : -1;
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_closed_form),          cmocka_unit_test(test_resume),
      cmocka_unit_test(test_failed_sample),        cmocka_unit_test(test_saltelli_rows),
      cmocka_unit_test(test_modal_margin_samples), cmocka_unit_test(test_bad_study),
  };
  return cmocka_run_group_tests(tests, setup, teardown);
}
