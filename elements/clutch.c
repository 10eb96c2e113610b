/* dtsim elements `clutch` and `brake`: plate clutches with a time-varying
 * normal force (the law of MSL Rotational.Components.Clutch / Brake).
 *
 *   fn(t)   = fn_max * engage(t)                      normal force [N]
 *   w_rel   = w_from - w_to  (brake: w_from, `to: ground`)
 *   free        when fn <= 0                          (mode 2, no torque)
 *   slipping    T = cgeo*fn*mu(|w_rel|) * sign(w_rel)  (mode +1 / -1)
 *   stuck       w_rel = 0, T = whatever holds the bodies together, while
 *               |T| <= peak*cgeo*fn*mu(0)            (mode 0, break-away)
 *   T acts +T on `to`, -T on `from`.
 *
 * mu(w) is either a constant `mu` (default 0.5) or `mu_table: [[w, mu], ...]`
 * (w >= 0 strictly increasing), interpolated linearly and, like MSL's
 * tempInterpol1, extrapolated linearly from the first / last segment outside
 * the table (clamped at mu >= 0).  `peak` (>= 1, default 1) scales the
 * break-away torque; `cgeo` (>= 0, default 1) is the geometry constant
 * (number of friction surfaces x mean radius); `engage` is a SIGNAL
 * (dimensionless, default 1).
 *
 * The stick/slip machine lives in the solver (solver/stickslip.c): this file
 * says how large the friction torque is (friction), when the element is
 * engaged at all (engagement = fn, whose zero crossings are roots) and when
 * engage(t) jumps (next_break: integrator stop times).
 *
 * The law (normal force, mu table, peak, cgeo, engage) is shared with
 * one_way_clutch.c through the dt_clutch_law_* functions at the end. */
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "clutch_law.h"

typedef struct dtClutchLaw {
  double fn_max;   /* largest normal force [N] */
  double cgeo;     /* geometry constant [m] */
  double peak;     /* break-away / sliding torque at w = 0 [-], >= 1 */
  int nmu;         /* rows of the mu table (1: constant mu) */
  double *w, *mu;  /* table: |w_rel| [rad/s] -> mu [-] */
  dtSignal engage; /* normalised engagement [-] */
} dtClutchLaw;

void dt_clutch_law_free(void *pv) {
  dtClutchLaw *L = pv;
  if (!L) return;
  free(L->w);
  free(L->mu);
  dt_signal_free(&L->engage);
  free(L);
}

/* mu_table: [[w, mu], ...] with w >= 0 strictly increasing and mu >= 0. */
static int parse_mu_table(dtClutchLaw *L, const dtNode *tn, const dtParseCtx *c, dtError *err) {
  if (tn->kind != DT_NODE_SEQ || tn->n == 0)
    return dt_node_error(tn, err, c->name,
                         "%s: 'mu_table' must be a non-empty list of [w, mu] pairs "
                         "(w in rad/s, increasing)",
                         c->what);
  L->nmu = (int)tn->n;
  L->w = malloc(tn->n * sizeof *L->w);
  L->mu = malloc(tn->n * sizeof *L->mu);
  if (!L->w || !L->mu) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, c->name, "out of memory");
  for (size_t i = 0; i < tn->n; i++) {
    const dtNode *row = tn->items[i];
    if (row->kind != DT_NODE_SEQ || row->n != 2)
      return dt_node_error(row, err, c->name, "%s: 'mu_table' row %zu must be a pair [w, mu]", c->what,
                           i + 1);
    char w1[320], w2[320];
    snprintf(w1, sizeof w1, "%s: 'mu_table' row %zu speed", c->what, i + 1);
    snprintf(w2, sizeof w2, "%s: 'mu_table' row %zu mu", c->what, i + 1);
    int rc = dt_units_value(c->units, row->items[0], "rad/s", &L->w[i], w1, c->name, err);
    if (!rc) rc = dt_node_number(row->items[1], &L->mu[i], w2, c->name, err);
    if (rc) return rc;
    if (L->w[i] < 0)
      return dt_node_error(row->items[0], err, c->name,
                           "%s: 'mu_table' speeds are |w_rel| and must be >= 0, got %g", c->what, L->w[i]);
    if (i > 0 && !(L->w[i] > L->w[i - 1]))
      return dt_node_error(row->items[0], err, c->name,
                           "%s: 'mu_table' speeds must increase strictly (%g after %g)", c->what, L->w[i],
                           L->w[i - 1]);
    if (L->mu[i] < 0)
      return dt_node_error(row->items[1], err, c->name, "%s: 'mu_table' mu must be >= 0, got %g", c->what,
                           L->mu[i]);
  }
  return 0;
}

