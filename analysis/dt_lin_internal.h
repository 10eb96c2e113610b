/* dtsim analysis: what the operating point and the modes share: the linear
 * coordinates (bodies joined by locked clutches), triplet matrices with KLU,
 * the evaluation of the elements at a linear state (torques, 2x2 tangents),
 * the components of steady rotation and the solve's work space.  The files
 * form a chain (each calls only files after it):
 *   dt_oppoint.c (operating point, link torques) -> dt_opnewton.c (damped
 *     Newton), dt_lincomp.c (components, groups)
 *   dt_modes.c (modes, dense) -> dt_modes_band.c (banded path)
 *   all of them -> dt_lincore.c (coordinates, triplets, evaluation).
 * Private to analysis/: no other folder includes this header. */
#ifndef DT_LIN_INTERNAL_H
#define DT_LIN_INTERNAL_H

#include "../core/dt_model.h"
#include "../elements/dt_element.h"

/* ---- linear coordinates ----
 * Bodies joined by locked clutches share one linear coordinate:
 * q_b = g_b * p_{pc_b}.  An inertia's angle is then theta_i = sum_k c_k p_{j_k}. */
typedef struct dtLin {
  int n;                    /* linear coordinates */
  int *pc;                  /* per body: coordinate (-1: held to ground) */
  double *g;                /* per body: factor */
  int *tn;                  /* per inertia: terms */
  int (*tj)[DT_MAXTERM];    /* per inertia: coordinates */
  double (*tc)[DT_MAXTERM]; /* per inertia: factors */
  int *locked;              /* per element */
  int *slipping;            /* per element: stick-slip element that slips (or holds nothing) */
} dtLin;

/* lock: NULL (engaged clutches between two inertias lock) or a per element
 * flag of the stick-slip elements to lock, to ground too (held bodies have
 * no coordinate).  0 or DT_ERR_MEMORY.  Free with dt_lin_free. */
int dt_lin_build(const dtModel *m, dtLin *L, dtError *err, const int *lock);
void dt_lin_free(dtLin *L);

/* Angle (or speed) of inertia i from linear coordinates p. */
static inline double dt_lin_val(const dtLin *L, int i, const double *p) {
  double v = 0;
  for (int k = 0; k < L->tn[i]; k++) v += L->tc[i][k] * p[L->tj[i][k]];
  return v;
}

/* The terms of port j (0 from, 1 to) of element el over the linear
 * coordinates: its node's angle, less its support's for a framed element
 * (dt_elem_framed); returns their number (arrays of 4 DT_MAXTERM). */
int dt_lin_port(const dtModel *m, const dtLin *L, const dtElem *el, int j, int *tj, double *tc);

/* Time at which the analyses evaluate time-dependent inputs (the long run). */
double dt_lin_time(const dtModel *m);

/* ---- triplets -> CSC ---- */
typedef struct dtTrip {
  int n, cap;
  int *r, *c;
  double *v;
} dtTrip;

int dt_trip_add(dtTrip *t, int r, int c, double v); /* 0 or -1 (memory) */
void dt_trip_free(dtTrip *t);
/* CSC of an n x n matrix from triplets, duplicates summed, diagonal always
 * present (malloc'd arrays).  0 or -1 (memory). */
int dt_csc_build(const dtTrip *t, int n, int **Ap, int **Ai, double **Ax);
/* Solve A x = rhs (A from triplets) with KLU, rhs overwritten.  0 or -1. */
int dt_klu_solve_trip(int n, const dtTrip *t, double *rhs);

/* ---- evaluation at a linear state ---- */
typedef struct dtLinEv {
  const dtModel *m;
  const dtLin *L;
  double *ms;     /* element discrete state scratch */
  double *th, *w; /* per inertia */
  double *tau;    /* per inertia */
  double load_scale;
  int side;                  /* 1: evaluate tangents on the loaded side of kinks */
  double *eT, *erel, *econ;  /* per element outputs */
  double (*eQ)[2];           /* per element torques on from, to (compliant and slipping ones) */
  double (*Ke)[4], (*Ce)[4]; /* per element 2x2 tangents (row major, its ports' angles / speeds:
                                the nodes', in the support's frame when framed) */
} dtLinEv;

