/* dtsim: reports of a spline comparison (see dt_compare.h): the side-by-side
 * table, the JSON file and the overlay plots (time traces, spectra). */
#include "dt_compare.h"

#include <cjson/cJSON.h>
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "../core/dt_file_write.h"
#include "dt_plot.h"
#include "dt_plot_xy.h"

#define MAX_MODE_ROWS 12
#define TRACE_MAX     2000 /* samples of a time trace plot */

static const dtCmpRun *var_run(const dtCompare *c, const dtCmpVariant *v) {
  return (v->skipped || v->run < 0 || c->run[v->run].status) ? NULL : &c->run[v->run];
}

/* ------------------------------------------------------------ spectrum */

/* In-place iterative radix-2 FFT of (re, im), n a power of two. */
static void fft(double *re, double *im, long n) {
  for (long i = 1, j = 0; i < n; i++) {
    long bit = n >> 1;
    for (; j & bit; bit >>= 1) j ^= bit;
    j ^= bit;
    if (i < j) {
      double t = re[i];
      re[i] = re[j];
      re[j] = t;
      t = im[i];
      im[i] = im[j];
      im[j] = t;
    }
  }
  for (long len = 2; len <= n; len <<= 1) {
    double ang = -2.0 * M_PI / (double)len;
    double wr = cos(ang), wi = sin(ang);
    for (long i = 0; i < n; i += len) {
      double cr = 1.0, ci = 0.0;
      for (long k = 0; k < len / 2; k++) {
        long a = i + k, b = i + k + len / 2;
        double xr = re[b] * cr - im[b] * ci, xi = re[b] * ci + im[b] * cr;
        re[b] = re[a] - xr;
        im[b] = im[a] - xi;
        re[a] += xr;
        im[a] += xi;
        double t = cr * wr - ci * wi;
        ci = cr * wi + ci * wr;
        cr = t;
      }
    }
  }
}

int dt_compare_spectrum(const double *x, long n, long stride, double dt, double **f, double **amp, long *nf,
                        dtError *err) {
  *f = *amp = NULL;
  *nf = 0;
  if (n < 8 || !(dt > 0))
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL,
                        "spectrum: need at least 8 samples and dt > 0 (got %ld, %g)", n, dt);
  long N = 1;
  while (N * 2 <= n && N < (1L << 20)) N *= 2;
  const double *x0 = x + (size_t)(n - N) * (size_t)stride; /* the last N samples */
  double *re = malloc((size_t)N * sizeof *re), *im = calloc((size_t)N, sizeof *im);
  long nb = N / 2 + 1;
  *f = malloc((size_t)nb * sizeof **f);
  *amp = malloc((size_t)nb * sizeof **amp);
  if (!re || !im || !*f || !*amp) {
    free(re);
    free(im);
    free(*f);
    free(*amp);
    *f = *amp = NULL;
    return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  }
  double mean = 0.0, wsum = 0.0;
  for (long i = 0; i < N; i++) mean += x0[(size_t)i * (size_t)stride];
  mean /= (double)N;
  for (long i = 0; i < N; i++) {
    double w = 0.5 - 0.5 * cos(2.0 * M_PI * (double)i / (double)N);
    double xi = x0[(size_t)i * (size_t)stride];
    re[i] = w * (isfinite(xi) ? xi - mean : 0.0);
    wsum += w;
  }
  fft(re, im, N);
  for (long k = 0; k < nb; k++) {
    (*f)[k] = (double)k / ((double)N * dt);
    double a = hypot(re[k], im[k]) / wsum;
    (*amp)[k] = (k == 0 || k == N / 2) ? a : 2.0 * a;
  }
  *nf = nb;
  free(re);
  free(im);
  return 0;
}

/* ------------------------------------------------------------ text */

static void row_label(FILE *f, const char *s) { fprintf(f, "%-34.34s", s); }

static void cell(FILE *f, double v) {
  if (isfinite(v))
    fprintf(f, " %13.6g", v);
  else
    fprintf(f, " %13s", "-");
}

