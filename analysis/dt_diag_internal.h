/* dtsim diagnose, internal: the state of one diagnosis (Diag) and the
 * stages, one file each, in the order dt_diagnose runs them:
 *   dt_diag_util.c      clocks, buffers, costs (called by all)
 *   dt_diag_evidence.c  noise tests and localisation (no hypothesis yet)
 *   dt_diag_screen.c    screening of the candidates (dt_diagnose_hyp.c builds them)
 *   dt_diag_grid.c      the spline clearance start (grid + Gauss-Newton)
 *   dt_diag_fit.c       refinement, fits, validation, determination, ranking
 *   dt_diag_refit.c     the verdict's joint refit with correlated nominal parameters
 *   dt_diag_profile.c   what the record determines: profiles, combinations, their plots
 *   dt_diag_output.c    JSON, summary, augmented model (plots: dt_diagnose_report.c)
 *   dt_diagnose.c       the nominal simulation and the driver.
 * Private to analysis/. */
#ifndef DT_DIAG_INTERNAL_H
#define DT_DIAG_INTERNAL_H

#include <limits.h>
#include <pthread.h>
#include <stdio.h>

#include "../models/dt_param.h"
#include "dt_diagnose.h"

double dt_diag_now(void); /* monotonic wall clock [s] */
/* CPU seconds of the process (all threads).  The time budget is counted in
 * CPU time / threads, so that what the diagnosis does (and its verdict)
 * does not depend on what else the machine is running. */
double dt_diag_cpu(void);

#define LOG(D, ...)                                                                           \
  do {                                                                                        \
    if ((D)->o.log) {                                                                         \
      fprintf((D)->o.log, "dtsim diagnose [%5.1f s, cpu %5.1f s]: ", dt_diag_now() - (D)->t0, \
              dt_diag_cpu() - (D)->cpu0);                                                     \
      fprintf((D)->o.log, __VA_ARGS__);                                                       \
      fflush((D)->o.log);                                                                     \
    }                                                                                         \
  } while (0)

#define BIC_THRESHOLD 10.0
/* Share of the time budget kept for the verdict's joint refit and profiles
 * (the fits get the rest after the screening). */
#define DIAG_POST_SHARE 0.10
#define DIAG_IDENT_RTOL 1e-9 /* solver tolerance of the verdict's refit and profiles */

typedef struct {
  double level, lb_p, lag1, chi2n;
  double dcz; /* DC mismatch of a speed channel in units of its uncertainty */
} ChanTest;

typedef struct {
  double f, power; /* Hz, combined residual power / noise floor */
  char match[160];
} Peak;

typedef struct {
  char element[128];
  int ntrev, nwrev;
  double trev, wrev; /* residual energy ratio just after reversals (NAN: none) */
  double mesh_r2;    /* chance-normalised residual variance explained by mesh angle (NAN: n/a) */
} StateEv;

/* Everything of one diagnosis. */
typedef struct {
  dtDiagOptions o;
  double t0, cpu0;
  dtDoc *base; /* nominal tree (with fitted user-free parameters) */
  dtModel *model;
  dtRecording *rec, *val; /* data, validation (NULL) */
  long n, n_fit;          /* rows, fit window [0, n_fit) */
  long n_s;               /* screening window [0, n_s) */
  dtRecording *uni;       /* times of data + validation in one run (NULL: separate runs) */
  double t_nom_end;       /* last simulated time of the nominal run */
  double chi2_s_nom;      /* nominal chi2 over the screening window */
  long v0, v1;            /* held-out rows in the data (no --validate) */
  int nch;
  dtFitParam *freep; /* user-free parameters */
  int nfree;
  double *free_theta;
  double *yhat_nom;     /* whole record */
  double *yhat_val_nom; /* validation record (--validate) */
  double chi2_fit_nom, chi2_full_nom, chi2_val_nom;
  double *nrmse_nom, *nrmse_val_nom;
  ChanTest *ct;
  int noise_only;
  dtDiagNominal nom;
  Peak peaks[8];
  int npeak;
  double *win_t, *win_ratio, *win_after;
  int nwin;
  StateEv *sev;
  int nsev;
  dtHypothesis *hyp;
  int nhyp;
  int *order; /* hypotheses ranked */
  int nfit;   /* fitted */
  long nsim_total, nsim_screen, nsim_refine;
  double wall_nominal, wall_screen, wall_refine, wall_fits;
  double cpu_nominal; /* CPU seconds of the nominal run (the unit of the cost estimates) */
  double cpu_screen, cpu_refine, cpu_fits;
  char swap_from[PATH_MAX], swap_to[PATH_MAX];
  int swap;
  char aug_path[PATH_MAX];
  int verdict;     /* index into hyp, -1 none */
  dtSimPool *pool; /* the simulation threads (NULL: each stage starts its own) */
  pthread_mutex_t lock;
  pthread_cond_t grid_cv; /* a spline grid finished */
  int next_fit;
  int fit_started;
  int must_fit;     /* hypothesis fitted whatever the budget (-1 none) */
  int idle;         /* fit workers with nothing left to do */
  double committed; /* estimated CPU seconds of the fits running */
  int *fit_list;
  int nfit_list;
} Diag;