int dt_lin_ev_alloc(dtLinEv *v, const dtModel *m, const dtLin *L); /* 0 or -1 */
void dt_lin_ev_free(dtLinEv *v);
/* State of the inertias from linear coordinates p and speeds pw. */
void dt_lin_ev_kin(dtLinEv *v, const double *p, const double *pw);
/* The kinematics element el sees at the evaluation's state (a framed
 * element: in its support's frame), at the analyses' time. */
void dt_lin_elem_kin(const dtLinEv *v, const dtElem *el, dtKin *k);
/* Element torques at (th, w) and the mean loads into tau; tangents into
 * Ke/Ce.  0 or an element's failure code. */
int dt_lin_ev_elems(dtLinEv *v);
/* Generalised force R_j = sum_i c_ij tau_i. */
void dt_lin_ev_force(const dtLinEv *v, double *R);
/* Add sum_e T_e' X_e T_e (X = Ke or Ce, scaled by s) into triplets.  0 or -1. */
int dt_lin_assemble(const dtLinEv *v, double (*X)[4], double s, dtTrip *tr);
/* The mass matrix S' diag(J) S in linear coordinates.  0 or -1. */
int dt_lin_assemble_mass(const dtModel *m, const dtLin *L, dtTrip *tr);

/* ---- components of steady rotation (dt_lincomp.c) ----
 * Coordinates tied by elements that keep their deflection in steady rotation
 * (a speed ratio) form a component; rho[j] is the speed of coordinate j per
 * unit speed of the component's reference coordinate ref[c]; grounded[c] is
 * 1 when the component cannot turn; a component with more than one free
 * rotation has nfree > 1 and its basis in nb.  0, -1 (memory) or -2 (more
 * than DT_LIN_MAXFREE free rotations).  *grounded and *ref are malloc'd (caller frees). */
#define DT_LIN_MAXFREE 4 /* free rotations of one component (an open differential: 2) */
typedef struct dtLinComp {
  int nc;
  int *comp;                    /* per coordinate: component */
  int *grounded;                /* per component */
  int *ref;                     /* per component: reference coordinate */
  double *rho;                  /* per coordinate */
  int *nfree;                   /* per component: its free rotations (0 grounded, 1, or up to
                    DT_LIN_MAXFREE: an open differential whose outputs both turn freely) */
  double (*nb)[DT_LIN_MAXFREE]; /* per coordinate: the null space basis of its component's speed
                                   ties (nfree > 1 only; rho then holds the first vector until
                                   the operating point's speed balance chooses) */
} dtLinComp;

/* Speed ratio w_to / w_from an element keeps in steady rotation (0: none). */
double dt_lin_elem_ratio(const dtElem *el);
/* Does compliant element el tie three speeds in steady rotation (dtElem.tie:
 * a framed mesh, a compliant planetary stage)? */
int dt_lin_elem_tie(const dtElem *el);
int dt_lin_components(const dtModel *m, const dtLin *L, dtLinComp *C);
void dt_lin_comp_free(dtLinComp *C);

/* Groups of components for the steady state: components (not grounded)
 * joined by elements whose torque depends on a speed difference (dampers,
 * slipping friction with a slope: a non-zero speed tangent Ce between them)
 * move together: in steady rotation every one of them is steady (the
 * dampers carry torque at constant speed differences), in uniform
 * acceleration they share one acceleration.  sig[c] is the speed of
 * component c's reference per unit speed of the group's common motion
 * (equal speeds at every joining element's nodes: sig_a rho_i = sig_b rho_j);
 * consistent[g] is 0 when no common motion leaves every joining element
 * without slip (then the group dissipates in any motion: it is steady).
 * lead[g] is the group's first component, or the one holding inertia `prefer`
 * if it is in the group.  0 or -1 (memory); free with dt_lin_groups_free. */
typedef struct dtLinGroups {
  int ng;
  int *grp;        /* per component: group (-1: grounded component) */
  int *lead;       /* per group: lead component */
  int *consistent; /* per group */
  double *sig;     /* per component */
} dtLinGroups;

