/* dtsim element `ideal_gear`: an ideal (lossless, backlash-free) gear pair
 * between two inertias (MSL Rotational.Components.IdealGear), its support
 * (housing) on ground or, with `support: INERTIA`, on a third inertia.
 *
 *   theta_from = ratio * theta_to          (ratio != 0; w likewise)
 *   torque on to:   T,   torque on from: -T / ratio   (power balance)
 *
 * It is a rigid kinematic constraint: core/dt_structure.c merges the two
 * inertias into one body (theta_i = s_i q_body, J_body = sum J_i s_i^2), so
 * it adds no state and no stiffness; the transmitted torque T is computed by
 * the solver from the accelerations and torques of the part beyond it
 * (dt_eval.c, link_torques) and reported as its `torque`.  Its
 * `relative_angle` / `relative_speed` are theta_from - theta_to (not zero
 * unless ratio = 1).
 *
 * Keys: `ratio` (dimensionless, required, non-zero; negative reverses the
 * direction, as an external gear pair).  The ratio may instead be given as
 * tooth counts, `teeth: [z_from, z_to]` with ratio = z_to / z_from (the
 * driving gear `from` with z_from teeth turns z_to/z_from times as fast).
 * A rigid gear to ground and rigid loops are rejected by the structure
 * builder (make one element compliant).
 *
 * With `support: S` (an inertia, the housing) the constraint is relative to
 * the housing, and the housing takes the reaction torque:
 *   theta_from - theta_S = ratio * (theta_to - theta_S)
 *   torque on to: T,  on from: -T / ratio,  on S: -(T - T / ratio)
 * (power balance: the housing's torque makes the three sum to zero).  This
 * three-node constraint removes one coordinate: core/dt_structure.c expresses
 * one of the three bodies (preferably `to`'s) through the other two, so that
 * inertia's angle depends on two body coordinates.  `to` may then be a
 * massless node (J: 0), e.g. the flange a spring starts from.  `support:
 * ground` is the same as no support. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "dt_element.h"

typedef struct {
  double ratio; /* theta_from / theta_to [-] */
} IdealGear;

static int parse_teeth(const dtNode *tn, double *ratio, const dtParseCtx *c, dtError *err) {
  if (tn->kind != DT_NODE_SEQ || tn->n != 2)
    return dt_node_error(tn, err, c->name,
                         "%s: 'teeth' must be a pair [z_from, z_to] of tooth counts", c->what);
  long z[2];
  for (int i = 0; i < 2; i++) {
    char w[320];
    snprintf(w, sizeof w, "%s: 'teeth' %s", c->what, i ? "z_to" : "z_from");
    int rc = dt_node_int(tn->items[i], &z[i], 1, 1000000, w, c->name, err);
    if (rc) return rc;
  }
  *ratio = (double)z[1] / (double)z[0];
  return 0;
}

static int parse(dtElem *e, const dtNode *n, const dtParseCtx *c, dtError *err) {
  static const char *const keys[] = {"type", "from", "to", "ratio", "teeth", "support", NULL};
  int rc = dt_node_check_keys(n, keys, c->what, c->name, err);
  if (rc) return rc;
  IdealGear *p = calloc(1, sizeof *p);
  if (!p) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, c->name, "out of memory");
  e->p = p;
  const dtNode *rn = dt_node_get(n, "ratio"), *tn = dt_node_get(n, "teeth");
  if (rn && tn)
    return dt_node_error(tn, err, c->name, "%s: give either 'ratio' or 'teeth', not both", c->what);
  if (!rn && !tn)
    return dt_node_error(n, err, c->name,
                         "%s: missing required key 'ratio' (theta_from = ratio * theta_to) "
                         "or 'teeth: [z_from, z_to]'", c->what);
  if (tn) {
    if ((rc = parse_teeth(tn, &p->ratio, c, err))) return rc;
  } else {
    char w[320];
    snprintf(w, sizeof w, "%s: 'ratio'", c->what);
    if ((rc = dt_units_value(c->units, rn, "1", &p->ratio, w, c->name, err))) return rc;
    if (!(p->ratio != 0) || !isfinite(p->ratio))
      return dt_node_error(rn, err, c->name,
                           "%s: 'ratio' must be a finite non-zero number (theta_from = ratio * "
                           "theta_to), got %g", c->what, p->ratio);
  }
  e->rigid = 1;
  e->ratio = p->ratio;
  return 0;
}



const dtElemType dt_ideal_gear_type = {
    .name = "ideal_gear", .ground_from = 0, .ground_to = 0, .parse = parse, .free = free,
    .kin_ratio = dt_elem_kin_ratio_rigid, .eval = dt_elem_eval_constraint,
};
