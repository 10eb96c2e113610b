/* dtsim sweep: stepped-sine forced response at periodic steady state
 * (analysis/dt_sweep.h); the table, CSV, JSON and figures are written by
 * analysis/dt_sweep_write.h. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "../core/dt_file_write.h"
#include "../analysis/dt_sweep_write.h"
#include "../models/dt_loader.h"
#include "commands.h"

enum {
  O_EXCITE,
  O_FREQ,
  O_POINTS,
  O_AMP,
  O_UPDOWN,
  O_LOG,
  O_HARM,
  O_THREADS,
  O_TOL,
  O_MAXP,
  O_CHUNK,
  O_SAMPLES,
  O_RTOL,
  O_ATOL,
  O_START,
  O_ORDER,
  O_OUT,
  O_JSON,
  O_PLOT,
  O_SET,
  O_DATAPATH, O_N
};

static const dtArgOpt sweep_opts[O_N] = {
    [O_EXCITE] = {"excite", 0, DT_ARG_STRING, "INERTIA", NULL, "the inertia that receives A cos(2 pi f t)",
                  .required = 1},
    [O_FREQ] = {"freq", 0, DT_ARG_STRING, "F0:F1", "Hz", "frequency range, 0 < F0 < F1", .required = 1},
    [O_POINTS] = {"points", 0, DT_ARG_INT, "N", NULL, "frequencies in the range (linear; --log: geometric)",
                  .required = 1, .lo = 2, .hi = 1000000},
    [O_AMP] =
        {"amp", 0, DT_ARG_NUMBER, "A", "N.m",
         "excitation amplitude (default: 10 % of the largest mean load, else 1 N.m; the output says which)",
         .lo_rule = DT_ARG_GT},
    [O_UPDOWN] =
        {"up-down", 0, DT_ARG_FLAG, NULL, NULL,
         "continuation up then down, in order, each point from the previous orbit: jumps and hysteresis "
         "show as different up / down branches (one thread)"},
    [O_LOG] = {"log", 0, DT_ARG_FLAG, NULL, NULL, "geometric frequency spacing"},
    [O_HARM] = {"harmonics", 0, DT_ARG_INT, "H", NULL,
                "harmonics 1..H per sensor in the outputs (default 3; at most samples/2-1)", .lo = 1,
                .hi = 1000},
    [O_THREADS] = {"threads", 0, DT_ARG_INT, "T", NULL,
                   "threads for independent frequencies (default 2); results do not depend on it", .lo = 1,
                   .hi = 64},
    [O_TOL] =
        {"tol", 0, DT_ARG_NUMBER, "X", NULL,
         "periodic when the last period matches the one before within X times each sensor's peak-to-peak "
         "(default 1e-4)",
         .lo_rule = DT_ARG_GT},
    [O_MAXP] = {"max-periods", 0, DT_ARG_INT, "P", NULL,
                "periods per frequency before the point is flagged converged = 0 (default 1000)", .lo = 2,
                .hi = 100000000},
    [O_CHUNK] = {"chunk", 0, DT_ARG_INT, "P", NULL,
                 "periods simulated per integration run between periodicity checks (default 4)", .lo = 2,
                 .hi = 1000000},
    [O_SAMPLES] = {"samples", 0, DT_ARG_INT, "S", NULL,
                   "samples per period for the periodicity test and the DFT of the harmonics (default 64)",
                   .lo = 8, .hi = 100000},
    [O_RTOL] = {"rtol", 0, DT_ARG_NUMBER, "X", NULL,
                "relative tolerance (default: the model's, tightened to at most 1e-10)",
                .lo_rule = DT_ARG_GT},
    [O_ATOL] = {"atol", 0, DT_ARG_NUMBER, "X", NULL,
                "absolute tolerance (default: the model's, scaled with rtol)", .lo_rule = DT_ARG_GT},
    [O_START] =
        {"start", 0, DT_ARG_STRING, "auto|op|initial", NULL,
         "start from the operating point (op), the model's initial state (initial) or the operating point "
         "where one exists (auto, the default)"},
    [O_ORDER] = {"order", 0, DT_ARG_NUMBER, "Q", NULL,
                 "excite at order Q of the excited inertia's angle (A cos(Q theta)), each point at the speed "
                 "2 pi f / Q of that inertia (the mean loads scaled to give it)",
                 .lo_rule = DT_ARG_GT},
    [O_OUT] =
        {"output", 'o', DT_ARG_STRING, "OUT.csv", NULL,
         "the CSV: a row per frequency, columns freq_hz, branch, converged, periods and per sensor <s>_mean, "
         "<s>_amp1..H, <s>_phase1, <s>_p2p"},
    [O_JSON] = {"json", 0, DT_ARG_STRING, "OUT.json", NULL,
                "every harmonic and phase, notes, the options used"},
    [O_PLOT] = {"plot", 0, DT_ARG_STRING, "DIR", NULL, "DIR/sweep_<sensor>.png per sensor; DIR is created"},
    [O_SET] = {"set", 0, DT_ARG_LIST, "PATH=VALUE", NULL, "override a model parameter (as for run)"},
    [O_DATAPATH] = DT_CLI_DATA_PATH_OPT,
};

const dtArgSpec dt_sweep_spec = {
    "sweep",
    "MODEL.yaml",
    "stepped-sine forced response at periodic steady state",
    "The loads at their means plus A cos(2 pi f t) on the excited inertia; at each frequency the model runs "
    "in chunks of whole periods until one period repeats the one before; from the last period, per sensor: "
    "mean, peak-to-peak, amplitude and phase of harmonics 1..H. A drive whose mean loads only accelerate the "
    "model has no periodic steady state: exit status 2.",
    sweep_opts,
    O_N};

/* --start: the dtSweepOptions value, -1 when not a choice. */
static int start_kind(const char *s) {
  if (!s || strcmp(s, "auto") == 0) return DT_SWEEP_START_AUTO;
  if (strcmp(s, "op") == 0) return DT_SWEEP_START_OP;
  if (strcmp(s, "initial") == 0) return DT_SWEEP_START_INITIAL;
  return -1;
}

