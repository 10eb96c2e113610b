/* dtsim solver internals: the dtData layout and evaluation routines shared
 * by the CVODE driver (dt_sim.c), the evaluator (dt_eval.c), the stick/slip
 * mode machine (stickslip.c) and the lossy gears (lossy.c). */
#ifndef DT_INTERNAL_H
#define DT_INTERNAL_H

#include "dt_sim.h"

enum { DT_SS_BACKWARD = -1, DT_SS_STUCK = 0, DT_SS_FORWARD = 1, DT_SS_FREE = 2 };

struct dtData {
  const dtModel *m;
  double *ms;  /* element discrete state (m->nms) */
  int *ssmode; /* per stick-slip element: -1, 0, 1, 2 (MSL numbering) */
  int *ss_of;  /* per element: index into ss arrays, -1 if not stick-slip */
  int *wsign;  /* per ss element: sign of w_rel when it last was non-zero at an event */
  /* evaluation scratch */
  double *tau;   /* per inertia: external torque (elements + loads) [N·m] */
  double *F;     /* per body: generalised force */
  double *alpha; /* per body: acceleration */
  dtElemOut *eo; /* per element */
  double *linkT; /* per element: torque of rigid / stuck elements */
  /* groups of bodies that do not accelerate independently (rebuilt when
   * modes change): stuck clusters (w_b = cf_b * w_cluster) and bodies coupled
   * by the mass matrix.  Group g has nz reduced coordinates z (one per
   * cluster not locked to ground, one per other body); body b moves as
   * w_b = cf_b * z[zi_b] (zi_b = -1: locked to ground), and the group's
   * accelerations are C Mr^-1 C^T F with Mr = C^T M C. */
  int *clus;  /* per body: group id, -1 if it accelerates alone (F/J) */
  int *zi;    /* per body: reduced coordinate within its group (-1: held) */
  double *cf; /* per body: factor w_b = cf_b * z */
  int nclus;
  int *cptr, *cmem; /* group members (CSR) */
  int *gz, *goff;   /* per group: nz and offset of its Mr^-1 (nz x nz) in zpool */
  double *zpool;    /* Mr^-1 of every group */
  size_t zcap;
  double *zF, *zA; /* per body: scratch of reduced forces / accelerations */
  double *gtmp;    /* Jacobian scratch: nz rows of one group */
  size_t gtcap;
  int oom;                 /* a group rebuild ran out of memory: evaluations fail */
  int *upar, *ugid, *uzid; /* union-find scratch over units (2 * nbody) */
  int *gfill;              /* per group scratch */
  int *redundant;          /* per ss element: stuck link closing a loop (torque 0) */
  /* link-tree scratch (per inertia) */
  int *tpar, *tord, *tseen;
  double *tres;
  double *rowtmp; /* Jacobian row scratch */
  size_t rowmax;  /* longest Jacobian row */
  double *ytmp;   /* state scratch */
  /* lossy gears (lossy.c) */
  int *lgq;         /* per ss element: driving-side quadrant +1 / -1 (0: not set) */
  double *lgL;      /* per element: loss torque tau_loss (rolling) or holding torque (stuck) */
  double *lgta;     /* per element: torque at flange `from` into the gear, tau_a */
  double *lgQa;     /* per element: stuck: torque the gear applies on `from` */
  int nlr;          /* rolling lossy gears (in the current modes) */
  int *lgr;         /* their element indices */
  double *lgh;      /* per rolling gear k: h_k over inertias (tau_a0_k = sum_i h_ki tau_i) */
  int *lghn, *lghi; /* per k: count, and the inertias with nonzero h (k * ninertia + j) */
  double *lgA, *lgW, *lgb, *lgx, *lgc1, *lgdc; /* nlr x nlr system (A, its inverse) and per-gear scratch */
  double *lgrow;                               /* nlossy loss torques, then nlossy Jacobian rows */
  int *lgset;                                  /* per inertia scratch */
  dtStats st;
  dtDrive drive; /* load drive (dt_data_set_drive) */
  double *yfin;  /* state at the end of the last simulation */
  double tfin;
  int has_fin;
};

