/* dtsim element `gear_mesh`: a compliant gear contact along the line of action.
 *   delta = r_from*theta_from - r_to*theta_to               [m]
 *   k(theta) = k*(1 + amplitude*cos(teeth_from*theta_from + phase))
 *   F = k(theta_from)*gb(delta) + c*d(delta)/dt,  gb: dead zone of half-width b
 *   torque -r_from*F on `from`, +r_to*F on `to` (reported torque: r_to*F).
 * Root functions (b > 0): delta = +b and delta = -b. */
#include <stddef.h>
#include <stdio.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "dt_element.h"

typedef struct {
  double r0, r1; /* base radii of from / to [m] */
  double k;      /* mean mesh stiffness [N/m] */
  double c;      /* mesh damping [N·s/m] */
  double b;      /* backlash half-width along the line of action [m] */
  double z;      /* teeth on `from` (mesh frequency = z * shaft speed) */
  double amp;    /* stiffness variation amplitude [-] */
  double phase;  /* [rad] */
} Mesh;

static const dtParamDesc params[] = {
    {.key = "r_from", .unit = "m", .rule = DT_PR_POS, .off = offsetof(Mesh, r0)},
    {.key = "r_to", .unit = "m", .rule = DT_PR_POS, .off = offsetof(Mesh, r1)},
    {.key = "k", .unit = "N/m", .rule = DT_PR_NONNEG, .off = offsetof(Mesh, k)},
    {.key = "c", .unit = "N.s/m", .rule = DT_PR_NONNEG, .off = offsetof(Mesh, c)},
    {.key = "backlash", .unit = "m", .rule = DT_PR_NONNEG, .off = offsetof(Mesh, b)},
    {.key = "stiffness_variation.amplitude",
     .unit = "1",
     .rule = DT_PR_RANGE,
     .lo = 0,
     .hi = 1,
     .rule_text = "must be in [0, 1)",
     .off = offsetof(Mesh, amp)},
    {.key = "stiffness_variation.phase", .unit = "rad", .rule = DT_PR_ANY, .off = offsetof(Mesh, phase)},
};

/* The rules that join keys: a variation needs the tooth count; a backlash
 * adds two root functions, which the compiled structure must already have. */
static int refresh(dtElem *e, dtError *err) {
  const Mesh *p = e->p;
  if (p->amp > 0 && !(p->z > 0))
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, e->name,
                        "element '%s' (gear_mesh) stiffness_variation: a stiffness variation needs "
                        "'teeth_from'",
                        e->name);
  if ((p->b > 0) != (e->nroots == 2))
    return dt_error_set(
        err, DT_ERR_INPUT, NULL, 0, 0, e->name,
        "element '%s' (gear_mesh): 'backlash' %s changes the model's structure (the contact "
        "root functions): give it in the model file",
        e->name, p->b > 0 ? "> 0 on a mesh compiled without backlash" : "0 on a mesh compiled with backlash");
  return 0;
}

static int parse(dtElem *e, const dtNode *n, const dtParseCtx *c, dtError *err) {
  static const char *const keys[] = {"type", "from", "to",       "r_from",     "r_to",
                                     "k",    "c",    "backlash", "teeth_from", "stiffness_variation",
                                     NULL};
  int rc = dt_node_check_keys(n, keys, c->what, c->name, err);
  if (rc) return rc;
  Mesh *p = calloc(1, sizeof *p);
  if (!p) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, c->name, "out of memory");
  e->p = p;
  if ((rc = dt_elem_param_d(n, &params[0], 1, 0, &p->r0, c, err))) return rc;
  if ((rc = dt_elem_param_d(n, &params[1], 1, 0, &p->r1, c, err))) return rc;
  if ((rc = dt_elem_param_d(n, &params[2], 1, 0, &p->k, c, err))) return rc;
  if ((rc = dt_elem_param_d(n, &params[3], 0, 0, &p->c, c, err))) return rc;
  if ((rc = dt_elem_param_d(n, &params[4], 0, 0, &p->b, c, err))) return rc;
  const dtNode *tz = dt_node_get(n, "teeth_from");
  if (tz) {
    long z;
    char zw[300];
    snprintf(zw, sizeof zw, "%s: 'teeth_from'", c->what);
    if ((rc = dt_node_int(tz, &z, 1, 100000, zw, c->name, err))) return rc;
    p->z = (double)z;
  }
  const dtNode *sv = dt_node_get(n, "stiffness_variation");
  if (sv) {
    static const char *const sk[] = {"amplitude", "phase", NULL};
    char what[200];
    snprintf(what, sizeof what, "%s stiffness_variation", c->what);
    if (sv->kind != DT_NODE_MAP)
      return dt_node_error(sv, err, c->name, "%s: must be a map {amplitude, phase}", what);
    if ((rc = dt_node_check_keys(sv, sk, what, c->name, err))) return rc;
    const dtNode *an = dt_node_get(sv, "amplitude"), *pn = dt_node_get(sv, "phase");
    char aw[300], pw[300];
    snprintf(aw, sizeof aw, "%s: 'amplitude'", what);
    snprintf(pw, sizeof pw, "%s: 'phase'", what);
    if (an && (rc = dt_node_number(an, &p->amp, aw, c->name, err))) return rc;
    if (pn && (rc = dt_units_value(c->units, pn, "rad", &p->phase, pw, c->name, err))) return rc;
    dtError e2;
    if (dt_elem_param_check(&params[5], c->what, p->amp, &e2))
      return dt_node_error(an, err, c->name, "%s", e2.msg);
    if (p->amp > 0 && !tz)
      return dt_node_error(sv, err, c->name, "%s: a stiffness variation needs 'teeth_from'", what);
  }
  if (p->b > 0) e->nroots = 2;
  return 0;
}

