/* dtsim solver internals: the dtData layout and the primitives of dt_kin.c.
 * The solver's files form a chain, each calling only those before it:
 *   dt_kin.c (this header) -> lossy.c (dt_lossy.h) -> dt_eval.c (dt_eval.h)
 *   -> stickslip.c (dt_stickslip.h) -> dt_init.c (dt_init.h) -> dt_run.c
 *   (dt_run.h) -> dt_sim.c (the public dt_sim.h).
 * Private to solver/: no other folder includes these headers. */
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
  int *pdone;              /* link peeling (m->peel): per unknown (2 nelem) resolved */
  double *pT;              /* per unknown: its torque */
  double *sdS;             /* per element: d T / d s of a slipping sensing element */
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
/* The terms of port j (0 from, 1 to) of element el over the body
 * coordinates: the node's angle, less its support's when the element is
 * framed (dt_elem_framed): theta_port = sum_q ts[q] q_{tb[q]}; returns their
 * number (arrays of 2 DT_MAXTERM). */
int dt_elem_port_terms(const dtModel *m, const dtElem *el, int j, int *tb, double *ts);
/* Add an element's torques to the inertia torques tau (a framed element's
 * support takes -(Q_from + Q_to)). */
void dt_elem_scatter(const dtModel *m, const dtElem *el, const dtElemOut *o, double *tau);
/* Pieces of it: generalised forces F from tau; accelerations from F; link
 * torques from tau and alpha. */
void dt_eval_F(const dtModel *m, dtData *d);
void dt_eval_accel(const dtModel *m, dtData *d);
void dt_eval_links(const dtModel *m, dtData *d);
/* Friction limits of a stick-slip element at t. */
typedef struct dtSsLim {
  double ts, dts;  /* slipping torque and its slope in |w_rel| */
  double fwd, bwd; /* stuck while -bwd <= T <= fwd */
  double eng;      /* engagement (<= 0: free) */
  int engaged;
} dtSsLim;
void dt_ss_limits(const dtElem *el, double t, double wrel, dtSsLim *L);
/* The same at the state d was evaluated at: limits that follow a sensed
 * torque (friction_sensed) take it from d->tau. */
void dt_ss_limits_at(const dtModel *m, const dtData *d, const dtElem *el, double t, double wrel, dtSsLim *L);
/* The torque a sensing stick-slip element feels: tau_from + tau_to, or,
 * for one generated by a three-node constraint over the same two nodes
 * with a support (a differential's clutch), the torque the constraint
 * delivers to them from what its support receives, -(c_from + c_to) / c_s
 * tau_support (a differential: ratio x tau_case).  dt_ss_sense_nodes: those
 * inertias and their factors (returns their number, at most 2). */
int dt_ss_sense_nodes(const dtModel *m, const dtElem *el, int nd[2], double f[2]);
double dt_ss_sensed(const dtModel *m, const dtData *d, const dtElem *el);
/* Torque element e applies on its node slot k (0 from, 1 to, 2 support) at
 * the state d was evaluated at (links included: call after dt_eval_links). */
double dt_elem_torque_on(const dtModel *m, const dtData *d, int e, int k);
/* The reported torque of element e (its `torque` sensor): a link's or a
 * stuck element's link torque, else its own; an element that generated
 * others: what they all apply on its `to` node. */
double dt_elem_reported_torque(const dtModel *m, const dtData *d, int e);
/* Stuck margin: > 0 while the torque T is within the limits. */
double dt_ss_margin(const dtSsLim *L, double T);
/* Relative speed of a stick-slip element (lossy gear: w_from). */
double dt_ss_wrel(const dtModel *m, const dtElem *el, const double *y);

/* Slot of column col in CSR row row of the Jacobian pattern (-1 if absent). */
int dt_find_slot(const dtModel *m, int row, int col);
/* Dense inverse of the n x n matrix A (row major, destroyed) into X. 0 or -1 (singular). */
int dt_small_inverse(int n, double *A, double *X);

/* A redundant stuck friction element to ground (its body is already held):
 * it takes the torque on its own inertia (within its limits), the holding
 * link the rest. */
int dt_ss_local(const dtModel *m, const dtData *d, int s);
/* Mode sensor value in MSL's numbering (a released element held at w_rel = 0
 * reads 0 unless its relative speed last came from its own side). */
int dt_ss_mode_msl(const dtModel *m, const dtData *d, int s, const double *y);

#endif