/* The frequency of reference mode i in variant v ("-" when unmatched). */
static double mode_cell(const dtCompare *c, const dtCmpSpline *s, int v, int i) {
  const dtCmpRun *V = var_run(c, &s->var[v]);
  if (!V || V->modes_status) return NAN;
  if (s->ref < 0 || !s->var[v].match) return i < V->nfreq ? V->freq[i] : NAN;
  int j = s->var[v].match[i];
  return j >= 0 ? V->freq[j] : NAN;
}

static void stat_rows(FILE *f, const dtCompare *c, const dtCmpSpline *s, int k, const char *name, int p2p) {
  static const char *const what[3] = {"rms", "peak", "p2p"};
  for (int w = 0; w < (p2p ? 3 : 2); w++) {
    char lab[300];
    snprintf(lab, sizeof lab, "%s %s [%s]", name, what[w], c->col_unit[k]);
    row_label(f, lab);
    for (int v = 0; v < s->nvar; v++) {
      const dtCmpRun *V = var_run(c, &s->var[v]);
      cell(f, !V ? NAN : w == 0 ? V->st[k].rms : w == 1 ? V->st[k].peak : V->st[k].p2p);
    }
    fputc('\n', f);
  }
}

void dt_compare_print(const dtCompare *c, FILE *f) {
  fprintf(f, "dtsim compare: %s, t_end %g s, steady state t >= %g s\n", c->model, c->t_end, c->steady_from);
  fprintf(f,
          "verdict rule: against the most detailed variant, a shift above %g %% of a mode up "
          "to %g Hz, a mode lost there, or a peak torque difference above %g %% condemns a "
          "simplification\n",
          c->shift_tol, c->band_hz, c->torque_tol);
  for (int si = 0; si < c->nspline; si++) {
    const dtCmpSpline *s = &c->sp[si];
    fprintf(f, "\nspline %s: %d teeth, G %s in the file; reference: %s\n", s->name, s->teeth,
            dt_compare_assume_name(s->G_file),
            s->ref >= 0 ? dt_compare_assume_name(s->var[s->ref].assume) : "none");
    row_label(f, "");
    for (int v = 0; v < s->nvar; v++) fprintf(f, " %13s", dt_compare_assume_name(s->var[v].assume));
    fputc('\n', f);
    row_label(f, "simulation");
    for (int v = 0; v < s->nvar; v++) {
      const dtCmpVariant *vv = &s->var[v];
      fprintf(f, " %13s", vv->skipped ? "skipped" : c->run[vv->run].status ? "failed" : "ok");
    }
    fputc('\n', f);
    /* modes in the reference's numbering */
    int nrow = 0;
    if (s->ref >= 0 && var_run(c, &s->var[s->ref]) && !c->run[s->var[s->ref].run].modes_status)
      nrow = c->run[s->var[s->ref].run].nfreq;
    else
      for (int v = 0; v < s->nvar; v++) {
        const dtCmpRun *V = var_run(c, &s->var[v]);
        if (V && !V->modes_status && V->nfreq > nrow) nrow = V->nfreq;
      }
    for (int i = 0; i < nrow && i < MAX_MODE_ROWS; i++) {
      char lab[64];
      snprintf(lab, sizeof lab, "mode %d [Hz]", i + 1);
      row_label(f, lab);
      for (int v = 0; v < s->nvar; v++) cell(f, mode_cell(c, s, v, i));
      fputc('\n', f);
    }
    if (nrow > MAX_MODE_ROWS) fprintf(f, "(%d more modes in the JSON report)\n", nrow - MAX_MODE_ROWS);
    for (int k = 0; k < c->nsensor_model; k++) stat_rows(f, c, s, k, c->col[k], 1);
    char nm[300];
    snprintf(nm, sizeof nm, "%s torque", s->name);
    stat_rows(f, c, s, s->col_torque, nm, 1);
    static const char *const cl[5] = {"teeth in contact min", "teeth in contact max", "partial contact [%]",
                                      "separated [%]", "full contact [%]"};
    for (int w = 0; w < 5; w++) {
      snprintf(nm, sizeof nm, "%s %s", s->name, cl[w]);
      row_label(f, nm);
      for (int v = 0; v < s->nvar; v++) {
        const dtCmpRun *V = var_run(c, &s->var[v]);
        double x = !V       ? NAN
                   : w == 0 ? V->c_min[si]
                   : w == 1 ? V->c_max[si]
                   : w == 2 ? 100.0 * V->c_partial[si]
                   : w == 3 ? 100.0 * V->c_sep[si]
                            : 100.0 * V->c_full[si];
        cell(f, x);
      }
      fputc('\n', f);
    }
    for (int v = 0; v < s->nvar; v++) {
      const dtCmpVariant *vv = &s->var[v];
      const char *a = dt_compare_assume_name(vv->assume);
      if (vv->skipped)
        fprintf(f, "%s skipped: %s\n", a, vv->why);
      else if (c->run[vv->run].status)
        fprintf(f, "%s failed: %s\n", a, c->run[vv->run].error);
      else if (c->run[vv->run].modes_status)
        fprintf(f, "%s: no modes: %s\n", a, c->run[vv->run].modes_error);
    }
    if (s->nverdict)
      for (int q = 0; q < s->nverdict; q++) fprintf(f, "verdict: %s\n", s->verdict[q].text);
    else
      fprintf(f, "verdict: %s\n", s->summary);
  }
}

