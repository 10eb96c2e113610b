/* dtsim study: a tolerance study of a model (threads, or ranks under
 * mpirun): one row per sample in the results file, a summary with
 * sensitivities, plots. */
#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "../analysis/dt_study.h"
#include "../analysis/dt_study_mpi.h"
#include "commands.h"

enum { O_JOBS, O_OUT, O_RESUME, O_JSON, O_PLOT, O_QUIET, O_SAMPLE, O_DATAPATH, O_N };

static const dtArgOpt study_opts[O_N] = {
    [O_JOBS] = {"jobs", 'j', DT_ARG_INT, "N", NULL,
                "simulate N samples at once (default 1); results do not depend on it", .lo = 1, .hi = 64},
    [O_OUT] =
        {"output", 'o', DT_ARG_STRING, "results.csv", NULL,
         "one row per sample, appended and flushed as each finishes, sorted at the end (default: the study "
         "file with .csv)"},
    [O_RESUME] =
        {"resume", 0, DT_ARG_FLAG, NULL, NULL,
         "keep the rows of an existing results file of this study and run only the samples it lacks"},
    [O_JSON] = {"json", 0, DT_ARG_STRING, "OUT.json", NULL,
                "the summary (statistics, pass rates, sensitivities) as JSON"},
    [O_PLOT] = {"plot", 0, DT_ARG_STRING, "DIR", NULL,
                "histograms with limits, metric-vs-parameter scatter and tornado plots as PNG files in DIR"},
    [O_QUIET] = {"quiet", 'q', DT_ARG_FLAG, NULL, NULL,
                 "no progress bar (it is shown only on a terminal anyway)"},
    [O_SAMPLE] =
        {"sample", 0, DT_ARG_INT, "I", NULL,
         "run sample I (0-based) alone and print its results row (header first) on standard output: the "
         "same inputs, spacing errors included, as in the study; no results file",
         .lo = 0, .hi = 2e9},
    [O_DATAPATH] = DT_CLI_DATA_PATH_OPT,
};

const dtArgSpec dt_study_spec = {
    "study",
    "MODEL.yaml STUDY.yaml",
    "tolerance study: sampled parameters and spacing errors, statistics, pass rates, sensitivities",
    "Samples the parameters and spline spacing errors of STUDY.yaml (Monte Carlo, Latin hypercube or Sobol; "
    "Saltelli's scheme for Sobol indices), simulates every sample on clones of the compiled load cases, and "
    "measures the model's checks and the study's metrics. Same seed, same results whatever -j or the number "
    "of MPI ranks. A failed sample is a row with its error; Ctrl-C or a kill leaves every finished row in "
    "the results file and --resume runs the rest. Under mpirun rank 0 hands out the samples and writes the "
    "files; the other ranks read the inputs and write nothing. Exit status 0 when the study ran (whatever "
    "the checks say), 2 on invalid input, 4 when an output cannot be written, 130 when interrupted; --sample "
    "I exits 3 when that sample fails (its row says why).",
    study_opts,
    O_N};

/* Set by SIGINT / SIGTERM: the samples running finish and are recorded, no
 * new one starts (the only mutable global of the CLI's study command). */
static volatile sig_atomic_t study_stop;

static void on_signal(int sig) {
  study_stop = sig;
  signal(sig, SIG_DFL); /* a second one ends the process at once: the file keeps its rows */
}

static int cancelled(void *ctx) {
  (void)ctx;
  return study_stop != 0;
}

typedef struct {
  int tty;
  double last;
} Bar;

