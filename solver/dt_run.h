/* dtsim solver: one integration with CVODE (dt_run.c), above dt_init.c:
 * the run's bookkeeping (CVODE's user data), set-up, events and watchdog.
 * Private to solver/. */
#ifndef DT_RUN_H
#define DT_RUN_H

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>

#include "dt_init.h"

/* Why a run must end now (dtRun.reason). */
enum { RUN_GO = 0, RUN_WALL, RUN_STOP, RUN_ENDLESS, RUN_JAC };

/* A step needs at most some 100 right-hand sides (CVODE's limits on Newton
 * iterations and retries); this many without an accepted step means CVODE
 * is caught on nan and would retry forever. */
#define DT_MAX_RHS_PER_STEP 10000
/* Steps in a row below 1e-14 t (~50 ulp of t: no progress) that make a stall. */
#define DT_TINY_STEPS 500
/* Steps of a window that must advance t by 1e-9 t (a mean step of 1e-13 t)
 * or make a stall (tiny steps interleaved with slightly larger ones). */
#define DT_STALL_WINDOW 10000

typedef struct dtRun {
  dtData *d;
  const dtSimOptions *o;
  dtResult *res;
  double t_end, dt_out, max_wall; /* [s] */
  double t0w, tprog;              /* wall clock at the start and at the last progress call [s] */
  double t_acc;                   /* last accepted time [s] */
  long nstep;                     /* accepted steps (CVode returns) */
  long nrhs;                      /* right-hand sides since the last accepted step */
  long tiny;                      /* steps in a row below 1e-14 t */
  double t_win;                   /* t at the start of the current stall window [s] */
  int reason;                     /* RUN_*: why the run must end now */
  int jelem;                      /* RUN_JAC: the element whose tangent overflowed (-2: none found) */
  double jslope;                  /* RUN_JAC: its largest |dQ| */
  int stiff;                      /* stiffest element at the last Jacobian (-1: none yet) */
  double stiff_ts;                /* its time scale [s] */
  double *row;                    /* the row handed to the sink: time, sensors */
} dtRun;

/* Monotonic wall clock [s]. */
double dt_run_clock(void);
/* CVODE on y with run as user data (BDF, KLU or dense LU, roots, max_step,
 * slip-speed root directions) into *cv, *A, *LS (freed by the caller also
 * on failure).  0 or error. */
int dt_run_cvode(const dtModel *m, dtRun *run, SUNContext ctx, N_Vector y, double rtol, double atol,
                 void **cv, SUNMatrix *A, SUNLinearSolver *LS, dtError *err);
/* One output row at t (sensor values svals): to the row sink, else into the
 * result.  0, DT_ERR_STOPPED (the sink said stop) or DT_ERR_MEMORY. */
int dt_run_emit(dtRun *r, double t, const double *svals, dtError *err);
/* After an accepted step at t (state y): stall, step cap, wall-clock limit,
 * progress.  0 or the error (t_fail set). */
int dt_run_check(dtRun *r, void *cv, double t, const double *y, dtError *err);
/* CVode returned flag < 0 (or the watchdog stopped it) at tc, last accepted
 * state y: err says why and which element was changing fastest. */
int dt_run_fail(dtRun *r, double tc, const double *y, int flag, dtError *err);
/* A root or a stop time at t: discrete states, chattering, restarts, the
 * next stop time *tstop.  0 or error. */
int dt_run_event(dtRun *run, void *cv, N_Vector y, int flag, double t, int *rootsfound, double *burst_t,
                 long *burst_n, double *tstop, dtError *err);
/* Next stop time after t: element breaks and load signal jumps (<= t_end). */
double dt_run_next_stop(const dtModel *m, const dtData *d, double t, double t_end);
/* Add CVODE's counters (reset by CVodeReInit) to st, times sign. */
void dt_run_counters(void *cv, dtStats *st, long sign);
/* The last accepted state into d->yfin (at t_end when complete). */
void dt_run_keep_final(const dtModel *m, dtData *d, void *cv, N_Vector y, N_Vector ydky, double t_end,
                       int complete);

#endif
