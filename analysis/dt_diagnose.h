/* dtsim: diagnosis of a model against a recording.
 *
 * 1. Simulate the nominal model at the recorded times (with extra sensors on
 *    every element and inertia for the localisation; with --validate, one
 *    run over the data and the validation times when the validation record
 *    follows the data).  Weighted residuals per channel (dt_fit.h: noise
 *    sigma from the data; a speed's DC part through a marginalised offset
 *    with a 20 ppm prior; an angle's zero profiled out).
 * 2. Is it just noise?  Per channel: level rms(r)/sigma, whiteness
 *    (Ljung-Box, 20 lags) and the DC mismatch of a speed: if every channel
 *    is at the noise level and white, the verdict is `none` and no
 *    hypothesis is fitted.
 * 3. Localisation: in time (windows whose residual exceeds the noise), in
 *    frequency (Welch spectrum of the weighted residual against the noise
 *    floor; peaks located to a fraction of a bin and matched to load
 *    harmonics, shaft orders and mesh frequencies), in state (residual
 *    energy just after torque reversals and relative-speed reversals of each
 *    element, residual explained by the mesh angle), and in the network (how
 *    much of the residual a change at each element can explain: the
 *    screening scores below, per element and channel).
 * 4. Hypotheses: a catalogue of (place, effect) candidates generated from
 *    the model tree: spline_clearance (every spline), mesh_backlash and
 *    mesh_stiffness_variation (meshes without them; a mesh without
 *    teeth_from gets the order z at which the residual, projected on
 *    exp(i z angle) of its pinion for z = 4 .. 400, has the most power, if
 *    that is well above chance: an order scan that follows the speed, so a
 *    mesh line smeared by speed fluctuations still counts), coulomb_friction (to
 *    ground at one inertia of every rigid body, across every shaft, spline
 *    and damper), missing_compliance (rigid splines), excitation_harmonic
 *    (every load, at the residual's strongest unexplained spectral peaks) and
 *    recalibrate (each existing c, k, k_tooth, friction torque, inertia J).
 *    Screening (a score test) on the first 20 % of the fit window: each
 *    candidate is simulated at one to four probe values (kinks: a ladder of
 *    decades around the element's elastic motion); the change of the
 *    weighted outputs d_k, projected on the nominal residual r0, gives the
 *    linearised chi2 reduction r0' D (D'D)^-1 D' r0 (or what a probe
 *    achieved) and start values.  Refinement of the best ones on the same
 *    window: the chi2 reduction achieved at the start, half way, and (one
 *    parameter) at the vertex of a parabola through the points known.  The
 *    best are fitted (dt_fit_run, with the user's free parameters) on the
 *    fit window, a spline clearance from the best point of a (backlash,
 *    alpha) grid with a Gauss-Newton step per alpha (the objective has local
 *    minima along a curved valley).  Racing: a spline candidate whose
 *    grid optimum on the screening window is still worse than another fit
 *    candidate's best chi2 there (by 1 % of that one's gain and by more than
 *    4 sqrt(delta)) is not fitted on the fit window (it cannot win: the fits
 *    change the chi2 by a small fraction of the gain); it is listed in the
 *    screening table with the reason.  Gain: BIC_nominal - BIC_hypothesis on
 *    the fit window (= delta chi2 - p ln N).  Validation: chi2 on held-out
 *    data (the --validate recording, else the last 25 % of the record, not
 *    used in the fit) must drop by more than 2 per added parameter.  The
 *    verdict is the best hypothesis with BIC gain >= 10 that validates,
 *    else `none`.
 * 5. Time budget (50 CPU seconds per thread): counted in CPU seconds (cost
 *    estimates from the CPU time of the nominal run), so the same work is
 *    done however loaded the machine is: the screening gets 30 %, the fits
 *    what is left; the best refined candidate is always fitted.  Every
 *    simulation runs on one pool of nthreads threads (dtSimPool, dt_fit.h)
 *    shared by all stages and by the fits, which run at the same time: a
 *    thread takes the next job of the caller with the fewest running, so
 *    both cores stay busy while any fit has work queued.  The simulations
 *    start at t = 0 (the model's initial state; the solver has no start
 *    time), so each one repeats the run-up before the recording (the first
 *    0.5 s of the generated cases: 71 % of a screening run, 33 % of a fit
 *    run).
 * 6. Determination of the verdict's parameters: the fit window's chi2 with
 *    each moved by -+10 % (phases -+0.15 rad), the others held
 *    (dt_fit_determination, 2 simulations per parameter).  A side that
 *    changes chi2 by less than 1 means the record does not resolve the
 *    parameter there (a spline's spacing error when only the first tooth
 *    engages): it is reported as not determined (a bound, not an estimate)
 *    in the summary and in the hypothesis' "determination" in the JSON.
 * 7. Outputs: ranked table (stdout), JSON, the augmented model YAML (the
 *    nominal model plus the change, runnable), and with a report directory
 *    PNG plots (PLplot): measured vs simulated before/after per channel,
 *    residuals, residual spectrum before/after, and the localisation
 *    evidence (time windows, residual against the element's torque). */
