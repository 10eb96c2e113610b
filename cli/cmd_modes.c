/* dtsim modes: operating point under the mean loads, linearised natural
 * frequencies, damping ratios, mode shapes and strain-energy shares; with
 * --load-sweep the frequencies against the load scale.  The tables, JSON
 * and plots are written by analysis/dt_modes_write.h. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>

#include "../analysis/dt_modes_write.h"
#include "../models/dt_loader.h"
#include "commands.h"

enum { O_SCALE, O_SWEEP, O_JSON, O_PLOT, O_SET, O_SPEED, O_SHAPES, O_SOLVER, O_DATAPATH, O_N };

static const dtArgOpt modes_opts[O_N] = {
    [O_SCALE] = {"load-scale", 0, DT_ARG_NUMBER, "S", NULL, "every mean load times S (default 1)"},
    [O_SWEEP] =
        {"load-sweep", 0, DT_ARG_STRING, "A:B:STEP", NULL,
         "repeat for the load scales A, A+STEP, ..., B (at most 10000): per scale each spline's torque "
         "and teeth in contact and the frequencies; --plot adds DIR/load_sweep.png",
         .alt = 1},
    [O_JSON] = {"json", 0, DT_ARG_STRING, "OUT.json", NULL,
                "write operating point and modes (or the load sweep) as JSON"},
    [O_PLOT] = {"plot", 0, DT_ARG_STRING, "DIR", NULL,
                "write DIR/mode_shapes.png (the lowest six non-rigid modes); DIR is created"},
    [O_SET] = {"set", 0, DT_ARG_LIST, "PATH=VALUE", NULL, "override a model parameter (as for run)"},
    [O_SPEED] = {"speed", 0, DT_ARG_NUMBER, "W", "rad/s",
                 "speed of the initial inertia where no drag fixes it (default: the model's initial speed)"},
    [O_SHAPES] =
        {"shapes", 0, DT_ARG_INT, "K", NULL,
         "shapes and energy shares for the lowest K modes (default: all up to 500 coordinates, else 20)",
         .lo_rule = DT_ARG_GE, .lo = 1},
    [O_SOLVER] = {"solver", 0, DT_ARG_STRING, "auto|dense|banded", NULL,
                  "dense LAPACKE dsygv (auto: up to 1000 coordinates) or banded dsbgvx after reverse "
                  "Cuthill-McKee ordering"},
    [O_DATAPATH] = DT_CLI_DATA_PATH_OPT,
};

const dtArgSpec dt_modes_spec = {
    "modes",
    "MODEL.yaml",
    "operating point under the mean loads, natural frequencies, damping, mode shapes",
    "The operating point under the mean loads (times S), natural frequencies [Hz], damping ratios, mode "
    "shapes and the strain-energy share of every element in every mode.",
    modes_opts,
    O_N};

static int ensure_dir(const char *dir) {
  if (mkdir(dir, 0777) && errno != EEXIST) return -1;
  struct stat st;
  return stat(dir, &st) == 0 && S_ISDIR(st.st_mode) ? 0 : -1;
}

/* --solver: the dense_limit of dtModesOptions; -2 when not a choice. */
static int solver_limit(const char *v) {
  if (!v || strcmp(v, "auto") == 0) return 0;
  if (strcmp(v, "dense") == 0) return 1 << 30;
  if (strcmp(v, "banded") == 0) return -1;
  return -2;
}

/* Report err: "dtsim modes: MSG" for an output that cannot be written (4), else as loaded. */
static int fail(const dtError *err) {
  if (err->code != DT_ERR_IO) return dt_cli_report(err);
  fprintf(stderr, "dtsim modes: %s\n", err->msg);
  return 4;
}

