/* dtsim benchmark: the overhead of `dtsim study` per sample against the
 * simulation itself.  For the samples of a study (its design, its parameter
 * values and spacing-error patterns), (a) the bare loop a user would write:
 * clone the compiled load case, set the sample's parameters through handles,
 * simulate, free; (b) dt_study_run on one thread (the same simulations plus
 * the checks' reductions, the CSV row appended and flushed, the sorted
 * rewrite).  Overhead = (b - a) / a in process CPU time (robust on a shared
 * machine) and in wall time; then samples per second with 1 and 2 threads.
 *   usage: study_bench MODEL.yaml STUDY.yaml [REPEATS]   (bench/study_bench.sh) */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "analysis/dt_study.h"
#include "models/dt_param.h"
#include "solver/dt_sim.h"

static double clock_of(clockid_t c) {
  struct timespec ts;
  clock_gettime(c, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* (a) for sample i: every unit simulated bare. */
static void bare(const dtStudy *s, long i, double *theta) {
  dt_study_inputs(s, i, theta);
  for (int u = 0; u < s->ck.nunit; u++) {
    if (!s->ck.unit[u].need_sim) continue;
    dtError err;
    dtModel *m = dt_model_clone(s->ck.unit[u].m, &err);
    for (int k = 0; m && k < s->nin; k++) {
      dtParam h;
      if (dt_param_find(m, s->in_path[k], &h, &err) || dt_param_set(m, &h, theta[k], &err)) break;
    }
    dtData *d = m ? dt_data_new(m, &err) : NULL;
    dtResult r;
    memset(&r, 0, sizeof r);
    if (d) dt_simulate(m, d, NULL, &r, &err);
    dt_result_free(&r);
    dt_data_free(d);
    dt_model_free(m);
  }
}

static int study(const dtStudy *s, int threads, const char *out, double *wall) {
  dtStudyRunOptions o = {.nthreads = threads};
  dtStudyRows rows;
  dtError err;
  double t0 = clock_of(CLOCK_MONOTONIC);
  int rc = dt_study_run(s, out, &o, &rows, &err);
  *wall = clock_of(CLOCK_MONOTONIC) - t0;
  if (rc) fprintf(stderr, "study_bench: %s\n", err.msg);
  dt_study_rows_free(&rows);
  return rc;
}

int main(int argc, char **argv) {
  if (argc < 3) {
    fprintf(stderr, "usage: study_bench MODEL.yaml STUDY.yaml [REPEATS]\n");
    return 2;
  }
  int reps = argc > 3 ? atoi(argv[3]) : 3;
  dtStudy s;
  dtError err;
  if (dt_study_load(argv[1], argv[2], &s, &err)) {
    fprintf(stderr, "%s:%d:%d: %s\n", err.file, err.line, err.column, err.msg);
    return 2;
  }
  char out[] = "/tmp/dtsim_study_bench_XXXXXX";
  int fd = mkstemp(out);
  if (fd >= 0) close(fd);
  /* per sample, (a) and (b) one after the other, the smallest CPU time of
   * the repeats kept: other jobs on the machine only ever add time */
  long n = s.nrow;
  double *theta = malloc((size_t)s.nin * sizeof *theta), ta = 0, tb = 0, tw = 0;
  FILE *f = fopen(out, "w");
  for (long i = 0; i < n; i++) {
    double ma = 1e300, mb = 1e300, mw = 1e300;
    for (int r = 0; r < reps; r++) {
      /* alternate which runs first: no advantage from a warm cache */
      double c0 = clock_of(CLOCK_THREAD_CPUTIME_ID), c1, c2;
      char *line;
      if (r % 2 == 0) {
        bare(&s, i, theta);
        c1 = clock_of(CLOCK_THREAD_CPUTIME_ID);
        line = dt_study_sample(&s, i, NULL);
        c2 = clock_of(CLOCK_THREAD_CPUTIME_ID);
      } else {
        line = dt_study_sample(&s, i, NULL);
        double cm = clock_of(CLOCK_THREAD_CPUTIME_ID);
        bare(&s, i, theta);
        c2 = clock_of(CLOCK_THREAD_CPUTIME_ID);
        c1 = c0 + (c2 - cm); /* c1 - c0: the bare run, c2 - c1: the sample */
        c2 = c1 + (cm - c0);
      }
      /* what recording a row costs: append and flush */
      if (f && line) fputs(line, f), fputc('\n', f), fflush(f);
      double c3 = clock_of(CLOCK_THREAD_CPUTIME_ID);
      free(line);
      ma = c1 - c0 < ma ? c1 - c0 : ma;
      mb = c2 - c1 < mb ? c2 - c1 : mb;
      mw = c3 - c2 < mw ? c3 - c2 : mw;
    }
    ta += ma, tb += mb, tw += mw;
  }
  if (f) fclose(f);
  free(theta);
  printf("samples %ld, repeats %d (the smallest CPU time per sample kept)\n", n, reps);
  printf("bare simulation (clone, set, simulate): %.4f s cpu per sample\n", ta / n);
  printf("dtsim study sample (+ checks' reductions, row text): %.4f s; row append + flush %.2e s\n", tb / n,
         tw / n);
  printf("overhead per sample: %+.2f %% (%+.2f ms)\n", 100 * (tb + tw - ta) / ta, 1e3 * (tb + tw - ta) / n);
  double w1 = 1e300, w2 = 1e300, w;
  for (int r = 0; r < reps; r++) {
    if (study(&s, 1, out, &w)) return 1;
    w1 = w < w1 ? w : w1;
    if (study(&s, 2, out, &w)) return 1;
    w2 = w < w2 ? w : w2;
  }
  remove(out);
  printf("dt_study_run: -j 1 %.3f samples/s, -j 2 %.3f samples/s (speed-up %.2f)\n", n / w1, n / w2, w1 / w2);
  dt_study_free(&s);
  return 0;
}