/* The options of the sweep from the parsed arguments; 0 or 2 (message printed). */
static int sweep_options(dtArgs *a, dtSweepOptions *o) {
  const dtArgVal *v = a->v;
  double f[2];
  *o = (dtSweepOptions){.threads = 2,
                        .points = v[O_POINTS].i,
                        .amp = v[O_AMP].num,
                        .up_down = v[O_UPDOWN].set > 0,
                        .log_spacing = v[O_LOG].set > 0,
                        .harmonics = v[O_HARM].i,
                        .tol = v[O_TOL].num,
                        .max_periods = v[O_MAXP].i,
                        .chunk = v[O_CHUNK].i,
                        .samples = v[O_SAMPLES].i,
                        .rtol = v[O_RTOL].num,
                        .atol = v[O_ATOL].num,
                        .start = start_kind(v[O_START].str)};
  if (v[O_THREADS].set) o->threads = v[O_THREADS].i;
  if (v[O_ORDER].set) o->order = v[O_ORDER].num;
  if (dt_args_range(a, O_FREQ, 2, f)) {
    fprintf(stderr, "dtsim sweep: --freq expects F0:F1 in Hz (e.g. 20:400), got '%s'\n", v[O_FREQ].str);
    return 2;
  }
  if (!(f[0] > 0 && f[1] > f[0])) {
    fprintf(stderr, "dtsim sweep: --freq %s: need 0 < F0 < F1 [Hz]\n", v[O_FREQ].str);
    return 2;
  }
  o->f0 = f[0];
  o->f1 = f[1];
  if (o->start < 0) {
    fprintf(stderr, "dtsim sweep: --start must be auto, op or initial, got '%s'\n", v[O_START].str);
    return 2;
  }
  return 0;
}

