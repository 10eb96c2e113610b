/* dtsim sweep: stepped-sine forced response at periodic steady state
 * (analysis/dt_sweep.h): terminal table, CSV, JSON and PLplot figures. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cjson/cJSON.h>

#include "../analysis/dt_plot_xy.h"
#include "../analysis/dt_sweep.h"
#include "../elements/dt_element.h"
#include "../models/dt_loader.h"
#include "commands.h"

static const char sweep_usage[] =
    "usage: dtsim sweep MODEL.yaml --excite INERTIA --freq F0:F1 --points N [--amp A] [--up-down]\n"
    "                   [--log] [--harmonics H] [--threads T] [--tol X] [--max-periods P]\n"
    "                   [--chunk P] [--samples S] [--rtol X] [--atol X] [--start auto|op|initial]\n"
    "                   [-o OUT.csv] [--json OUT.json] [--plot DIR] [--set PATH=VALUE]...\n";

/* ---- names ---- */

static int edit_distance(const char *a, const char *b) {
  size_t la = strlen(a), lb = strlen(b);
  if (la > 63 || lb > 63) return 99;
  int d[64][64];
  for (size_t i = 0; i <= la; i++) d[i][0] = (int)i;
  for (size_t j = 0; j <= lb; j++) d[0][j] = (int)j;
  for (size_t i = 1; i <= la; i++)
    for (size_t j = 1; j <= lb; j++) {
      int c = d[i - 1][j - 1] + (a[i - 1] != b[j - 1]);
      if (d[i - 1][j] + 1 < c) c = d[i - 1][j] + 1;
      if (d[i][j - 1] + 1 < c) c = d[i][j - 1] + 1;
      d[i][j] = c;
    }
  return d[la][lb];
}

/* Message for an unknown inertia: the closest name and the list. */
static void unknown_inertia(const dtModel *m, const char *name) {
  int best = -1, bd = 99;
  for (int i = 0; i < m->ninertia; i++) {
    int dd = edit_distance(name, m->inertia[i].name);
    if (dd < bd) {
      bd = dd;
      best = i;
    }
  }
  fprintf(stderr, "dtsim sweep: --excite: no inertia '%s'", name);
  if (best >= 0 && bd <= 1 + (int)strlen(name) / 3)
    fprintf(stderr, " (did you mean '%s'?)", m->inertia[best].name);
  else if (dt_model_elem(m, name) >= 0)
    fprintf(stderr, " ('%s' is an element; the excitation acts on an inertia)", name);
  fprintf(stderr, "; inertias:");
  for (int i = 0; i < m->ninertia; i++) fprintf(stderr, "%s %s", i ? "," : "", m->inertia[i].name);
  fputc('\n', stderr);
}

static void write_csv(FILE *f, const dtModel *m, const dtSweepResult *r) {
  fputs("freq_hz,branch,converged,periods", f);
  for (int s = 0; s < r->nsensor; s++) {
    const char *n = m->sensor[s].name;
    fprintf(f, ",%s_mean", n);
    for (int h = 1; h <= r->nharm; h++) fprintf(f, ",%s_amp%d", n, h);
    fprintf(f, ",%s_phase1,%s_p2p", n, n);
  }
  fputc('\n', f);
  for (int i = 0; i < r->npts; i++) {
    fprintf(f, "%.10g,%s,%d,%d", r->freq[i], dt_sweep_branch_name(r->branch[i]), r->converged[i],
            r->periods[i]);
    for (int s = 0; s < r->nsensor; s++) {
      fprintf(f, ",%.10g", r->mean[(long)i * r->nsensor + s]);
      for (int h = 0; h < r->nharm; h++) fprintf(f, ",%.10g", r->amp[dt_sweep_idx(r, i, s, h)]);
      fprintf(f, ",%.10g,%.10g", r->phase[dt_sweep_idx(r, i, s, 0)], r->p2p[(long)i * r->nsensor + s]);
    }
    fputc('\n', f);
  }
}

static cJSON *num(double v) { return isfinite(v) ? cJSON_CreateNumber(v) : cJSON_CreateNull(); }

