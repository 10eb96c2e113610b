/* dtsim: design checks on a model, for CI: requirements stated in the model
 * file (`load_cases:` and `checks:` sections) or in a checks file of the
 * same schema, each evaluated on every load case it names and reported with
 * its value, limit, margin and verdict.
 *
 * Kinds (the keys of a check decide it):
 *   signal limit   {signal, stat, window, below | above}
 *   spline contact {spline, min_teeth_in_contact | no_separation | max_tooth_torque}
 *   gear rattle    {mesh, max_separation_fraction | max_impacts_per_s}
 *   modal margin   {mode_margin: {orders, rpm, min_margin, load_law, rpm_ref, ...}}
 *   fatigue        {signal, rainflow: {m, N_ref, S_ref}, max_damage}
 *   assumption     {spline, rigid_ok_within, signals}
 * A load case is a named list of `--set` overrides; a check without
 * `load_case:` runs on the model as it is ("nominal").  Every (load case,
 * variant) is compiled once on the calling thread and simulated once,
 * whatever the number of checks that read it; the element sensors the
 * checks need (teeth in contact, flank contact, torque) are added to the
 * document before compiling. */
#ifndef DT_CHECK_H
#define DT_CHECK_H

#include <stdio.h>

#include "../core/dt_model.h"
#include "../core/dt_node.h"

typedef enum {
  DT_CK_SIGNAL = 1,   /* signal limit */
  DT_CK_TEETH_MIN,    /* spline: least teeth in contact */
  DT_CK_NO_SEP,       /* spline: never all teeth apart (least teeth >= 1) */
  DT_CK_TOOTH_TORQUE, /* spline: largest |T| / teeth in contact [N.m] */
  DT_CK_SEPARATION,   /* mesh: fraction of the window with the flanks apart */
  DT_CK_IMPACTS,      /* mesh: flank impacts (apart -> contact) per second */
  DT_CK_MODES,        /* modal margin */
  DT_CK_FATIGUE,      /* rainflow + Miner damage */
  DT_CK_ASSUME        /* rigid vs compliant spline */
} dtCheckKind;

/* How the value is judged: value <= limit passes, value >= limit passes,
 * or a metric without a limit (studies). */
enum { DT_CK_BELOW = 1, DT_CK_ABOVE, DT_CK_NOLIMIT };

/* Verdict of one check on one load case. */
enum { DT_CK_PASS = 0, DT_CK_FAIL = 1, DT_CK_ERROR = 2, DT_CK_INFO = 3 };

typedef struct dtCheck {
  char name[128];
  int kind;  /* dtCheckKind */
  int sense; /* DT_CK_BELOW / ABOVE / NOLIMIT */
  double limit;
  int ncase;
  int *cases; /* indices into dtChecks.lc */
  /* signal, fatigue, assumption */
  char signal[128];
  int stat;      /* dtStat */
  double t0, t1; /* window [s]; t1 INFINITY: to t_end */
  int elem;      /* spline / mesh element index (-1 none) */
  char elem_name[128];
  /* modal margin */
  double *orders;
  int norders;
  double rpm0, rpm1, load_exp, rpm_ref, load_scale;
  double max_zeta; /* modes with damping ratio >= max_zeta are not judged (campbell's); 0: 0.3 */
  int mesh_orders;
  char shaft[128];
  /* fatigue */
  double m, N_ref, S_ref, hours;
  int amplitude; /* 1: S is the cycle's amplitude, 0: its range */
  /* assumption */
  int nsig;
  char (*sigs)[128];
  const char *unit; /* unit of the value ("N.m", "teeth", "1", ...) */
  char file[512];
  int line, column;
} dtCheck;

typedef struct dtLoadCase {
  char name[128];
  int nsets;
  char **sets; /* "path=value" */
  char file[512];
  int line, column;
} dtLoadCase;

/* A model the checks simulate or linearise: a load case as is (rigid -1) or
 * with one spline made rigid (assumption checks). */
typedef struct dtCkUnit {
  int lcase;
  int rigid; /* element made rigid, -1: none */
  dtModel *m;
  int need_sim; /* 0: only modal checks read it */
} dtCkUnit;

/* The result of one check on one load case. */
typedef struct dtCkResult {
  int check, lcase;
  int status;                  /* DT_CK_PASS / FAIL / ERROR / INFO */
  double value, limit, margin; /* margin: (limit - value)/|limit| below, (value - limit)/|limit| above */
  double time_s;               /* wall time of the simulations and analyses it read [s] */
  char msg[1200];              /* the failure or error; for a pass, the detail ("mode 2 ... order 20") */
  double *aux;                 /* scratch (assumption: per signal, compliant then rigid) */
} dtCkResult;