/* ------------------------------------------------------------ JSON */

static void add_num(cJSON *o, const char *k, double v) {
  if (isfinite(v))
    cJSON_AddNumberToObject(o, k, v);
  else
    cJSON_AddNullToObject(o, k);
}

static cJSON *num_item(double v) { return isfinite(v) ? cJSON_CreateNumber(v) : cJSON_CreateNull(); }

static cJSON *stats_json(const dtCmpStats *st) {
  cJSON *o = cJSON_CreateObject();
  add_num(o, "rms", st->rms);
  add_num(o, "peak", st->peak);
  add_num(o, "p2p", st->p2p);
  add_num(o, "mean", st->mean);
  add_num(o, "min", st->min);
  add_num(o, "max", st->max);
  return o;
}

static cJSON *variant_json(const dtCompare *c, const dtCmpSpline *s, int si, const dtCmpVariant *vv) {
  cJSON *o = cJSON_CreateObject();
  cJSON_AddStringToObject(o, "G", dt_compare_assume_name(vv->assume));
  const dtCmpRun *R = vv->run >= 0 ? &c->run[vv->run] : NULL;
  if (vv->skipped) {
    cJSON_AddStringToObject(o, "status", "skipped");
    cJSON_AddStringToObject(o, "reason", vv->why);
    return o;
  }
  if (R->status) {
    cJSON_AddStringToObject(o, "status", "failed");
    cJSON_AddStringToObject(o, "reason", R->error);
    return o;
  }
  cJSON_AddStringToObject(o, "status", "ok");
  cJSON *md = cJSON_AddObjectToObject(o, "modes");
  if (R->modes_status) {
    cJSON_AddStringToObject(md, "error", R->modes_error);
  } else {
    cJSON *fa = cJSON_AddArrayToObject(md, "freq_hz"), *za = cJSON_AddArrayToObject(md, "zeta");
    cJSON *ga = cJSON_AddArrayToObject(md, "govern");
    for (int j = 0; j < R->nfreq; j++) {
      cJSON_AddItemToArray(fa, num_item(R->freq[j]));
      cJSON_AddItemToArray(za, num_item(R->zeta[j]));
      cJSON_AddItemToArray(ga, R->govern[j] >= 0 && R->govern[j] < c->nelem
                                   ? cJSON_CreateString(c->elem[R->govern[j]])
                                   : cJSON_CreateNull());
    }
    if (vv->match && s->ref >= 0) {
      const dtCmpRun *RR = &c->run[s->var[s->ref].run];
      cJSON *ma = cJSON_AddArrayToObject(md, "freq_hz_by_reference_mode");
      for (int i = 0; i < RR->nfreq; i++)
        cJSON_AddItemToArray(ma, vv->match[i] >= 0 ? num_item(R->freq[vv->match[i]]) : cJSON_CreateNull());
    }
  }
  cJSON *so = cJSON_AddObjectToObject(o, "sensors");
  for (int k = 0; k < c->nsensor_model; k++) cJSON_AddItemToObject(so, c->col[k], stats_json(&R->st[k]));
  cJSON *sp = cJSON_AddObjectToObject(o, "spline");
  cJSON_AddItemToObject(sp, "torque", stats_json(&R->st[s->col_torque]));
  add_num(sp, "teeth_min", R->c_min[si]);
  add_num(sp, "teeth_max", R->c_max[si]);
  add_num(sp, "partial_share", R->c_partial[si]);
  add_num(sp, "separation_share", R->c_sep[si]);
  add_num(sp, "full_share", R->c_full[si]);
  cJSON *st = cJSON_AddObjectToObject(o, "simulation");
  cJSON_AddNumberToObject(st, "steps", (double)R->steps);
  add_num(st, "wall_s", R->wall_s);
  cJSON_AddNumberToObject(st, "samples", (double)R->nrow);
  cJSON_AddNumberToObject(st, "steady_samples", (double)(R->nrow - R->steady0));
  return o;
}


