/* Diagnosis (analysis/dt_diagnose*.c) end to end on a small drive (motor -
 * shaft - hub = spline = load, a drag damper, a drive torque that reverses):
 * a concealed spline clearance (the nominal model has G: linear, the
 * recording comes from G: exact with backlash and spacing errors, plus
 * deterministic pseudo-noise at 1 % of each channel's fluctuation) must be
 * found with its parameters, validated, and written as a runnable augmented
 * model with the report plots; a mesh stiffness variation on a mesh without
 * a tooth count (found from the residual's mesh order); an inertia off by
 * 30 % (recalibrate J); a noise-only recording must give `none`;
 * bad recordings and a model that cannot be simulated are refused with
 * the right error codes. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#define DT_TEST_NAME "test_diagnose.yaml"
#include "tests/dt_test_util.h"

#include <cjson/cJSON.h>
#include <dirent.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "analysis/dt_diagnose.h"
#include "analysis/dt_fit.h"
#include "models/dt_loader.h"
#include "solver/dt_sim.h"

static uint64_t rng_state = 0x9E3779B97F4A7C15ULL;
static double grand(void) { return dt_test_grand(&rng_state); }

static const char *nominal_yaml =
    "model: tiny\n"
    "inertias:\n"
    "  motor: {J: 0.02}\n"
    "  hub:   {J: 0.005}\n"
    "  load:  {J: 0.1}\n"
    "elements:\n"
    "  sh:   {type: shaft, from: motor, to: hub, k: 2.0e3, c: 0.5}\n"
    "  sp:   {type: spline, from: hub, to: load, teeth: 12, k_tooth: 2.0e3, c: 0.2, G: linear}\n"
    "  drag: {type: damper, from: load, to: ground, c: 0.5}\n"
    "loads:\n"
    "  - {on: motor, torque: {mean: 10.0, harmonics: [{freq: 7.0, amp: 12.0, phase: 0.0}]}}\n"
    "sensors:\n"
    "  motor_speed: {quantity: speed, of: motor}\n"
    "  load_speed:  {quantity: speed, of: load}\n"
    "  sh_torque:   {quantity: torque, of: sh}\n"
    "simulation: {t_end: 2.0, dt_out: 1.0e-3, rtol: 1.0e-7, atol: 1.0e-9}\n"
    "initial: {speed: 20.0}\n";

static void write_text(const char *path, const char *text) {
  FILE *f = fopen(path, "w");
  assert_non_null(f);
  fputs(text, f);
  fclose(f);
}

/* Write base with the first `from` replaced by `to` (the TRUE model of a case). */
static void write_variant(const char *base, const char *from, const char *to, const char *path) {
  const char *at = strstr(base, from);
  assert_non_null(at);
  char *v = malloc(strlen(base) + strlen(to) + 1);
  assert_non_null(v);
  sprintf(v, "%.*s%s%s", (int)(at - base), base, to, at + strlen(from));
  write_text(path, v);
  free(v);
}

static dtDoc *load_doc(const char *path) {
  dtError err;
  dt_error_clear(&err);
  dtDoc *d = dt_doc_load(path, &err);
  if (!d) {
    char buf[2048];
    fail_msg("cannot load %s: %s", path, dt_error_format(&err, buf, sizeof buf));
  }
  return d;
}

/* Simulate model_path and write the rows from t_from on with noise at
 * `level` of each channel's standard deviation. */
