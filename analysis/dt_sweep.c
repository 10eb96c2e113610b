/* dtsim: stepped-sine forced response at periodic steady state (see
 * dt_sweep.h).  One point = chunks of whole periods from a start state,
 * compared period to period; independent points run in worker threads
 * (pthreads, one dtData each, points handed out under a mutex), continuation
 * branches in order. */
#include "dt_sweep.h"

#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <lapacke.h>

#include "../elements/dt_element.h"
#include "../solver/dt_sim.h"

#include "dt_linear.h"

#define DT_SWEEP_MAX_THREADS 64
#define DT_SWEEP_GUESS_MAX   600 /* states up to which the linear start is computed (dense) */

static double now_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

const char *dt_sweep_branch_name(int branch) {
  return branch == DT_SWEEP_UP ? "up" : branch == DT_SWEEP_DOWN ? "down" : "single";
}

void dt_sweep_free(dtSweepResult *r) {
  if (!r) return;
  free(r->freq);
  free(r->branch);
  free(r->converged);
  free(r->periods);
  free(r->change);
  free(r->mean);
  free(r->p2p);
  free(r->amp);
  free(r->phase);
  free(r->compared);
  memset(r, 0, sizeof *r);
}

/* Angle-like sensors may grow with rotation; contact and mode sensors are
 * discrete (a switch moving across a sample is not a change of the orbit). */
static int is_angle(dtQuantity q) { return q == DT_Q_ANGLE || q == DT_Q_RELANGLE; }
static int is_compared(dtQuantity q) { return q != DT_Q_CONTACT && q != DT_Q_MODE; }

/* Everything a worker needs for one point. */
typedef struct sweepJob {
  const dtModel *m;
  dtSweepOptions o; /* defaults filled in */
  dtSweepResult *r;
  const double *ystart; /* start state (m->nstate) */
  int *drift;           /* per sensor: 1 if it grows with the rotation at ystart (an angle of
                            a rotating inertia, the relative angle of a slipping element):
                            compared without the offset between periods, harmonics of the
                            signal less its linear drift */
  int guess;            /* 1: add the linear periodic response (Jl, Bl) to ystart */
  double *Jl;           /* n x n dense Jacobian of ydot at ystart (row major) */
  double *Bl;           /* n: d ydot / d(excitation torque) */
  /* re-gauging of rotating components (from the operating point): before each
   * run the angles of a rotating component are shifted back by a rigid
   * rotation, so that they stay small and the relative angles (differences
   * of absolute angles) keep their precision under CVODE's relative
   * tolerance; NULL: none */
  double *g_ratio;  /* per body: angle shift per unit shift of its reference (0: none) */
  int *g_comp;      /* per body: its component (-1: not shifted) */
  int *g_refbody;   /* per component: body of the reference inertia */
  double *g_refs;   /* per component: theta_ref = s * q_refbody */
  double *g_period; /* per component: shifts are multiples of this (0: any) */
  int g_ncomp;
} sweepJob;

/* Shift every rotating component back by a whole number of its angle
 * periods (mesh stiffness variation: 2 pi / (teeth ratio)) so that its
 * reference angle is near 0.  Element torques depend on relative angles only
 * (and on mesh angles modulo the period), so the motion is unchanged. */
static void regauge(const sweepJob *j, double *y) {
  if (!j->g_ratio) return;
  for (int c = 0; c < j->g_ncomp; c++) {
    double th = j->g_refs[c] * y[2 * j->g_refbody[c]], P = j->g_period[c];
    double sh = P > 0 ? P * floor(th / P + 0.5) : th;
    if (sh == 0.0) continue;
    for (int b = 0; b < j->m->nbody; b++)
      if (j->g_comp[b] == c) y[2 * b] -= j->g_ratio[b] * sh;
  }
}

/* Start of point f: ystart + amp Re(Y), (i w I - J) Y = B, the periodic
 * response of the system linearised at ystart (as real 2n x 2n system
 * [-J, -w I; w I, -J] [Yr; Yi] = [B; 0]).  Without it every point starts
 * with the transient of a suddenly applied excitation, which in a lightly
 * damped drive takes seconds to decay; with it only the nonlinear part of
 * the response has to settle.  0, or -1 if singular (ystart is then used). */
