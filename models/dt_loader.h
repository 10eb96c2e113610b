/* dtsim: model file (YAML) -> compiled dtModel. */
#ifndef DT_LOADER_H
#define DT_LOADER_H

#include "dt_model_api.h"
#include "../core/dt_node.h"

/* Load the model file at path, apply nsets overrides "path=value" (e.g.
 * "sp1.G=rigid", "m1.k=1.5e8", "simulation.t_end=0.5"), validate and compile.
 * Returns NULL with err filled (code DT_ERR_INPUT, file:line:column).
 * Caller frees with dt_model_free. */
dtModel *dt_model_load(const char *path, const char *const *sets, int nsets, dtError *err);
/* The same, with ndata more directories that table files may come from
 * besides the model file's directory tree (--data-path, DTSIM_DATA_PATH; see
 * dt_doc_add_data_path).  A directory that does not exist is an error. */
dtModel *dt_model_load_paths(const char *path, const char *const *sets, int nsets,
                             const char *const *data_path, int ndata, dtError *err);
/* Load the document at path and allow table files from data_path (as in
 * dt_model_load_paths).  Caller frees with dt_doc_free. */
dtDoc *dt_doc_load_paths(const char *path, const char *const *data_path, int ndata, dtError *err);

/* Compile an already parsed document (not modified). */
dtModel *dt_model_compile(const dtDoc *doc, dtError *err);

/* Apply "path=value" overrides to a document. */
int dt_doc_apply_sets(dtDoc *doc, const char *const *sets, int nsets, dtError *err);

#endif
