/* dtsim: PNG plots with mixed series styles (lines, markers), fixed or
 * automatic axis ranges, an optional logarithmic y axis and a legend beside
 * the frame, through PLplot (pngcairo).  The companion of dt_plot.h for
 * plots that need more than plain curves (Campbell diagrams, spectra).
 *
 * As dt_plot_lines, each call opens its own PLplot stream, ends it before
 * returning and restores the caller's current stream.  Not thread-safe
 * (PLplot's stream table is process-wide). */
#ifndef DT_PLOT_XY_H
#define DT_PLOT_XY_H

#include "../core/dt_error.h"

enum {
  DT_PLOT_LINE = 0,   /* a curve (non-finite points break it) */
  DT_PLOT_DASHED = 1, /* a dashed curve */
  DT_PLOT_MARKS = 2,  /* one marker per point, no line */
  DT_PLOT_DASHDOT = 3 /* a dash-dotted curve */
};

typedef struct dtPlotSeries {
  int n; /* points */
  const double *x, *y;
  const char *label; /* legend text; NULL or "": not in the legend */
  int style;         /* DT_PLOT_LINE, DT_PLOT_DASHED or DT_PLOT_MARKS */
  int color;         /* colour index 0..23 of the palette; < 0: by series number */
} dtPlotSeries;

typedef struct dtPlotFrame {
  const char *title, *xlabel, *ylabel; /* plain text ('#' shown literally) */
  int fixed_x, fixed_y;                /* 1: use xmin..xmax / ymin..ymax as given */
  double xmin, xmax, ymin, ymax;
  int logy;                  /* 1: logarithmic y axis (points with y <= 0 are left out) */
  int legend_outside;        /* 1: legend to the right of the frame (many entries) */
  const char *const *xnames; /* not NULL: the x axis shows these names at x = 1..nxnames (written
                                across the axis) instead of numbers */
  int nxnames;
  const char *note; /* a line of small text under the title (NULL: none) */
} dtPlotFrame;

/* Plot nseries series into png_path (about 1000x650 pixels).  Automatic
 * ranges cover all finite (and, with logy, positive) points; a constant (to
 * round-off) gets a range centred on it, so it is drawn as a constant.  Axis
 * numbers are plain (no x10^k factor) up to 7 digits.  Returns 0,
 * DT_ERR_INPUT (bad arguments, nothing to plot) or DT_ERR_IO (cannot write
 * png_path), with a message in err. */
int dt_plot_xy(const char *png_path, const dtPlotFrame *fr, int nseries, const dtPlotSeries *s, dtError *err);

#endif