static int linear_start(const sweepJob *j, double f, double *y) {
  int n = j->m->nstate, N2 = 2 * n;
  double w = 2.0 * M_PI * f;
  memcpy(y, j->ystart, (size_t)n * sizeof *y);
  if (!j->guess) return 0;
  double *A = calloc((size_t)N2 * (size_t)N2, sizeof *A), *b = calloc((size_t)N2, sizeof *b);
  lapack_int *ip = malloc((size_t)N2 * sizeof *ip);
  int rc = -1;
  if (A && b && ip) {
    for (int r = 0; r < n; r++) {
      for (int c = 0; c < n; c++) {
        double jv = j->Jl[(size_t)r * n + c];
        A[(size_t)r * N2 + c] = -jv;
        A[(size_t)(n + r) * N2 + n + c] = -jv;
      }
      A[(size_t)r * N2 + n + r] = -w;
      A[(size_t)(n + r) * N2 + r] = w;
      b[r] = j->Bl[r];
    }
    if (LAPACKE_dgesv(LAPACK_ROW_MAJOR, N2, 1, A, N2, ip, b, 1) == 0) {
      int finite = 1;
      for (int r = 0; r < n; r++) finite &= isfinite(b[r]);
      if (finite) {
        for (int r = 0; r < n; r++) y[r] += j->r->amp_used * b[r];
        rc = 0;
      }
    }
  }
  free(A);
  free(b);
  free(ip);
  return rc;
}

/* Jacobian and excitation column at ystart (modes set by a vanishing run
 * from ystart).  0; 1 if the linear start cannot be used (too large, the
 * run fails, non-finite values); DT_ERR_MEMORY. */
static int linearise(sweepJob *j, dtError *err) {
  const dtModel *m = j->m;
  int n = m->nstate, rc = 0;
  if (n > DT_SWEEP_GUESS_MAX) return 1;
  dtData *d = dt_data_new(m, err);
  j->Jl = calloc((size_t)n * (size_t)n, sizeof *j->Jl);
  j->Bl = calloc((size_t)n, sizeof *j->Bl);
  double *vals = calloc((size_t)m->nnz + 1, sizeof *vals), *f1 = calloc((size_t)n, sizeof *f1);
  if (!d || !j->Jl || !j->Bl || !vals || !f1) {
    rc = d ? dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory") : err->code;
    goto cleanup;
  }
  dtDrive dr = {.mean_loads = 1, .load_scale = 1.0, .x_inertia = -1};
  double tv = 1e-12;
  dtSimOptions so = {.t_out = &tv, .n_out = 1, .y0 = j->ystart};
  dtResult res = {0};
  dtError e2;
  if (dt_data_set_drive(d, &dr, &e2) || dt_simulate(m, d, &so, &res, &e2)) {
    dt_result_free(&res);
    rc = 1;
    goto cleanup;
  }
  dt_result_free(&res);
  if (dt_jac_eval(m, d, 0.0, j->ystart, vals) || dt_rhs_eval(m, d, 0.0, j->ystart, j->Bl)) {
    rc = 1;
    goto cleanup;
  }
  for (int r = 0; r < n; r++)
    for (int k = m->rowptr[r]; k < m->rowptr[r + 1]; k++) j->Jl[(size_t)r * n + m->colind[k]] += vals[k];
  /* a unit torque (cos 0) on the excited inertia, minus none */
  dr.x_inertia = j->o.excite;
  dr.x_amp = 1.0;
  if (dt_data_set_drive(d, &dr, &e2) || dt_rhs_eval(m, d, 0.0, j->ystart, f1)) {
    rc = 1;
    goto cleanup;
  }
  for (int r = 0; r < n; r++) j->Bl[r] = f1[r] - j->Bl[r];
  for (int r = 0; r < n * n && rc == 0; r++)
    if (!isfinite(j->Jl[r])) rc = 1;
cleanup:
  dt_data_free(d);
  free(vals);
  free(f1);
  return rc;
}

/* Analyse the 2N+1 samples (rows of 1 + nsensor values) of the last two
 * periods: fill point i of r; return whether periodic within tol. */
