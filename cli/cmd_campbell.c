/* dtsim campbell: natural frequencies against excitation orders of a shaft:
 * interference points and a Campbell plot. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../analysis/dt_campbell.h"
#include "../models/dt_loader.h"
#include "commands.h"

enum { O_ORDERS, O_RPM, O_SHAFT, O_POINTS, O_SCALE, O_MESH, O_JSON, O_PLOT, O_LAW, O_RPMREF, O_ZETA, O_SET, O_DATAPATH, O_N };

static const dtArgOpt campbell_opts[O_N] = {
    [O_ORDERS] =
        {"orders", 0, DT_ARG_STRING, "LIST", NULL,
         "comma-separated excitation orders > 0 of the shaft, e.g. 1,2,20: order q puts q events per "
         "revolution, f = q rpm / 60"},
    [O_RPM] = {"rpm", 0, DT_ARG_STRING, "R0:R1", "rpm", "the shaft's speed range, 0 <= R0 < R1",
               .required = 1},
    [O_SHAFT] = {"shaft", 0, DT_ARG_STRING, "INERTIA", NULL,
                 "the inertia the orders refer to (default: the model's initial inertia)"},
    [O_POINTS] = {"points", 0, DT_ARG_INT, "N", NULL, "speeds of the grid and of the JSON lines (default 61)",
                  .lo = 2, .hi = 100000},
    [O_SCALE] = {"load-scale", 0, DT_ARG_NUMBER, "S", NULL, "mean loads times S, not 0 (default 1)"},
    [O_MESH] =
        {"mesh-orders", 0, DT_ARG_STRING, "yes|no", NULL,
         "every gear mesh with teeth_from adds its mesh order teeth_from * w_from / w_shaft and the 2x "
         "harmonic (default yes)"},
    [O_JSON] = {"json", 0, DT_ARG_STRING, "OUT.json", NULL,
                "modes, order lines and interference points as JSON"},
    [O_PLOT] = {"plot", 0, DT_ARG_STRING, "DIR", NULL, "the Campbell diagram DIR/campbell.png"},
    [O_LAW] =
        {"load-law", 0, DT_ARG_NUMBER, "P", NULL,
         "the mean loads follow the speed, S x (rpm / R)^P (P = 2: fan, propeller); the operating point "
         "and the modes are then solved at every grid speed and each crossing refined by bisection"},
    [O_RPMREF] = {"rpm-ref", 0, DT_ARG_NUMBER, "R", "rpm", "R of --load-law (default: the top of the range)",
                  .lo_rule = DT_ARG_GT},
    [O_ZETA] = {"max-zeta", 0, DT_ARG_NUMBER, "Z", NULL,
                "interference points only for modes with damping ratio below Z (default 0.3); overdamped modes "
                "never (the notes say which modes are left out)",
                .lo_rule = DT_ARG_GT},
    [O_SET] = {"set", 0, DT_ARG_LIST, "PATH=VALUE", NULL, "override a model parameter (as for run)"},
    [O_DATAPATH] = DT_CLI_DATA_PATH_OPT,
};

const dtArgSpec dt_campbell_spec = {
    "campbell",
    "MODEL.yaml",
    "natural frequencies against excitation orders: interference points",
    "Natural frequencies at the operating point (mean loads times S; for the linearised model they do not "
    "change with speed) against excitation orders of the shaft. Interference points: rpm = 60 f_mode / q "
    "in R0..R1, with the element governing the mode.",
    campbell_opts,
    O_N};

static int fail(const char *fmt, const char *a) {
  fprintf(stderr, "dtsim campbell: ");
  fprintf(stderr, fmt, a);
  fputc('\n', stderr);
  return 2;
}

/* "1,2,20" -> orders (malloc'd).  0 or 2 (message printed). */
static int parse_orders(const char *s, double **out, int *n) {
  size_t cap = 1;
  for (const char *p = s; *p; p++) cap += *p == ',';
  double *v = malloc(cap * sizeof *v);
  if (!v) return 5;
  int k = 0;
  const char *p = s;
  while (*p == ' ') p++;
  if (!*p) {
    free(v);
    return fail("--orders is empty: give at least one order > 0, e.g. --orders 1,2,20%s", "");
  }
  for (;;) {
    char *end = NULL;
    double x = strtod(p, &end);
    if (end == p || !isfinite(x) || !(x > 0) || (*end && *end != ',')) {
      free(v);
      return fail("--orders expects comma-separated numbers > 0, got '%s'", s);
    }
    v[k++] = x;
    if (!*end) break;
    p = end + 1;
  }
  *out = v;
  *n = k;
  return 0;
}

