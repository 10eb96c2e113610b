/* dtsim run: simulate a model file and write the sensor table.
 *
 * Rows are streamed to the output (a temporary file renamed at the end, or
 * standard output) as the solver computes them: memory does not grow with
 * the rows.  What ends a run early keeps the rows computed: a solver failure
 * (exit 3), SIGINT / SIGTERM (the row in progress is finished; exit 130 /
 * 143) and the wall-clock limit (exit 3) leave OUT.incomplete.csv, whose
 * first line starts `# INCOMPLETE`; on standard output that line comes
 * last.  The output is opened before simulating (unwritable: exit 4 at
 * once) and its size bounded before simulating (rows x columns). */
#include <errno.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "../models/dt_loader.h"
#include "../solver/dt_sim.h"
#include "args.h"
#include "commands.h"

/* The one piece of global mutable state of the CLI: the signal that asked
 * the run to stop (0: none).  Set by the handler, read by the row sink and
 * the progress callback, which then end the run cleanly. */
static volatile sig_atomic_t stop_signal;

static void on_signal(int sig) { stop_signal = sig; }

/* Largest printed width of a value: "%.10g" time -1.234567891e-308 (17),
 * "%.12g" sensor with its comma ,-1.23456789012e-308 (20). */
#define DT_TIME_CHARS  17
#define DT_VALUE_CHARS 20
/* Output bound by default [bytes] (--max-output). */
#define DT_MAX_OUTPUT_DEFAULT 1e10

typedef struct RunOut {
  FILE *f;
  const dtModel *m;
  long rows;
  double t_last; /* time of the last row written [s] */
  int werr;      /* errno of a write error (0: none) */
  int tty;       /* progress line on stderr */
  double shown;  /* wall time of the last progress line [s] */
  int printed;
} RunOut;

static void header(FILE *f, const dtModel *m) {
  fputs("time", f);
  for (int s = 0; s < m->nsensor; s++) fprintf(f, ",%s", m->sensor[s].name);
  fputc('\n', f);
}

/* Row sink: one row as text, the header before the first (nothing is
 * written when the model is refused before simulating). */
static int row_sink(void *ctx, const double *row, int ncol) {
  RunOut *o = ctx;
  if (o->rows == 0) header(o->f, o->m);
  fprintf(o->f, "%.10g", row[0]);
  for (int c = 1; c < ncol; c++) fprintf(o->f, ",%.12g", row[c]);
  fputc('\n', o->f);
  o->rows++;
  o->t_last = row[0];
  if (ferror(o->f)) {
    o->werr = errno ? errno : EIO;
    return 1;
  }
  return stop_signal != 0;
}

static void duration(double s, char *buf, size_t n) {
  if (!(s < 1e7))
    snprintf(buf, n, "unknown");
  else if (s < 60)
    snprintf(buf, n, "%.0f s", s);
  else if (s < 3600)
    snprintf(buf, n, "%d min %02d s", (int)(s / 60), (int)fmod(s, 60));
  else
    snprintf(buf, n, "%d h %02d min", (int)(s / 3600), (int)fmod(s / 60, 60));
}

/* Progress line (a terminal only, after the first second, twice a
 * second) and the stop on a signal between rows. */
static int on_progress(void *ctx, const dtProgress *p) {
  RunOut *o = ctx;
  if (o->tty && p->wall_s >= 1.0 && p->wall_s - o->shown >= 0.5) {
    double rate = p->t / p->wall_s;
    char eta[32];
    duration(rate > 0 ? (p->t_end - p->t) / rate : HUGE_VAL, eta, sizeof eta);
    fprintf(stderr, "\rdtsim run: t = %.6g of %g s (%.1f %%), %.3g s simulated per s, ETA %s\033[K", p->t,
            p->t_end, 100.0 * p->t / p->t_end, rate, eta);
    o->shown = p->wall_s;
    o->printed = 1;
  }
  return stop_signal != 0;
}

