/* dtsim element `planet_mesh`: a compliant gear contact between a central
 * gear (`from`: a sun, or a ring gear) and a planet (`to`) whose axis is
 * carried by `carrier` (a third inertia; ground: a fixed axis).  The contact
 * is written in the carrier's frame, along the line of action:
 *
 *   theta'_j = theta_j - theta_carrier                       (j = from, to)
 *   delta = r_from theta'_from + s r_to theta'_to            [m]
 *           s = +1 `mesh: external` (a sun: the planet turns the other way),
 *           s = -1 `mesh: internal` (a ring: it turns the same way)
 *   k(theta) = k (1 + amplitude cos(teeth_from theta'_from + phase))
 *   F = k gb(delta) + c delta',  gb: dead zone of half-width `backlash`
 *   torque -r_from F on `from`, -s r_to F on `to`,
 *   (r_from + s r_to) F on the carrier (the reaction: the three sum to 0).
 *
 * This is the purely torsional model of a planetary stage (Lin and Parker,
 * J. Vib. Acoust. 121, 1999): the planet's angle is absolute (its kinetic
 * energy is J w_planet^2 / 2), the mesh sees it relative to the carrier.
 * Its reported `torque` is the torque on `to` (-s r_to F), `mesh_force` is
 * F (> 0 on the drive flank), `relative_angle` is delta in m, and
 * `teeth_in_contact` 1 in contact, 0 in the backlash.  The solver measures
 * the nodes in the carrier's frame and gives the carrier the reaction
 * (dtElem.support, dt_elem_framed); element `planetary` generates one per
 * planet and central gear, and a compound set (stepped planets, a
 * Ravigneaux set) is written with these directly.  Root functions (backlash
 * > 0): delta = +b and delta = -b. */
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dt_element.h"

typedef struct {
  double r0, r1; /* base radii of from / to [m] */
  double k;      /* mean mesh stiffness [N/m] */
  double c;      /* mesh damping [N·s/m] */
  double b;      /* backlash half-width along the line of action [m] */
  double z;      /* teeth on `from` (mesh frequency = z * its speed relative to the carrier) */
  double amp;    /* stiffness variation amplitude [-] */
  double phase;  /* [rad] */
  double sgn;    /* +1 external, -1 internal */
} PMesh;

static const dtParamDesc params[] = {
    {.key = "r_from", .unit = "m", .rule = DT_PR_POS, .off = offsetof(PMesh, r0)},
    {.key = "r_to", .unit = "m", .rule = DT_PR_POS, .off = offsetof(PMesh, r1)},
    {.key = "k", .unit = "N/m", .rule = DT_PR_NONNEG, .off = offsetof(PMesh, k)},
    {.key = "c", .unit = "N.s/m", .rule = DT_PR_NONNEG, .off = offsetof(PMesh, c)},
    {.key = "backlash", .unit = "m", .rule = DT_PR_NONNEG, .off = offsetof(PMesh, b)},
    {.key = "stiffness_variation.amplitude",
     .unit = "1",
     .rule = DT_PR_RANGE,
     .lo = 0,
     .hi = 1,
     .rule_text = "must be in [0, 1)",
     .off = offsetof(PMesh, amp)},
    {.key = "stiffness_variation.phase", .unit = "rad", .rule = DT_PR_ANY, .off = offsetof(PMesh, phase)},
};

static const char *const node_keys[] = {"from", "to", "carrier", NULL};

/* w'_to = kr w'_from in rolling without deflection */
static double roll_ratio(const PMesh *p) { return -p->sgn * p->r0 / p->r1; }

/* the speed tie over (from, to, carrier): kr (w_f - w_c) - (w_t - w_c) = 0 */
static void set_tie(dtElem *e) {
  const PMesh *p = e->p;
  double kr = roll_ratio(p);
  e->has_tie = e->support >= 0;
  e->tie[0] = kr;
  e->tie[1] = -1.0;
  e->tie[2] = 1.0 - kr;
  for (int j = 0; j < 3; j++) e->block[j] = 1.0; /* still in the carrier's frame */
}

