/* dtsim: a study's plots (PNG through PLplot, on the calling thread):
 * per metric a histogram with its limit, a scatter against every factor and
 * a tornado of the sensitivities (Sobol S1 and ST with Saltelli, else
 * Spearman's rho). */
#include "dt_study.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include <plplot/plplot.h>

#include "dt_plot_impl.h"

/* A file name from a metric or factor name. */
static void slug(const char *s, char *out, size_t n) {
  size_t k = 0;
  for (; *s && k + 1 < n; s++)
    out[k++] =
        (char)((*s >= 'a' && *s <= 'z') || (*s >= 'A' && *s <= 'Z') || (*s >= '0' && *s <= '9') || *s == '-'
                   ? *s
                   : '_');
  out[k] = '\0';
}

static void labels(const char *x, const char *y, const char *t) {
  char *a = dt_plot_plain(x), *b = dt_plot_plain(y), *c = dt_plot_plain(t);
  plcol0(1);
  pllab(a ? a : "", b ? b : "", c ? c : "");
  free(a);
  free(b);
  free(c);
}

static int histogram(const char *png, const dtStudyStat *st, const double *x, long n, dtError *err) {
  int prev, rc = dt_plot_open(png, 900, 600, &prev, err);
  if (rc) return rc;
  int nb = n < 20 ? 5 : n < 200 ? 12 : 30;
  /* bins over the values; the axis also shows the limit */
  double lo = st->min, hi = st->max;
  dt_plot_pad(&lo, &hi, 0.02);
  double ax0 = lo, ax1 = hi;
  if (st->is_check && isfinite(st->limit)) ax0 = fmin(ax0, st->limit), ax1 = fmax(ax1, st->limit);
  dt_plot_pad(&ax0, &ax1, 0.03);
  double *cnt = calloc((size_t)nb, sizeof *cnt), *edge = malloc((size_t)nb * sizeof *edge), ymax = 1;
  if (cnt && edge) {
    for (int b = 0; b < nb; b++) edge[b] = lo + (hi - lo) * b / nb;
    for (long i = 0; i < n; i++) {
      int b = (int)((x[i] - lo) / (hi - lo) * nb);
      cnt[b < 0 ? 0 : b >= nb ? nb - 1 : b] += 1;
    }
    for (int b = 0; b < nb; b++) ymax = fmax(ymax, cnt[b]);
    plcol0(1);
    plenv(ax0, ax1, 0, 1.1 * ymax, 0, 0);
    plcol0(3);
    plbin(nb, edge, cnt, PL_BIN_NOEXPAND);
    PLFLT ex[2] = {hi, hi}, ey[2] = {0, cnt[nb - 1]}; /* close the last bin */
    plline(2, ex, ey);
    if (st->is_check && isfinite(st->limit)) {
      PLFLT lx[2] = {st->limit, st->limit}, ly[2] = {0, 1.1 * ymax};
      plcol0(4);
      plwidth(2);
      plline(2, lx, ly);
    }
    char t[400];
    snprintf(t, sizeof t, "%s: %ld samples%s", st->name, n, st->is_check ? " (vertical line: limit)" : "");
    labels(st->name, "samples", t);
  }
  free(cnt);
  free(edge);
  return dt_plot_close(png, prev, err);
}

static int scatter(const char *png, const char *xn, const dtStudyStat *st, const double *x, const double *y,
                   long n, dtError *err) {
  int prev, rc = dt_plot_open(png, 900, 600, &prev, err);
  if (rc) return rc;
  double x0 = INFINITY, x1 = -INFINITY, y0 = st->min, y1 = st->max;
  for (long i = 0; i < n; i++) x0 = fmin(x0, x[i]), x1 = fmax(x1, x[i]);
  if (st->is_check && isfinite(st->limit)) y0 = fmin(y0, st->limit), y1 = fmax(y1, st->limit);
  dt_plot_pad(&x0, &x1, 0.05);
  dt_plot_pad(&y0, &y1, 0.05);
  plcol0(1);
  plenv(x0, x1, y0, y1, 0, 0);
  plcol0(3);
  plpoin((PLINT)n, x, y, 17);
  if (st->is_check && isfinite(st->limit)) {
    PLFLT lx[2] = {x0, x1}, ly[2] = {st->limit, st->limit};
    plcol0(4);
    plline(2, lx, ly);
  }
  char t[700];
  snprintf(t, sizeof t, "%s against %s", st->name, xn);
  labels(xn, st->name, t);
  return dt_plot_close(png, prev, err);
}