#ifndef DT_DIAGNOSE_H
#define DT_DIAGNOSE_H

#include <stdio.h>

#include "../core/dt_error.h"
#include "../core/dt_node.h"
#include "dt_fit.h"
#include "dt_fit_profile.h"

typedef struct dtDiagOptions {
  const char *model_path;        /* model file (names the augmented model) */
  const char *data_path;         /* recording */
  const char *validate_path;     /* second recording for validation (NULL: hold out the last part) */
  const char *json_path;         /* NULL: no JSON */
  const char *report_dir;        /* NULL: no plots */
  const char *augmented_path;    /* NULL: MODEL.diagnosed.yaml next to the JSON, else in "." */
  const char *const *free_paths; /* parameters fitted with every hypothesis (and the nominal) */
  int nfree;
  int nthreads;    /* 0: 2 */
  double budget_s; /* time budget, CPU seconds per thread (0: 50) */
  int max_fits;    /* hypotheses fitted at most (0: 3) */
  double holdout;  /* fraction held out without --validate (0: 0.25) */
  FILE *out;       /* summary (NULL: none) */
  FILE *log;       /* progress (NULL: none) */
  int verbose;     /* 1: also the intermediate steps (starts, grids) on log */
} dtDiagOptions;

/* Run the diagnosis of doc (the model tree, not modified).  Returns 0, or
 * DT_ERR_INPUT (bad model, recordings, options), DT_ERR_SOLVER (the nominal
 * model fails to simulate), DT_ERR_IO (an output cannot be written). */
int dt_diagnose(const dtDoc *doc, const dtDiagOptions *opt, dtError *err);

/* ------------------------------------------------------------------------
 * Internal (shared by analysis/dt_diagnose*.c) */

typedef enum {
  DT_FX_NONE = 0,
  DT_FX_SPLINE_CLEARANCE,
  DT_FX_MESH_BACKLASH,
  DT_FX_MESH_STIFFNESS,
  DT_FX_FRICTION,
  DT_FX_COMPLIANCE,
  DT_FX_HARMONIC,
  DT_FX_RECALIBRATE
} dtEffect;

const char *dt_effect_name(dtEffect e);

#define DT_HYP_MAXP 4
#define DT_HYP_MAXR 3 /* nominal parameters a joint refit keeps at most */
#define DT_HYP_MAXC 8 /* candidates it scores */
/* how the start values follow from the probe coefficients beta */
enum { IK_SCALE = 1, IK_INV, IK_LOGSTEP, IK_MIXED, IK_PHASOR };
#define DT_HYP_MAXPROBE 4

