/* dtsim: stepped-sine forced response at periodic steady state (see
 * dt_sweep.h).  One point = chunks of whole periods from a start state,
 * compared period to period (dt_sweep_point.c); independent points run in
 * worker threads (pthreads, one dtData each, points handed out under a
 * mutex), continuation branches in order; the set-up is in
 * dt_sweep_setup.c. */
#include "dt_sweep.h"

#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "dt_sweep_internal.h"

static double now_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

const char *dt_sweep_branch_name(int branch) {
  return branch == DT_SWEEP_UP ? "up" : branch == DT_SWEEP_DOWN ? "down" : "single";
}

const char *dt_sweep_criterion_name(int criterion) {
  return criterion == DT_SWEEP_PERIODIC ? "periodic"
         : criterion == DT_SWEEP_COMMON ? "common period"
         : criterion == DT_SWEEP_STATS  ? "statistics"
                                        : "none";
}

void dt_sweep_print_notes(const dtSweepResult *r, const char *prefix, FILE *f) {
  if (r->param_note[0]) fprintf(f, "%snote: parametric excitation: %s\n", prefix, r->param_note);
  if (r->load_note[0]) fprintf(f, "%snote: %s\n", prefix, r->load_note);
  int n[4] = {0, 0, 0, 0};
  for (int i = 0; i < r->npts; i++) n[r->criterion[i] >= 0 && r->criterion[i] <= 3 ? r->criterion[i] : 0]++;
  if (n[DT_SWEEP_COMMON] || n[DT_SWEEP_STATS])
    fprintf(
        f,
        "%sconvergence: %d point%s periodic at the forcing period, %d over the common period with the "
        "parametric excitation, %d by the statistics of the response (mean, harmonics, envelope per block "
        "of periods), %d not converged\n",
        prefix, n[DT_SWEEP_PERIODIC], n[DT_SWEEP_PERIODIC] == 1 ? "" : "s", n[DT_SWEEP_COMMON],
        n[DT_SWEEP_STATS], n[0]);
}

void dt_sweep_free(dtSweepResult *r) {
  if (!r) return;
  free(r->freq);
  free(r->branch);
  free(r->converged);
  free(r->periods);
  free(r->change);
  free(r->criterion);
  free(r->common);
  free(r->load_scale);
  free(r->speed);
  free(r->mean);
  free(r->p2p);
  free(r->amp);
  free(r->phase);
  free(r->compared);
  memset(r, 0, sizeof *r);
}

/* Contact and mode sensors are discrete (a switch moving across a sample is
 * not a change of the orbit): not compared. */
static int is_compared(dtQuantity q) { return q != DT_Q_CONTACT && q != DT_Q_MODE; }

/* ---- independent points in worker threads ---- */

typedef struct sweepQueue {
  const dtSweepJob *job;
  pthread_mutex_t lock;
  int next, stop;
  int *rc;       /* per point: its status */
  dtError *errs; /* per point */
  long steps;
} sweepQueue;

/* Point i from its start (its own operating point with --order). */
static int one_point(const dtSweepJob *j, int i, double *y0, double *yend, long *steps, dtError *err) {
  dtSweepStart own = {0};
  const dtSweepStart *st = &j->base;
  if (j->o.order > 0) {
    int rc = dt_sweep_order_start(j, i, &own, err);
    if (rc) {
      dt_sweep_start_free(&own);
      return rc;
    }
    st = &own;
  }
  dt_sweep_linear_start(j, st, j->r->freq[i], y0);
  int rc = dt_sweep_run_point(j, st, i, y0, yend, steps, err);
  dt_sweep_start_free(&own);
  return rc;
}

