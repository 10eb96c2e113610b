/* dtsim element `clearance`: an elastic coupling with play that never pulls
 * (the law of MSL Rotational.Components.ElastoBacklash, outside
 * initialisation).
 *
 *   phi = theta_from - theta_to - phi0,  w = dphi/dt,  bh = b/2
 *   (b: total backlash, phi0: relative angle at the middle of the gap)
 *   |phi| <= bh:  T = 0                                        (in the gap)
 *   phi >  bh:    tau_c = k*(phi - bh),  tau_d = c*w
 *                 T = 0                          if tau_c + tau_d <= 0
 *                   = tau_c + min(tau_c, tau_d)  otherwise
 *   phi < -bh:    tau_c = k*(phi + bh),  tau_d = c*w
 *                 T = 0                          if tau_c + tau_d >= 0
 *                   = tau_c + max(tau_c, tau_d)  otherwise
 *   torque -T on `from`, +T on `to` (`to: ground` allowed).
 *
 * T is continuous everywhere (the min/max makes the damping torque fade in
 * from zero at first contact, and the contact never pulls), but its slope
 * jumps at four kinds of kinks, each a root function so that CVODE does not
 * step over them:
 *   g0 = phi - bh,  g1 = phi + bh                 (entering / leaving the gap)
 *   g2 = tau_c + tau_d,  g3 = tau_c - tau_d        (the flank in contact:
 *        separation without pulling; the min/max switch) -- evaluated for the
 *        flank of the discrete state `side` (+1, -1; 0 in the gap: g2 = g3 = 1).
 * The torque itself is evaluated from the state (not from `side`), so a
 * wrong guess of `side` at an exact tie costs at most a kink stop, never a
 * wrong torque.
 *
 * Continuity: entering contact at phi = bh with w > 0, tau_c = 0 <= tau_d so
 * T = 2 tau_c = 0; at tau_c + tau_d = 0 both branches give 0; at tau_c =
 * tau_d they agree.  Slopes: dT/dphi = 2k on the min(tau_c) branch, k and
 * dT/dw = c on the tau_c + tau_d branch, 0 in the gap or when separating.
 * (MSL's ElastoBacklash2 differs: T = tau_c + tau_d without the min.)
 *
 * Keys: `b` (rad, required, >= 0), `k` (N.m/rad, required, >= 0), `c`
 * (N.m.s/rad, default 0), `phi0` (rad, default 0).  With from = flange_a,
 * MSL's phi_rel = -(theta_from - theta_to), phi_rel0 = -phi0 and its torque
 * tau = -T; the law is odd, so it reads the same in both conventions.  The
 * `relative_angle` sensor reports theta_from - theta_to (phi0 not removed). */
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>

#include "dt_element.h"

typedef struct {
  double b;    /* total backlash [rad] */
  double bh;   /* half of it [rad] */
  double k;    /* stiffness in contact [N.m/rad] */
  double c;    /* damping in contact [N.m.s/rad] */
  double phi0; /* relative angle at the middle of the gap [rad] */
} Clearance;

static const dtParamDesc params[] = {
    {.key = "b", .unit = "rad", .rule = DT_PR_NONNEG, .off = offsetof(Clearance, b)},
    {.key = "k", .unit = "N.m/rad", .rule = DT_PR_NONNEG, .off = offsetof(Clearance, k)},
    {.key = "c", .unit = "N.m.s/rad", .rule = DT_PR_NONNEG, .off = offsetof(Clearance, c)},
    {.key = "phi0", .unit = "rad", .rule = DT_PR_ANY, .off = offsetof(Clearance, phi0)},
};

static int refresh(dtElem *e, dtError *err) {
  (void)err;
  Clearance *p = e->p;
  p->bh = 0.5 * p->b;
  return 0;
}

