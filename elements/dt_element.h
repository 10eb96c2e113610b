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
  double force;    /* types with mesh_force: the force along the line of action [N] */
} dtElemOut;

/* Context handed to parse: units, directory for files, element name. */
typedef struct dtParseCtx {
  dtUnits *units;
  const char *dir;
  const dtFiles *files; /* where table files may come from (dt_signal_parse) */
  const char *name; /* element name */
  const char *what; /* "element 'sp1' (spline)" for messages */
} dtParseCtx;

/* A numeric parameter of an element type: what the parameter API
 * (models/dt_param.h) and `--set NAME.KEY=V` reach.  The parser applies the
 * same rule, so a value the API refuses is one the loader refuses, in the
 * same words. */
typedef enum {
  DT_PR_ANY = 0, /* any finite number */
  DT_PR_NONNEG,  /* >= 0 */
  DT_PR_POS,     /* > 0 */
  DT_PR_RANGE    /* lo <= v < hi, stated as rule_text */
} dtParamRule;
typedef enum {
  DT_PD_VALUE = 0, /* one number */
  DT_PD_ARRAY,     /* numbered: KEY.i, i = 0 .. param_len - 1 */
  DT_PD_SIGNAL     /* a SIGNAL: KEY.<the signal's own path> (core/dt_signal.h) */
} dtParamKind;
typedef struct dtParamDesc {
  const char *key;  /* path below the element: "k", "stiffness_variation.amplitude" */
  const char *unit; /* SI unit ("1": dimensionless; SIGNAL: the signal's values) */
  dtParamKind kind;
  dtParamRule rule;
  double lo, hi;         /* DT_PR_RANGE */
  const char *rule_text; /* DT_PR_RANGE: the rule after the key, "must be in [0, 1)" */
  size_t off;            /* VALUE without param_ptr: offsetof the double in the type's struct */
} dtParamDesc;

struct dtChangeHints;
struct dtChange;

typedef struct dtElemType {
  const char *name; /* YAML "type:" value */
  int ground_from;  /* 1 if `from: ground` is allowed */
  int ground_to;    /* 1 if `to: ground` is allowed */
  /* The YAML keys naming node[0], node[1] and the support, e.g. {"sun",
   * "ring", "carrier"}: all three are read (any may be `ground`) before
   * parse, which checks what the type needs.  NULL: `from`, `to` and, where
   * the type's parse accepts it, `support`. */
  const char *const *node_keys;
  /* Optional: an element that stands for several bodies and contacts (a
   * planetary stage's planets and meshes).  After parse (nodes and support
   * known), write what it stands for into ins (name -> {J: ...}) and els
   * (name -> element map, as a model file would give them; names start
   * with "NAME."); the loader compiles them as generated inertias and
   * elements (dtInertia.gen, dtElem.gen) right after it.  0 or an error. */
  int (*expand)(const dtElem *e, const dtNode *n, const dtParseCtx *c, dtNode *ins, dtNode *els, dtError *err);
  /* Optional, with expand: after a parameter of element e of m changed,
   * bring what it generated up to date (the generated elements' parameters,
   * the generated inertias' J; the caller recomputes the mass matrix).  0, or
   * DT_ERR_INPUT when a value cannot be applied. */
  int (*sync)(dtModel *m, int e, dtError *err);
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
  /* Optional: friction limits that grow with a sensed torque: the solver
   * passes s = tau_from + tau_to, the sum of the torques the other elements
   * and the loads apply on the element's two inertias (a torque-sensing
   * limited-slip clutch), or, for an element generated by a rigid three-node
   * constraint over the same two nodes (a differential's clutch), the torque
   * that constraint delivers to them from what its support receives
   * (ratio x the torque on the case); ds: d t_slip / d s.  The element is engaged while
   * its engagement is > 0 whatever the limits (friction is then this with
   * s = 0, for the analyses). */
  int (*friction_sensed)(const dtElem *e, double t, double w_rel, double s, double *t_slip, double *dt_slip_dw,
                         double *dt_slip_ds, double *t_stick_fwd, double *t_stick_bwd);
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
  /* 1: eval reports the force along a line of action (dtElemOut.force), the
   * sensor quantity `mesh_force` [N]. */
  int mesh_force;
  /* A modelling assumption that compare varies, e.g. a spline's `G`: the key
   * and its values (NULL-terminated, stiffest first, the first one rigid). */
  const char *assume_key;
  const char *const *assume_values;
  /* ---- parameters after compilation (models/dt_param.h) and copies ---- */
  const dtParamDesc *params; /* its numeric parameters, nparams of them (NULL: none) */
  int nparams;
  /* Where parameter d (element i of an ARRAY) lives in e; NULL when this
   * instance has no such value (e.g. `mu` of a clutch given a mu_table), with
   * the reason in why (size n).  NULL callback: e->p + d->off. */
  double *(*param_ptr)(dtElem *e, const dtParamDesc *d, int i, char *why, size_t n);
  int (*param_len)(const dtElem *e, const dtParamDesc *d);    /* length of an ARRAY parameter */
  dtSignal *(*param_signal)(dtElem *e, const dtParamDesc *d); /* the SIGNAL of d */
  /* After parameters of e changed: recompute what derives from them and check
   * the rules that join several keys (0, or DT_ERR_INPUT with the message in
   * err, as the loader words it; the caller then restores the old value).
   * NULL: nothing derives. */
  int (*refresh)(dtElem *e, dtError *err);
  size_t psize;                               /* bytes of e->p: a copy is a memcpy unless copy is set */
  int (*copy)(const dtElem *src, void **dst); /* deep copy of e->p (owned pointers inside) */
  /* ---- what a diagnosis may change about an element (analysis/dt_diagnose*) ---- */
  const char *const *recal_keys; /* parameters a recalibration refits ({"c", "k", NULL}; NULL: none) */
  int friction_across;           /* 1: the two inertias turn at one speed, a Coulomb friction across
                                    them is a plausible missing effect (shafts, dampers, compliant
                                    splines; not a mesh) */
  /* Torsional stiffness between the nodes as seen at node i (0 from, 1 to)
   * [N·m/rad]: a shaft's k, a spline's teeth x k_tooth, a mesh's k r_i^2;
   * 0 where there is none (rigid, damper).  NULL: none. */
  double (*stiffness_at)(const dtElem *e, int node);
  /* The changes this instance admits, as flags 1 << dtChangeKind (NULL: none). */
  int (*changes)(const dtElem *e);
  /* Make change kind in the element's own tree node (the loader's keys,
   * known only here) and say which of its parameters a fit frees, with start
   * values from the hints.  0, or -1 when the change does not apply. */
  int (*change)(const dtElem *e, dtNode *node, int kind, const struct dtChangeHints *hints,
                struct dtChange *out);
  /* A valid instance as a YAML flow map with from: a, to: b (conformance tests,
   * documentation), e.g. "{type: shaft, from: a, to: b, k: 1.0e4, c: 0.5}". */
  const char *example;
} dtElemType;