/* Size in bytes from "5e9", "20G", "500M", "0" (no bound).  0 or 2. */
static int parse_size(const char *opt, const char *s, double *out) {
  char *end = NULL;
  double v = s ? strtod(s, &end) : NAN;
  const char *units = "kMGT";
  const char *u = end && *end ? strchr(units, *end) : NULL;
  if (u && end[1] == '\0') v *= pow(1000.0, (double)(u - units + 1));
  if (!s || end == s || (*end && !(u && end[1] == '\0')) || !(v >= 0) || !isfinite(v)) {
    fprintf(stderr, "dtsim run: %s expects a size in bytes (e.g. 5e9, 500M, 20G; 0: no bound), got '%s'\n",
            opt, s ? s : "");
    return 2;
  }
  *out = v;
  return 0;
}

static void size_text(double b, char *buf, size_t n) {
  if (b >= 1e9)
    snprintf(buf, n, "%.3g GB", b / 1e9);
  else
    snprintf(buf, n, "%.3g MB", b / 1e6);
}

/* The output's size is known before simulating: refuse it above the bound
 * (exit 2), warn above 1 GB.  0 or 2. */
static int check_size(const dtModel *m, const dtSimOptions *opt, double bound, int quiet) {
  long rows = dt_sim_rows(m, opt);
  double hdr = 5;
  for (int s = 0; s < m->nsensor; s++) hdr += 1 + (double)strlen(m->sensor[s].name);
  double bytes = hdr + (double)rows * (DT_TIME_CHARS + DT_VALUE_CHARS * (double)m->nsensor + 1);
  char sz[32], bd[32];
  size_text(bytes, sz, sizeof sz);
  if (bound > 0 && bytes > bound) {
    size_text(bound, bd, sizeof bd);
    fprintf(stderr,
            "dtsim run: the output would be up to %s (%ld rows x %d columns), more than the bound of %s; "
            "write fewer rows (simulation.dt_out, t_end) or raise the bound with --max-output SIZE\n",
            sz, rows, m->nsensor + 1, bd);
    return 2;
  }
  if (bytes > 1e9 && !quiet)
    fprintf(stderr, "dtsim run: warning: the output will be up to %s (%ld rows x %d columns)\n", sz, rows,
            m->nsensor + 1);
  return 0;
}

/* SIGINT and SIGTERM end the run cleanly; one that was ignored when dtsim
 * started (nohup, a shell's background job) stays ignored. */
static void catch_signals(void) {
  struct sigaction sa, was;
  memset(&sa, 0, sizeof sa);
  sa.sa_handler = on_signal;
  sa.sa_flags = SA_RESTART; /* a row being written to a pipe is finished, not cut */
  sigemptyset(&sa.sa_mask);
  const int sigs[] = {SIGINT, SIGTERM};
  for (int k = 0; k < 2; k++)
    if (sigaction(sigs[k], NULL, &was) == 0 && was.sa_handler != SIG_IGN) sigaction(sigs[k], &sa, NULL);
}

/* The run ended early with rows written: keep them (incomplete), say so.
 * 0, or 4 when they cannot be kept. */
static int keep_rows(dtOut *out, const RunOut *ro, const dtResult *res, const dtError *err, int rc) {
  char banner[1500], ebuf[1200];
  const char *sig = stop_signal == SIGINT ? "SIGINT" : "SIGTERM";
  if (rc == DT_ERR_STOPPED)
    snprintf(banner, sizeof banner, "INCOMPLETE: interrupted by %s at t = %.9g s", sig, ro->t_last);
  else
    snprintf(banner, sizeof banner, "INCOMPLETE: %s at t = %.9g s: %s",
             res->wall_limit ? "wall-clock limit reached" : "solver failed", res->t_fail,
             dt_error_format(err, ebuf, sizeof ebuf));
  char *kept = NULL;
  if (dt_out_keep_incomplete(out, banner, &kept)) return 4;
  if (rc == DT_ERR_STOPPED && kept)
    fprintf(stderr, "dtsim run: interrupted by %s at t = %.9g s: the %ld rows computed so far are in '%s'\n",
            sig, ro->t_last, ro->rows, kept);
  else if (rc == DT_ERR_STOPPED)
    fprintf(stderr,
            "dtsim run: interrupted by %s at t = %.9g s after %ld rows (last line '# INCOMPLETE ...')\n", sig,
            ro->t_last, ro->rows);
  else if (kept)
    fprintf(stderr, "dtsim run: the %ld rows computed so far are in '%s'\n", ro->rows, kept);
  free(kept);
  return 0;
}

