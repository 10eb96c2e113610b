/* dtsim: PNG line plots through PLplot's pngcairo device (see dt_plot.h).
 *
 * PLplot keeps a table of streams and a "current stream" in process-wide
 * state.  To leave nothing behind, each plot gets a fresh stream (plmkstrm),
 * every setting (device, file, page size, colours) is made on that stream
 * only, the stream is closed with plend1 (which frees it), and the caller's
 * current stream is restored with plsstrm. */
#include "dt_plot.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <plplot/plplot.h>

#include "../core/dt_file_write.h"
#include "dt_plot_impl.h"

#define DT_PLOT_MAX_SERIES 64

/* Series colours (colour-blind friendly); cmap0 0 = background, 1 = ink,
 * 2 = grid, 3.. = series. */
static const int series_rgb[DT_PLOT_NCOLORS][3] = {
    {0, 114, 178},  {213, 94, 0},    {0, 158, 115},   {204, 121, 167}, {86, 180, 233},
    {230, 159, 0},  {0, 0, 0},       {120, 120, 120}, /* 0-7: Okabe-Ito, black, grey */
    {128, 0, 0},    {0, 90, 50},     {90, 40, 140},   {140, 90, 20},   {20, 40, 120},
    {170, 30, 110}, {110, 110, 0},   {30, 140, 150}, /* 8-15: maroon, dark green, purple, brown, navy, magenta, olive, teal */
    {0, 0, 230},    {200, 0, 0},     {0, 150, 0},     {255, 110, 180}, {100, 60, 0},
    {0, 190, 190},  {140, 140, 255}, {220, 180, 0}}; /* 16-23: blue, red, green, pink, dark brown, cyan, lavender, gold */

/* Under -fsanitize=address (DT_SANITIZE), LeakSanitizer reports the font
 * caches that fontconfig/pango keep for the life of the process once cairo
 * has drawn text; they are not ours and cannot be released safely, but they
 * would fail every sanitized binary that plots.  The runtime looks this hook
 * up (weak symbol); it suppresses leaks whose stack passes through those
 * libraries only, so leaks of our own code are still reported. */
#if defined(__SANITIZE_ADDRESS__)
#define DT_PLOT_LSAN_HOOK 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define DT_PLOT_LSAN_HOOK 1
#endif
#endif
#ifdef DT_PLOT_LSAN_HOOK
const char *__lsan_default_suppressions(void);
const char *__lsan_default_suppressions(void) {
  return "leak:libfontconfig.so\nleak:libpango-1.0.so\nleak:libpangoft2-1.0.so\n"
         "leak:libpangocairo-1.0.so\nleak:libglib-2.0.so\nleak:libcairo.so\n";
}
/* and keep stderr clean of the "Suppressions used" summary */
const char *__lsan_default_options(void);
const char *__lsan_default_options(void) { return "print_suppressions=0"; }
#endif

/* PLplot treats '#' as the start of an escape sequence; "##" prints '#'. */
char *dt_plot_plain(const char *s) {
  if (!s) s = "";
  size_t n = 0;
  for (const char *p = s; *p; p++) n += (*p == '#') ? 2 : 1;
  char *out = malloc(n + 1), *q = out;
  if (!out) return NULL;
  for (const char *p = s; *p; p++) {
    *q++ = *p;
    if (*p == '#') *q++ = '#';
  }
  *q = '\0';
  return out;
}

/* Ranges of the points with finite x and y; returns how many there are. */
static long finite_range(int nseries, const int *npts, const double *const *x, const double *const *y,
                         double r[4]) {
  long cnt = 0;
  r[0] = r[2] = HUGE_VAL;
  r[1] = r[3] = -HUGE_VAL;
  for (int i = 0; i < nseries; i++)
    for (int k = 0; k < npts[i]; k++)
      if (isfinite(x[i][k]) && isfinite(y[i][k])) {
        r[0] = fmin(r[0], x[i][k]);
        r[1] = fmax(r[1], x[i][k]);
        r[2] = fmin(r[2], y[i][k]);
        r[3] = fmax(r[3], y[i][k]);
        cnt++;
      }
  return cnt;
}

/* Widen a range by a margin (and a degenerate one to a usable width). */
void dt_plot_pad(double *lo, double *hi, double frac) {
  double w = *hi - *lo, mag = fmax(fabs(*lo), fabs(*hi));
  if (!(w > 1e-300 * (1.0 + fabs(*lo))) || w <= 1e-10 * mag) {
    /* a constant (to round-off): centre a usable range on it */
    double c = 0.5 * (*lo + *hi);
    w = mag > 0.0 ? 0.1 * mag : 1.0;
    *lo = c - 0.5 * w;
    *hi = c + 0.5 * w;
  }
  *lo -= frac * w;
  *hi += frac * w;
  if (*hi - *lo <= 0.0) {
    *lo -= 1.0;
    *hi += 1.0;
  }
}

