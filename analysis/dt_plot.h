/* dtsim: small line plots written as PNG files, through PLplot (pngcairo).
 *
 * Each call opens its own PLplot stream and ends it before returning, and
 * the caller's current stream is restored, so calls share no plotting state.
 * Not thread-safe: PLplot keeps its stream table in process-wide state. */
#ifndef DT_PLOT_H
#define DT_PLOT_H

#include "../core/dt_error.h"

/* Plot nseries curves (x[i][0..npts[i]), y[i][..]) into png_path (about
 * 900x600 pixels) with a title, axis labels and a legend of labels[i]
 * (labels may be NULL for no legend; a NULL entry gives an empty label).
 * Axis ranges cover all finite points; non-finite points break a curve.
 * Text is plain: '#' (PLplot's escape character) is shown literally.
 * Returns 0, DT_ERR_INPUT (bad arguments, no finite point) or DT_ERR_IO
 * (cannot write png_path), with a message in err. */
int dt_plot_lines(const char *png_path, const char *title, const char *xlabel, const char *ylabel,
                  int nseries, const int *npts, const double *const *x, const double *const *y,
                  const char *const *labels, dtError *err);

#endif
