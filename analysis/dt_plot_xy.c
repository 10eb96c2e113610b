/* dtsim: PNG plots with lines and markers, fixed ranges, log y and an outside
 * legend (see dt_plot_xy.h).  Same stream discipline as dt_plot.c: a fresh
 * PLplot stream per plot, closed with plend1, the caller's stream restored. */
#include "dt_plot_xy.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <plplot/plplot.h>

#include "dt_plot_impl.h"

#define XY_MAX_SERIES 256
#define XY_MARK       "#(728)" /* Hershey glyph of PLplot's examples: a small filled square */

/* PLplot line style of a series style: 1 solid, 2 dashed, 6 dash-dot. */
static int line_style(int style) { return style == DT_PLOT_DASHED ? 2 : style == DT_PLOT_DASHDOT ? 6 : 1; }

/* The names of the x positions 1..n written across the bottom axis, the x
 * label below the longest. */
static int draw_xnames(const dtPlotFrame *fr, double xmin, double xmax, const char *xlabel) {
  int longest = 0;
  for (int i = 0; i < fr->nxnames; i++) {
    char *t = dt_plot_plain(fr->xnames[i]);
    if (!t) return -1;
    double pos = ((i + 1) - xmin) / (xmax - xmin);
    if (pos >= -1e-9 && pos <= 1 + 1e-9) plmtex("bv", 0.8, pos, 1.0, t);
    int len = (int)strlen(fr->xnames[i]);
    if (len > longest) longest = len;
    free(t);
  }
  plmtex("b", 2.2 + 0.72 * longest, 0.5, 0.5, xlabel);
  return 0;
}

static int usable(const dtPlotFrame *fr, double x, double y) {
  return isfinite(x) && isfinite(y) && (!fr->logy || y > 0.0);
}

/* Draw the series: marks one by one, curves as runs of usable points
 * (ly: scratch for log10 y). */
static void xy_series(const dtPlotFrame *fr, int nseries, const dtPlotSeries *s, double *ly) {
  for (int i = 0; i < nseries; i++) {
    const double *yv = s[i].y;
    if (fr->logy) {
      for (int k = 0; k < s[i].n; k++) ly[k] = s[i].y[k] > 0.0 ? log10(s[i].y[k]) : NAN;
      yv = ly;
    }
    plcol0(3 + (s[i].color >= 0 ? s[i].color : i) % DT_PLOT_NCOLORS);
    pllsty(line_style(s[i].style));
    plwidth(2.0);
    if (s[i].style == DT_PLOT_MARKS) {
      for (int k = 0; k < s[i].n; k++)
        if (isfinite(s[i].x[k]) && isfinite(yv[k])) plstring(1, s[i].x + k, yv + k, XY_MARK);
      continue;
    }
    /* each run of finite points is one curve */
    int k = 0;
    while (k < s[i].n) {
      while (k < s[i].n && !(isfinite(s[i].x[k]) && isfinite(yv[k]))) k++;
      int start = k;
      while (k < s[i].n && isfinite(s[i].x[k]) && isfinite(yv[k])) k++;
      if (k - start >= 2) plline(k - start, s[i].x + start, yv + start);
    }
  }
}

/* The axis ranges r = {xmin, xmax, ymin, ymax} (log10 of y with logy).
 * 0 or DT_ERR_INPUT. */
