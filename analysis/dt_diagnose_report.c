/* dtsim diagnose: the report directory (PNG plots through PLplot,
 * analysis/dt_plot.h): per channel measured vs simulated before/after and
 * the residuals; residual spectra before/after against the noise floor; the
 * localisation evidence in time and in state (residual energy against the
 * torque of the element the verdict or the screening points at). */
#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../models/dt_model_api.h"
#include "dt_diagnose.h"
#include "dt_plot.h"
#include "dt_residual.h"

/* File-name-safe copy of a sensor name. */
static void safe_name(const char *s, char *out, size_t size) {
  size_t k = 0;
  for (; *s && k + 1 < size; s++)
    out[k++] = (isalnum((unsigned char)*s) || *s == '_' || *s == '-') ? *s : '_';
  out[k] = '\0';
}

static int plot(const char *dir, const char *file, const char *title, const char *xl, const char *yl, int ns,
                const int *np, const double *const *x, const double *const *y, const char *const *lab,
                dtError *err) {
  char path[4096];
  snprintf(path, sizeof path, "%s/%s", dir, file);
  return dt_plot_lines(path, title, xl, yl, ns, np, x, y, lab, err);
}

int dt_diag_plots(const char *dir, const dtDiagPlotData *pd, dtError *err) {
  const dtRecording *r = pd->rec;
  long n = r->n;
  int nch = r->nch, rc = 0;
  double *ym = malloc((size_t)n * sizeof *ym), *y0 = malloc((size_t)n * sizeof *y0),
         *y1 = malloc((size_t)n * sizeof *y1);
  double *res0 = malloc((size_t)dt_fit_nres(r, n) * sizeof *res0),
         *res1 = malloc((size_t)dt_fit_nres(r, n) * sizeof *res1);
  if (!ym || !y0 || !y1 || !res0 || !res1) {
    rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
    goto done;
  }
  dt_fit_chi2(r, pd->yhat_nom, 0, n, res0, NULL);
  if (pd->yhat_aug) dt_fit_chi2(r, pd->yhat_aug, 0, n, res1, NULL);
  const int npn = (int)n;
  for (int c = 0; c < nch && !rc; c++) {
    char nm[200], file[300], title[400];
    safe_name(r->name[c], nm, sizeof nm);
    /* measured vs simulated (offsets of speed channels applied, as fitted) */
    double off0 = 0, off1 = 0;
    for (long i = 0; i < n; i++) {
      ym[i] = r->y[(size_t)i * (size_t)nch + (size_t)c];
      y0[i] = pd->yhat_nom[(size_t)i * (size_t)nch + (size_t)c];
      y1[i] = pd->yhat_aug ? pd->yhat_aug[(size_t)i * (size_t)nch + (size_t)c] : 0;
      off0 += ym[i] - y0[i];
      off1 += ym[i] - y1[i];
    }
    off0 = r->offset[c] ? off0 / (double)n : 0;
    off1 = r->offset[c] ? off1 / (double)n : 0;
    for (long i = 0; i < n; i++) {
      y0[i] += off0;
      y1[i] += off1;
    }
    const double *xs[3] = {r->t, r->t, r->t}, *ys[3] = {ym, y0, y1};
    const int np[3] = {npn, npn, npn};
    const char *lab[3] = {"measured", "nominal model", pd->yhat_aug ? "augmented model" : NULL};
    snprintf(file, sizeof file, "channel_%s.png", nm);
    snprintf(title, sizeof title, "%s: measured vs simulated", r->name[c]);
    char yl[300]; /* the channel with its sensor's unit */
    snprintf(yl, sizeof yl, "%s", r->name[c]);
    for (int s = 0; pd->model && s < pd->model->nsensor; s++)
      if (strcmp(pd->model->sensor[s].name, r->name[c]) == 0)
        snprintf(yl, sizeof yl, "%s [%s]", r->name[c], dt_sensor_unit(pd->model, s));
    rc = plot(dir, file, title, "time [s]", yl, pd->yhat_aug ? 3 : 2, np, xs, ys, lab, err);
    if (rc) break;
    /* weighted residuals */
    const double *rs[2] = {res0 + (size_t)c * (size_t)n, res1 + (size_t)c * (size_t)n};
    const char *rl[2] = {"before", "after"};
    snprintf(file, sizeof file, "residual_%s.png", nm);
    snprintf(title, sizeof title, "%s: residual / noise sigma", r->name[c]);
    rc = plot(dir, file, title, "time [s]", "residual / sigma", pd->yhat_aug ? 2 : 1, np, xs, rs, rl, err);
    if (rc) break;
    /* residual spectra (log10 of power over the white-noise floor) */
    long maxseg = 4096;
    while (maxseg > 64 && maxseg > n / 4) maxseg /= 2;
    double *f0 = NULL, *p0 = NULL, *f1 = NULL, *p1 = NULL;
    double dt = r->dt;
    long nf = dt_psd_welch(rs[0], n, dt, maxseg, &f0, &p0);
    long nf1 = pd->yhat_aug ? dt_psd_welch(rs[1], n, dt, maxseg, &f1, &p1) : 0;
    if (nf > 2) {
      for (long k = 0; k < nf; k++) p0[k] = log10(fmax(p0[k] * 0.5 / dt, 1e-6));
      for (long k = 0; k < nf1; k++) p1[k] = log10(fmax(p1[k] * 0.5 / dt, 1e-6));
      const double *fx[2] = {f0 + 1, f1 ? f1 + 1 : NULL}, *fy[2] = {p0 + 1, p1 ? p1 + 1 : NULL};
      const int fn[2] = {(int)nf - 1, (int)nf1 - 1};
      snprintf(file, sizeof file, "spectrum_%s.png", nm);
      snprintf(title, sizeof title, "%s: residual spectrum (0 = noise floor)", r->name[c]);
      rc = plot(dir, file, title, "frequency [Hz]", "log10 power / noise floor", nf1 > 2 ? 2 : 1, fn, fx, fy,
                rl, err);
    }
    free(f0);
    free(p0);
    free(f1);
    free(p1);
  }
  /* localisation in time */
  if (!rc && pd->nwin > 1) {
    int has_after = pd->win_ratio_after && isfinite(pd->win_ratio_after[0]);
    const double *xs[2] = {pd->win_t, pd->win_t}, *ys[2] = {pd->win_ratio, pd->win_ratio_after};
    const int np[2] = {pd->nwin, pd->nwin};
    const char *lab[2] = {"before", "after"};
    rc = plot(dir, "localisation_time.png", "residual rms / noise sigma per time window", "time [s]",
              "rms / sigma", has_after ? 2 : 1, np, xs, ys, lab, err);
  }
  /* localisation in state: residual energy against the element's torque */
  if (!rc && pd->state_T) {
    enum { NB = 40 };
    double rms = 0;
    for (long i = 0; i < n; i++) rms += pd->state_T[i] * pd->state_T[i];
    rms = sqrt(rms / (double)n);
    double tmin = HUGE_VAL, tmax = -HUGE_VAL;
    for (long i = 0; i < n; i++) {
      tmin = fmin(tmin, pd->state_T[i]);
      tmax = fmax(tmax, pd->state_T[i]);
    }
    if (rms > 0 && tmax > tmin) {
      double bx[NB], b0[NB], b1[NB];
      long cnt[NB] = {0};
      for (int b = 0; b < NB; b++) {
        b0[b] = b1[b] = 0;
        bx[b] = tmin + (tmax - tmin) * (b + 0.5) / NB;
      }
      for (long i = 0; i < n; i++) {
        int b = (int)((pd->state_T[i] - tmin) / (tmax - tmin) * NB);
        if (b >= NB) b = NB - 1;
        if (b < 0) b = 0;
        double e0 = 0, e1 = 0;
        for (int c = 0; c < nch; c++) {
          double v0 = res0[(size_t)c * (size_t)n + (size_t)i], v1 = res1[(size_t)c * (size_t)n + (size_t)i];
          e0 += v0 * v0;
          e1 += v1 * v1;
        }
        b0[b] += e0 / nch;
        b1[b] += e1 / nch;
        cnt[b]++;
      }
      for (int b = 0; b < NB; b++) {
        b0[b] = cnt[b] ? b0[b] / (double)cnt[b] : NAN;
        b1[b] = cnt[b] ? b1[b] / (double)cnt[b] : NAN;
      }
      const double *xs[2] = {bx, bx}, *ys[2] = {b0, b1};
      const int np[2] = {NB, NB};
      const char *lab[2] = {"before", "after"};
      char title[300];
      snprintf(title, sizeof title, "residual energy vs torque of %s (reversal at 0)", pd->state_element);
      rc = plot(dir, "localisation_state.png", title, "element torque [N.m]", "mean (residual/sigma)^2",
                pd->yhat_aug ? 2 : 1, np, xs, ys, lab, err);
    }
  }
done:
  free(ym);
  free(y0);
  free(y1);
  free(res0);
  free(res1);
  return rc;
}