static char *json_text(const dtModel *m, const dtSweepResult *r, const char *model, int excite,
                       const dtSweepOptions *o) {
  cJSON *j = cJSON_CreateObject();
  cJSON_AddStringToObject(j, "model", model);
  cJSON_AddStringToObject(j, "excite", m->inertia[excite].name);
  cJSON_AddNumberToObject(j, "amp", r->amp_used);
  cJSON_AddStringToObject(j, "amp_note", r->amp_note);
  cJSON_AddStringToObject(j, "start",
                          r->start_used == DT_SWEEP_START_OP ? "operating point"
                          : r->start_used < 0                ? "given state"
                                                             : "initial state");
  cJSON_AddBoolToObject(j, "linear_start", r->guess_used);
  cJSON *notes = cJSON_AddArrayToObject(j, "notes");
  if (r->start_note[0]) cJSON_AddItemToArray(notes, cJSON_CreateString(r->start_note));
  if (r->time_note[0]) cJSON_AddItemToArray(notes, cJSON_CreateString(r->time_note));
  cJSON_AddBoolToObject(j, "up_down", o->up_down);
  cJSON_AddNumberToObject(j, "harmonics", r->nharm);
  cJSON_AddNumberToObject(j, "tol", r->opt.tol);
  cJSON_AddNumberToObject(j, "max_periods", r->opt.max_periods);
  cJSON_AddNumberToObject(j, "samples_per_period", r->opt.samples);
  cJSON_AddNumberToObject(j, "rtol", r->opt.rtol);
  cJSON_AddNumberToObject(j, "atol", r->opt.atol);
  cJSON_AddNumberToObject(j, "threads", r->threads_used);
  cJSON_AddNumberToObject(j, "wall_s", r->wall_s);
  cJSON_AddNumberToObject(j, "steps", (double)r->steps);
  int nc = 0;
  for (int i = 0; i < r->npts; i++) nc += !r->converged[i];
  cJSON_AddNumberToObject(j, "not_converged", nc);
  cJSON *sens = cJSON_AddArrayToObject(j, "sensors");
  for (int s = 0; s < r->nsensor; s++) {
    cJSON *e = cJSON_CreateObject();
    cJSON_AddStringToObject(e, "name", m->sensor[s].name);
    cJSON_AddStringToObject(e, "unit", dt_sensor_unit(m, s));
    cJSON_AddBoolToObject(e, "compared", r->compared[s]);
    double lo, hi;
    if (o->up_down && dt_sweep_band(r, s, 0.05, &lo, &hi)) {
      cJSON *b = cJSON_AddObjectToObject(e, "hysteresis");
      cJSON_AddNumberToObject(b, "f_lo", lo);
      cJSON_AddNumberToObject(b, "f_hi", hi);
    } else {
      cJSON_AddNullToObject(e, "hysteresis");
    }
    cJSON_AddItemToArray(sens, e);
  }
  cJSON *pts = cJSON_AddArrayToObject(j, "points");
  for (int i = 0; i < r->npts; i++) {
    cJSON *p = cJSON_CreateObject();
    cJSON_AddNumberToObject(p, "freq_hz", r->freq[i]);
    cJSON_AddStringToObject(p, "branch", dt_sweep_branch_name(r->branch[i]));
    cJSON_AddBoolToObject(p, "converged", r->converged[i]);
    cJSON_AddNumberToObject(p, "periods", r->periods[i]);
    cJSON_AddItemToObject(p, "change", num(r->change[i]));
    cJSON *v = cJSON_AddObjectToObject(p, "sensors");
    for (int s = 0; s < r->nsensor; s++) {
      cJSON *e = cJSON_AddObjectToObject(v, m->sensor[s].name);
      cJSON_AddItemToObject(e, "mean", num(r->mean[(long)i * r->nsensor + s]));
      cJSON_AddItemToObject(e, "p2p", num(r->p2p[(long)i * r->nsensor + s]));
      cJSON *a = cJSON_AddArrayToObject(e, "amp"), *ph = cJSON_AddArrayToObject(e, "phase");
      for (int h = 0; h < r->nharm; h++) {
        cJSON_AddItemToArray(a, num(r->amp[dt_sweep_idx(r, i, s, h)]));
        cJSON_AddItemToArray(ph, num(r->phase[dt_sweep_idx(r, i, s, h)]));
      }
    }
    cJSON_AddItemToArray(pts, p);
  }
  char *txt = cJSON_Print(j);
  cJSON_Delete(j);
  return txt;
}

