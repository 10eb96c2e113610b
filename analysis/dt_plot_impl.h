/* dtsim: pieces shared by the PLplot front ends dt_plot.c and dt_plot_xy.c
 * (internal to analysis/): text escaping, range padding, and one PLplot
 * stream per plot with dtsim's palette (0 background, 1 ink, 2 grid,
 * 3.. series colours). */
#ifndef DT_PLOT_IMPL_H
#define DT_PLOT_IMPL_H

#include "../core/dt_error.h"

#define DT_PLOT_NCOLORS 24

/* A copy of s with PLplot's escape character '#' doubled (NULL: out of memory). */
char *dt_plot_plain(const char *s);
/* Widen [lo, hi] by frac of its width; a degenerate range, or one within
 * 1e-10 of its magnitude (a constant with round-off), to a usable one
 * centred on it (so a constant is drawn as a constant). */
void dt_plot_pad(double *lo, double *hi, double frac);
/* Open a new PLplot stream writing png_path (w x h pixels, pngcairo) with the
 * palette, initialised; *prev receives the caller's stream.  The file is
 * checked writable first (PLplot reports that late).  0 or DT_ERR_IO. */
int dt_plot_open(const char *png_path, int w, int h, int *prev, dtError *err);
/* End the stream, restore the caller's, check that an image was written and
 * write it to png_path whole (core/dt_file_write.h: PLplot draws into a
 * temporary file beside it).  0 or DT_ERR_IO. */
int dt_plot_close(const char *png_path, int prev, dtError *err);
/* End the stream after a failure: the caller's restored, nothing written. */
void dt_plot_abandon(const char *png_path, int prev);

#endif
