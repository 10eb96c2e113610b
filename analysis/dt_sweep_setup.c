/* dtsim: the set-up of a sweep (see dt_sweep.h): options, the start state
 * (the operating point, else the model's initial state), the default
 * amplitude referred to the excited inertia, the re-gauging of rotating
 * components, parametric excitation at the operating point, and for
 * --order the operating point of each point's speed. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../elements/dt_element.h"
#include "../solver/dt_sim.h"
#include "dt_linear.h"
#include "dt_sweep_internal.h"

static int oom(dtError *err) { return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory"); }

static int is_angle(dtQuantity q) { return q == DT_Q_ANGLE || q == DT_Q_RELANGLE; }

int dt_sweep_fill_defaults(const dtModel *m, const dtSweepOptions *in, dtSweepOptions *o, dtError *err) {
  *o = *in;
  if (o->excite < 0 || o->excite >= m->ninertia)
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "sweep: no inertia %d to excite", o->excite);
  if (!(isfinite(o->f0) && isfinite(o->f1) && o->f0 > 0 && o->f1 > o->f0))
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL,
                        "sweep: frequency range must be 0 < F0 < F1, got %g:%g Hz", o->f0, o->f1);
  if (o->points < 2)
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "sweep: points must be >= 2, got %d", o->points);
  if (!(isfinite(o->amp) && o->amp >= 0))
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL,
                        "sweep: amplitude must be > 0 (0: default), got %g", o->amp);
  if (o->samples == 0) o->samples = 64;
  if (o->samples < 8 || o->samples > 100000)
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL,
                        "sweep: samples per period must be 8..100000, got %d", o->samples);
  if (o->harmonics == 0) o->harmonics = 3;
  if (o->harmonics < 1 || o->harmonics > o->samples / 2 - 1)
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL,
                        "sweep: harmonics must be 1..%d (samples/2 - 1), got %d", o->samples / 2 - 1,
                        o->harmonics);
  if (o->tol == 0) o->tol = 1e-4;
  if (!(isfinite(o->tol) && o->tol > 0))
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "sweep: tolerance must be > 0, got %g", o->tol);
  if (o->chunk == 0) o->chunk = 4;
  if (o->max_periods == 0) o->max_periods = 1000;
  if (o->chunk < 2 || o->max_periods < 2)
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL,
                        "sweep: chunk and max periods must be >= 2, got %d and %d", o->chunk, o->max_periods);
  if (o->threads == 0) o->threads = 2;
  if (o->threads < 1 || o->threads > DT_SWEEP_MAX_THREADS)
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "sweep: threads must be 1..%d, got %d",
                        DT_SWEEP_MAX_THREADS, o->threads);
  if (!(isfinite(o->rtol) && o->rtol >= 0 && isfinite(o->atol) && o->atol >= 0))
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "sweep: rtol and atol must be >= 0");
  /* the periodicity test compares differences of order tol * p2p, which for
   * a small response on a large mean (a torque through a loaded shaft, the
   * relative angle of two rotating inertias) needs a tight integration */
  if (o->rtol == 0) {
    o->rtol = fmin(m->sim.rtol, 1e-10);
    if (o->atol == 0) o->atol = m->sim.atol * (o->rtol / m->sim.rtol);
  }
  if (o->atol == 0) o->atol = m->sim.atol;
  if (o->start < DT_SWEEP_START_AUTO || o->start > DT_SWEEP_START_OP)
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "sweep: unknown start %d", o->start);
  if (!(isfinite(o->order) && o->order >= 0))
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "sweep: the order must be > 0, got %g",
                        o->order);
  if (o->order > 0 && (o->up_down || o->start == DT_SWEEP_START_INITIAL || o->y0))
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL,
                        "sweep: an order sweep (every point at its own speed) runs independent points from "
                        "their operating points: not with %s",
                        o->up_down ? "--up-down"
                        : o->y0    ? "a given start state"
                                   : "start: initial");
  return 0;
}

/* Default amplitude: 10 % of the largest mean load referred to the excited
 * inertia (T_l |w_l / w_x|: on a vehicle model the road load at the wheels
 * is the motor's torque times the gear ratio, not a torque at the motor). */