/* Write text (or the CSV when text is NULL) to path (cli/output.c: a
 * temporary file renamed, a special file in place).  0 or -1 (message printed). */
static int save(const char *path, const char *text, const dtModel *m, const dtSweepResult *r) {
  dtOut *o = dt_out_open("sweep", path);
  if (!o) return -1;
  if (text)
    fputs(text, dt_out_file(o));
  else
    write_csv(dt_out_file(o), m, r);
  return dt_out_commit(o) ? -1 : 0;
}

/* ---- terminal ---- */

static void print_table(const dtModel *m, const dtSweepResult *r, const char *model, int excite,
                        const dtSweepOptions *o) {
  printf("# sweep of %s: %.6g N.m cos(2 pi f t) on '%s' (%s); loads at their means; start: %s\n", model,
         r->amp_used, m->inertia[excite].name, r->amp_note,
         r->start_used == DT_SWEEP_START_OP ? "operating point"
         : r->start_used < 0                ? "given state"
                                            : "the model's initial state");
  if (r->start_note[0]) printf("# note: %s\n", r->start_note);
  if (r->time_note[0]) printf("# note: %s\n", r->time_note);
  printf(
      "# %d points %g..%g Hz%s%s, %d harmonics, periodic within %g of p2p (at most %d "
      "periods), rtol %g, atol %g; %.3f s wall, %d thread%s, %ld steps\n",
      r->npts, o->f0, o->f1, o->log_spacing ? " (log)" : "",
      o->up_down ? ", up then down (continuation)" : ", independent", r->nharm, r->opt.tol,
      r->opt.max_periods, r->opt.rtol, r->opt.atol, r->wall_s, r->threads_used,
      r->threads_used == 1 ? "" : "s", r->steps);
  printf("# first-harmonic amplitude per sensor; '*': not periodic within the tolerance\n");
  printf("%10s %6s %4s %7s", "freq_hz", "branch", "conv", "periods");
  for (int s = 0; s < r->nsensor; s++) {
    char h[160];
    snprintf(h, sizeof h, "%s[%s]", m->sensor[s].name, dt_sensor_unit(m, s));
    printf(" %13s", h);
  }
  putchar('\n');
  for (int i = 0; i < r->npts; i++) {
    printf("%10.4g %6s %4s %7d", r->freq[i], dt_sweep_branch_name(r->branch[i]),
           r->converged[i] ? "yes" : "no*", r->periods[i]);
    for (int s = 0; s < r->nsensor; s++) {
      char h[160];
      snprintf(h, sizeof h, "%s[%s]", m->sensor[s].name, dt_sensor_unit(m, s));
      int w = (int)strlen(h) > 13 ? (int)strlen(h) : 13;
      printf(" %*.5g", w, r->amp[dt_sweep_idx(r, i, s, 0)]);
    }
    putchar('\n');
  }
  for (int s = 0; s < r->nsensor; s++) {
    int best = 0;
    for (int i = 1; i < r->npts; i++)
      if (r->amp[dt_sweep_idx(r, i, s, 0)] > r->amp[dt_sweep_idx(r, best, s, 0)]) best = i;
    printf("# %s: largest first harmonic %.5g %s at %.6g Hz (%s)", m->sensor[s].name,
           r->amp[dt_sweep_idx(r, best, s, 0)], dt_sensor_unit(m, s), r->freq[best],
           dt_sweep_branch_name(r->branch[best]));
    double lo, hi;
    if (o->up_down && dt_sweep_band(r, s, 0.05, &lo, &hi))
      printf(
          "; up and down branches differ (> 5 %%) between %.6g and %.6g Hz: jump down near %.6g Hz "
          "sweeping down, jump up near %.6g Hz sweeping up",
          lo, hi, lo, hi);
    putchar('\n');
  }
}

/* ---- plots ---- */

/* Per sensor sweep_<sensor>.png: amplitude of every harmonic against
 * frequency on a logarithmic axis (6 decades below the largest), one colour
 * per harmonic, up branches solid, down dashed; points that are not
 * periodic within the tolerance marked.  A sensor whose harmonics all
 * vanish (a constant) gets a linear axis. */