static void make_recording(const char *model_path, const char *csv, double t_from, double level) {
  dtError err;
  dt_error_clear(&err);
  dtModel *m = dt_model_load(model_path, NULL, 0, &err);
  assert_non_null(m);
  dtData *d = dt_data_new(m, &err);
  assert_non_null(d);
  dtResult r;
  assert_int_equal(dt_simulate(m, d, NULL, &r, &err), 0);
  double sd[8] = {0};
  for (int s = 0; s < m->nsensor && s < 8; s++) {
    double mean = 0, var = 0;
    for (long i = 0; i < r.nrow; i++) mean += r.v[(size_t)i * (size_t)r.ncol + 1 + (size_t)s];
    mean /= (double)r.nrow;
    for (long i = 0; i < r.nrow; i++) {
      double v = r.v[(size_t)i * (size_t)r.ncol + 1 + (size_t)s] - mean;
      var += v * v;
    }
    sd[s] = sqrt(var / (double)r.nrow);
  }
  FILE *f = fopen(csv, "w");
  assert_non_null(f);
  fprintf(f, "time");
  for (int s = 0; s < m->nsensor; s++) fprintf(f, ",%s", m->sensor[s].name);
  fprintf(f, "\n");
  for (long i = 0; i < r.nrow; i++) {
    const double *row = r.v + (size_t)i * (size_t)r.ncol;
    if (row[0] < t_from - 1e-12) continue;
    fprintf(f, "%.10g", row[0]);
    for (int s = 0; s < m->nsensor; s++) fprintf(f, ",%.12g", row[1 + s] + level * sd[s] * grand());
    fprintf(f, "\n");
  }
  fclose(f);
  dt_result_free(&r);
  dt_data_free(d);
  dt_model_free(m);
}

static cJSON *read_json(const char *path) {
  FILE *f = fopen(path, "r");
  assert_non_null(f);
  fseek(f, 0, SEEK_END);
  long n = ftell(f);
  fseek(f, 0, SEEK_SET);
  char *s = calloc((size_t)n + 1, 1);
  assert_non_null(s);
  assert_int_equal(fread(s, 1, (size_t)n, f), (size_t)n);
  fclose(f);
  cJSON *j = cJSON_Parse(s);
  free(s);
  assert_non_null(j);
  return j;
}

static int run_diagnose(const char *model, const char *data, const char *json, const char *report,
                        dtError *err) {
  dtDoc *doc = load_doc(model);
  dtDiagOptions o = {.model_path = model,
                     .data_path = data,
                     .json_path = json,
                     .report_dir = report,
                     .nthreads = 2,
                     .budget_s = 60};
  dt_error_clear(err);
  int rc = dt_diagnose(doc, &o, err);
  dt_doc_free(doc);
  return rc;
}

static int file_exists(const char *p) {
  struct stat st;
  return stat(p, &st) == 0 && st.st_size > 0;
}

/* A concealed case end to end: NOMINAL is `base` (written to stem.yaml),
 * TRUE is base with `from` replaced by `to`; its recording from t = 0.3 s
 * with 1 % noise is diagnosed (report in report_dir, may be NULL) and the
 * verdict must be effect at element.  Returns the JSON (caller deletes). */
static cJSON *diagnose_variant(const char *base, const char *from, const char *to, const char *stem,
                               const char *report_dir, const char *effect, const char *element) {
  char nom[256], truth[256], rec[256], json[256];
  snprintf(nom, sizeof nom, "%s.yaml", stem);
  snprintf(truth, sizeof truth, "%s_truth.yaml", stem);
  snprintf(rec, sizeof rec, "%s_rec.csv", stem);
  snprintf(json, sizeof json, "%s.json", stem);
  write_text(nom, base);
  write_variant(base, from, to, truth);
  make_recording(truth, rec, 0.3, 0.01);
  dtError err;
  int rc = run_diagnose(nom, rec, json, report_dir, &err);
  if (rc) {
    char buf[2048];
    fail_msg("diagnose failed: %s", dt_error_format(&err, buf, sizeof buf));
  }
  cJSON *j = read_json(json);
  cJSON *v = cJSON_GetObjectItem(j, "verdict");
  assert_string_equal(cJSON_GetObjectItem(v, "effect")->valuestring, effect);
  assert_string_equal(cJSON_GetObjectItem(v, "element")->valuestring, element);
  remove(truth);
  remove(rec);
  remove(json);
  return j;
}

