/* dtsim: weighted least-squares fits of model parameters to a recording.
 *
 * Recording.  A CSV with a `time` column and columns named as the model's
 * sensors; the model is simulated from its initial state (t = 0) and
 * compared at the recorded times, which may start later (after a run-up).
 *
 * Objective.  Every channel c present in both has the weighted residual
 * r_ci = (y_ci - yhat_ci - o_c) / sigma_c, with sigma_c the channel's noise
 * level estimated from the data alone (dt_noise_sigma).  The weights come
 * from the noise, never from the signal's size, so the mean of a rotating
 * speed (150 rad/s) does not swamp its fluctuation.  The offset o_c:
 *  - torques and relative motion: o_c = 0 (their mean is physics: the
 *    transmitted torque);
 *  - angles: o_c free (an encoder's zero is arbitrary), profiled out
 *    analytically; it counts in k for AIC/BIC;
 *  - speeds: the mean speed is information (Coulomb friction and damping
 *    act mostly through it) but a small DC error of the model or of the
 *    sensor must not dominate 10^4 samples of fluctuation.  So o_c is a
 *    nuisance offset with a Gaussian prior N(0, tau_c^2), tau_c = 2e-5 x
 *    the channel's mean speed (the 20 ppm time-base accuracy of an encoder
 *    speed), marginalised analytically: with e = y - yhat and m its mean
 *    over the n rows, chi2_c = sum (e_i - m)^2 / sigma^2 + m^2 / (sigma^2/n
 *    + tau^2) (the fluctuation, plus one residual for the DC part); the
 *    log-likelihood has the matching log-determinant.
 *
 * Minimiser.  MINPACK lmder (Levenberg-Marquardt) on transformed, unbounded
 * variables x (log for positive scale parameters, logistic between bounds,
 * plain for phases), with a forward finite-difference Jacobian whose columns
 * are simulated in parallel (one compiled model and one dtData per
 * simulation, POSIX threads, or a shared dtSimPool); the columns at the
 * start run in one batch with the function there (lmder asks for that
 * Jacobian next).  Finite differences, not sensitivities, because a
 * parameter such as a backlash moves a kink.
 *
 * Statistics.  Covariance (J^T J)^-1 times the honest factor below (the
 * level chi2/(N-k) when the noise cannot explain it, the residual's
 * autocorrelation), from a central-difference Jacobian at the optimum
 * (LAPACKE eigen-decomposition, pseudo-inverse when not identifiable),
 * standard errors and correlations of the physical parameters (delta
 * method); profile-likelihood intervals and identifiable combinations in
 * dt_fit_profile.h; Gaussian log-likelihood with
 * the estimated sigmas, AIC = 2k - 2 logL, BIC = k ln N - 2 logL;
 * NRMSE_c = ||y_c - yhat_c - o_c|| / ||y_c - mean(y_c)|| (fit % = 100 (1 - NRMSE)). */
#ifndef DT_FIT_H
#define DT_FIT_H

#include "../core/dt_error.h"
#include "../core/dt_model.h"
#include "../core/dt_node.h"
#include "../solver/dt_sim.h"
#include "dt_recording.h"
#include "dt_simpool.h"

/* ------------------------------------------------------------ parameters */

typedef enum {
  DT_TR_LOG = 1,     /* theta = ref exp(x), theta > 0 */
  DT_TR_LINEAR,      /* theta = ref + scale x */
  DT_TR_LOGISTIC,    /* theta = lo + (hi - lo) / (1 + exp(-x)) */
  DT_TR_LOGLOGISTIC, /* log theta logistic between log lo and log hi (0 < lo < hi, wide ranges) */
  DT_TR_ANGLE        /* theta = ref + x, reported wrapped to (-pi, pi] */
} dtTransform;

typedef struct dtFitParam {
  char path[256];    /* YAML path ("sp1.backlash", "loads.0.torque.harmonics.1.amp") */
  char key[64];      /* last component: the model file's key */
  int tr;            /* dtTransform */
  double lo, hi;     /* bounds (LOGISTIC, LOGLOGISTIC) */
  double ref, scale; /* LOG, LINEAR, ANGLE */
  double start;      /* physical start value */
} dtFitParam;

/* Set up parameter `path` starting at `start` (SI).  Transform from the
 * bounds when given (lo/hi may be NULL), else from the key: phases angle;
 * amplitude (stiffness variation) logistic in [0, 0.95]; alpha logistic in
 * [0, 5]; scale parameters (J, k, c, k_tooth, backlash, torque, freq, amp,
 * r_from, r_to) log; anything else linear.  A log parameter needs start > 0. */