enum { DT_CONTACT_NONE = 0, DT_CONTACT_TEETH, DT_CONTACT_FLANK };

/* Changes of the physics a diagnosis tries at an element of a type that
 * admits them (dtElemType.changes / .change). */
typedef enum {
  DT_CHANGE_CLEARANCE = 1, /* a clearance with tooth spacing errors (added, or an existing one refitted) */
  DT_CHANGE_BACKLASH,      /* a backlash along a line of action where the model has none */
  DT_CHANGE_VARIATION,     /* a periodic stiffness variation at the tooth order where there is none */
  DT_CHANGE_COMPLIANCE     /* a joint modelled rigid that is compliant */
} dtChangeKind;

/* What the nominal simulation tells a change (scales for start values). */
typedef struct dtChangeHints {
  double rel_rms;    /* rms of the element's relative motion (its `rel`: rad, or m for a mesh) */
  double torque_rms; /* rms of its torque [N·m] */
  long order;        /* a tooth order the residual shows on the `from` shaft (0: none) */
} dtChangeHints;

/* A parameter a change frees (a key below the element). */
typedef struct dtChangePar {
  const char *key;    /* "backlash", "spacing_errors.alpha" */
  const char *report; /* the key reported for it ("backlash", "alpha", "k") */
  double start;       /* start value (SI) */
  double kscale;      /* reported value = kscale x parameter (a joint's k = teeth x k_tooth) */
} dtChangePar;

/* A change made: the parameters a fit frees. */
typedef struct dtChange {
  int fresh; /* 1: the effect is added (probe over decades); 0: an existing one refitted */
  int np;
  dtChangePar par[4];
  char label[160]; /* what was changed, for people: "G linear -> exact, backlash + spacing errors" */
} dtChange;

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
/* For the change callbacks: set key of map to text / to the number v
 * (%.17g: read back exactly), replacing a value there.  0 or -1. */
int dt_elem_node_set(dtNode *map, const char *key, const char *text);
int dt_elem_node_setnum(dtNode *map, const char *key, double v);
/* The sub-map key of map, made if absent (NULL on out of memory or if key
 * holds something else). */
dtNode *dt_elem_node_submap(dtNode *map, const char *key);

/* The parameter of type t at key (NULL if none). */
const dtParamDesc *dt_elem_param_desc(const dtElemType *t, const char *key);
/* Check v against d's rule: 0, or DT_ERR_INPUT with "WHAT: 'key' must be >= 0,
 * got -5" (the loader's words, key the last component of d->key, WHAT the
 * element's what plus the sub-map: "element 'm1' (gear_mesh)
 * stiffness_variation"; no position) in err. */
int dt_elem_param_check(const dtParamDesc *d, const char *elem_what, double v, dtError *err);
/* Read parameter d of map n (key: d->key's last component) into *out: the
 * default dflt when absent and not required, else converted to d->unit and
 * checked against d's rule, with the message at the value's position. */
int dt_elem_param_d(const dtNode *n, const dtParamDesc *d, int required, double dflt, double *out,
                    const dtParseCtx *c, dtError *err);
/* Where parameter key (item i of an ARRAY) of element e lives (NULL if the
 * type has none there): for a type's expand/sync callbacks, which set the
 * parameters of the elements they generated through their declared keys. */
double *dt_elem_param_loc(dtElem *e, const char *key, int i);
/* Set parameter key of e to v (its rule checked) and refresh e: 0 or
 * DT_ERR_INPUT with the reason (nothing changed then). */
int dt_elem_param_put(dtElem *e, const char *key, double v, dtError *err);
/* The kinematics of a compliant element with a support (e->support >= 0,
 * not rigid): its nodes in the support's frame, k->th[j] -= th_s (a ground
 * node: -th_s), likewise the speeds. */
void dt_elem_kin_frame(dtKin *k, double th_s, double w_s);
/* Does compliant element e measure its nodes in its support's frame? */
static inline int dt_elem_framed(const dtElem *e) { return !e->rigid && e->support >= 0; }
/* Read a required / optional non-negative (or positive) parameter. */
int dt_elem_param(const dtNode *n, const char *key, const char *unit, int required, double dflt, int positive,
                  double *out, const dtParseCtx *c, dtError *err);

#endif
