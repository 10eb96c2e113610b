/* dtsim: writers of a stepped-sine sweep (analysis/dt_sweep_write.h): the
 * terminal table, CSV, JSON and PLplot figures of `dtsim sweep`.  Moved from
 * cli/cmd_sweep.c; the bytes written are unchanged. */
#include <math.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cjson/cJSON.h>

#include "../models/dt_model_api.h"
#include "../core/dt_file_write.h"
#include "dt_plot_xy.h"
#include "dt_sweep_write.h"

typedef struct CsvCtx {
  const dtModel *m;
  const dtSweepResult *r;
} CsvCtx;

static int write_csv(FILE *f, const void *ctx) {
  const dtModel *m = ((const CsvCtx *)ctx)->m;
  const dtSweepResult *r = ((const CsvCtx *)ctx)->r;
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
  return ferror(f) != 0;
}

int dt_sweep_write_csv(const char *path, const dtModel *m, const dtSweepResult *r, dtError *err) {
  CsvCtx c = {m, r};
  return dt_file_write(path, write_csv, &c, err);
}

static cJSON *num(double v) { return isfinite(v) ? cJSON_CreateNumber(v) : cJSON_CreateNull(); }

int dt_sweep_write_json(const char *path, const char *model, const dtModel *m, const dtSweepResult *r,
                        int excite, const dtSweepOptions *o, dtError *err) {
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
  if (r->param_note[0]) cJSON_AddItemToArray(notes, cJSON_CreateString(r->param_note));
  if (r->load_note[0]) cJSON_AddItemToArray(notes, cJSON_CreateString(r->load_note));
  cJSON_AddItemToObject(j, "order", num(o->order > 0 ? o->order : NAN));
  cJSON *par = cJSON_AddArrayToObject(j, "parametric_hz");
  for (int k = 0; k < r->nparam; k++) cJSON_AddItemToArray(par, cJSON_CreateNumber(r->fpar[k]));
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
    cJSON_AddStringToObject(p, "criterion", dt_sweep_criterion_name(r->criterion[i]));
    if (r->criterion[i] == DT_SWEEP_COMMON) cJSON_AddNumberToObject(p, "common_periods", r->common[i]);
    cJSON_AddItemToObject(p, "load_scale", num(r->load_scale[i]));
    cJSON_AddItemToObject(p, "speed", num(r->speed[i]));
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
  int rc = txt ? dt_file_write_text(path, txt, err)
               : dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory for '%s'", path);
  free(txt);
  return rc;
}

