/* libFuzzer harness: a recording (CSV) through dt_recording_load against a
 * fixed model with speed, angle, torque, contact and mode sensors and a
 * table-driven input column, as `dtsim fit --data` and `dtsim diagnose
 * --data` read it.  The input is written to an in-memory file (memfd). */
#define _GNU_SOURCE
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <unistd.h>

#include "analysis/dt_fit.h"
#include "models/dt_loader.h"
#include "models/dt_model_api.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static const char MODEL[] =
    "inertias: {motor: {J: 0.02}, load: {J: 0.5}}\n"
    "elements:\n"
    "  sp1: {type: spline, from: motor, to: load, teeth: 4, k_tooth: 1e5, c: 1, backlash: 1e-3, G: exact}\n"
    "  cl: {type: clutch, from: load, to: ground, fn_max: 10, mu: 0.3}\n"
    "loads: [{on: motor, torque: 5}]\n"
    "sensors:\n"
    "  w: {quantity: speed, of: load}\n"
    "  phi: {quantity: angle, of: motor}\n"
    "  t: {quantity: torque, of: sp1}\n"
    "  n: {quantity: teeth_in_contact, of: sp1}\n"
    "  mode: {quantity: mode, of: cl}\n"
    "simulation: {t_end: 0.1, dt_out: 0.01}\n";

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  /* the model is compiled once (harness state: still reachable at exit) */
  static dtDoc *doc;
  static dtModel *m;
  dtError err;
  dt_error_clear(&err);
  if (!m && (doc = doc ? doc : dt_doc_load_string(MODEL, "fuzz.yaml", ".", &err)) != NULL)
    m = dt_model_compile(doc, &err);
  int fd = m ? memfd_create("rec.csv", 0) : -1;
  if (fd >= 0 && write(fd, data, size) == (ssize_t)size) {
    char path[64];
    snprintf(path, sizeof path, "/proc/self/fd/%d", fd);
    dtRecording *r = dt_recording_load(path, m, doc, 4, &err);
    dt_recording_free(r);
  }
  if (fd >= 0) close(fd);
  return 0;
}
