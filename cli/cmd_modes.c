/* dtsim modes: operating point under the mean loads, linearised natural
 * frequencies, damping ratios, mode shapes and strain-energy shares; with
 * --load-sweep the frequencies against the load scale. */
#include <cjson/cJSON.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "../analysis/dt_linear.h"
#include "../analysis/dt_plot.h"
#include "../elements/dt_element.h"
#include "../models/dt_loader.h"
#include "commands.h"

static const char modes_usage[] =
    "usage: dtsim modes MODEL.yaml [--load-scale S | --load-sweep A:B:STEP] [--json OUT.json]\n"
    "                  [--plot DIR] [--set PATH=VALUE]... [--speed W] [--shapes K]\n"
    "                  [--solver auto|dense|banded]\n"
    "  operating point under the mean loads (times S), natural frequencies [Hz], damping\n"
    "  ratios, mode shapes and the strain-energy share of every element in every mode\n"
    "  --speed W: speed of the initial inertia [rad/s] where no drag fixes it (default: the\n"
    "  model's initial speed); --shapes K: shapes for the lowest K modes (default all up to\n"
    "  500 coordinates, else 20); --solver: dense dsygv (auto up to 1000 coordinates) or\n"
    "  banded dsbgvx after reverse Cuthill-McKee ordering\n";

static const char *kind_name(int k) {
  return k == DT_OP_STATIC ? "static" : k == DT_OP_STEADY ? "steady" : "accelerating";
}

static cJSON *num_or_null(double x) { return isfinite(x) ? cJSON_CreateNumber(x) : cJSON_CreateNull(); }

static cJSON *op_json(const dtModel *m, const dtOpPoint *op) {
  cJSON *o = cJSON_CreateObject();
  cJSON *comps = cJSON_AddArrayToObject(o, "components");
  for (int c = 0; c < op->ncomp; c++) {
    cJSON *jc = cJSON_CreateObject();
    cJSON_AddStringToObject(jc, "kind", kind_name(op->comp_kind[c]));
    cJSON_AddStringToObject(jc, "reference", m->inertia[op->comp_ref[c]].name);
    cJSON_AddNumberToObject(jc, "speed", op->comp_speed[c]);
    cJSON_AddNumberToObject(jc, "accel", op->comp_accel[c]);
    cJSON *mem = cJSON_AddArrayToObject(jc, "inertias");
    for (int i = 0; i < m->ninertia; i++)
      if (op->comp_of[i] == c) cJSON_AddItemToArray(mem, cJSON_CreateString(m->inertia[i].name));
    cJSON_AddItemToArray(comps, jc);
  }
  cJSON *els = cJSON_AddObjectToObject(o, "elements");
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    cJSON *je = cJSON_CreateObject();
    cJSON_AddStringToObject(je, "type", el->type->name);
    cJSON_AddNumberToObject(je, "torque", op->torque[e]);
    cJSON_AddNumberToObject(je, "rel", op->rel[e]);
    if (!el->rigid && strcmp(el->type->name, "spline") == 0)
      cJSON_AddItemToObject(je, "teeth_in_contact", num_or_null(op->contact[e]));
    else if (!el->rigid &&
             (strcmp(el->type->name, "gear_mesh") == 0 || strcmp(el->type->name, "clearance") == 0))
      cJSON_AddStringToObject(je, "contact", op->contact[e] > 0 ? "contact" : "separated");
    if (el->rigid)
      cJSON_AddStringToObject(je, "state", "rigid");
    else if (el->stickslip)
      cJSON_AddStringToObject(je, "state", op->locked[e] ? "locked" : "slipping");
    cJSON_AddItemToObject(els, el->name, je);
  }
  cJSON_AddNumberToObject(o, "iterations", op->iterations);
  cJSON_AddNumberToObject(o, "residual", op->residual);
  return o;
}

