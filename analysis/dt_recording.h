/* dtsim: a recording (CSV with `time` and columns named as model sensors)
 * aligned with a model, with per-channel noise levels and offsets (the
 * objective of dt_fit.h explains their use). */
#ifndef DT_RECORDING_H
#define DT_RECORDING_H

#include "../core/dt_error.h"
#include "../core/dt_model.h"
#include "../core/dt_node.h"

/* ------------------------------------------------------------ recordings */

typedef struct dtRecording {
  char *path;      /* file name as given (owned) */
  long n;          /* rows */
  double *t;       /* n times [s], strictly increasing, >= 0 */
  int nch;         /* channels: recording columns that are (continuous) model sensors */
  char **name;     /* sensor names (owned) */
  int *quantity;   /* dtQuantity of each channel's sensor */
  int *offset;     /* 1: a per-channel offset (speed, angle; see above) */
  double *tau;     /* offset prior width: 0 none, HUGE_VAL profiled (angle), > 0 speed */
  double *y;       /* n x nch values, row major */
  double *sigma;   /* noise standard deviation per channel */
  double *qstep;   /* detected quantisation step per channel (0: none) */
  double dt;       /* median sampling interval [s] */
  int uniform;     /* 1: sampling interval constant within 1 % */
  char note[1024]; /* columns left out, and why ("" if none): a warning for the CLI */
} dtRecording;

/* Read a recording and align it with model m (doc: the model's tree, for the
 * columns that table loads read, which are inputs and not compared).
 * Errors (DT_ERR_INPUT, message names the file): no `time` column; no column
 * is a sensor of the model; a column that looks like a misspelt sensor;
 * time not strictly increasing, negative or not finite; a NaN or infinite
 * value; fewer than min_rows rows. */
dtRecording *dt_recording_load(const char *path, const dtModel *m, const dtDoc *doc, long min_rows,
                               dtError *err);
void dt_recording_free(dtRecording *r);
/* Noise levels again, from the residual y - yhat of a model over the first n
 * rows: most of a signal's high-frequency content (mesh harmonics, impacts)
 * that inflates the estimate from the data alone is in the model too, so the
 * residual's differences are closer to the noise.  Both estimates can only
 * be inflated by signal, so each channel keeps the smaller (at least the
 * quantiser's q/sqrt(12)).  before (may be NULL): the levels it had. */
void dt_recording_refine_sigma(dtRecording *r, const double *yhat, long n, double *before);

#endif
