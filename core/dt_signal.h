/* dtsim: time signals for loads and clutch engagement (SIGNAL in the model
 * file): a number, {mean, harmonics}, {step}, {sine}, {ramp}, {pulse},
 * {table, column} or a list of these (summed).
 *
 * A torque may also follow a shaft's angle (speed-synchronous excitation:
 * engine firing orders, e-machine slot ripple): a harmonic
 * {order: q, amp, phase, of: INERTIA} = amp cos(q theta_of + phase), and a
 * table of torque against angle {table: F.csv, column: T, of: INERTIA,
 * angle_column: theta, angle_unit: deg} (linear interpolation, periodic over
 * the table's span: the last angle closes the cycle).  Such terms are only
 * allowed in torques (si_unit "N.m": the loads); the loader resolves `of`
 * to an inertia (dt_model_build_structure). */
#ifndef DT_SIGNAL_H
#define DT_SIGNAL_H

#include "dt_node.h"
#include "dt_units.h"

typedef enum {
  DT_SIG_CONST = 1,  /* a[0] */
  DT_SIG_HARMONIC,   /* a[0] freq [Hz], a[1] amp, a[2] phase [rad]: amp*cos(2 pi f t + phase) */
  DT_SIG_STEP,       /* a[0] t0, a[1] height, a[2] offset */
  DT_SIG_SINE,       /* a[0] amp, a[1] freq, a[2] phase, a[3] offset, a[4] t0 */
  DT_SIG_RAMP,       /* a[0] height, a[1] duration, a[2] t0, a[3] offset */
  DT_SIG_PULSE,      /* a[0] amp, a[1] width [%], a[2] period, a[3] offset, a[4] t0, a[5] count (<0: inf) */
  DT_SIG_TABLE,      /* tt/yy: nt samples, linear interpolation, ends held */
  DT_SIG_ORDER,      /* of an angle: a[0] order, a[1] amp, a[2] phase [rad]: amp*cos(order theta + phase) */
  DT_SIG_ANGLE_TABLE /* of an angle: tt angles [rad] / yy: nt samples, periodic over tt[nt-1] - tt[0] */
} dtSignalKind;

typedef struct dtSignalTerm {
  dtSignalKind kind;
  double a[6];
  char path[48];    /* where it came from below the signal ("harmonics.1", "0.step", "mean", "" for
                       a bare number): its parameters are PATH.KEY (a constant: PATH itself) */
  int nt;
  double *tt, *yy;  /* table samples (owned) */
  char *of_name;    /* angle terms: the inertia whose angle they follow (owned) */
  int of;           /* its index once resolved (dt_signal_resolve), -1 before and for time terms */
  int line, column; /* position of `of` (messages) */
} dtSignalTerm;

typedef struct dtSignal {
  int n;
  dtSignalTerm *terms; /* owned */
} dtSignal;

/* Where table files come from: a relative name resolves against dir (the
 * model file's directory); the file, after symlinks (realpath), must lie in
 * dir's tree or in one of the ndata directories (absolute, symlinks
 * resolved: dtDoc.data_path), else the table is refused naming the rule. */
typedef struct dtFiles {
  const char *dir;
  char *const *data;
  size_t ndata;
} dtFiles;

/* Parse node n as a SIGNAL whose values have SI unit si_unit ("N.m", "1").
 * files: where table files may come from (NULL: the working directory's
 * tree). what/elem for messages.
 * Returns 0 or DT_ERR_INPUT (err filled with file:line:column). */
int dt_signal_parse(dtSignal *s, const dtNode *n, dtUnits *u, const char *si_unit, const dtFiles *files,
                    const char *what, const char *elem, dtError *err);
/* A constant signal. */
int dt_signal_const(dtSignal *s, double v);
void dt_signal_free(dtSignal *s);
/* Deep copy. */
int dt_signal_copy(dtSignal *dst, const dtSignal *src);

/* A numeric parameter of a signal, by its path below the signal ("mean",
 * "harmonics.1.amp", "step.height", "0.sine.freq", "" for a bare number):
 * *term and *slot locate it (s->terms[term].a[slot]); *unit is its SI unit,
 * value_unit for the signal's own values.  0, or DT_ERR_INPUT with a message
 * listing the parameters there are (file/line left to the caller). */
int dt_signal_param(const dtSignal *s, const char *path, const char *value_unit, int *term, int *slot,
                    const char **unit, dtError *err);
/* Key of a term's slot below its path ("amp" for slot 1 of a harmonic), ""
 * for a constant's only slot, NULL past the last slot (and for tables). */
const char *dt_signal_slot_key(const dtSignalTerm *t, int slot);
/* Check a new value for slot of a term as the parser does: "'pulse.period'
 * must be > 0", ...; 0 or DT_ERR_INPUT with the message in err (no position). */
int dt_signal_param_check(const dtSignalTerm *t, int slot, double v, dtError *err);

/* Value at t of the terms in time (terms of an angle are not included: see
 * dt_signal_angle_term). */
double dt_signal_eval(const dtSignal *s, double t);
/* Value of an angle term (of >= 0) at the angle theta [rad] of its inertia,
 * and its slope d/dtheta into *dv (dv may be NULL); 0 for a time term. */
double dt_signal_angle_term(const dtSignalTerm *t, double theta, double *dv);
/* Number of angle terms in s. */
int dt_signal_angle_terms(const dtSignal *s);
/* Resolve the `of` names of s's angle terms with find (an inertia index or
 * -1); the first unknown name is returned in *bad (NULL: all resolved). */
void dt_signal_resolve(dtSignal *s, int (*find)(const void *ctx, const char *name), const void *ctx,
                       const dtSignalTerm **bad);
/* Long-run mean: a constant, 0 for a harmonic (of time or of an angle), the
 * average over a period of an endless pulse train, the final value of a
 * step, ramp or finite pulse train, the offset of a sine, the time average
 * of a table over its span, the angle average of an angle table over its
 * span (its mean over a cycle at any steady speed). */
double dt_signal_mean(const dtSignal *s);
/* Earliest time > t at which the signal jumps or has a kink it announces
 * (step, ramp corners, pulse edges, sine start); HUGE_VAL if none. Table
 * samples are not announced. */
double dt_signal_next_break(const dtSignal *s, double t);

#endif
