/* dtsim: simulation of a compiled model with CVODE (BDF, Newton) and a sparse
 * analytic Jacobian factored by KLU; contact changes and stick/slip switches
 * located by root finding; output by interpolation at dt_out. */
#ifndef DT_SIM_H
#define DT_SIM_H

#include "../core/dt_model.h"
#include "../elements/dt_element.h"

typedef struct dtStats {
  long steps;      /* integrator steps */
  long rhs_evals;  /* right-hand side evaluations (incl. for roots) */
  long jac_evals;  /* Jacobian evaluations */
  long events;     /* contact changes and stick/slip switches */
  long reinits;    /* integrator restarts (events, signal breaks) */
  long err_fails;  /* local error test failures */
  long conv_fails; /* nonlinear convergence failures */
  double wall_s;   /* wall time of the simulation [s] */
} dtStats;

typedef struct dtResult {
  int ncol; /* 1 + number of sensors: time, sensors... */
  long nrow, cap;
  double *v;      /* nrow * ncol values, row major (owned) */
  int complete;   /* 1 when t_end was reached */
  double t_fail;  /* time of a solver failure (or of the stop: last accepted time) */
  int wall_limit; /* 1 when the wall-clock limit (max_wall_s) ended the run */
} dtResult;

/* Where a running simulation is (dtSimOptions.progress). */
typedef struct dtProgress {
  double t;      /* simulated time reached: the last accepted step [s] */
  double t_end;  /* end time [s] */
  double wall_s; /* wall time since the start of dt_simulate [s] */
  long steps;    /* integrator steps so far */
  long rows;     /* output rows delivered so far */
} dtProgress;

/* Options of one simulation (zero = model's settings). */
typedef struct dtSimOptions {
  double rtol, atol;   /* override tolerances when > 0 */
  double t_end;        /* override t_end when > 0 */
  double dt_out;       /* override dt_out when > 0 */
  int dense_lsolver;   /* 1: SUNDIALS dense LU instead of KLU (benchmarks only) */
  const double *t_out; /* if not NULL: output at these n_out ascending times >= 0 instead of
                            every dt_out; the run ends at the last one (fits, recordings) */
  long n_out;
  const double *y0; /* if not NULL: start from this state (m->nstate values, e.g. an
                            operating point or the end of a previous run, dt_data_final_state)
                            instead of the model's initial state; modes follow from it */
  /* Row sink: if not NULL, every output row (time, then the sensors: ncol
   * values, valid during the call) goes to row(row_ctx, ...) as soon as it is
   * computed and is not stored in the dtResult, whose memory then does not
   * grow with the rows (res->nrow counts the rows delivered).  A non-zero
   * return stops the run cleanly: dt_simulate returns DT_ERR_STOPPED. */
  int (*row)(void *ctx, const double *row, int ncol);
  void *row_ctx;
  /* Progress callback: if not NULL, called about every progress_s of wall
   * time (<= 0: 0.1 s; checked every 16 steps and inside an integrator step
   * that takes long); a non-zero return stops the run as the row sink's does
   * (DT_ERR_STOPPED). */
  int (*progress)(void *ctx, const dtProgress *p);
  void *progress_ctx;
  double progress_s;
  /* Wall-clock limit [s]: > 0 overrides the model's simulation.max_wall_s
   * (0 there: none).  Reaching it ends the run as a solver failure
   * (DT_ERR_SOLVER, rows kept, res->wall_limit = 1). */
  double max_wall_s;
} dtSimOptions;

/* How the loads are applied in a dtData (analyses: operating point, sweeps).
 * Default: as in the model file, load_scale 1, no extra excitation. */
typedef struct dtDrive {
  int mean_loads;    /* 1: every load at its long-run mean (dt_signal_mean) */
  double load_scale; /* every load multiplied by this */
  int x_inertia;     /* >= 0: an extra torque x_amp*cos(2 pi x_freq t + x_phase) on this inertia */
  double x_amp, x_freq, x_phase; /* [N·m], [Hz], [rad] */
  double x_order;                /* > 0: the extra torque follows the inertia's angle instead of time,
                        x_amp*cos(x_order theta + x_phase) (speed-synchronous excitation) */
} dtDrive;

typedef struct dtData dtData;

/* Simulation state for model m (m must outlive it). Caller frees with
 * dt_data_free.  One model serves many dtData. NULL + err on failure. */
dtData *dt_data_new(const dtModel *m, dtError *err);
void dt_data_free(dtData *d);

/* Simulate from the model's initial state to t_end.  res receives the
 * sampled rows (caller frees with dt_result_free), or with opt->row set only
 * their count.  Returns 0, or DT_ERR_SOLVER with err saying at what time and
 * which element was changing fastest (also for a stalled integration: steps
 * below 1e-14 t, a step that never ends, DT_MAX_STEPS steps, a Jacobian that
 * overflows; and when the wall-clock limit is reached); res then holds the
 * rows computed so far (complete = 0).  DT_ERR_STOPPED when the row sink or
 * the progress callback stopped the run; DT_ERR_INPUT, before any row, for
 * what cannot finish: t_end / max_step above DT_MAX_STEPS, an initial state
 * whose angle reach |w| t_end or kinetic energy J w^2 overflows. */
int dt_simulate(const dtModel *m, dtData *d, const dtSimOptions *opt, dtResult *res, dtError *err);
/* Number of output rows dt_simulate(m, ., opt, ...) delivers when it completes
 * (opt may be NULL).  0 when opt's output times are not valid. */
long dt_sim_rows(const dtModel *m, const dtSimOptions *opt);
const dtStats *dt_data_stats(const dtData *d);
/* Set / read the load drive of d (see dtDrive).  The set is checked: an
 * x_inertia out of range or a non-finite value gives DT_ERR_INPUT. */
int dt_data_set_drive(dtData *d, const dtDrive *dr, dtError *err);
dtDrive dt_data_drive(const dtData *d);
/* State (m->nstate values) and time at the end of the last dt_simulate on d
 * (also after a solver failure: the last accepted state).  0, or -1 if d has
 * not simulated yet. */
int dt_data_final_state(const dtData *d, double *y, double *t);
void dt_result_free(dtResult *r);

/* ---- lower-level access (tests, linearisation, diagnosis) ---- */

/* Consistent initial state y0 (length m->nstate) with modes initialised. */
int dt_initial_state(const dtModel *m, dtData *d, double *y0, dtError *err);
/* State derivative at (t, y) with the current discrete modes. */
int dt_rhs_eval(const dtModel *m, dtData *d, double t, const double *y, double *ydot);
/* Jacobian values (CSR on m->rowptr/colind, m->nnz entries) at (t, y). */
int dt_jac_eval(const dtModel *m, dtData *d, double t, const double *y, double *vals);
/* Sensor values at (t, y) into out (m->nsensor values). */
int dt_sensors_eval(const dtModel *m, dtData *d, double t, const double *y, double *out);
/* Torque of every element at (t, y) as the `torque` sensor reports it (rigid
 * and stuck elements: the link torque that the rest of the network makes them
 * carry), after making the stick-slip modes consistent with y as at the
 * start of a simulation (engagements at t, releases of what cannot hold).
 * T: m->nelem values.  0, or the evaluation's failure code. */
int dt_elem_torques(const dtModel *m, dtData *d, double t, const double *y, double *T);
/* Total kinetic + potential energy of shafts/springs is element specific; the
 * kinetic energy 1/2 sum J_i w_i^2 at y: */
double dt_kinetic_energy(const dtModel *m, const double *y);

#endif