/* How well the record determines the verdict's parameters: the fit
 * window's chi2 with each moved by -+10 % (phases -+0.15 rad), the others
 * held (dt_fit_determination).  A parameter whose move changes chi2 by less
 * than 1 on a side is reported as not determined (its value is then a bound,
 * not an estimate). */
#define DET_REL   0.10
#define DET_ANGLE 0.15

/* ---- dt_diag_util.c ---- */
double *dt_diag_alloc_y(const dtRecording *r);                 /* n x nch predictions, zeroed */
double dt_diag_sim_cost(const Diag *D, double t_end);          /* CPU seconds of a simulation to t_end */
double *dt_diag_row_energy(const Diag *D, const double *yhat); /* per row: sum over channels of r^2 */
int dt_diag_threads_now(void *ctx);                            /* threads a running fit may use now */
int dt_diag_determined(const dtHypothesis *h, int k);          /* parameter k determined (profile, else -/+ 10 %) */
int dt_diag_screen_determined(const dtHypothesis *h, int k);   /* the -/+ 10 % screening says so */
int dt_diag_all_params(const Diag *D, const dtHypothesis *h, dtFitParam *par, double *theta);
double dt_diag_ident_rtol(const dtModel *m);                   /* rtol of refit and profiles */
/* ---- dt_diag_evidence.c ---- */
void dt_diag_channel_tests(Diag *D);
void dt_diag_spectral_peaks(Diag *D);
void dt_diag_time_windows(Diag *D);
void dt_diag_state_evidence(Diag *D);
void dt_diag_mesh_orders(Diag *D);
/* ---- dt_diag_screen.c ---- */
int dt_diag_screen(Diag *D, dtError *err);
/* ---- dt_diag_grid.c ---- */
double dt_diag_spline_grid(Diag *D, dtHypothesis *h);
/* ---- dt_diag_fit.c ---- */
void dt_diag_fit_hypotheses(Diag *D);
void dt_diag_determine(Diag *D);
void dt_diag_rank(Diag *D);
/* the fitted hypothesis over the whole record and the held-out data (sets
 * yhat_full, nrmse_after, nrmse_val, dchi2_val, validated, fitted) */
void dt_diag_evaluate(Diag *D, dtHypothesis *h, int np, const dtFitParam *par, const double *th,
                      const double *yfit);
/* ---- dt_diag_refit.c ---- */
/* Joint refit of the verdict with the nominal parameters it correlates with
 * (screening's recalibration candidates, damping next to the effect, constant
 * loads): scored at the optimum (one Jacobian), refitted together, kept where
 * determined and BIC and the held-out chi2 drop; leaves the verdict's
 * Jacobian and residual at its optimum for the profiles. */
void dt_diag_refit(Diag *D);
/* ---- dt_diag_profile.c ---- */
/* What the record determines about the verdict: honest factors, profile
 * intervals of every parameter, combinations of the undetermined ones. */
void dt_diag_identify(Diag *D);
/* One plot per profiled parameter into dir (chi2 against the value, the
 * threshold and the interval marked). */
int dt_diag_profile_plots(const Diag *D, const char *dir, dtError *err);
/* Words for the verdict's parameter k of the all-parameter order ("95 % [..]"
 * or "not determined (...)") into buf; NULL when not profiled. */
const char *dt_diag_param_words(const Diag *D, const dtHypothesis *h, int k, char *buf, size_t size);
/* ---- dt_diag_output.c ---- */
int dt_diag_write_json(const Diag *D, dtError *err);
void dt_diag_print_summary(const Diag *D);
int dt_diag_write_augmented(Diag *D, dtError *err);

#endif
