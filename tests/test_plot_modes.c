/* Plots of modes, Campbell diagrams and round-off (analysis/dt_plot_modes.h,
 * dt_plot_xy.h, dt_campbell.h): a constant with round-off gets an axis
 * centred on it (drawn as a constant); the load-sweep lines follow each
 * physical mode by its shape and break where a contact change makes it
 * step (never joining two modes); the Campbell colours: one per mode, the
 * user's orders and the mesh orders from other families; the mode-shape and
 * named-axis plots are written. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#define DT_TEST_NAME "test_plot_modes.yaml"
#include "tests/dt_test_util.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "analysis/dt_campbell.h"
#include "analysis/dt_linear.h"
#include "analysis/dt_plot_impl.h"
#include "analysis/dt_plot_modes.h"
#include "analysis/dt_plot_xy.h"
#include "models/dt_model_api.h"

static dtModel *gearbox(void) {
  dtError err;
  dt_error_clear(&err);
  dtModel *m = dt_model_load(DT_SOURCE_DIR "/examples/gearbox.yaml", NULL, 0, &err);
  assert_non_null(m);
  return m;
}

static long file_size(const char *path) {
  FILE *f = fopen(path, "rb");
  if (!f) return -1;
  fseek(f, 0, SEEK_END);
  long n = ftell(f);
  fclose(f);
  return n;
}

/* 1 + 1e-14 is 1 to round-off: the axis is 1 +- 5 % (plus the padding), not
 * a window of 1e-14 that would draw the round-off as a signal; a real
 * variation (1e-6 relative) keeps its own range. */
static void test_roundoff_axis(void **state) {
  (void)state;
  double lo = 1.0, hi = 1.0 + 1e-14;
  dt_plot_pad(&lo, &hi, 0.05);
  print_message("constant 1 (+1e-14): axis %.6g .. %.6g\n", lo, hi);
  assert_true(lo < 0.96 && hi > 1.04);
  lo = 0.0;
  hi = 0.0;
  dt_plot_pad(&lo, &hi, 0.05);
  assert_true(lo < 0 && hi > 0);
  lo = 1.0;
  hi = 1.0 + 1e-6;
  dt_plot_pad(&lo, &hi, 0.05);
  assert_true(hi - lo < 2e-6);
}

/* The gearbox's load sweep 0..3: sp1's mode (7939 Hz at 1) steps as teeth
 * engage (5733, 7939, 9662, 11122 Hz); its track holds all of them with a
 * break at each step and nothing of the locked drive at 0 (a different
 * structure); the out_shaft mode's track runs unbroken over 0.25..3. */
static void test_load_sweep_tracks(void **state) {
  (void)state;
  dtModel *m = gearbox();
  dtModeTrack t;
  dtError err;
  dt_error_clear(&err);
  assert_int_equal(dt_mode_track_init(&t, m, 13, &err), 0);
  for (int k = 0; k <= 12; k++) {
    dtOpOptions oo = {.load_scale = 0.25 * k, .speed = NAN};
    dtOpPoint op;
    dtModes md;
    assert_int_equal(dt_operating_point(m, &oo, &op, &err), 0);
    assert_int_equal(dt_modes(m, &op, NULL, &md, &err), 0);
    assert_int_equal(dt_mode_track_add(&t, &op, &md, oo.load_scale, &err), 0);
    dt_modes_free(&md);
    dt_op_free(&op);
  }
  int sp = -1, out = -1, esp = dt_model_elem(m, "sp1");
  for (int q = 0; q < t.ntrack; q++) {
    double f1 = t.freq[(size_t)q * t.cap + 4]; /* scale 1 */
    if (fabs(f1 - 7938.5) < 1) sp = q;
    if (fabs(f1 - 74.47) < 0.01) out = q;
  }
  assert_true(sp >= 0 && out >= 0);
  assert_int_equal(t.govern[sp], esp);
  const double *f = t.freq + (size_t)sp * t.cap;
  const int *b = t.brk + (size_t)sp * t.cap;
  print_message("sp1 track:");
  for (int k = 0; k <= 12; k++) print_message(" %g%s", f[k], b[k] ? "|" : "");
  print_message("\n");
  assert_true(isnan(f[0])); /* at 0 the bearing friction holds the drive: another structure */
  assert_true(fabs(f[1] - 5733.3) < 0.1 && fabs(f[6] - 9661.5) < 0.1 && fabs(f[12] - 11122.4) < 0.1);
  int nb = 0;
  for (int k = 1; k <= 12; k++) nb += b[k];
  assert_int_equal(nb, 3); /* 1 -> 2 -> 3 -> 4 teeth */
  assert_int_equal(b[2], 1);
  for (int k = 2; k <= 12; k++) assert_int_equal(t.brk[(size_t)out * t.cap + k], 0);
  const char *dir = getenv("TMPDIR") && getenv("TMPDIR")[0] ? getenv("TMPDIR") : "/tmp";
  char path[512];
  snprintf(path, sizeof path, "%s/dtsim_load_sweep_%d.png", dir, (int)getpid());
  assert_int_equal(dt_mode_track_plot(&t, m, path, &err), 0);
  assert_true(file_size(path) > 1000);
  remove(path);
  dt_mode_track_free(&t);
  dt_model_free(m);
}

