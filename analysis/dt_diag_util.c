/* dtsim diagnose: helpers every stage uses (clocks, buffers, the cost of a
 * simulation, residual energy per row, the fit threads available). */
#include <time.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dt_diag_internal.h"

double dt_diag_now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* CPU seconds of the process (all threads).  The time budget is counted in
 * CPU time / threads, so that what the diagnosis does (and its verdict)
 * does not depend on what else the machine is running. */
double dt_diag_cpu(void) {
  struct timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

double *dt_diag_alloc_y(const dtRecording *r) {
  return calloc((size_t)r->n * (size_t)r->nch + 1, sizeof(double));
}

/* Estimated seconds of one simulation up to t_end (from the nominal run). */
double dt_diag_sim_cost(const Diag *D, double t_end) {
  return D->t_nom_end > 0 ? D->cpu_nominal * t_end / D->t_nom_end : D->cpu_nominal;
}

/* Residual energy per row (sum over channels of r^2), offsets profiled. */
double *dt_diag_row_energy(const Diag *D, const double *yhat) {
  const dtRecording *r = D->rec;
  long n = D->n;
  double *res = malloc((size_t)dt_fit_nres(r, n) * sizeof *res), *e = calloc((size_t)n, sizeof *e);
  if (!res || !e) {
    free(res);
    free(e);
    return NULL;
  }
  dt_fit_chi2(r, yhat, 0, n, res, NULL);
  for (int c = 0; c < r->nch; c++)
    for (long i = 0; i < n; i++)
      e[i] += res[(size_t)c * (size_t)n + (size_t)i] * res[(size_t)c * (size_t)n + (size_t)i];
  free(res);
  return e;
}

/* Threads a running fit may use now: its own and those of the fit workers
 * that have finished. */
int dt_diag_threads_now(void *ctx) {
  Diag *D = ctx;
  pthread_mutex_lock(&D->lock);
  int n = 1 + D->idle;
  pthread_mutex_unlock(&D->lock);
  return n < D->o.nthreads ? n : D->o.nthreads;
}

/* 1: parameter k of h is determined: its profile interval is closed on both
 * sides; without a profile, the screening: chi2 changes by at least 1 on
 * both sides of -/+ 10 %. */
int dt_diag_determined(const dtHypothesis *h, int k) {
  const dtProfile *p = h->prof_done ? dt_profile_of(&h->prof, k) : NULL;
  if (p) return p->determined;
  return dt_diag_screen_determined(h, k);
}

/* The screening's answer (-/+ 10 %, the others held). */
int dt_diag_screen_determined(const dtHypothesis *h, int k) {
  return h->det_done && isfinite(h->det[k][0]) && isfinite(h->det[k][1]) && h->det[k][0] >= 1.0 &&
         h->det[k][1] >= 1.0;
}

/* The verdict's parameters in the order effect, refit, user-free, at their
 * current values (par and theta hold h->np + h->nrefit + D->nfree). */
int dt_diag_all_params(const Diag *D, const dtHypothesis *h, dtFitParam *par, double *theta) {
  int n = 0;
  for (int a = 0; a < h->np; a++, n++) {
    par[n] = h->par[a];
    theta[n] = h->theta[a];
  }
  for (int a = 0; a < h->nrefit; a++, n++) {
    par[n] = h->refit_par[a];
    theta[n] = h->refit_to[a];
  }
  for (int a = 0; a < D->nfree; a++, n++) {
    par[n] = D->freep[a];
    theta[n] = h->free_theta ? h->free_theta[a] : D->free_theta[a];
  }
  return n;
}

/* The tolerance of the verdict's identification (refit, profiles): a
 * profile compares chi2 to a few units, and the solver's error moves chi2 by
 * several units between neighbouring parameter values at the usual 1e-7
 * (an exact spline's kinks): 1e-9, or the model's if tighter. */
double dt_diag_ident_rtol(const dtModel *m) {
  dtParam hp;
  double r = 0;
  if (m && dt_param_find(m, "simulation.rtol", &hp, NULL) == 0) r = dt_param_get(m, &hp);
  return r > 0 && r < DIAG_IDENT_RTOL ? r : DIAG_IDENT_RTOL;
}