static void choose_amp(const dtSweepJob *j, const dtOpPoint *op) {
  const dtModel *m = j->m;
  dtSweepResult *r = j->r;
  int x = j->o.excite;
  if (j->o.amp > 0) {
    r->amp_used = j->o.amp;
    snprintf(r->amp_note, sizeof r->amp_note, "given");
    return;
  }
  double big = 0.0, bigref = 0.0, rx = op ? op->ratio[x] : 0.0;
  int at = -1, atref = -1;
  for (int l = 0; l < m->nload; l++) {
    int i = m->load[l].inertia;
    double v = fabs(dt_signal_mean(&m->load[l].torque));
    if (v > big) {
      big = v;
      at = l;
    }
    if (op && rx != 0.0 && op->comp_of[i] == op->comp_of[x] && v * fabs(op->ratio[i] / rx) > bigref) {
      bigref = v * fabs(op->ratio[i] / rx);
      atref = l;
    }
  }
  if (atref >= 0) {
    int il = m->load[atref].inertia;
    r->amp_used = 0.1 * bigref;
    if (il == x)
      snprintf(r->amp_note, sizeof r->amp_note,
               "default: 10 %% of the largest mean load referred to '%.60s' (%.6g N.m on it)",
               m->inertia[x].name, bigref);
    else
      snprintf(
          r->amp_note, sizeof r->amp_note,
          "default: 10 %% of the largest mean load referred to '%.40s' (%.6g N.m on '%.40s' = %.6g N.m at '%.40s')",
          m->inertia[x].name, fabs(dt_signal_mean(&m->load[atref].torque)), m->inertia[il].name, bigref,
          m->inertia[x].name);
  } else if (at >= 0) {
    r->amp_used = 0.1 * big;
    snprintf(r->amp_note, sizeof r->amp_note, "default: 10 %% of the largest mean load (%.6g N.m on '%s')",
             big, m->inertia[m->load[at].inertia].name);
  } else {
    r->amp_used = 1.0;
    snprintf(r->amp_note, sizeof r->amp_note, "default: 1 N.m (every mean load is 0)");
  }
}

/* Add the angle period u of a component to its period P (a common multiple
 * within 1000 of them, else -1: no shift). */
static double common_multiple(double P, double u) {
  if (P < 0) return P;
  if (P == 0) return u;
  for (int k = 1; k <= 1000; k++) {
    double q = k * P / u;
    if (fabs(q - floor(q + 0.5)) < 1e-9 * q) return k * P;
  }
  return -1;
}

/* Re-gauging data from the operating point: rotating components, the angle
 * shift of each body per unit shift of the component's reference, and the
 * period the shifts must be multiples of (meshes: 2 pi / (teeth |ratio|) of
 * their `from` inertia; an order excitation: 2 pi / (order |ratio|) of the
 * excited inertia; several: a common multiple, else no shift). */
static int gauge_setup(dtSweepJob *j, const dtOpPoint *op) {
  const dtModel *m = j->m;
  int nc = op->ncomp, B = m->nbody;
  j->g_ratio = calloc((size_t)B + 1, sizeof *j->g_ratio);
  j->g_comp = malloc(((size_t)B + 1) * sizeof *j->g_comp);
  j->g_refbody = calloc((size_t)nc + 1, sizeof *j->g_refbody);
  j->g_refs = calloc((size_t)nc + 1, sizeof *j->g_refs);
  j->g_period = calloc((size_t)nc + 1, sizeof *j->g_period);
  if (!j->g_ratio || !j->g_comp || !j->g_refbody || !j->g_refs || !j->g_period) return -1;
  j->g_ncomp = nc;
  for (int c = 0; c < nc; c++) {
    const dtInertia *ref = &m->inertia[op->comp_ref[c]];
    j->g_refbody[c] = ref->body;
    j->g_refs[c] = ref->s;
    /* standing components, and references that depend on several bodies, keep their gauge */
    if (op->comp_kind[c] == DT_OP_STATIC || ref->nt != 1) j->g_period[c] = -1;
  }
  for (int e = 0; e <= m->nelem; e++) {
    const dtElem *el = e < m->nelem ? &m->elem[e] : NULL;
    double ord = el ? (el->type->excite_order && !el->gen ? el->type->excite_order(el) : 0) : j->o.order;
    int i = el ? el->node[0] : j->o.excite;
    if (el && i < 0 && dt_elem_framed(el)) i = el->support; /* a mesh from a ring on ground */
    if (!(ord > 0) || i < 0) continue;
    int c = op->comp_of[i];
    double rr = el ? dt_excite_ratio(el, op->ratio) : fabs(op->ratio[i]);
    if (j->g_period[c] < 0 || rr == 0) continue;
    j->g_period[c] = common_multiple(j->g_period[c], 2 * M_PI / (ord * rr));
  }
  for (int b = 0; b < B; b++) {
    int lead = m->body[b].lead, c = op->comp_of[lead];
    j->g_comp[b] = j->g_period[c] >= 0 ? c : -1;
    j->g_ratio[b] = op->ratio[lead];
  }
  return 0;
}