static int analyse(const sweepJob *j, const dtResult *res, int i, double rtol) {
  const dtModel *m = j->m;
  dtSweepResult *r = j->r;
  int N = j->o.samples, H = r->nharm, ok = 1;
  double worst = 0.0;
  double *b = malloc((size_t)N * sizeof *b);
  if (!b) return -1;
  for (int s = 0; s < m->nsensor; s++) {
    int ang = j->drift[s];
    const double *v = res->v + 1 + s; /* column s, stride ncol */
    long st = res->ncol;
    double off = 0.0, slope = 0.0;
    if (ang) {
      for (int k = 0; k < N; k++) off += v[(N + k) * st] - v[k * st];
      off /= N;
      slope = (v[2 * N * st] - v[N * st]) / N;
    }
    double mean = 0.0, lo = HUGE_VAL, hi = -HUGE_VAL, big = 0.0, diff = 0.0;
    for (int k = 0; k < N; k++) {
      double raw = v[(N + k) * st];
      mean += raw;
      b[k] = ang ? raw - slope * k : raw;
      lo = fmin(lo, b[k]);
      hi = fmax(hi, b[k]);
      big = fmax(big, fabs(ang ? b[k] - v[N * st] : b[k]));
      double dk = raw - v[k * st] - off;
      diff = fmax(diff, fabs(dk));
    }
    mean /= N;
    double p2p = hi - lo;
    r->mean[(long)i * m->nsensor + s] = mean;
    r->p2p[(long)i * m->nsensor + s] = p2p;
    if (r->compared[s]) {
      if (!(diff <= j->o.tol * p2p + 10.0 * rtol * big)) ok = 0;
      double rel = p2p > 0 ? diff / p2p : (diff > 0 ? HUGE_VAL : 0.0);
      if (rel > worst) worst = rel;
    }
    /* harmonics of the last period */
    for (int h = 1; h <= H; h++) {
      double re = 0.0, im = 0.0;
      for (int k = 0; k < N; k++) {
        double a = 2.0 * M_PI * (double)h * (double)k / (double)N;
        re += b[k] * cos(a);
        im -= b[k] * sin(a);
      }
      r->amp[dt_sweep_idx(r, i, s, h - 1)] = 2.0 * hypot(re, im) / N;
      r->phase[dt_sweep_idx(r, i, s, h - 1)] = atan2(im, re);
    }
  }
  free(b);
  r->change[i] = worst;
  return ok;
}

/* One frequency point i from state y; yend (m->nstate, may be y) receives
 * the final state.  0 or an error. */
static int run_point(const sweepJob *j, int i, const double *y, double *yend, long *steps, dtError *err) {
  const dtModel *m = j->m;
  const dtSweepOptions *o = &j->o;
  dtSweepResult *r = j->r;
  double f = r->freq[i], T = 1.0 / f;
  int N = o->samples, rc = 0, done = 0;
  double rtol = o->rtol;
  double *tout = malloc((size_t)(2 * N + 1) * sizeof *tout);
  double *ybuf = malloc((size_t)m->nstate * sizeof *ybuf);
  dtData *d = dt_data_new(m, err);
  if (!tout || !ybuf || !d) {
    rc = d ? dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory") : err->code;
    goto cleanup;
  }
  dtDrive dr = {.mean_loads = 1,
                .load_scale = 1.0,
                .x_inertia = o->excite,
                .x_amp = r->amp_used,
                .x_freq = f,
                .x_phase = 0.0};
  if ((rc = dt_data_set_drive(d, &dr, err))) goto cleanup;
  r->converged[i] = 0;
  r->periods[i] = 0;
  memcpy(ybuf, y, (size_t)m->nstate * sizeof *ybuf);
  while (!done) {
    regauge(j, ybuf);
    int P = o->chunk;
    if (r->periods[i] + P > o->max_periods) P = o->max_periods - r->periods[i];
    if (P < 2) P = 2;
    /* output: the last two periods of the chunk (t restarts at 0 each chunk;
     * whole periods keep the excitation's phase) */
    for (int k = 0; k <= 2 * N; k++) tout[k] = ((double)(P - 2) + (double)k / N) * T;
    tout[2 * N] = P * T;
    dtSimOptions so = {.rtol = rtol, .atol = o->atol, .t_out = tout, .n_out = 2 * N + 1, .y0 = ybuf};
    dtResult res = {0};
    rc = dt_simulate(m, d, &so, &res, err);
    *steps += dt_data_stats(d)->steps;
    if (rc == 0 && res.nrow != 2 * N + 1)
      rc = dt_error_set(err, DT_ERR_SOLVER, m->file, 0, 0, NULL, "%ld output rows, expected %d", res.nrow,
                        2 * N + 1);
    if (rc) {
      char msg[sizeof err->msg];
      snprintf(msg, sizeof msg, "%s", err->msg);
      char pre[80];
      int np = snprintf(pre, sizeof pre, "sweep at %.6g Hz (after %d periods): ", f, r->periods[i]);
      memcpy(err->msg, pre, (size_t)np);
      snprintf(err->msg + np, sizeof err->msg - (size_t)np, "%.*s", (int)(sizeof err->msg) - 1 - np, msg);
      dt_result_free(&res);
      goto cleanup;
    }
    r->periods[i] += P;
    int conv = analyse(j, &res, i, rtol);
    dt_result_free(&res);
    if (conv < 0) {
      rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
      goto cleanup;
    }
    dt_data_final_state(d, ybuf, NULL);
    r->converged[i] = conv;
    done = conv || r->periods[i] >= o->max_periods;
  }
  memcpy(yend, ybuf, (size_t)m->nstate * sizeof *yend);
cleanup:
  dt_data_free(d);
  free(tout);
  free(ybuf);
  return rc;
}