static int refresh(dtElem *e, dtError *err) {
  const PMesh *p = e->p;
  if (p->amp > 0 && !(p->z > 0))
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, e->name,
                        "element '%s' (planet_mesh) stiffness_variation: a stiffness variation needs "
                        "'teeth_from'",
                        e->name);
  if ((p->b > 0) != (e->nroots == 2))
    return dt_error_set(
        err, DT_ERR_INPUT, NULL, 0, 0, e->name,
        "element '%s' (planet_mesh): 'backlash' %s changes the model's structure (the contact "
        "root functions): give it in the model file",
        e->name, p->b > 0 ? "> 0 on a mesh compiled without backlash" : "0 on a mesh compiled with backlash");
  set_tie(e);
  return 0;
}

static int parse_variation(PMesh *p, const dtNode *n, const dtParseCtx *c, dtError *err) {
  const dtNode *sv = dt_node_get(n, "stiffness_variation");
  if (!sv) return 0;
  static const char *const sk[] = {"amplitude", "phase", NULL};
  char what[200];
  snprintf(what, sizeof what, "%s stiffness_variation", c->what);
  if (sv->kind != DT_NODE_MAP)
    return dt_node_error(sv, err, c->name, "%s: must be a map {amplitude, phase}", what);
  int rc = dt_node_check_keys(sv, sk, what, c->name, err);
  if (rc) return rc;
  if ((rc = dt_elem_param_d(sv, &params[5], 0, 0, &p->amp, c, err))) return rc;
  if ((rc = dt_elem_param_d(sv, &params[6], 0, 0, &p->phase, c, err))) return rc;
  if (p->amp > 0 && !(p->z > 0))
    return dt_node_error(sv, err, c->name, "%s: a stiffness variation needs 'teeth_from'", what);
  return 0;
}

static int parse(dtElem *e, const dtNode *n, const dtParseCtx *c, dtError *err) {
  static const char *const keys[] = {"type", "from", "to", "carrier",  "mesh",       "r_from",
                                     "r_to", "k",    "c",  "backlash", "teeth_from", "stiffness_variation",
                                     NULL};
  int rc = dt_node_check_keys(n, keys, c->what, c->name, err);
  if (rc) return rc;
  PMesh *p = calloc(1, sizeof *p);
  if (!p) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, c->name, "out of memory");
  e->p = p;
  if (e->node[1] < 0)
    return dt_node_error(dt_node_get(n, "to"), err, c->name, "%s: 'to' is the planet: an inertia, not ground",
                         c->what);
  p->sgn = 1.0;
  const dtNode *mn = dt_node_get(n, "mesh");
  if (mn) {
    if (mn->kind != DT_NODE_SCALAR || (strcmp(mn->str, "external") != 0 && strcmp(mn->str, "internal") != 0))
      return dt_node_error(mn, err, c->name,
                           "%s: 'mesh' must be external (a sun and its planet) or internal (a ring gear and "
                           "its planet)",
                           c->what);
    p->sgn = strcmp(mn->str, "internal") == 0 ? -1.0 : 1.0;
  }
  for (int k = 0; k < 5; k++) {
    double *dst[] = {&p->r0, &p->r1, &p->k, &p->c, &p->b};
    if ((rc = dt_elem_param_d(n, &params[k], k < 3, 0, dst[k], c, err))) return rc;
  }
  const dtNode *tz = dt_node_get(n, "teeth_from");
  if (tz) {
    long z;
    char zw[300];
    snprintf(zw, sizeof zw, "%s: 'teeth_from'", c->what);
    if ((rc = dt_node_int(tz, &z, 1, 100000, zw, c->name, err))) return rc;
    p->z = (double)z;
  }
  if ((rc = parse_variation(p, n, c, err))) return rc;
  if (p->b > 0) e->nroots = 2;
  set_tie(e);
  return 0;
}