static void print_stats(const dtStats *st) {
  fprintf(stderr,
          "steps: %ld\nrhs_evals: %ld\njac_evals: %ld\nevents: %ld\nreinits: %ld\n"
          "err_test_fails: %ld\nconv_fails: %ld\nwall_time_s: %.6f\n",
          st->steps, st->rhs_evals, st->jac_evals, st->events, st->reinits, st->err_fails, st->conv_fails,
          st->wall_s);
}

/* Open the output (before any work: unwritable is exit 4 at once), stream
 * the rows into it, finish it by how the run ended.  The exit status. */
static int simulate_to(const dtModel *m, const char *out, dtSimOptions *opt, int stats, int quiet) {
  catch_signals();
  dtOut *o = dt_out_open("run", out);
  if (!o) return stop_signal ? 128 + stop_signal : 4;
  dt_out_release_signals(o); /* held while the temporary file was made; ours from here */
  /* the line goes to a terminal, and not into rows printed on the same one */
  RunOut ro = {
      .f = dt_out_file(o), .m = m, .tty = !quiet && isatty(STDERR_FILENO) && (out || !isatty(STDOUT_FILENO))};
  char *buf = dt_out_direct(o) ? NULL : malloc(1 << 20);
  if (buf) setvbuf(ro.f, buf, _IOFBF, 1 << 20); /* fewer, larger writes to the file */
  opt->row = row_sink;
  /* ro outlives the simulation; the pointers are cleared before return */
  // cppcheck-suppress autoVariables
  opt->row_ctx = &ro;
  opt->progress = on_progress;
  // cppcheck-suppress autoVariables
  opt->progress_ctx = &ro;
  dtError err;
  dt_error_clear(&err);
  dtResult res = {0};
  dtData *d = dt_data_new(m, &err);
  int rc = d ? dt_simulate(m, d, opt, &res, &err) : err.code, status;
  if (ro.printed) fputs("\r\033[K", stderr);
  if (rc == 0) {
    status = dt_out_commit(o);
  } else if (ro.werr) {
    if (out)
      fprintf(stderr, "dtsim run: cannot write '%s': %s\n", out, strerror(ro.werr));
    else
      fprintf(stderr, "dtsim run: cannot write to standard output: %s\n", strerror(ro.werr));
    dt_out_discard(o);
    status = 4;
  } else if ((rc == DT_ERR_STOPPED || rc == DT_ERR_SOLVER) && ro.rows > 0) {
    status = rc == DT_ERR_STOPPED ? 128 + stop_signal : dt_cli_report(&err);
    if (keep_rows(o, &ro, &res, &err, rc)) status = 4;
  } else {
    status = dt_cli_report(&err);
    dt_out_discard(o);
  }
  free(buf);       /* after the stream that used it is closed */
  opt->row = NULL; /* ro ends here: the caller's options must not point at it */
  opt->row_ctx = NULL;
  opt->progress = NULL;
  opt->progress_ctx = NULL;
  if (stats && d) print_stats(dt_data_stats(d));
  dt_result_free(&res);
  dt_data_free(d);
  return status;
}

enum {
  O_OUT,
  O_SET,
  O_STATS,
  O_QUIET,
  O_RTOL,
  O_ATOL,
  O_TEND,
  O_MAXWALL,
  O_MAXOUT,
  O_DENSE,
  O_DATAPATH,
  O_N
};