typedef struct dtChecks {
  char model[512]; /* model file */
  int nlc;
  dtLoadCase *lc;
  int ncheck;
  dtCheck *ck;
  int nunit;
  dtCkUnit *unit;
  int nres;
  dtCkResult *res; /* per check, per load case of it, in order */
  double wall_s;   /* wall time of dt_checks_run [s] */
} dtChecks;

/* What dt_checks_prepare reads. */
typedef struct dtCheckSource {
  const dtDoc *model;      /* the model document (not modified) */
  const dtNode *cases;     /* a `load_cases:` map, or NULL */
  const dtNode *checks;    /* a `checks:` map, or NULL */
  const dtNode *metrics;   /* a study's `metrics:` map (signal statistics, limits optional), or NULL */
  const char *const *sets; /* overrides applied to every load case first (the study's own) */
  int nsets;
} dtCheckSource;

/* Parse and validate the checks (names of signals and elements, kinds of
 * elements, windows against t_end: file:line:column errors), compile every
 * unit.  Nothing is simulated.  0 or DT_ERR_INPUT / DT_ERR_MEMORY; free with
 * dt_checks_free (also after an error). */
int dt_checks_prepare(const dtCheckSource *src, dtChecks *c, dtError *err);
void dt_checks_free(dtChecks *c);

/* The checks of the model file at path (its own sections) or of the checks
 * file checks_path (NULL: the model's); sets as `--set`.  Loads, prepares. */
int dt_checks_load(const char *path, const char *checks_path, const char *const *sets, int nsets, dtChecks *c,
                   dtError *err);
/* The same, table files also allowed from the ndata directories of
 * data_path (--data-path, as dt_model_load_paths). */
int dt_checks_load_paths(const char *path, const char *checks_path, const char *const *sets, int nsets,
                         const char *const *data_path, int ndata, dtChecks *c, dtError *err);

/* Run every unit (nthreads threads) and evaluate every check into c->res.
 * Returns 0 (look at the verdicts) or DT_ERR_MEMORY; a failed simulation
 * makes the checks that read it DT_CK_ERROR with the solver's message. */
int dt_checks_run(dtChecks *c, int nthreads, dtError *err);

/* Evaluate the checks for one sample of a study on the calling thread: the
 * np parameters paths[k] = theta[k] set on clones of the units.  out: c->nres
 * results (the caller's array).  0 or DT_ERR_MEMORY. */
int dt_checks_run_sample(const dtChecks *c, int np, const char *const *paths, const double *theta,
                         dtCkResult *out, dtError *err);

/* Counts of verdicts in c->res (any pointer may be NULL). */
void dt_checks_count(const dtChecks *c, int *pass, int *fail, int *error);
const char *dt_check_kind_name(int kind);
/* What check k measures, for people ("shaft_torque abs_max", "sp1 min_teeth_in_contact"). */
void dt_check_label(const dtCheck *k, char *buf, size_t n);
/* The unit of k's value for text ("" when dimensionless) and the blank before it. */
const char *dt_check_unit(const dtCheck *k);
const char *dt_check_unit_sep(const dtCheck *k);
const char *dt_check_status_name(int status);

/* The table: check, load case, value, limit, margin, verdict (and the
 * messages of the failures and errors below it). */
void dt_checks_print(const dtChecks *c, FILE *f);
/* JSON report / JUnit XML (one testsuite per model, one testcase per check
 * and load case), whole or not at all.  0 or DT_ERR_IO. */
int dt_checks_write_json(const dtChecks *c, const char *path, dtError *err);
int dt_checks_write_junit(const dtChecks *c, const char *path, dtError *err);

/* ---- building blocks (studies, tests) ---- */
/* Evaluate one check kind from a finished simulation of unit u (the model
 * simulated m, its rows): called by the simulation jobs' post hook. */
int dt_check_reduce(const dtChecks *c, int unit, const dtModel *m, const double *v, long nrow, int ncol,
                    dtCkResult *res);
/* Modal margin of check k on model m into r. */
int dt_check_modes(const dtCheck *k, const dtModel *m, dtCkResult *r);
/* Verdict, margin and message of r from its value (after the reductions). */
void dt_check_finish(const dtChecks *c, dtCkResult *r);

#endif