/* Campbell colours: the modes all different, the orders' never a mode's,
 * the mesh orders' never a user order's. */
static void test_campbell_colors(void **state) {
  (void)state;
  dtModel *m = gearbox();
  double ord[3] = {1, 2, 3};
  dtCampbellOptions o = {
      .orders = ord, .norders = 3, .rpm0 = 500, .rpm1 = 6000, .shaft = -1, .mesh_orders = 1};
  dtCampbell c;
  dtError err;
  dt_error_clear(&err);
  assert_int_equal(dt_campbell(m, &o, &c, &err), 0);
  assert_int_equal(c.nmode, 4);
  for (int a = 0; a < c.nmode; a++)
    for (int b2 = a + 1; b2 < c.nmode; b2++) assert_int_not_equal(c.mode[a].color, c.mode[b2].color);
  for (int q = 0; q < c.norder; q++) {
    for (int k = 0; k < c.nmode; k++) assert_int_not_equal(c.ord[q].color, c.mode[k].color);
    for (int r = 0; r < c.norder; r++) {
      int mq = c.ord[q].elem >= 0, mr = c.ord[r].elem >= 0;
      if (mq != mr) assert_int_not_equal(c.ord[q].color, c.ord[r].color);
      if (!mq && !mr && q != r) assert_int_not_equal(c.ord[q].color, c.ord[r].color);
    }
  }
  dt_campbell_free(&c);
  dt_model_free(m);
}

/* The shapes plot (names on the axis, a note on the rigid-body mode) and a
 * plain named-axis plot are written. */
static void test_shape_plots(void **state) {
  (void)state;
  dtModel *m = gearbox();
  dtOpOptions oo = {.load_scale = 1.0, .speed = NAN};
  dtOpPoint op;
  dtModes md;
  dtError err;
  dt_error_clear(&err);
  assert_int_equal(dt_operating_point(m, &oo, &op, &err), 0);
  assert_int_equal(dt_modes(m, &op, NULL, &md, &err), 0);
  const char *dir = getenv("TMPDIR") && getenv("TMPDIR")[0] ? getenv("TMPDIR") : "/tmp";
  char path[512];
  snprintf(path, sizeof path, "%s/dtsim_shapes_%d.png", dir, (int)getpid());
  assert_int_equal(dt_plot_mode_shapes(path, m, &md, &err), 0);
  assert_true(file_size(path) > 1000);
  const char *names[3] = {"motor", "a_long_inertia_name", "x"};
  double x[3] = {1, 2, 3}, y[3] = {0.5, -1, 1};
  dtPlotSeries s = {.n = 3, .x = x, .y = y, .label = "shape", .style = DT_PLOT_LINE, .color = 0};
  dtPlotFrame fr = {
      .title = "named", .xlabel = "inertia", .ylabel = "y", .xnames = names, .nxnames = 3, .note = "n"};
  assert_int_equal(dt_plot_xy(path, &fr, 1, &s, &err), 0);
  assert_true(file_size(path) > 1000);
  remove(path);
  dt_modes_free(&md);
  dt_op_free(&op);
  dt_model_free(m);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_roundoff_axis),
      cmocka_unit_test(test_load_sweep_tracks),
      cmocka_unit_test(test_campbell_colors),
      cmocka_unit_test(test_shape_plots),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
