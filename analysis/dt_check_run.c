/* dtsim: running the checks: every unit simulated once (threads), every
 * check reduced from the rows of the units it reads (see dt_check.h). */
#include "dt_check.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "../models/dt_param.h"
#include "dt_fit.h"
#include "dt_simpool.h"

static int oom(dtError *err) { return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory"); }

static double now_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

typedef struct {
  const dtChecks *c;
  int unit;
  dtCkResult *res;
} PostCtx;

/* On the worker thread: the rows of one unit reduced into the results that
 * read it (each result field has one writer). */
static int post_unit(dtSimJob *j, const dtModel *m, void *ctx) {
  PostCtx *p = ctx;
  return dt_check_reduce(p->c, p->unit, m, j->res.v, j->res.nrow, j->res.ncol, p->res);
}

static int reads_unit(const dtChecks *c, const dtCkResult *r, int u) {
  const dtCkUnit *un = &c->unit[u];
  const dtCheck *k = &c->ck[r->check];
  if (un->lcase != r->lcase || k->kind == DT_CK_MODES) return 0;
  return un->rigid < 0 || (k->kind == DT_CK_ASSUME && un->rigid == k->elem);
}

/* Results from the jobs: failures become errors of the checks that read them. */
static void collect(const dtChecks *c, const dtSimJob *jobs, const int *job_unit, int njob, dtCkResult *res) {
  for (int i = 0; i < c->nres; i++) {
    dtCkResult *r = &res[i];
    for (int j = 0; j < njob; j++) {
      if (!reads_unit(c, r, job_unit[j])) continue;
      r->time_s += jobs[j].wall;
      if (jobs[j].rc && r->status != DT_CK_ERROR) {
        char buf[1400];
        const dtCkUnit *un = &c->unit[job_unit[j]];
        r->status = DT_CK_ERROR;
        snprintf(r->msg, sizeof r->msg, "simulation of load case '%s'%s%s failed: %s", c->lc[un->lcase].name,
                 un->rigid >= 0 ? " with a rigid " : "", un->rigid >= 0 ? c->ck[r->check].elem_name : "",
                 dt_error_format(&jobs[j].err, buf, sizeof buf));
      }
    }
  }
}

/* Set up res (c->nres entries) from c's template, scratch allocated. */
static int init_results(const dtChecks *c, dtCkResult *res, dtError *err) {
  for (int i = 0; i < c->nres; i++) {
    const dtCheck *k = &c->ck[c->res[i].check];
    res[i] = (dtCkResult){
        .check = c->res[i].check, .lcase = c->res[i].lcase, .limit = k->limit, .value = NAN, .margin = NAN};
    if (k->nsig && !(res[i].aux = calloc(2 * (size_t)k->nsig, sizeof *res[i].aux))) return oom(err);
  }
  return 0;
}

/* Run the units (np parameters set on clones) on nthreads threads, reduce,
 * run the modal checks, finish the verdicts. */
static int run_all(const dtChecks *c, int np, const char *const *paths, const double *theta, int nthreads,
                   dtCkResult *res, dtError *err) {
  dtSimJob *jobs = calloc((size_t)c->nunit + 1, sizeof *jobs);
  PostCtx *ctx = calloc((size_t)c->nunit + 1, sizeof *ctx);
  int *ju = calloc((size_t)c->nunit + 1, sizeof *ju);
  dtFitParam *par = calloc((size_t)np + 1, sizeof *par);
  int rc = 0, nj = 0;
  if (!jobs || !ctx || !ju || !par) {
    rc = oom(err);
    goto done;
  }
  for (int k = 0; k < np; k++) snprintf(par[k].path, sizeof par[k].path, "%s", paths[k]);
  for (int u = 0; u < c->nunit; u++) {
    if (!c->unit[u].need_sim) continue;
    ctx[nj] = (PostCtx){c, u, res};
    jobs[nj] = (dtSimJob){
        .model = c->unit[u].m, .np = np, .par = par, .theta = theta, .post = post_unit, .post_ctx = &ctx[nj]};
    ju[nj++] = u;
  }
  dt_sim_jobs(jobs, nj, nthreads);
  collect(c, jobs, ju, nj, res);
  /* modal checks: the unit of their case with the parameters set (a clone) */
  for (int i = 0; i < c->nres; i++) {
    dtCkResult *r = &res[i];
    const dtCheck *k = &c->ck[r->check];
    if (k->kind != DT_CK_MODES) continue;
    int u = 0;
    while (u < c->nunit && !(c->unit[u].lcase == r->lcase && c->unit[u].rigid < 0)) u++;
    double t0 = now_s();
    dtModel *m = c->unit[u].m, *own = NULL;
    dtError e2;
    dt_error_clear(&e2);
    if (np > 0 && !(m = own = dt_model_clone(c->unit[u].m, &e2))) {
      rc = oom(err);
      goto done;
    }
    int prc = 0;
    for (int p = 0; p < np && !prc; p++) {
      dtParam h;
      if (!(prc = dt_param_find(m, paths[p], &h, &e2))) prc = dt_param_set(m, &h, theta[p], &e2);
    }
    if (prc) {
      r->status = DT_CK_ERROR;
      snprintf(r->msg, sizeof r->msg, "parameter: %s", e2.msg);
    } else {
      dt_check_modes(k, m, r);
    }
    dt_model_free(own);
    r->time_s += now_s() - t0;
  }
  for (int i = 0; i < c->nres; i++) {
    dt_check_finish(c, &res[i]);
    free(res[i].aux);
    res[i].aux = NULL;
  }
done:
  free(jobs);
  free(ctx);
  free(ju);
  free(par);
  return rc;
}

int dt_checks_run(dtChecks *c, int nthreads, dtError *err) {
  double t0 = now_s();
  for (int i = 0; i < c->nres; i++) free(c->res[i].aux);
  int rc = init_results(c, c->res, err);
  if (!rc) rc = run_all(c, 0, NULL, NULL, nthreads, c->res, err);
  c->wall_s = now_s() - t0;
  return rc;
}

int dt_checks_run_sample(const dtChecks *c, int np, const char *const *paths, const double *theta,
                         dtCkResult *out, dtError *err) {
  int rc = init_results(c, out, err);
  if (!rc) rc = run_all(c, np, paths, theta, 1, out, err);
  if (rc)
    for (int i = 0; i < c->nres; i++) {
      free(out[i].aux);
      out[i].aux = NULL;
    }
  return rc;
}