/* Parametric excitation at the operating point: an element with an
 * excitation order (a mesh) whose torque changes when its rotating
 * component is turned rigidly by a quarter of its period (its stiffness
 * varies with its angle).  Its frequency z |w_from| / 2 pi goes to fpar. */
static int param_probe(dtSweepJob *j, const dtOpPoint *op, dtError *err) {
  const dtModel *m = j->m;
  dtSweepResult *r = j->r;
  double *y = malloc(((size_t)m->nstate + 1) * sizeof *y), *T0 = malloc(((size_t)m->nelem + 1) * sizeof *T0);
  double *T1 = malloc(((size_t)m->nelem + 1) * sizeof *T1);
  dtData *d = dt_data_new(m, err);
  dtDrive dr = {.mean_loads = 1, .load_scale = 1.0, .x_inertia = -1};
  int rc = 0;
  if (!y || !T0 || !T1 || !d || dt_data_set_drive(d, &dr, err) || dt_elem_torques(m, d, 0.0, op->y, T0)) {
    rc = d ? oom(err) : err->code;
    goto out;
  }
  size_t o = 0;
  for (int e = 0; e < m->nelem && j->nparam < DT_SWEEP_MAX_PARAM; e++) {
    const dtElem *el = &m->elem[e];
    double z = el->type->excite_order && !el->gen ? el->type->excite_order(el) : 0;
    int i = el->node[0] >= 0 || !dt_elem_framed(el) ? el->node[0] : el->support;
    if (!(z > 0) || i < 0) continue;
    double rr = dt_elem_framed(el) ? dt_excite_ratio(el, op->ratio) : op->ratio[i];
    if (rr == 0 || op->comp_kind[op->comp_of[i]] == DT_OP_STATIC) continue;
    double w = rr * op->comp_speed[op->comp_of[i]], sh = 0.5 * M_PI / z / rr;
    memcpy(y, op->y, (size_t)m->nstate * sizeof *y);
    for (int b = 0; b < m->nbody; b++)
      if (op->comp_of[m->body[b].lead] == op->comp_of[i]) y[2 * (size_t)b] += op->ratio[m->body[b].lead] * sh;
    if (dt_elem_torques(m, d, 0.0, y, T1) || !(fabs(T1[e] - T0[e]) > 1e-9 * (fabs(T0[e]) + 1e-300)) || w == 0)
      continue;
    j->fpar[j->nparam++] = fabs(z * w) / (2 * M_PI);
    if (o + 100 < sizeof r->param_note)
      o += (size_t)snprintf(r->param_note + o, sizeof r->param_note - o, "%s%s at %.6g Hz", o ? ", " : "",
                            el->name, j->fpar[j->nparam - 1]);
  }
  r->nparam = j->nparam;
  for (int k = 0; k < j->nparam; k++) r->fpar[k] = j->fpar[k];
  if (j->nparam && o + 10 < sizeof r->param_note)
    snprintf(
        r->param_note + o, sizeof r->param_note - o,
        " (stiffness varying with the angle): the response is quasi-periodic; a point not periodic at the "
        "forcing period is judged over the common period or by its statistics per block of periods");
out:
  dt_data_free(d);
  free(y);
  free(T0);
  free(T1);
  return rc;
}

/* Which angle sensors drift with the rotation at the start: their rate when
 * every body angle advances by its speed (a grounded or resting one: 0). */
static int drifting_sensors(dtSweepJob *j, dtError *err) {
  const dtModel *m = j->m;
  int S = m->nsensor, n = m->nstate, rc = 0;
  const double eps = 1e-6; /* [s] */
  dtData *d = dt_data_new(m, err);
  double *y = malloc((size_t)n * sizeof *y), *s0 = calloc((size_t)S + 1, sizeof *s0);
  double *s1 = calloc((size_t)S + 1, sizeof *s1);
  j->drift = calloc((size_t)S + 1, sizeof *j->drift);
  if (!d || !y || !s0 || !s1 || !j->drift) {
    rc = d ? oom(err) : err->code;
    goto cleanup;
  }
  if ((rc = dt_initial_state(m, d, y, err))) goto cleanup;
  memcpy(y, j->base.y, (size_t)n * sizeof *y);
  dt_sensors_eval(m, d, 0.0, y, s0);
  for (int b = 0; b < n / 2; b++) y[2 * (size_t)b] += eps * y[2 * (size_t)b + 1];
  dt_sensors_eval(m, d, 0.0, y, s1);
  for (int s = 0; s < S; s++)
    j->drift[s] = is_angle(m->sensor[s].q) && fabs(s1[s] - s0[s]) > 1e-12 * (1.0 + fabs(s0[s]));
cleanup:
  dt_data_free(d);
  free(y);
  free(s0);
  free(s1);
  return rc;
}