/* PLplot draws into a temporary file beside the target (a symlink's target
 * resolved); dt_plot_close writes it to png_path as every output is written
 * (core/dt_file_write.h: whole or not at all, a special file written as
 * such).  The name: "<target>.tmp<pid>.png", in tmp (n bytes); 0 or -1. */
static int temp_name(const char *png_path, char *tmp, size_t n) {
  char *target = dt_file_resolve(png_path);
  if (!target) return -1;
  int k = snprintf(tmp, n, "%s.tmp%ld.png", target, (long)getpid());
  free(target);
  return k > 0 && (size_t)k < n ? 0 : -1;
}

int dt_plot_open(const char *png_path, int w, int h, int *prev, dtError *err) {
  /* PLplot reports an unwritable file late (or by exiting): check first. */
  dtError ce;
  if (dt_file_check(png_path, &ce))
    return dt_error_set(err, DT_ERR_IO, png_path, 0, 0, "", "plot: %s", ce.msg);
  char tmp[4200];
  FILE *f = temp_name(png_path, tmp, sizeof tmp) ? NULL : fopen(tmp, "wb");
  if (!f)
    return dt_error_set(err, DT_ERR_IO, png_path, 0, 0, "", "plot: cannot write a temporary file beside '%s': %s",
                        png_path, strerror(errno));
  fclose(f);
  PLINT pv = 0, strm = -1;
  plgstrm(&pv);
  plmkstrm(&strm);
  if (strm < 0) {
    remove(tmp);
    return dt_error_set(err, DT_ERR_IO, png_path, 0, 0, "", "plot: cannot open a PLplot stream");
  }
  *prev = (int)pv;
  plsdev("pngcairo");
  plsfnam(tmp);
  plspage(0.0, 0.0, w, h, 0, 0);
  plscmap0n(3 + DT_PLOT_NCOLORS);
  plscol0(0, 255, 255, 255); /* white background */
  plscol0(1, 0, 0, 0);
  plscol0(2, 215, 215, 215);
  for (int c = 0; c < DT_PLOT_NCOLORS; c++)
    plscol0(3 + c, series_rgb[c][0], series_rgb[c][1], series_rgb[c][2]);
  plinit();
  return 0;
}

void dt_plot_abandon(const char *png_path, int prev) {
  plend1();
  plsstrm(prev);
  char tmp[4200];
  if (!temp_name(png_path, tmp, sizeof tmp)) remove(tmp);
}

/* Copy the file named by ctx to f. */
static int copy_file(FILE *f, const void *ctx) {
  FILE *in = fopen(ctx, "rb");
  if (!in) return -1;
  char buf[65536];
  size_t n;
  int bad = 0;
  while (!bad && (n = fread(buf, 1, sizeof buf, in)) > 0) bad = fwrite(buf, 1, n, f) != n;
  if (ferror(in)) bad = 1;
  fclose(in);
  return bad;
}

int dt_plot_close(const char *png_path, int prev, dtError *err) {
  plend1(); /* writes the PNG and frees the stream */
  plsstrm(prev);
  char tmp[4200];
  if (temp_name(png_path, tmp, sizeof tmp))
    return dt_error_set(err, DT_ERR_IO, png_path, 0, 0, "", "plot: cannot write '%s': %s", png_path,
                        strerror(errno));
  FILE *f = fopen(tmp, "rb");
  long size = -1;
  if (f && fseek(f, 0, SEEK_END) == 0) size = ftell(f);
  if (f) fclose(f);
  int rc = size <= 0 ? dt_error_set(err, DT_ERR_IO, png_path, 0, 0, "", "plot: PLplot wrote no image to '%s'",
                                    png_path)
                     : dt_file_write(png_path, copy_file, tmp, err);
  remove(tmp);
  return rc;
}