const dtParamDesc dt_clutch_law_params[] = {
    {.key = "fn_max", .unit = "N", .rule = DT_PR_NONNEG, .off = offsetof(dtClutchLaw, fn_max)},
    {.key = "cgeo", .unit = "m", .rule = DT_PR_NONNEG, .off = offsetof(dtClutchLaw, cgeo)},
    {.key = "peak",
     .unit = "1",
     .rule = DT_PR_RANGE,
     .lo = 1,
     .hi = HUGE_VAL,
     .rule_text = "(break-away over sliding torque) must be >= 1",
     .off = offsetof(dtClutchLaw, peak)},
    {.key = "mu", .unit = "1", .rule = DT_PR_NONNEG},
    {.key = "engage", .unit = "1", .kind = DT_PD_SIGNAL},
};
const int dt_clutch_law_nparams = 5;

double *dt_clutch_law_param_ptr(dtElem *e, const dtParamDesc *d, int i, char *why, size_t n) {
  (void)i;
  dtClutchLaw *L = e->p;
  if (d == &dt_clutch_law_params[3]) {
    if (L->nmu == 1) return &L->mu[0];
    snprintf(why, n, "its friction coefficient is a 'mu_table'");
    return NULL;
  }
  /* a double member at its offsetof() in the parameter struct */
  // cppcheck-suppress invalidPointerCast
  return (double *)((char *)L + d->off);
}

dtSignal *dt_clutch_law_param_signal(dtElem *e, const dtParamDesc *d) {
  (void)d;
  return &((dtClutchLaw *)e->p)->engage;
}

int dt_clutch_law_copy(const dtElem *src, void **dst) {
  const dtClutchLaw *s = src->p;
  dtClutchLaw *L = calloc(1, sizeof *L);
  if (!L) return DT_ERR_MEMORY;
  *L = *s;
  L->w = malloc((size_t)s->nmu * sizeof *L->w);
  L->mu = malloc((size_t)s->nmu * sizeof *L->mu);
  int bad = !L->w || !L->mu;
  memset(&L->engage, 0, sizeof L->engage);
  if (!bad) {
    memcpy(L->w, s->w, (size_t)s->nmu * sizeof *L->w);
    memcpy(L->mu, s->mu, (size_t)s->nmu * sizeof *L->mu);
    bad = dt_signal_copy(&L->engage, &s->engage) != 0;
  }
  if (bad) {
    dt_clutch_law_free(L);
    return DT_ERR_MEMORY;
  }
  *dst = L;
  return 0;
}

int dt_clutch_law_parse(dtClutchLaw **out, const dtNode *n, const dtParseCtx *c, int fn_required,
                        dtError *err) {
  static const char *const keys[] = {"type",     "from", "to",   "fn_max", "mu",
                                     "mu_table", "peak", "cgeo", "engage", NULL};
  *out = NULL;
  int rc = dt_node_check_keys(n, keys, c->what, c->name, err);
  if (rc) return rc;
  dtClutchLaw *L = calloc(1, sizeof *L);
  if (!L) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, c->name, "out of memory");
  *out = L;
  if ((rc = dt_elem_param_d(n, &dt_clutch_law_params[0], fn_required, 0, &L->fn_max, c, err))) return rc;
  if ((rc = dt_elem_param_d(n, &dt_clutch_law_params[1], 0, 1, &L->cgeo, c, err))) return rc;
  if ((rc = dt_elem_param_d(n, &dt_clutch_law_params[2], 0, 1, &L->peak, c, err))) return rc;
  const dtNode *mn = dt_node_get(n, "mu"), *tn = dt_node_get(n, "mu_table");
  if (mn && tn)
    return dt_node_error(tn, err, c->name, "%s: give either 'mu' or 'mu_table', not both", c->what);
  if (tn) {
    if ((rc = parse_mu_table(L, tn, c, err))) return rc;
  } else {
    L->nmu = 1;
    L->w = malloc(sizeof *L->w);
    L->mu = malloc(sizeof *L->mu);
    if (!L->w || !L->mu) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, c->name, "out of memory");
    L->w[0] = 0;
    if ((rc = dt_elem_param_d(n, &dt_clutch_law_params[3], 0, 0.5, &L->mu[0], c, err))) return rc;
  }
  const dtNode *en = dt_node_get(n, "engage");
  if (en) {
    char w[320];
    snprintf(w, sizeof w, "%s: 'engage'", c->what);
    if ((rc = dt_signal_parse(&L->engage, en, c->units, "1", c->files, w, c->name, err))) return rc;
  } else if (dt_signal_const(&L->engage, 1.0)) {
    return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, c->name, "out of memory");
  }
  return 0;
}

double dt_clutch_law_fn(const dtClutchLaw *L, double t) {
  double u = dt_signal_eval(&L->engage, t);
  return u > 0 ? L->fn_max * u : 0.0;
}