static int one_point(const dtModel *m, const dtArgs *a, const dtModesOptions *mo, dtError *err) {
  double scale = a->v[O_SCALE].set ? a->v[O_SCALE].num : 1.0;
  dtOpOptions oo = {.load_scale = scale, .speed = a->v[O_SPEED].set ? a->v[O_SPEED].num : NAN};
  dtOpPoint op = {0};
  dtModes md = {0};
  const char *json = a->v[O_JSON].str, *plot = a->v[O_PLOT].str;
  int rc = dt_operating_point(m, &oo, &op, err);
  if (rc == 0) rc = dt_modes(m, &op, mo, &md, err);
  if (rc == 0) rc = dt_op_print(m, &op, scale, stdout, err);
  if (rc == 0) rc = dt_modes_print(m, &md, 50, stdout, err);
  if (rc == 0 && plot) rc = dt_modes_plot_shapes(plot, m, &md, err);
  if (rc == 0 && json) rc = dt_modes_write_json(json, a->pos, m, &op, &md, scale, err);
  dt_modes_free(&md);
  dt_op_free(&op);
  return rc ? fail(err) : 0;
}

static int load_sweep(const dtModel *m, const dtArgs *a, const double *r, const dtModesOptions *mo,
                      dtError *err) {
  dtOpOptions oo = {.speed = a->v[O_SPEED].set ? a->v[O_SPEED].num : NAN};
  dtLoadSweep ls;
  const char *json = a->v[O_JSON].str, *plot = a->v[O_PLOT].str;
  int rc = dt_load_sweep(m, r[0], r[1], r[2], &oo, mo, stdout, &ls, err);
  if (rc == 0 && plot) rc = dt_load_sweep_plot(plot, m, &ls, err);
  if (rc == 0 && json) rc = dt_load_sweep_write_json(json, a->pos, m, &ls, err);
  dt_load_sweep_free(&ls);
  return rc ? fail(err) : 0;
}

int dt_cmd_modes(int argc, char **argv) {
  dtArgs a;
  dtModel *m = NULL;
  double r[3] = {0};
  dtError err;
  dt_error_clear(&err);
  int status = dt_args_parse(&dt_modes_spec, argc, argv, &a);
  if (status) goto done;
  const char *sweep = a.v[O_SWEEP].str, *plot = a.v[O_PLOT].str;
  if (sweep && (dt_args_range(&a, O_SWEEP, 3, r) || !(r[2] > 0) || r[1] < r[0])) {
    fprintf(stderr, "dtsim modes: --load-sweep expects A:B:STEP with B >= A and STEP > 0, got '%s'\n", sweep);
    status = 2;
    goto done;
  }
  if (sweep && (r[1] - r[0]) / r[2] > 10000) {
    fprintf(stderr, "dtsim modes: --load-sweep has more than 10000 points\n");
    status = 2;
    goto done;
  }
  int dense_limit = solver_limit(a.v[O_SOLVER].str);
  if (dense_limit == -2) {
    fprintf(stderr, "dtsim modes: --solver expects auto, dense or banded, got '%s'\n", a.v[O_SOLVER].str);
    status = 2;
    goto done;
  }
  if (sweep && a.v[O_SCALE].set) {
    fprintf(stderr, "dtsim modes: --load-scale and --load-sweep exclude each other\n");
    status = 2;
    goto done;
  }
  dtCliDataPath dp;
  if ((status = dt_cli_data_paths(&dp, "modes", a.v[O_DATAPATH].items, a.v[O_DATAPATH].nitems))) goto done;
  m = dt_model_load_paths(a.pos, a.v[O_SET].items, a.v[O_SET].nitems, dp.dir, dp.n, &err);
  if (!m) {
    status = dt_cli_report(&err);
    goto done;
  }
  if (plot && ensure_dir(plot)) {
    fprintf(stderr, "dtsim modes: cannot create plot directory '%s'\n", plot);
    status = 4;
    goto done;
  }
  dtModesOptions mo = {.max_shapes = a.v[O_SHAPES].set ? (int)fmin(a.v[O_SHAPES].num, 1e6) : 0,
                       .dense_limit = dense_limit};
  status = sweep ? load_sweep(m, &a, r, &mo, &err) : one_point(m, &a, &mo, &err);
done:
  dt_model_free(m);
  dt_args_free(&a);
  return status == DT_ARGS_HELP ? 0 : status;
}