int dt_plot_lines(const char *png_path, const char *title, const char *xlabel, const char *ylabel,
                  int nseries, const int *npts, const double *const *x, const double *const *y,
                  const char *const *labels, dtError *err) {
  if (!png_path || !png_path[0])
    return dt_error_set(err, DT_ERR_INPUT, "", 0, 0, "", "plot: no output file name");
  if (nseries < 1 || nseries > DT_PLOT_MAX_SERIES || !npts || !x || !y)
    return dt_error_set(err, DT_ERR_INPUT, png_path, 0, 0, "",
                        "plot: need 1 to %d series with point counts and x, y arrays "
                        "(got %d)",
                        DT_PLOT_MAX_SERIES, nseries);
  for (int i = 0; i < nseries; i++)
    if (npts[i] < 0 || (npts[i] > 0 && (!x[i] || !y[i])))
      return dt_error_set(err, DT_ERR_INPUT, png_path, 0, 0, "",
                          "plot: series %d has a negative point count or no data", i + 1);
  double r[4];
  if (finite_range(nseries, npts, x, y, r) == 0)
    return dt_error_set(err, DT_ERR_INPUT, png_path, 0, 0, "", "plot: no finite points to plot");
  double xmin = r[0], xmax = r[1], ymin = r[2], ymax = r[3];
  dt_plot_pad(&xmin, &xmax, 0.0);
  dt_plot_pad(&ymin, &ymax, 0.05);

  int rc = DT_OK;
  char *t_title = dt_plot_plain(title), *t_x = dt_plot_plain(xlabel), *t_y = dt_plot_plain(ylabel);
  char **t_lab = calloc((size_t)nseries, sizeof *t_lab);
  PLINT *opt = calloc((size_t)nseries, sizeof *opt), *tcol = calloc((size_t)nseries, sizeof *tcol);
  PLINT *lcol = calloc((size_t)nseries, sizeof *lcol), *lsty = calloc((size_t)nseries, sizeof *lsty);
  PLFLT *lwid = calloc((size_t)nseries, sizeof *lwid);
  int ok = t_title && t_x && t_y && t_lab && opt && tcol && lcol && lsty && lwid;
  for (int i = 0; ok && i < nseries; i++) {
    t_lab[i] = dt_plot_plain(labels ? labels[i] : "");
    ok = t_lab[i] != NULL;
    opt[i] = PL_LEGEND_LINE;
    tcol[i] = 1;
    lcol[i] = 3 + i % DT_PLOT_NCOLORS;
    lsty[i] = 1 + (i % 8); /* 1 = solid, then PLplot's dash patterns */
    lwid[i] = 2.0;
  }
  if (!ok) {
    rc = dt_error_set(err, DT_ERR_MEMORY, png_path, 0, 0, "", "plot: out of memory");
    goto done;
  }

  int prev = 0;
  if ((rc = dt_plot_open(png_path, 900, 600, &prev, err))) goto done;
  pladv(0);
  plsyax(7, 0); /* plain y numbers up to 7 digits: no (x10^k) label to clip at the top left */
  plvpor(0.12, 0.96, 0.12, 0.91);
  plwind(xmin, xmax, ymin, ymax);
  plcol0(2); /* light grid under the curves */
  plwidth(1.0);
  plbox("g", 0.0, 0, "g", 0.0, 0);
  plcol0(1);
  plbox("bcnst", 0.0, 0, "bcnstv", 0.0, 0);
  pllab(t_x, t_y, t_title);
  for (int i = 0; i < nseries; i++) {
    plcol0(lcol[i]);
    pllsty(lsty[i]);
    plwidth(lwid[i]);
    /* draw each run of finite points; a NaN or Inf breaks the curve */
    int k = 0;
    while (k < npts[i]) {
      while (k < npts[i] && !(isfinite(x[i][k]) && isfinite(y[i][k]))) k++;
      int start = k;
      while (k < npts[i] && isfinite(x[i][k]) && isfinite(y[i][k])) k++;
      if (k - start >= 2)
        plline(k - start, x[i] + start, y[i] + start);
      else if (k - start == 1)
        plpoin(1, x[i] + start, y[i] + start, 17);
    }
  }
  pllsty(1);
  plwidth(1.0);
  if (labels) {
    PLFLT lw = 0.0, lh = 0.0;
    pllegend(&lw, &lh, PL_LEGEND_BACKGROUND | PL_LEGEND_BOUNDING_BOX,
             PL_POSITION_INSIDE | PL_POSITION_TOP | PL_POSITION_LEFT, 0.02, 0.03, 0.08, 0, 1, 1, 0, 0,
             nseries, opt, 1.0, 0.9, 2.0, 0.0, tcol, (const char *const *)t_lab, NULL, NULL, NULL, NULL, lcol,
             lsty, lwid, NULL, NULL, NULL, NULL);
  }
  rc = dt_plot_close(png_path, prev, err);
done:
  for (int i = 0; t_lab && i < nseries; i++) free(t_lab[i]);
  free(t_lab);
  free(t_title);
  free(t_x);
  free(t_y);
  free(opt);
  free(tcol);
  free(lcol);
  free(lsty);
  free(lwid);
  return rc;
}