/* Notes: elements with time-dependent inputs (each run restarts t), loads
 * that follow a shaft's angle (held at their mean). */
static void notes(const dtModel *m, dtSweepResult *r) {
  for (int e = 0; e < m->nelem && !r->time_note[0]; e++) {
    const dtElem *el = &m->elem[e];
    const dtElemType *ty = el->type;
    int varies = ty->next_break && isfinite(ty->next_break(el, 0.0));
    if (ty->engagement) {
      double e0 = ty->engagement(el, 0.0);
      varies |= ty->engagement(el, 0.37) != e0 || ty->engagement(el, 1e3) != e0;
    }
    if (varies)
      snprintf(r->time_note, sizeof r->time_note,
               "element '%.60s' has time-dependent inputs: every run of periods starts at t = 0 "
               "(the excitation's phase runs on), so it sees only their start",
               el->name);
  }
  for (int l = 0; l < m->nload && !r->load_note[0]; l++)
    if (dt_signal_angle_terms(&m->load[l].torque))
      snprintf(
          r->load_note, sizeof r->load_note,
          "load %d on '%.60s' follows a shaft's angle: held at its mean over a revolution like every load "
          "(--order excites at an order of the excited inertia)",
          l + 1, m->inertia[m->load[l].inertia].name);
}

static int initial_state(const dtModel *m, double **y, dtError *err) {
  dtData *d = dt_data_new(m, err);
  *y = malloc((size_t)m->nstate * sizeof **y);
  int rc = d && *y ? dt_initial_state(m, d, *y, err) : d ? oom(err) : err->code;
  dt_data_free(d);
  return rc;
}

/* The operating point at load scale s: 0, or an error; *accel is set when
 * a part accelerates (no periodic steady state). */
static int steady_op(const dtSweepJob *j, double s, dtOpPoint *op, int *accel, dtError *err) {
  const dtModel *m = j->m;
  dtOpOptions oo = {.load_scale = s, .speed = NAN};
  memset(op, 0, sizeof *op);
  int rc = dt_operating_point(m, &oo, op, err);
  *accel = 0;
  for (int c = 0; rc == 0 && c < op->ncomp; c++)
    if (op->comp_kind[c] == DT_OP_ACCEL && fabs(op->comp_accel[c]) > 1e-9) {
      *accel = 1;
      const char *name = m->inertia[op->comp_ref[c]].name;
      rc = dt_error_set(err, DT_ERR_INPUT, m->file, 0, 0, name,
                        "sweep: the mean loads accelerate '%s' uniformly at %.4g rad/s2 (nothing "
                        "balances them in steady rotation, e.g. no drag to ground): there is no "
                        "periodic steady state; balance the loads, add a damper to ground, or "
                        "sweep from the model's initial state (start: initial)",
                        name, op->comp_accel[c]);
    }
  if (rc) dt_op_free(op);
  return rc;
}

static double op_speed(const dtOpPoint *op, int i) { return op->ratio[i] * op->comp_speed[op->comp_of[i]]; }

/* From the operating point: the start, gauge, parametric excitation and the
 * referred default amplitude. */
static int start_from_op(dtSweepJob *j, dtOpPoint *op, dtError *err) {
  const dtModel *m = j->m;
  dtSweepResult *r = j->r;
  j->base.y = malloc((size_t)m->nstate * sizeof *j->base.y);
  if (!j->base.y || gauge_setup(j, op)) return oom(err);
  memcpy(j->base.y, op->y, (size_t)m->nstate * sizeof *j->base.y);
  r->start_used = DT_SWEEP_START_OP;
  j->w0 = op_speed(op, j->o.excite);
  if (j->o.order > 0 && !(j->w0 != 0.0))
    return dt_error_set(
        err, DT_ERR_INPUT, m->file, 0, 0, NULL,
        "sweep: an order sweep sets each point's speed of '%s' by scaling the mean loads, but "
        "the mean loads leave it at rest",
        m->inertia[j->o.excite].name);
  choose_amp(j, op);
  return param_probe(j, op, err);
}