static int xy_range(const char *png_path, const dtPlotFrame *fr, int nseries, const dtPlotSeries *s,
                    double r[4], dtError *err) {
  double xmin = HUGE_VAL, xmax = -HUGE_VAL, ymin = HUGE_VAL, ymax = -HUGE_VAL;
  long cnt = 0;
  for (int i = 0; i < nseries; i++) {
    if (s[i].n < 0 || (s[i].n > 0 && (!s[i].x || !s[i].y)))
      return dt_error_set(err, DT_ERR_INPUT, png_path, 0, 0, "",
                          "plot: series %d has a negative point count or no data", i + 1);
    for (int k = 0; k < s[i].n; k++)
      if (usable(fr, s[i].x[k], s[i].y[k])) {
        xmin = fmin(xmin, s[i].x[k]);
        xmax = fmax(xmax, s[i].x[k]);
        ymin = fmin(ymin, s[i].y[k]);
        ymax = fmax(ymax, s[i].y[k]);
        cnt++;
      }
  }
  if (fr->fixed_x) {
    xmin = fr->xmin;
    xmax = fr->xmax;
  }
  if (fr->fixed_y) {
    ymin = fr->ymin;
    ymax = fr->ymax;
  }
  if (!cnt && !(fr->fixed_x && fr->fixed_y))
    return dt_error_set(err, DT_ERR_INPUT, png_path, 0, 0, "", "plot: no finite points to plot");
  if (fr->logy) {
    if (!(ymin > 0.0) || !(ymax > 0.0))
      return dt_error_set(err, DT_ERR_INPUT, png_path, 0, 0, "",
                          "plot: a logarithmic axis needs positive values");
    ymin = log10(ymin);
    ymax = log10(ymax);
  }
  if (!(isfinite(xmin) && isfinite(xmax) && isfinite(ymin) && isfinite(ymax) && xmax >= xmin && ymax >= ymin))
    return dt_error_set(err, DT_ERR_INPUT, png_path, 0, 0, "", "plot: bad axis range");
  if (!fr->fixed_x && fr->xnames && fr->nxnames > 0) { /* half a slot either side of the names */
    xmin = 0.5;
    xmax = fr->nxnames + 0.5;
  } else if (!fr->fixed_x)
    dt_plot_pad(&xmin, &xmax, 0.0);
  else if (xmax <= xmin)
    dt_plot_pad(&xmin, &xmax, 0.0);
  if (!fr->fixed_y)
    dt_plot_pad(&ymin, &ymax, 0.05);
  else if (ymax <= ymin)
    dt_plot_pad(&ymin, &ymax, 0.05);

  r[0] = xmin;
  r[1] = xmax;
  r[2] = ymin;
  r[3] = ymax;
  return 0;
}

