/* dtsim element `shaft`: torsional spring-damper.
 *   phi = theta_from - theta_to,  T = k*phi + c*dphi/dt,
 *   torque -T on `from`, +T on `to`. */
#include <stddef.h>
#include <stdlib.h>

#include "dt_element.h"

typedef struct {
  double k; /* torsional stiffness [N·m/rad] */
  double c; /* torsional damping [N·m·s/rad] */
} Shaft;

static const dtParamDesc params[] = {
    {.key = "k", .unit = "N.m/rad", .rule = DT_PR_NONNEG, .off = offsetof(Shaft, k)},
    {.key = "c", .unit = "N.m.s/rad", .rule = DT_PR_NONNEG, .off = offsetof(Shaft, c)},
};

static int parse(dtElem *e, const dtNode *n, const dtParseCtx *c, dtError *err) {
  static const char *const keys[] = {"type", "from", "to", "k", "c", NULL};
  int rc = dt_node_check_keys(n, keys, c->what, c->name, err);
  if (rc) return rc;
  Shaft *p = calloc(1, sizeof *p);
  if (!p) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, c->name, "out of memory");
  e->p = p;
  if ((rc = dt_elem_param_d(n, &params[0], 1, 0, &p->k, c, err))) return rc;
  return dt_elem_param_d(n, &params[1], 0, 0, &p->c, c, err);
}

static const char *const recal_keys[] = {"c", "k", NULL};

static double stiffness_at(const dtElem *e, int node) {
  (void)node;
  return ((const Shaft *)e->p)->k;
}

static double kin_ratio(const dtElem *e) {
  (void)e;
  return 1.0;
}

static int eval(const dtElem *e, const dtKin *k, const double *ms, dtElemOut *o) {
  (void)ms;
  const Shaft *p = e->p;
  double phi = k->th[0] - k->th[1], dphi = k->w[0] - k->w[1];
  double T = p->k * phi + p->c * dphi;
  o->Q[0] = -T;
  o->Q[1] = T;
  const double d[4] = {p->k, -p->k, p->c, -p->c};
  for (int j = 0; j < 4; j++) {
    o->dQ[0][j] = -d[j];
    o->dQ[1][j] = d[j];
  }
  o->torque = T;
  o->rel = phi;
  o->contact = 0;
  return 0;
}

const dtElemType dt_shaft_type = {
    .name = "shaft",
    .params = params,
    .nparams = 2,
    .psize = sizeof(Shaft),
    .recal_keys = recal_keys,
    .friction_across = 1,
    .stiffness_at = stiffness_at,
    .example = "{type: shaft, from: a, to: b, k: 1.0e4, c: 0.5}",
    .ground_from = 0,
    .ground_to = 1,
    .parse = parse,
    .free = free,
    .kin_ratio = kin_ratio,
    .eval = eval,
};