int dt_compare_write_json(const dtCompare *c, const char *path, dtError *err) {
  cJSON *j = cJSON_CreateObject();
  if (!j) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  cJSON_AddStringToObject(j, "model", c->model);
  add_num(j, "t_end", c->t_end);
  add_num(j, "steady_from", c->steady_from);
  cJSON *ru = cJSON_AddObjectToObject(j, "rule");
  add_num(ru, "shift_pct", c->shift_tol);
  add_num(ru, "torque_pct", c->torque_tol);
  add_num(ru, "band_hz", c->band_hz);
  cJSON *se = cJSON_AddArrayToObject(j, "sensors");
  for (int k = 0; k < c->nsensor_model; k++) {
    cJSON *o = cJSON_CreateObject();
    cJSON_AddStringToObject(o, "name", c->col[k]);
    cJSON_AddStringToObject(o, "unit", c->col_unit[k]);
    cJSON_AddItemToArray(se, o);
  }
  cJSON *sa = cJSON_AddArrayToObject(j, "splines");
  for (int si = 0; si < c->nspline; si++) {
    const dtCmpSpline *s = &c->sp[si];
    cJSON *o = cJSON_CreateObject();
    cJSON_AddStringToObject(o, "name", s->name);
    cJSON_AddNumberToObject(o, "teeth", s->teeth);
    cJSON_AddStringToObject(o, "G_in_file", dt_compare_assume_name(s->G_file));
    if (s->ref >= 0)
      cJSON_AddStringToObject(o, "reference", dt_compare_assume_name(s->var[s->ref].assume));
    else
      cJSON_AddNullToObject(o, "reference");
    cJSON *va = cJSON_AddArrayToObject(o, "variants");
    for (int v = 0; v < s->nvar; v++) cJSON_AddItemToArray(va, variant_json(c, s, si, &s->var[v]));
    cJSON *vd = cJSON_AddArrayToObject(o, "verdicts");
    for (int q = 0; q < s->nverdict; q++) {
      const dtCmpVerdict *d = &s->verdict[q];
      cJSON *x = cJSON_CreateObject();
      cJSON_AddStringToObject(x, "G", dt_compare_assume_name(d->assume));
      cJSON_AddStringToObject(x, "against", dt_compare_assume_name(d->against));
      if (d->mode >= 0)
        cJSON_AddNumberToObject(x, "mode", d->mode + 1);
      else
        cJSON_AddNullToObject(x, "mode");
      add_num(x, "ref_freq_hz", d->f_ref);
      add_num(x, "freq_hz", d->f_var);
      add_num(x, "shift_pct", d->shift_pct);
      cJSON_AddNumberToObject(x, "removed_modes", d->removed);
      cJSON_AddNumberToObject(x, "modes_above_band", d->above_band);
      if (d->torque[0])
        cJSON_AddStringToObject(x, "torque", d->torque);
      else
        cJSON_AddNullToObject(x, "torque");
      add_num(x, "torque_pct", d->torque_pct);
      cJSON_AddBoolToObject(x, "compliant", d->compliant);
      cJSON_AddStringToObject(x, "text", d->text);
      cJSON_AddItemToArray(vd, x);
    }
    cJSON_AddStringToObject(o, "summary", s->summary);
    cJSON_AddItemToArray(sa, o);
  }
  char *txt = cJSON_Print(j);
  cJSON_Delete(j);
  if (!txt) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  int rc = dt_file_write_line(path, txt, err);
  free(txt);
  return rc;
}

