/* libFuzzer harness: a model file (YAML text) through the loader, the
 * validation and the compiler (dt_doc_load_string -> dt_model_compile), as
 * `dtsim run` reads it.  Any crash, sanitizer report, leak or timeout is a
 * finding; a refused input is the expected outcome of most inputs.  Table
 * files named by an input resolve against the working directory (.ci/test
 * runs the harness in an empty one). */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "models/dt_loader.h"
#include "models/dt_model_api.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  char *text = malloc(size + 1);
  if (!text) return 0;
  memcpy(text, data, size);
  text[size] = '\0';
  dtError err;
  dt_error_clear(&err);
  dtDoc *doc = dt_doc_load_string(text, "fuzz.yaml", ".", &err);
  if (doc) {
    dtModel *m = dt_model_compile(doc, &err);
    dt_model_free(m);
    dtDoc *c = dt_doc_clone(doc);
    char *w = c ? dt_doc_write_string(c) : NULL;
    free(w);
    dt_doc_free(c);
  }
  dt_doc_free(doc);
  free(text);
  return 0;
}