/* ---- what a diagnosis may change (dtElemType.changes / .change) ---- */

static const char *const recal_keys[] = {"c", "k", NULL};

/* torsional at a wheel: k r^2 with that wheel's radius */
static double stiffness_at(const dtElem *e, int node) {
  const Mesh *p = e->p;
  double r = node ? p->r1 : p->r0;
  return p->k * r * r;
}

static int changes(const dtElem *e) {
  const Mesh *p = e->p;
  return (p->b > 0 ? 0 : 1 << DT_CHANGE_BACKLASH) | (p->amp > 0 ? 0 : 1 << DT_CHANGE_VARIATION);
}

static int change(const dtElem *e, dtNode *node, int kind, const dtChangeHints *hi, dtChange *c) {
  const Mesh *p = e->p;
  memset(c, 0, sizeof *c);
  c->fresh = 1;
  if (kind == DT_CHANGE_BACKLASH && !(p->b > 0)) {
    double ds = hi->rel_rms > 0 ? hi->rel_rms : 1e-6;
    if (dt_elem_node_setnum(node, "backlash", ds)) return -1;
    c->np = 1;
    c->par[0] = (dtChangePar){"backlash", "backlash", ds, 1.0};
    return 0;
  }
  if (kind != DT_CHANGE_VARIATION || p->amp > 0 || (!(p->z > 0) && hi->order <= 0)) return -1;
  /* at the given tooth order, or without one at the order the residual shows */
  if (!(p->z > 0) && dt_elem_node_setnum(node, "teeth_from", (double)hi->order)) return -1;
  dtNode *sm = dt_elem_node_submap(node, "stiffness_variation");
  if (!sm || dt_elem_node_setnum(sm, "amplitude", 0.05) || dt_elem_node_setnum(sm, "phase", 0)) return -1;
  c->np = 2;
  c->par[0] = (dtChangePar){"stiffness_variation.amplitude", "amplitude", 0.05, 1.0};
  c->par[1] = (dtChangePar){"stiffness_variation.phase", "phase", 0.0, 1.0};
  if (p->z > 0)
    snprintf(c->label, sizeof c->label, "amplitude, phase");
  else
    snprintf(c->label, sizeof c->label, "amplitude, phase; teeth_from %ld: the residual's mesh order", hi->order);
  return 0;
}

static double kin_ratio(const dtElem *e) {
  const Mesh *p = e->p;
  return p->r0 / p->r1;
}

static int eval(const dtElem *e, const dtKin *k, const double *ms, dtElemOut *o) {
  (void)ms;
  const Mesh *p = e->p;
  double delta = p->r0 * k->th[0] - p->r1 * k->th[1];
  double dd = p->r0 * k->w[0] - p->r1 * k->w[1];
  double gb = 0.0, dgb = 0.0;
  if (delta > p->b) {
    gb = delta - p->b;
    dgb = 1.0;
  } else if (delta < -p->b) {
    gb = delta + p->b;
    dgb = 1.0;
  }
  double arg = p->z * k->th[0] + p->phase;
  double kk = p->k * (1.0 + p->amp * cos(arg));
  double dkk = -p->k * p->amp * p->z * sin(arg); /* d k / d theta_from */
  double F = kk * gb + p->c * dd;
  const double dF[4] = {kk * dgb * p->r0 + dkk * gb, -kk * dgb * p->r1, p->c * p->r0, -p->c * p->r1};
  o->Q[0] = -p->r0 * F;
  o->Q[1] = p->r1 * F;
  for (int j = 0; j < 4; j++) {
    o->dQ[0][j] = -p->r0 * dF[j];
    o->dQ[1][j] = p->r1 * dF[j];
  }
  o->torque = p->r1 * F;
  o->rel = delta;
  o->contact = dgb;
  return 0;
}

/* the tangent averaged over a mesh period: the cosine term averages out */
static int eval_mean(const dtElem *e, const dtKin *k, const double *ms, dtElemOut *o) {
  Mesh q = *(const Mesh *)e->p;
  q.amp = 0.0;
  dtElem e2 = *e;
  e2.p = &q;
  return eval(&e2, k, ms, o);
}

static double excite_order(const dtElem *e) {
  const Mesh *p = e->p;
  return p->z;
}

static int roots(const dtElem *e, const dtKin *k, const double *ms, double *g) {
  (void)ms;
  const Mesh *p = e->p;
  double delta = p->r0 * k->th[0] - p->r1 * k->th[1];
  g[0] = delta - p->b;
  g[1] = delta + p->b;
  return 0;
}

const dtElemType dt_gear_mesh_type = {
    .name = "gear_mesh",
    .params = params,
    .nparams = 7,
    .refresh = refresh,
    .recal_keys = recal_keys,
    .stiffness_at = stiffness_at,
    .changes = changes,
    .change = change,
    .psize = sizeof(Mesh),
    .example =
        "{type: gear_mesh, from: a, to: b, r_from: 0.03, r_to: 0.06, k: 2.0e8, c: 300, backlash: 5.0e-5, "
        "teeth_from: 23, stiffness_variation: {amplitude: 0.2, phase: 0.3}}",
    .rel_unit = "m",
    .rel_rate_unit = "m/s",
    .contact = DT_CONTACT_FLANK,
    .ground_from = 0,
    .ground_to = 0,
    .parse = parse,
    .free = free,
    .kin_ratio = kin_ratio,
    .eval = eval,
    .roots = roots,
    .eval_mean = eval_mean,
    .excite_order = excite_order,
};