/* Kinematics of inertia i at state y: angle (off 0) or speed (off 1). */
static inline double dt_in_state(const dtInertia *in, const double *y, int off) {
  if (in->nt == 1) return in->s * y[2 * in->body + off];
  double v = 0;
  for (int k = 0; k < in->nt; k++) v += in->ts[k] * y[2 * in->tb[k] + off];
  return v;
}
/* Acceleration of inertia i from the body accelerations. */
static inline double dt_in_accel(const dtInertia *in, const double *alpha) {
  if (in->nt == 1) return in->s * alpha[in->body];
  double v = 0;
  for (int k = 0; k < in->nt; k++) v += in->ts[k] * alpha[in->tb[k]];
  return v;
}

/* Kinematics of element e at state y. */
void dt_elem_kin(const dtModel *m, const dtElem *el, double t, const double *y, dtKin *k);
/* Forces, accelerations (stuck clusters respected); with links != 0 also the
 * torques of rigid and stuck elements (linkT). */
int dt_eval_state(const dtModel *m, dtData *d, double t, const double *y, int links);
/* Pieces of it: generalised forces F from tau; accelerations from F; link
 * torques from tau and alpha. */
void dt_eval_F(const dtModel *m, dtData *d);
void dt_eval_accel(const dtModel *m, dtData *d);
void dt_eval_links(const dtModel *m, dtData *d);
/* Stick-slip: rebuild clusters and groups from the modes. */
int dt_ss_clusters(const dtModel *m, dtData *d);
/* Stick-slip: make modes consistent at (t, y): tentatively stuck elements
 * that cannot hold are released. Projects y onto the stuck constraints.
 * Returns the number of mode changes. */
int dt_ss_resolve(const dtModel *m, dtData *d, double t, double *y);
/* Friction limits of a stick-slip element at t. */
typedef struct dtSsLim {
  double ts, dts;  /* slipping torque and its slope in |w_rel| */
  double fwd, bwd; /* stuck while -bwd <= T <= fwd */
  double eng;      /* engagement (<= 0: free) */
  int engaged;
} dtSsLim;
void dt_ss_limits(const dtElem *el, double t, double wrel, dtSsLim *L);
/* Free <-> engaged switches at (t, y) (after a stop time or an engagement
 * root); new engagements start stuck when w_rel is 0, else slipping.
 * Returns the number of changes (call dt_ss_resolve afterwards). */
int dt_ss_engage(const dtModel *m, dtData *d, double t, const double *y);
/* Stuck margin: > 0 while the torque T is within the limits. */
double dt_ss_margin(const dtSsLim *L, double T);
/* Relative speed of a stick-slip element (lossy gear: w_from). */
double dt_ss_wrel(const dtModel *m, const dtElem *el, const double *y);

/* Slot of column col in CSR row row of the Jacobian pattern (-1 if absent). */
int dt_find_slot(const dtModel *m, int row, int col);
/* Dense inverse of the n x n matrix A (row major, destroyed) into X. 0 or -1 (singular). */
int dt_small_inverse(int n, double *A, double *X);

/* ---- lossy gears (lossy.c) ---- */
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
/* Driving-side quadrants of rolling gears that have none yet (or all if
 * force != 0), from the sign of tau_eta at (t, y).  Returns changes. */
int dt_lg_quadrants(const dtModel *m, dtData *d, double t, const double *y, int force);
/* A redundant stuck friction element to ground (its body is already held):
 * it takes the torque on its own inertia (within its limits), the holding
 * link the rest. */
int dt_ss_local(const dtModel *m, const dtData *d, int s);
/* Mode sensor value in MSL's numbering (a released element held at w_rel = 0
 * reads 0 unless its relative speed last came from its own side). */
int dt_ss_mode_msl(const dtModel *m, const dtData *d, int s, const double *y);

#endif
