/* dtsim: operating point and linearised modes of a compiled model.
 *
 * Operating point: the state where the mean loads (dt_signal_mean, times a
 * load scale) balance.  The network splits into parts joined by elements
 * that tie speeds in steady rotation (elastic elements, rigid links, locked
 * clutches).  Parts joined by elements whose torque depends on a speed
 * difference (dampers, slipping friction with a slope) are one component
 * for the steady state: a damper transmits torque at a speed difference.  A
 * component tied to ground is in static equilibrium (speed 0).  A floating
 * one rotates steadily at the speeds where its speed-dependent torques
 * (drag, and the slip of the dampers inside it) balance the drive, or, when
 * nothing depends on its speed, accelerates uniformly (every inertia at the
 * same angular acceleration, scaled by its speed ratio; the dampers inside
 * it carry the torques that accelerate what lies beyond them); its angle
 * gauge is fixed at 0 on a reference inertia of each part.  Solved by damped
 * Newton (Levenberg-Marquardt regularised, backtracking) on the model's own
 * torques with a KLU factorisation of the tangent.  The torques of rigid
 * links and locked clutches come from the same balance (each inertia's
 * element torques, mean loads and inertia torque, cut link by link), so a
 * locked clutch carries what the element behind it delivers.  A lossy gear
 * is an ideal ratio here (its losses are not in the balance).
 *
 * Linearisation: at the operating point every element's tangent (its
 * Jacobian through the element table; at a kink the side the element's
 * load is on; a mesh's stiffness averaged over the mesh period) gives K and
 * C in the generalised coordinates (rigid links eliminated, engaged clutches
 * between two inertias locked, massless coordinates condensed statically);
 * M is the generalised mass matrix.  Coulomb friction that slips adds no
 * stiffness and no damping.  A load that follows a shaft's angle (an order
 * harmonic, a table of torque against angle) enters the operating point at
 * its mean over a revolution (0 for a harmonic) and adds no stiffness: its
 * slope dT/dtheta averages out over a revolution (dtModes.note says so). */
#ifndef DT_LINEAR_H
#define DT_LINEAR_H

#include <stddef.h>

#include "../core/dt_model.h"

typedef struct dtOpOptions {
  double load_scale; /* mean loads times this (set it: 1 for the model's loads) */
  double speed;      /* speed guess of the model's `initial` inertia [rad/s] for floating
                         components; NAN: the model's initial speed (0 if none) */
  double tol;        /* torque residual tolerance relative to the load scale; 0: 1e-10 */
  int max_iter;      /* 0: 200 */
} dtOpOptions;

enum { DT_OP_STATIC = 0, DT_OP_STEADY = 1, DT_OP_ACCEL = 2 };

typedef struct dtOpPoint {
  int nstate;
  double *y;          /* state (m->nstate): body angles (gauge 0 on each floating component's
                         reference) and speeds; usable as dtSimOptions.y0 */
  int ncomp;          /* components (parts joined by dampers counted as one) */
  int *comp_of;       /* per inertia: its component */
  int *comp_kind;     /* per component: DT_OP_STATIC, DT_OP_STEADY or DT_OP_ACCEL */
  int *comp_ref;      /* per component: reference inertia (its speed is comp_speed) */
  double *comp_speed; /* per component: speed of the reference inertia [rad/s] */
  double *comp_accel; /* per component: acceleration of the reference inertia [rad/s²] */
  double *ratio;      /* per inertia: w_i / w_ref of its component (0 if it stands; steady:
                         the solution's speeds, slip of dampers included; accelerating: the
                         ratio of the accelerations) */
  double *torque;     /* per element: transmitted torque (T on `to`) [N·m] */
  double *rel;        /* per element: relative angle phi [rad] (gear mesh: delta [m]) */
  double *contact;    /* per element: teeth in contact (spline: loaded side), 1/0 for a
                         mesh or clearance in contact or not; NAN where it means nothing */
  int *locked;        /* per element: 1 if a stick-slip element is locked at the point */
  int iterations;
  double residual; /* max |torque residual| [N·m] */
} dtOpPoint;

