/* dtsim element `gear_mesh`: a compliant gear contact along the line of action.
 *   delta = r_from*theta_from - r_to*theta_to               [m]
 *   k(theta) = k*(1 + amplitude*cos(teeth_from*theta_from + phase))
 *   F = k(theta_from)*gb(delta) + c*d(delta)/dt,  gb: dead zone of half-width b
 *   torque -r_from*F on `from`, +r_to*F on `to` (reported torque: r_to*F).
 * Root functions (b > 0): delta = +b and delta = -b. */
#include <stdio.h>
#include <math.h>
#include <stdlib.h>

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

static int parse(dtElem *e, const dtNode *n, const dtParseCtx *c, dtError *err) {
  static const char *const keys[] = {"type", "from", "to",       "r_from",     "r_to",
                                     "k",    "c",    "backlash", "teeth_from", "stiffness_variation",
                                     NULL};
  int rc = dt_node_check_keys(n, keys, c->what, c->name, err);
  if (rc) return rc;
  Mesh *p = calloc(1, sizeof *p);
  if (!p) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, c->name, "out of memory");
  e->p = p;
  if ((rc = dt_elem_param(n, "r_from", "m", 1, 0, 1, &p->r0, c, err))) return rc;
  if ((rc = dt_elem_param(n, "r_to", "m", 1, 0, 1, &p->r1, c, err))) return rc;
  if ((rc = dt_elem_param(n, "k", "N/m", 1, 0, 0, &p->k, c, err))) return rc;
  if ((rc = dt_elem_param(n, "c", "N.s/m", 0, 0, 0, &p->c, c, err))) return rc;
  if ((rc = dt_elem_param(n, "backlash", "m", 0, 0, 0, &p->b, c, err))) return rc;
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
    if (p->amp < 0 || p->amp >= 1)
      return dt_node_error(an, err, c->name, "%s: 'amplitude' must be in [0, 1), got %g", what, p->amp);
    if (p->amp > 0 && !tz)
      return dt_node_error(sv, err, c->name, "%s: a stiffness variation needs 'teeth_from'", what);
  }
  if (p->b > 0) e->nroots = 2;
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
