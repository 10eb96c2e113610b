/* dtsim: mode shape and load-sweep plots (see dt_plot_modes.h). */
#include "dt_plot_modes.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dt_plot_xy.h"

#define SHAPES_MAX 8  /* mode shapes drawn */
#define NAMES_MAX  40 /* inertias named on the axis (beyond: numbered) */
#define TRACKS_MAX 16 /* load-sweep lines drawn */

static int oom(dtError *err) { return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory"); }

/* The note on what is left out of the shapes plot. */
static void shapes_note(const dtModes *md, int drawn_last, char *note, size_t n) {
  size_t o = 0;
  note[0] = '\0';
  if (md->nrigid)
    o += (size_t)snprintf(note + o, n - o, "not drawn: %d rigid-body mode%s (a uniform rotation)", md->nrigid,
                          md->nrigid == 1 ? "" : "s");
  int nel = md->nmodes - md->nrigid, after = 0;
  for (int k = 0; k < md->nmodes; k++)
    if (!md->rigid[k] && md->number[k] > drawn_last) after++;
  if (after && o < n)
    snprintf(note + o, n - o, "%s%s %d-%d (%s)", o ? "; " : "not drawn: ", after == 1 ? "mode" : "modes",
             drawn_last + 1, nel,
             md->nshape < md->nmodes ? "shapes of the lowest only: --shapes" : "see --json");
}

int dt_plot_mode_shapes(const char *png_path, const dtModel *m, const dtModes *md, dtError *err) {
  int N = md->ninertia, ns = 0, last = 0;
  dtPlotSeries ser[2 * SHAPES_MAX];
  char lab[SHAPES_MAX][200];
  double *x = malloc(((size_t)N + 1) * sizeof *x);
  const char **names = calloc((size_t)N + 1, sizeof *names);
  if (!x || !names) {
    free(x);
    free(names);
    return oom(err);
  }
  for (int i = 0; i < N; i++) {
    x[i] = i + 1;
    names[i] = m->inertia[i].name;
  }
  for (int k = 0; k < md->nshape && ns < SHAPES_MAX; k++) {
    if (md->rigid[k]) continue;
    int g = md->govern[k];
    snprintf(lab[ns], sizeof lab[ns], "mode %d: %.5g Hz%s%.60s%s", md->number[k], md->freq_hz[k],
             g >= 0 ? " (" : "", g >= 0 ? m->elem[g].name : "", g >= 0 ? ")" : "");
    const double *y = md->shape + (size_t)k * md->ninertia;
    ser[2 * ns] =
        (dtPlotSeries){.n = N, .x = x, .y = y, .label = lab[ns], .style = DT_PLOT_LINE, .color = ns};
    ser[2 * ns + 1] =
        (dtPlotSeries){.n = N, .x = x, .y = y, .label = NULL, .style = DT_PLOT_MARKS, .color = ns};
    last = md->number[k];
    ns++;
  }
  int rc = 0;
  if (!ns) {
    rc = dt_error_set(err, DT_ERR_INPUT, png_path, 0, 0, NULL, "plot: no elastic mode with a shape to draw");
  } else {
    char title[300], note[300], xl[80];
    snprintf(title, sizeof title, "%s: mode shapes (normalised angle of every inertia)",
             m->name && m->name[0] ? m->name : "model");
    shapes_note(md, last, note, sizeof note);
    snprintf(xl, sizeof xl, N <= NAMES_MAX ? "inertia" : "inertia (file order; names in the JSON)");
    dtPlotFrame fr = {.title = title,
                      .xlabel = xl,
                      .ylabel = "normalised angle [-]",
                      .legend_outside = 1,
                      .xnames = N <= NAMES_MAX ? names : NULL,
                      .nxnames = N <= NAMES_MAX ? N : 0,
                      .note = note[0] ? note : NULL};
    rc = dt_plot_xy(png_path, &fr, 2 * ns, ser, err);
  }
  free(x);
  free(names);
  return rc;
}

/* ---- load sweep ---- */

void dt_mode_track_free(dtModeTrack *t) {
  free(t->scale);
  free(t->freq);
  free(t->brk);
  free(t->number);
  free(t->govern);
  free(t->shape);
  free(t->contact);
  memset(t, 0, sizeof *t);
}

int dt_mode_track_init(dtModeTrack *t, const dtModel *m, int cap, dtError *err) {
  memset(t, 0, sizeof *t);
  t->cap = cap;
  t->nin = m->ninertia;
  t->nel = m->nelem;
  t->scale = calloc((size_t)cap + 1, sizeof *t->scale);
  t->contact = calloc((size_t)m->nelem + 1, sizeof *t->contact);
  return t->scale && t->contact ? 0 : oom(err);
}

static double mac(const double *a, const double *b, int n) {
  double ab = 0, aa = 0, bb = 0;
  for (int i = 0; i < n; i++) {
    ab += a[i] * b[i];
    aa += a[i] * a[i];
    bb += b[i] * b[i];
  }
  return aa > 0 && bb > 0 ? ab * ab / (aa * bb) : 0.0;
}

/* Room for one more track (its frequencies NAN so far). */
static int new_track(dtModeTrack *t) {
  int n = t->ntrack + 1;
  double *f = realloc(t->freq, (size_t)n * t->cap * sizeof *f), *sh = NULL;
  if (f) t->freq = f;
  int *b = f ? realloc(t->brk, (size_t)n * t->cap * sizeof *b) : NULL;
  if (b) t->brk = b;
  int *nu = b ? realloc(t->number, (size_t)n * sizeof *nu) : NULL;
  if (nu) t->number = nu;
  int *g = nu ? realloc(t->govern, (size_t)n * sizeof *g) : NULL;
  if (g) t->govern = g;
  if (g) sh = realloc(t->shape, (size_t)n * t->nin * sizeof *sh + 1);
  if (!sh) return -1;
  t->shape = sh;
  for (int k = 0; k < t->cap; k++) {
    t->freq[(size_t)t->ntrack * t->cap + k] = NAN;
    t->brk[(size_t)t->ntrack * t->cap + k] = 0;
  }
  return t->ntrack++;
}

/* Did any element's contact (or lock) state change since the previous point? */
static int contact_changed(dtModeTrack *t, const dtOpPoint *op) {
  int changed = 0;
  for (int e = 0; e < t->nel; e++) {
    double c = op->locked[e] ? -1.0 : op->contact[e];
    if (t->np > 0 && isfinite(c) != isfinite(t->contact[e])) changed = 1;
    if (t->np > 0 && isfinite(c) && isfinite(t->contact[e]) && c != t->contact[e]) changed = 1;
    t->contact[e] = c;
  }
  return changed;
}

int dt_mode_track_add(dtModeTrack *t, const dtOpPoint *op, const dtModes *md, double scale, dtError *err) {
  if (t->np >= t->cap)
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "mode tracks: more points than room");
  int k0 = t->np, changed = contact_changed(t, op);
  int *used = malloc(((size_t)md->nmodes + 1) * sizeof *used),
      *taken = calloc((size_t)t->ntrack + 1, sizeof *taken);
  if (!used || !taken) {
    free(used);
    free(taken);
    return oom(err);
  }
  t->scale[k0] = scale;
  for (int k = 0; k < md->nmodes; k++) used[k] = md->rigid[k] || k >= md->nshape ? -2 : -1;
  /* greedy: the best (track, mode) pairs by MAC, above 0.5 */
  for (;;) {
    double best = 0.5;
    int bt = -1, bk = -1;
    for (int q = 0; q < t->ntrack; q++)
      for (int k = 0; k < md->nmodes && !taken[q]; k++) {
        if (used[k] != -1) continue;
        double v = mac(t->shape + (size_t)q * t->nin, md->shape + (size_t)k * md->ninertia, t->nin);
        /* across a contact change only the same mode (the same governing element, a close shape) */
        if (changed && (v < 0.8 || md->govern[k] != t->govern[q])) continue;
        if (v > best) {
          best = v;
          bt = q;
          bk = k;
        }
      }
    if (bt < 0) break;
    used[bk] = bt;
    taken[bt] = 1;
  }
  int rc = 0;
  for (int k = 0; k < md->nmodes && !rc; k++) {
    int q = used[k];
    if (q == -2) continue;
    if (q < 0) {
      if ((q = new_track(t)) < 0) {
        rc = oom(err);
        break;
      }
      t->number[q] = md->number[k];
      t->govern[q] = md->govern[k];
    }
    double *f = t->freq + (size_t)q * t->cap;
    f[k0] = md->freq_hz[k];
    /* a contact change: the mode's frequency steps, the line breaks */
    if (changed && k0 > 0 && isfinite(f[k0 - 1]) && fabs(f[k0] - f[k0 - 1]) > 0.005 * f[k0 - 1])
      t->brk[(size_t)q * t->cap + k0] = 1;
    memcpy(t->shape + (size_t)q * t->nin, md->shape + (size_t)k * md->ninertia,
           (size_t)t->nin * sizeof *t->shape);
    t->govern[q] = md->govern[k];
  }
  t->np++;
  free(used);
  free(taken);
  return rc;
}

