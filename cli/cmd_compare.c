/* dtsim compare: every spline of a model under each assumption (rigid,
 * linear, approximate, exact), side by side, with a verdict per spline. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../analysis/dt_compare.h"
#include "commands.h"

enum { O_SPLINES, O_JSON, O_PLOT, O_SET, O_TEND, O_STEADY, O_SHIFT, O_TORQUE, O_BAND, O_QUIET, O_DATAPATH, O_N };

static const dtArgOpt compare_opts[O_N] = {
    [O_SPLINES] = {"splines", 0, DT_ARG_STRING, "rigid,linear,approximate,exact", NULL,
                   "the assumptions to run every spline under (default: all four)"},
    [O_JSON] = {"json", 0, DT_ARG_STRING, "OUT.json", NULL, "the whole comparison as JSON"},
    [O_PLOT] = {"plot", 0, DT_ARG_STRING, "DIR", NULL,
                "per spline and sensor the variants' time traces and spectra overlaid (PNG)"},
    [O_SET] = {"set", 0, DT_ARG_LIST, "PATH=VALUE", NULL, "override a model parameter (as for run)"},
    [O_TEND] = {"t-end", 0, DT_ARG_NUMBER, "T", "s", "end time of every run (default: the model's t_end)",
                .lo_rule = DT_ARG_GT},
    [O_STEADY] = {"steady-from", 0, DT_ARG_NUMBER, "T", "s",
                  "steady window t >= T (default: the last half, t >= t_end/2)", .lo_rule = DT_ARG_GE},
    [O_SHIFT] = {"shift-tol", 0, DT_ARG_NUMBER, "PCT", NULL,
                 "a mode shift above PCT % condemns a simplification (default 5)", .lo_rule = DT_ARG_GT},
    [O_TORQUE] = {"torque-tol", 0, DT_ARG_NUMBER, "PCT", NULL,
                  "a peak-torque difference above PCT % condemns a simplification (default 10)",
                  .lo_rule = DT_ARG_GT},
    [O_BAND] = {"band", 0, DT_ARG_NUMBER, "HZ", "Hz",
                "modes above are listed, not judged (default: the output's Nyquist frequency 1/(2 dt_out))",
                .lo_rule = DT_ARG_GT},
    [O_QUIET] = {"quiet", 0, DT_ARG_FLAG, NULL, NULL, "no progress messages on standard error"},
    [O_DATAPATH] = DT_CLI_DATA_PATH_OPT,
};

const dtArgSpec dt_compare_spec = {
    "compare",
    "MODEL.yaml",
    "the same model with every spline under each assumption, side by side",
    "Runs the model once per spline and assumption (one spline changed at a time, everything else as in the "
    "file) and reports side by side: natural frequencies at the operating point, per sensor the steady-state "
    "RMS, peak |x| and peak-to-peak, each spline's torque, least / most teeth in contact and the share of "
    "time in partial contact or separated, and a verdict per spline against the most detailed variant "
    "(exact, else approximate). A mode lost, a shift above --shift-tol or a peak torque difference above "
    "--torque-tol condemns a simplification. Exit status 3 if a simulation failed (the report is still "
    "written).",
    compare_opts,
    O_N};

/* Parse "rigid,linear,..." into o.  0 or 2 (message printed). */
static int parse_splines(const char *s, dtCompareOptions *o) {
  o->nassume = 0;
  int seen[DT_NASSUME] = {0};
  const char *p = s;
  while (*p) {
    const char *q = strchr(p, ',');
    size_t n = q ? (size_t)(q - p) : strlen(p);
    char w[32];
    if (n == 0 || n >= sizeof w) {
      fprintf(stderr,
              "dtsim compare: --splines expects a comma-separated list of rigid, linear, "
              "approximate, exact; got '%s'\n",
              s);
      return 2;
    }
    memcpy(w, p, n);
    w[n] = '\0';
    int a = dt_compare_assume_parse(w);
    if (a < 0) {
      fprintf(stderr,
              "dtsim compare: --splines: unknown assumption '%s' (expected rigid, linear, "
              "approximate or exact)\n",
              w);
      return 2;
    }
    if (!seen[a]) o->assume[o->nassume++] = a;
    seen[a] = 1;
    p += n;
    if (*p == ',') p++;
  }
  if (o->nassume == 0) {
    fprintf(stderr, "dtsim compare: --splines is empty (give e.g. rigid,exact)\n");
    return 2;
  }
  return 0;
}

int dt_cmd_compare(int argc, char **argv) {
  dtArgs a;
  dtCompareOptions o = {0};
  dtCompare c;
  memset(&c, 0, sizeof c);
  int status = dt_args_parse(&dt_compare_spec, argc, argv, &a);
  if (status) goto done;
  const dtArgVal *v = a.v;
  const char *model = a.pos, *json = v[O_JSON].str, *plot = v[O_PLOT].str;
  int quiet = v[O_QUIET].set > 0;
  if (v[O_SPLINES].set && (status = parse_splines(v[O_SPLINES].str, &o))) goto done;
  o.t_end = v[O_TEND].num;
  o.steady_from = v[O_STEADY].set ? v[O_STEADY].num : NAN;
  o.shift_tol = v[O_SHIFT].num;
  o.torque_tol = v[O_TORQUE].num;
  o.band_hz = v[O_BAND].num;
  o.sets = v[O_SET].items;
  o.nsets = v[O_SET].nitems;
  dtCliDataPath dp;
  if ((status = dt_cli_data_paths(&dp, "compare", v[O_DATAPATH].items, v[O_DATAPATH].nitems))) goto done;
  o.data_path = dp.dir;
  o.ndata = dp.n;
  o.progress = quiet ? NULL : stderr;
  dtError err;
  dt_error_clear(&err);
  if (json && dt_out_check("compare", json)) {
    status = 4;
    goto done;
  }
  if (dt_compare_run(model, &o, &c, &err)) {
    status = dt_cli_report(&err);
    goto done;
  }
  dt_compare_print(&c, stdout);
  fflush(stdout);
  if (json) {
    /* the library writes the staged path; commit puts it in place */
    dtOut *jo = dt_out_open_staged("compare", json);
    if (!jo || dt_compare_write_json(&c, dt_out_path(jo), &err)) {
      status = jo ? dt_cli_report(&err) : 4;
      dt_out_discard(jo);
      goto done;
    }
    if ((status = dt_out_commit(jo))) goto done;
  }
  if (plot) {
    int nfiles = 0;
    if (dt_compare_plot(&c, plot, &nfiles, &err)) {
      status = dt_cli_report(&err);
      goto done;
    }
    if (!quiet) fprintf(stderr, "dtsim compare: %d plots in '%s'\n", nfiles, plot);
  }
  if (c.nfail) {
    fprintf(stderr, "dtsim compare: %d simulation%s failed (see the table)\n", c.nfail,
            c.nfail > 1 ? "s" : "");
    status = 3;
  }
done:
  dt_compare_free(&c);
  dt_args_free(&a);
  return status == DT_ARGS_HELP ? 0 : status;
}
