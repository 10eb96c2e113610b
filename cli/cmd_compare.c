/* dtsim compare: every spline of a model under each assumption (rigid,
 * linear, approximate, exact), side by side, with a verdict per spline. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../analysis/dt_compare.h"
#include "commands.h"

static const char usage[] =
    "usage: dtsim compare MODEL.yaml [--splines rigid,linear,approximate,exact] [--json OUT.json]\n"
    "                     [--plot DIR] [--set PATH=VALUE]... [--t-end T] [--steady-from T]\n"
    "                     [--shift-tol PCT] [--torque-tol PCT] [--band HZ] [--quiet]\n"
    "  Runs the model once per spline and assumption (one spline changed at a time, everything\n"
    "  else as in the file) and reports side by side: natural frequencies at the operating\n"
    "  point, per sensor the steady-state RMS, peak |x| and peak-to-peak, each spline's torque,\n"
    "  least / most teeth in contact and the share of time in partial contact or separated,\n"
    "  and a verdict per spline against the most detailed variant (exact, else approximate).\n"
    "  Steady state: t >= T of --steady-from (default: the last half, t >= t_end/2).\n"
    "  A mode shift above --shift-tol (5 %) or a peak torque difference above --torque-tol\n"
    "  (10 %), or a mode lost, condemns a simplification; modes above --band (default: the\n"
    "  output's Nyquist frequency 1/(2 dt_out)) are listed, not judged.\n"
    "  --plot DIR: per spline and sensor, the variants' time traces and spectra overlaid.\n";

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
  const char *model = NULL, *json = NULL, *plot = NULL;
  const char **sets = calloc((size_t)argc + 1, sizeof *sets);
  int nsets = 0, status = 0, quiet = 0;
  dtCompareOptions o = {0};
  o.steady_from = NAN;
  dtCompare c;
  memset(&c, 0, sizeof c);
  if (!sets) return 5;
  static const char *const valued[] = {"--splines", "--json", "--plot", "--set", NULL};
  dtCliDataPath dpath = {.n = 0};
  for (int i = 1; i < argc; i++) {
    int dps;
    if (dt_cli_data_path_opt(&dpath, "compare", argc, argv, &i, &dps)) {
      if ((status = dps)) goto done;
      continue;
    }
    const char *a = argv[i];
    if (dt_cli_missing_value("compare", usage, valued, argc, argv, i)) {
      status = 2;
      goto done;
    }
    if (strcmp(a, "--help") == 0 || strcmp(a, "-h") == 0) {
      fputs(usage, stdout);
      goto done;
    } else if (strcmp(a, "--splines") == 0) {
      if ((status = parse_splines(argv[++i], &o))) goto done;
    } else if (strcmp(a, "--json") == 0) {
      json = argv[++i];
    } else if (strcmp(a, "--plot") == 0) {
      plot = argv[++i];
    } else if (strcmp(a, "--set") == 0) {
      sets[nsets++] = argv[++i];
    } else if (strncmp(a, "--set=", 6) == 0) {
      sets[nsets++] = a + 6;
    } else if (strcmp(a, "--quiet") == 0) {
      quiet = 1;
    } else if (strcmp(a, "--t-end") == 0 || strcmp(a, "--steady-from") == 0 ||
               strcmp(a, "--shift-tol") == 0 || strcmp(a, "--torque-tol") == 0 || strcmp(a, "--band") == 0) {
      double v;
      if ((status = dt_cli_double("compare", a, i + 1 < argc ? argv[i + 1] : NULL, &v))) goto done;
      i++;
      int pos = strcmp(a, "--steady-from") != 0;
      if (pos ? !(v > 0) : !(v >= 0)) {
        fprintf(stderr, "dtsim compare: %s must be %s 0, got %g\n", a, pos ? ">" : ">=", v);
        status = 2;
        goto done;
      }
      if (a[2] == 'b')
        o.band_hz = v;
      else if (a[2] == 't' && a[3] == '-')
        o.t_end = v;
      else if (a[2] == 's' && a[3] == 't')
        o.steady_from = v;
      else if (a[2] == 's')
        o.shift_tol = v;
      else
        o.torque_tol = v;
    } else if (a[0] == '-' && a[1]) {
      fprintf(stderr, "dtsim compare: unknown option '%s'\n%s", a, usage);
      status = 2;
      goto done;
    } else if (!model) {
      model = a;
    } else {
      fprintf(stderr, "dtsim compare: unexpected argument '%s' (one model file)\n", a);
      status = 2;
      goto done;
    }
  }
  if (!model) {
    fprintf(stderr, "dtsim compare: missing MODEL.yaml\n%s", usage);
    status = 2;
    goto done;
  }
  if ((status = dt_cli_data_path_env(&dpath, "compare"))) goto done;
  o.sets = sets;
  o.nsets = nsets;
  o.data_path = dpath.dir;
  o.ndata = dpath.n;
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
  free(sets);
  return status;
}