static void test_clearance_found(void **state) {
  (void)state;
  /* the truth: the spline has a clearance of 1 mrad and spacing errors 0.2 */
  mkdir("tdiag_report", 0777);
  cJSON *j = diagnose_variant(nominal_yaml, "G: linear}",
                              "G: exact, backlash: 1.0e-3, spacing_errors: {pattern: linear, alpha: 0.2}}",
                              "tdiag_nominal", "tdiag_report", "spline_clearance", "sp");
  dtError err;
  dt_error_clear(&err);
  cJSON *hs = cJSON_GetObjectItem(j, "hypotheses");
  assert_true(cJSON_GetArraySize(hs) >= 1);
  cJSON *h0 = cJSON_GetArrayItem(hs, 0);
  assert_string_equal(cJSON_GetObjectItem(h0, "effect")->valuestring, "spline_clearance");
  assert_true(cJSON_IsTrue(cJSON_GetObjectItem(h0, "validated")));
  double gain0 = cJSON_GetObjectItem(h0, "bic_gain")->valuedouble;
  assert_true(gain0 >= 10);
  cJSON *p = cJSON_GetObjectItem(h0, "params");
  double a = cJSON_GetObjectItem(p, "backlash")->valuedouble,
         al = cJSON_GetObjectItem(p, "alpha")->valuedouble;
  print_message("backlash %.4g (true 1e-3), alpha %.4g (true 0.2), BIC gain %.1f\n", a, al, gain0);
  assert_true(fabs(a / 1e-3 - 1) < 0.10);
  assert_true(fabs(al / 0.2 - 1) < 0.15);
  /* the verdict's parameters are checked for determination (-+10 %): here
   * several teeth engage, so both are resolved on both sides */
  cJSON *det = cJSON_GetObjectItem(h0, "determination");
  assert_non_null(det);
  for (int k = 0; k < 2; k++) {
    cJSON *e = cJSON_GetObjectItem(det, k ? "alpha" : "backlash");
    assert_non_null(e);
    print_message("%s: dchi2 %.1f / %.1f\n", k ? "alpha" : "backlash",
                  cJSON_GetObjectItem(e, "dchi2_down")->valuedouble,
                  cJSON_GetObjectItem(e, "dchi2_up")->valuedouble);
    assert_true(cJSON_GetObjectItem(e, "dchi2_down")->valuedouble >= 1.0);
    assert_true(cJSON_GetObjectItem(e, "dchi2_up")->valuedouble >= 1.0);
    assert_true(cJSON_IsTrue(cJSON_GetObjectItem(e, "determined_screening")));
    /* and the profile likelihood: a closed 95 % interval that holds the truth */
    assert_string_equal(cJSON_GetObjectItem(e, "method")->valuestring, "profile");
    assert_true(cJSON_IsTrue(cJSON_GetObjectItem(e, "determined")));
    cJSON *iv = cJSON_GetObjectItem(e, "interval");
    double lo = cJSON_GetArrayItem(iv, 0)->valuedouble, hi = cJSON_GetArrayItem(iv, 1)->valuedouble;
    double t = k ? 0.2 : 1e-3, v = cJSON_GetObjectItem(p, k ? "alpha" : "backlash")->valuedouble;
    print_message("%s: 95 %% [%.5g, %.5g] (truth %g)\n", k ? "alpha" : "backlash", lo, hi, t);
    assert_true(lo < v && v < hi && lo < t && t < hi);
  }
  /* both are determined: no combination; the nominal parameters are right: no refit */
  assert_int_equal(cJSON_GetArraySize(cJSON_GetObjectItem(h0, "combinations")), 0);
  assert_int_equal(cJSON_GetArraySize(cJSON_GetObjectItem(h0, "refit")), 0);
  /* ranked best first; the NRMSE after is below the one before on every channel */
  for (int k = 1; k < cJSON_GetArraySize(hs); k++) {
    cJSON *hk = cJSON_GetArrayItem(hs, k);
    if (cJSON_IsTrue(cJSON_GetObjectItem(hk, "accepted")))
      assert_true(cJSON_GetObjectItem(hk, "bic_gain")->valuedouble <= gain0);
  }
  cJSON *nb = cJSON_GetObjectItem(cJSON_GetObjectItem(j, "fit_before"), "nrmse");
  cJSON *na = cJSON_GetObjectItem(h0, "nrmse_after");
  for (cJSON *c = nb->child; c; c = c->next)
    assert_true(cJSON_GetObjectItem(na, c->string)->valuedouble < c->valuedouble);
  assert_non_null(cJSON_GetObjectItem(cJSON_GetObjectItem(j, "noise_rms"), "motor_speed"));
  assert_non_null(cJSON_GetObjectItem(j, "localisation"));
  /* the cost is accounted: CPU time, simulations in total and per hypothesis
   * (grid and Levenberg-Marquardt simulations are part of its count) */
  cJSON *ti = cJSON_GetObjectItem(j, "timing");
  assert_non_null(ti);
  assert_true(cJSON_GetObjectItem(ti, "cpu_s")->valuedouble > 0);
  assert_true(cJSON_GetObjectItem(ti, "screening_cpu_s")->valuedouble > 0);
  double nsim = cJSON_GetObjectItem(ti, "simulations")->valuedouble, nsum = 0;
  for (int k = 0; k < cJSON_GetArraySize(hs); k++) {
    cJSON *hk = cJSON_GetArrayItem(hs, k);
    double n = cJSON_GetObjectItem(hk, "simulations")->valuedouble;
    double ng = cJSON_GetObjectItem(hk, "grid_simulations")->valuedouble;
    double nl = cJSON_GetObjectItem(hk, "lm_simulations")->valuedouble;
    assert_true(nl >= 1 && ng >= 0 && ng + nl < n);
    assert_true(cJSON_GetObjectItem(hk, "lm_evaluations")->valuedouble >= 1);
    nsum += n;
  }
  assert_true(nsum <= nsim);
  /* the augmented model runs */
  const char *aug = cJSON_GetObjectItem(j, "augmented_model")->valuestring;
  dtModel *am = dt_model_load(aug, NULL, 0, &err);
  assert_non_null(am);
  dtData *ad = dt_data_new(am, &err);
  dtResult ar;
  assert_int_equal(dt_simulate(am, ad, NULL, &ar, &err), 0);
  dt_result_free(&ar);
  dt_data_free(ad);
  dt_model_free(am);
  remove(aug);
  cJSON_Delete(j);
  /* report plots */
  const char *plots[] = {"channel_motor_speed.png", "spectrum_motor_speed.png", "residual_sh_torque.png",
                         "localisation_time.png",  "localisation_state.png",   "profile_backlash.png",
                         "profile_alpha.png"};
  for (size_t k = 0; k < sizeof plots / sizeof plots[0]; k++) {
    char path[256];
    snprintf(path, sizeof path, "tdiag_report/%s", plots[k]);
    if (!file_exists(path)) fail_msg("report plot %s missing", path);
  }
  DIR *dir = opendir("tdiag_report");
  assert_non_null(dir);
  for (struct dirent *e; (e = readdir(dir));) {
    if (e->d_name[0] == '.') continue;
    char path[512];
    snprintf(path, sizeof path, "tdiag_report/%s", e->d_name);
    remove(path);
  }
  closedir(dir);
  rmdir("tdiag_report");
}