/* Outputs checked before the (long) sweep: 0 or 4 (message printed). */
static int outputs_ok(const char *csv, const char *json, const char *plot) {
  dtError err;
  const char *files[2] = {csv, json};
  for (int i = 0; i < 2; i++)
    if (files[i] && dt_file_check(files[i], &err)) {
      fprintf(stderr, "dtsim sweep: %s\n", err.msg);
      return 4;
    }
  if (!plot) return 0;
  struct stat st;
  if (stat(plot, &st) != 0 && mkdir(plot, 0777) != 0) {
    fprintf(stderr, "dtsim sweep: cannot create plot directory '%s': %s\n", plot, strerror(errno));
    return 4;
  }
  if (stat(plot, &st) != 0 || !S_ISDIR(st.st_mode) || access(plot, W_OK) != 0) {
    fprintf(stderr, "dtsim sweep: cannot write into plot directory '%s'\n", plot);
    return 4;
  }
  return 0;
}

/* Outputs after the sweep: 0 or 4 (messages printed). */
static int write_outputs(const dtArgs *a, const dtModel *m, const dtSweepResult *r, const dtSweepOptions *o) {
  const char *model = a->pos, *csv = a->v[O_OUT].str, *json = a->v[O_JSON].str, *plot = a->v[O_PLOT].str;
  dtError err;
  int status = 0;
  dt_error_clear(&err);
  if (dt_sweep_print(m, r, model, o->excite, o, stdout, &err)) status = 4;
  fflush(stdout);
  int nc = 0;
  for (int i = 0; i < r->npts; i++) nc += !r->converged[i];
  if (nc)
    fprintf(stderr,
            "dtsim sweep: warning: %d of %d points not periodic within the tolerance after "
            "%d periods (flagged converged=0); try --max-periods or --tol\n",
            nc, r->npts, r->opt.max_periods);
  if (r->start_note[0]) fprintf(stderr, "dtsim sweep: note: %s\n", r->start_note);
  if (r->time_note[0]) fprintf(stderr, "dtsim sweep: note: %s\n", r->time_note);
  if (status) fprintf(stderr, "dtsim sweep: %s\n", err.msg);
  if (csv && dt_sweep_write_csv(csv, m, r, &err)) {
    fprintf(stderr, "dtsim sweep: %s\n", err.msg);
    status = 4;
  }
  if (json && dt_sweep_write_json(json, model, m, r, o->excite, o, &err)) {
    fprintf(stderr, "dtsim sweep: %s\n", err.msg);
    status = 4;
  }
  if (plot && dt_sweep_plot(plot, m, r, m->name && m->name[0] ? m->name : model, o->excite, stderr, &err)) {
    dt_cli_report(&err);
    status = status ? status : 4;
  }
  return status;
}

int dt_cmd_sweep(int argc, char **argv) {
  dtArgs a;
  dtSweepOptions o;
  dtModel *m = NULL;
  dtSweepResult r = {0};
  dtError err;
  dt_error_clear(&err);
  int status = dt_args_parse(&dt_sweep_spec, argc, argv, &a);
  if (status || (status = sweep_options(&a, &o))) goto done;
  dtCliDataPath dp;
  if ((status = dt_cli_data_paths(&dp, "sweep", a.v[O_DATAPATH].items, a.v[O_DATAPATH].nitems))) goto done;
  m = dt_model_load_paths(a.pos, a.v[O_SET].items, a.v[O_SET].nitems, dp.dir, dp.n, &err);
  if (!m) {
    status = dt_cli_report(&err);
    goto done;
  }
  const char *excite = a.v[O_EXCITE].str;
  o.excite = dt_model_inertia(m, excite);
  if (o.excite < 0) {
    status = dt_cli_no_inertia("sweep", "--excite", m, excite);
    goto done;
  }
  if ((status = outputs_ok(a.v[O_OUT].str, a.v[O_JSON].str, a.v[O_PLOT].str))) goto done;
  if (dt_sweep(m, &o, &r, &err)) {
    status = dt_cli_report(&err);
    goto done;
  }
  status = write_outputs(&a, m, &r, &o);
done:
  dt_sweep_free(&r);
  dt_model_free(m);
  dt_args_free(&a);
  return status == DT_ARGS_HELP ? 0 : status;
}