int dt_fit_param_init(dtFitParam *p, const char *path, double start, const double *lo, const double *hi,
                      dtError *err);
double dt_fit_to_internal(const dtFitParam *p, double theta);
double dt_fit_to_physical(const dtFitParam *p, double x);
double dt_fit_dtheta_dx(const dtFitParam *p, double x);
/* Reported value (angles wrapped). */
double dt_fit_report_value(const dtFitParam *p, double theta);

/* ------------------------------------------------------------ documents */

/* Write doc as YAML to path; relative `table:` files are rewritten as
 * absolute paths when path's directory is not the document's. */
int dt_fit_write_doc(const dtDoc *d, const char *path, dtError *err);
/* The same with the text head (comment lines; NULL: none) written before the YAML. */
int dt_fit_write_doc_head(const dtDoc *d, const char *path, const char *head, dtError *err);

/* ------------------------------------------------------------ statistics */

/* Number of channels with a profiled (free) offset: they count in k. */
int dt_fit_noffset(const dtRecording *rec);
/* Length of the residual vector over len rows: nch*len + one DC residual
 * per speed channel. */
long dt_fit_nres(const dtRecording *rec, long len);
/* chi2 over rows [i0, i1) (see above).  r (may be NULL): dt_fit_nres
 * residuals, the rows of channel after channel, then the DC residuals of
 * the speed channels; chi2c (may be NULL): per channel. */
double dt_fit_chi2(const dtRecording *rec, const double *yhat, long i0, long i1, double *r, double *chi2c);
/* Gaussian log-likelihood of chi2 over rows [i0, i1) with the recording's sigmas. */
double dt_fit_loglik(const dtRecording *rec, long i0, long i1, double chi2);
/* NRMSE per channel over rows [i0, i1) (see above). */
void dt_fit_nrmse(const dtRecording *rec, const double *yhat, long i0, long i1, double *nrmse);

/* ------------------------------------------------------------ fitting */

typedef struct dtFitOptions {
  long i0, i1;       /* rows of the recording in the objective (i1 = 0: all) */
  int nthreads;      /* 0: 2 */
  int max_fev;       /* function evaluations of lmder (0: 60) */
  double fd_step;    /* forward-difference step in x (0: 1e-3) */
  int covariance;    /* 1: central-difference Jacobian at the optimum and covariance */
  double rtol, atol; /* > 0: override the model's tolerances */
  double ftol, xtol; /* MINPACK tolerances (0: 1e-6) */
  /* optional: threads for the next Jacobian, asked at every Jacobian (a
   * caller running several fits hands the cores of finished ones to the
   * others); NULL: nthreads */
  int (*threads_now)(void *ctx);
  void *threads_ctx;
  dtSimPool *pool; /* optional: run the simulations on this pool (threads_now is not used) */
} dtFitOptions;

/* ------------------------------------------------------------ honest uncertainty
 *
 * The weights 1/sigma_c^2 come from a noise estimate, so chi2 at the
 * optimum is what the noise alone explains only when the model is right.
 * Two corrections, both stated in the output:
 *  - level: s2 = chi2/(N - k) above what the noise estimate allows
 *    (DT_S2_ALLOWED: 1 + 3 sqrt(2/(N-k)) for chi2's own spread + 0.1 for
 *    the noise estimate, about 5 % in sigma) means the residual is model
 *    error: variances are scaled by s2, else by 1;
 *  - correlation: a model error (or coloured noise) is correlated in time,
 *    so there are fewer independent rows than N.  The covariance of the
 *    estimate is the sandwich H^-1 S H^-1 (H = J'J) with S the long-run
 *    variance of the per-row scores g_i = sum over channels of J_ci r_ci
 *    (VAR(1) prewhitening as Andrews and Monahan 1992, then Newey-West
 *    with Bartlett weights and Andrews' AR(1) plug-in bandwidth); per
 *    parameter, tau = that variance over the white one (s2 H^-1), at
 *    least 1: the effective sample size is N_eff = rows / tau, and the
 *    interval uses Student's t with N_eff - k degrees of freedom
 *    (q = (t_0.975 / 1.96)^2).
 * A parameter's interval (profile likelihood or Wald) is then the one of
 * chi2 / factor with factor = (s2 used ? s2 : 1) * tau * q. */