static cJSON *modes_json(const dtModel *m, const dtModes *md) {
  cJSON *a = cJSON_CreateArray();
  for (int k = 0; k < md->nmodes; k++) {
    cJSON *jm = cJSON_CreateObject();
    cJSON_AddNumberToObject(jm, "mode", k + 1);
    cJSON_AddNumberToObject(jm, "freq_hz", md->freq_hz[k]);
    cJSON_AddBoolToObject(jm, "rigid", md->rigid[k]);
    cJSON_AddItemToObject(jm, "damped_freq_hz", num_or_null(md->dfreq_hz[k]));
    cJSON_AddItemToObject(jm, "zeta", num_or_null(md->zeta[k]));
    if (k < md->nshape) {
      int g = md->govern[k];
      if (g >= 0)
        cJSON_AddStringToObject(jm, "governing_element", m->elem[g].name);
      else
        cJSON_AddNullToObject(jm, "governing_element");
      cJSON *es = cJSON_AddObjectToObject(jm, "energy_share");
      for (int e = 0; e < md->nelem; e++)
        if (md->energy[(size_t)k * md->nelem + e] > 0)
          cJSON_AddNumberToObject(es, m->elem[e].name, md->energy[(size_t)k * md->nelem + e]);
      cJSON *sh = cJSON_AddObjectToObject(jm, "shape");
      for (int i = 0; i < md->ninertia; i++)
        cJSON_AddNumberToObject(sh, m->inertia[i].name, md->shape[(size_t)k * md->ninertia + i]);
    }
    cJSON_AddItemToArray(a, jm);
  }
  return a;
}

static void print_op(const dtModel *m, const dtOpPoint *op, double scale) {
  printf("operating point (mean loads x %g): %d iterations, torque residual %.3g N.m\n", scale,
         op->iterations, op->residual);
  for (int c = 0; c < op->ncomp; c++) {
    const char *ref = m->inertia[op->comp_ref[c]].name;
    if (op->comp_kind[c] == DT_OP_STATIC)
      printf("  component %d (%s ...): static equilibrium\n", c + 1, ref);
    else if (op->comp_kind[c] == DT_OP_STEADY && op->comp_speed[c] == 0.0)
      printf("  component %d (%s ...): at rest (no mean drive against its drag)\n", c + 1, ref);
    else if (op->comp_kind[c] == DT_OP_STEADY)
      printf("  component %d (%s ...): steady rotation, %s at %.6g rad/s (%.6g rpm)\n", c + 1, ref, ref,
             op->comp_speed[c], op->comp_speed[c] * 30 / M_PI);
    else if (op->comp_accel[c] == 0.0)
      printf("  component %d (%s ...): free, no net load\n", c + 1, ref);
    else
      printf(
          "  component %d (%s ...): uniform acceleration, %s at %.6g rad/s^2 (no drag balances "
          "the drive)\n",
          c + 1, ref, ref, op->comp_accel[c]);
  }
  printf("  %-16s %-15s %14s %14s  %s\n", "element", "type", "torque [N.m]", "rel [rad|m]", "contact");
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    char ct[64] = "";
    if (el->rigid)
      snprintf(ct, sizeof ct, "rigid");
    else if (strcmp(el->type->name, "spline") == 0)
      snprintf(ct, sizeof ct, "%g teeth", op->contact[e]);
    else if (strcmp(el->type->name, "gear_mesh") == 0 || strcmp(el->type->name, "clearance") == 0)
      snprintf(ct, sizeof ct, "%s", op->contact[e] > 0 ? "in contact" : "separated");
    else if (el->rigid)
      snprintf(ct, sizeof ct, "rigid");
    else if (el->stickslip)
      snprintf(ct, sizeof ct, "%s", op->locked[e] ? "locked" : "slipping");
    printf("  %-16s %-15s %14.6g %14.6g  %s\n", el->name, el->type->name, op->torque[e], op->rel[e], ct);
  }
}

static void print_modes(const dtModel *m, const dtModes *md, int limit) {
  printf("modes: %d coordinates, %s; damping: %s\n", md->n, md->method, md->damped_method);
  printf("  %4s %14s %14s %10s  %s\n", "mode", "f [Hz]", "f_d [Hz]", "zeta", "governed by (energy share)");
  for (int k = 0; k < md->nmodes && k < limit; k++) {
    if (md->rigid[k]) {
      printf("  %4d %14s %14s %10s  rigid-body mode\n", k + 1, "0", "-", "-");
      continue;
    }
    char gov[160] = "";
    if (k < md->nshape && md->govern[k] >= 0)
      snprintf(gov, sizeof gov, "%s (%.0f %%)", m->elem[md->govern[k]].name,
               100 * md->energy[(size_t)k * md->nelem + md->govern[k]]);
    printf("  %4d %14.6g %14.6g %10.4g  %s\n", k + 1, md->freq_hz[k], md->dfreq_hz[k], md->zeta[k], gov);
  }
  if (md->nmodes > limit) printf("  ... %d more modes (see --json)\n", md->nmodes - limit);
}