static int plot_all(const char *dir, const dtModel *m, const dtSweepResult *r, const char *model, int excite,
                    dtError *err) {
  int nb = r->branch[0] == DT_SWEEP_UP ? 2 : 1, per = r->npts / nb, H = r->nharm;
  if (H > 8) H = 8;
  int nser = nb * H + 1;
  double *x = malloc((size_t)r->npts * sizeof *x), *y = malloc((size_t)r->npts * (H + 1) * sizeof *y);
  dtPlotSeries *ser = calloc((size_t)nser, sizeof *ser);
  char(*lab)[48] = calloc((size_t)nser, sizeof *lab);
  if (!x || !y || !ser || !lab) {
    free(x);
    free(y);
    free(ser);
    free(lab);
    return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  }
  /* both branches in ascending frequency (the down branch is stored descending) */
  for (int b = 0; b < nb; b++)
    for (int q = 0; q < per; q++) x[b * per + q] = r->freq[b == 0 ? q : r->npts - 1 - q];
  int rc = 0;
  for (int s = 0; s < r->nsensor && rc == 0; s++) {
    int k = 0, nnc = 0;
    double big = 0.0, level = 0.0;
    for (int h = 0; h < H; h++)
      for (int b = 0; b < nb; b++, k++) {
        double *yy = y + ((long)h * nb + b) * per;
        for (int q = 0; q < per; q++) {
          int i = b == 0 ? q : r->npts - 1 - q;
          yy[q] = r->amp[dt_sweep_idx(r, i, s, h)];
          big = fmax(big, yy[q]);
          level = fmax(level, fabs(r->mean[(long)i * r->nsensor + s]));
        }
        const char *hn = h == 0 ? "1st" : h == 1 ? "2nd" : h == 2 ? "3rd" : NULL;
        char hb[16];
        if (!hn) {
          snprintf(hb, sizeof hb, "%dth", h + 1);
          hn = hb;
        }
        snprintf(lab[k], sizeof lab[k], "%s harmonic%s", hn, nb == 2 ? (b == 0 ? ", up" : ", down") : "");
        ser[k] = (dtPlotSeries){.n = per,
                                .x = x + b * per,
                                .y = yy,
                                .label = lab[k],
                                .style = b == 0 ? DT_PLOT_LINE : DT_PLOT_DASHED,
                                .color = h};
      }
    /* the first harmonic of the points that did not settle */
    double *yn = y + (long)H * nb * per;
    double *xs = malloc((size_t)r->npts * sizeof *xs);
    if (!xs) {
      rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
      break;
    }
    for (int i = 0; i < r->npts; i++)
      if (!r->converged[i]) {
        xs[nnc] = r->freq[i];
        yn[nnc++] = r->amp[dt_sweep_idx(r, i, s, 0)];
      }
    if (nnc) {
      snprintf(lab[k], sizeof lab[k], "not periodic within tol");
      ser[k++] =
          (dtPlotSeries){.n = nnc, .x = xs, .y = yn, .label = lab[k - 1], .style = DT_PLOT_MARKS, .color = 6};
    }
    int logy = big > 1e-12 * (1.0 + level);
    char path[4096], title[512], ylab[256];
    snprintf(path, sizeof path, "%s/sweep_%s.png", dir, m->sensor[s].name);
    snprintf(title, sizeof title, "%s: %s, %.4g N.m cos(2 pi f t) on %s", model, m->sensor[s].name,
             r->amp_used, m->inertia[excite].name);
    snprintf(ylab, sizeof ylab, "%s harmonic amplitude [%s]", m->sensor[s].name, dt_sensor_unit(m, s));
    dtPlotFrame fr = {.title = title,
                      .xlabel = "excitation frequency [Hz]",
                      .ylabel = ylab,
                      .logy = logy,
                      .fixed_y = logy,
                      .ymin = big * 1e-6,
                      .ymax = big * 2.0,
                      .legend_outside = k > 4};
    rc = dt_plot_xy(path, &fr, k, ser, err);
    free(xs);
    if (rc == 0) fprintf(stderr, "dtsim sweep: wrote %s\n", path);
  }
  free(x);
  free(y);
  free(ser);
  free(lab);
  return rc;
}

/* ---- arguments ---- */

static int parse_int(const char *opt, const char *v, int lo, int hi, int *out) {
  double x;
  if (dt_cli_double("sweep", opt, v, &x)) return 2;
  if (x != floor(x) || x < lo || x > hi) {
    fprintf(stderr, "dtsim sweep: %s must be an integer %d..%d, got '%s'\n", opt, lo, hi, v);
    return 2;
  }
  *out = (int)x;
  return 0;
}

