/* dtsim: stepped-sine forced response (frequency sweep) at periodic steady
 * state.
 *
 * Every load of the model is held at its long-run mean (dt_signal_mean) and
 * one inertia gets an extra torque amp*cos(2 pi f t).  At each frequency f the
 * model is integrated in chunks of whole periods T = 1/f (so the excitation
 * phase runs on across chunks) until the sensor samples of the last period
 * agree with those of the period before:
 *
 *   max_k |s(t_k + T) - s(t_k)| <= tol * p2p(s) + 10 * rtol * max_k |s|
 *
 * for every sensor that measures a speed, torque, acceleration or angle
 * (an angle that grows with the rotation at the start state, that of a
 * rotating inertia or the relative angle of a slipping element, is compared
 * without the mean offset between the two periods, and its harmonics are
 * those of the signal less its linear drift; teeth-in-contact and mode
 * sensors are not compared), or max_periods is reached (the point is
 * then flagged not converged, never dropped).  From the last period, per
 * sensor: the mean, the peak-to-peak and the amplitude and phase of the
 * harmonics 1..H by a DFT of `samples` points per period
 * (s ~ mean + sum_h amp_h cos(2 pi h f t + phase_h), t from the start of a
 * period, in phase with the excitation cos(2 pi f t)).
 *
 * Start state: the operating point (dt_operating_point under the mean loads)
 * when it can be computed, else the model's initial state (see start), plus
 * (unless no_guess) the periodic response at f of the model linearised
 * there, Re(amp (i w I - J)^-1 B) with J = d ydot/dy and B = d ydot/dT_x
 * (dense, up to 600 states): a sudden excitation from rest would excite
 * every mode, whose decay takes seconds in a lightly damped drive.
 * Independent frequencies (up_down = 0) each start from that state and run
 * in parallel threads (one dtData each; results do not depend on the number
 * of threads).  A continuation sweep (up_down = 1) runs in order: the up
 * branch f0 -> f1, each point from the previous point's final state, then the
 * down branch f1 -> f0 continuing from the end of the up branch, so jumps and
 * hysteresis of a nonlinear response show as different branches.  Unless
 * no_guess, each step moves that state by the change of the linear response,
 * Re(amp (Y(f_k) - Y(f_k-1))) (a predictor: the nonlinear part, i.e. the
 * branch, carries on; measured on the example gearbox: 14 instead of 538
 * periods per point).
 *
 * Angles: with the operating point as start, before every run each rotating
 * component is turned back by a rigid rotation (a multiple of its mesh
 * angle period) so that absolute angles stay small: relative angles are
 * differences of absolute ones, and CVODE's relative tolerance on a large
 * absolute angle would swamp them.
 *
 * Limitation: every run starts at t = 0 (the phase of the excitation runs
 * on), so elements with time-dependent inputs (clutch engagement signals)
 * see only their first chunk of periods (time_note says so). */
#ifndef DT_SWEEP_H
#define DT_SWEEP_H

#include <stdio.h>

#include "../core/dt_model.h"

enum { DT_SWEEP_START_AUTO = 0, DT_SWEEP_START_INITIAL = 1, DT_SWEEP_START_OP = 2 };
enum { DT_SWEEP_SINGLE = 0, DT_SWEEP_UP = 1, DT_SWEEP_DOWN = 2 }; /* branch of a point */
/* How a point's convergence was judged (dtSweepResult.criterion):
 * PERIODIC: the last period repeats the one before (the test above);
 * COMMON: the response repeats over the common period q T of the forcing
 *   and the parametric excitation (f_p / f = p / q, q <= 16);
 * STATS: the statistics of the response agree between the last two blocks
 *   of B forcing periods (B = max(2, chunk / 2)), Hann-weighted: the mean,
 *   the harmonics 1..H of f (DFT at the forcing harmonics) and the
 *   amplitude envelope (sqrt 2 times the RMS about the mean: all of the
 *   response, the parametric part too), each within tol * p2p + 10 rtol
 *   max|s| (a period's own maximum is not used: it samples the beat of the
 *   forcing and mesh phases and moves by a few % in a converged response).
 * A parametrically excited response (a mesh whose stiffness varies with its
 * angle, found at the operating point) is quasi-periodic: it contains the
 * mesh frequency and its combinations with f and never repeats at the
 * forcing period; after a first chunk that is not periodic such a point is
 * sampled densely (at least 4 samples per parametric cycle) and judged by
 * COMMON, else STATS; its mean, p2p and harmonics are then those of the
 * last block (or of the last common period). */
enum { DT_SWEEP_PERIODIC = 1, DT_SWEEP_COMMON = 2, DT_SWEEP_STATS = 3 };

