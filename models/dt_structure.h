/* dtsim: model structure built once at compile time: rigid bodies, state and
 * root layout, and the CSR sparsity pattern of the Jacobian (every diagonal
 * entry present, so that I - gamma*J keeps one pattern for KLU). */
#ifndef DT_STRUCTURE_H
#define DT_STRUCTURE_H

#include "../core/dt_model.h"

/* Fill bodies, offsets and pattern of a parsed model. 0 or DT_ERR_INPUT. */
int dt_model_build_structure(dtModel *m, dtError *err);

#endif