int dt_lin_groups(const dtLinEv *v, const dtLinComp *C, int prefer, dtLinGroups *G);
void dt_lin_groups_free(dtLinGroups *G);

/* ---- the operating point's solve (dt_oppoint.c -> dt_opnewton.c) ----
 * Unknowns x: the coordinates' angles, except in each floating component's
 * gauge slot (its reference coordinate), which holds its speed (steady, or a
 * non-lead part of an accelerating group) or its group's acceleration. */
typedef struct dtOpWork {
  const dtModel *m;
  dtLinEv v;
  dtLin L;
  dtLinComp C;
  dtLinGroups G; /* components that move together in the steady state */
  int n, nc;
  int *comp, *cref, *kind; /* aliases of C.comp and C.ref; per component kind */
  int *speedslot;          /* per component: its gauge slot holds its speed (steady, or a
                              non-lead component of an accelerating group) */
  int *lead;               /* per component: the component whose gauge slot holds the
                              acceleration of its (accelerating) group */
  double *rho, *sig;       /* aliases of C.rho and G.sig */
  double *p, *pw, *R, *Rt, *x, *dx, *acc, *Omega;
  double *Mr_rho; /* per coordinate: sum over component columns of M rho */
  int nxn;        /* free rotations of components beyond their speed pattern rho (an open
                     differential): nxn unit vectors xn (n each, 0 at the gauge slots) whose
                     positions are pinned (xn' p = 0) in place of the balances xu' R, which
                     the steady speeds satisfy at every scale of rho (xu in the free rotations,
                     C-orthogonal to rho; pin_k scales the pins) */
  double *xn, *xu, pin_k;
  double load_scale, tol, Tscale;
  int maxit, iterations;
  double res;
} dtOpWork;

/* Residual R(x): generalised forces minus the inertia forces of the uniform
 * acceleration (sets p, pw, acc and the evaluation v).  0 or the element's
 * failure code. */
int dt_op_resid(dtOpWork *w, const double *x, double *R);
/* Components with more than one free rotation (C.nfree > 1): their steady
 * speed pattern from the balance of the speed-dependent torques (dampers,
 * slipping friction) and the loads along every free rotation of every
 * component, B' R(0, B s) = 0, by Newton on s; rho and ref of those
 * components set from it, the other free rotations into xn.  0, or
 * DT_ERR_INPUT when the balance does not determine them (nothing depends on
 * one of their speeds), DT_ERR_MEMORY. */
int dt_op_free_speeds(dtOpWork *w, dtError *err);
/* Damped Newton from w->x to max |R| <= tol Tscale.  0, or the error
 * (message: the residual and the inertia with the largest imbalance). */
int dt_op_newton(dtOpWork *w, dtError *err);

/* ---- modes (dt_modes.c -> dt_modes_band.c) ---- */
struct dtModes;
typedef struct dtModesWork {
  const dtModel *m;
  struct dtModes *md;
  dtLin L;
  dtLinEv v;
  dtTrip tk, tc, tm; /* K, C, M in linear coordinates */
  int n, nshape;
  int damped_limit, dense_limit;
  double *lam; /* eigenvalues w^2, ascending */
  double *phi; /* nshape x n shapes in linear coordinates */
} dtModesWork;

/* The banded path: RCM order, dsbgvx for every eigenvalue, shifted inverse
 * iteration for the lowest nshape shapes, modal damping estimates.  0 or an
 * error (massless inertias, LAPACK failure, memory). */
int dt_modes_banded(dtModesWork *W, dtError *err);
/* Rigid-body flags from the eigenvalues (lambda <= 1e-10 lambda_max). */
void dt_modes_mark_rigid(struct dtModes *md, const double *lam, int n);
/* Damping ratio and damped frequency of mode k from the modal estimate
 * phi'C phi / (2 w phi'M phi) (num = phi'C phi, den = phi'M phi). */
void dt_modes_modal_estimate(struct dtModes *md, int k, double lam, double num, double den);

#endif
