/* dtsim: model structure built once at compile time: rigid bodies, state and
 * root layout, and the CSR sparsity pattern of the Jacobian (every diagonal
 * entry present, so that I - gamma*J keeps one pattern for KLU). */
#ifndef DT_STRUCTURE_H
#define DT_STRUCTURE_H

#include "../core/dt_model.h"

/* Fill bodies, offsets and pattern of a parsed model. 0 or DT_ERR_INPUT. */
int dt_model_build_structure(dtModel *m, dtError *err);

/* The values of the generalised mass matrix (body[].J and the dense blocks
 * mb_M) from the inertias' J, on the structure already built; checks that
 * every body has mass and every block is positive definite.  Called by the
 * structure builder and after a parameter change of a J. 0 or DT_ERR_INPUT. */
int dt_model_mass_values(dtModel *m, dtError *err);

/* The relative speed of stick-slip element el (w_from - w_to; a lossy gear:
 * w_from) over the body coordinates: sum_q ts[q] w_{tb[q]}, terms that cancel
 * dropped; returns their number (arrays of 2 DT_MAXTERM). */
int dt_model_wrel_terms(const dtModel *m, const dtElem *el, int *tb, double *ts);

#endif
