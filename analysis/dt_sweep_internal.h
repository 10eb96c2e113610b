/* dtsim sweep internals: the job shared by the set-up (dt_sweep.c) and the
 * runs of one point, a chain: dt_sweep.c (API, threads) -> dt_sweep_setup.c
 * (options, start, operating points) -> dt_sweep_point.c (the runs).
 * Private to analysis/: no other folder includes this header. */
#ifndef DT_SWEEP_INTERNAL_H
#define DT_SWEEP_INTERNAL_H

#include "../core/dt_model.h"
#include "dt_sweep.h"

#define DT_SWEEP_MAX_THREADS 64
#define DT_SWEEP_GUESS_MAX   600  /* states up to which the linear start is computed (dense) */
#define DT_SWEEP_MAX_PARAM   8    /* parametric frequencies followed */
#define DT_SWEEP_DENSE_MAX   4096 /* samples per period of a quasi-periodic response */

/* Where a point starts and how it is driven: the start state, the model
 * linearised there (for the linear start), the load scale and the phase of
 * the excitation.  One for all points, or one per point (--order: every
 * point has its own operating point). */
typedef struct dtSweepStart {
  double *y;       /* start state (m->nstate) */
  int guess;       /* 1: add the linear periodic response (Jl, Bl) to y */
  double *Jl, *Bl; /* n x n dense Jacobian of ydot at y (row major); d ydot / d(excitation) */
  double scale;    /* load scale of the drive (1 unless --order) */
  double phase;    /* phase of the excitation [rad] (--order: -order theta_x(y), so that it is
                      in phase with cos(2 pi f t) from the start) */
  double fpscale;  /* parametric frequencies relative to the set-up's operating point */
} dtSweepStart;

/* Everything a worker needs for one point. */
typedef struct dtSweepJob {
  const dtModel *m;
  dtSweepOptions o; /* defaults filled in */
  dtSweepResult *r;
  dtSweepStart base; /* the start of every point (not --order) */
  int *drift;        /* per sensor: 1 if it grows with the rotation at the start (an angle of
                         a rotating inertia, the relative angle of a slipping element):
                         compared without the offset between periods, harmonics of the
                         signal less its linear drift */
  /* parametric excitation found at the operating point (a mesh whose
   * stiffness varies with its angle): the response is not periodic at the
   * forcing frequency; the frequencies [Hz] at the operating point */
  int nparam;
  double fpar[DT_SWEEP_MAX_PARAM];
  double w0; /* speed of the excited inertia at the operating point [rad/s] (0: not known) */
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
} dtSweepJob;

/* ---- set-up (dt_sweep_setup.c) ---- */
/* Check the options and fill in the defaults.  0 or DT_ERR_INPUT. */
int dt_sweep_fill_defaults(const dtModel *m, const dtSweepOptions *in, dtSweepOptions *o, dtError *err);
/* The common start (j->base.y; not its linearisation), the default
 * amplitude, the notes, the re-gauging, parametric excitation and the
 * drifting sensors.  0 or an error. */
int dt_sweep_start(dtSweepJob *j, dtError *err);
/* --order: point i's own start at the speed 2 pi f / order of the excited
 * inertia (the mean loads scaled; linearised when j->base.guess).  Free with
 * dt_sweep_start_free.  0 or an error. */
int dt_sweep_order_start(const dtSweepJob *j, int i, dtSweepStart *st, dtError *err);
void dt_sweep_start_free(dtSweepStart *st);
void dt_sweep_job_free(dtSweepJob *j);

/* ---- one point (dt_sweep_point.c) ---- */
/* Start of point f: st->y + amp Re(Y), the periodic response at f of the
 * model linearised at st->y.  0, or -1 if singular (st->y is then used). */
int dt_sweep_linear_start(const dtSweepJob *j, const dtSweepStart *st, double f, double *y);
/* Jacobian and excitation column at st->y (modes set by a vanishing run
 * from there) into st->Jl, st->Bl.  0; 1 if the linear start cannot be used
 * (too large, the run fails, non-finite values); DT_ERR_MEMORY. */
int dt_sweep_linearise(const dtSweepJob *j, dtSweepStart *st, dtError *err);
/* One frequency point i from state y; yend (m->nstate, may be y) receives
 * the final state.  0 or an error. */
int dt_sweep_run_point(const dtSweepJob *j, const dtSweepStart *st, int i, const double *y, double *yend,
                       long *steps, dtError *err);

#endif
