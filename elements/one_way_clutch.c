/* dtsim element `one_way_clutch`: a free-wheel in parallel with a plate
 * clutch (the law of MSL Rotational.Components.OneWayClutch).
 *
 *   w_rel = w_from - w_to,  T acts +T on `to`, -T on `from`.
 *   `from` drives `to`: the free-wheel locks whenever w_rel would become
 *   positive (from overtaking to) and then transmits any torque T >= 0
 *   without limit.  It overruns (w_rel < 0, mode -1) freely apart from the
 *   clutch friction:
 *     fn(t)  = fn_max * engage(t)                      (0 when engage <= 0)
 *     tau0   = mu(0) * cgeo * fn                        sliding torque at w = 0
 *     overrunning:  T = -cgeo * fn * mu(|w_rel|)        (mode -1)
 *     locked:       w_rel = 0 (mode 0) while  -tau0_max <= T < +inf,
 *                   tau0_max = peak2 * tau0                  if fn > 0,
 *                            = 1e-4 * mu(0) * cgeo * fn_max   if fn = 0,
 *                   peak2 = max(peak, 1 + 1e-4)
 *   A locked clutch is released (mode 0 -> -1) when the torque holding `to`
 *   back exceeds tau0_max; an overrunning one locks (mode -1 -> 0) when
 *   w_rel reaches 0 and the torque that keeps it locked is >= -tau0_max.
 *   The element is never free (mode 2): without normal force it is still a
 *   free-wheel, which is why it has no engagement callback.
 *
 * Correspondence with MSL (flange_a = from, flange_b = to):
 *   MSL phi_rel = phi_b - phi_a = -phi,  w_rel_MSL = -w_rel,  tau = -T.
 *   MSL:  stuck = locked or w_rel_MSL <= 0;
 *         startForward = pre(stuck) and (sa > tau0_max or pre(startForward)
 *                        and sa > tau0 or w_rel_MSL > w_small);
 *         locked = pre(stuck) and not startForward;
 *         tau = locked ? sa : (free ? 0 : cgeo*fn*mu(w_rel_MSL)).
 *   So MSL's "stuck" is dtsim's mode 0, MSL's forward sliding (overrunning)
 *   is dtsim's mode -1, and the break-away "sa > tau0_max" is T < -tau0_max.
 *   The hysteresis "pre(startForward) and sa > tau0" (keep sliding while the
 *   torque exceeds the sliding torque) is what the solver's slipping phase
 *   does anyway: once released, w_rel moves away from 0 while |T| > tau0.
 *   MSL's w_small (default 1e10, a velocity reinit guard) has no analogue.
 *
 * Keys as the clutch (fn_max, mu | mu_table, peak, cgeo, engage), with
 * fn_max optional here (default 0: a pure free-wheel whose overrunning
 * releases at any negative torque).  `from: ground` makes a backstop: `to`
 * may turn forward (w_to > 0) freely and is held against turning backward.
 * Start with w_from <= w_to: a start with w_from > w_to slips forward with
 * the clutch torque until the speeds meet (MSL rejects such start values).
 *
 * The stick/slip machine is the solver's (solver/stickslip.c); this file
 * gives the torque limits (friction) and the stop times of engage(t).  The
 * clutch law itself (parsing, fn(t), mu(|w|)) is shared with clutch.c. */
#include <math.h>
#include <stdlib.h>

#include "clutch_law.h"

#define OWC_EPS0 1.0e-4 /* MSL's relative hysteresis eps0 */

static int parse(dtElem *e, const dtNode *n, const dtParseCtx *c, dtError *err) {
  dtClutchLaw *L;
  int rc = dt_clutch_law_parse(&L, n, c, 0, err);
  e->p = L;
  if (rc) return rc;
  e->stickslip = 1;
  return 0;
}

static int friction(const dtElem *e, double t, double w_rel, double *t_slip, double *dt_slip_dw,
                    double *t_fwd, double *t_bwd) {
  const dtClutchLaw *L = e->p;
  double fn = dt_clutch_law_fn(L, t), cgeo = dt_clutch_law_cgeo(L), dmu, dmu0;
  double mu0 = dt_clutch_law_mu(L, 0.0, &dmu0);
  *t_fwd = HUGE_VAL; /* locked against from overtaking to */
  if (fn > 0) {
    double mu = dt_clutch_law_mu(L, fabs(w_rel), &dmu);
    double peak2 = fmax(dt_clutch_law_peak(L), 1.0 + OWC_EPS0);
    *t_slip = cgeo * fn * mu;
    *dt_slip_dw = cgeo * fn * dmu;
    *t_bwd = peak2 * mu0 * cgeo * fn;
  } else {
    *t_slip = *dt_slip_dw = 0.0;
    *t_bwd = OWC_EPS0 * mu0 * cgeo * dt_clutch_law_fn_max(L);
  }
  return 0;
}

static double next_break(const dtElem *e, double t) { return dt_clutch_law_next_break(e->p, t); }

const dtElemType dt_one_way_clutch_type = {
    .name = "one_way_clutch",
    .params = dt_clutch_law_params,
    .nparams = 5,
    .param_ptr = dt_clutch_law_param_ptr,
    .param_signal = dt_clutch_law_param_signal,
    .psize = 0,
    .copy = dt_clutch_law_copy,
    .example = "{type: one_way_clutch, from: a, to: b, fn_max: 100, mu: 0.2}",
    .ground_from = 1,
    .ground_to = 1,
    .parse = parse,
    .free = dt_clutch_law_free,
    .kin_ratio = NULL,
    .friction = friction,
    .engagement = NULL,
    .next_break = next_break,
};