static int parse_range(const char *v, double *f0, double *f1) {
  char *end = NULL;
  if (!v) {
    fprintf(stderr, "dtsim sweep: --freq needs F0:F1 [Hz]\n");
    return 2;
  }
  *f0 = strtod(v, &end);
  if (end == v || *end != ':') goto bad;
  const char *b = end + 1;
  *f1 = strtod(b, &end);
  if (end == b || *end) goto bad;
  if (!(isfinite(*f0) && isfinite(*f1) && *f0 > 0 && *f1 > *f0)) {
    fprintf(stderr, "dtsim sweep: --freq %s: need 0 < F0 < F1 [Hz]\n", v);
    return 2;
  }
  return 0;
bad:
  fprintf(stderr, "dtsim sweep: --freq expects F0:F1 in Hz (e.g. 20:400), got '%s'\n", v);
  return 2;
}

int dt_cmd_sweep(int argc, char **argv) {
  const char *model = NULL, *excite = NULL, *csv = NULL, *json = NULL, *plot = NULL;
  const char **sets = calloc((size_t)argc + 1, sizeof *sets);
  int nsets = 0, status = 0, have_freq = 0, have_points = 0;
  dtSweepOptions o = {.threads = 2};
  dtModel *m = NULL;
  dtSweepResult r = {0};
  char *jtxt = NULL;
  if (!sets) return 5;
  dtCliDataPath dpath = {.n = 0};
  for (int i = 1; i < argc; i++) {
    int dps;
    if (dt_cli_data_path_opt(&dpath, "sweep", argc, argv, &i, &dps)) {
      if ((status = dps)) goto done;
      continue;
    }
    const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
    int flag = strcmp(a, "--up-down") == 0 || strcmp(a, "--log") == 0;
    if (!flag && a[0] == '-' && a[1] && !v) {
      fprintf(stderr, "dtsim sweep: %s needs a value\n%s", a, sweep_usage);
      status = 2;
      goto done;
    }
    if (strcmp(a, "--up-down") == 0)
      o.up_down = 1;
    else if (strcmp(a, "--log") == 0)
      o.log_spacing = 1;
    else if (strcmp(a, "--excite") == 0)
      excite = argv[++i];
    else if (strcmp(a, "--freq") == 0) {
      if ((status = parse_range(argv[++i], &o.f0, &o.f1))) goto done;
      have_freq = 1;
    } else if (strcmp(a, "--points") == 0) {
      if ((status = parse_int(a, argv[++i], 2, 1000000, &o.points))) goto done;
      have_points = 1;
    } else if (strcmp(a, "--harmonics") == 0) {
      if ((status = parse_int(a, argv[++i], 1, 1000, &o.harmonics))) goto done;
    } else if (strcmp(a, "--threads") == 0) {
      if ((status = parse_int(a, argv[++i], 1, 64, &o.threads))) goto done;
    } else if (strcmp(a, "--max-periods") == 0) {
      if ((status = parse_int(a, argv[++i], 2, 100000000, &o.max_periods))) goto done;
    } else if (strcmp(a, "--chunk") == 0) {
      if ((status = parse_int(a, argv[++i], 2, 1000000, &o.chunk))) goto done;
    } else if (strcmp(a, "--samples") == 0) {
      if ((status = parse_int(a, argv[++i], 8, 100000, &o.samples))) goto done;
    } else if (strcmp(a, "--amp") == 0 || strcmp(a, "--tol") == 0 || strcmp(a, "--rtol") == 0 ||
               strcmp(a, "--atol") == 0) {
      double x;
      if ((status = dt_cli_double("sweep", a, argv[++i], &x))) goto done;
      if (!(x > 0)) {
        fprintf(stderr, "dtsim sweep: %s must be > 0, got %s\n", a, argv[i]);
        status = 2;
        goto done;
      }
      if (strcmp(a, "--amp") == 0)
        o.amp = x;
      else if (strcmp(a, "--tol") == 0)
        o.tol = x;
      else if (strcmp(a, "--rtol") == 0)
        o.rtol = x;
      else
        o.atol = x;
    } else if (strcmp(a, "--start") == 0) {
      const char *s = argv[++i];
      if (strcmp(s, "auto") == 0)
        o.start = DT_SWEEP_START_AUTO;
      else if (strcmp(s, "op") == 0)
        o.start = DT_SWEEP_START_OP;
      else if (strcmp(s, "initial") == 0)
        o.start = DT_SWEEP_START_INITIAL;
      else {
        fprintf(stderr, "dtsim sweep: --start must be auto, op or initial, got '%s'\n", s);
        status = 2;
        goto done;
      }
    } else if (strcmp(a, "-o") == 0 || strcmp(a, "--output") == 0)
      csv = argv[++i];
    else if (strcmp(a, "--json") == 0)
      json = argv[++i];
    else if (strcmp(a, "--plot") == 0)
      plot = argv[++i];
    else if (strcmp(a, "--set") == 0)
      sets[nsets++] = argv[++i];
    else if (strncmp(a, "--set=", 6) == 0)
      sets[nsets++] = a + 6;
    else if (a[0] == '-' && a[1]) {
      fprintf(stderr, "dtsim sweep: unknown option '%s'\n%s", a, sweep_usage);
      status = 2;
      goto done;
    } else if (!model)
      model = a;
    else {
      fprintf(stderr, "dtsim sweep: unexpected argument '%s' (one model file)\n%s", a, sweep_usage);
      status = 2;
      goto done;
    }
  }
  if (!model || !excite || !have_freq || !have_points) {
    fprintf(stderr, "dtsim sweep: missing %s\n%s",
            !model       ? "MODEL.yaml"
            : !excite    ? "--excite INERTIA"
            : !have_freq ? "--freq F0:F1"
                         : "--points N",
            sweep_usage);
    status = 2;
    goto done;
  }
  dtError err;
  dt_error_clear(&err);
  if ((status = dt_cli_data_path_env(&dpath, "sweep"))) goto done;
  m = dt_model_load_paths(model, sets, nsets, dpath.dir, dpath.n, &err);
  if (!m) {
    status = dt_cli_report(&err);
    goto done;
  }
  o.excite = dt_model_inertia(m, excite);
  if (o.excite < 0) {
    unknown_inertia(m, excite);
    status = 2;
    goto done;
  }
  /* outputs checked before the (long) sweep */
  if ((csv && dt_out_check("sweep", csv)) || (json && dt_out_check("sweep", json))) {
    status = 4;
    goto done;
  }
  if (plot) {
    struct stat st;
    if (stat(plot, &st) != 0 && mkdir(plot, 0777) != 0) {
      fprintf(stderr, "dtsim sweep: cannot create plot directory '%s': %s\n", plot, strerror(errno));
      status = 4;
      goto done;
    }
    if (stat(plot, &st) != 0 || !S_ISDIR(st.st_mode) || access(plot, W_OK) != 0) {
      fprintf(stderr, "dtsim sweep: cannot write into plot directory '%s'\n", plot);
      status = 4;
      goto done;
    }
  }
  int rc = dt_sweep(m, &o, &r, &err);
  if (rc) {
    status = dt_cli_report(&err);
    goto done;
  }
  print_table(m, &r, model, o.excite, &o);
  fflush(stdout);
  int nc = 0;
  for (int i = 0; i < r.npts; i++) nc += !r.converged[i];
  if (nc)
    fprintf(stderr,
            "dtsim sweep: warning: %d of %d points not periodic within the tolerance after "
            "%d periods (flagged converged=0); try --max-periods or --tol\n",
            nc, r.npts, r.opt.max_periods);
  if (r.start_note[0]) fprintf(stderr, "dtsim sweep: note: %s\n", r.start_note);
  if (r.time_note[0]) fprintf(stderr, "dtsim sweep: note: %s\n", r.time_note);
  if (csv && save(csv, NULL, m, &r)) status = 4;
  if (json) {
    jtxt = json_text(m, &r, model, o.excite, &o);
    if (!jtxt || save(json, jtxt, m, &r)) status = 4;
  }
  if (plot && plot_all(plot, m, &r, m->name && m->name[0] ? m->name : model, o.excite, &err)) {
    dt_cli_report(&err);
    status = status ? status : 4;
  }
done:
  free(jtxt);
  dt_sweep_free(&r);
  dt_model_free(m);
  free(sets);
  return status;
}