static int ensure_dir(const char *dir) {
  if (mkdir(dir, 0777) && errno != EEXIST) return -1;
  struct stat st;
  return stat(dir, &st) == 0 && S_ISDIR(st.st_mode) ? 0 : -1;
}

static int plot_shapes(const char *dir, const dtModel *m, const dtModes *md, dtError *err) {
  char path[4096];
  snprintf(path, sizeof path, "%s/mode_shapes.png", dir);
  int ns = 0;
  int npts[6];
  const double *xs[6], *ys[6];
  char lab[6][64];
  const char *labels[6];
  double *x = malloc((size_t)md->ninertia * sizeof *x);
  if (!x) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  for (int i = 0; i < md->ninertia; i++) x[i] = i + 1;
  for (int k = 0; k < md->nshape && ns < 6; k++) {
    if (md->rigid[k]) continue;
    npts[ns] = md->ninertia;
    xs[ns] = x;
    ys[ns] = md->shape + (size_t)k * md->ninertia;
    snprintf(lab[ns], sizeof lab[ns], "mode %d: %.4g Hz", k + 1, md->freq_hz[k]);
    labels[ns] = lab[ns];
    ns++;
  }
  int rc = 0;
  if (ns) {
    char title[256];
    snprintf(title, sizeof title, "%s: mode shapes (inertias in file order 1..%d)",
             m->name ? m->name : "model", md->ninertia);
    char xl[512] = "inertia (file order)";
    if (md->ninertia <= 8) {
      size_t o = (size_t)snprintf(xl, sizeof xl, "inertia:");
      for (int i = 0; i < md->ninertia && o < sizeof xl; i++)
        o += (size_t)snprintf(xl + o, sizeof xl - o, " %d %s%s", i + 1, m->inertia[i].name,
                              i + 1 < md->ninertia ? "," : "");
    }
    rc = dt_plot_lines(path, title, xl, "normalised angle [-]", ns, npts, xs, ys, labels, err);
  }
  free(x);
  return rc;
}

typedef struct Range {
  double a, b, step;
} Range;

static int parse_range(const char *v, Range *r) {
  char *end;
  r->a = strtod(v, &end);
  if (*end != ':') return -1;
  r->b = strtod(end + 1, &end);
  if (*end != ':') return -1;
  r->step = strtod(end + 1, &end);
  if (*end || !isfinite(r->a) || !isfinite(r->b) || !(r->step > 0) || r->b < r->a) return -1;
  return 0;
}

