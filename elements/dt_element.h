/* dtsim: the element type table.  One element type per file under
 * elements/, each a dtElemType entry of callbacks; the solver calls only
 * through these (a NULL callback means "not supported", as in SUNDIALS ops). */
#ifndef DT_ELEMENT_H
#define DT_ELEMENT_H

#include "../core/dt_model.h"
#include "../core/dt_units.h"

/* Kinematics of an element's two nodes (ground: all zero). */
typedef struct dtKin {
  double t;     /* time [s] */
  double th[2]; /* angle of from, to [rad] */
  double w[2];  /* speed of from, to [rad/s] */
} dtKin;

/* What an element computes at a state. */
typedef struct dtElemOut {
  double Q[2];     /* torque on from, to [N·m] */
  double dQ[2][4]; /* dQ[i] / d(th_from, th_to, w_from, w_to) */
  double torque;   /* reported torque [N·m] (T on `to` for 2-node elements) */
  double rel;      /* relative angle phi [rad] (gear mesh: delta [m]) */
  double contact;  /* teeth in contact (spline), contact flag (mesh) */
} dtElemOut;

/* Context handed to parse: units, directory for files, element name. */
typedef struct dtParseCtx {
  dtUnits *units;
  const char *dir;
  const dtFiles *files; /* where table files may come from (dt_signal_parse) */
  const char *name; /* element name */
  const char *what; /* "element 'sp1' (spline)" for messages */
} dtParseCtx;

typedef struct dtElemType {
  const char *name; /* YAML "type:" value */
  int ground_from;  /* 1 if `from: ground` is allowed */
  int ground_to;    /* 1 if `to: ground` is allowed */
  /* Parse the element's own keys (from/to/type are handled by the loader)
   * into e->p, set e->rigid/ratio/stickslip/nroots/nms.  0 or DT_ERR_INPUT. */
  int (*parse)(dtElem *e, const dtNode *n, const dtParseCtx *c, dtError *err);
  void (*free)(void *p);
  /* Speed ratio w_to / w_from for kinematically consistent initial speeds;
   * 0 if the element does not tie the speeds (dampers, friction to ground). */
  double (*kin_ratio)(const dtElem *e);
  /* Torques and Jacobian at a state (ms: the element's discrete state). */
  int (*eval)(const dtElem *e, const dtKin *k, const double *ms, dtElemOut *o);
  /* Root functions (e->nroots values), NULL if none. */
  int (*roots)(const dtElem *e, const dtKin *k, const double *ms, double *g);
  /* Set discrete state from the continuous state (at start and after a
   * root); dir: direction of motion across the boundary. Returns 1 if the
   * state changed (an event), 0 otherwise. */
  int (*update)(const dtElem *e, const dtKin *k, double *ms);
  /* Stick-slip elements (friction, clutches, brakes, freewheels): the friction
   * torque while slipping, t_slip >= 0 (given |w_rel|; dt_slip_dw = d t_slip /
   * d|w_rel|), and the limits of the torque T (on `to`) it can transmit while
   * stuck: -t_stick_bwd <= T <= t_stick_fwd (HUGE_VAL: unlimited, as a locked
   * freewheel).  All three 0: free (disengaged). */
  int (*friction)(const dtElem *e, double t, double w_rel, double *t_slip, double *dt_slip_dw,
                  double *t_stick_fwd, double *t_stick_bwd);
  /* Optional: signed engagement (e.g. normal force fn(t)); <= 0 means free.
   * Its zero crossings are located by root finding. NULL: always engaged. */
  double (*engagement)(const dtElem *e, double t);
  /* Optional: next time > t where the element's inputs jump (stop times). */
  double (*next_break)(const dtElem *e, double t);
  /* Lossy gears (e->lossy): mesh efficiencies and bearing friction at
   * w = |w_from|: v = {eta_mf1, eta_mf2, tau_bf1, tau_bf2}, dv = dv/dw. */
  void (*loss)(const dtElem *e, double w, double v[4], double dv[4]);
  /* ---- linear analyses (operating point, modes, Campbell); all optional ---- */
  /* eval averaged over the element's own periodic variation with rotation
   * (mesh stiffness variation): the time-invariant tangent used for modes.
   * NULL: eval. */
  int (*eval_mean)(const dtElem *e, const dtKin *k, const double *ms, dtElemOut *o);
  /* Speed ratio w_to / w_from in steady rotation for an elastic element whose
   * free play lets the speeds differ at the start (kin_ratio 0), e.g. a
   * clearance. NULL: kin_ratio. */
  double (*static_ratio)(const dtElem *e);
  /* Excitation events per revolution of node `from` (gear mesh: teeth_from);
   * 0 or NULL: none. */
  double (*excite_order)(const dtElem *e);
  /* ---- what analyses ask of a type (never a strcmp on its name outside elements/) ---- */
  /* Unit of the relative motion `rel` and of its rate: NULL means "rad" and
   * "rad/s" (a gear mesh measures along the line of action: "m", "m/s"). */
  const char *rel_unit, *rel_rate_unit;
  /* What `contact` means: DT_CONTACT_NONE (no contact state; the
   * teeth_in_contact sensor is refused), DT_CONTACT_TEETH (engaged teeth, a
   * spline) or DT_CONTACT_FLANK (1 in contact, 0 separated: meshes, clearances). */
  int contact;
  /* A modelling assumption that compare varies, e.g. a spline's `G`: the key
   * and its values (NULL-terminated, stiffest first, the first one rigid). */
  const char *assume_key;
  const char *const *assume_values;
} dtElemType;

enum { DT_CONTACT_NONE = 0, DT_CONTACT_TEETH, DT_CONTACT_FLANK };

/* Table lookup by type name (NULL if none). */
const dtElemType *dt_elem_type(const char *name);
/* The registered types: count, and the i-th in table order (NULL out of range). */
int dt_elem_type_count(void);
const dtElemType *dt_elem_type_at(int i);
/* Names of the registered types that pass filter (NULL: all) into list
 * (cap entries, NULL-terminated) and, joined with sep, into buf (size n; ""
 * when buf is NULL).  Returns the number of names. */
int dt_elem_type_list(int (*filter)(const dtElemType *t), const char **list, int cap, const char *sep,
                      char *buf, size_t n);

/* Common helpers for the element files */
/* eval of a rigid constraint (ideal and lossy gears): no force of its own
 * (the solver reports the link torque), only the kinematic quantities. */
int dt_elem_eval_constraint(const dtElem *e, const dtKin *k, const double *ms, dtElemOut *o);
/* `ratio` (finite, non-zero) or `teeth: [z_from, z_to]` (ratio = z_to/z_from)
 * of a gear element map n: exactly one of them is required. */
int dt_elem_parse_ratio(const dtNode *n, double *ratio, const dtParseCtx *c, dtError *err);
/* kin_ratio of a rigid ratio constraint: w_to / w_from = 1 / e->ratio. */
double dt_elem_kin_ratio_rigid(const dtElem *e);
/* Read a required / optional non-negative (or positive) parameter. */
int dt_elem_param(const dtNode *n, const char *key, const char *unit, int required, double dflt, int positive,
                  double *out, const dtParseCtx *c, dtError *err);

#endif