typedef struct dtSweepOptions {
  int excite;    /* inertia that receives the excitation torque (index) */
  double amp;    /* excitation amplitude [N·m]; 0: 10 % of the largest |mean load|,
                          or 1 N·m if every mean load is 0 (amp_note says which) */
  double f0, f1; /* frequency range [Hz], 0 < f0 < f1 */
  int points;    /* frequencies, >= 2, spaced linearly (log_spacing: geometrically) */
  int log_spacing;
  int up_down;       /* 1: continuation up then down (in order, one thread) */
  int harmonics;     /* H, harmonics per sensor; 0: 3 (at most samples/2 - 1) */
  double tol;        /* periodicity tolerance relative to each sensor's p2p; 0: 1e-4 */
  int chunk;         /* periods simulated per integration run; 0: 4 (>= 2) */
  int max_periods;   /* periods per frequency before giving up; 0: 1000 */
  int samples;       /* samples per period; 0: 64 (>= 8) */
  int threads;       /* worker threads for independent frequencies; 0: 2 (max 64) */
  double rtol, atol; /* integrator tolerances; 0: the model's, rtol tightened to at most
                          1e-10 (atol scaled by the same factor): the periodicity test
                          compares differences of order tol * p2p, which for a small
                          response on a large mean needs a tight integration */
  int start;         /* DT_SWEEP_START_AUTO (operating point, else initial state),
                          _INITIAL (the model's initial state) or _OP (operating point or
                          an error) */
  const double *y0;  /* if not NULL: start from this state (m->nstate values) instead */
  int no_guess;      /* 1: start exactly at the start state; 0 (default): add the periodic
                          response of the model linearised there (independent points and a
                          continuation's first point), so that mainly the nonlinear part of
                          the response has to settle */
  double order;      /* > 0: excite at an order of the excited inertia's angle,
                          amp cos(order theta), each point at the speed 2 pi f / order of that
                          inertia, set by scaling the mean loads (a speed sweep); 0: amp cos(2 pi f t)
                          at the operating point of the file's loads */
} dtSweepOptions;

typedef struct dtSweepResult {
  dtSweepOptions opt; /* the options used, defaults filled in (opt.y0 not kept) */
  int npts;           /* points (2 * points with up_down) in sweep order */
  int nsensor, nharm;
  double *freq;         /* npts [Hz] */
  int *branch;          /* npts: DT_SWEEP_SINGLE, _UP or _DOWN */
  int *converged;       /* npts: 1 when periodic within tol */
  int *periods;         /* npts: periods simulated */
  double *change;       /* npts: largest period-to-period change / p2p over the compared sensors */
  int *criterion;       /* npts: what held (DT_SWEEP_PERIODIC, DT_SWEEP_COMMON, DT_SWEEP_STATS), 0 none */
  int *common;          /* npts: the common period in forcing periods (DT_SWEEP_COMMON) */
  double *load_scale;   /* npts: load scale of the point (1; --order: the one giving its speed) */
  double *speed;        /* npts: speed of the excited inertia at the point's operating point [rad/s]
                           (NAN when the sweep does not start from an operating point) */
  double *mean, *p2p;   /* npts x nsensor: mean and peak-to-peak over the last period */
  double *amp, *phase;  /* npts x nsensor x nharm: harmonic h+1 amplitude, phase [rad] */
  int *compared;        /* nsensor: 1 if the sensor enters the periodicity test */
  double amp_used;      /* excitation amplitude [N·m] */
  char amp_note[320];   /* how amp_used was chosen */
  int start_used;       /* DT_SWEEP_START_INITIAL or _OP (or -1: the caller's y0) */
  char start_note[300]; /* why the operating point was not used, if it was not */
  char time_note[256];  /* set if an element has time-dependent inputs (each run restarts t) */
  int nparam;           /* parametric excitations found at the operating point */
  double fpar[8];       /* their frequencies [Hz] (at the file's loads) */
  char param_note[400]; /* which, and how convergence is then judged ("" if none) */
  char load_note[300];  /* loads that follow a shaft's angle: held at their mean ("" if none) */
  int guess_used;       /* 1 if the linear periodic response was added to the start */
  int threads_used;
  long steps;    /* integrator steps, all points */
  double wall_s; /* wall time [s] */
} dtSweepResult;

/* Run the sweep.  res is filled (free with dt_sweep_free, also after an
 * error).  Returns 0, DT_ERR_INPUT (bad options: the message says which),
 * DT_ERR_SOLVER (a point failed: the message gives its frequency and the
 * solver's message) or DT_ERR_MEMORY. */
int dt_sweep(const dtModel *m, const dtSweepOptions *o, dtSweepResult *res, dtError *err);
void dt_sweep_free(dtSweepResult *res);

/* Index into res->amp / res->phase of point i, sensor s, harmonic h (0-based). */
static inline long dt_sweep_idx(const dtSweepResult *r, int i, int s, int h) {
  return ((long)i * r->nsensor + s) * r->nharm + h;
}

/* Hysteresis band of sensor s in a continuation sweep: where the up and down
 * branches' first-harmonic amplitudes differ by more than rel times the
 * larger.  On return *f_lo / *f_hi are the midpoints between the band's
 * outermost differing frequencies and their agreeing neighbours (estimates
 * of the jump-down and jump-up frequencies; the band edge itself if it
 * reaches the end of the range).  1 if there is a band, 0 if none (or no
 * up/down branches). */
int dt_sweep_band(const dtSweepResult *r, int s, double rel, double *f_lo, double *f_hi);

/* "up", "down" or "single". */
const char *dt_sweep_branch_name(int branch);
/* "periodic", "common period", "statistics" or "none". */
const char *dt_sweep_criterion_name(int criterion);
/* Lines "PREFIXnote: ..." for the parametric excitation and the loads that
 * follow an angle, and "PREFIXconvergence: ..." saying how many points each
 * criterion judged (only when one other than periodic held). */
void dt_sweep_print_notes(const dtSweepResult *r, const char *prefix, FILE *f);

#endif
