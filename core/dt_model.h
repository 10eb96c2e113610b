/* dtsim: the compiled model (dtModel, immutable once built) and the
 * simulation state (dtData, one per simulation; one model serves many).
 *
 * Conventions (see README): a two-node element has relative angle
 * phi = theta_from - theta_to; its torque T acts +T on `to`, -T on `from`.
 * Inertias joined by rigid elements form bodies: theta_i = s_i * q_body, and
 * the state vector is y = (q_0, w_0, q_1, w_1, ...) over bodies.  An ideal
 * gear with a support inertia (a three-node constraint) removes one more
 * coordinate: the inertias of the eliminated body then depend on up to
 * DT_MAXTERM body coordinates, theta_i = sum_k ts_k * q_{tb_k}, and the
 * generalised mass matrix S^T diag(J) S gets small dense blocks.
 *
 * Elements of more than two nodes: a rigid three-node constraint
 * (`tri`: c_0 theta_from + c_1 theta_to + c_2 theta_support = 0, any node
 * on ground: a planetary's Willis equation, a differential) is eliminated the
 * same way; a compliant element with a support measures its nodes in the
 * support's frame (theta_j - theta_support, the support takes the reaction:
 * a planet's mesh in its carrier).  An element may stand for several: its
 * type expands it when the model is loaded into generated inertias
 * (dtInertia.gen) and elements (dtElem.gen), reached through it. */
#ifndef DT_MODEL_H
#define DT_MODEL_H

#include <stddef.h>
#include "dt_error.h"
#include "dt_hash.h"
#include "dt_node.h"
#include "dt_signal.h"

struct dtElemType;

#define DT_GROUND  (-1)
#define DT_MAXTERM 4 /* body coordinates one inertia's angle may depend on */

typedef struct dtInertia {
  char *name;
  double J;           /* polar moment of inertia [kg·m²] */
  int body;           /* body index (first term) */
  double s;           /* theta_i = s * q_body [-] (first term) */
  int nt;             /* number of terms: 1, or more when fixed by supported gears */
  int tb[DT_MAXTERM]; /* theta_i = sum_k ts[k] * q_{tb[k]}; tb[0] = body, ts[0] = s */
  double ts[DT_MAXTERM];
  int has_speed0, has_angle0;
  double speed0; /* initial speed override [rad/s] */
  double angle0; /* initial angle override [rad] */
  int line, column;
  int jline, jcolumn; /* position of its J value (messages) */
  int gen;            /* 1 + the element whose type made it (a planet), 0: from the model file */
} dtInertia;

typedef struct dtBody {
  double J; /* generalised inertia sum J_i s_i² [kg·m²] (diagonal of M) */
  int lead; /* an inertia of the body (one term, s = 1) */
} dtBody;

typedef struct dtElem {
  char *name;
  const struct dtElemType *type;
  int node[2];   /* from, to: inertia index or DT_GROUND */
  void *p;       /* type-specific parameters (owned, freed by type->free) */
  int rigid;     /* 1: a kinematic constraint (joins bodies), not a force */
  double ratio;  /* rigid: theta_from = ratio * theta_to */
  int support;   /* rigid with a support inertia (housing): theta_from - theta_s =
                        ratio (theta_to - theta_s); DT_GROUND: none (on ground) */
  int stickslip; /* 1: Coulomb/clutch element handled by the mode machine */
  int lossy;     /* 1: lossy gear (rigid ratio + loss torque with stuck/rolling modes;
                        also rigid and stickslip) */
  int multi;     /* 1: a node depends on more than one body coordinate, or it has a
                        compliant support (evaluated through its ports) */
  int tri;       /* rigid three-node linear constraint with coefficients cc (support set,
                        any node may be ground) */
  double cc[3];  /* tri: c_from, c_to, c_support */
  int has_tie;   /* 1: the speeds tie[0] w_from + tie[1] w_to + tie[2] w_support = 0
                        (initial speeds, steady rotation) */
  double tie[3];
  double block[3];    /* has_tie: the speeds of from, to, support when it turns as one block
                        (no relative motion; all 0: none), the initial speeds when only one is known */
  int gen;            /* 1 + the element whose type generated it (a planet's mesh), 0: from the model file */
  int child0, nchild; /* the elements it generated: child0 .. child0 + nchild - 1 */
  int gin0, ngin;     /* the inertias it generated */
  int nroots;         /* root functions it contributes */
  int nms;            /* doubles of discrete state it keeps in dtData */
  int line, column;
} dtElem;

