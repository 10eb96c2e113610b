/* dtsim: writers of the operating point and the modes (analysis/dt_linear.h)
 * as `dtsim modes` shows them: terminal tables, the JSON document (a
 * contract: keys are added, never renamed or removed), the mode-shape plot;
 * and the load sweep, the modes against the mean-load scale, with its
 * table, JSON and plot.  None of them prints unless given a FILE*. */
#ifndef DT_MODES_WRITE_H
#define DT_MODES_WRITE_H

#include <stdio.h>

#include "../core/dt_model.h"
#include "dt_linear.h"
#include "dt_plot_modes.h"

/* Print the operating point of m solved at mean loads x scale on out: each
 * component's state and reference speed [rad/s] (and rpm), each element's
 * torque [N·m], relative motion [rad, or m for a mesh] and contact state.
 * Returns 0, or DT_ERR_IO when writing to out fails. */
int dt_op_print(const dtModel *m, const dtOpPoint *op, double scale, FILE *out, dtError *err);

/* Print the lowest `limit` modes on out: frequency and damped frequency
 * [Hz], damping ratio, governing element with its strain-energy share; a
 * line "... N more modes" for the rest.  0, or DT_ERR_IO. */
int dt_modes_print(const dtModel *m, const dtModes *md, int limit, FILE *out, dtError *err);

/* Write the JSON document of one operating point and its modes to path
 * (whole or not at all): {"model", "load_scale", "operating_point":
 * {"components", "elements", "iterations", "residual"}, "method",
 * "damped_method", "modes": [{"mode", "freq_hz", "rigid", "damped_freq_hz",
 * "zeta", "governing_element", "energy_share", "shape"}]}; null where a
 * value is not finite.  model: the "model" value (the file as the user gave
 * it).  0, DT_ERR_IO ("cannot write 'PATH': reason") or DT_ERR_MEMORY. */
int dt_modes_write_json(const char *path, const char *model, const dtModel *m, const dtOpPoint *op,
                        const dtModes *md, double scale, dtError *err);

/* Plot the shapes of the lowest six non-rigid modes against the inertias
 * (file order) into DIR/mode_shapes.png (dir must exist); nothing when every
 * shaped mode is rigid.  0 or the plot's error. */
int dt_modes_plot_shapes(const char *dir, const dtModel *m, const dtModes *md, dtError *err);

/* ---- load sweep: operating point and modes at mean loads x s, s = a, a + step, ..., b ---- */

typedef struct dtLoadSweep {
  int np;          /* load scales */
  double *scale;   /* np scales [-] */
  int nelem;       /* elements of the model */
  double *torque;  /* np x nelem: every element's operating-point torque [N·m] */
  double *contact; /* np x nelem: teeth in contact, contact flag or NAN (dtOpPoint.contact) */
  int nmax;        /* mode slots per point (m->nbody: at most one mode per body) */
  int *nmodes;     /* np: modes found at each scale (at most nmax kept) */
  double *freq;    /* nmax x np: frequency of mode q at point k [Hz] (slot q * np + k) */
  int *rigid;      /* nmax x np: 1 where that mode is a rigid-body mode */
  dtModeTrack trk; /* the modes followed by their shapes across the scales (the plot's lines) */
} dtLoadSweep;

/* Solve the operating point (options oo, its load_scale replaced by each
 * scale) and the modes (mo) at np = floor((b - a) / step) + 1 scales into ls
 * (caller frees with dt_load_sweep_free, also after an error), printing the
 * table (per scale: the torque and teeth of every element that counts
 * teeth, the non-rigid frequencies [Hz]) on out as it goes when out is not
 * NULL.  0, or the first point's error (the operating point's or dt_modes'). */
int dt_load_sweep(const dtModel *m, double a, double b, double step, const dtOpOptions *oo,
                  const dtModesOptions *mo, FILE *out, dtLoadSweep *ls, dtError *err);
void dt_load_sweep_free(dtLoadSweep *ls);

/* Write {"model", "load_sweep": [{"load_scale", "spline_torque",
 * "teeth_in_contact", "freq_hz"}]} to path (whole or not at all); per
 * point freq_hz lists every mode, 0 for a rigid-body one.  0, DT_ERR_IO or
 * DT_ERR_MEMORY. */
int dt_load_sweep_write_json(const char *path, const char *model, const dtModel *m, const dtLoadSweep *ls,
                             dtError *err);

/* Plot the non-rigid frequencies of the lowest eight mode slots against the
 * load scale into DIR/load_sweep.png (dir must exist).  0 or the plot's error. */
int dt_load_sweep_plot(const char *dir, const dtModel *m, const dtLoadSweep *ls, dtError *err);

#endif
