/* dtsim element `friction`: Coulomb friction of constant size across two
 * inertias or from one inertia to ground.
 *   slipping: T = torque * sign(w_rel), w_rel = w_from - w_to (-T on from, +T on to)
 *   stuck:    w_rel = 0 exactly, T = whatever holds it, while |T| <= torque.
 * The stick/slip mode machine lives in the solver (solver/stickslip.c); this
 * file only says how large the friction torque is. */
#include <stddef.h>
#include <stdlib.h>

#include "dt_element.h"

typedef struct {
  double torque; /* Coulomb (and breakaway) torque [N·m] */
} Friction;

static const dtParamDesc params[] = {
    {.key = "torque", .unit = "N.m", .rule = DT_PR_NONNEG, .off = offsetof(Friction, torque)},
};

static int parse(dtElem *e, const dtNode *n, const dtParseCtx *c, dtError *err) {
  static const char *const keys[] = {"type", "from", "to", "torque", NULL};
  int rc = dt_node_check_keys(n, keys, c->what, c->name, err);
  if (rc) return rc;
  Friction *p = calloc(1, sizeof *p);
  if (!p) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, c->name, "out of memory");
  e->p = p;
  e->stickslip = 1;
  return dt_elem_param_d(n, &params[0], 1, 0, &p->torque, c, err);
}

static const char *const recal_keys[] = {"torque", NULL};

static int friction(const dtElem *e, double t, double w_rel, double *t_slip, double *dt_slip_dw,
                    double *t_fwd, double *t_bwd) {
  (void)t;
  (void)w_rel;
  const Friction *p = e->p;
  *t_slip = p->torque;
  *dt_slip_dw = 0.0;
  *t_fwd = *t_bwd = p->torque;
  return 0;
}

const dtElemType dt_friction_type = {
    .name = "friction",
    .params = params,
    .nparams = 1,
    .psize = sizeof(Friction),
    .recal_keys = recal_keys,
    .example = "{type: friction, from: a, to: b, torque: 3.0}",
    .ground_from = 0,
    .ground_to = 1,
    .parse = parse,
    .free = free,
    .kin_ratio = NULL,
    .friction = friction,
};