typedef struct dtLoad {
  int inertia;
  dtSignal torque; /* [N·m] */
} dtLoad;

typedef enum {
  DT_Q_SPEED = 1,
  DT_Q_ANGLE,
  DT_Q_ACCEL,
  DT_Q_TORQUE,
  DT_Q_RELANGLE,
  DT_Q_CONTACT,
  DT_Q_RELSPEED,
  DT_Q_MODE,
  DT_Q_FORCE /* force along a mesh's line of action [N] */
} dtQuantity;

typedef struct dtSensor {
  char *name;
  dtQuantity q;
  int index; /* inertia (speed/angle/accel) or element */
} dtSensor;

typedef struct dtSimSettings {
  double t_end;  /* [s] */
  double dt_out; /* [s] */
  double rtol, atol;
  double max_step;      /* [s], 0 = no limit */
  int restart_at_kinks; /* 1: re-initialise CVODE at every contact change too */
  double max_wall_s;    /* [s] wall-clock limit of a simulation, 0 = none */
} dtSimSettings;

/* Integrator steps one simulation may take: t_end / max_step beyond it is
 * refused before simulating, and a run that reaches it is a solver failure. */
#define DT_MAX_STEPS 100000000L

typedef struct dtModel {
  char *name;
  char *file; /* model file (for messages) */
  int ninertia, nelem, nbody, nload, nsensor;
  dtInertia *inertia;
  dtElem *elem;
  int elem_cap; /* elements allocated while loading (grown geometrically; a clone: nelem) */
  dtBody *body;
  dtLoad *load;
  dtSensor *sensor;
  dtSimSettings sim;
  int init_at;       /* inertia whose speed `initial.speed` sets */
  double init_speed; /* [rad/s] */
  /* sizes */
  int nstate;    /* 2 * nbody */
  int nroots;    /* element roots + stick-slip roots */
  int nms;       /* total discrete doubles */
  int *ms_off;   /* per element offset into dtData.ms */
  int *root_off; /* per element offset into root vector */
  int nss;       /* number of stick-slip elements */
  int *ss_elem;  /* their element indices */
  /* Jacobian pattern (CSR over the state), built once */
  int nnz;
  int *rowptr;  /* nstate+1 */
  int *colind;  /* nnz */
  int *eslot;   /* per element: 2 rows x 4 cols = 8 slots (-1 none) */
  int *diag;    /* per state: slot of the diagonal entry */
  int *ss_comp; /* per body: pattern component id if shared with other bodies (-1 none):
                        stick-slip elements, mass blocks and supported gears join bodies */
  int *bcomp;   /* per body: pattern component index 0..ncomp-1 (all bodies) */
  int ncomp;
  int *pc_ptr, *pc_in; /* per component: its inertias (CSR) */
  /* generalised mass matrix: blocks of bodies coupled by multi-term inertias */
  int *mblk; /* per body: mass block id, -1 if M is diagonal there */
  int nmblk;
  int *mb_ptr, *mb_mem; /* block members (CSR), in ascending body order */
  int *mb_off;          /* per block: offset of its dense nb x nb M in mb_M */
  double *mb_M;
  int has_multi; /* some inertia has more than one term */
  int nlossy;    /* lossy gears */
  /* per inertia: list of element incidences (CSR), for rigid torques */
  int *inc_ptr, *inc_elem;
  int nrootel; /* elements with root functions (non-rigid) */
  int *rootel; /* their indices */
  int peel;    /* link torques by peeling leaves (three-node constraints, generated elements)
                  instead of the tree of links */
  /* name -> inertia / element index (owned; a copy of the model rebuilds
   * them with dt_model_index_names, models/dt_model_api.h) */
  dtIndex iname, ename;
} dtModel;

/* What works on a dtModel (free, look-ups, parameters, clones) is declared
 * in models/dt_model_api.h, beside its definitions. */

#endif