int dt_cmd_modes(int argc, char **argv) {
  const char *model = NULL, *json = NULL, *plot = NULL;
  const char **sets = calloc((size_t)argc + 1, sizeof *sets);
  int nsets = 0, status = 0, sweep = 0, have_scale = 0, shapes = 0, dense_limit = 0;
  double scale = 1.0, speed = NAN;
  Range rg = {0};
  dtModel *m = NULL;
  dtOpPoint op = {0};
  dtModes md = {0};
  cJSON *root = NULL;
  char *text = NULL;
  dtError err;
  dt_error_clear(&err);
  if (!sets) return 5;
  static const char *const valued[] = {"--load-scale", "--load-sweep", "--json",   "--plot", "--set",
                                       "--speed",      "--shapes",     "--solver", NULL};
  dtCliDataPath dpath = {.n = 0};
  for (int i = 1; i < argc; i++) {
    int dps;
    if (dt_cli_data_path_opt(&dpath, "modes", argc, argv, &i, &dps)) {
      if ((status = dps)) goto done;
      continue;
    }
    const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
    if (dt_cli_missing_value("modes", modes_usage, valued, argc, argv, i)) {
      status = 2;
      goto done;
    }
    if (strcmp(a, "--load-scale") == 0) {
      if ((status = dt_cli_double("modes", a, v, &scale))) goto done;
      have_scale = 1;
      i++;
    } else if (strcmp(a, "--load-sweep") == 0) {
      if (parse_range(v, &rg)) {
        fprintf(stderr, "dtsim modes: --load-sweep expects A:B:STEP with B >= A and STEP > 0, got '%s'\n", v);
        status = 2;
        goto done;
      }
      if ((rg.b - rg.a) / rg.step > 10000) {
        fprintf(stderr, "dtsim modes: --load-sweep has more than 10000 points\n");
        status = 2;
        goto done;
      }
      sweep = 1;
      i++;
    } else if (strcmp(a, "--speed") == 0) {
      if ((status = dt_cli_double("modes", a, v, &speed))) goto done;
      i++;
    } else if (strcmp(a, "--shapes") == 0) {
      double x;
      if ((status = dt_cli_double("modes", a, v, &x))) goto done;
      if (!(x >= 1)) {
        fprintf(stderr, "dtsim modes: --shapes must be >= 1\n");
        status = 2;
        goto done;
      }
      shapes = (int)fmin(x, 1e6);
      i++;
    } else if (strcmp(a, "--solver") == 0) {
      if (strcmp(v, "auto") == 0)
        dense_limit = 0;
      else if (strcmp(v, "dense") == 0)
        dense_limit = 1 << 30;
      else if (strcmp(v, "banded") == 0)
        dense_limit = -1;
      else {
        fprintf(stderr, "dtsim modes: --solver expects auto, dense or banded, got '%s'\n", v);
        status = 2;
        goto done;
      }
      i++;
    } else if (strcmp(a, "--json") == 0) {
      json = v;
      i++;
    } else if (strcmp(a, "--plot") == 0) {
      plot = v;
      i++;
    } else if (strcmp(a, "--set") == 0) {
      sets[nsets++] = v;
      i++;
    } else if (a[0] == '-' && a[1]) {
      fprintf(stderr, "dtsim modes: unknown option '%s'\n%s", a, modes_usage);
      status = 2;
      goto done;
    } else if (!model)
      model = a;
    else {
      fprintf(stderr, "dtsim modes: unexpected argument '%s'\n%s", a, modes_usage);
      status = 2;
      goto done;
    }
  }
  if (!model) {
    fprintf(stderr, "dtsim modes: missing MODEL.yaml\n%s", modes_usage);
    status = 2;
    goto done;
  }
  if (sweep && have_scale) {
    fprintf(stderr, "dtsim modes: --load-scale and --load-sweep exclude each other\n");
    status = 2;
    goto done;
  }
  if ((status = dt_cli_data_path_env(&dpath, "modes"))) goto done;
  m = dt_model_load_paths(model, sets, nsets, dpath.dir, dpath.n, &err);
  if (!m) {
    status = dt_cli_report(&err);
    goto done;
  }
  if (plot && ensure_dir(plot)) {
    fprintf(stderr, "dtsim modes: cannot create plot directory '%s'\n", plot);
    status = 4;
    goto done;
  }
  dtModesOptions mo = {.max_shapes = shapes, .dense_limit = dense_limit};
  root = cJSON_CreateObject();
  cJSON_AddStringToObject(root, "model", model);
  if (!sweep) {
    dtOpOptions oo = {.load_scale = scale, .speed = speed};
    if (dt_operating_point(m, &oo, &op, &err) || dt_modes(m, &op, &mo, &md, &err)) {
      status = dt_cli_report(&err);
      goto done;
    }
    print_op(m, &op, scale);
    print_modes(m, &md, 50);
    cJSON_AddNumberToObject(root, "load_scale", scale);
    cJSON_AddItemToObject(root, "operating_point", op_json(m, &op));
    cJSON_AddStringToObject(root, "method", md.method);
    cJSON_AddStringToObject(root, "damped_method", md.damped_method);
    cJSON_AddItemToObject(root, "modes", modes_json(m, &md));
    if (plot && (status = plot_shapes(plot, m, &md, &err))) {
      status = dt_cli_report(&err);
      goto done;
    }
  } else {
    int np = (int)floor((rg.b - rg.a) / rg.step * (1 + 1e-12) + 1e-9) + 1;
    int nsp = 0;
    for (int e = 0; e < m->nelem; e++) nsp += strcmp(m->elem[e].type->name, "spline") == 0;
    double *sc = calloc((size_t)np, sizeof *sc), *fr = NULL;
    int nmax = 0;
    cJSON *arr = cJSON_AddArrayToObject(root, "load_sweep");
    printf("load sweep: natural frequencies [Hz] of the non-rigid modes against the mean-load scale\n");
    printf("  %8s", "scale");
    for (int e = 0; e < m->nelem; e++)
      if (strcmp(m->elem[e].type->name, "spline") == 0) printf(" %12s %6s", m->elem[e].name, "teeth");
    printf("  frequencies [Hz]\n");
    if (!sc) {
      status = 5;
      goto done;
    }
    for (int k = 0; k < np; k++) {
      double s = rg.a + k * rg.step;
      sc[k] = s;
      dtOpOptions oo = {.load_scale = s, .speed = speed};
      dt_op_free(&op);
      dt_modes_free(&md);
      if (dt_operating_point(m, &oo, &op, &err) || dt_modes(m, &op, &mo, &md, &err)) {
        free(sc);
        free(fr);
        status = dt_cli_report(&err);
        goto done;
      }
      if (!fr) {
        nmax = m->nbody; /* at most one mode per body (locks remove some) */
        fr = malloc((size_t)np * nmax * sizeof *fr + 1);
        if (!fr) {
          free(sc);
          status = 5;
          goto done;
        }
      }
      cJSON *pt = cJSON_CreateObject();
      cJSON_AddNumberToObject(pt, "load_scale", s);
      cJSON *st = cJSON_AddObjectToObject(pt, "spline_torque"),
            *tc = cJSON_AddObjectToObject(pt, "teeth_in_contact");
      printf("  %8.4g", s);
      for (int e = 0; e < m->nelem; e++)
        if (strcmp(m->elem[e].type->name, "spline") == 0) {
          cJSON_AddNumberToObject(st, m->elem[e].name, op.torque[e]);
          cJSON_AddItemToObject(tc, m->elem[e].name, num_or_null(op.contact[e]));
          printf(" %12.5g %6g", op.torque[e], op.contact[e]);
        }
      cJSON *fa = cJSON_AddArrayToObject(pt, "freq_hz");
      printf(" ");
      for (int q = 0; q < nmax; q++) {
        double f = q < md.nmodes && !md.rigid[q] ? md.freq_hz[q] : NAN;
        fr[(size_t)q * np + k] = f;
        if (q < md.nmodes) {
          cJSON_AddItemToArray(fa, num_or_null(md.rigid[q] ? 0.0 : md.freq_hz[q]));
          if (!md.rigid[q] && q < 12) printf(" %.5g", md.freq_hz[q]);
        }
      }
      printf("\n");
      cJSON_AddItemToArray(arr, pt);
    }
    (void)nsp;
    if (plot && nmax > 0) {
      char path[4096];
      snprintf(path, sizeof path, "%s/load_sweep.png", plot);
      int ns = nmax < 8 ? nmax : 8, used = 0;
      int npts[8];
      const double *xs[8], *ys[8];
      char lab[8][32];
      const char *labels[8];
      for (int q = 0; q < nmax && used < ns; q++) {
        int any = 0;
        for (int k = 0; k < np; k++) any |= isfinite(fr[(size_t)q * np + k]);
        if (!any) continue;
        npts[used] = np;
        xs[used] = sc;
        ys[used] = fr + (size_t)q * np;
        snprintf(lab[used], sizeof lab[used], "mode %d", q + 1);
        labels[used] = lab[used];
        used++;
      }
      if (used && dt_plot_lines(path, "natural frequencies against mean load", "mean-load scale [-]",
                                "frequency [Hz]", used, npts, xs, ys, labels, &err)) {
        free(sc);
        free(fr);
        status = dt_cli_report(&err);
        goto done;
      }
    }
    free(sc);
    free(fr);
  }
  if (json) {
    text = cJSON_Print(root);
    if (!text || dt_cli_write_text(json, text)) {
      fprintf(stderr, "dtsim modes: cannot write '%s'\n", json);
      status = 4;
      goto done;
    }
  }
done:
  free(text);
  cJSON_Delete(root);
  dt_modes_free(&md);
  dt_op_free(&op);
  dt_model_free(m);
  free(sets);
  return status;
}
