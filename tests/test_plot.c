/* Tests of the PLplot wrapper analysis/dt_plot.c: it writes real PNG files,
 * leaves the caller's PLplot stream alone and rejects bad input. */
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

#include <plplot/plplot.h>

#include "analysis/dt_plot.h"

static char tmpdir[256];

static int setup(void **state) {
  (void)state;
  const char *base = getenv("TMPDIR");
  snprintf(tmpdir, sizeof tmpdir, "%s/dtsim_plot_XXXXXX", base && base[0] ? base : "/tmp");
  return mkdtemp(tmpdir) ? 0 : -1;
}

static int teardown(void **state) {
  (void)state;
  return rmdir(tmpdir) == 0 ? 0 : -1;
}

/* 1 if path exists and begins with the 8-byte PNG signature; *size set. */
static int is_png(const char *path, long *size) {
  static const unsigned char sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  unsigned char buf[8];
  FILE *f = fopen(path, "rb");
  if (!f) return 0;
  size_t got = fread(buf, 1, sizeof buf, f);
  fseek(f, 0, SEEK_END);
  *size = ftell(f);
  fclose(f);
  return got == sizeof buf && memcmp(buf, sig, sizeof sig) == 0;
}

static void test_two_series_png(void **state) {
  (void)state;
  enum { N = 201 };
  double x[N], y1[N], y2[N];
  for (int i = 0; i < N; i++) {
    x[i] = -4.0 + 8.0 * i / (N - 1);
    y1[i] = x[i] * x[i] * x[i];
    y2[i] = i == 100 ? NAN : 10.0 * sin(x[i]); /* a gap in the second curve */
  }
  const int npts[2] = {N, N};
  const double *xs[2] = {x, x}, *ys[2] = {y1, y2};
  const char *labels[2] = {"x^3", "10 sin(x) #1"};
  char path[512];
  snprintf(path, sizeof path, "%s/two.png", tmpdir);
  PLINT before = -7, after = -8;
  plgstrm(&before);
  dtError err;
  memset(&err, 0, sizeof err);
  for (int rep = 0; rep < 2; rep++) { /* a second call must work the same */
    int rc = dt_plot_lines(path, "Test plot", "x", "y", 2, npts, xs, ys, labels, &err);
    if (rc) print_message("plot error: %s\n", err.msg);
    assert_int_equal(rc, 0);
    long size = 0;
    assert_true(is_png(path, &size));
    assert_true(size > 1000);
  }
  plgstrm(&after);
  assert_int_equal(before, after);
  assert_int_equal(remove(path), 0);
}

static void test_single_point_and_no_legend(void **state) {
  (void)state;
  const double x[1] = {2.0}, y[1] = {3.0};
  const int npts[1] = {1};
  const double *xs[1] = {x}, *ys[1] = {y};
  char path[512];
  snprintf(path, sizeof path, "%s/one.png", tmpdir);
  dtError err;
  memset(&err, 0, sizeof err);
  assert_int_equal(dt_plot_lines(path, NULL, NULL, NULL, 1, npts, xs, ys, NULL, &err), 0);
  long size = 0;
  assert_true(is_png(path, &size));
  assert_int_equal(remove(path), 0);
}

static void test_errors(void **state) {
  (void)state;
  const double x[2] = {0.0, 1.0}, y[2] = {NAN, NAN};
  const int npts[1] = {2};
  const double *xs[1] = {x}, *ys[1] = {y};
  dtError err;
  char path[512];
  snprintf(path, sizeof path, "%s/bad.png", tmpdir);
  memset(&err, 0, sizeof err);
  assert_int_equal(dt_plot_lines(path, "t", "x", "y", 0, npts, xs, ys, NULL, &err), DT_ERR_INPUT);
  assert_int_equal(dt_plot_lines(path, "t", "x", "y", 1, npts, xs, ys, NULL, &err), DT_ERR_INPUT);
  assert_non_null(strstr(err.msg, "finite"));
  assert_int_equal(dt_plot_lines(NULL, "t", "x", "y", 1, npts, xs, ys, NULL, &err), DT_ERR_INPUT);
  const double *ys2[1] = {x};
  assert_int_equal(dt_plot_lines("/nonexistent-dir-dtsim/a.png", "t", "x", "y", 1, npts, xs, ys2, NULL, &err),
                   DT_ERR_IO);
  assert_non_null(strstr(err.msg, "cannot write"));
  assert_int_equal(access(path, F_OK), -1); /* nothing created on bad input */
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_two_series_png),
      cmocka_unit_test(test_single_point_and_no_legend),
      cmocka_unit_test(test_errors),
  };
  return cmocka_run_group_tests(tests, setup, teardown);
}
