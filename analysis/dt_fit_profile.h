/* dtsim: what a recording determines about fitted parameters.
 *
 * Profile likelihood.  For parameter a, chi2_p(theta_a) = min over the
 * others of chi2; the 95 % interval is where chi2_p - chi2_min stays below
 * level * factor_a (level 3.84, the chi2(1) quantile; factor_a the honest
 * scale of dt_fit.h).  Each side of each parameter is a walk outwards from
 * the optimum in the internal variable x (dt_fit.h transforms): the first
 * point at the crossing the quadratic model predicts (the Schur complement
 * of the Fisher information H = J'J), the others re-optimised there from
 * the ridge H_oo^-1 H_oa (then the secant of the last two points) by
 * Gauss-Newton steps on a Jacobian that starts as the optimum's and is
 * updated by Broyden's rule with every evaluation (one simulation per
 * step, no finite differences); further points where the signed root
 * sqrt(dchi2) extrapolates the crossing, up to the end of the parameter's
 * range (log parameters: a factor 100 either way; bounded ones: their
 * bounds; angles: +-pi).  The crossing is interpolated in the signed root
 * (exact for a quadratic chi2).  A side that stays below the threshold to
 * the end of the range is open (the parameter is not determined there:
 * "any value above ... fits equally"); a closed interval wider than a
 * factor DT_PROFILE_SPAN (a positive parameter) bounds the parameter but
 * does not determine it either.  The walks run at once, each on
 * its own thread, their simulations on the caller's pool.
 *
 * Identifiable combinations.  In log coordinates u = ln theta (positive
 * parameters), the Fisher information J_u'J_u / factor has eigenvectors;
 * those whose 95 % half-width is below ln 1.5 span what the record
 * determines.  For a parameter the profile leaves undetermined, the
 * projection of its axis on that subspace is a determined log-linear
 * combination prod theta_i^e_i (exponents scaled so the largest is 1,
 * rounded to halves when within 0.08), named from the parameters' keys
 * and units ("backlash * alpha = 9.00e-05 rad"), with its interval from the
 * Fisher information in that direction, and confirmed when it stays
 * constant along the profile's ridge. */
#ifndef DT_FIT_PROFILE_H
#define DT_FIT_PROFILE_H

#include <stdio.h>

#include "dt_fit.h"

/* An objective: the weighted residual vectors (m values each; chi2 = the
 * sum of squares) at npt physical parameter vectors theta (npt x np, row
 * major).  Fills r[k] and sets ok[k] = 1 for each point evaluated (0: it
 * failed).  Called from several threads at once. */
typedef void (*dtResidualFn)(void *ctx, int npt, const double *theta, double *const *r, int *ok);

typedef struct dtProfileOptions {
  double level;         /* chi2 quantile (0: 3.8415, 95 % for one parameter) */
  const double *factor; /* per parameter: chi2 scale (honest uncertainty, dt_fit.h; NULL: 1) */
  int max_points;       /* per side (0: 6) */
  int max_iter;         /* Gauss-Newton steps of the others per point (0: 4) */
  double range_log;     /* half range of a log parameter [ln units] (0: ln 100) */
  int nthreads;         /* walks at once (0: every side of every parameter) */
  double cpu_until;     /* process CPU time [s] after which no walk starts a point (0: none) */
} dtProfileOptions;

#define DT_PROFILE_SPAN 3.0 /* a closed interval wider than this factor gives bounds, not an estimate */

typedef struct dtProfile {
  int param;                 /* index into the parameters */
  int npt;                   /* points, ascending in the parameter (the optimum among them) */
  double *value;             /* the parameter's physical value */
  double *chi2;              /* chi2 minimised over the others */
  double *theta;             /* npt x np: every parameter at each point (physical) */
  double threshold;          /* level * factor */
  double lo, hi;             /* interval ends (physical; NAN: open) */
  int lo_open, hi_open;      /* 1: below the threshold up to the end of the range walked */
  int lo_cut, hi_cut;        /* 1: that side stopped (points or time) before the end */
  double range_lo, range_hi; /* physical ends of the range */
  int determined;            /* both ends closed and hi/lo <= DT_PROFILE_SPAN (else only bounds) */
  long nevals;
} dtProfile;

typedef struct dtProfileSet {
  int np;             /* parameters of the objective */
  int nprof;          /* profiles */
  dtProfile *prof;    /* nprof */
  double chi2_opt;    /* at the optimum given */
  double chi2_min;    /* the best chi2 seen (optimum or a profile point) */
  double *theta_min;  /* where (np) */
  int improved;       /* 1: a profile point is better than the optimum by 0.1 of the smallest threshold */
  long nevals;        /* objective evaluations (simulations) */
  double cpu_s, wall; /* seconds */
} dtProfileSet;

/* Profiles of the parameters which[0..nwhich) (NULL: all np) of the
 * objective fn around the optimum theta (physical, np) with chi2 there;
 * jac (m x np, column major, in x) at the optimum, or NULL (then np + 1
 * evaluations make one); r0 the residual at the optimum or NULL.  Returns 0,
 * DT_ERR_MEMORY, or DT_ERR_SOLVER when the optimum cannot be evaluated.
 * Caller frees out with dt_profile_free. */
