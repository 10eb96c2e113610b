/* dtsim element `lossy_gear`: a gear pair with mesh efficiency and bearing
 * friction whose motion can stop (MSL Rotational.Components.LossyGear with
 * its support on ground).
 *
 *   theta_from = ratio * theta_to                     (rigid, like ideal_gear)
 *   torque on to:   T,  torque on from: -(T / ratio + tau_loss)
 *
 * tau_a = T / ratio + tau_loss is the torque the `from` side puts into the
 * gear (MSL flange_a.tau), w_a = w_from its speed.  The loss depends on the
 * direction of power flow:
 *   rolling forward (w_a > 0):  tau_eta = tau_a - tau_bf_a
 *       tau_eta >= 0 (from drives):  tau_loss = (1 - eta_mf1) tau_a + tau_bf1
 *       tau_eta <  0 (to drives):    tau_loss = (1 - 1/eta_mf2) tau_a + tau_bf2
 *   rolling backward (w_a < 0):  tau_eta = tau_a + tau_bf_a
 *       tau_eta >= 0 (to drives):    tau_loss = (1 - 1/eta_mf2) tau_a - tau_bf2
 *       tau_eta <  0 (from drives):  tau_loss = (1 - eta_mf1) tau_a - tau_bf1
 *   stuck (w_a = 0): tau_loss is whatever holds both flanges at rest, while
 *       lo(tau_a) <= tau_loss <= hi(tau_a), with the table values at w = 0:
 *       hi = the forward loss above for the sign of tau_a - tau_bf_a,
 *       lo = the backward loss above for the sign of tau_a + tau_bf_a.
 * with tau_bf_a = (tau_bf1 - tau_bf2) / (eta_mf1 - 1/eta_mf2) (tau_bf1 / 2 when
 * both efficiencies are 1), which makes tau_loss continuous where the driving
 * side changes.  Since tau_a depends on the loss itself (and on the rest of
 * the network), the solver finds tau_loss from a small linear system
 * (solver/lossy.c); stuck/rolling and the driving side are discrete modes
 * switched by root functions, without regularisation (stuck is exactly stuck).
 *
 * Keys: `ratio` (non-zero, or `teeth: [z_from, z_to]`), `loss_table:
 * [[w, eta_mf1, eta_mf2, tau_bf1, tau_bf2], ...]` (w = |w_from| in rad/s,
 * >= 0 strictly increasing; 0 < eta <= 1; tau_bf >= 0 N.m), interpolated
 * linearly in |w_from| and extrapolated linearly from the first / last
 * segment (efficiencies kept in (0, 1], bearing friction >= 0). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dt_element.h"

typedef struct {
  double ratio;
  int n;
  double *w; /* n speeds */
  double *v; /* n x 4: eta_mf1, eta_mf2, tau_bf1, tau_bf2 */
} LossyGear;

static void lg_free(void *pv) {
  LossyGear *p = pv;
  if (!p) return;
  free(p->w);
  free(p->v);
  free(p);
}

static int parse_table(LossyGear *p, const dtNode *tn, const dtParseCtx *c, dtError *err) {
  if (tn->kind != DT_NODE_SEQ || tn->n == 0)
    return dt_node_error(tn, err, c->name,
                         "%s: 'loss_table' must be a non-empty list of rows [w, eta_mf1, eta_mf2, "
                         "tau_bf1, tau_bf2] (w = |w_from| in rad/s, increasing)",
                         c->what);
  p->n = (int)tn->n;
  p->w = malloc(tn->n * sizeof *p->w);
  p->v = malloc(4 * tn->n * sizeof *p->v);
  if (!p->w || !p->v) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, c->name, "out of memory");
  static const char *const col[] = {"speed", "eta_mf1", "eta_mf2", "tau_bf1", "tau_bf2"};
  static const char *const unit[] = {"rad/s", "1", "1", "N.m", "N.m"};
  for (size_t i = 0; i < tn->n; i++) {
    const dtNode *row = tn->items[i];
    if (row->kind != DT_NODE_SEQ || row->n != 5)
      return dt_node_error(row, err, c->name,
                           "%s: 'loss_table' row %zu must be [w, eta_mf1, eta_mf2, tau_bf1, tau_bf2]",
                           c->what, i + 1);
    double x[5];
    for (int j = 0; j < 5; j++) {
      char w[320];
      snprintf(w, sizeof w, "%s: 'loss_table' row %zu %s", c->what, i + 1, col[j]);
      int rc = dt_units_value(c->units, row->items[j], unit[j], &x[j], w, c->name, err);
      if (rc) return rc;
    }
    if (x[0] < 0)
      return dt_node_error(row->items[0], err, c->name,
                           "%s: 'loss_table' speeds are |w_from| and must be >= 0, got %g", c->what, x[0]);
    if (i > 0 && !(x[0] > p->w[i - 1]))
      return dt_node_error(row->items[0], err, c->name,
                           "%s: 'loss_table' speeds must increase strictly (%g after %g)", c->what, x[0],
                           p->w[i - 1]);
    for (int j = 1; j <= 2; j++)
      if (!(x[j] > 0 && x[j] <= 1))
        return dt_node_error(row->items[j], err, c->name,
                             "%s: 'loss_table' row %zu: %s must be in (0, 1], got %g", c->what, i + 1, col[j],
                             x[j]);
    for (int j = 3; j <= 4; j++)
      if (x[j] < 0)
        return dt_node_error(row->items[j], err, c->name,
                             "%s: 'loss_table' row %zu: %s must be >= 0 N.m, got %g", c->what, i + 1, col[j],
                             x[j]);
    p->w[i] = x[0];
    for (int j = 0; j < 4; j++) p->v[4 * i + j] = x[j + 1];
  }
  return 0;
}