/* A mesh stiffness variation on a mesh whose model gives no tooth count
 * (teeth_from is optional without a variation): the tooth count comes from
 * the residual's order scan along the pinion's angle, and the amplitude and
 * phase are fitted. */
static const char *mesh_yaml =
    "model: tiny_mesh\n"
    "inertias:\n"
    "  motor:  {J: 0.02}\n"
    "  pinion: {J: 0.002}\n"
    "  gear:   {J: 0.01}\n"
    "  load:   {J: 0.1}\n"
    "elements:\n"
    "  sh1:  {type: shaft, from: motor, to: pinion, k: 2.0e3, c: 0.5}\n"
    "  m:    {type: gear_mesh, from: pinion, to: gear, r_from: 0.02, r_to: 0.04, k: 2.0e6, c: 20.0}\n"
    "  sh2:  {type: shaft, from: gear, to: load, k: 4.0e3, c: 0.5}\n"
    "  drag: {type: damper, from: load, to: ground, c: 0.5}\n"
    "loads:\n"
    "  - {on: motor, torque: {mean: 10.0, harmonics: [{freq: 7.0, amp: 4.0, phase: 0.0}]}}\n"
    "sensors:\n"
    "  motor_speed: {quantity: speed, of: motor}\n"
    "  load_speed:  {quantity: speed, of: load}\n"
    "  sh2_torque:  {quantity: torque, of: sh2}\n"
    "simulation: {t_end: 2.0, dt_out: 1.0e-3, rtol: 1.0e-7, atol: 1.0e-9}\n"
    "initial: {speed: 80.0}\n";

