/* dtsim: tolerance studies.  Parameters with distributions (by `--set`
 * path), per-tooth random spacing errors of splines redrawn per sample,
 * sampled by Monte Carlo, Latin hypercube or a Sobol sequence (optionally
 * in Saltelli's scheme for variance-based indices), each sample simulated on
 * clones of the compiled load cases with its parameters set through handles
 * (the model's checks and the study's metrics, analysis/dt_check.h), one CSV
 * row per sample appended and flushed as it finishes (resumable), and a
 * summary: statistics, pass rates, Spearman rank correlations and Sobol
 * first-order and total indices with bootstrap confidence intervals.
 *
 * Reproducibility: the design (every uniform number of every sample) is made
 * on the calling thread from the seed before anything runs, and the spacing
 * errors of sample i come from a generator seeded by (seed, i, factor), so a
 * sample's inputs do not depend on the threads, the ranks or the order in
 * which samples finish; the final file is sorted by sample. */
#ifndef DT_STUDY_H
#define DT_STUDY_H

#include <stdio.h>

#include "dt_check.h"

typedef enum { DT_DIST_UNIFORM = 1, DT_DIST_NORMAL, DT_DIST_TRUNCNORM, DT_DIST_GRID, DT_DIST_LIST } dtDist;
typedef enum { DT_SAMPLING_MC = 1, DT_SAMPLING_LHS, DT_SAMPLING_SOBOL } dtSampling;

typedef struct dtStudyParam {
  char path[256];          /* parameter path ("m1.k") */
  int dist;                /* dtDist */
  double mean, sd, lo, hi; /* uniform [lo, hi]; normal (mean, sd); truncated: and [lo, hi] */
  int nval;
  double *val; /* grid (nval points lo..hi) / list values (SI) */
  int line, column;
} dtStudyParam;

/* Random spacing errors of one spline, redrawn per sample: per tooth
 * e_i ~ N(0, sigma) or U(-tol, tol); the model gets beta_i = e_i - min e
 * (spacing errors are relative to the first tooth to engage). */
typedef struct dtStudyPattern {
  char elem[128];
  int teeth;
  int uniform;  /* 1: U(-tol, tol), 0: N(0, sigma) */
  double width; /* sigma or tol [rad] */
  int line, column;
} dtStudyPattern;

typedef struct dtStudy {
  char file[512];  /* study file */
  char model[512]; /* model file */
  long nbase;      /* samples asked for (Saltelli: base samples) */
  unsigned long seed;
  int sampling; /* dtSampling */
  int saltelli; /* 1: Sobol indices; rows = nbase (nfactor + 2) */
  int nboot;    /* bootstrap resamples of the confidence intervals */
  int np;
  dtStudyParam *par;
  int npat;
  dtStudyPattern *pat;
  int nfactor; /* np + npat */
  int ndim;    /* uniforms per design row: nfactor, twice that with Saltelli */
  double *U;   /* nbase x ndim uniforms in (0, 1) */
  long nrow;   /* samples to run */
  /* the simulation: checks and metrics of the compiled load cases */
  dtChecks ck;
  /* the parameter vector of a sample: np values, then every pattern's teeth */
  int nin;
  char **in_path;
  /* columns of the results file after sample,status: inputs, results, verdicts */
  int ncol;
  char **col;
  char header[600]; /* "# dtsim study ..." first line: what --resume compares */
} dtStudy;

/* Read the study file against the model (parameters resolved on the
 * compiled model, patterns on splines, the model's checks and the study's
 * metrics prepared), then make the design.  0 or DT_ERR_INPUT with
 * file:line:column; free with dt_study_free (also after an error). */
int dt_study_load(const char *model_path, const char *study_path, dtStudy *s, dtError *err);
/* The same, table files also allowed from the ndata directories of
 * data_path (--data-path, as dt_model_load_paths). */
int dt_study_load_paths(const char *model_path, const char *study_path, const char *const *data_path,
                        int ndata, dtStudy *s, dtError *err);
void dt_study_free(dtStudy *s);

/* The value of factor f (0 .. np + npat - 1) in a results row: the
 * parameter, or a spline pattern's largest beta (what Spearman's rho and the
 * scatter plot use for a pattern).  In dt_study_sens.c. */
double dt_study_factor_value(const dtStudy *s, const double *row, int f);

/* ---- design (dt_study_design.c) ---- */
/* Make s->U from the seed (called by dt_study_load). 0 or DT_ERR_MEMORY / INPUT. */
int dt_study_design(dtStudy *s, dtError *err);
/* The parameter vector of row i (s->nin values) into theta. */
void dt_study_inputs(const dtStudy *s, long i, double *theta);
/* Quasi-random and random designs on their own (tests): n x d uniforms. */
int dt_design_matrix(int sampling, long n, int d, unsigned long seed, double *U, dtError *err);
/* A value of parameter p at the uniform u (inverse CDF). */
double dt_study_quantile(const dtStudyParam *p, double u);
/* The probability of N(mean, sd) on [lo, hi] of a truncated normal (0 when
 * it underflows: an interval some 38 sd or more from the mean). */
double dt_study_truncnorm_mass(const dtStudyParam *p);
/* A seed for stream (a, b, c) of seed (splitmix64). */
unsigned long dt_study_stream(unsigned long seed, unsigned long a, unsigned long b, unsigned long c);

