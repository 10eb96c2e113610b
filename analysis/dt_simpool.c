/* dtsim: simulation jobs on threads and the shared pool (see dt_simpool.h). */
#include "dt_simpool.h"

#include <errno.h>
#include <limits.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "../models/dt_param.h"
#include "dt_fit.h"

static double now_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* ================================================================ simulation */

/* One simulation: the job's model as compiled, or a clone of it with the
 * job's parameters set through handles (no YAML, no compile: the threads of
 * a pool share nothing but the read-only model). */
static void run_job(dtSimJob *j) {
  double t0 = now_s();
  dt_error_clear(&j->err);
  memset(&j->res, 0, sizeof j->res);
  j->rc = 0;
  j->steps = 0;
  dtModel *own = NULL;
  const dtModel *m = j->model;
  dtData *d = NULL;
  if (!m) {
    j->rc = dt_error_set(&j->err, DT_ERR_INPUT, NULL, 0, 0, NULL, "a simulation job without a model");
    goto out;
  }
  if (j->np > 0) {
    if (!(own = dt_model_clone(j->model, &j->err))) {
      j->rc = j->err.code ? j->err.code : DT_ERR_MEMORY;
      goto out;
    }
    for (int k = 0; k < j->np; k++) {
      dtParam h;
      if ((j->rc = dt_param_find(own, j->par[k].path, &h, &j->err))) goto out;
      if ((j->rc = dt_param_set(own, &h, j->theta[k], &j->err))) goto out;
    }
    m = own;
  }
  d = dt_data_new(m, &j->err);
  if (!d) {
    j->rc = j->err.code ? j->err.code : DT_ERR_MEMORY;
    goto out;
  }
  dtSimOptions so = {.rtol = j->rtol, .atol = j->atol, .t_out = j->rec->t, .n_out = j->nrows};
  j->rc = dt_simulate(m, d, &so, &j->res, &j->err);
  j->steps = dt_data_stats(d)->steps;
  if (!j->rc && j->res.nrow != j->nrows)
    j->rc = dt_error_set(&j->err, DT_ERR_SOLVER, m->file, 0, 0, NULL,
                         "the simulation gave %ld of %ld output rows", j->res.nrow, j->nrows);
  if (!j->rc && j->yhat) {
    const dtRecording *r = j->rec;
    for (int c = 0; c < r->nch && !j->rc; c++) {
      int s = -1;
      for (int k = 0; k < m->nsensor; k++)
        if (strcmp(m->sensor[k].name, r->name[c]) == 0) {
          s = k;
          break;
        }
      if (s < 0) {
        j->rc = dt_error_set(&j->err, DT_ERR_INPUT, m->file, 0, 0, NULL,
                             "the model has no sensor '%s' (a column of the recording)", r->name[c]);
        break;
      }
      const int nc = j->res.ncol;
      for (long i = 0; i < j->nrows; i++)
        j->yhat[(size_t)i * (size_t)r->nch + (size_t)c] = j->res.v[(size_t)i * (size_t)nc + 1 + (size_t)s];
    }
  }
out:
  dt_data_free(d);
  if (!(j->keep_result && !j->rc)) dt_result_free(&j->res);
  dt_model_free(own);
  j->wall = now_s() - t0;
}

typedef struct {
  dtSimJob *jobs;
  int njobs, next;
  pthread_mutex_t lock;
} JobQueue;

static void *worker(void *arg) {
  JobQueue *q = arg;
  for (;;) {
    pthread_mutex_lock(&q->lock);
    int k = q->next < q->njobs ? q->next++ : -1;
    pthread_mutex_unlock(&q->lock);
    if (k < 0) break;
    run_job(&q->jobs[k]);
  }
  return NULL;
}

int dt_sim_jobs(dtSimJob *jobs, int njobs, int nthreads) {
  if (njobs <= 0) return 0;
  if (nthreads < 1) nthreads = 1;
  if (nthreads > njobs) nthreads = njobs;
  JobQueue q = {.jobs = jobs, .njobs = njobs, .next = 0};
  pthread_mutex_init(&q.lock, NULL);
  pthread_t th[64];
  int started = 0;
  if (nthreads > 64) nthreads = 64;
  for (int i = 1; i < nthreads; i++)
    if (pthread_create(&th[started], NULL, worker, &q) == 0) started++;
  worker(&q); /* the calling thread works too */
  for (int i = 0; i < started; i++) pthread_join(th[i], NULL);
  pthread_mutex_destroy(&q.lock);
  int nfail = 0;
  for (int i = 0; i < njobs; i++) nfail += jobs[i].rc != 0;
  return nfail;
}

