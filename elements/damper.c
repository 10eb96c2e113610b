/* dtsim element `damper`: viscous torsional damper.
 *   T = c * d(theta_from - theta_to)/dt,  -T on `from`, +T on `to`. */
#include <stddef.h>
#include <stdlib.h>

#include "dt_element.h"

typedef struct {
  double c; /* damping [N·m·s/rad] */
} Damper;

static const dtParamDesc params[] = {
    {.key = "c", .unit = "N.m.s/rad", .rule = DT_PR_NONNEG, .off = offsetof(Damper, c)},
};

static int parse(dtElem *e, const dtNode *n, const dtParseCtx *c, dtError *err) {
  static const char *const keys[] = {"type", "from", "to", "c", NULL};
  int rc = dt_node_check_keys(n, keys, c->what, c->name, err);
  if (rc) return rc;
  Damper *p = calloc(1, sizeof *p);
  if (!p) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, c->name, "out of memory");
  e->p = p;
  return dt_elem_param_d(n, &params[0], 1, 0, &p->c, c, err);
}

static const char *const recal_keys[] = {"c", NULL};

static int eval(const dtElem *e, const dtKin *k, const double *ms, dtElemOut *o) {
  (void)ms;
  const Damper *p = e->p;
  double dphi = k->w[0] - k->w[1];
  double T = p->c * dphi;
  o->Q[0] = -T;
  o->Q[1] = T;
  for (int i = 0; i < 2; i++)
    for (int j = 0; j < 4; j++) o->dQ[i][j] = 0.0;
  o->dQ[0][2] = -p->c;
  o->dQ[0][3] = p->c;
  o->dQ[1][2] = p->c;
  o->dQ[1][3] = -p->c;
  o->torque = T;
  o->rel = k->th[0] - k->th[1];
  o->contact = 0;
  return 0;
}

const dtElemType dt_damper_type = {
    .name = "damper",
    .params = params,
    .nparams = 1,
    .psize = sizeof(Damper),
    .recal_keys = recal_keys,
    .friction_across = 1,
    .example = "{type: damper, from: a, to: b, c: 2.0}",
    .ground_from = 0,
    .ground_to = 1,
    .parse = parse,
    .free = free,
    .kin_ratio = NULL,
    .eval = eval,
};