/* ---- independent points in worker threads ---- */

typedef struct sweepQueue {
  const sweepJob *job;
  pthread_mutex_t lock;
  int next, stop;
  int *rc;       /* per point: its status */
  dtError *errs; /* per point */
  long steps;
} sweepQueue;

static void *worker(void *arg) {
  sweepQueue *q = arg;
  const sweepJob *j = q->job;
  double *yend = malloc((size_t)j->m->nstate * sizeof *yend);
  double *y0 = malloc((size_t)j->m->nstate * sizeof *y0);
  long steps = 0;
  for (;;) {
    pthread_mutex_lock(&q->lock);
    int i = q->stop ? j->r->npts : q->next++;
    pthread_mutex_unlock(&q->lock);
    if (i >= j->r->npts) break;
    int rc = yend && y0 ? 0 : dt_error_set(&q->errs[i], DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
    if (rc == 0) {
      linear_start(j, j->r->freq[i], y0);
      rc = run_point(j, i, y0, yend, &steps, &q->errs[i]);
    }
    q->rc[i] = rc;
    if (rc) {
      pthread_mutex_lock(&q->lock);
      q->stop = 1;
      pthread_mutex_unlock(&q->lock);
    }
  }
  pthread_mutex_lock(&q->lock);
  q->steps += steps;
  pthread_mutex_unlock(&q->lock);
  free(yend);
  free(y0);
  return NULL;
}

static int run_parallel(const sweepJob *j, int nthreads, long *steps, dtError *err) {
  int n = j->r->npts, rc = 0;
  sweepQueue q = {.job = j, .next = 0, .stop = 0};
  q.rc = calloc((size_t)n, sizeof *q.rc);
  q.errs = calloc((size_t)n, sizeof *q.errs);
  if (!q.rc || !q.errs) {
    free(q.rc);
    free(q.errs);
    return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  }
  pthread_mutex_init(&q.lock, NULL);
  pthread_t th[DT_SWEEP_MAX_THREADS];
  int started = 0;
  if (nthreads > n) nthreads = n;
  for (int t = 1; t < nthreads; t++)
    if (pthread_create(&th[started], NULL, worker, &q) == 0) started++;
  worker(&q); /* the calling thread works too */
  for (int t = 0; t < started; t++) pthread_join(th[t], NULL);
  pthread_mutex_destroy(&q.lock);
  j->r->threads_used = started + 1;
  /* the first failed point (in sweep order) */
  for (int i = 0; i < n; i++)
    if (q.rc[i]) {
      rc = q.rc[i];
      if (err) *err = q.errs[i];
      break;
    }
  *steps += q.steps;
  free(q.rc);
  free(q.errs);
  return rc;
}

/* ---- set-up ---- */

static int fill_defaults(const dtModel *m, const dtSweepOptions *in, dtSweepOptions *o, dtError *err) {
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
  return 0;
}

static void choose_amp(const dtModel *m, const dtSweepOptions *o, dtSweepResult *r) {
  if (o->amp > 0) {
    r->amp_used = o->amp;
    snprintf(r->amp_note, sizeof r->amp_note, "given");
    return;
  }
  double big = 0.0;
  int at = -1;
  for (int l = 0; l < m->nload; l++) {
    double v = fabs(dt_signal_mean(&m->load[l].torque));
    if (v > big) {
      big = v;
      at = l;
    }
  }
  if (at >= 0) {
    r->amp_used = 0.1 * big;
    snprintf(r->amp_note, sizeof r->amp_note, "default: 10 %% of the largest mean load (%.6g N.m on '%s')",
             big, m->inertia[m->load[at].inertia].name);
  } else {
    r->amp_used = 1.0;
    snprintf(r->amp_note, sizeof r->amp_note, "default: 1 N.m (every mean load is 0)");
  }
}

/* Re-gauging data from the operating point: rotating components, the angle
 * shift of each body per unit shift of the component's reference, and the
 * period the shifts must be multiples of (meshes: 2 pi / (teeth |ratio|) of
 * their `from` inertia; several meshes: a common multiple, else no shift). */
static int gauge_setup(sweepJob *j, const dtOpPoint *op) {
  const dtModel *m = j->m;
  int nc = op->ncomp, B = m->nbody;
  j->g_ratio = calloc((size_t)B, sizeof *j->g_ratio);
  j->g_comp = malloc((size_t)B * sizeof *j->g_comp);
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
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    double ord = el->type->excite_order ? el->type->excite_order(el) : 0;
    int i = el->node[0];
    if (!(ord > 0) || i < 0) continue;
    int c = op->comp_of[i];
    if (j->g_period[c] < 0 || op->ratio[i] == 0) continue;
    double u = 2 * M_PI / (ord * fabs(op->ratio[i])), P = j->g_period[c];
    if (P == 0) {
      j->g_period[c] = u;
      continue;
    }
    int found = 0;
    for (int k = 1; k <= 1000 && !found; k++) {
      double q = k * P / u;
      if (fabs(q - floor(q + 0.5)) < 1e-9 * q) {
        j->g_period[c] = k * P;
        found = 1;
      }
    }
    if (!found) j->g_period[c] = -1;
  }
  for (int b = 0; b < B; b++) {
    int lead = m->body[b].lead, c = op->comp_of[lead];
    j->g_comp[b] = j->g_period[c] >= 0 ? c : -1;
    j->g_ratio[b] = op->ratio[lead];
  }
  return 0;
}

