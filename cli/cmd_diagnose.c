/* dtsim diagnose: locate and explain the mismatch between a model and a
 * recording (analysis/dt_diagnose.h): noise test, localisation, hypotheses
 * fitted and ranked by BIC gain with held-out validation, verdict, JSON,
 * augmented model and report plots. */
#include <stdio.h>

#include "../analysis/dt_diagnose.h"
#include "../models/dt_loader.h"
#include "commands.h"

enum {
  O_DATA,
  O_VALIDATE,
  O_JSON,
  O_REPORT,
  O_OUT,
  O_FREE,
  O_SET,
  O_THREADS,
  O_BUDGET,
  O_MAXFITS,
  O_QUIET,
  O_VERBOSE,
  O_DATAPATH, O_N
};

static const dtArgOpt diag_opts[O_N] = {
    [O_DATA] = {"data", 0, DT_ARG_STRING, "REC.csv", NULL, "the recording (as for fit)", .required = 1},
    [O_VALIDATE] = {"validate", 0, DT_ARG_STRING, "REC2.csv", NULL,
                    "a second recording for the held-out validation (default: the last 25 % of REC.csv)"},
    [O_JSON] = {"json", 0, DT_ARG_STRING, "OUT.json", NULL,
                "noise, fit before, ranked hypotheses, verdict and augmented model as JSON"},
    [O_REPORT] = {"report", 0, DT_ARG_STRING, "DIR", NULL,
                  "PNG plots in DIR: measured vs simulated before and after per channel, residual spectra, "
                  "localisation evidence"},
    [O_OUT] =
        {"output", 'o', DT_ARG_STRING, "AUGMENTED.yaml", NULL,
         "the model with the verdict's effect added, runnable (default: MODEL.diagnosed.yaml beside the "
         "JSON, else in the working directory)"},
    [O_FREE] = {"free", 0, DT_ARG_LIST, "PATH[,PATH...]", NULL,
                "parameters fitted with every hypothesis and with the nominal model (e.g. a drag that is "
                "uncertain anyway)",
                .split = 1},
    [O_SET] = {"set", 0, DT_ARG_LIST, "PATH=VALUE", NULL, "override a model parameter (as for run)"},
    [O_THREADS] = {"threads", 0, DT_ARG_INT, "N", NULL,
                   "one pool of N simulation threads shared by the fits (default 2, at most 64)",
                   .lo_rule = DT_ARG_GE, .lo = 1},
    [O_BUDGET] = {"budget", 0, DT_ARG_NUMBER, "SECONDS", "s",
                  "time budget in CPU seconds per thread (default 50): candidates not fitted by then are "
                  "reported as not tried",
                  .lo_rule = DT_ARG_GT},
    [O_MAXFITS] = {"max-fits", 0, DT_ARG_INT, "N", NULL,
                   "hypotheses fitted at most, best screened first (default 3, at most 1000)",
                   .lo_rule = DT_ARG_GE, .lo = 1},
    [O_QUIET] = {"quiet", 0, DT_ARG_FLAG, NULL, NULL, "no progress messages on standard error"},
    [O_VERBOSE] = {"verbose", 0, DT_ARG_FLAG, NULL, NULL,
                   "also the intermediate steps (starts, grids) on standard error", .alt = 1},
    [O_DATAPATH] = DT_CLI_DATA_PATH_OPT,
};

const dtArgSpec dt_diagnose_spec = {
    "diagnose",
    "MODEL.yaml",
    "locate the model/recording mismatch, fit and rank hypotheses, write the augmented model",
    "Residuals and noise floor per channel, a noise test, localisation in time, frequency, state and "
    "network; the best candidates of the catalogue (spline_clearance, mesh_backlash, "
    "mesh_stiffness_variation, coulomb_friction, missing_compliance, excitation_harmonic, recalibrate) are "
    "added to the model, fitted, and compared by BIC gain (accepted at >= 10) and on held-out data.",
    diag_opts,
    O_N};

int dt_cmd_diagnose(int argc, char **argv) {
  dtArgs a;
  dtDoc *doc = NULL;
  dtError err;
  dt_error_clear(&err);
  int status = dt_args_parse(&dt_diagnose_spec, argc, argv, &a);
  if (status) goto done;
  const dtArgVal *v = a.v;
  dtDiagOptions o = {.nthreads = 2,
                     .out = stdout,
                     .log = v[O_QUIET].set ? NULL : stderr,
                     .model_path = a.pos,
                     .data_path = v[O_DATA].str,
                     .validate_path = v[O_VALIDATE].str,
                     .json_path = v[O_JSON].str,
                     .report_dir = v[O_REPORT].str,
                     .augmented_path = v[O_OUT].str,
                     .free_paths = v[O_FREE].items,
                     .nfree = v[O_FREE].nitems,
                     .budget_s = v[O_BUDGET].num,
                     .verbose = v[O_VERBOSE].set > 0};
  if (v[O_THREADS].set) o.nthreads = v[O_THREADS].i < 64 ? v[O_THREADS].i : 64;
  if (v[O_MAXFITS].set) o.max_fits = v[O_MAXFITS].i < 1000 ? v[O_MAXFITS].i : 1000;
  dtCliDataPath dp;
  if ((status = dt_cli_data_paths(&dp, "diagnose", v[O_DATAPATH].items, v[O_DATAPATH].nitems))) goto done;
  doc = dt_doc_load_paths(a.pos, dp.dir, dp.n, &err);
  if (!doc || dt_doc_apply_sets(doc, v[O_SET].items, v[O_SET].nitems, &err)) {
    status = dt_cli_report(&err);
    goto done;
  }
  if (dt_diagnose(doc, &o, &err)) status = dt_cli_report(&err);
done:
  dt_doc_free(doc);
  dt_args_free(&a);
  return status == DT_ARGS_HELP ? 0 : status;
}