int dt_sweep_start(dtSweepJob *j, dtError *err) {
  const dtModel *m = j->m;
  const dtSweepOptions *o = &j->o;
  dtSweepResult *r = j->r;
  int rc = 0;
  j->base.scale = 1.0;
  j->base.fpscale = 1.0;
  r->start_note[0] = '\0';
  notes(m, r);
  if (o->y0) {
    j->base.y = malloc((size_t)m->nstate * sizeof *j->base.y);
    if (!j->base.y) return oom(err);
    memcpy(j->base.y, o->y0, (size_t)m->nstate * sizeof *j->base.y);
    r->start_used = -1;
    choose_amp(j, NULL);
  } else if (o->start == DT_SWEEP_START_INITIAL) {
    r->start_used = DT_SWEEP_START_INITIAL;
    choose_amp(j, NULL);
    rc = initial_state(m, &j->base.y, err);
  } else {
    dtOpPoint op;
    dtError e2;
    dt_error_clear(&e2);
    int accel;
    rc = steady_op(j, 1.0, &op, &accel, &e2);
    if (rc == 0) {
      rc = start_from_op(j, &op, err);
      dt_op_free(&op);
    } else if (accel || o->start == DT_SWEEP_START_OP || o->order > 0) {
      *err = e2;
    } else {
      snprintf(r->start_note, sizeof r->start_note,
               "operating point not found (%.200s): from the model's initial state", e2.msg);
      r->start_used = DT_SWEEP_START_INITIAL;
      choose_amp(j, NULL);
      rc = initial_state(m, &j->base.y, err);
    }
  }
  if (!rc) rc = drifting_sensors(j, err);
  return rc;
}

int dt_sweep_order_start(const dtSweepJob *j, int i, dtSweepStart *st, dtError *err) {
  const dtModel *m = j->m;
  int x = j->o.excite;
  double f = j->r->freq[i], target = 2 * M_PI * f / j->o.order;
  /* the load scale that turns the excited inertia at the target speed (secant) */
  double s0 = 1.0, w0 = j->w0, s1 = target / j->w0, w1 = 0;
  dtOpPoint op;
  int rc = 0, accel;
  for (int it = 0; it < 40; it++) {
    if ((rc = steady_op(j, s1, &op, &accel, err))) return rc;
    w1 = op_speed(&op, x);
    if (fabs(w1 - target) <= 1e-10 * fabs(target) || w1 == w0) break;
    double s2 = s1 + (target - w1) * (s1 - s0) / (w1 - w0);
    dt_op_free(&op);
    s0 = s1;
    w0 = w1;
    s1 = s2;
  }
  if (!(fabs(w1 - target) <= 1e-6 * fabs(target))) {
    dt_op_free(&op);
    return dt_error_set(
        err, DT_ERR_SOLVER, m->file, 0, 0, NULL,
        "sweep at %.6g Hz: no load scale turns '%s' at %.6g rad/s (order %g); reached %.6g rad/s", f,
        m->inertia[x].name, target, j->o.order, w1);
  }
  memset(st, 0, sizeof *st);
  st->y = malloc((size_t)m->nstate * sizeof *st->y);
  if (!st->y) {
    dt_op_free(&op);
    return oom(err);
  }
  memcpy(st->y, op.y, (size_t)m->nstate * sizeof *st->y);
  dt_op_free(&op);
  st->scale = s1;
  st->fpscale = w1 / j->w0;
  /* in phase with cos(2 pi f t) from the start: -order theta_x */
  const dtInertia *in = &m->inertia[x];
  double th = 0;
  for (int k = 0; k < in->nt; k++) th += in->ts[k] * st->y[2 * (size_t)in->tb[k]];
  st->phase = -j->o.order * th;
  j->r->load_scale[i] = s1;
  j->r->speed[i] = w1;
  if (j->base.guess) {
    int lr = dt_sweep_linearise(j, st, err);
    if (lr == DT_ERR_MEMORY) return lr;
    st->guess = lr == 0;
  }
  return 0;
}

void dt_sweep_start_free(dtSweepStart *st) {
  free(st->y);
  free(st->Jl);
  free(st->Bl);
  memset(st, 0, sizeof *st);
}

void dt_sweep_job_free(dtSweepJob *j) {
  dt_sweep_start_free(&j->base);
  free(j->drift);
  free(j->g_ratio);
  free(j->g_comp);
  free(j->g_refbody);
  free(j->g_refs);
  free(j->g_period);
}