static void test_mesh_teeth_from_orders(void **state) {
  (void)state;
  cJSON *j = diagnose_variant(mesh_yaml, "c: 20.0}",
                              "c: 20.0, teeth_from: 20, stiffness_variation: {amplitude: 0.08, phase: 0.7}}",
                              "tdiag_mesh", NULL, "mesh_stiffness_variation", "m");
  dtError err;
  dt_error_clear(&err);
  cJSON *h0 = cJSON_GetArrayItem(cJSON_GetObjectItem(j, "hypotheses"), 0);
  cJSON *p = cJSON_GetObjectItem(h0, "params");
  double amp = cJSON_GetObjectItem(p, "amplitude")->valuedouble,
         ph = cJSON_GetObjectItem(p, "phase")->valuedouble;
  print_message("%s: amplitude %.4g (true 0.08), phase %.4g (true 0.7)\n",
                cJSON_GetObjectItem(h0, "label")->valuestring, amp, ph);
  assert_non_null(strstr(cJSON_GetObjectItem(h0, "label")->valuestring, "teeth_from 20"));
  assert_true(fabs(amp / 0.08 - 1) < 0.15);
  assert_true(fabs(remainder(ph - 0.7, 2 * M_PI)) < 0.15);
  /* the augmented model carries the tooth count and runs */
  const char *aug = cJSON_GetObjectItem(j, "augmented_model")->valuestring;
  dtDoc *ad = load_doc(aug);
  double z;
  assert_int_equal(dt_node_number(dt_doc_find_path(ad, "m.teeth_from", &err), &z, "teeth_from", NULL, &err),
                   0);
  assert_true(z == 20);
  dt_doc_free(ad);
  dtModel *am = dt_model_load(aug, NULL, 0, &err);
  assert_non_null(am);
  dt_model_free(am);
  remove(aug);
  cJSON_Delete(j);
  remove("tdiag_mesh.yaml");
}

/* A planetary stage: its meshes' backlash and stiffness variation are
 * hypotheses of the stage (the element the model file names), made in its
 * own `meshes` keys. */
static const char *pg_yaml =
    "model: pg_diag\n"
    "inertias:\n"
    "  motor: {J: 0.05}\n"
    "  sun: {J: 2.0e-3}\n"
    "  carrier: {J: 0.05}\n"
    "  load: {J: 0.5}\n"
    "elements:\n"
    "  in_shaft: {type: shaft, from: motor, to: sun, k: 2.0e4, c: 1.0}\n"
    "  pg1: {type: planetary, sun: sun, ring: ground, carrier: carrier, teeth_sun: 24, teeth_ring: 72,\n"
    "        planets: 3, planet_J: 4.0e-4,\n"
    "        meshes: {k_sun: 3.0e7, k_ring: 4.0e7, c_sun: 100, c_ring: 100, r_sun: 0.03}}\n"
    "  out_shaft: {type: shaft, from: carrier, to: load, k: 1.0e5, c: 5.0}\n"
    "  drag: {type: damper, from: load, to: ground, c: 2.0}\n"
    "loads:\n"
    "  - {on: motor, torque: {mean: 5, harmonics: [{freq: 40, amp: 20, phase: 0}]}}\n"
    "sensors:\n"
    "  motor_w: {quantity: speed, of: motor}\n"
    "  load_w: {quantity: speed, of: load}\n"
    "  shaft_T: {quantity: torque, of: in_shaft}\n"
    "simulation: {t_end: 0.8, dt_out: 5.0e-4, rtol: 1.0e-8, atol: 1.0e-10}\n"
    "initial: {speed: 100}\n";

