/* dtsim: rigid against compliant splines, side by side.
 *
 * For every spline joint of a model and every assumption asked for (G:
 * rigid, linear, approximate, exact), the model is compiled with that one
 * spline set to the assumption (everything else as in the file), simulated,
 * and linearised at its operating point.  Per variant: natural frequencies
 * (dt_modes), per sensor the steady-state RMS, peak |x| and peak-to-peak,
 * and for the spline itself (measured through sensors added to the document
 * before compiling, `__NAME_torque` and `__NAME_contact`, whether or not the
 * model has them) its peak torque, the least and most teeth in contact and
 * the shares of steady time in partial contact (0 < teeth < n) and in
 * separation (teeth = 0).  Variants that are the same model (e.g. the
 * file's own G) are simulated once.
 *
 * Verdicts: each simpler assumption (rigid < linear < approximate < exact)
 * is compared with the most detailed one available for the spline (exact,
 * else approximate, else linear): modes matched by MAC of the inertia mode
 * shapes (by order when shapes are missing), the most shifted mode, and the
 * largest peak-torque difference over the spline and the model's torque
 * sensors.  Only modes up to band_hz (default: the Nyquist frequency of the
 * output, 1/(2 dt_out)) are judged.  A shift above shift_tol, a mode of the
 * band that disappears, or a torque difference above torque_tol condemns
 * the simplification. */
#ifndef DT_COMPARE_H
#define DT_COMPARE_H

#include <stdio.h>

#include "../core/dt_error.h"

enum { DT_G_RIGID_A = 0, DT_G_LINEAR_A = 1, DT_G_APPROX_A = 2, DT_G_EXACT_A = 3, DT_NASSUME = 4 };

/* Assumption name ("rigid", "linear", "approximate", "exact") and lookup (-1 if none). */
const char *dt_compare_assume_name(int a);
int dt_compare_assume_parse(const char *s);

typedef struct dtCompareOptions {
  int nassume;             /* assumptions to run, 0: all four */
  int assume[DT_NASSUME];  /* DT_G_*_A, in any order (reported from simplest to exact) */
  const char *const *sets; /* overrides "path=value" applied to the model first */
  int nsets;
  const char *const *data_path; /* directories table files may come from (dt_doc_add_data_path) */
  int ndata;
  double t_end;       /* > 0: instead of the model's simulation.t_end [s] */
  double steady_from; /* start of the steady window [s]; NAN or < 0: t_end / 2 */
  double shift_tol;   /* mode shift that condemns a simplification [%]; 0: 5 */
  double torque_tol;  /* peak-torque difference that condemns it [%]; 0: 10 */
  double band_hz;     /* modes judged: f <= band_hz; 0: the output's Nyquist frequency
                              1 / (2 dt_out) (a mode above it cannot show in the output) */
  FILE *progress;     /* if not NULL: one line per simulation (stderr in the CLI) */
} dtCompareOptions;

/* Steady-window statistics of one signal. */
typedef struct dtCmpStats {
  double mean, rms, min, max;
  double peak; /* max |x| */
  double p2p;  /* max - min */
} dtCmpStats;

/* One distinct simulation (shared by the variants that are the same model). */
typedef struct dtCmpRun {
  int *G;                             /* per spline: its assumption in this run (DT_G_*_A) */
  int status;                         /* 0 ok; DT_ERR_INPUT (does not compile), DT_ERR_SOLVER, ... */
  char error[1200];                   /* why it failed */
  int ncol;                           /* sensors = model's, then per spline torque and contact */
  long nrow;                          /* samples (time in column 0 of v) */
  double *v;                          /* nrow x (1 + ncol), row major (owned) */
  long steady0;                       /* first steady row */
  dtCmpStats *st;                     /* per sensor column */
  double *c_min, *c_max;              /* per spline: least / most teeth in contact (steady) */
  double *c_partial, *c_sep, *c_full; /* per spline: shares of steady samples (sum 1) */
  long steps;                         /* integrator steps */
  double wall_s;                      /* wall time of the simulation [s] */
  int modes_status;                   /* 0 ok; else the error below */
  char modes_error[600];
  int nfreq;     /* elastic (non-rigid-body) modes, ascending */
  double *freq;  /* [Hz] */
  double *zeta;  /* damping ratios (NAN unknown) */
  int *govern;   /* element governing each mode (-1 unknown) */
  double *shape; /* nfreq x ninertia (NULL for modes without a shape: row of NANs) */
} dtCmpRun;

/* One spline under one assumption. */
typedef struct dtCmpVariant {
  int assume;  /* DT_G_*_A */
  int skipped; /* 1: not run (why says why) */
  char why[1200];
  int run;    /* index into dtCompare.run (-1 when skipped) */
  int *match; /* per mode of the reference variant: this variant's mode (-1 none) */
} dtCmpVariant;