static int eval(const dtElem *e, const dtKin *k, const double *ms, dtElemOut *o) {
  (void)ms;
  const PMesh *p = e->p;
  double s = p->sgn;
  double delta = p->r0 * k->th[0] + s * p->r1 * k->th[1];
  double dd = p->r0 * k->w[0] + s * p->r1 * k->w[1];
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
  double dkk = -p->k * p->amp * p->z * sin(arg); /* d k / d theta'_from */
  double F = kk * gb + p->c * dd;
  const double dF[4] = {kk * dgb * p->r0 + dkk * gb, kk * dgb * s * p->r1, p->c * p->r0, p->c * s * p->r1};
  o->Q[0] = -p->r0 * F;
  o->Q[1] = -s * p->r1 * F;
  for (int j = 0; j < 4; j++) {
    o->dQ[0][j] = -p->r0 * dF[j];
    o->dQ[1][j] = -s * p->r1 * dF[j];
  }
  o->torque = o->Q[1] + 0.0; /* (no -0) */
  o->rel = delta;
  o->contact = dgb;
  o->force = F;
  return 0;
}

/* the tangent averaged over a mesh period: the cosine term averages out */
static int eval_mean(const dtElem *e, const dtKin *k, const double *ms, dtElemOut *o) {
  PMesh q = *(const PMesh *)e->p;
  q.amp = 0.0;
  dtElem e2 = *e;
  e2.p = &q;
  return eval(&e2, k, ms, o);
}

static int roots(const dtElem *e, const dtKin *k, const double *ms, double *g) {
  (void)ms;
  const PMesh *p = e->p;
  double delta = p->r0 * k->th[0] + p->sgn * p->r1 * k->th[1];
  g[0] = delta - p->b;
  g[1] = delta + p->b;
  return 0;
}

static double kin_ratio(const dtElem *e) { return roll_ratio(e->p); }

static double excite_order(const dtElem *e) { return ((const PMesh *)e->p)->z; }

/* ---- what a diagnosis may change (as a gear_mesh's) ---- */

static const char *const recal_keys[] = {"c", "k", NULL};

static double stiffness_at(const dtElem *e, int node) {
  const PMesh *p = e->p;
  double r = node ? p->r1 : p->r0;
  return p->k * r * r;
}

static int changes(const dtElem *e) {
  const PMesh *p = e->p;
  return (p->b > 0 ? 0 : 1 << DT_CHANGE_BACKLASH) | (p->amp > 0 ? 0 : 1 << DT_CHANGE_VARIATION);
}

static int change(const dtElem *e, dtNode *node, int kind, const dtChangeHints *hi, dtChange *c) {
  const PMesh *p = e->p;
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
  if (!(p->z > 0) && dt_elem_node_setnum(node, "teeth_from", (double)hi->order)) return -1;
  dtNode *sm = dt_elem_node_submap(node, "stiffness_variation");
  if (!sm || dt_elem_node_setnum(sm, "amplitude", 0.05) || dt_elem_node_setnum(sm, "phase", 0)) return -1;
  c->np = 2;
  c->par[0] = (dtChangePar){"stiffness_variation.amplitude", "amplitude", 0.05, 1.0};
  c->par[1] = (dtChangePar){"stiffness_variation.phase", "phase", 0.0, 1.0};
  snprintf(c->label, sizeof c->label, "amplitude, phase");
  return 0;
}

const dtElemType dt_planet_mesh_type = {
    .name = "planet_mesh",
    .node_keys = node_keys,
    .params = params,
    .nparams = 7,
    .refresh = refresh,
    .recal_keys = recal_keys,
    .stiffness_at = stiffness_at,
    .changes = changes,
    .change = change,
    .psize = sizeof(PMesh),
    .example =
        "{type: planet_mesh, from: a, to: b, carrier: c, mesh: internal, r_from: 0.09, r_to: 0.03, "
        "k: 3.0e8, c: 250, backlash: 4.0e-5, teeth_from: 72, stiffness_variation: {amplitude: 0.2, "
        "phase: 0.7}}",
    .rel_unit = "m",
    .contact = DT_CONTACT_FLANK,
    .mesh_force = 1,
    .parse = parse,
    .free = free,
    .kin_ratio = kin_ratio,
    .eval = eval,
    .roots = roots,
    .eval_mean = eval_mean,
    .excite_order = excite_order,
};
