/* dtsim tests: shared helpers (YAML in memory -> document -> model) that
 * fail the current cmocka test with the library's message.  Include after
 * <cmocka.h>; define DT_TEST_NAME (the file name shown in messages) first. */
#ifndef DT_TEST_UTIL_H
#define DT_TEST_UTIL_H

#include <math.h>
#include <stdint.h>

#include "core/dt_model.h"
#include "core/dt_node.h"
#include "models/dt_loader.h"

#ifndef DT_TEST_NAME
#define DT_TEST_NAME "test.yaml"
/* Deterministic pseudo-noise: 64-bit LCG (state *s) and Box-Muller. */
static inline double dt_test_urand(uint64_t *s) {
  *s = *s * 6364136223846793005ULL + 1442695040888963407ULL;
  return ((double)(*s >> 11) + 0.5) / 9007199254740992.0;
}
static inline double dt_test_grand(uint64_t *s) {
  double u1 = dt_test_urand(s), u2 = dt_test_urand(s);
  return sqrt(-2 * log(u1)) * cos(2 * M_PI * u2);
}

#endif

static inline dtDoc *parse_yaml(const char *yaml) {
  dtError err;
  dt_error_clear(&err);
  dtDoc *doc = dt_doc_load_string(yaml, DT_TEST_NAME, ".", &err);
#ifdef DT_SOURCE_DIR
  /* tables of the source tree (tests/models, examples) are trusted data */
  if (doc && dt_doc_add_data_path(doc, DT_SOURCE_DIR, &err)) {
    dt_doc_free(doc);
    doc = NULL;
  }
#endif
  if (!doc) {
    char buf[2048];
    fail_msg("YAML does not parse: %s\n%s", dt_error_format(&err, buf, sizeof buf), yaml);
  }
  return doc;
}

static inline dtModel *compile_doc(const dtDoc *doc) {
  dtError err;
  dt_error_clear(&err);
  dtModel *m = dt_model_compile(doc, &err);
  if (!m) {
    char buf[2048];
    fail_msg("model does not compile: %s", dt_error_format(&err, buf, sizeof buf));
  }
  return m;
}

static inline dtModel *compile_yaml(const char *yaml) {
  dtDoc *doc = parse_yaml(yaml);
  dtModel *m = compile_doc(doc);
  dt_doc_free(doc);
  return m;
}

static inline void set_path(dtDoc *doc, const char *path, const char *value) {
  dtError err;
  dt_error_clear(&err);
  if (dt_doc_set_path(doc, path, value, 1, &err)) {
    char buf[2048];
    fail_msg("cannot set %s=%s: %s", path, value, dt_error_format(&err, buf, sizeof buf));
  }
}

/* Deterministic pseudo-noise: 64-bit LCG (state *s) and Box-Muller. */
static inline double dt_test_urand(uint64_t *s) {
  *s = *s * 6364136223846793005ULL + 1442695040888963407ULL;
  return ((double)(*s >> 11) + 0.5) / 9007199254740992.0;
}
static inline double dt_test_grand(uint64_t *s) {
  double u1 = dt_test_urand(s), u2 = dt_test_urand(s);
  return sqrt(-2 * log(u1)) * cos(2 * M_PI * u2);
}

#endif
