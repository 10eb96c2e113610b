/* dtsim: the start of a simulation and its guards.
 *
 * Initial state: speeds from initial.speed at the reference inertia,
 * propagated through every element that ties speeds (gear ratios, supported
 * gears), per-inertia overrides; the discrete states (contact brackets,
 * stick/slip modes) consistent with it.
 *
 * Guards: a model file is untrusted input.  Magnitudes whose products
 * overflow make CVODE retry forever on nan (no message, no end), so they are
 * refused before integrating where the solver sees them generically (the
 * initial state) and caught at the first Jacobian that overflows otherwise
 * (an element's parameters); a failure names the element changing fastest
 * and never prints nan. */
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dt_init.h"

/* ---- initial state ---- */

/* Speed ties of three nodes (tie[0] w_from + tie[1] w_to + tie[2] w_support
 * = 0: a planetary, a differential, a framed mesh; ground at rest): the
 * first with one speed unknown gives it.  1 if one was found. */
static int tie_speeds(const dtModel *m, double *w, int *seen, int *q, int *qt) {
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    if (!el->has_tie) continue;
    const int nd[3] = {el->node[0], el->node[1], el->support};
    int unk = -1, nunk = 0;
    double known = 0;
    for (int k = 0; k < 3; k++) {
      if (nd[k] >= 0 && !seen[nd[k]]) {
        if (el->tie[k] != 0.0) {
          unk = k;
          nunk++;
        }
        continue;
      }
      if (nd[k] >= 0) known += el->tie[k] * w[nd[k]];
    }
    if (nunk != 1) continue;
    int v = nd[unk];
    w[v] = -known / el->tie[unk];
    seen[v] = 1;
    q[(*qt)++] = v;
    return 1;
  }
  return 0;
}

/* A three-node tie of which one speed is known (not ground) and two are
 * not: the element turns as one block (dtElem.block).  1 if one was found. */
static int tie_block(const dtModel *m, double *w, int *seen, int *q, int *qt) {
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    if (!el->has_tie) continue;
    const int nd[3] = {el->node[0], el->node[1], el->support};
    int known = -1, nunk = 0;
    for (int k = 0; k < 3; k++) {
      if (nd[k] >= 0 && seen[nd[k]]) known = k;
      if (nd[k] >= 0 && !seen[nd[k]]) nunk++;
    }
    if (known < 0 || nunk != 2 || el->block[known] == 0.0) continue;
    double s = w[nd[known]] / el->block[known];
    for (int k = 0; k < 3; k++) {
      if (nd[k] < 0 || seen[nd[k]]) continue;
      w[nd[k]] = s * el->block[k];
      seen[nd[k]] = 1;
      q[(*qt)++] = nd[k];
    }
    return 1;
  }
  return 0;
}

/* Speeds: initial.speed at the reference inertia, propagated through every
 * element that ties speeds (kin_ratio: gear ratios r_from/r_to), then the
 * per-inertia overrides. Angles 0 (all elements untwisted) unless overridden. */