/* mu(|w|) as MSL's tempInterpol1: linear inside, linear extrapolation outside. */
double dt_clutch_law_mu(const dtClutchLaw *L, double w, double *dmu) {
  *dmu = 0;
  if (L->nmu == 1) return L->mu[0];
  int i = 0, hi = L->nmu - 1; /* segment i: the last with w[i] <= w (0 below, n-2 above) */
  while (hi - i > 1) {
    int mid = (i + hi) / 2;
    if (L->w[mid] <= w)
      i = mid;
    else
      hi = mid;
  }
  double s = (L->mu[i + 1] - L->mu[i]) / (L->w[i + 1] - L->w[i]);
  double mu = L->mu[i] + s * (w - L->w[i]);
  if (mu <= 0) return 0.0;
  *dmu = s;
  return mu;
}

double dt_clutch_law_cgeo(const dtClutchLaw *L) { return L->cgeo; }
double dt_clutch_law_peak(const dtClutchLaw *L) { return L->peak; }
double dt_clutch_law_fn_max(const dtClutchLaw *L) { return L->fn_max; }

double dt_clutch_law_next_break(const dtClutchLaw *L, double t) {
  return dt_signal_next_break(&L->engage, t);
}

/* ---- the clutch / brake element callbacks ---- */

static int parse_clutch(dtElem *e, const dtNode *n, const dtParseCtx *c, dtError *err) {
  dtClutchLaw *L;
  int rc = dt_clutch_law_parse(&L, n, c, 1, err);
  e->p = L;
  if (rc) return rc;
  e->stickslip = 1;
  return 0;
}

static int parse_brake(dtElem *e, const dtNode *n, const dtParseCtx *c, dtError *err) {
  int rc = parse_clutch(e, n, c, err);
  if (rc) return rc;
  if (e->node[1] != DT_GROUND) {
    const dtNode *to = dt_node_get(n, "to");
    return dt_node_error(to ? to : n, err, c->name,
                         "%s: a brake acts from one inertia to ground, so 'to' must be 'ground' "
                         "(use type clutch between two inertias)",
                         c->what);
  }
  return 0;
}

static int friction(const dtElem *e, double t, double w_rel, double *t_slip, double *dt_slip_dw,
                    double *t_fwd, double *t_bwd) {
  const dtClutchLaw *L = e->p;
  double fn = dt_clutch_law_fn(L, t), dmu, dmu0;
  *t_slip = *dt_slip_dw = *t_fwd = *t_bwd = 0.0;
  if (!(fn > 0)) return 0; /* free */
  double mu = dt_clutch_law_mu(L, fabs(w_rel), &dmu), mu0 = dt_clutch_law_mu(L, 0.0, &dmu0);
  *t_slip = L->cgeo * fn * mu;
  *dt_slip_dw = L->cgeo * fn * dmu;
  /* engaged even if it can hold nothing (mu(0) = 0 or cgeo = 0): the solver
   * reads three zeros as "free", which would also drop the sliding torque */
  double hold = L->peak * L->cgeo * fn * mu0;
  *t_fwd = *t_bwd = hold > 0 ? hold : DBL_MIN;
  return 0;
}

/* fn_max * engage(t); an exact 0 (a disengaged phase of a step or pulse) is
 * returned as a tiny negative number so that the engagement root function is
 * never identically zero (CVODE warns about those and masks them). */
static double engagement(const dtElem *e, double t) {
  const dtClutchLaw *L = e->p;
  double g = L->fn_max * dt_signal_eval(&L->engage, t);
  return g != 0 ? g : -1e-30;
}

static double next_break(const dtElem *e, double t) { return dt_clutch_law_next_break(e->p, t); }

const dtElemType dt_clutch_type = {
    .name = "clutch",
    .params = dt_clutch_law_params,
    .nparams = 5,
    .param_ptr = dt_clutch_law_param_ptr,
    .param_signal = dt_clutch_law_param_signal,
    .psize = 0,
    .copy = dt_clutch_law_copy,
    .example =
        "{type: clutch, from: a, to: b, fn_max: 1000, mu: 0.3, cgeo: 0.1, peak: 1.1, engage: {step: {t0: 0.01, height: 1}}}",
    .ground_from = 0,
    .ground_to = 1,
    .parse = parse_clutch,
    .free = dt_clutch_law_free,
    .kin_ratio = NULL,
    .friction = friction,
    .engagement = engagement,
    .next_break = next_break,
};

const dtElemType dt_brake_type = {
    .name = "brake",
    .params = dt_clutch_law_params,
    .nparams = 5,
    .param_ptr = dt_clutch_law_param_ptr,
    .param_signal = dt_clutch_law_param_signal,
    .psize = 0,
    .copy = dt_clutch_law_copy,
    .example = "{type: brake, from: a, to: ground, fn_max: 500, mu_table: [[0, 0.4], [10, 0.3]]}",
    .ground_from = 0,
    .ground_to = 1,
    .parse = parse_brake,
    .free = dt_clutch_law_free,
    .kin_ratio = NULL,
    .friction = friction,
    .engagement = engagement,
    .next_break = next_break,
};
