/* dtsim element `limited_slip`: the clutch of a limited-slip differential,
 * between its two outputs (`from`, `to`), on the stick-slip machinery of the
 * friction elements (solver/stickslip.c):
 *
 *   locking torque  L = preload + (bias_ratio - 1) / (bias_ratio + 1) |s| + locking(t)
 *   clutch capacity C = L / 2 (the clutch takes C from one output and gives
 *                   it to the other: their torques differ by 2 C <= L)
 *   s = the torque the differential delivers to the outputs (element
 *       `differential` generates this element: ratio x the torque on the
 *       case, as its constraint passes it on; on its own: tau_from + tau_to,
 *       the torques the other elements and the loads apply on the two
 *       outputs; the solver passes it, friction_sensed)
 *   slipping  T = C sign(w_rel), w_rel = w_from - w_to (-T on from, +T on to)
 *   stuck     w_rel = 0 while |T| <= C (mode 0)
 *
 * With an open differential's equal output torques T_d +- C: the outputs'
 * torques differ by at most L, so under a torque T_in without preload
 * T_high / T_low <= bias_ratio (a torque-sensing Torsen), and with a preload
 * only the difference is at most `preload` (a clutch pack's spring: the
 * locking torque measured with no torque in); `locking: SIGNAL` adds a
 * commanded locking torque [N·m] (an electronically controlled clutch, or a
 * large value: a locking differential).  Keys: `preload` (N·m, 0),
 * `bias_ratio` (>= 1, 1), `locking` (SIGNAL N·m, none).  The analyses
 * (operating point, modes) see the preload and locking only (s = 0). */
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dt_element.h"

typedef struct {
  double preload; /* [N·m] */
  double bias;    /* torque bias ratio [-], >= 1 */
  int has_lock;
  dtSignal lock; /* commanded capacity [N·m] */
} Lsd;

static const dtParamDesc params[] = {
    {.key = "preload", .unit = "N.m", .rule = DT_PR_NONNEG, .off = offsetof(Lsd, preload)},
    {.key = "bias_ratio",
     .unit = "1",
     .rule = DT_PR_RANGE,
     .lo = 1,
     .hi = HUGE_VAL,
     .rule_text = "must be >= 1 (T_high / T_low)",
     .off = offsetof(Lsd, bias)},
    {.key = "locking", .unit = "N.m", .kind = DT_PD_SIGNAL},
};

static void lsd_free(void *pv) {
  Lsd *p = pv;
  if (!p) return;
  dt_signal_free(&p->lock);
  free(p);
}

static int copy(const dtElem *src, void **dst) {
  const Lsd *s = src->p;
  Lsd *d = malloc(sizeof *d);
  if (!d) return -1;
  *d = *s;
  memset(&d->lock, 0, sizeof d->lock);
  if (dt_signal_copy(&d->lock, &s->lock)) {
    free(d);
    return -1;
  }
  *dst = d;
  return 0;
}

static dtSignal *param_signal(dtElem *e, const dtParamDesc *d) {
  (void)d;
  return &((Lsd *)e->p)->lock;
}

static int parse(dtElem *e, const dtNode *n, const dtParseCtx *c, dtError *err) {
  static const char *const keys[] = {"type", "from", "to", "preload", "bias_ratio", "locking", NULL};
  int rc = dt_node_check_keys(n, keys, c->what, c->name, err);
  if (rc) return rc;
  Lsd *p = calloc(1, sizeof *p);
  if (!p) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, c->name, "out of memory");
  e->p = p;
  e->stickslip = 1;
  if ((rc = dt_elem_param_d(n, &params[0], 0, 0, &p->preload, c, err))) return rc;
  if ((rc = dt_elem_param_d(n, &params[1], 0, 1, &p->bias, c, err))) return rc;
  const dtNode *ln = dt_node_get(n, "locking");
  if (ln) {
    char w[300];
    snprintf(w, sizeof w, "%s: 'locking'", c->what);
    if ((rc = dt_signal_parse(&p->lock, ln, c->units, "N.m", c->files, w, c->name, err))) return rc;
    p->has_lock = 1;
  }
  return 0;
}

static int friction_sensed(const dtElem *e, double t, double w_rel, double s, double *t_slip,
                           double *dt_slip_dw, double *dt_slip_ds, double *t_fwd, double *t_bwd) {
  (void)w_rel;
  const Lsd *p = e->p;
  double kb = (p->bias - 1.0) / (p->bias + 1.0), L = p->has_lock ? dt_signal_eval(&p->lock, t) : 0.0;
  double C = 0.5 * (p->preload + kb * fabs(s) + (L > 0 ? L : 0.0));
  *t_slip = C;
  *dt_slip_dw = 0.0;
  *dt_slip_ds = s > 0 ? 0.5 * kb : s < 0 ? -0.5 * kb : 0.0;
  *t_fwd = *t_bwd = C;
  return 0;
}

static int friction(const dtElem *e, double t, double w_rel, double *t_slip, double *dt_slip_dw,
                    double *t_fwd, double *t_bwd) {
  double ds;
  return friction_sensed(e, t, w_rel, 0.0, t_slip, dt_slip_dw, &ds, t_fwd, t_bwd);
}

/* Only a commanded capacity switches it on and off (its zero crossings are
 * roots); with a preload or a bias it is always engaged. */
static double engagement(const dtElem *e, double t) {
  const Lsd *p = e->p;
  if (p->preload > 0 || p->bias > 1 || !p->has_lock) return 1.0;
  return dt_signal_eval(&p->lock, t);
}

static double next_break(const dtElem *e, double t) {
  const Lsd *p = e->p;
  return p->has_lock ? dt_signal_next_break(&p->lock, t) : HUGE_VAL;
}

static const char *const recal_keys[] = {"preload", NULL};

const dtElemType dt_limited_slip_type = {
    .name = "limited_slip",
    .params = params,
    .nparams = 3,
    .param_signal = param_signal,
    .psize = sizeof(Lsd),
    .copy = copy,
    .recal_keys = recal_keys,
    .example =
        "{type: limited_slip, from: a, to: b, preload: 0.4, bias_ratio: 2.5, locking: {step: {t0: 0.03, "
        "height: 0.3}}}",
    .ground_from = 1,
    .ground_to = 1,
    .parse = parse,
    .free = lsd_free,
    .friction = friction,
    .friction_sensed = friction_sensed,
    .engagement = engagement,
    .next_break = next_break,
};