static int initial_speeds(const dtModel *m, double *w, double *th, dtError *err) {
  int N = m->ninertia;
  for (int i = 0; i < N; i++) {
    w[i] = 0;
    th[i] = 0;
  }
  int *seen = calloc((size_t)N, sizeof *seen), *q = malloc((size_t)N * sizeof *q);
  if (!seen || !q) {
    free(seen);
    free(q);
    return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  }
  int qh = 0, qt = 0;
  w[m->init_at] = m->init_speed;
  seen[m->init_at] = 1;
  q[qt++] = m->init_at;
  for (;;) {
    while (qh < qt) {
      int u = q[qh++];
      for (int k = m->inc_ptr[u]; k < m->inc_ptr[u + 1]; k++) {
        const dtElem *el = &m->elem[m->inc_elem[k]];
        if (el->node[0] < 0 || el->node[1] < 0 || el->support >= 0 || el->tri) continue;
        double r = el->rigid ? 1.0 / el->ratio : (el->type->kin_ratio ? el->type->kin_ratio(el) : 0.0);
        if (r == 0.0) continue;
        int v = el->node[0] == u ? el->node[1] : el->node[0];
        if (v < 0 || seen[v]) continue;
        w[v] = el->node[0] == u ? w[u] * r : w[u] / r;
        seen[v] = 1;
        q[qt++] = v;
      }
    }
    /* supported gears: w_f - w_s = ratio (w_t - w_s) gives the third speed
     * from two; with only one of from / to known the housing is at rest */
    int progress = 0;
    for (int pass = 0; pass < 2 && !progress; pass++)
      for (int e = 0; e < m->nelem && !progress; e++) {
        /* a three-node tie (a planetary's Willis equation) with two speeds
         * known gives the third before a housing is taken at rest */
        if (pass == 1 && e == 0 && (progress = tie_speeds(m, w, seen, q, &qt))) break;
        const dtElem *el = &m->elem[e];
        if (el->support < 0 || !el->rigid || el->tri) continue;
        int f = el->node[0], t = el->node[1], sp = el->support;
        double r = el->ratio;
        int nk = seen[f] + seen[t] + seen[sp];
        if (nk == 3 || nk == 0) continue;
        if (nk == 1 && pass == 0) continue;
        if (nk == 1) {
          if (seen[sp]) continue;
          w[sp] = 0.0;
          seen[sp] = 1;
          q[qt++] = sp;
          progress = 1;
          continue;
        }
        int v = !seen[f] ? f : !seen[t] ? t : sp;
        if (v == f)
          w[f] = w[sp] + r * (w[t] - w[sp]);
        else if (v == t)
          w[t] = w[sp] + (w[f] - w[sp]) / r;
        else
          w[sp] = (w[f] - r * w[t]) / (1.0 - r);
        seen[v] = 1;
        q[qt++] = v;
        progress = 1;
      }
    if (!progress) progress = tie_block(m, w, seen, q, &qt);
    if (!progress) break;
  }
  for (int i = 0; i < N; i++) {
    if (m->inertia[i].has_speed0) w[i] = m->inertia[i].speed0;
    if (m->inertia[i].has_angle0) th[i] = m->inertia[i].angle0;
  }
  free(seen);
  free(q);
  return 0;
}

void dt_update_brackets(const dtModel *m, dtData *d, double t, const double *y) {
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    if (el->rigid || !el->type->update || el->nms == 0) continue;
    dtKin k;
    dt_elem_kin(m, el, t, y, &k);
    el->type->update(el, &k, d->ms + m->ms_off[e]);
  }
}

int dt_initial_state(const dtModel *m, dtData *d, double *y0, dtError *err) {
  int N = m->ninertia;
  double *w = malloc((size_t)N * sizeof *w), *th = malloc((size_t)N * sizeof *th);
  if (!w || !th) {
    free(w);
    free(th);
    return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  }
  int rc = initial_speeds(m, w, th, err);
  if (!rc) {
    /* a body takes the state of an overridden member if any, else its lead */
    for (int b = 0; b < m->nbody; b++) {
      int i = m->body[b].lead;
      y0[2 * (size_t)b] = th[i] / m->inertia[i].s;
      y0[2 * (size_t)b + 1] = w[i] / m->inertia[i].s;
    }
    for (int i = 0; i < N; i++) {
      const dtInertia *in = &m->inertia[i];
      if (in->has_speed0) y0[2 * (size_t)in->body + 1] = w[i] / in->s;
      if (in->has_angle0) y0[2 * (size_t)in->body] = th[i] / in->s;
    }
    memset(d->ms, 0, (size_t)m->nms * sizeof *d->ms);
    dt_update_brackets(m, d, 0.0, y0);
    for (int s = 0; s < m->nss; s++) {
      d->ssmode[s] = DT_SS_FREE;
      d->wsign[s] = 0;
      d->lgq[s] = 0;
    }
    dt_ss_engage(m, d, 0.0, y0);
    dt_ss_resolve(m, d, 0.0, y0);
  }
  free(w);
  free(th);
  return rc;
}

/* ---- guards ---- */