/* Which angle sensors drift with the rotation at y: their rate when every
 * body angle advances by its speed (a grounded or resting one: 0). */
static int drifting_sensors(sweepJob *j, dtError *err) {
  const dtModel *m = j->m;
  int S = m->nsensor, n = m->nstate, rc = 0;
  const double eps = 1e-6; /* [s] */
  dtData *d = dt_data_new(m, err);
  double *y = malloc((size_t)n * sizeof *y), *s0 = calloc((size_t)S + 1, sizeof *s0);
  double *s1 = calloc((size_t)S + 1, sizeof *s1);
  j->drift = calloc((size_t)S + 1, sizeof *j->drift);
  if (!d || !y || !s0 || !s1 || !j->drift) {
    rc = d ? dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory") : err->code;
    goto cleanup;
  }
  if ((rc = dt_initial_state(m, d, y, err))) goto cleanup;
  memcpy(y, j->ystart, (size_t)n * sizeof *y);
  dt_sensors_eval(m, d, 0.0, y, s0);
  for (int b = 0; b < n / 2; b++) y[2 * b] += eps * y[2 * b + 1];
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

/* Elements whose inputs vary with time (clutch engagement signals): each
 * run starts at t = 0, so they see only [0, chunk periods]; say so. */
static void time_note(const dtModel *m, dtSweepResult *r) {
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    const dtElemType *ty = el->type;
    int varies = ty->next_break && isfinite(ty->next_break(el, 0.0));
    if (ty->engagement) {
      double e0 = ty->engagement(el, 0.0);
      varies |= ty->engagement(el, 0.37) != e0 || ty->engagement(el, 1e3) != e0;
    }
    if (varies) {
      snprintf(r->time_note, sizeof r->time_note,
               "element '%.60s' has time-dependent inputs: every run of periods starts at t = 0 "
               "(the excitation's phase runs on), so it sees only their start",
               el->name);
      return;
    }
  }
}

