/* dtsim solver: lossy gears (lossy.c), above dt_kin.c in the solver chain. */
#ifndef DT_LOSSY_H
#define DT_LOSSY_H

#include "dt_internal.h"

/* After the groups changed: the rolling gears and their torque functionals. */
void dt_lg_prepare(const dtModel *m, dtData *d);
/* Loss torques of the rolling gears at the current forces (tau, F, alpha
 * without losses): solves the small linear system, adds -tau_loss on each
 * gear's `from` and recomputes the accelerations. */
void dt_lg_apply(const dtModel *m, dtData *d, const double *y);
/* Their Jacobian contribution, added to the raw force rows (before M^-1). */
void dt_lg_jac(const dtModel *m, dtData *d, const double *y, double *vals);
/* Stuck gear e: holding torque L and its limits (after dt_eval_links). */
void dt_lg_stuck(const dtModel *m, const dtData *d, int e, double *L, double *Lmax, double *Lmin);
/* Root functions of lossy gear e (2 values). */
void dt_lg_roots(const dtModel *m, const dtData *d, int e, const double *y, double *g);
/* tau_eta of rolling gear e at y (its sign picks the driving side) and a
 * small hysteresis scale eps. */
double dt_lg_tau_eta(const dtModel *m, const dtData *d, int e, const double *y, double *eps);

#endif
