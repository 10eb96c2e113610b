/* libFuzzer harness: `--set PATH=VALUE` overrides on a model.  The input is
 * override lines, a line "%%", then the model's YAML (without "%%" the whole
 * input is overrides on a fixed model); overrides are applied as
 * dt_doc_apply_sets does for `dtsim run --set` and the result compiled. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "models/dt_loader.h"
#include "models/dt_model_api.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static const char BASE[] =
    "inertias: {motor: {J: 0.02}, load: {J: 0.5}}\n"
    "elements:\n"
    "  sp1: {type: spline, from: motor, to: load, teeth: 4, k_tooth: 1e5, c: 1, backlash: 1e-3,\n"
    "        spacing_errors: {pattern: linear, alpha: 0.2}, G: exact}\n"
    "  d: {type: damper, from: load, to: ground, c: 1}\n"
    "loads: [{on: motor, torque: {mean: 5, harmonics: [{freq: 50, amp: 1}]}}]\n"
    "sensors: {w: {quantity: speed, of: load}}\n"
    "simulation: {t_end: 0.1, dt_out: 0.01}\n";

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  char *text = malloc(size + 1);
  if (!text) return 0;
  memcpy(text, data, size);
  text[size] = '\0';
  char *yaml = strstr(text, "\n%%\n");
  if (yaml) {
    *yaml = '\0';
    yaml += 4;
  }
  const char *sets[64];
  int nsets = 0;
  for (char *s = text, *nl; s && nsets < 64; s = nl ? nl + 1 : NULL) {
    nl = strchr(s, '\n');
    if (nl) *nl = '\0';
    if (*s) sets[nsets++] = s;
  }
  dtError err;
  dt_error_clear(&err);
  dtDoc *doc = dt_doc_load_string(yaml ? yaml : BASE, "fuzz.yaml", ".", &err);
  if (doc && dt_doc_apply_sets(doc, sets, nsets, &err) == 0) dt_model_free(dt_model_compile(doc, &err));
  dt_doc_free(doc);
  free(text);
  return 0;
}
