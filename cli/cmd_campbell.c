/* dtsim campbell: natural frequencies against excitation orders of a shaft:
 * interference points and a Campbell plot. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../analysis/dt_campbell.h"
#include "../models/dt_loader.h"
#include "commands.h"

static const char usage[] =
    "usage: dtsim campbell MODEL.yaml --orders LIST --rpm R0:R1 [--shaft INERTIA] [--points N]\n"
    "                      [--load-scale S] [--mesh-orders yes|no] [--json OUT.json] [--plot DIR]\n"
    "                      [--load-law P [--rpm-ref R]] [--set PATH=VALUE]...\n"
    "  Natural frequencies at the operating point (mean loads times S; for the linearised model\n"
    "  they do not change with speed) against excitation orders of the shaft (default: the\n"
    "  model's `initial` inertia): an order q puts q events per revolution, f = q rpm / 60.\n"
    "  LIST: comma-separated orders > 0 (e.g. 1,2,20); every gear mesh with teeth_from adds\n"
    "  its mesh order teeth_from * w_from / w_shaft and the 2x harmonic (--mesh-orders no: off).\n"
    "  Interference points: rpm = 60 f_mode / q in R0..R1, with the element governing the mode.\n"
    "  --load-law P: the mean loads follow the speed, S x (rpm / R)^P (P = 2: fan, propeller;\n"
    "  R default: the top of the range); the operating point and the modes are then solved at\n"
    "  every grid speed (--points), the mode lines bend as splines and meshes take load, and\n"
    "  each crossing is refined by bisection.\n"
    "  --points N: speeds of the grid and of the JSON lines (61).  --plot DIR: DIR/campbell.png.\n";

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

static int parse_range(const char *s, double *r0, double *r1) {
  char *end = NULL;
  *r0 = strtod(s, &end);
  if (end == s || *end != ':') return fail("--rpm expects R0:R1 with 0 <= R0 < R1, got '%s'", s);
  const char *q = end + 1;
  *r1 = strtod(q, &end);
  if (end == q || *end || !isfinite(*r0) || !isfinite(*r1) || *r0 < 0 || !(*r1 > *r0))
    return fail("--rpm expects R0:R1 with 0 <= R0 < R1, got '%s'", s);
  return 0;
}

int dt_cmd_campbell(int argc, char **argv) {
  const char *model = NULL, *json = NULL, *plot = NULL, *shaft = NULL, *orders = NULL, *rpm = NULL;
  const char **sets = calloc((size_t)argc + 1, sizeof *sets);
  int nsets = 0, status = 0;
  dtCampbellOptions o = {.shaft = -1, .mesh_orders = 1, .load_scale = 1.0};
  double *ord = NULL;
  dtModel *m = NULL;
  dtCampbell c;
  memset(&c, 0, sizeof c);
  if (!sets) return 5;
  static const char *const valued[] = {"--orders",     "--rpm",      "--shaft",   "--points",
                                       "--load-scale", "--json",     "--plot",    "--mesh-orders",
                                       "--set",        "--load-law", "--rpm-ref", NULL};
  dtCliDataPath dpath = {.n = 0};
  for (int i = 1; i < argc; i++) {
    int dps;
    if (dt_cli_data_path_opt(&dpath, "campbell", argc, argv, &i, &dps)) {
      if ((status = dps)) goto done;
      continue;
    }
    const char *a = argv[i];
    if (dt_cli_missing_value("campbell", usage, valued, argc, argv, i)) {
      status = 2;
      goto done;
    }
    if (strcmp(a, "--help") == 0 || strcmp(a, "-h") == 0) {
      fputs(usage, stdout);
      goto done;
    } else if (strcmp(a, "--orders") == 0) {
      orders = argv[++i];
    } else if (strcmp(a, "--rpm") == 0) {
      rpm = argv[++i];
    } else if (strcmp(a, "--shaft") == 0) {
      shaft = argv[++i];
    } else if (strcmp(a, "--json") == 0) {
      json = argv[++i];
    } else if (strcmp(a, "--plot") == 0) {
      plot = argv[++i];
    } else if (strcmp(a, "--set") == 0) {
      sets[nsets++] = argv[++i];
    } else if (strncmp(a, "--set=", 6) == 0) {
      sets[nsets++] = a + 6;
    } else if (strcmp(a, "--mesh-orders") == 0) {
      const char *v = argv[++i];
      if (strcmp(v, "yes") == 0)
        o.mesh_orders = 1;
      else if (strcmp(v, "no") == 0)
        o.mesh_orders = 0;
      else {
        status = fail("--mesh-orders expects yes or no, got '%s'", v);
        goto done;
      }
    } else if (strcmp(a, "--points") == 0) {
      char *end = NULL;
      long n = strtol(argv[++i], &end, 10);
      if (!*argv[i] || *end || n < 2 || n > 100000) {
        status = fail("--points expects an integer from 2 to 100000, got '%s'", argv[i]);
        goto done;
      }
      o.points = (int)n;
    } else if (strcmp(a, "--load-law") == 0) {
      if ((status = dt_cli_double("campbell", a, argv[++i], &o.load_exp))) goto done;
    } else if (strcmp(a, "--rpm-ref") == 0) {
      if ((status = dt_cli_double("campbell", a, argv[++i], &o.rpm_ref))) goto done;
      if (!(o.rpm_ref > 0)) {
        status = fail("--rpm-ref must be > 0, got '%s'", argv[i]);
        goto done;
      }
    } else if (strcmp(a, "--load-scale") == 0) {
      if ((status = dt_cli_double("campbell", a, argv[++i], &o.load_scale))) goto done;
      if (o.load_scale == 0) {
        status = fail("--load-scale must not be 0%s", "");
        goto done;
      }
    } else if (a[0] == '-' && a[1]) {
      fprintf(stderr, "dtsim campbell: unknown option '%s'\n%s", a, usage);
      status = 2;
      goto done;
    } else if (!model) {
      model = a;
    } else {
      status = fail("unexpected argument '%s' (one model file)", a);
      goto done;
    }
  }
  if (!model) {
    fprintf(stderr, "dtsim campbell: missing MODEL.yaml\n%s", usage);
    status = 2;
    goto done;
  }
  if (!rpm) {
    status = fail("missing --rpm R0:R1 (the shaft's speed range)%s", "");
    goto done;
  }
  if ((status = parse_range(rpm, &o.rpm0, &o.rpm1))) goto done;
  if (orders && (status = parse_orders(orders, &ord, &o.norders))) goto done;
  o.orders = ord;
  dtError err;
  dt_error_clear(&err);
  if ((status = dt_cli_data_path_env(&dpath, "campbell"))) goto done;
  m = dt_model_load_paths(model, sets, nsets, dpath.dir, dpath.n, &err);
  if (!m) {
    status = dt_cli_report(&err);
    goto done;
  }
  if (shaft) {
    o.shaft = dt_model_inertia(m, shaft);
    if (o.shaft < 0) {
      const char **names = calloc((size_t)m->ninertia + 1, sizeof *names);
      for (int i = 0; names && i < m->ninertia; i++) names[i] = m->inertia[i].name;
      const char *dym = names ? dt_did_you_mean(shaft, names) : NULL;
      fprintf(stderr, "dtsim campbell: --shaft: no inertia '%s' in %s", shaft, model);
      if (dym) fprintf(stderr, " (did you mean '%s'?)", dym);
      fprintf(stderr, "; inertias:");
      for (int i = 0; i < m->ninertia; i++) fprintf(stderr, "%s %s", i ? "," : "", m->inertia[i].name);
      fputc('\n', stderr);
      free(names);
      status = 2;
      goto done;
    }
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
  free(sets);
  return status;
}