/* ------------------------------------------------------------ plots */

static int make_dir(const char *dir, dtError *err) {
  struct stat sb;
  if (stat(dir, &sb) == 0) {
    if (S_ISDIR(sb.st_mode)) return 0;
    return dt_error_set(err, DT_ERR_IO, dir, 0, 0, NULL, "'%s' is not a directory", dir);
  }
  if (mkdir(dir, 0777) != 0)
    return dt_error_set(err, DT_ERR_IO, dir, 0, 0, NULL, "cannot create directory '%s': %s", dir,
                        strerror(errno));
  return 0;
}

static void file_part(char *out, size_t n, const char *s) {
  size_t k = 0;
  for (; *s && k + 1 < n; s++, k++) {
    char ch = *s;
    int ok = (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9') || ch == '-' ||
             ch == '_' || ch == '.';
    out[k] = ok ? ch : '_';
  }
  out[k] = '\0';
}

/* Time traces and spectra of column k for the variants of spline s. */
static int plot_column(const dtCompare *c, const dtCmpSpline *s, int k, const char *dir, int *nfiles,
                       dtError *err) {
  int nv = 0, rc = 0;
  double t0 = 0.0, t1 = 0.0, ts0 = HUGE_VAL; /* the traces' window; the spectra's start */
  long nspec = 0;
  int npts[DT_NASSUME];
  double *xs[DT_NASSUME] = {0}, *ys[DT_NASSUME] = {0}, *fs[DT_NASSUME] = {0}, *as[DT_NASSUME] = {0};
  long nf[DT_NASSUME] = {0};
  const char *lab[DT_NASSUME];
  for (int v = 0; v < s->nvar; v++) {
    const dtCmpRun *R = var_run(c, &s->var[v]);
    if (!R) continue;
    long n = R->nrow - R->steady0, nc = 1 + c->ncol;
    if (n < 2 || n > 2000000000L) continue;
    long first = R->steady0 + (n > TRACE_MAX ? n - TRACE_MAX : 0), nt = R->nrow - first;
    xs[nv] = malloc((size_t)n * sizeof(double));
    ys[nv] = malloc((size_t)n * sizeof(double));
    if (!xs[nv] || !ys[nv]) { /* freed at done: (entry nv included) */
      rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
      goto done;
    }
    const double *row = R->v + (size_t)R->steady0 * (size_t)nc;
    for (long q = 0; q < n; q++) {
      xs[nv][q] = row[(size_t)q * (size_t)nc];
      ys[nv][q] = row[(size_t)q * (size_t)nc + (size_t)(1 + k)];
    }
    double dt = n > 1 ? (xs[nv][n - 1] - xs[nv][0]) / (double)(n - 1) : 0.0;
    dtError e2;
    if (n >= 8 && dt > 0 && dt_compare_spectrum(ys[nv], n, 1, dt, &fs[nv], &as[nv], &nf[nv], &e2)) nf[nv] = 0;
    /* the spectrum's window: its last 2 (nf - 1) samples (a power of two) */
    if (nf[nv] > 1) {
      long N = 2 * (nf[nv] - 1);
      ts0 = fmin(ts0, xs[nv][n - N]);
      nspec = N;
    }
    /* the traces: the last TRACE_MAX samples (legible overlays) */
    if (first > R->steady0) {
      long sh = first - R->steady0;
      memmove(xs[nv], xs[nv] + sh, (size_t)nt * sizeof(double));
      memmove(ys[nv], ys[nv] + sh, (size_t)nt * sizeof(double));
    }
    t0 = xs[nv][0];
    t1 = xs[nv][nt - 1];
    npts[nv] = (int)nt;
    lab[nv] = dt_compare_assume_name(s->var[v].assume);
    nv++;
  }
  if (!nv) goto done;
  char fsp[200], fcol[300], path[2048], title[600], ylab[400];
  file_part(fsp, sizeof fsp, s->name);
  const char *cn = c->col[k];
  file_part(fcol, sizeof fcol, cn);
  snprintf(path, sizeof path, "%s/%s_time_%s.png", dir, fsp, fcol);
  snprintf(title, sizeof title, "%s, spline %s under each G (t = %.4g..%.4g s)", cn, s->name, t0, t1);
  snprintf(ylab, sizeof ylab, "%s [%s]", cn, c->col_unit[k]);
  rc = dt_plot_lines(path, title, "time [s]", ylab, nv, npts, (const double *const *)xs,
                     (const double *const *)ys, lab, err);
  if (rc) goto done;
  (*nfiles)++;
  /* spectra: log amplitude, floored 1e-9 below the largest */
  dtPlotSeries ser[DT_NASSUME];
  double amax = 0.0;
  int ns = 0;
  for (int v = 0; v < nv; v++)
    for (long q = 1; q < nf[v]; q++) amax = fmax(amax, as[v][q]);
  for (int v = 0; v < nv; v++) {
    if (nf[v] < 2) continue;
    for (long q = 0; q < nf[v]; q++)
      if (!(as[v][q] > 1e-9 * amax)) as[v][q] = NAN;
    ser[ns] = (dtPlotSeries){.n = (int)nf[v] - 1,
                             .x = fs[v] + 1,
                             .y = as[v] + 1,
                             .label = lab[v],
                             .style = v % 2 ? DT_PLOT_DASHED : DT_PLOT_LINE,
                             .color = v};
    ns++;
  }
  if (ns && amax > 0.0) {
    snprintf(path, sizeof path, "%s/%s_spectrum_%s.png", dir, fsp, fcol);
    char note[200];
    snprintf(title, sizeof title, "spectrum of %s, spline %s (Hann, t = %.4g..%.4g s)", cn, s->name, ts0, t1);
    snprintf(note, sizeof note, "the last %ld samples (a power of two) of the steady window t >= %.4g s",
             nspec, c->steady_from);
    snprintf(ylab, sizeof ylab, "amplitude of %s [%s]", cn, c->col_unit[k]);
    dtPlotFrame fr = {.title = title, .xlabel = "frequency [Hz]", .ylabel = ylab, .logy = 1, .note = note};
    rc = dt_plot_xy(path, &fr, ns, ser, err);
    if (rc == 0) (*nfiles)++;
  }
done:
  for (int v = 0; v < DT_NASSUME; v++) {
    free(xs[v]);
    free(ys[v]);
    free(fs[v]);
    free(as[v]);
  }
  return rc;
}

int dt_compare_plot(const dtCompare *c, const char *dir, int *nfiles, dtError *err) {
  int cnt = 0, rc = make_dir(dir, err);
  for (int si = 0; !rc && si < c->nspline; si++) {
    const dtCmpSpline *s = &c->sp[si];
    for (int k = 0; !rc && k < c->nsensor_model; k++) rc = plot_column(c, s, k, dir, &cnt, err);
    if (!rc) rc = plot_column(c, s, s->col_torque, dir, &cnt, err);
    if (!rc) rc = plot_column(c, s, s->col_contact, dir, &cnt, err);
  }
  if (nfiles) *nfiles = cnt;
  return rc;
}