/* The options from the parsed arguments (orders malloc'd into *ord).  0 or the exit status. */
static int campbell_options(dtArgs *a, dtCampbellOptions *o, double **ord) {
  const dtArgVal *v = a->v;
  double r[2];
  int status;
  *o = (dtCampbellOptions){.shaft = -1, .mesh_orders = 1, .load_scale = 1.0};
  const char *mesh = v[O_MESH].str;
  if (mesh && strcmp(mesh, "yes") != 0 && strcmp(mesh, "no") != 0)
    return fail("--mesh-orders expects yes or no, got '%s'", mesh);
  o->mesh_orders = !mesh || strcmp(mesh, "yes") == 0;
  o->points = v[O_POINTS].i;
  o->load_exp = v[O_LAW].num;
  o->rpm_ref = v[O_RPMREF].num;
  if (v[O_ZETA].set) o->max_zeta = v[O_ZETA].num;
  if (v[O_SCALE].set && (o->load_scale = v[O_SCALE].num) == 0)
    return fail("--load-scale must not be 0%s", "");
  if (dt_args_range(a, O_RPM, 2, r) || r[0] < 0 || !(r[1] > r[0]))
    return fail("--rpm expects R0:R1 with 0 <= R0 < R1, got '%s'", v[O_RPM].str);
  o->rpm0 = r[0];
  o->rpm1 = r[1];
  if (v[O_ORDERS].set && (status = parse_orders(v[O_ORDERS].str, ord, &o->norders))) return status;
  o->orders = *ord;
  return 0;
}

int dt_cmd_campbell(int argc, char **argv) {
  dtArgs a;
  dtCampbellOptions o;
  double *ord = NULL;
  dtModel *m = NULL;
  dtCampbell c;
  memset(&c, 0, sizeof c);
  int status = dt_args_parse(&dt_campbell_spec, argc, argv, &a);
  if (status || (status = campbell_options(&a, &o, &ord))) goto done;
  const char *model = a.pos, *json = a.v[O_JSON].str, *plot = a.v[O_PLOT].str, *shaft = a.v[O_SHAFT].str;
  dtError err;
  dt_error_clear(&err);
  dtCliDataPath dp;
  if ((status = dt_cli_data_paths(&dp, "campbell", a.v[O_DATAPATH].items, a.v[O_DATAPATH].nitems))) goto done;
  m = dt_model_load_paths(model, a.v[O_SET].items, a.v[O_SET].nitems, dp.dir, dp.n, &err);
  if (!m) {
    status = dt_cli_report(&err);
    goto done;
  }
  if (shaft && (o.shaft = dt_model_inertia(m, shaft)) < 0) {
    status = dt_cli_no_inertia("campbell", "--shaft", m, shaft);
    goto done;
  }
  if (json && dt_out_check("campbell", json)) {
    status = 4;
    goto done;
  }
  if (dt_campbell(m, &o, &c, &err)) {
    status = dt_cli_report(&err);
    goto done;
  }
  dt_campbell_print(&c, stdout);
  fflush(stdout);
  if (json) {
    /* the library writes the staged path; commit puts it in place */
    dtOut *jo = dt_out_open_staged("campbell", json);
    if (!jo || dt_campbell_write_json(&c, dt_out_path(jo), &err)) {
      status = jo ? dt_cli_report(&err) : 4;
      dt_out_discard(jo);
      goto done;
    }
    if ((status = dt_out_commit(jo))) goto done;
  }
  if (plot) {
    if (dt_campbell_plot(&c, plot, &err)) {
      status = dt_cli_report(&err);
      goto done;
    }
    fprintf(stderr, "dtsim campbell: plot in '%s/campbell.png'\n", plot);
  }
done:
  dt_campbell_free(&c);
  dt_model_free(m);
  free(ord);
  dt_args_free(&a);
  return status == DT_ARGS_HELP ? 0 : status;
}
