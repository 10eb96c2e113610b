/* dtsim solver: the start of a run and its guards (dt_init.c), above
 * stickslip.c: the initial state (dt_initial_state itself is public, in
 * dt_sim.h), initial magnitudes refused before integrating, a Jacobian that
 * overflows, the failure message naming the element changing fastest.
 * Private to solver/. */
#ifndef DT_INIT_H
#define DT_INIT_H

#include "dt_stickslip.h"

/* Discrete states of the elements with contact brackets (splines, meshes)
 * from the continuous state y at t (at a start; events update them). */
void dt_update_brackets(const dtModel *m, dtData *d, double t, const double *y);

/* Refuse an initial state y0 whose magnitudes overflow in the products the
 * integration forms: every angle and speed finite, the angle reach
 * |theta| + |w| t_end and the kinetic energy J w^2 of every inertia within
 * the range of doubles.  0, or DT_ERR_INPUT naming the inertia. */
int dt_guard_initial(const dtModel *m, const double *y0, double t_end, dtError *err);

/* Jacobian values vals (m->nnz, just evaluated into d) all finite: -1.
 * Else the element whose tangent made the first non-finite value overflow
 * (the steepest of those at its row and column; its largest |dQ| into
 * *slope), or -2 when no element owns that entry. */
int dt_guard_jac(const dtModel *m, const dtData *d, const double *vals, double *slope);

/* Element whose torque changes fastest at (t, y): |dT/dt| = |dQ_to . xdot|
 * into *rate (HUGE_VAL when it is not finite: such an element wins).  -1 when
 * the state cannot be evaluated. */
int dt_guard_fastest(const dtModel *m, dtData *d, double t, const double *y, double *rate);

/* Fill err with DT_ERR_SOLVER: "<what>: element 'E' (type) was changing
 * fastest (|dT/dt| = R N.m/s)" at the last accepted state (t, y); when the
 * rate is not finite it says which angle, speed, torque or acceleration
 * overflowed instead of printing nan.  jelem >= 0 (from dt_guard_jac): that
 * element is named as the one whose tangent (slope) overflowed.  Returns
 * DT_ERR_SOLVER. */
int dt_guard_fail(const dtModel *m, dtData *d, double t, const double *y, int jelem, double slope,
                  const char *what, dtError *err);

/* Element with the shortest time scale 1 / max(sqrt(|dQ/dtheta| / J),
 * |dQ/dw| / J) over its nodes' inertias, at the state d was last evaluated
 * at; the time scale [s] into *tscale.  -1 if none. */
int dt_guard_stiffest(const dtModel *m, const dtData *d, double *tscale);

/* dt_guard_fail for a stalled integration (steps at the round-off of t):
 * the message also names the stiffest element and its time scale, the
 * shortest of: stiff/ts (as the last Jacobian saw them; stiff -1: none), at
 * (t, y), and at states just ahead along the trajectory (up to 1e-6 scale
 * [s] later), where the trial steps that fail reach a contact. */
int dt_guard_stall(const dtModel *m, dtData *d, double t, const double *y, int stiff, double ts, double scale,
                   const char *what, dtError *err);

#endif
