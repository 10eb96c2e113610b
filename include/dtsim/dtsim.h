/* dtsim: the public C API of libdtsim, in one include.
 *
 *   #include <dtsim/dtsim.h>
 *   cc app.c $(pkg-config --cflags --libs dtsim)      or, in CMake,
 *   find_package(dtsim REQUIRED)  target_link_libraries(app PRIVATE dtsim::dtsim)
 *
 * The headers below are the library's own layer headers, installed under
 * include/dtsim/ in the source tree's layout (core/, elements/, models/,
 * solver/, analysis/), so their relative includes work installed and there
 * is one declaration of every function.  Each function is documented where
 * it is declared: units (SI throughout), ownership ("caller frees with
 * dt_..._free"), error values (a dtError with file:line:column; the library
 * never prints to stdout, exits or aborts).
 *
 * Typical use (examples/embed/embed.c):
 *   dtError err;
 *   dtModel *m = dt_model_load("model.yaml", NULL, 0, &err);      // models/dt_loader.h
 *   dtParam h;                                                   // models/dt_param.h
 *   dt_param_find(m, "motor.J", &h, &err);
 *   dt_param_set(m, &h, 0.03, &err);                             // SI: kg.m2
 *   dtData *d = dt_data_new(m, &err);                            // solver/dt_sim.h
 *   dtSimOptions o = {0};                                        // 0: the model's settings
 *   dtResult r = {0};
 *   dt_simulate(m, d, &o, &r, &err);                             // rows: time, sensors...
 *   dt_result_free(&r); dt_data_free(d); dt_model_free(m);
 *
 * CMake installs the headers included below and what they include in turn
 * (the list is read from this file), so a header of the public API is added
 * here and nowhere else.
 */
#ifndef DTSIM_DTSIM_H
#define DTSIM_DTSIM_H

#include "dtsim/version.h" /* DTSIM_VERSION, dt_version() (generated) */

#ifdef __cplusplus
extern "C" {
#endif

/* core: errors, the YAML node tree, units, signals, CSV, the dtModel layout */
#include "core/dt_error.h"
#include "core/dt_node.h"
#include "core/dt_units.h"
#include "core/dt_signal.h"
#include "core/dt_csv.h"
#include "core/dt_model.h"
/* elements: the element type table; Kahraman's spline displacement function */
#include "elements/dt_element.h"
#include "elements/spline_g.h"
/* models: load and compile a model file, look-ups on a compiled model,
 * parameter handles (dt_param_find / _get / _set) and clones */
#include "models/dt_loader.h"
#include "models/dt_model_api.h"
#include "models/dt_param.h"
/* solver: simulation (CVODE + KLU), statistics, drives */
#include "solver/dt_sim.h"
/* analysis: operating point and modes, sweeps, Campbell, compare, fit,
 * diagnose, residual statistics, plots, and the writers of their results */
#include "analysis/dt_linear.h"
#include "analysis/dt_modes_write.h"
#include "analysis/dt_sweep.h"
#include "analysis/dt_sweep_write.h"
#include "analysis/dt_campbell.h"
#include "analysis/dt_compare.h"
#include "analysis/dt_recording.h"
#include "analysis/dt_simpool.h"
#include "analysis/dt_fit.h"
#include "analysis/dt_fit_write.h"
#include "analysis/dt_diagnose.h"
#include "analysis/dt_residual.h"
#include "analysis/dt_plot.h"
#include "analysis/dt_plot_xy.h"

#ifdef __cplusplus
}
#endif

#endif
