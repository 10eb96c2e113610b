/* dtsim: writers of a stepped-sine sweep (analysis/dt_sweep.h) as `dtsim
 * sweep` shows them: the terminal table, the CSV and JSON files (contracts:
 * columns and keys are added, never renamed or removed) and one PLplot
 * figure per sensor.  Files are written whole or not at all. */
#ifndef DT_SWEEP_WRITE_H
#define DT_SWEEP_WRITE_H

#include <stdio.h>

#include "../core/dt_model.h"
#include "dt_sweep.h"

/* Print the sweep table on out: the excitation (amplitude [N·m], inertia,
 * start, notes), the options used, per point frequency [Hz], branch,
 * convergence, periods and every sensor's first-harmonic amplitude (in the
 * sensor's unit), then per sensor its largest response and, with up_down,
 * the hysteresis band.  model: the name shown (the model file as given);
 * excite: the excited inertia; o: the options the sweep was asked with.
 * 0, or DT_ERR_IO when writing to out fails. */
int dt_sweep_print(const dtModel *m, const dtSweepResult *r, const char *model, int excite,
                   const dtSweepOptions *o, FILE *out, dtError *err);

/* Write the CSV freq_hz,branch,converged,periods,<s>_mean,<s>_amp1..H,
 * <s>_phase1,<s>_p2p (one row per point, in sweep order) to path.  0,
 * DT_ERR_IO ("cannot write 'PATH': reason") or DT_ERR_MEMORY. */
int dt_sweep_write_csv(const char *path, const dtModel *m, const dtSweepResult *r, dtError *err);

/* Write the JSON document {"model", "excite", "amp", "amp_note", "start",
 * "linear_start", "notes", "up_down", "harmonics", "tol", "max_periods",
 * "samples_per_period", "rtol", "atol", "threads", "wall_s", "steps",
 * "not_converged", "sensors": [{"name", "unit", "compared", "hysteresis"}],
 * "points": [{"freq_hz", "branch", "converged", "periods", "change",
 * "sensors": {NAME: {"mean", "p2p", "amp": [...], "phase": [...]}}}]} to
 * path; null where a value is not finite.  0, DT_ERR_IO or DT_ERR_MEMORY. */
int dt_sweep_write_json(const char *path, const char *model, const dtModel *m, const dtSweepResult *r,
                        int excite, const dtSweepOptions *o, dtError *err);

/* Per sensor DIR/sweep_<sensor>.png (dir must exist): amplitude of every
 * harmonic against frequency on a logarithmic axis (6 decades below the
 * largest; linear for a constant sensor), up branches solid, down dashed,
 * points that did not settle marked.  model: the title's name.  Each file
 * written is named on log when log is not NULL.  0 or the plot's error. */
int dt_sweep_plot(const char *dir, const dtModel *m, const dtSweepResult *r, const char *model, int excite,
                  FILE *log, dtError *err);

#endif