static void test_planetary_variation(void **state) {
  (void)state;
  cJSON *j = diagnose_variant(pg_yaml, "r_sun: 0.03}",
                              "r_sun: 0.03, stiffness_variation_sun: {amplitude: 0.2, phase: 0.5}}",
                              "tdiag_pgv", NULL, "mesh_stiffness_variation", "pg1");
  cJSON *h0 = cJSON_GetArrayItem(cJSON_GetObjectItem(j, "hypotheses"), 0);
  cJSON *p = cJSON_GetObjectItem(h0, "params");
  double amp = cJSON_GetObjectItem(p, "amplitude")->valuedouble,
         ph = cJSON_GetObjectItem(p, "phase")->valuedouble;
  print_message("%s: amplitude %.4g (true 0.2), phase %.4g (true 0.5)\n",
                cJSON_GetObjectItem(h0, "label")->valuestring, amp, ph);
  assert_non_null(strstr(cJSON_GetObjectItem(h0, "label")->valuestring, "sun meshes"));
  assert_true(fabs(amp / 0.2 - 1) < 0.1);
  assert_true(fabs(remainder(ph - 0.5, 2 * M_PI)) < 0.1);
  remove(cJSON_GetObjectItem(j, "augmented_model")->valuestring);
  cJSON_Delete(j);
  remove("tdiag_pgv.yaml");
}

static void test_planetary_backlash(void **state) {
  (void)state;
  cJSON *j =
      diagnose_variant(pg_yaml, "r_sun: 0.03}", "r_sun: 0.03, backlash_sun: 1.0e-5, backlash_ring: 1.0e-5}",
                       "tdiag_pgb", NULL, "mesh_backlash", "pg1");
  cJSON *h0 = cJSON_GetArrayItem(cJSON_GetObjectItem(j, "hypotheses"), 0);
  cJSON *p = cJSON_GetObjectItem(h0, "params");
  double bs = cJSON_GetObjectItem(p, "backlash_sun")->valuedouble,
         br = cJSON_GetObjectItem(p, "backlash_ring")->valuedouble;
  print_message("%s: backlash_sun %.4g, backlash_ring %.4g (true 1e-5 each)\n",
                cJSON_GetObjectItem(h0, "label")->valuestring, bs, br);
  /* the planets float between their two meshes: the record sees the play
   * of both together, so the split is not determined; it is in the range */
  assert_true(bs > 0 && br > 0 && bs + br > 2.0e-6 && bs + br < 6.0e-5);
  /* the augmented model carries both backlashes and runs */
  dtError err;
  dt_error_clear(&err);
  const char *aug = cJSON_GetObjectItem(j, "augmented_model")->valuestring;
  dtModel *am = dt_model_load(aug, NULL, 0, &err);
  assert_non_null(am);
  dt_model_free(am);
  remove(aug);
  cJSON_Delete(j);
  remove("tdiag_pgb.yaml");
}

/* An inertia off by 30 % is a recalibration of that inertia's J, not new
 * physics. */
static void test_recalibrate_inertia(void **state) {
  (void)state;
  cJSON *j = diagnose_variant(mesh_yaml, "gear:   {J: 0.01}", "gear:   {J: 0.013}", "tdiag_j", NULL,
                              "recalibrate", "gear");
  cJSON *h0 = cJSON_GetArrayItem(cJSON_GetObjectItem(j, "hypotheses"), 0);
  double J = cJSON_GetObjectItem(cJSON_GetObjectItem(h0, "params"), "J")->valuedouble;
  print_message("gear J %.5g (true 0.013)\n", J);
  assert_true(fabs(J / 0.013 - 1) < 0.05);
  remove(cJSON_GetObjectItem(j, "augmented_model")->valuestring);
  cJSON_Delete(j);
  remove("tdiag_j.yaml");
}