static void *worker(void *arg) {
  sweepQueue *q = arg;
  const dtSweepJob *j = q->job;
  double *yend = malloc((size_t)j->m->nstate * sizeof *yend);
  double *y0 = malloc((size_t)j->m->nstate * sizeof *y0);
  long steps = 0;
  for (;;) {
    pthread_mutex_lock(&q->lock);
    int i = q->stop ? j->r->npts : q->next++;
    pthread_mutex_unlock(&q->lock);
    if (i >= j->r->npts) break;
    int rc = yend && y0 ? 0 : dt_error_set(&q->errs[i], DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
    if (rc == 0) rc = one_point(j, i, y0, yend, &steps, &q->errs[i]);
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

static int run_parallel(const dtSweepJob *j, int nthreads, long *steps, dtError *err) {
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

/* Continuation: each point from the previous one's final state. */
static int run_continuation(const dtSweepJob *j, double *ycur, dtError *err) {
  const dtModel *m = j->m;
  dtSweepResult *r = j->r;
  int rc = 0;
  r->threads_used = 1;
  double *ya = malloc((size_t)m->nstate * sizeof *ya), *yb = malloc((size_t)m->nstate * sizeof *yb);
  if (!ya || !yb) rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  if (rc == 0) dt_sweep_linear_start(j, &j->base, r->freq[0], ycur);
  for (int i = 0; i < r->npts && rc == 0; i++) {
    /* predictor: move the linear part of the orbit from the previous
     * frequency to this one; the nonlinear part (the branch) carries on */
    if (i > 0 && j->base.guess && dt_sweep_linear_start(j, &j->base, r->freq[i], ya) == 0 &&
        dt_sweep_linear_start(j, &j->base, r->freq[i - 1], yb) == 0)
      for (int k = 0; k < m->nstate; k++) ycur[k] += ya[k] - yb[k];
    rc = dt_sweep_run_point(j, &j->base, i, ycur, ycur, &r->steps, err);
  }
  free(ya);
  free(yb);
  return rc;
}

/* The result arrays and the frequency grid. */
static int result_alloc(const dtModel *m, const dtSweepOptions *o, dtSweepResult *r, dtError *err) {
  int n = o->points * (o->up_down ? 2 : 1), S = m->nsensor, H = o->harmonics;
  r->npts = n;
  r->nsensor = S;
  r->nharm = H;
  r->freq = calloc((size_t)n, sizeof *r->freq);
  r->branch = calloc((size_t)n, sizeof *r->branch);
  r->converged = calloc((size_t)n, sizeof *r->converged);
  r->periods = calloc((size_t)n, sizeof *r->periods);
  r->change = calloc((size_t)n, sizeof *r->change);
  r->criterion = calloc((size_t)n, sizeof *r->criterion);
  r->common = calloc((size_t)n, sizeof *r->common);
  r->load_scale = calloc((size_t)n, sizeof *r->load_scale);
  r->speed = calloc((size_t)n, sizeof *r->speed);
  r->mean = calloc((size_t)n * (size_t)S + 1, sizeof *r->mean);
  r->p2p = calloc((size_t)n * (size_t)S + 1, sizeof *r->p2p);
  r->amp = calloc((size_t)n * (size_t)S * (size_t)H + 1, sizeof *r->amp);
  r->phase = calloc((size_t)n * (size_t)S * (size_t)H + 1, sizeof *r->phase);
  r->compared = calloc((size_t)S + 1, sizeof *r->compared);
  if (!r->freq || !r->branch || !r->converged || !r->periods || !r->change || !r->criterion || !r->common ||
      !r->load_scale || !r->speed || !r->mean || !r->p2p || !r->amp || !r->phase || !r->compared)
    return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  int ncomp = 0;
  for (int s = 0; s < S; s++) ncomp += r->compared[s] = is_compared(m->sensor[s].q);
  if (ncomp == 0)
    return dt_error_set(err, DT_ERR_INPUT, m->file, 0, 0, NULL,
                        "sweep: the model needs a speed, angle, torque or acceleration sensor "
                        "(the periodic steady state is judged on them)");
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
  return 0;
}

int dt_sweep(const dtModel *m, const dtSweepOptions *opt, dtSweepResult *r, dtError *err) {
  double t0 = now_s();
  dtError local;
  if (!err) err = &local;
  dt_error_clear(err);
  memset(r, 0, sizeof *r);
  dtSweepJob j = {.m = m, .r = r};
  int rc = dt_sweep_fill_defaults(m, opt, &j.o, err);
  if (rc) return rc;
  r->opt = j.o;
  r->opt.y0 = NULL;
  double *ycur = malloc((size_t)m->nstate * sizeof *ycur);
  if (!ycur) rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  if (!rc) rc = result_alloc(m, &j.o, r, err);
  if (!rc) rc = dt_sweep_start(&j, err);
  if (rc) goto cleanup;
  for (int i = 0; i < r->npts; i++) {
    r->load_scale[i] = 1.0;
    r->speed[i] = r->start_used == DT_SWEEP_START_OP ? j.w0 : NAN;
  }
  /* the linear start: at the common start, or at every point's own (--order) */
  j.base.guess = !j.o.no_guess;
  if (j.base.guess && j.o.order == 0) {
    int lr = dt_sweep_linearise(&j, &j.base, err);
    if (lr == DT_ERR_MEMORY) {
      rc = lr;
      goto cleanup;
    }
    j.base.guess = lr == 0;
  }
  r->guess_used = j.base.guess;
  rc = j.o.up_down ? run_continuation(&j, ycur, err) : run_parallel(&j, j.o.threads, &r->steps, err);
cleanup:
  free(ycur);
  dt_sweep_job_free(&j);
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