/* Operating point of m.  0, DT_ERR_INPUT (bad options) or DT_ERR_SOLVER
 * (no convergence: the message says the residual and the element with the
 * largest torque imbalance).  Free with dt_op_free. */
int dt_operating_point(const dtModel *m, const dtOpOptions *o, dtOpPoint *op, dtError *err);
void dt_op_free(dtOpPoint *op);

typedef struct dtModesOptions {
  int max_shapes;   /* shapes and energy shares for the lowest k modes;
                         0: all modes when n <= 500, else the lowest 20 */
  int dense_limit;  /* coordinates above which the banded solver is used; 0: 1000;
                         < 0: always banded */
  int damped_limit; /* coordinates up to which the damped problem is solved in
                         state space (dgeev); above: modal estimate; 0: 500 */
} dtModesOptions;

typedef struct dtModes {
  int n;            /* linear coordinates */
  int nmodes;       /* modes (all n), ascending frequency */
  double *freq_hz;  /* undamped natural frequencies [Hz] (0 for rigid-body modes) */
  int *rigid;       /* 1: rigid-body mode */
  double *zeta;     /* damping ratio of each mode (NAN for rigid-body modes) */
  double *dfreq_hz; /* damped natural frequency [Hz] (NAN where overdamped / rigid) */
  int nshape;       /* modes with shapes: the lowest nshape */
  int ninertia, nelem;
  double *shape;          /* nshape x ninertia: angle of every inertia, max |.| = 1, largest > 0 */
  double *energy;         /* nshape x nelem: strain-energy share of every element (sums to 1) */
  int *govern;            /* per shaped mode: element with the largest share (-1: rigid mode) */
  char method[96];        /* "dense dsygv" | "banded dsbgvx (bandwidth b after RCM)" */
  char damped_method[96]; /* "state-space dgeev" | "modal estimate phi'C phi / (2 w phi'M phi)" */
  double *K, *C, *M;      /* dense n x n linear matrices (row major) when n <= dense_limit, else NULL */
  double *T;              /* ninertia x n: inertia angles from linear coordinates (dense path) */
  int *number;            /* per mode: its number among the elastic modes, 1.. (0: rigid-body);
                             the one numbering of modes, compare and campbell */
  int nrigid;             /* rigid-body modes (listed apart, not numbered) */
  char note[400];         /* how loads that follow a shaft's angle enter ("" if none) */
} dtModes;

/* Modes of m linearised at op.  0 or an error (DT_ERR_SOLVER if LAPACK
 * fails, DT_ERR_MEMORY).  Free with dt_modes_free. */
int dt_modes(const dtModel *m, const dtOpPoint *op, const dtModesOptions *o, dtModes *md, dtError *err);
void dt_modes_free(dtModes *md);

/* Text of mode k's damped frequency for users: "%.6g" Hz, "overdamped"
 * (zeta >= 1: no oscillation) or "-" (rigid-body mode, damping not
 * computed); never "nan".  Returns buf. */
const char *dt_modes_fd_text(const dtModes *md, int k, char *buf, size_t n);
/* Text of a damping ratio: "%.4g" or "-" when unknown.  Returns buf. */
const char *dt_zeta_text(double zeta, char *buf, size_t n);

/* Speed ratio w_i / w_ref of every inertia tied to ref in steady rotation
 * (0 for inertias not tied to it).  0 or DT_ERR_MEMORY. */
int dt_speed_ratios(const dtModel *m, int ref, double *ratio, dtError *err);

/* The speed an element's excitation order counts revolutions of, per unit
 * reference speed, from the inertias' speed ratios: |ratio[from]|, or for an
 * element measured in its support's frame (a planet's mesh, a compliant
 * planetary) |ratio[from] - ratio[support]| (ground: 0).  Its mesh order is
 * excite_order times this. */
double dt_excite_ratio(const dtElem *el, const double *ratio);

#endif