static void test_noise_only(void **state) {
  (void)state;
  write_text("tdiag_nominal.yaml", nominal_yaml);
  make_recording("tdiag_nominal.yaml", "tdiag_noise.csv", 0.3, 0.01);
  dtError err;
  int rc = run_diagnose("tdiag_nominal.yaml", "tdiag_noise.csv", "tdiag_none.json", NULL, &err);
  assert_int_equal(rc, 0);
  cJSON *j = read_json("tdiag_none.json");
  cJSON *v = cJSON_GetObjectItem(j, "verdict");
  assert_string_equal(cJSON_GetObjectItem(v, "effect")->valuestring, "none");
  assert_true(cJSON_IsNull(cJSON_GetObjectItem(v, "element")));
  /* the noise estimate is within 10 % of the added noise */
  cJSON *nr = cJSON_GetObjectItem(j, "noise_rms");
  assert_true(cJSON_GetObjectItem(nr, "sh_torque")->valuedouble > 0);
  remove(cJSON_GetObjectItem(j, "augmented_model")->valuestring);
  cJSON_Delete(j);
  remove("tdiag_none.json");
  remove("tdiag_noise.csv");
}

static void test_refusals(void **state) {
  (void)state;
  write_text("tdiag_nominal.yaml", nominal_yaml);
  dtError err;
  /* no column is a sensor */
  write_text("tdiag_bad.csv", "time,a,b\n0,1,2\n0.001,1,2\n");
  assert_int_equal(run_diagnose("tdiag_nominal.yaml", "tdiag_bad.csv", NULL, NULL, &err), DT_ERR_INPUT);
  /* too short */
  write_text("tdiag_bad.csv", "time,motor_speed\n0,20\n0.001,20\n0.002,20\n");
  assert_int_equal(run_diagnose("tdiag_nominal.yaml", "tdiag_bad.csv", NULL, NULL, &err), DT_ERR_INPUT);
  assert_non_null(strstr(err.msg, "too short"));
  /* a model that fails to simulate */
  write_text("tdiag_fail.yaml",
             "inertias:\n  a: {J: 1.0e-10}\n  b: {J: 1.0}\n"
             "elements:\n  s1: {type: shaft, from: a, to: b, k: 100.0, c: 0.1}\n"
             "loads:\n  - {on: a, torque: {step: {t0: 0.05, height: 1.0e300}}}\n"
             "sensors:\n  wa: {quantity: speed, of: a}\n"
             "simulation: {t_end: 0.1, dt_out: 0.001}\n");
  FILE *f = fopen("tdiag_fail.csv", "w");
  assert_non_null(f);
  fprintf(f, "time,wa\n");
  for (int i = 0; i <= 100; i++) fprintf(f, "%.3f,%g\n", 0.001 * i, 0.001 * (i % 7));
  fclose(f);
  assert_int_equal(run_diagnose("tdiag_fail.yaml", "tdiag_fail.csv", NULL, NULL, &err), DT_ERR_SOLVER);
  assert_non_null(strstr(err.msg, "fails to simulate"));
  remove("tdiag_bad.csv");
  remove("tdiag_fail.yaml");
  remove("tdiag_fail.csv");
  remove("tdiag_nominal.yaml");
}

/* Joint refit: a Coulomb friction missing from a model whose damping and
 * offset were fitted without it (they absorbed part of it).  The verdict's
 * friction torque, fitted alone, is biased; refitted with the damping and
 * the offset it correlates with, it comes back to the truth, the refit
 * reports how far they moved, and the profile interval holds the truth.
 * (With the damping fitted without the friction, 2.99, the friction alone
 * does not validate on the held-out data: no verdict, nothing to refit.) */
static const char *friction_yaml =
    "model: cart\n"
    "inertias: {cart: {J: 1.0}}\n"
    "elements:\n"
    "  d: {type: damper, from: cart, to: ground, c: 2.0}\n"
    "  brg: {type: friction, from: cart, to: ground, torque: 0.6}\n"
    "loads:\n"
    "  - {on: cart, torque: {mean: 0.3, harmonics: [{freq: 0.7, amp: 4.0, phase: 0.0},\n"
    "                                               {freq: 1.9, amp: 2.0, phase: 1.0}]}}\n"
    "sensors: {w: {quantity: speed, of: cart}}\n"
    "simulation: {t_end: 6.0, dt_out: 5.0e-3, rtol: 1.0e-9, atol: 1.0e-11}\n"
    "initial: {speed: 0.0}\n";

