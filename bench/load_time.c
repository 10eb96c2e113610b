/* dtsim benchmark: load + compile inside one process (no process start or
 * dynamic linking, which alone take ~50 ms), against a simulation.
 *   load_time MODEL.yaml [REPS]
 * Prints, each the best of REPS (default 3) runs: load (read, parse, tree,
 * validate, compile the structure, free the document), free (the model),
 * and the simulation of t_end = 1e-6 s and of 0.01 s (dt_simulate only:
 * solver set-up included).  Used by bench/load_bench.sh. */
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "models/dt_loader.h"
#include "models/dt_model_api.h"
#include "solver/dt_sim.h"

static double now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* Simulate m for t_end seconds; wall time [s] or -1. */
static double sim_time(const dtModel *m, double t_end, dtError *err) {
  dtData *d = dt_data_new(m, err);
  if (!d) return -1;
  dtSimOptions o = {.t_end = t_end, .dt_out = t_end < 1e-4 ? t_end : 1e-4};
  dtResult r = {0};
  double t0 = now();
  int rc = dt_simulate(m, d, &o, &r, err);
  double t = now() - t0;
  dt_result_free(&r);
  dt_data_free(d);
  return rc ? -1 : t;
}

int main(int argc, char **argv) {
  if (argc < 2) {
    fprintf(stderr, "usage: load_time MODEL.yaml [REPS]\n");
    return 2;
  }
  int reps = argc > 2 ? atoi(argv[2]) : 3;
  double best[4] = {1e300, 1e300, 1e300, 1e300};
  dtError err;
  dt_error_clear(&err);
  for (int k = 0; k < reps; k++) {
    double t0 = now();
    dtModel *m = dt_model_load(argv[1], NULL, 0, &err);
    double t1 = now();
    if (!m) {
      fprintf(stderr, "load_time: %s\n", err.msg);
      return 2;
    }
    double s[2] = {sim_time(m, 1e-6, &err), sim_time(m, 0.01, &err)};
    double t2 = now();
    dt_model_free(m);
    double t[4] = {t1 - t0, now() - t2, s[0], s[1]};
    if (s[0] < 0 || s[1] < 0) {
      fprintf(stderr, "load_time: %s\n", err.msg);
      return 3;
    }
    for (int i = 0; i < 4; i++)
      if (t[i] < best[i]) best[i] = t[i];
  }
  printf("load %.4f free %.4f sim_1e-6 %.4f sim_0.01 %.4f\n", best[0], best[1], best[2], best[3]);
  return 0;
}