static const dtArgOpt run_opts[O_N] = {
    [O_OUT] = {"output", 'o', DT_ARG_STRING, "OUT.csv", NULL,
               "write the table to OUT.csv (default: standard output); rows are streamed to a temporary name "
               "beside it and renamed at the end, so OUT.csv is never half written (a symlink's target is "
               "written; a device or FIFO is written directly)"},
    [O_SET] = {"set", 0, DT_ARG_LIST, "PATH=VALUE", NULL,
               "override a parameter before the model is validated: sp1.G=rigid, m1.k=1.5e8, "
               "motor.J=\"30 g.m2\", simulation.t_end=0.5, loads.0.torque.mean=40"},
    [O_STATS] =
        {"stats", 0, DT_ARG_FLAG, NULL, NULL,
         "print the solver statistics on standard error: steps, rhs_evals, jac_evals, events, reinits, "
         "err_test_fails, conv_fails, wall_time_s"},
    [O_QUIET] = {"quiet", 0, DT_ARG_FLAG, NULL, NULL,
                 "no progress line on a terminal and no warning about a large output"},
    [O_RTOL] = {"rtol", 0, DT_ARG_NUMBER, "X", NULL,
                "relative tolerance (default: simulation.rtol of the model)", .lo_rule = DT_ARG_GT},
    [O_ATOL] = {"atol", 0, DT_ARG_NUMBER, "X", NULL,
                "absolute tolerance (default: simulation.atol of the model)", .lo_rule = DT_ARG_GT},
    [O_TEND] = {"t-end", 0, DT_ARG_NUMBER, "T", "s", "end time (default: simulation.t_end of the model)",
                .lo_rule = DT_ARG_GT},
    [O_MAXWALL] = {"max-wall", 0, DT_ARG_NUMBER, "S", "s",
                   "wall-clock limit: the run ends like a solver failure, rows kept (default: "
                   "simulation.max_wall_s of the model, else none)",
                   .lo_rule = DT_ARG_GT},
    [O_MAXOUT] =
        {"max-output", 0, DT_ARG_STRING, "SIZE", NULL,
         "largest output in bytes, checked before simulating from rows x columns (5e9, 500M, 20G; 0: no "
         "bound; default 10G)"},
    [O_DENSE] = {"dense", 0, DT_ARG_FLAG, NULL, NULL,
                 "SUNDIALS' dense LU instead of KLU (for the benchmark comparison only)"},
    [O_DATAPATH] = DT_CLI_DATA_PATH_OPT,
};

const dtArgSpec dt_run_spec = {
    "run",
    "MODEL.yaml",
    "simulate; writes time,<sensor>,... at every dt_out (standard output without -o)",
    "One column per sensor, in the order of the model file, from 0 to t_end; t_end/dt_out of the model may "
    "give at most 5e7 rows. Rows are written as they are computed. On a solver failure or the wall-clock "
    "limit the rows computed so far are kept in OUT.incomplete.csv (first line '# INCOMPLETE ...'; on "
    "standard output that line comes last); exit status 3. On SIGINT / SIGTERM the row in progress is "
    "finished, the rows are kept the same way and the exit status is 130 / 143. A progress line (simulated "
    "time, rate, ETA) is shown on standard error when it is a terminal.",
    run_opts,
    O_N};

int dt_cmd_run(int argc, char **argv) {
  dtArgs a;
  int status = dt_args_parse(&dt_run_spec, argc, argv, &a);
  if (status) {
    dt_args_free(&a);
    return status == DT_ARGS_HELP ? 0 : status;
  }
  const char *model = a.pos, *out = a.v[O_OUT].str;
  const char *const *sets = a.v[O_SET].items;
  int nsets = a.v[O_SET].nitems, stats = a.v[O_STATS].set > 0, quiet = a.v[O_QUIET].set > 0;
  double max_output = DT_MAX_OUTPUT_DEFAULT;
  dtSimOptions opt = {.rtol = a.v[O_RTOL].num,
                      .atol = a.v[O_ATOL].num,
                      .t_end = a.v[O_TEND].num,
                      .max_wall_s = a.v[O_MAXWALL].num,
                      .dense_lsolver = a.v[O_DENSE].set > 0};
  if (a.v[O_MAXOUT].set && (status = parse_size("--max-output", a.v[O_MAXOUT].str, &max_output))) {
    dt_args_free(&a);
    return status;
  }
  dtError err;
  dt_error_clear(&err);
  dtCliDataPath dp;
  status = dt_cli_data_paths(&dp, "run", a.v[O_DATAPATH].items, a.v[O_DATAPATH].nitems);
  dtModel *m = status ? NULL : dt_model_load_paths(model, sets, nsets, dp.dir, dp.n, &err);
  if (status)
    ;
  else if (!m)
    status = dt_cli_report(&err);
  else if (!(status = check_size(m, &opt, max_output, quiet)))
    status = simulate_to(m, out, &opt, stats, quiet);
  dt_model_free(m);
  dt_args_free(&a);
  return status;
}