typedef struct dtFitUncert {
  int np;
  double s2;         /* chi2 / (N - k) */
  double s2_allowed; /* the largest s2 the noise estimate explains */
  int s2_used;       /* 1: s2 > s2_allowed, variances scaled by s2 (model error) */
  long lags;         /* Newey-West bandwidth [rows] */
  double tau_max;    /* largest tau */
  double *tau;       /* per parameter: variance inflation from the residual's autocorrelation (>= 1) */
  double *factor;    /* per parameter: the chi2 scale of its interval */
  double *se_white;  /* standard errors with the noise estimate's sigma and white residuals */
} dtFitUncert;

#define DT_NOISE_TOL 0.1 /* what the noise estimate is trusted to in variance */

/* Fill u (arrays malloc'd: dt_fit_uncert_free) from the residual r (m
 * values, dt_fit_chi2's layout over rows [i0, i1)) and the Jacobian jac
 * (m x np, column major, in the internal variables x) at the optimum theta,
 * chi2 and k counted parameters.  Returns 0 or DT_ERR_MEMORY. */
int dt_fit_uncertainty(const dtRecording *rec, long i0, long i1, const double *r, const double *jac, long m,
                       int np, const dtFitParam *par, const double *theta, double chi2, int k,
                       dtFitUncert *u);
void dt_fit_uncert_free(dtFitUncert *u);
/* Which correction was applied to parameter a: "noise estimate" (none),
 * "chi2/(N-k)", "autocorrelation" or "chi2/(N-k) and autocorrelation". */
const char *dt_fit_uncert_method(const dtFitUncert *u, int a);
/* The pseudo-inverse of J'J (np x np, row major) for jac (m x np, column
 * major): eigenvalues below 1e-10 of the largest (after scaling the columns
 * to unit norm) count as zero.  Returns the rank, -1 on out of memory. */
int dt_fit_normal_pinv(int np, const double *jac, long m, double *hinv);

typedef struct dtFitResult {
  int np;
  double *theta; /* fitted physical values */
  double *se;    /* standard errors, honest (unc.factor applied; NaN when not identifiable) */
  double *corr;  /* np x np correlations */
  int *at_bound; /* 1: the estimate sits at a bound (its se is not meaningful) */
  double chi2_start, chi2;
  long nobs;                                                   /* N: residuals in the objective */
  int k;                                                       /* parameters counted: np + offsets */
  double loglik_start, loglik, aic, bic, aic_start, bic_start; /* start: offsets only */
  double s2;                                                   /* chi2 / (N - k) */
  double *nrmse_start, *nrmse;                                 /* per channel over the window */
  double *yhat; /* predictions at the optimum, rows [0, i1) x nch */
  int info;     /* MINPACK info */
  int nfev, njev;
  long nsim;   /* simulations run */
  double wall; /* seconds */
  int rank;    /* numerical rank of J */
  /* with covariance: */
  dtFitUncert unc; /* how the standard errors were made honest */
  double *jac;     /* central-difference Jacobian at the optimum, nobs x np, column major, in x (owned) */
} dtFitResult;

/* Fit par (np) of model to rec (the paths are parameter handles of model,
 * models/dt_param.h).  Returns 0; DT_ERR_SOLVER when the model fails to
 * simulate at the start; DT_ERR_INPUT when a path or value is refused. */
int dt_fit_run(const dtModel *model, const dtRecording *rec, int np, const dtFitParam *par,
               const dtFitOptions *opt, dtFitResult *res, dtError *err);
void dt_fit_result_free(dtFitResult *r);

/* Covariance of par at theta from a Jacobian (m x np, column major, in x)
 * and chi2: fills se, corr, at_bound and returns the rank. */
int dt_fit_covariance(int np, const dtFitParam *par, const double *theta, const double *jac, long m,
                      double s2, double *se, double *corr, int *at_bound);

/* How well the record determines each parameter, without the local
 * curvature a covariance assumes: chi2 over rows [i0, i1) with parameter a
 * (a < nprobe) moved to theta_a (1 -+ rel) (an angle: theta_a -+ dangle),
 * the others held at theta, minus chi2_ref (the optimum's chi2): dchi2[2a]
 * down, dchi2[2a+1] up (NaN where the move leaves the bounds or the run
 * fails).  A step that changes chi2 by less than 1 is not resolved by the
 * data: e.g. the spacing error of a spline clearance of which only the first
 * tooth engages, where one side is flat and the other rises (a kink that a
 * local covariance reads as a well-determined minimum).  Returns the
 * simulations run (2 nprobe at most, on pool or nthreads threads). */
long dt_fit_determination(const dtModel *model, const dtRecording *rec, int np, const dtFitParam *par,
                          const double *theta, int nprobe, long i0, long i1, double rel, double dangle,
                          double chi2_ref, dtSimPool *pool, int nthreads, double *dchi2);

#endif
