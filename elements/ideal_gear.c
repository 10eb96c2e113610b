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

static int parse(dtElem *e, const dtNode *n, const dtParseCtx *c, dtError *err) {
  static const char *const keys[] = {"type", "from", "to", "ratio", "teeth", "support", NULL};
  int rc = dt_node_check_keys(n, keys, c->what, c->name, err);
  if (rc) return rc;
  IdealGear *p = calloc(1, sizeof *p);
  if (!p) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, c->name, "out of memory");
  e->p = p;
  if ((rc = dt_elem_parse_ratio(n, &p->ratio, c, err))) return rc;
  e->rigid = 1;
  e->ratio = p->ratio;
  return 0;
}

const dtElemType dt_ideal_gear_type = {
    .name = "ideal_gear",
    .psize = sizeof(IdealGear),
    .example = "{type: ideal_gear, from: a, to: b, ratio: 3.0}",
    .ground_from = 0,
    .ground_to = 0,
    .parse = parse,
    .free = free,
    .kin_ratio = dt_elem_kin_ratio_rigid,
    .eval = dt_elem_eval_constraint,
};
