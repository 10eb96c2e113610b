/* dtsim: simulation jobs (a compiled model, parameters set on a clone
 * through handles, output at a recording's times) run on threads, and a
 * pool of threads that several callers share (fits, diagnose, sweeps). */
#ifndef DT_SIMPOOL_H
#define DT_SIMPOOL_H

#include "../core/dt_error.h"
#include "../core/dt_model.h"
#include "../solver/dt_sim.h"
#include "dt_recording.h"

struct dtFitParam;

/* ------------------------------------------------------------ simulation */

typedef struct dtSimJob {
  const dtModel *model;         /* compiled model (not modified: with parameters, a clone of it is set
                                through handles and simulated) */
  int np;                       /* parameters to set (0: none) */
  const struct dtFitParam *par; /* np parameters: their paths are handles of model (dt_fit.h) */
  const double *theta;          /* np physical values */
  const dtRecording *rec;       /* output at rec->t[0 .. nrows); NULL: the model's own output
                                   (every dt_out to t_end), nrows not checked */
  long nrows;
  double rtol, atol; /* > 0: override the model's tolerances */
  double *yhat;      /* out (caller allocated, nrows x rec->nch), may be NULL */
  int keep_result;   /* 1: leave all sensors (those of model) in res (caller frees with dt_result_free) */
  dtResult res;
  int rc; /* 0, DT_ERR_INPUT (a parameter the model refuses), DT_ERR_SOLVER, ... */
  dtError err;
  double wall; /* seconds */
  long steps;
  /* Optional: called on the worker thread after a simulation that succeeded,
   * with the model simulated (the clone with the parameters) and j->res,
   * before they are freed: reduce the rows there (checks, study metrics).  A
   * non-zero return becomes rc (post fills j->err). */
  int (*post)(struct dtSimJob *j, const dtModel *m, void *ctx);
  void *post_ctx;
} dtSimJob;

/* Run njobs simulations on up to nthreads threads.  Returns the number of
 * jobs that failed (each job has its rc and err). */
int dt_sim_jobs(dtSimJob *jobs, int njobs, int nthreads);

/* A pool of simulation threads shared by several callers (the fits of a
 * diagnosis run at the same time): a caller hands a batch of jobs over and
 * waits for them; the threads take the next job from the batch with the
 * fewest jobs running (oldest first at a tie), so every caller gets its share
 * of the cores while it has work queued, and one caller gets them all when
 * it is alone.  Callers never compute themselves: the pool's threads are the
 * only ones simulating.  No global state: one pool per diagnosis. */
typedef struct dtSimPool dtSimPool;
dtSimPool *dt_sim_pool_new(int nthreads); /* NULL on failure (callers fall back to dt_sim_jobs) */
/* Run njobs on the pool (pool NULL: dt_sim_jobs on nthreads_fallback threads).
 * Thread-safe; returns the number of jobs that failed. */
int dt_sim_pool_run(dtSimPool *pool, dtSimJob *jobs, int njobs, int nthreads_fallback);
int dt_sim_pool_threads(const dtSimPool *pool);
void dt_sim_pool_free(dtSimPool *pool);

/* Counters of the simulations run by a fit (or a diagnosis). */
typedef struct dtFitCounter {
  long nsim;    /* simulations */
  double sim_s; /* their summed wall time [s] */
} dtFitCounter;

#endif