static int initial_state(const dtModel *m, double **y, dtError *err) {
  dtData *d = dt_data_new(m, err);
  *y = malloc((size_t)m->nstate * sizeof **y);
  int rc = d && *y ? dt_initial_state(m, d, *y, err)
           : d     ? dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory")
                   : err->code;
  dt_data_free(d);
  return rc;
}

/* Start state (caller frees *y): the caller's, the operating point, or the
 * model's initial state. */
static int start_state(sweepJob *j, double **y, dtError *err) {
  const dtModel *m = j->m;
  const dtSweepOptions *o = &j->o;
  dtSweepResult *r = j->r;
  *y = NULL;
  r->start_note[0] = '\0';
  if (o->y0) {
    *y = malloc((size_t)m->nstate * sizeof **y);
    if (!*y) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
    memcpy(*y, o->y0, (size_t)m->nstate * sizeof **y);
    r->start_used = -1;
    return 0;
  }
  r->start_used = DT_SWEEP_START_INITIAL;
  if (o->start == DT_SWEEP_START_INITIAL) return initial_state(m, y, err);
  dtOpOptions oo = {.load_scale = 1.0, .speed = NAN};
  dtOpPoint op;
  memset(&op, 0, sizeof op);
  dtError e2;
  dt_error_clear(&e2);
  int rc = dt_operating_point(m, &oo, &op, &e2);
  if (rc == 0) {
    for (int c = 0; c < op.ncomp; c++)
      if (op.comp_kind[c] == DT_OP_ACCEL && fabs(op.comp_accel[c]) > 1e-9) {
        const char *name = m->inertia[op.comp_ref[c]].name;
        rc = dt_error_set(err, DT_ERR_INPUT, m->file, 0, 0, name,
                          "sweep: the mean loads accelerate '%s' uniformly at %.4g rad/s2 (nothing "
                          "balances them in steady rotation, e.g. no drag to ground): there is no "
                          "periodic steady state; balance the loads, add a damper to ground, or "
                          "sweep from the model's initial state (start: initial)",
                          name, op.comp_accel[c]);
        dt_op_free(&op);
        return rc;
      }
    *y = malloc((size_t)m->nstate * sizeof **y);
    if (*y) memcpy(*y, op.y, (size_t)m->nstate * sizeof **y);
    int grc = gauge_setup(j, &op);
    dt_op_free(&op);
    if (!*y || grc) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
    r->start_used = DT_SWEEP_START_OP;
    return 0;
  }
  dt_op_free(&op);
  if (o->start == DT_SWEEP_START_OP) {
    if (err) *err = e2;
    return rc;
  }
  snprintf(r->start_note, sizeof r->start_note,
           "operating point not found (%.200s): from the "
           "model's initial state",
           e2.msg);
  return initial_state(m, y, err);
}