int dt_guard_initial(const dtModel *m, const double *y0, double t_end, dtError *err) {
  for (int i = 0; i < m->ninertia; i++) {
    const dtInertia *in = &m->inertia[i];
    double th = dt_in_state(in, y0, 0), w = dt_in_state(in, y0, 1);
    if (!isfinite(th) || !isfinite(w))
      return dt_error_set(err, DT_ERR_INPUT, m->file, 0, 0, in->name,
                          "initial state: inertia '%s' has a speed or angle that is not finite", in->name);
    /* the angle grows by w t_end; J w^2 is the kinetic energy: both must
     * stay numbers, else every product the integrator forms is inf or nan */
    double reach = fabs(th) + fabs(w) * t_end, energy = in->J * w * w;
    if (!(reach <= DBL_MAX) || !(energy <= DBL_MAX))
      return dt_error_set(err, DT_ERR_INPUT, m->file, 0, 0, in->name,
                          "initial state: inertia '%s' at %.3g rad/s cannot be simulated: %s overflows the "
                          "range of doubles (1.8e308); give a smaller initial speed",
                          in->name, w,
                          !(reach <= DBL_MAX) ? "the angle it reaches by t_end (|speed| x t_end)"
                                              : "its kinetic energy J speed^2");
  }
  return 0;
}

int dt_guard_jac(const dtModel *m, const dtData *d, const double *vals, double *slope) {
  int k = 0;
  while (k < m->nnz && isfinite(vals[k])) k++;
  if (k == m->nnz) return -1;
  /* the value sums every element at that row and column (a diagonal entry:
   * all elements at the body): the culprit is the one with the steepest
   * tangent, which is what overflows when divided by the inertias */
  int best = -2;
  *slope = 0;
  for (int e = 0; e < m->nelem; e++) {
    int owns = 0;
    for (int s = 0; s < 8; s++) owns |= m->eslot[8 * e + s] == k;
    if (!owns || m->elem[e].rigid) continue;
    for (int r = 0; r < 2; r++)
      for (int c = 0; c < 4; c++) {
        double a = isfinite(d->eo[e].dQ[r][c]) ? fabs(d->eo[e].dQ[r][c]) : HUGE_VAL;
        if (best < 0 || a > *slope) {
          *slope = a;
          best = e;
        }
      }
  }
  return best;
}

int dt_guard_fastest(const dtModel *m, dtData *d, double t, const double *y, double *rate) {
  int best = -1;
  *rate = 0;
  if (dt_eval_state(m, d, t, y, 0)) return -1;
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    if (el->rigid) continue;
    double xd[4] = {0, 0, 0, 0};
    for (int j = 0; j < 2; j++) {
      int i = el->node[j];
      if (i < 0) continue;
      const dtInertia *in = &m->inertia[i];
      xd[j] = dt_in_state(in, y, 1);
      xd[2 + j] = dt_in_accel(in, d->alpha);
    }
    double r = 0;
    for (int c = 0; c < 4; c++) r += d->eo[e].dQ[1][c] * xd[c];
    /* an overflowed rate (inf, or nan from inf - inf) is the fastest */
    double a = isfinite(r) ? fabs(r) : HUGE_VAL;
    if (a > *rate || best < 0) {
      *rate = a;
      best = e;
    }
  }
  return best;
}

/* What overflowed at element e (after dt_guard_fastest evaluated the state):
 * the first of its nodes' angles and speeds, its torque, their accelerations. */
static void overflow_cause(const dtModel *m, const dtData *d, int e, const double *y, char *buf, size_t n) {
  static const char *const what[] = {"angle", "speed", "torque", "acceleration"};
  const dtElem *el = &m->elem[e];
  for (int pass = 0; pass < 4; pass++) {
    if (pass == 2) {
      if (isfinite(d->eo[e].torque)) continue;
      snprintf(buf, n, "|dT/dt| is not finite: its torque overflows");
      return;
    }
    for (int j = 0; j < 2; j++) {
      int i = el->node[j];
      if (i < 0) continue;
      const dtInertia *in = &m->inertia[i];
      double v = pass < 2 ? dt_in_state(in, y, pass) : dt_in_accel(in, d->alpha);
      if (!isfinite(v)) {
        snprintf(buf, n, "|dT/dt| is not finite: the %s of inertia '%s' overflows", what[pass], in->name);
        return;
      }
    }
  }
  snprintf(buf, n, "|dT/dt| overflows the range of doubles");
}

