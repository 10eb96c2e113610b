/* dtsim solver: evaluation of the network at a state (dt_eval.c), above lossy.c. */
#ifndef DT_EVAL_H
#define DT_EVAL_H

#include "dt_lossy.h"

/* Forces, accelerations (stuck clusters respected); with links != 0 also the
 * torques of rigid and stuck elements (linkT). */
int dt_eval_state(const dtModel *m, dtData *d, double t, const double *y, int links);

#endif