int dt_sweep(const dtModel *m, const dtSweepOptions *opt, dtSweepResult *r, dtError *err) {
  double t0 = now_s();
  dtError local;
  if (!err) err = &local;
  dt_error_clear(err);
  memset(r, 0, sizeof *r);
  sweepJob j = {.m = m, .r = r};
  int rc = fill_defaults(m, opt, &j.o, err);
  if (rc) return rc;
  const dtSweepOptions *o = &j.o;
  r->opt = j.o;
  r->opt.y0 = NULL;
  int n = o->points * (o->up_down ? 2 : 1), S = m->nsensor, H = o->harmonics;
  r->npts = n;
  r->nsensor = S;
  r->nharm = H;
  r->freq = calloc((size_t)n, sizeof *r->freq);
  r->branch = calloc((size_t)n, sizeof *r->branch);
  r->converged = calloc((size_t)n, sizeof *r->converged);
  r->periods = calloc((size_t)n, sizeof *r->periods);
  r->change = calloc((size_t)n, sizeof *r->change);
  r->mean = calloc((size_t)n * (size_t)S + 1, sizeof *r->mean);
  r->p2p = calloc((size_t)n * (size_t)S + 1, sizeof *r->p2p);
  r->amp = calloc((size_t)n * (size_t)S * (size_t)H + 1, sizeof *r->amp);
  r->phase = calloc((size_t)n * (size_t)S * (size_t)H + 1, sizeof *r->phase);
  r->compared = calloc((size_t)S + 1, sizeof *r->compared);
  double *ystart = NULL, *ycur = malloc((size_t)m->nstate * sizeof *ycur);
  if (!r->freq || !r->branch || !r->converged || !r->periods || !r->change || !r->mean || !r->p2p ||
      !r->amp || !r->phase || !r->compared || !ycur) {
    rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
    goto cleanup;
  }
  int ncomp = 0;
  for (int s = 0; s < S; s++) ncomp += r->compared[s] = is_compared(m->sensor[s].q);
  if (ncomp == 0) {
    rc = dt_error_set(err, DT_ERR_INPUT, m->file, 0, 0, NULL,
                      "sweep: the model needs a speed, angle, torque or acceleration sensor "
                      "(the periodic steady state is judged on them)");
    goto cleanup;
  }
  for (int k = 0; k < o->points; k++) {
    double u = (double)k / (o->points - 1);
    double f = o->log_spacing ? o->f0 * pow(o->f1 / o->f0, u) : o->f0 + (o->f1 - o->f0) * u;
    if (k == o->points - 1) f = o->f1;
    r->freq[k] = f;
    r->branch[k] = o->up_down ? DT_SWEEP_UP : DT_SWEEP_SINGLE;
    if (o->up_down) {
      r->freq[n - 1 - k] = f;
      r->branch[n - 1 - k] = DT_SWEEP_DOWN;
    }
  }
  choose_amp(m, o, r);
  time_note(m, r);
  if ((rc = start_state(&j, &ystart, err))) goto cleanup;
  j.ystart = ystart;
  if ((rc = drifting_sensors(&j, err))) goto cleanup;
  j.guess = 0;
  if (!o->no_guess) {
    int lr = linearise(&j, err);
    if (lr == DT_ERR_MEMORY) {
      rc = lr;
      goto cleanup;
    }
    j.guess = lr == 0;
  }
  r->guess_used = j.guess;
  if (!o->up_down) {
    rc = run_parallel(&j, o->threads, &r->steps, err);
  } else {
    /* continuation: each point from the previous one's final state */
    r->threads_used = 1;
    double *ya = malloc((size_t)m->nstate * sizeof *ya), *yb = malloc((size_t)m->nstate * sizeof *yb);
    if (!ya || !yb) rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
    if (rc == 0) linear_start(&j, r->freq[0], ycur);
    for (int i = 0; i < n && rc == 0; i++) {
      /* predictor: move the linear part of the orbit from the previous
       * frequency to this one; the nonlinear part (the branch) carries on */
      if (i > 0 && j.guess && linear_start(&j, r->freq[i], ya) == 0 &&
          linear_start(&j, r->freq[i - 1], yb) == 0)
        for (int k = 0; k < m->nstate; k++) ycur[k] += ya[k] - yb[k];
      rc = run_point(&j, i, ycur, ycur, &r->steps, err);
    }
    free(ya);
    free(yb);
  }
cleanup:
  free(ystart);
  free(ycur);
  free(j.Jl);
  free(j.Bl);
  free(j.drift);
  free(j.g_ratio);
  free(j.g_comp);
  free(j.g_refbody);
  free(j.g_refs);
  free(j.g_period);
  r->wall_s = now_s() - t0;
  return rc;
}

int dt_sweep_band(const dtSweepResult *r, int s, double rel, double *f_lo, double *f_hi) {
  int np = r->npts / 2;
  if (r->npts < 4 || r->npts % 2 || r->branch[0] != DT_SWEEP_UP || s < 0 || s >= r->nsensor) return 0;
  int lo = -1, hi = -1;
  for (int k = 0; k < np; k++) {
    double a = r->amp[dt_sweep_idx(r, k, s, 0)], b = r->amp[dt_sweep_idx(r, r->npts - 1 - k, s, 0)];
    if (fabs(a - b) > rel * fmax(fabs(a), fabs(b))) {
      if (lo < 0) lo = k;
      hi = k;
    }
  }
  if (lo < 0) return 0;
  *f_lo = lo > 0 ? 0.5 * (r->freq[lo - 1] + r->freq[lo]) : r->freq[lo];
  *f_hi = hi < np - 1 ? 0.5 * (r->freq[hi] + r->freq[hi + 1]) : r->freq[hi];
  return 1;
}
