/* Writers of the analyses as library functions (analysis/dt_modes_write.h,
 * dt_sweep_write.h, dt_fit_write.h, dt_file_write.h): the modes JSON of a
 * two-inertia shaft against its closed-form frequency, the operating-point
 * table's contact column from the element table (teeth of a spline, flank of
 * a clearance), the load sweep of a spline whose teeth engage one by one,
 * the exact bytes of a sweep CSV, the fitted model read back, and files
 * written whole or not at all (an unwritable path, a failing writer, a full
 * device) with the error as a value. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#define DT_TEST_NAME "test_writers.yaml"
#include "tests/dt_test_util.h"

#include <cjson/cJSON.h>
#include <dirent.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "core/dt_file_write.h"
#include "analysis/dt_fit_write.h"
#include "analysis/dt_modes_write.h"
#include "analysis/dt_sweep_write.h"
#include "models/dt_param.h"

/* A fresh temporary directory per test (removed with its files). */
static int setup_dir(void **state) {
  char *d = strdup("/tmp/dt_writers.XXXXXX");
  if (!d || !mkdtemp(d)) return -1;
  *state = d;
  return 0;
}

static int teardown_dir(void **state) {
  char *d = *state;
  DIR *dir = opendir(d);
  struct dirent *e;
  char p[4200];
  while (dir && (e = readdir(dir)))
    if (strcmp(e->d_name, ".") && strcmp(e->d_name, "..")) {
      snprintf(p, sizeof p, "%s/%s", d, e->d_name);
      remove(p);
    }
  if (dir) closedir(dir);
  rmdir(d);
  free(d);
  return 0;
}

/* Names of the files in dir, space separated, into buf. */
static const char *listing(const char *d, char *buf, size_t n) {
  DIR *dir = opendir(d);
  struct dirent *e;
  size_t len = 0;
  buf[0] = '\0';
  while (dir && (e = readdir(dir)))
    if (strcmp(e->d_name, ".") && strcmp(e->d_name, ".."))
      len += (size_t)snprintf(buf + len, n - len, "%s%s", len ? " " : "", e->d_name);
  if (dir) closedir(dir);
  return buf;
}

static char *slurp(const char *path) {
  FILE *f = fopen(path, "r");
  if (!f) return NULL;
  static char buf[1 << 16];
  size_t n = fread(buf, 1, sizeof buf - 1, f);
  fclose(f);
  buf[n] = '\0';
  return buf;
}

static void solve(const dtModel *m, double scale, dtOpPoint *op, dtModes *md) {
  dtError err;
  char buf[2048];
  dtOpOptions oo = {.load_scale = scale, .speed = NAN};
  if (dt_operating_point(m, &oo, op, &err)) fail_msg("op: %s", dt_error_format(&err, buf, sizeof buf));
  if (dt_modes(m, op, NULL, md, &err)) fail_msg("modes: %s", dt_error_format(&err, buf, sizeof buf));
}

#define TWO                                                                  \
  "model: two\ninertias: {a: {J: 0.01}, b: {J: 0.04}}\n"                     \
  "elements: {s: {type: shaft, from: a, to: b, k: 1.0e4}}\n"                 \
  "sensors: {wa: {quantity: speed, of: a}, ts: {quantity: torque, of: s}}\n" \
  "simulation: {t_end: 0.1, dt_out: 1.0e-3}\n"

/* f = sqrt(k (1/J1 + 1/J2)) / (2 pi) in the JSON, with the contract's keys */
static void test_modes_json(void **state) {
  const char *dir = *state;
  dtModel *m = compile_yaml(TWO);
  dtOpPoint op;
  dtModes md;
  solve(m, 1.0, &op, &md);
  char path[4200], ls[4200];
  snprintf(path, sizeof path, "%s/modes.json", dir);
  dtError err;
  assert_int_equal(dt_modes_write_json(path, "two.yaml", m, &op, &md, 1.0, &err), 0);
  assert_string_equal(listing(dir, ls, sizeof ls), "modes.json");
  cJSON *j = cJSON_Parse(slurp(path));
  assert_non_null(j);
  assert_string_equal(cJSON_GetObjectItem(j, "model")->valuestring, "two.yaml");
  assert_true(cJSON_GetObjectItem(j, "load_scale")->valuedouble == 1.0);
  cJSON *modes = cJSON_GetObjectItem(j, "modes");
  assert_int_equal(cJSON_GetArraySize(modes), 2);
  assert_true(cJSON_IsTrue(cJSON_GetObjectItem(cJSON_GetArrayItem(modes, 0), "rigid")));
  cJSON *m2 = cJSON_GetArrayItem(modes, 1);
  double f = sqrt(1.0e4 * (1 / 0.01 + 1 / 0.04)) / (2 * M_PI);
  assert_true(fabs(cJSON_GetObjectItem(m2, "freq_hz")->valuedouble - f) < 1e-9 * f);
  assert_string_equal(cJSON_GetObjectItem(m2, "governing_element")->valuestring, "s");
  /* shape: a and b move against each other, J_a phi_a = -J_b phi_b */
  cJSON *sh = cJSON_GetObjectItem(m2, "shape");
  double pa = cJSON_GetObjectItem(sh, "a")->valuedouble, pb = cJSON_GetObjectItem(sh, "b")->valuedouble;
  assert_true(fabs(0.01 * pa + 0.04 * pb) < 1e-9);
  cJSON *el =
      cJSON_GetObjectItem(cJSON_GetObjectItem(cJSON_GetObjectItem(j, "operating_point"), "elements"), "s");
  assert_string_equal(cJSON_GetObjectItem(el, "type")->valuestring, "shaft");
  assert_null(cJSON_GetObjectItem(el, "contact")); /* a shaft has no contact state */
  cJSON_Delete(j);
  dt_modes_free(&md);
  dt_op_free(&op);
  dt_model_free(m);
}