/* ---- running (dt_study_run.c) ---- */
typedef struct dtStudyRunOptions {
  int nthreads;
  int resume; /* 1: keep the rows of an existing results file, run the rest */
  /* progress after every finished sample (may be NULL): done of total, elapsed [s] */
  void (*progress)(void *ctx, long done, long total, double elapsed_s);
  void *progress_ctx;
  int (*cancel)(void *ctx); /* polled between samples: non-zero stops (rows so far kept) */
  void *cancel_ctx;
} dtStudyRunOptions;

/* The rows of a study: one text line and its numbers per sample. */
typedef struct dtStudyRows {
  long n;      /* = s->nrow */
  char **line; /* per sample: its CSV line without newline (NULL: not run) */
  double *v;   /* n x s->ncol values (NAN: empty) */
  int *status; /* per sample: 0 ok, 1 failed, -1 not run */
  long ndone, nfailed;
  long nkept;           /* rows found in the results file by --resume (not run again) */
  int stopped;          /* 1: cancelled before every sample ran */
  double wall_s, sim_s; /* wall time of the run, summed time inside the samples [s] */
} dtStudyRows;

/* Run every sample not yet in path (appended and flushed per sample), then
 * rewrite path sorted by sample.  0, DT_ERR_INPUT (--resume on a file of
 * another study), DT_ERR_IO; failed samples are rows with their error. */
int dt_study_run(const dtStudy *s, const char *path, const dtStudyRunOptions *o, dtStudyRows *rows,
                 dtError *err);
void dt_study_rows_free(dtStudyRows *r);
/* One sample on the calling thread: its CSV line (malloc'd; NULL: out of
 * memory) and wall time. */
char *dt_study_sample(const dtStudy *s, long i, double *wall_s);
/* The building blocks of dt_study_run, for MPI's rank 0 (analysis/dt_study_mpi.c):
 * open path (resuming: the rows found go into rows, a torn last line is cut),
 * hand out the samples not yet run (-1: none left or cancelled), record a
 * finished line (appended, flushed; takes line), and finish (close; rewrite
 * path sorted unless cancelled).  next and done are thread-safe. */
typedef struct dtStudyExec dtStudyExec;
dtStudyExec *dt_study_exec_new(const dtStudy *s, const char *path, const dtStudyRunOptions *o,
                               dtStudyRows *rows, dtError *err);
long dt_study_exec_next(dtStudyExec *x);
void dt_study_exec_done(dtStudyExec *x, long i, char *line, double wall_s);
void *dt_study_exec_work(void *x); /* a thread's loop: next, sample, done */
int dt_study_exec_finish(dtStudyExec *x, dtError *err);
/* The file under them. */
FILE *dt_study_open(const dtStudy *s, const char *path, int resume, dtStudyRows *rows, dtError *err);
int dt_study_record(const dtStudy *s, FILE *f, dtStudyRows *rows, long i, char *line, dtError *err);
int dt_study_finish(const dtStudy *s, FILE *f, const char *path, dtStudyRows *rows, dtError *err);

/* ---- summary (dt_study_sens.c) ---- */
typedef struct dtStudyStat {
  char name[300];
  long n; /* samples with a value */
  double mean, sd, min, max, p5, p50, p95, p99;
  int is_check; /* 1: a check with a limit */
  long npass, nfail, nerror;
  double limit;
  int sense;
} dtStudyStat;

typedef struct dtSensIndex {
  double rho;                        /* Spearman rank correlation */
  double s1, st;                     /* Sobol first-order and total indices (NAN without Saltelli) */
  double s1_lo, s1_hi, st_lo, st_hi; /* bootstrap 95 % intervals */
} dtSensIndex;

typedef struct dtStudySummary {
  int nmetric;
  dtStudyStat *st; /* per result of the checks (metrics and checks) */
  int nfactor;
  char **factor;   /* parameter paths, then "SPLINE.spacing_errors" */
  dtSensIndex *ix; /* nmetric x nfactor */
  long nrow, nok, nfailed;
  int saltelli;
  long nbase_used; /* Saltelli groups with every row ok */
} dtStudySummary;

int dt_study_summarize(const dtStudy *s, const dtStudyRows *rows, dtStudySummary *sum, dtError *err);
void dt_study_summary_free(dtStudySummary *sum);

/* Sobol indices from Saltelli rows: f[j (d + 2) + k], k = 0 (A), 1 (B),
 * 2 + i (A with column i from B); NAN marks a failed row (its group is
 * dropped).  s1, st, and the 95 % bootstrap intervals (nboot resamples,
 * seed) into ix[0..d).  Returns the groups used. */
long dt_sobol_indices(const double *f, long nbase, int d, int nboot, unsigned long seed, dtSensIndex *ix);

/* ---- writers (dt_study_write.c, dt_study_plot.c) ---- */
void dt_study_print(const dtStudy *s, const dtStudySummary *sum, FILE *f);
int dt_study_write_json(const dtStudy *s, const dtStudySummary *sum, const char *path, dtError *err);
/* Histograms with limits, metric-vs-parameter scatter and a tornado of
 * sensitivities per metric into dir (created).  *nfiles: PNGs written. */
int dt_study_plot(const dtStudy *s, const dtStudyRows *rows, const dtStudySummary *sum, const char *dir,
                  int *nfiles, dtError *err);

#endif