int dt_mode_track_plot(const dtModeTrack *t, const dtModel *m, const char *png_path, dtError *err) {
  int nd = t->ntrack < TRACKS_MAX ? t->ntrack : TRACKS_MAX, P = t->np, nbrk = 0;
  if (nd == 0 || P == 0)
    return dt_error_set(err, DT_ERR_INPUT, png_path, 0, 0, NULL,
                        "plot: no elastic mode to draw against the load");
  dtPlotSeries *ser = calloc((size_t)2 * nd, sizeof *ser);
  double *buf = malloc((size_t)nd * 4 * P * sizeof *buf);
  char(*lab)[160] = calloc((size_t)nd, sizeof *lab);
  if (!ser || !buf || !lab) {
    free(ser);
    free(buf);
    free(lab);
    return oom(err);
  }
  for (int q = 0; q < nd; q++) {
    /* the line: a NAN point between two points where it breaks */
    double *x = buf + (size_t)q * 4 * P, *y = x + 2 * P;
    const double *f = t->freq + (size_t)q * t->cap;
    int n = 0;
    for (int k = 0; k < P; k++) {
      if (t->brk[(size_t)q * t->cap + k]) {
        x[n] = y[n] = NAN;
        n++;
        nbrk++;
      }
      x[n] = t->scale[k];
      y[n++] = f[k];
    }
    /* the mode's number and governing element, and where it exists if not everywhere */
    int g = t->govern[q], a = 0, b = P - 1;
    while (a < P && !isfinite(f[a])) a++;
    while (b > a && !isfinite(f[b])) b--;
    char range[64] = "";
    if (a > 0 || b < P - 1) snprintf(range, sizeof range, ", at %.4g-%.4g", t->scale[a], t->scale[b]);
    if (a == b && range[0]) snprintf(range, sizeof range, ", at %.4g", t->scale[a]);
    snprintf(lab[q], sizeof lab[q], "mode %d%s%.60s%s%s", t->number[q], g >= 0 ? " (" : "",
             g >= 0 ? m->elem[g].name : "", g >= 0 ? ")" : "", range);
    ser[2 * q] = (dtPlotSeries){.n = n, .x = x, .y = y, .label = lab[q], .style = DT_PLOT_LINE, .color = q};
    ser[2 * q + 1] =
        (dtPlotSeries){.n = P, .x = t->scale, .y = f, .label = NULL, .style = DT_PLOT_MARKS, .color = q};
  }
  char note[300] = "";
  size_t o = 0;
  o += (size_t)snprintf(note, sizeof note, "modes followed by their shapes%s",
                        nbrk ? "; lines break where a contact change makes a mode's frequency step" : "");
  if (t->ntrack > nd)
    snprintf(note + o, sizeof note - o, "%s%d more modes not drawn (see --json)", o ? "; " : "",
             t->ntrack - nd);
  double x0 = t->scale[0], x1 = t->scale[P - 1], pad = 0.03 * (x1 > x0 ? x1 - x0 : 1.0);
  dtPlotFrame fr = {.title = "natural frequencies against the mean-load scale",
                    .fixed_x = 1, /* room for the markers at the ends */
                    .xmin = x0 - pad,
                    .xmax = x1 + pad,
                    .xlabel = "mean-load scale [-]",
                    .ylabel = "frequency [Hz]",
                    .legend_outside = 1,
                    .note = note[0] ? note : NULL};
  int rc = dt_plot_xy(png_path, &fr, 2 * nd, ser, err);
  free(ser);
  free(buf);
  free(lab);
  return rc;
}