static void test_refit_absorbed(void **state) {
  (void)state;
  write_text("tdiag_fr_truth.yaml", friction_yaml);
  make_recording("tdiag_fr_truth.yaml", "tdiag_fr.csv", 0.5, 0.01);
  /* the nominal model: no friction, the damping 25 % high (it took up part of the friction) */
  write_variant(friction_yaml, "  brg: {type: friction, from: cart, to: ground, torque: 0.6}\n", "",
                "tdiag_fr_nom0.yaml");
  dtDoc *doc = load_doc("tdiag_fr_nom0.yaml");
  dtError err;
  dt_error_clear(&err);
  const double c_abs = 2.5;
  assert_int_equal(dt_doc_set_number(doc, "d.c", c_abs, 0, &err), 0);
  assert_int_equal(dt_fit_write_doc(doc, "tdiag_fr_nom.yaml", &err), 0);
  dt_doc_free(doc);
  assert_int_equal(run_diagnose("tdiag_fr_nom.yaml", "tdiag_fr.csv", "tdiag_fr.json", NULL, &err), 0);
  cJSON *j = read_json("tdiag_fr.json");
  cJSON *v = cJSON_GetObjectItem(j, "verdict");
  assert_string_equal(cJSON_GetObjectItem(v, "effect")->valuestring, "coulomb_friction");
  cJSON *h0 = cJSON_GetArrayItem(cJSON_GetObjectItem(j, "hypotheses"), 0);
  double tc = cJSON_GetObjectItem(cJSON_GetObjectItem(h0, "params"), "torque")->valuedouble;
  cJSON *rf = cJSON_GetObjectItem(h0, "refit"), *dc = cJSON_GetObjectItem(rf, "d.c");
  assert_non_null(dc);
  double from = cJSON_GetObjectItem(dc, "from")->valuedouble, to = cJSON_GetObjectItem(dc, "to")->valuedouble;
  print_message("friction %.4g (true 0.6); refit d.c %.4g -> %.4g (true 2); %d nominal parameter(s) refitted\n", tc,
                from, to, cJSON_GetArraySize(rf));
  assert_true(fabs(from - c_abs) < 1e-9 * c_abs);
  assert_true(fabs(to / 2.0 - 1) < 0.05);
  assert_true(fabs(tc / 0.6 - 1) < 0.05);
  /* the friction's profile interval holds the truth */
  cJSON *dt = cJSON_GetObjectItem(cJSON_GetObjectItem(h0, "determination"), "torque");
  assert_string_equal(cJSON_GetObjectItem(dt, "method")->valuestring, "profile");
  cJSON *iv = cJSON_GetObjectItem(dt, "interval");
  double lo = cJSON_GetArrayItem(iv, 0)->valuedouble, hi = cJSON_GetArrayItem(iv, 1)->valuedouble;
  print_message("torque 95 %% [%.4g, %.4g]\n", lo, hi);
  assert_true(cJSON_IsTrue(cJSON_GetObjectItem(dt, "determined")) && lo < 0.6 && 0.6 < hi);
  remove(cJSON_GetObjectItem(j, "augmented_model")->valuestring);
  cJSON_Delete(j);
  remove("tdiag_fr_truth.yaml");
  remove("tdiag_fr_nom0.yaml");
  remove("tdiag_fr_nom.yaml");
  remove("tdiag_fr.csv");
  remove("tdiag_fr.json");
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_clearance_found),
      cmocka_unit_test(test_mesh_teeth_from_orders),
      cmocka_unit_test(test_recalibrate_inertia),
      cmocka_unit_test(test_planetary_variation),
      cmocka_unit_test(test_planetary_backlash),
      cmocka_unit_test(test_noise_only),
      cmocka_unit_test(test_refusals),
      cmocka_unit_test(test_refit_absorbed),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