int dt_guard_fail(const dtModel *m, dtData *d, double t, const double *y, int jelem, double slope,
                  const char *what, dtError *err) {
  if (jelem >= 0) {
    const dtElem *el = &m->elem[jelem];
    char sl[64] = "not finite";
    if (isfinite(slope)) snprintf(sl, sizeof sl, "%.3g", slope);
    return dt_error_set(
        err, DT_ERR_SOLVER, m->file, 0, 0, el->name,
        "%s: element '%s' (%s): its torque slope (%s) over the inertias it connects overflows "
        "the range of doubles (are its parameters too large?)",
        what, el->name, el->type->name, sl);
  }
  double rate;
  int e = dt_guard_fastest(m, d, t, y, &rate);
  if (e < 0) return dt_error_set(err, DT_ERR_SOLVER, m->file, 0, 0, NULL, "%s", what);
  char how[200];
  if (isfinite(rate))
    snprintf(how, sizeof how, "|dT/dt| = %.3g N.m/s", rate);
  else
    overflow_cause(m, d, e, y, how, sizeof how);
  return dt_error_set(err, DT_ERR_SOLVER, m->file, 0, 0, m->elem[e].name,
                      "%s: element '%s' (%s) was changing fastest (%s)", what, m->elem[e].name,
                      m->elem[e].type->name, how);
}

int dt_guard_stiffest(const dtModel *m, const dtData *d, double *tscale) {
  int best = -1;
  double lmax = 0;
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    if (el->rigid) continue;
    for (int r = 0; r < 2; r++) {
      int i = el->node[r];
      if (i < 0 || !(m->inertia[i].J > 0)) continue;
      for (int c = 0; c < 4; c++) {
        double a = fabs(d->eo[e].dQ[r][c]) / m->inertia[i].J, l = c < 2 ? sqrt(a) : a;
        if (isfinite(l) && l > lmax) {
          lmax = l;
          best = e;
        }
      }
    }
  }
  *tscale = lmax > 0 ? 1.0 / lmax : HUGE_VAL;
  return best;
}

/* Stiffest element along the trajectory just after (t, y): the steps stall
 * at a kink whose far side (a contact) only trial states reach, so the
 * state is probed at t + delta for delta from 1e-16 to 1e-6 of the time
 * scale of the run (y + delta y').  Keeps the shortest time scale in *ts. */
static int stiffest_ahead(const dtModel *m, dtData *d, double t, const double *y, double scale, int best,
                          double *ts) {
  size_t n = (size_t)m->nstate;
  double *yd = malloc((2 * n + 1) * sizeof *yd);
  if (!yd || dt_rhs_eval(m, d, t, y, yd)) {
    free(yd);
    return best;
  }
  double *yp = yd + n;
  /* deltas 1e-16 scale, x100 each, up to 1e-6 scale; whether the last (1e-6) one is
   * reached depends on rounding (5 or 6 deltas).  Kept as it is: changing it would
   * change which element a stall message names. */
  // NOLINTNEXTLINE(cert-flp30-c,clang-analyzer-security.FloatLoopCounter): see above
  for (double delta = 1e-16 * scale; delta <= 1e-6 * scale; delta *= 100) {
    for (size_t i = 0; i < n; i++) yp[i] = y[i] + delta * yd[i];
    double tsp;
    int e = dt_eval_state(m, d, t + delta, yp, 0) ? -1 : dt_guard_stiffest(m, d, &tsp);
    if (e >= 0 && (best < 0 || tsp < *ts)) {
      best = e;
      *ts = tsp;
    }
  }
  free(yd);
  return best;
}

int dt_guard_stall(const dtModel *m, dtData *d, double t, const double *y, int stiff, double ts, double scale,
                   const char *what, dtError *err) {
  int rc = dt_guard_fail(m, d, t, y, -1, 0.0, what, err);
  double tsa;
  int ea = dt_guard_stiffest(m, d, &tsa); /* at (t, y), as dt_guard_fail evaluated it */
  if (ea >= 0 && (stiff < 0 || tsa < ts)) {
    stiff = ea;
    ts = tsa;
  }
  int e = stiffest_ahead(m, d, t, y, scale, stiff, &ts);
  if (err && e >= 0) {
    size_t n = strlen(err->msg);
    snprintf(err->msg + n, sizeof err->msg - n, "; the stiffest element is '%s' (%s): time scale %.3g s",
             m->elem[e].name, m->elem[e].type->name, ts);
  }
  return rc;
}