static int parse(dtElem *e, const dtNode *n, const dtParseCtx *c, dtError *err) {
  static const char *const keys[] = {"type", "from", "to", "b", "k", "c", "phi0", NULL};
  int rc = dt_node_check_keys(n, keys, c->what, c->name, err);
  if (rc) return rc;
  Clearance *p = calloc(1, sizeof *p);
  if (!p) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, c->name, "out of memory");
  e->p = p;
  if ((rc = dt_elem_param_d(n, &params[0], 1, 0, &p->b, c, err))) return rc;
  if ((rc = dt_elem_param_d(n, &params[1], 1, 0, &p->k, c, err))) return rc;
  if ((rc = dt_elem_param_d(n, &params[2], 0, 0, &p->c, c, err))) return rc;
  if ((rc = dt_elem_param_d(n, &params[3], 0, 0, &p->phi0, c, err))) return rc;
  refresh(e, err);
  e->nroots = 4;
  e->nms = 1; /* side: -1, 0, +1 */
  return 0;
}

/* Torque and its partial derivatives dT/dphi, dT/dw at a state. */
static double law(const Clearance *p, double phi, double w, double *dTdphi, double *dTdw) {
  *dTdphi = *dTdw = 0.0;
  double s;
  if (phi > p->bh)
    s = 1.0;
  else if (phi < -p->bh)
    s = -1.0;
  else
    return 0.0;
  double tc = p->k * (phi - s * p->bh), td = p->c * w;
  if (s * (tc + td) <= 0) return 0.0; /* separating: no pull */
  if (s * tc <= s * td) {             /* min (s = 1) / max (s = -1) picks tau_c */
    *dTdphi = 2.0 * p->k;
    return 2.0 * tc;
  }
  *dTdphi = p->k;
  *dTdw = p->c;
  return tc + td;
}

static int eval(const dtElem *e, const dtKin *k, const double *ms, dtElemOut *o) {
  (void)ms;
  const Clearance *p = e->p;
  double phi = k->th[0] - k->th[1] - p->phi0, w = k->w[0] - k->w[1], dp, dw;
  double T = law(p, phi, w, &dp, &dw);
  o->Q[0] = -T;
  o->Q[1] = T;
  const double d[4] = {dp, -dp, dw, -dw};
  for (int j = 0; j < 4; j++) {
    o->dQ[0][j] = -d[j];
    o->dQ[1][j] = d[j];
  }
  o->torque = T;
  o->rel = phi + p->phi0;
  o->contact = fabs(phi) > p->bh ? 1.0 : 0.0;
  return 0;
}

static int roots(const dtElem *e, const dtKin *k, const double *ms, double *g) {
  const Clearance *p = e->p;
  double phi = k->th[0] - k->th[1] - p->phi0, w = k->w[0] - k->w[1];
  g[0] = phi - p->bh;
  g[1] = phi + p->bh;
  double s = ms[0];
  if (s != 0) {
    double tc = p->k * (phi - s * p->bh), td = p->c * w;
    g[2] = tc + td;
    g[3] = tc - td;
  } else {
    g[2] = g[3] = 1.0;
  }
  return 0;
}

/* The side of x (a root function value) with its rate v breaking a tie:
 * +1 / -1, or 0 when x is zero and not moving. */
static int side_of(double x, double v, double scale) {
  double eps = 1e-12 * scale;
  if (x > eps) return 1;
  if (x < -eps) return -1;
  return v > 0 ? 1 : v < 0 ? -1 : 0;
}

static int update(const dtElem *e, const dtKin *k, double *ms) {
  const Clearance *p = e->p;
  double phi = k->th[0] - k->th[1] - p->phi0, w = k->w[0] - k->w[1];
  double scale = p->bh + fabs(phi) + 1e-300;
  double s = 0.0;
  if (side_of(phi - p->bh, w, scale) > 0)
    s = 1.0;
  else if (side_of(phi + p->bh, w, scale) < 0)
    s = -1.0;
  int changed = s != ms[0];
  ms[0] = s;
  return changed;
}

static double static_ratio(const dtElem *e) {
  (void)e;
  return 1.0;
}

const dtElemType dt_clearance_type = {
    .name = "clearance",
    .params = params,
    .nparams = 4,
    .refresh = refresh,
    .psize = sizeof(Clearance),
    .example = "{type: clearance, from: a, to: b, b: 2.0e-3, k: 1.0e5, c: 1.0, phi0: 1.0e-4}",
    .contact = DT_CONTACT_FLANK,
    .ground_from = 0,
    .ground_to = 1,
    .parse = parse,
    .free = free,
    .kin_ratio = NULL,
    .eval = eval,
    .roots = roots,
    .update = update,
    .static_ratio = static_ratio,
};