/* an unwritable path: DT_ERR_IO with the path and the reason, nothing printed */
static void test_unwritable(void **state) {
  (void)state;
  dtModel *m = compile_yaml(TWO);
  dtOpPoint op;
  dtModes md;
  solve(m, 1.0, &op, &md);
  dtError err;
  dt_error_clear(&err);
  assert_int_equal(dt_modes_write_json("/nonexistent-dir/m.json", "two.yaml", m, &op, &md, 1.0, &err),
                   DT_ERR_IO);
  assert_string_equal(err.msg, "cannot write '/nonexistent-dir/m.json': No such file or directory");
  assert_int_equal(dt_file_check("/nonexistent-dir/x.csv", &err), DT_ERR_IO);
  assert_string_equal(err.msg, "cannot write '/nonexistent-dir/x.csv': No such file or directory");
  /* a full device: the table's error is returned, not lost in a buffer */
  FILE *full = fopen("/dev/full", "w");
  if (full) {
    assert_int_equal(dt_modes_print(m, &md, 50, full, &err), DT_ERR_IO);
    fclose(full);
  }
  dt_modes_free(&md);
  dt_op_free(&op);
  dt_model_free(m);
}

static int failing_writer(FILE *f, const void *ctx) {
  (void)ctx;
  fputs("half a file", f);
  return 1;
}

/* a writer that fails leaves the old file as it was and no temporary file */
static void test_whole_or_nothing(void **state) {
  const char *dir = *state;
  char path[4200], ls[4200];
  dtError err;
  snprintf(path, sizeof path, "%s/out.txt", dir);
  assert_int_equal(dt_file_write_text(path, "old contents\n", &err), 0);
  assert_int_equal(dt_file_write(path, failing_writer, NULL, &err), DT_ERR_IO);
  assert_string_equal(slurp(path), "old contents\n");
  assert_string_equal(listing(dir, ls, sizeof ls), "out.txt");
}

/* the contact column from the element table: a spline's teeth, a clearance's flank */
static void test_op_contact(void **state) {
  (void)state;
  /* spline: 5 teeth, alpha 0.5; T = kt a G with G = (x - 1) + (x - 1 - alpha) = 1 at x = 1.75:
   * two teeth (the third engages at x = 2) */
  const double kt = 1e4, a = 1e-3, T = kt * a * 1.0;
  char y[2048];
  snprintf(y, sizeof y,
           "model: contact\ninertias: {j1: {J: 0.01}, j2: {J: 0.02}, j3: {J: 0.03}}\nelements:\n"
           "  base: {type: shaft, from: j1, to: ground, k: 2.0e4}\n"
           "  sp: {type: spline, from: j1, to: j2, teeth: 5, k_tooth: %g, c: 0, backlash: %g,\n"
           "       spacing_errors: {pattern: linear, alpha: 0.5}, G: exact}\n"
           "  cl: {type: clearance, from: j2, to: j3, b: 1.0e-3, k: 1.0e4}\n"
           "loads: [{on: j2, torque: %.17g}]\n"
           "sensors: {s: {quantity: speed, of: j1}}\nsimulation: {t_end: 0.1, dt_out: 1.0e-3}\n",
           kt, a, -T);
  dtModel *m = compile_yaml(y);
  dtOpPoint op;
  dtModes md;
  solve(m, 1.0, &op, &md);
  char *text = NULL;
  size_t n = 0;
  FILE *f = open_memstream(&text, &n);
  dtError err;
  assert_int_equal(dt_op_print(m, &op, 1.0, f, &err), 0);
  fclose(f);
  assert_non_null(strstr(text, "  sp               spline"));
  assert_non_null(strstr(text, "  2 teeth\n"));
  assert_non_null(strstr(text, "  cl               clearance"));
  assert_non_null(strstr(text, "  separated\n")); /* unloaded: inside its backlash */
  /* a shaft has no contact state: its row ends in an empty column */
  const char *base = strstr(text, "  base             shaft");
  assert_non_null(base);
  assert_true(strchr(base, '\n')[-1] == ' ' && strchr(base, '\n')[-2] == ' ');
  free(text);
  /* the load sweep shows the elements that count teeth: G = 0, 0.3, 0.6, 0.9 at scales 0, 0.3,
   * 0.6, 0.9: 0, 1 (x = 1.3), 2 (x = 1.55), 2 (x = 1.7) teeth */
  dtLoadSweep ls;
  dtOpOptions oo = {.speed = NAN};
  text = NULL;
  f = open_memstream(&text, &n);
  assert_int_equal(dt_load_sweep(m, 0.0, 1.0, 0.3, &oo, NULL, f, &ls, &err), 0);
  fclose(f);
  assert_int_equal(ls.np, 4);
  int sp = dt_model_elem(m, "sp");
  const double teeth[4] = {0, 1, 2, 2};
  for (int k = 0; k < 4; k++) {
    assert_true(fabs(ls.torque[(size_t)k * ls.nelem + sp] - 0.3 * k * T) < 1e-9 * T);
    assert_true(ls.contact[(size_t)k * ls.nelem + sp] == teeth[k]);
  }
  assert_non_null(strstr(text, "scale           sp  teeth  frequencies [Hz]\n"));
  assert_null(strstr(text, " cl ")); /* a clearance does not count teeth */
  free(text);
  dt_load_sweep_free(&ls);
  dt_modes_free(&md);
  dt_op_free(&op);
  dt_model_free(m);
}

