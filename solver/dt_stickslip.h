/* dtsim solver: the stick/slip mode machine (stickslip.c), above dt_eval.c. */
#ifndef DT_STICKSLIP_H
#define DT_STICKSLIP_H

#include "dt_eval.h"

/* Stick-slip: rebuild clusters and groups from the modes. */
int dt_ss_clusters(const dtModel *m, dtData *d);
/* Stick-slip: make modes consistent at (t, y): tentatively stuck elements
 * that cannot hold are released. Projects y onto the stuck constraints.
 * Returns the number of mode changes. */
int dt_ss_resolve(const dtModel *m, dtData *d, double t, double *y);
/* Free <-> engaged switches at (t, y) (after a stop time or an engagement
 * root); new engagements start stuck when w_rel is 0, else slipping.
 * Returns the number of changes (call dt_ss_resolve afterwards). */
int dt_ss_engage(const dtModel *m, dtData *d, double t, const double *y);
/* Driving-side quadrants of rolling gears that have none yet (or all if
 * force != 0), from the sign of tau_eta at (t, y).  Returns changes. */
int dt_lg_quadrants(const dtModel *m, dtData *d, double t, const double *y, int force);

#endif