/* A simpler assumption against the reference. */
typedef struct dtCmpVerdict {
  int assume, against; /* DT_G_*_A */
  int mode;            /* most shifted mode, 0-based in the reference (-1: none matched) */
  double f_ref, f_var; /* its frequencies [Hz] */
  double shift_pct;    /* (f_var - f_ref) / f_ref * 100 */
  int removed;         /* reference modes in the band without a match (a rigid link
                              removes one): condemns the simplification */
  int removed_mode;    /* the lowest of them, 0-based (-1 none) */
  int above_band;      /* reference modes above band_hz (not judged) */
  char torque[160];    /* where the largest peak-torque difference is ("sp1 torque", sensor) */
  double torque_pct;   /* (peak_var - peak_ref) / peak_ref * 100 */
  int compliant;       /* 1: the simplification is condemned */
  int have_modes;      /* 0: frequency part unavailable (modes failed) */
  char text[1000];     /* the verdict line */
} dtCmpVerdict;

typedef struct dtCmpSpline {
  char *name;
  int elem;                    /* element index in the models */
  int teeth;                   /* n */
  int G_file;                  /* assumption in the file (DT_G_*_A) */
  int sample;                  /* spacing_errors: sample (exact impossible) */
  int col_torque, col_contact; /* its sensor columns */
  int nvar;
  dtCmpVariant var[DT_NASSUME]; /* in ascending detail (rigid .. exact) */
  int ref;                      /* index into var of the reference (-1: none) */
  int nverdict;
  dtCmpVerdict verdict[DT_NASSUME];
  char summary[1000]; /* the verdict line of the spline (the simplest assumption's) */
} dtCmpSpline;

typedef struct dtCompare {
  char *model; /* model file */
  double t_end, steady_from;
  double shift_tol, torque_tol;
  double band_hz; /* modes above it are reported, not judged [Hz] */
  int ninertia;
  char **inertia; /* inertia names */
  int nelem;
  char **elem;             /* element names (mode governors) */
  int ncol, nsensor_model; /* sensor columns; the first nsensor_model are the model's */
  char **col;              /* column names (the added ones: "sp1.torque", "sp1.teeth_in_contact") */
  char **col_unit;         /* their units */
  int *col_torque;         /* 1: a torque column (used in verdicts) */
  int nspline;
  dtCmpSpline *sp;
  int nrun;
  dtCmpRun *run;
  int nfail; /* runs whose simulation failed */
} dtCompare;

/* Run the comparison of the model file at path.  0, or DT_ERR_INPUT (model
 * invalid, no spline joint, bad options) with err filled; variants whose
 * simulation or modes fail are kept with their error (c->nfail counts the
 * failed simulations).  Free with dt_compare_free (also after an error). */
int dt_compare_run(const char *path, const dtCompareOptions *o, dtCompare *c, dtError *err);
void dt_compare_free(dtCompare *c);

/* Tables and verdicts as text. */
void dt_compare_print(const dtCompare *c, FILE *f);
/* JSON report, written to a temporary file and renamed (no partial file).
 * 0 or DT_ERR_IO. */
int dt_compare_write_json(const dtCompare *c, const char *path, dtError *err);
/* PNG plots into dir (created if missing): per spline and sensor the
 * variants' time traces (SPLINE_time_SENSOR.png) and amplitude spectra of
 * the steady window (SPLINE_spectrum_SENSOR.png).  *nfiles (if not NULL)
 * receives how many were written.  0 or DT_ERR_IO. */
int dt_compare_plot(const dtCompare *c, const char *dir, int *nfiles, dtError *err);

/* ---- building blocks (tests) ---- */

/* Match the modes of b to those of a (fa: na frequencies, sa: na x nin
 * shapes or NULL; likewise b): match[i] = mode of b for mode i of a, or -1.
 * By MAC (greedy, the highest MAC first; pairs below 0.1 never) when both have shapes,
 * otherwise by order. */
void dt_compare_match_modes(int na, const double *fa, const double *sa, int nb, const double *fb,
                            const double *sb, int nin, int *match);
/* One-sided amplitude spectrum of x[0..n) sampled at dt: the last power of
 * two of samples, mean removed, Hann window.  Fills *nf bins of f [Hz] and
 * amp (same unit as x), malloc'd (caller frees both).  0 or DT_ERR_MEMORY /
 * DT_ERR_INPUT (fewer than 8 samples). */
int dt_compare_spectrum(const double *x, long n, long stride, double dt, double **f, double **amp, long *nf,
                        dtError *err);

#endif