/* the sweep CSV, byte for byte, from a result filled by hand */
static void test_sweep_csv(void **state) {
  const char *dir = *state;
  dtModel *m = compile_yaml(TWO);
  double freq[2] = {10, 20}, mean[4] = {1, 2, 3, 4}, p2p[4] = {0.5, 0.25, 0.125, 1};
  double amp[8], phase[8];
  int branch[2] = {DT_SWEEP_SINGLE, DT_SWEEP_SINGLE}, conv[2] = {1, 0}, periods[2] = {12, 1000};
  dtSweepResult r = {.npts = 2,
                     .nsensor = 2,
                     .nharm = 2,
                     .freq = freq,
                     .branch = branch,
                     .converged = conv,
                     .periods = periods,
                     .mean = mean,
                     .p2p = p2p,
                     .amp = amp,
                     .phase = phase};
  for (int i = 0; i < 2; i++)
    for (int s = 0; s < 2; s++)
      for (int h = 0; h < 2; h++) {
        amp[dt_sweep_idx(&r, i, s, h)] = 100 * i + 10 * s + h + 0.5;
        phase[dt_sweep_idx(&r, i, s, h)] = -(100 * i + 10 * s + h) / 1000.0;
      }
  char path[4200];
  snprintf(path, sizeof path, "%s/s.csv", dir);
  dtError err;
  assert_int_equal(dt_sweep_write_csv(path, m, &r, &err), 0);
  assert_string_equal(slurp(path),
                      "freq_hz,branch,converged,periods,wa_mean,wa_amp1,wa_amp2,wa_phase1,wa_p2p,"
                      "ts_mean,ts_amp1,ts_amp2,ts_phase1,ts_p2p\n"
                      "10,single,1,12,1,0.5,1.5,0,0.5,2,10.5,11.5,-0.01,0.25\n"
                      "20,single,0,1000,3,100.5,101.5,-0.1,0.125,4,110.5,111.5,-0.11,1\n");
  dt_model_free(m);
}

/* the fitted model: the document with the fitted values (a key left at its default added),
 * runnable and read back equal through parameter handles */
static void test_fitted_model(void **state) {
  const char *dir = *state;
  dtDoc *doc = parse_yaml(TWO);
  dtFitParam par[3];
  dtError err;
  assert_int_equal(dt_fit_param_init(&par[0], "s.k", 1.0e4, NULL, NULL, &err), 0);
  assert_int_equal(dt_fit_param_init(&par[1], "a.J", 0.01, NULL, NULL, &err), 0);
  assert_int_equal(dt_fit_param_init(&par[2], "s.c", 0.1, NULL, NULL, &err), 0); /* not in the file */
  const double theta[3] = {1.2345678901234567e4, 0.0123, 0.25};
  char path[4200];
  snprintf(path, sizeof path, "%s/fitted.yaml", dir);
  assert_int_equal(dt_fit_write_fitted(doc, 3, par, theta, path, &err), 0);
  dtModel *m = dt_model_load(path, NULL, 0, &err);
  assert_non_null(m);
  for (int k = 0; k < 3; k++) {
    dtParam h;
    assert_int_equal(dt_param_find(m, par[k].path, &h, &err), 0);
    assert_true(dt_param_get(m, &h) == theta[k]);
  }
  dt_model_free(m);
  /* an unwritable place: an error, no file */
  assert_int_equal(dt_fit_write_fitted(doc, 3, par, theta, "/nonexistent-dir/f.yaml", &err), DT_ERR_IO);
  assert_int_equal(access("/nonexistent-dir/f.yaml", F_OK), -1);
  dt_doc_free(doc);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test_setup_teardown(test_modes_json, setup_dir, teardown_dir),
      cmocka_unit_test(test_unwritable),
      cmocka_unit_test_setup_teardown(test_whole_or_nothing, setup_dir, teardown_dir),
      cmocka_unit_test(test_op_contact),
      cmocka_unit_test_setup_teardown(test_sweep_csv, setup_dir, teardown_dir),
      cmocka_unit_test_setup_teardown(test_fitted_model, setup_dir, teardown_dir),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