int dt_profile_run(dtResidualFn fn, void *ctx, long m, int np, const dtFitParam *par, const double *theta,
                   double chi2, const double *jac, const double *r0, const int *which, int nwhich,
                   const dtProfileOptions *o, dtProfileSet *out, dtError *err);
void dt_profile_free(dtProfileSet *s);
/* The profile of parameter a in s (NULL: not profiled). */
const dtProfile *dt_profile_of(const dtProfileSet *s, int a);

/* The objective of a fit: a model's recording residuals over rows [i0, i1)
 * (simulations on pool, or on nthreads threads without one). */
typedef struct dtProfileModel {
  const dtModel *model;
  const dtRecording *rec;
  const dtFitParam *par;
  int np;
  long i0, i1;
  double rtol, atol;
  dtSimPool *pool;
  int nthreads;
} dtProfileModel;
void dt_profile_model_fn(void *ctx, int npt, const double *theta, double *const *r, int *ok);

/* Profiles of every parameter of a fit (res with covariance: its Jacobian
 * and honest factors), its simulations as fo runs them. */
int dt_fit_profile(const dtModel *model, const dtRecording *rec, int np, const dtFitParam *par,
                   const dtFitResult *res, const dtFitOptions *fo, const dtProfileOptions *po,
                   dtProfileSet *out, dtError *err);

/* ------------------------------------------------------------ combinations */

#define DT_COMBO_MAXP 8
typedef struct dtCombination {
  char expr[256]; /* "backlash * alpha" */
  char unit[128]; /* "rad" */
  int nterm;
  int idx[DT_COMBO_MAXP];  /* parameters */
  double e[DT_COMBO_MAXP]; /* their exponents */
  double value, lo, hi;    /* the combination and its 95 % interval */
  double ridge_spread;     /* largest |ln change| along the profile ridge (NAN: no ridge) */
  int confirmed;           /* 1: constant along the ridge of the undetermined parameter's profile */
} dtCombination;

/* Combinations the record determines among parameters the profiles leave
 * undetermined (undetermined[a] = 1), names[a] and units[a] per parameter
 * (units may be NULL).  jac (m x np, in x) at theta; factor per parameter
 * (NULL: 1); ps (may be NULL) for the confirmation.  Returns how many were
 * written to out (at most max). */
int dt_fit_combinations(int np, const dtFitParam *par, const char *const *names, const char *const *units,
                        const double *theta, const double *jac, long m, const double *factor,
                        const int *undetermined, const dtProfileSet *ps, double level, dtCombination *out,
                        int max);

/* ------------------------------------------------------------ text */

/* One line per profiled parameter ("name = v: 95 % [lo, hi] (profile)" or
 * "not determined (any value above ... fits equally)"), then the
 * combinations; names[a] (NULL: the paths), units (may be NULL). */
void dt_profile_print(FILE *f, const dtProfileSet *s, const dtFitParam *par, const char *const *names,
                      const char *const *units, const double *theta, const dtCombination *cb, int ncb);
/* The words of an interval: "95 % [1.2e-4, 1.5e-4]", "not determined (any
 * value above 2.1e-4 rad fits equally)", ... into buf. */
const char *dt_profile_words(const dtProfile *p, const char *unit, char *buf, size_t size);

/* ------------------------------------------------------------ a fit's report */

/* Everything `dtsim fit --profile` says about what the record determines. */
typedef struct dtFitIdent {
  dtProfileSet ps;
  dtCombination cb[8];
  int ncb;
  char (*unit)[48]; /* np units (SI) */
} dtFitIdent;

/* Profiles of every parameter of the fit res (made with covariance) and
 * the combinations of those not determined.  Returns 0 or an error code. */
int dt_fit_identify(const dtModel *model, const dtRecording *rec, int np, const dtFitParam *par,
                    const dtFitResult *res, const dtFitOptions *fo, dtFitIdent *out, dtError *err);
void dt_fit_ident_free(dtFitIdent *id);
/* How the standard errors of res were made honest, in one or two lines. */
void dt_fit_print_uncertainty(FILE *f, const dtFitResult *res, const dtFitParam *par);
/* Profile intervals and combinations (what is determined first). */
void dt_fit_print_ident(FILE *f, const dtFitIdent *id, const dtFitParam *par, const dtFitResult *res);
/* Extensions of the fit JSON j: "uncertainty" (s2, what was applied), per
 * entry of j's "parameters" "se_white", "factor", "uncertainty_method" and,
 * with id, "determination" {determined, interval [lo, hi] (null: open),
 * method "profile"}; "combinations" [{expr, unit, value, interval}]. */
struct cJSON;
void dt_fit_json_ident(struct cJSON *j, const dtFitResult *res, const dtFitParam *par, const dtFitIdent *id);

#endif