static double mono(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* [#####.....] done/total, samples/s, ETA: on a terminal, at most 5 a second. */
static void progress(void *ctx, long done, long total, double el) {
  Bar *b = ctx;
  double t = mono();
  if (!b->tty || (t - b->last < 0.2 && done < total)) return;
  b->last = t;
  static const int W = 30;
  int k = total ? (int)(W * done / total) : W;
  char bar[64];
  for (int i = 0; i < W; i++) bar[i] = i < k ? '#' : '.';
  bar[W] = '\0';
  double rate = el > 0 ? (double)done / el : 0;
  fprintf(stderr, "\r[%s] %ld/%ld  %.2f samples/s  ETA %.0f s   %s", bar, done, total, rate,
          rate > 0 ? (double)(total - done) / rate : 0, done >= total ? "\n" : "");
  fflush(stderr);
}

static char *default_out(const char *study) {
  size_t n = strlen(study);
  char *o = malloc(n + 5);
  if (!o) return NULL;
  memcpy(o, study, n + 1);
  char *dot = strrchr(o, '.'), *slash = strrchr(o, '/');
  if (dot && (!slash || dot > slash)) *dot = '\0';
  size_t k = strlen(o);
  memcpy(o + k, ".csv", 5);
  return o;
}

/* The summary, the JSON and the plots (rank 0 only). */
static int report(const dtStudy *s, const dtStudyRows *rows, const char *json, const char *plot) {
  dtStudySummary sum;
  dtError err;
  dt_error_clear(&err);
  int status = 0;
  if (dt_study_summarize(s, rows, &sum, &err)) {
    dt_study_summary_free(&sum);
    return dt_cli_report(&err);
  }
  dt_study_print(s, &sum, stdout);
  fflush(stdout);
  if (json) {
    dtOut *o = dt_out_open_staged("study", json);
    if (!o || dt_study_write_json(s, &sum, dt_out_path(o), &err)) {
      status = o ? dt_cli_report(&err) : 4;
      dt_out_discard(o);
    } else {
      status = dt_out_commit(o);
    }
  }
  int nf = 0;
  if (!status && plot) {
    if (dt_study_plot(s, rows, &sum, plot, &nf, &err))
      status = dt_cli_report(&err);
    else
      fprintf(stderr, "dtsim study: %d plots in '%s'\n", nf, plot);
  }
  dt_study_summary_free(&sum);
  return status;
}

/* --plot DIR made (or found writable) before anything runs: a study of hours
 * does not end on a directory it cannot write.  0, or 4 with the message. */
static int plot_dir_check(const char *plot) {
  if (!plot) return 0;
  struct stat st;
  if (stat(plot, &st) != 0 && mkdir(plot, 0777) != 0) {
    fprintf(stderr, "dtsim study: cannot create plot directory '%s': %s\n", plot, strerror(errno));
    return 4;
  }
  if (stat(plot, &st) != 0 || !S_ISDIR(st.st_mode) || access(plot, W_OK) != 0) {
    fprintf(stderr, "dtsim study: cannot write into plot directory '%s'\n", plot);
    return 4;
  }
  return 0;
}

int dt_cmd_study(int argc, char **argv) {
  dtArgs a;
  dtStudy s;
  dtStudyRows rows;
  memset(&s, 0, sizeof s);
  memset(&rows, 0, sizeof rows);
  char *out = NULL;
  int rank = 0, mpi = dt_study_mpi_wanted(), status = dt_args_parse(&dt_study_spec, argc, argv, &a);
  if (status) goto done;
  if (mpi && dt_study_mpi_init(&rank)) {
    status = 2;
    goto done;
  }
  out = a.v[O_OUT].str ? strdup(a.v[O_OUT].str) : default_out(a.pos2);
  const char *json = a.v[O_JSON].str, *plot = a.v[O_PLOT].str;
  dtError err;
  dt_error_clear(&err);
  dtCliDataPath dp;
  int rc = dt_cli_data_paths(&dp, "study", a.v[O_DATAPATH].items, a.v[O_DATAPATH].nitems);
  if (rc) { /* the message is printed (by every rank) */
    status = rc;
    goto done;
  }
  rc = dt_study_load_paths(a.pos, a.pos2, dp.dir, dp.n, &s, &err);
  if (mpi) rc = dt_study_mpi_agree(rc);
  if (rc) {
    status = rank == 0 ? dt_cli_report(&err) : rc;
    goto done;
  }
  if (a.v[O_SAMPLE].set) { /* one sample alone, on this thread */
    if (a.v[O_SAMPLE].num >= (double)s.nrow) {
      fprintf(stderr, "dtsim study: --sample %ld: the study has samples 0 to %ld\n", (long)a.v[O_SAMPLE].num,
              s.nrow - 1);
      status = 2;
      goto done;
    }
    double w;
    char *line = dt_study_sample(&s, (long)a.v[O_SAMPLE].num, &w);
    printf("sample,status,error");
    for (int k = 0; k < s.ncol; k++) printf(",%s", s.col[k]);
    printf("\n%s\n", line ? line : "");
    /* the row is "I,ok,..." or "I,failed,"ERROR",...": a failed sample exits 3 */
    const char *st = line ? strchr(line, ',') : NULL;
    if (!line) fprintf(stderr, "dtsim study: out of memory\n");
    status = !line ? 2 : st && !strncmp(st, ",failed,", 8) ? 3 : 0;
    free(line);
    goto done;
  }
  if (rank == 0 &&
      ((json && dt_out_check("study", json)) || dt_out_check("study", out) || plot_dir_check(plot))) {
    status = 4;
    if (mpi) dt_study_mpi_abort(4);
    goto done;
  }
  struct sigaction sa, old_int, old_term;
  memset(&sa, 0, sizeof sa);
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, &old_int);
  sigaction(SIGTERM, &sa, &old_term);
  Bar bar = {.tty = rank == 0 && !a.v[O_QUIET].set && isatty(2)};
  dtStudyRunOptions ro = {.nthreads = a.v[O_JOBS].set ? a.v[O_JOBS].i : 1,
                          .resume = a.v[O_RESUME].set,
                          .progress = progress,
                          .progress_ctx = &bar,
                          .cancel = cancelled};
  rc = mpi ? dt_study_mpi_run(&s, out, &ro, &rows, &err) : dt_study_run(&s, out, &ro, &rows, &err);
  sigaction(SIGINT, &old_int, NULL);
  sigaction(SIGTERM, &old_term, NULL);
  if (rank != 0) {
    status = rc ? 3 : 0;
    goto done;
  }
  if (rc) {
    status = dt_cli_report(&err);
    goto done;
  }
  if (rows.stopped) {
    fprintf(stderr, "dtsim study: interrupted: %ld of %ld samples in '%s'; --resume runs the rest\n",
            rows.ndone, s.nrow, out);
    status = 130;
    goto done;
  }
  fprintf(stderr, "dtsim study: %ld samples (%ld failed; %ld from the file, %ld run) in '%s', %.1f s\n",
          rows.ndone, rows.nfailed, rows.nkept, rows.ndone - rows.nkept, out, rows.wall_s);
  status = report(&s, &rows, json, plot);
done:
  if (mpi) dt_study_mpi_end();
  dt_study_rows_free(&rows);
  dt_study_free(&s);
  free(out);
  dt_args_free(&a);
  return status == DT_ARGS_HELP ? 0 : status;
}