static int copy(const dtElem *src, void **dst) {
  const LossyGear *s = src->p;
  LossyGear *p = malloc(sizeof *p);
  if (!p) return DT_ERR_MEMORY;
  *p = *s;
  p->w = malloc((size_t)s->n * sizeof *p->w);
  p->v = malloc((size_t)s->n * 4 * sizeof *p->v);
  if (!p->w || !p->v) {
    lg_free(p);
    return DT_ERR_MEMORY;
  }
  memcpy(p->w, s->w, (size_t)s->n * sizeof *p->w);
  memcpy(p->v, s->v, (size_t)s->n * 4 * sizeof *p->v);
  *dst = p;
  return 0;
}

static int parse(dtElem *e, const dtNode *n, const dtParseCtx *c, dtError *err) {
  static const char *const keys[] = {"type", "from", "to", "ratio", "teeth", "loss_table", NULL};
  int rc = dt_node_check_keys(n, keys, c->what, c->name, err);
  if (rc) return rc;
  LossyGear *p = calloc(1, sizeof *p);
  if (!p) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, c->name, "out of memory");
  e->p = p;
  const dtNode *ln = dt_node_get(n, "loss_table");
  if ((rc = dt_elem_parse_ratio(n, &p->ratio, c, err))) return rc;
  if (!ln)
    return dt_node_error(n, err, c->name,
                         "%s: missing required key 'loss_table' ([[w, eta_mf1, eta_mf2, tau_bf1, "
                         "tau_bf2], ...]; a gear without losses is an ideal_gear)",
                         c->what);
  if ((rc = parse_table(p, ln, c, err))) return rc;
  e->rigid = 1;
  e->ratio = p->ratio;
  e->stickslip = 1;
  e->lossy = 1;
  return 0;
}

static void loss(const dtElem *e, double w, double v[4], double dv[4]) {
  const LossyGear *p = e->p;
  if (p->n == 1) {
    for (int j = 0; j < 4; j++) {
      v[j] = p->v[j];
      dv[j] = 0.0;
    }
    return;
  }
  int i = 0, hi = p->n - 1; /* segment i: the last with w[i] <= w (0 below, n-2 above) */
  while (hi - i > 1) {
    int mid = (i + hi) / 2;
    if (p->w[mid] <= w)
      i = mid;
    else
      hi = mid;
  }
  double h = p->w[i + 1] - p->w[i];
  for (int j = 0; j < 4; j++) {
    double sl = (p->v[4 * (i + 1) + j] - p->v[4 * i + j]) / h;
    v[j] = p->v[4 * i + j] + sl * (w - p->w[i]);
    dv[j] = sl;
    if (j < 2 && v[j] > 1.0) {
      v[j] = 1.0;
      dv[j] = 0.0;
    }
    if (j < 2 && v[j] < 1e-6) {
      v[j] = 1e-6;
      dv[j] = 0.0;
    }
    if (j >= 2 && v[j] < 0.0) {
      v[j] = 0.0;
      dv[j] = 0.0;
    }
  }
}

const dtElemType dt_lossy_gear_type = {
    .name = "lossy_gear",
    .psize = sizeof(LossyGear),
    .copy = copy,
    .example = "{type: lossy_gear, from: a, to: b, ratio: 2.0, loss_table: [[0, 0.95, 0.9, 0.1, 0.1]]}",
    .ground_from = 0,
    .ground_to = 0,
    .parse = parse,
    .free = lg_free,
    .kin_ratio = dt_elem_kin_ratio_rigid,
    .eval = dt_elem_eval_constraint,
    .loss = loss,
};