/* Horizontal bars, the largest on top. */
static int tornado(const char *png, const dtStudySummary *sum, int m, dtError *err) {
  int nf = sum->nfactor, prev, rc = dt_plot_open(png, 900, 150 + 60 * nf, &prev, err);
  if (rc) return rc;
  int *ord = malloc((size_t)nf * sizeof *ord);
  double *val = malloc((size_t)nf * sizeof *val);
  if (ord && val) {
    for (int q = 0; q < nf; q++) {
      const dtSensIndex *ix = &sum->ix[(size_t)m * (size_t)nf + (size_t)q];
      val[q] = sum->saltelli ? ix->st : ix->rho;
      if (!isfinite(val[q])) val[q] = 0;
      ord[q] = q;
    }
    for (int a = 0; a < nf; a++) /* by |value|, smallest first (bottom) */
      for (int b = a + 1; b < nf; b++)
        if (fabs(val[ord[b]]) < fabs(val[ord[a]])) {
          int t = ord[a];
          ord[a] = ord[b];
          ord[b] = t;
        }
    double lo = sum->saltelli ? 0 : -1, hi = 1;
    plcol0(1);
    plenv(lo, hi, 0, nf, 0, -2);
    plbox("bcnt", 0, 0, "bc", 0, 0);
    for (int k = 0; k < nf; k++) {
      int q = ord[k];
      PLFLT bx[4] = {0, val[q], val[q], 0}, by[4] = {k + 0.2, k + 0.2, k + 0.8, k + 0.8};
      plcol0(val[q] >= 0 ? 3 : 4);
      plfill(4, bx, by);
      char *lab = dt_plot_plain(sum->factor[q]);
      plcol0(1);
      plptex(sum->saltelli ? 0.02 : (val[q] >= 0 ? -0.02 : 0.02), k + 0.5, 1, 0,
             sum->saltelli || val[q] < 0 ? 0 : 1, lab ? lab : "");
      free(lab);
    }
    char t[400];
    snprintf(t, sizeof t, "%s: %s", sum->st[m].name, sum->saltelli ? "Sobol total index ST" : "Spearman rho");
    labels(sum->saltelli ? "ST" : "rho", "", t);
  }
  free(ord);
  free(val);
  return dt_plot_close(png, prev, err);
}

int dt_study_plot(const dtStudy *s, const dtStudyRows *rows, const dtStudySummary *sum, const char *dir,
                  int *nfiles, dtError *err) {
  if (nfiles) *nfiles = 0;
  if (mkdir(dir, 0777) != 0 && errno != EEXIST)
    return dt_error_set(err, DT_ERR_IO, dir, 0, 0, NULL, "cannot make directory '%s': %s", dir,
                        strerror(errno));
  double *x = malloc(((size_t)rows->n + 1) * sizeof *x), *y = malloc(((size_t)rows->n + 1) * sizeof *y);
  if (!x || !y) {
    free(x);
    free(y);
    return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  }
  int rc = 0;
  for (int m = 0; m < sum->nmetric && !rc; m++) {
    char base[300], png[900];
    slug(sum->st[m].name, base, sizeof base);
    long n = 0;
    for (long i = 0; i < rows->n; i++) {
      double v = rows->v[(size_t)i * (size_t)s->ncol + (size_t)(s->nin + m)];
      if (rows->status[i] == 0 && isfinite(v)) y[n++] = v;
    }
    if (n < 2) continue;
    snprintf(png, sizeof png, "%s/hist_%s.png", dir, base);
    if ((rc = histogram(png, &sum->st[m], y, n, err))) break;
    if (nfiles) (*nfiles)++;
    /* every parameter, and every spacing-error pattern against its largest
     * beta (the value its Spearman rho is computed on) */
    for (int q = 0; q < s->np + s->npat && !rc; q++) {
      n = 0;
      for (long i = 0; i < rows->n; i++) {
        const double *row = rows->v + (size_t)i * (size_t)s->ncol;
        if (rows->status[i] == 0 && isfinite(row[s->nin + m]))
          x[n] = dt_study_factor_value(s, row, q), y[n++] = row[s->nin + m];
      }
      char fs[300], xn[300];
      if (q < s->np) {
        slug(s->par[q].path, fs, sizeof fs);
        snprintf(xn, sizeof xn, "%s", s->par[q].path);
      } else {
        char e[200];
        slug(s->pat[q - s->np].elem, e, sizeof e);
        snprintf(fs, sizeof fs, "%s_spacing_errors", e);
        snprintf(xn, sizeof xn, "%s largest spacing error beta [rad]", s->pat[q - s->np].elem);
      }
      snprintf(png, sizeof png, "%s/scatter_%s__%s.png", dir, base, fs);
      if (!(rc = scatter(png, xn, &sum->st[m], x, y, n, err)) && nfiles) (*nfiles)++;
    }
    snprintf(png, sizeof png, "%s/tornado_%s.png", dir, base);
    if (!rc && !(rc = tornado(png, sum, m, err)) && nfiles) (*nfiles)++;
  }
  free(x);
  free(y);
  return rc;
}
