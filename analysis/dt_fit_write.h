/* dtsim: writers of a parameter fit (analysis/dt_fit.h) as `dtsim fit`
 * shows them: the report, the JSON document (a contract: keys are added,
 * never renamed or removed) and the fitted model.  Files are written whole
 * or not at all. */
#ifndef DT_FIT_WRITE_H
#define DT_FIT_WRITE_H

#include <stdio.h>

#include "../core/dt_node.h"
#include "dt_fit.h"
#include "dt_fit_profile.h"

/* What the writers report on (nothing owned; all must outlive the call). */
typedef struct dtFitReport {
  const char *model;      /* model file as given (shown, and "model" in the JSON) */
  const char *data;       /* recording file as given */
  const char *fitted;     /* where the fitted model was written */
  const dtRecording *rec; /* the recording */
  long i0, i1;            /* rows of rec in the objective, [i0, i1) */
  int nfree;              /* fitted parameters */
  const dtFitParam *par;  /* nfree parameters, start values and bounds */
  const dtFitResult *res; /* the result of dt_fit_run */
  const dtFitIdent *ident; /* profiles and combinations (dt_fit_identify; NULL: none) */
} dtFitReport;

/* Print the report on out: recording and residual count, noise sigma per
 * channel (in the channel's unit), offsets, per parameter start, estimate,
 * standard error and relative error (SI), how the standard errors were made
 * honest, with ident the profile intervals and combinations, correlations, per-channel NRMSE
 * and fit %, log-likelihood, AIC, BIC, chi2/(N-k), the minimiser's outcome,
 * simulations and wall time [s].  0, or DT_ERR_IO when writing to out fails. */
int dt_fit_print(const dtFitReport *r, FILE *out, dtError *err);

/* Write the JSON document {"model", "data", "noise_rms", "parameters":
 * [{"path", "start", "estimate", "se", "at_bound"}], "correlation",
 * "nrmse_start", "nrmse", "fit_percent", "loglik_start", "loglik", "aic",
 * "bic", "aic_start", "bic_start", "n_obs", "k", "minpack_info",
 * "simulations", "wall_s", "fitted_model"} and a newline to path; null
 * where a value is not finite.  Extensions: "uncertainty", per parameter
 * "se_white", "factor", "uncertainty_method", and with ident
 * "determination" and "combinations" (dt_fit_json_ident).  0, DT_ERR_IO ("cannot write 'PATH':
 * reason") or DT_ERR_MEMORY. */
int dt_fit_write_json(const dtFitReport *r, const char *path, dtError *err);

/* Write doc (not modified) with the nfree fitted values theta (physical,
 * SI; par[k].path gives where) as YAML that `dtsim run` accepts, the user's
 * comments kept, to path; a key the file leaves at its default is added.
 * 0 or the error (DT_ERR_IO, DT_ERR_MEMORY, or DT_ERR_INPUT when a path
 * cannot be set in doc). */
int dt_fit_write_fitted(const dtDoc *doc, int nfree, const dtFitParam *par, const double *theta,
                        const char *path, dtError *err);

#endif