typedef struct dtHypothesis {
  dtEffect effect;
  char element[128]; /* where the effect sits (contract: see the README) */
  char label[256];   /* human-readable description */
  dtDoc *doc;        /* augmented model tree (owned; written out for the verdict) */
  dtModel *model;    /* it compiled, once (owned; NULL: it does not compile, see note) */
  dtModel *vmodel;   /* for the validation recording when table inputs come from it (owned; NULL: model) */
  int np;
  dtFitParam par[DT_HYP_MAXP];
  char key[DT_HYP_MAXP][32];  /* contract keys of the reported parameters */
  double kscale[DT_HYP_MAXP]; /* reported value = kscale * theta (compliance: k = n k_tooth) */
  /* screening */
  int nprobe;
  int probe_mode; /* 0: each probe alone (best one), 1: joint (span of the probes) */
  double probe[DT_HYP_MAXPROBE][DT_HYP_MAXP]; /* probe parameter values */
  int init_kind;                              /* how the start follows from the probe coefficients */
  double score;  /* screening: linearised / achieved chi2 reduction (screening window) */
  double score2; /* refinement: chi2 reduction achieved at the start values (-1: not refined) */
  double beta[DT_HYP_MAXPROBE];
  int best_probe;
  double init[DT_HYP_MAXP];       /* start values for the fit */
  double direct[DT_HYP_MAXPROBE]; /* chi2 reduction each probe achieved (NAN: failed) */
  double direct_best;             /* the largest chi2 reduction a probe itself achieved */
  int direct_probe;               /* which probe (-1: none) */
  double *chsens;                 /* per channel: chi2 of the best probe's output change */
  /* fit */
  int fitted;
  double theta[DT_HYP_MAXP];
  double *free_theta; /* fitted user-free parameters (nfree) */
  double chi2_fit, bic_gain, dchi2_val;
  int validated, accepted;
  double *nrmse_after;           /* per channel, whole record */
  double *nrmse_val;             /* per channel, held-out data */
  double *yhat_full;             /* predictions over the whole record (for plots) */
  long nsim;                     /* simulations (probes + fit + validation) */
  long nsim_grid, nsim_lm;       /* of them: spline grid, Levenberg-Marquardt */
  int lm_nfev, lm_njev, lm_info; /* lmder's evaluations, Jacobians and exit code */
  double chi2_lm_start;          /* chi2 (fit window) at the start of the LM */
  double chi2_s_best;            /* best chi2 on the screening window known (start or grid) */
  int grid_state;                /* spline grid: 0 not started, 1 running, 2 done */
  double wall;                   /* seconds (probes share + fit + validation) */
  int det_done;                  /* determination check run (the verdict only) */
  double det[DT_HYP_MAXP][2];    /* chi2 change with the parameter -10 % / +10 % (angles -+0.15 rad) */
  char note[256];                /* why not fitted / failed */
  /* joint refit (the verdict, dt_diag_refit.c): nominal parameters the
   * effect's correlate with, refitted with them where the record determines
   * them and BIC drops */
  int nrefit;                                /* nominal parameters kept */
  dtFitParam refit_par[DT_HYP_MAXR];         /* their paths and transforms */
  double refit_from[DT_HYP_MAXR];            /* nominal value */
  double refit_to[DT_HYP_MAXR];              /* refitted value */
  int ncand;                                 /* candidates scored */
  char cand_path[DT_HYP_MAXC][160];          /* their paths */
  double cand_drop[DT_HYP_MAXC];             /* predicted chi2 drop when freed (score test) */
  double cand_corr[DT_HYP_MAXC];             /* largest |correlation| with a parameter of the effect */
  int refit_tried;                           /* a joint fit ran */
  double refit_dbic;                         /* its BIC drop against the effect alone (NAN: not run) */
  double refit_dheld;                        /* its held-out chi2 drop against the effect alone */
  double theta_effect_only[DT_HYP_MAXP];     /* the effect's parameters before the refit */
  /* what the record determines (the verdict, dt_diag_profile.c); the
   * parameters in the order effect, refit, user-free */
  int nall;                                  /* parameters profiled: np + nrefit + nfree */
  double *jac, *r0;                          /* Jacobian (nres x nall, in x) and residual at the optimum */
  long nres;                                 /* residuals of the fit window */
  dtFitUncert unc;                           /* honest factors */
  dtProfileSet prof;                         /* profiles */
  int prof_done;
  dtCombination cb[4];                       /* determined combinations of undetermined parameters */
  int ncb;
  long nsim_post;                            /* simulations of the refit, Jacobian and profiles */
  double cpu_post, wall_post;                /* their CPU and wall seconds */
} dtHypothesis;

/* What the nominal simulation with extra sensors gives the catalogue. */
typedef struct dtDiagNominal {
  const dtDoc *doc; /* nominal model tree */
  const dtRecording *rec;
  long n_fit;    /* rows in the fit window */
  double t_span; /* duration of the fit window [s] */
  /* per inertia / element traces over the whole record (NULL if absent) */
  int ninertia, nelem;
  char **iname, **ename;
  double **w, **q;           /* inertia speed, angle */
  double **T, **rel, **wrel; /* element torque, relative angle, relative speed */
  const dtModel *model;      /* the compiled nominal model */
  double *peak_f;            /* residual spectral peaks [Hz] (strongest first) */
  int *peak_unexplained;     /* 1: not a multiple of a known frequency */
  int npeak;
  double df;         /* frequency resolution 1/T of the fit window */
  long *mesh_z;      /* per element: a mesh without teeth_from, the order z on its `from`
                                 shaft at which the residual has most power (0: none / given) */
  double *mesh_zpow; /* that power / chance level */
} dtDiagNominal;

/* Build the candidate list (hypotheses with augmented docs and probes) from
 * the nominal tree.  Returns the number of candidates (*out malloc'd). */
int dt_diag_candidates(const dtDiagNominal *nom, dtHypothesis **out, dtError *err);
void dt_diag_hyp_free(dtHypothesis *h);
/* Start values from the probe coefficients (after screening). */
void dt_diag_hyp_init(dtHypothesis *h);
/* Parameters reported under the contract keys into a JSON-ready list. */
double dt_diag_reported(const dtHypothesis *h, int k);

/* Plots of the report directory (analysis/dt_diagnose_report.c). */
typedef struct dtDiagPlotData {
  const dtRecording *rec;
  const dtModel *model; /* for the channels' units (NULL: none) */
  const double *yhat_nom; /* whole record */
  const double *yhat_aug; /* whole record (NULL: none) */
  const char *aug_label;
  const double *win_t, *win_ratio; /* time windows: centre, rms/sigma (before) */
  const double *win_ratio_after;
  int nwin;
  const char *state_element; /* element of the state evidence plot (NULL: none) */
  const double *state_T;     /* its torque over the whole record */
} dtDiagPlotData;
int dt_diag_plots(const char *dir, const dtDiagPlotData *pd, dtError *err);

#endif