/* ================================================================ pool */

typedef struct PoolBatch {
  dtSimJob *jobs;
  int n, next, running, done;
  long seq; /* submission order */
  struct PoolBatch *link;
} PoolBatch;

struct dtSimPool {
  pthread_mutex_t lock;
  pthread_cond_t work, done;
  PoolBatch *head;
  long seq;
  int nthreads, stop;
  pthread_t th[64];
};

/* The batch to serve next: fewest jobs running, the oldest at a tie. */
static PoolBatch *pool_pick(dtSimPool *p) {
  PoolBatch *best = NULL;
  for (PoolBatch *b = p->head; b; b = b->link) {
    if (b->next >= b->n) continue;
    if (!best || b->running < best->running || (b->running == best->running && b->seq < best->seq)) best = b;
  }
  return best;
}

static void *pool_worker(void *arg) {
  dtSimPool *p = arg;
  pthread_mutex_lock(&p->lock);
  for (;;) {
    PoolBatch *b = pool_pick(p);
    if (!b) {
      if (p->stop) break;
      pthread_cond_wait(&p->work, &p->lock);
      continue;
    }
    int k = b->next++;
    b->running++;
    pthread_mutex_unlock(&p->lock);
    run_job(&b->jobs[k]);
    pthread_mutex_lock(&p->lock);
    b->running--;
    b->done++;
    if (b->done == b->n) pthread_cond_broadcast(&p->done);
  }
  pthread_mutex_unlock(&p->lock);
  return NULL;
}

dtSimPool *dt_sim_pool_new(int nthreads) {
  if (nthreads < 1) nthreads = 1;
  if (nthreads > 64) nthreads = 64;
  dtSimPool *p = calloc(1, sizeof *p);
  if (!p) return NULL;
  if (pthread_mutex_init(&p->lock, NULL)) {
    free(p);
    return NULL;
  }
  if (pthread_cond_init(&p->work, NULL)) {
    pthread_mutex_destroy(&p->lock);
    free(p);
    return NULL;
  }
  if (pthread_cond_init(&p->done, NULL)) {
    pthread_cond_destroy(&p->work);
    pthread_mutex_destroy(&p->lock);
    free(p);
    return NULL;
  }
  for (int i = 0; i < nthreads; i++)
    if (pthread_create(&p->th[p->nthreads], NULL, pool_worker, p) == 0) p->nthreads++;
  if (p->nthreads == 0) {
    dt_sim_pool_free(p);
    return NULL;
  }
  return p;
}

int dt_sim_pool_threads(const dtSimPool *pool) { return pool ? pool->nthreads : 0; }

int dt_sim_pool_run(dtSimPool *p, dtSimJob *jobs, int njobs, int nthreads_fallback) {
  if (njobs <= 0) return 0;
  if (!p) return dt_sim_jobs(jobs, njobs, nthreads_fallback);
  PoolBatch b = {.jobs = jobs, .n = njobs};
  pthread_mutex_lock(&p->lock);
  b.seq = p->seq++;
  b.link = p->head;
  /* the batch lives on this stack until it is unlinked below, before return */
  // cppcheck-suppress autoVariables
  p->head = &b;
  pthread_cond_broadcast(&p->work);
  while (b.done < b.n) pthread_cond_wait(&p->done, &p->lock);
  PoolBatch **pp = &p->head;
  while (*pp && *pp != &b) pp = &(*pp)->link;
  if (*pp) *pp = b.link;
  pthread_mutex_unlock(&p->lock);
  int nfail = 0;
  for (int i = 0; i < njobs; i++) nfail += jobs[i].rc != 0;
  return nfail;
}

void dt_sim_pool_free(dtSimPool *p) {
  if (!p) return;
  pthread_mutex_lock(&p->lock);
  p->stop = 1;
  pthread_cond_broadcast(&p->work);
  pthread_mutex_unlock(&p->lock);
  for (int i = 0; i < p->nthreads; i++) pthread_join(p->th[i], NULL);
  pthread_cond_destroy(&p->work);
  pthread_cond_destroy(&p->done);
  pthread_mutex_destroy(&p->lock);
  free(p);
}