int dt_sweep_print(const dtModel *m, const dtSweepResult *r, const char *model, int excite,
                   const dtSweepOptions *o, FILE *out, dtError *err) {
  fprintf(out, "# sweep of %s: %.6g N.m cos(2 pi f t) on '%s' (%s); loads at their means; start: %s\n", model,
          r->amp_used, m->inertia[excite].name, r->amp_note,
          r->start_used == DT_SWEEP_START_OP ? "operating point"
          : r->start_used < 0                ? "given state"
                                             : "the model's initial state");
  if (r->start_note[0]) fprintf(out, "# note: %s\n", r->start_note);
  if (r->time_note[0]) fprintf(out, "# note: %s\n", r->time_note);
  if (o->order > 0)
    fprintf(out, "# order %g of '%s': each point at the speed 2 pi f / %g, the mean loads scaled to give it\n",
            o->order, m->inertia[excite].name, o->order);
  dt_sweep_print_notes(r, "# ", out);
  fprintf(out,
          "# %d points %g..%g Hz%s%s, %d harmonics, periodic within %g of p2p (at most %d "
          "periods), rtol %g, atol %g; %.3f s wall, %d thread%s, %ld steps\n",
          r->npts, o->f0, o->f1, o->log_spacing ? " (log)" : "",
          o->up_down ? ", up then down (continuation)" : ", independent", r->nharm, r->opt.tol,
          r->opt.max_periods, r->opt.rtol, r->opt.atol, r->wall_s, r->threads_used,
          r->threads_used == 1 ? "" : "s", r->steps);
  fprintf(out, "# first-harmonic amplitude per sensor; '*': not periodic within the tolerance\n");
  fprintf(out, "%10s %6s %4s %7s", "freq_hz", "branch", "conv", "periods");
  for (int s = 0; s < r->nsensor; s++) {
    char h[160];
    snprintf(h, sizeof h, "%s[%s]", m->sensor[s].name, dt_sensor_unit(m, s));
    fprintf(out, " %13s", h);
  }
  fputc('\n', out);
  for (int i = 0; i < r->npts; i++) {
    fprintf(out, "%10.4g %6s %4s %7d", r->freq[i], dt_sweep_branch_name(r->branch[i]),
            r->converged[i] ? "yes" : "no*", r->periods[i]);
    for (int s = 0; s < r->nsensor; s++) {
      char h[160];
      snprintf(h, sizeof h, "%s[%s]", m->sensor[s].name, dt_sensor_unit(m, s));
      int w = (int)strlen(h) > 13 ? (int)strlen(h) : 13;
      fprintf(out, " %*.5g", w, r->amp[dt_sweep_idx(r, i, s, 0)]);
    }
    fputc('\n', out);
  }
  for (int s = 0; s < r->nsensor; s++) {
    int best = 0;
    for (int i = 1; i < r->npts; i++)
      if (r->amp[dt_sweep_idx(r, i, s, 0)] > r->amp[dt_sweep_idx(r, best, s, 0)]) best = i;
    fprintf(out, "# %s: largest first harmonic %.5g %s at %.6g Hz (%s)", m->sensor[s].name,
            r->amp[dt_sweep_idx(r, best, s, 0)], dt_sensor_unit(m, s), r->freq[best],
            dt_sweep_branch_name(r->branch[best]));
    double lo, hi;
    if (o->up_down && dt_sweep_band(r, s, 0.05, &lo, &hi))
      fprintf(out,
              "; up and down branches differ (> 5 %%) between %.6g and %.6g Hz: jump down near %.6g Hz "
              "sweeping down, jump up near %.6g Hz sweeping up",
              lo, hi, lo, hi);
    fputc('\n', out);
  }
  fflush(out); /* a full device shows only when the buffer is written */
  return ferror(out) ? dt_error_set(err, DT_ERR_IO, NULL, 0, 0, NULL, "cannot write the table: %s", strerror(errno ? errno : EIO)) : 0;
}

/* Per sensor sweep_<sensor>.png: amplitude of every harmonic against
 * frequency on a logarithmic axis (6 decades below the largest), one colour
 * per harmonic, up branches solid, down dashed; points that are not
 * periodic within the tolerance marked.  A sensor whose harmonics all
 * vanish (a constant) gets a linear axis. */
int dt_sweep_plot(const char *dir, const dtModel *m, const dtSweepResult *r, const char *model, int excite,
                  FILE *log, dtError *err) {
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
      ser[k] =
          (dtPlotSeries){.n = nnc, .x = xs, .y = yn, .label = lab[k], .style = DT_PLOT_MARKS, .color = 6};
      k++;
    }
    int logy = big > 1e-12 * (1.0 + level);
    /* harmonics at round-off (a constant sensor): drawn as the constant 0 */
    for (int q = 0; !logy && q < H * nb * per; q++) y[q] = 0.0;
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
                      .legend_outside = k > 4,
                      .note = logy ? NULL : "a constant: its harmonics are 0 to round-off"};
    rc = dt_plot_xy(path, &fr, k, ser, err);
    free(xs);
    if (rc == 0 && log) fprintf(log, "dtsim sweep: wrote %s\n", path);
  }
  free(x);
  free(y);
  free(ser);
  free(lab);
  return rc;
}