int dt_plot_xy(const char *png_path, const dtPlotFrame *fr, int nseries, const dtPlotSeries *s,
               dtError *err) {
  if (!png_path || !png_path[0] || !fr)
    return dt_error_set(err, DT_ERR_INPUT, "", 0, 0, "", "plot: no output file name or frame");
  if (nseries < 1 || nseries > XY_MAX_SERIES || !s)
    return dt_error_set(err, DT_ERR_INPUT, png_path, 0, 0, "", "plot: need 1 to %d series (got %d)",
                        XY_MAX_SERIES, nseries);
  double r[4] = {0, 1, 0, 1};
  int rr = xy_range(png_path, fr, nseries, s, r, err);
  if (rr) return rr;
  double xmin = r[0], xmax = r[1], ymin = r[2], ymax = r[3];

  int rc = DT_OK, nleg = 0;
  char *t_title = dt_plot_plain(fr->title), *t_x = dt_plot_plain(fr->xlabel),
       *t_y = dt_plot_plain(fr->ylabel);
  size_t ns = (size_t)nseries;
  char **lab = calloc(ns, sizeof *lab);
  PLINT *opt = calloc(ns, sizeof *opt), *tcol = calloc(ns, sizeof *tcol);
  PLINT *lcol = calloc(ns, sizeof *lcol), *lsty = calloc(ns, sizeof *lsty);
  PLINT *scol = calloc(ns, sizeof *scol), *snum = calloc(ns, sizeof *snum);
  PLFLT *lwid = calloc(ns, sizeof *lwid), *sscale = calloc(ns, sizeof *sscale);
  const char **sym = calloc(ns, sizeof *sym);
  double *ly = NULL;
  int maxn = 0;
  for (int i = 0; i < nseries; i++) maxn = s[i].n > maxn ? s[i].n : maxn;
  if (fr->logy) ly = malloc((size_t)(maxn > 0 ? maxn : 1) * sizeof *ly);
  int ok = t_title && t_x && t_y && lab && opt && tcol && lcol && lsty && scol && snum && lwid && sscale &&
           sym && (!fr->logy || ly);
  for (int i = 0; ok && i < nseries; i++) {
    if (!s[i].label || !s[i].label[0]) continue;
    int col = 3 + (s[i].color >= 0 ? s[i].color : i) % DT_PLOT_NCOLORS;
    lab[nleg] = dt_plot_plain(s[i].label);
    ok = lab[nleg] != NULL;
    tcol[nleg] = 1;
    lcol[nleg] = scol[nleg] = col;
    lsty[nleg] = line_style(s[i].style);
    lwid[nleg] = 2.0;
    sym[nleg] = XY_MARK;
    sscale[nleg] = 1.2;
    snum[nleg] = 1;
    opt[nleg] = s[i].style == DT_PLOT_MARKS ? PL_LEGEND_SYMBOL : PL_LEGEND_LINE;
    nleg++;
  }
  if (!ok) {
    rc = dt_error_set(err, DT_ERR_MEMORY, png_path, 0, 0, "", "plot: out of memory");
    goto done;
  }

  int prev = 0, names = fr->xnames && fr->nxnames > 0, longest = 0;
  for (int i = 0; names && i < fr->nxnames; i++)
    if ((int)strlen(fr->xnames[i]) > longest) longest = (int)strlen(fr->xnames[i]);
  if ((rc = dt_plot_open(png_path, 1000, 650, &prev, err))) goto done;
  pladv(0);
  plsyax(7, 0); /* plain numbers up to 7 digits: no (x10^k) label to clip at a corner */
  plsxax(7, 0);
  double bottom = names ? fmin(0.45, 0.12 + 0.016 * longest) : 0.11;
  plvpor(0.12, fr->legend_outside && nleg ? 0.64 : 0.96, bottom, fr->note ? 0.89 : 0.91);
  plwind(xmin, xmax, ymin, ymax);
  plcol0(2);
  plwidth(1.0);
  plbox(names ? "g" : "g", names ? 1.0 : 0.0, 0, fr->logy ? "gl" : "g", 0.0, 0);
  plcol0(1);
  plbox(names ? "bcst" : "bcnst", names ? 1.0 : 0.0, names ? 1 : 0, fr->logy ? "bcnstvl" : "bcnstv", 0.0, 0);
  pllab(names ? "" : t_x, t_y, t_title);
  if (names && draw_xnames(fr, xmin, xmax, t_x)) {
    rc = dt_error_set(err, DT_ERR_MEMORY, png_path, 0, 0, "", "plot: out of memory");
    dt_plot_abandon(png_path, prev);
    goto done;
  }
  if (fr->note) {
    char *t = dt_plot_plain(fr->note);
    plschr(0.0, 0.75);
    if (t) plmtex("t", 0.6, 0.0, 0.0, t);
    plschr(0.0, 1.0);
    free(t);
  }
  xy_series(fr, nseries, s, ly);
  pllsty(1);
  plwidth(1.0);
  if (nleg) {
    PLFLT lw = 0.0, lh = 0.0;
    PLINT pos = fr->legend_outside ? (PL_POSITION_OUTSIDE | PL_POSITION_RIGHT)
                                   : (PL_POSITION_INSIDE | PL_POSITION_TOP | PL_POSITION_RIGHT);
    pllegend(&lw, &lh, PL_LEGEND_BACKGROUND | PL_LEGEND_BOUNDING_BOX, pos, fr->legend_outside ? 0.015 : 0.02,
             0.0, 0.06, 0, 1, 1, 0, 0, nleg, opt, 1.0, fr->legend_outside ? 0.72 : (nleg > 12 ? 0.7 : 0.85),
             2.0, 0.0, tcol, (const char *const *)lab, NULL, NULL, NULL, NULL, lcol, lsty, lwid, scol, sscale,
             snum, sym);
  }
  rc = dt_plot_close(png_path, prev, err);
done:
  for (int i = 0; lab && i < nseries; i++) free(lab[i]);
  free(lab);
  free(t_title);
  free(t_x);
  free(t_y);
  free(opt);
  free(tcol);
  free(lcol);
  free(lsty);
  free(scol);
  free(snum);
  free(lwid);
  free(sscale);
  free(sym);
  free(ly);
  return rc;
}
