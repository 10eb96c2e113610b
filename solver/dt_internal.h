/* dtsim solver internals: the dtData layout and evaluation routines shared
 * by the CVODE driver (dt_sim.c), the evaluator (dt_eval.c) and the
 * stick/slip mode machine (stickslip.c). */
#ifndef DT_INTERNAL_H
#define DT_INTERNAL_H

#include "dt_sim.h"

enum { DT_SS_BACKWARD = -1, DT_SS_STUCK = 0, DT_SS_FORWARD = 1, DT_SS_FREE = 2 };

struct dtData {
  const dtModel *m;
  double *ms;        /* element discrete state (m->nms) */
  int *ssmode;       /* per stick-slip element: -1, 0, 1, 2 (MSL numbering) */
  int *ss_of;        /* per element: index into ss arrays, -1 if not stick-slip */
  /* evaluation scratch */
  double *tau;       /* per inertia: external torque (elements + loads) [N·m] */
  double *F;         /* per body: generalised force */
  double *alpha;     /* per body: acceleration */
  dtElemOut *eo;     /* per element */
  double *linkT;     /* per element: torque of rigid / stuck elements */
  /* stuck clusters of bodies (rebuilt when modes change) */
  int *clus;         /* per body: cluster id, -1 if not in a cluster */
  double *cf;        /* per body: factor w_b = cf_b * w_cluster */
  int nclus;
  int *cground;      /* per cluster: 1 if locked to ground */
  double *cJ;        /* per cluster: generalised inertia */
  int *cptr, *cmem;  /* cluster members (CSR) */
  int *redundant;    /* per ss element: stuck link closing a loop (torque 0) */
  /* link-tree scratch (per inertia) */
  int *tpar, *tord, *tseen;
  double *tres;
  double *rowtmp;    /* Jacobian row scratch */
  double *ytmp;      /* state scratch */
  dtStats st;
};

/* Kinematics of element e at state y. */
void dt_elem_kin(const dtModel *m, const dtElem *el, double t, const double *y, dtKin *k);
/* Forces, accelerations (stuck clusters respected); with links != 0 also the
 * torques of rigid and stuck elements (linkT). */
int dt_eval_state(const dtModel *m, dtData *d, double t, const double *y, int links);
/* Stick-slip: rebuild clusters from the modes. */
int dt_ss_clusters(const dtModel *m, dtData *d);
/* Stick-slip: make modes consistent at (t, y): tentatively stuck elements
 * that cannot hold are released. Projects y onto the stuck constraints.
 * Returns the number of mode changes. */
int dt_ss_resolve(const dtModel *m, dtData *d, double t, double *y);
/* Friction limits of a stick-slip element at t. */
typedef struct dtSsLim {
  double ts, dts;    /* slipping torque and its slope in |w_rel| */
  double fwd, bwd;   /* stuck while -bwd <= T <= fwd */
  double eng;        /* engagement (<= 0: free) */
  int engaged;
} dtSsLim;
void dt_ss_limits(const dtElem *el, double t, double wrel, dtSsLim *L);
/* Free <-> engaged switches at (t, y) (after a stop time or an engagement
 * root); new engagements start stuck when w_rel is 0, else slipping.
 * Returns the number of changes (call dt_ss_resolve afterwards). */
int dt_ss_engage(const dtModel *m, dtData *d, double t, const double *y);
/* Stuck margin: > 0 while the torque T is within the limits. */
double dt_ss_margin(const dtSsLim *L, double T);
/* Relative speed of a stick-slip element. */
double dt_ss_wrel(const dtModel *m, const dtElem *el, const double *y);

#endif
