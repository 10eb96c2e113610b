/* dtsim: weighted least-squares fits of model parameters to a recording
 * (see dt_fit.h for the objective, the minimiser and the statistics). */
#include "dt_fit.h"

#include <cminpack.h>
#include <errno.h>
#include <lapacke.h>
#include <limits.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "../core/dt_csv.h"
#include "../core/dt_file_write.h"
#include "../core/dt_units.h"
#include "../models/dt_loader.h"
#include "../models/dt_param.h"
#include "dt_residual.h"

static double now_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* ================================================================ documents */

static int same_dir(const char *a, const char *b) {
  char ra[PATH_MAX], rb[PATH_MAX];
  if (!realpath(a, ra) || !realpath(b, rb)) return 0;
  return strcmp(ra, rb) == 0;
}

/* Make relative `table:` paths absolute (relative to dir). */
static int absolutise_tables(dtNode *n, const char *dir) {
  if (!n) return 0;
  if (n->kind == DT_NODE_MAP) {
    for (size_t i = 0; i < n->n; i++) {
      dtNode *v = n->items[i];
      if (strcmp(n->keys[i]->str, "table") == 0 && v->kind == DT_NODE_SCALAR && v->str[0] &&
          v->str[0] != '/') {
        char joined[PATH_MAX], real[PATH_MAX];
        snprintf(joined, sizeof joined, "%s/%s", dir, v->str);
        const char *use = realpath(joined, real) ? real : joined;
        char *s = strdup(use);
        if (!s) return DT_ERR_MEMORY;
        free(v->str);
        v->str = s;
      } else if (absolutise_tables(v, dir)) {
        return DT_ERR_MEMORY;
      }
    }
  } else if (n->kind == DT_NODE_SEQ) {
    for (size_t i = 0; i < n->n; i++)
      if (absolutise_tables(n->items[i], dir)) return DT_ERR_MEMORY;
  }
  return 0;
}

/* d written to path with head (may be NULL) before it, in one write. */
static int write_with_head(const dtDoc *d, const char *path, const char *head, dtError *err) {
  if (!head) return dt_doc_write(d, path, err);
  char *s = dt_doc_write_string(d);
  if (!s) return dt_doc_write(d, path, err); /* it cannot be written: the reason, nothing written */
  size_t hn = strlen(head), sn = strlen(s);
  char *all = malloc(hn + sn + 1);
  int rc = all ? 0 : dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  if (all) {
    snprintf(all, hn + sn + 1, "%s%s", head, s);
    rc = dt_file_write_text(path, all, err);
  }
  free(all);
  free(s);
  return rc;
}

int dt_fit_write_doc(const dtDoc *d, const char *path, dtError *err) {
  return dt_fit_write_doc_head(d, path, NULL, err);
}

int dt_fit_write_doc_head(const dtDoc *d, const char *path, const char *head, dtError *err) {
  char dir[PATH_MAX];
  snprintf(dir, sizeof dir, "%s", path);
  char *slash = strrchr(dir, '/');
  if (slash)
    *(slash == dir ? slash + 1 : slash) = '\0';
  else
    snprintf(dir, sizeof dir, ".");
  if (same_dir(dir, d->dir ? d->dir : ".")) return write_with_head(d, path, head, err);
  dtDoc *c = dt_doc_clone(d);
  if (!c || absolutise_tables(c->root, d->dir ? d->dir : ".")) {
    dt_doc_free(c);
    return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  }
  int rc = write_with_head(c, path, head, err);
  dt_doc_free(c);
  return rc;
}

/* ================================================================ fitting */

typedef struct {
  const dtModel *model;
  const dtRecording *rec;
  int np;
  const dtFitParam *par;
  const dtFitOptions *o;
  long i0, i1, m;
  double **yh;    /* np + 1 prediction buffers */
  double **rv;    /* np residual buffers */
  double *theta;  /* (np+1) * np */
  dtSimJob *jobs; /* np + 1 */
  double best_chi2;
  double *best_x, *best_yhat;
  double *last_x, *last_f; /* the last evaluation (lmder starts by evaluating the start again) */
  int have_last;
  /* the Jacobian at the start, simulated in one batch with the function
   * there (lmder asks for it next) */
  int batch_start;
  int have_jac0;
  double *jac0, *jac0_x;
  long nsim;
  int first_failed;
  dtError err;
} LmCtx;

static void set_job(LmCtx *L, int k, const double *x) {
  double *th = L->theta + (size_t)k * (size_t)L->np;
  for (int a = 0; a < L->np; a++) th[a] = dt_fit_to_physical(&L->par[a], x[a]);
  dtSimJob *j = &L->jobs[k];
  memset(j, 0, sizeof *j);
  j->model = L->model;
  j->np = L->np;
  j->par = L->par;
  j->theta = th;
  j->rec = L->rec;
  j->nrows = L->i1;
  j->rtol = L->o->rtol;
  j->atol = L->o->atol;
  j->yhat = L->yh[k];
}

static int lm_fcn(void *p, int m, int n, const double *x, double *fvec, double *fjac, int ldfjac, int iflag) {
  LmCtx *L = p;
  if (iflag == 0) return 0;
  if (iflag == 1) {
    if (L->have_last && memcmp(x, L->last_x, (size_t)n * sizeof *x) == 0) {
      memcpy(fvec, L->last_f, (size_t)m * sizeof *fvec);
      return 0;
    }
    set_job(L, 0, x);
    int nb = 1;
    double hs = L->o->fd_step > 0 ? L->o->fd_step : 1e-3;
    if (L->batch_start && L->jac0 && L->jac0_x) {
      /* the forward-difference columns at the start go with the function */
      double *xs = malloc((size_t)n * sizeof *xs);
      if (xs) {
        for (int a = 0; a < n; a++) {
          memcpy(xs, x, (size_t)n * sizeof *xs);
          xs[a] += hs;
          set_job(L, a + 1, xs);
        }
        nb = n + 1;
        free(xs);
      }
    }
    L->batch_start = 0;
    int nth = L->o->pool ? 1 : (L->o->nthreads > 0 ? L->o->nthreads : 2);
    dt_sim_pool_run(L->o->pool, L->jobs, nb, nb > 1 ? nth : 1);
    L->nsim += nb;
    if (nb > 1 && !L->jobs[0].rc) {
      int ok = 1;
      for (int a = 0; a < n; a++) ok &= L->jobs[a + 1].rc == 0;
      if (ok) {
        double *f0 = malloc((size_t)m * sizeof *f0);
        if (f0) {
          dt_fit_chi2(L->rec, L->yh[0], L->i0, L->i1, f0, NULL);
          for (int a = 0; a < n; a++) {
            double *col = L->jac0 + (size_t)a * (size_t)m;
            dt_fit_chi2(L->rec, L->yh[a + 1], L->i0, L->i1, L->rv[a], NULL);
            for (int i = 0; i < m; i++) col[i] = (L->rv[a][i] - f0[i]) / hs;
          }
          memcpy(L->jac0_x, x, (size_t)n * sizeof *x);
          L->have_jac0 = 1;
          free(f0);
        }
      }
    }
    if (L->jobs[0].rc) {
      if (!isfinite(L->best_chi2)) {
        L->err = L->jobs[0].err;
        L->first_failed = 1;
        return -1;
      }
      /* a trial point where the model fails: a large residual makes LM step back */
      double v = sqrt(100.0 * L->best_chi2 / (double)m) + 1.0;
      for (int i = 0; i < m; i++) fvec[i] = v;
      return 0;
    }
    double chi2 = dt_fit_chi2(L->rec, L->yh[0], L->i0, L->i1, fvec, NULL);
    if (L->last_x && L->last_f) {
      memcpy(L->last_x, x, (size_t)n * sizeof *x);
      memcpy(L->last_f, fvec, (size_t)m * sizeof *fvec);
      L->have_last = 1;
    }
    if (chi2 < L->best_chi2 || !isfinite(L->best_chi2)) {
      L->best_chi2 = chi2;
      memcpy(L->best_x, x, (size_t)n * sizeof *x);
      memcpy(L->best_yhat, L->yh[0], (size_t)L->i1 * (size_t)L->rec->nch * sizeof *L->best_yhat);
    }
    return 0;
  }
  /* Jacobian: forward differences, columns in parallel */
  if (L->have_jac0 && memcmp(x, L->jac0_x, (size_t)n * sizeof *x) == 0) {
    for (int a = 0; a < n; a++)
      memcpy(fjac + (size_t)a * (size_t)ldfjac, L->jac0 + (size_t)a * (size_t)m, (size_t)m * sizeof *fjac);
    L->have_jac0 = 0;
    return 0;
  }
  L->have_jac0 = 0;
  double h = L->o->fd_step > 0 ? L->o->fd_step : 1e-3;
  double *xs = malloc((size_t)n * sizeof *xs);
  if (!xs) return -1;
  for (int a = 0; a < n; a++) {
    memcpy(xs, x, (size_t)n * sizeof *xs);
    xs[a] += h;
    set_job(L, a + 1, xs);
  }
  int nth = L->o->pool          ? 1
            : L->o->threads_now ? L->o->threads_now(L->o->threads_ctx)
                                : (L->o->nthreads > 0 ? L->o->nthreads : 2);
  dt_sim_pool_run(L->o->pool, L->jobs + 1, n, nth);
  L->nsim += n;
  for (int a = 0; a < n; a++) {
    double *col = fjac + (size_t)a * (size_t)ldfjac;
    if (L->jobs[a + 1].rc) {
      /* try the other side */
      memcpy(xs, x, (size_t)n * sizeof *xs);
      xs[a] -= h;
      set_job(L, a + 1, xs);
      dt_sim_pool_run(L->o->pool, L->jobs + a + 1, 1, 1);
      L->nsim++;
      if (L->jobs[a + 1].rc) {
        for (int i = 0; i < m; i++) col[i] = 0;
        continue;
      }
      dt_fit_chi2(L->rec, L->yh[a + 1], L->i0, L->i1, L->rv[a], NULL);
      for (int i = 0; i < m; i++) col[i] = (fvec[i] - L->rv[a][i]) / h;
      continue;
    }
    dt_fit_chi2(L->rec, L->yh[a + 1], L->i0, L->i1, L->rv[a], NULL);
    for (int i = 0; i < m; i++) col[i] = (L->rv[a][i] - fvec[i]) / h;
  }
  free(xs);
  return 0;
}

void dt_fit_result_free(dtFitResult *r) {
  if (!r) return;
  free(r->theta);
  free(r->se);
  free(r->corr);
  free(r->at_bound);
  free(r->nrmse_start);
  free(r->nrmse);
  free(r->yhat);
  free(r->jac);
  dt_fit_uncert_free(&r->unc);
  memset(r, 0, sizeof *r);
}

/* Central-difference Jacobian in x at x (columns in parallel). */
static int central_jacobian(LmCtx *L, const double *x, double *jac) {
  int n = L->np;
  double h = L->o->fd_step > 0 ? L->o->fd_step : 1e-3;
  dtSimJob *jobs = calloc(2 * (size_t)n, sizeof *jobs);
  double **yh = calloc(2 * (size_t)n, sizeof *yh);
  double *th = calloc((size_t)(2 * n) * (size_t)n, sizeof *th);
  double *xs = malloc((size_t)n * sizeof *xs);
  double *r1 = malloc((size_t)L->m * sizeof *r1), *r2 = malloc((size_t)L->m * sizeof *r2);
  int rc = 0;
  if (!jobs || !yh || !th || !xs || !r1 || !r2) {
    rc = DT_ERR_MEMORY;
    goto done;
  }
  for (int k = 0; k < 2 * n; k++) {
    yh[k] = malloc((size_t)L->i1 * (size_t)L->rec->nch * sizeof **yh);
    if (!yh[k]) {
      rc = DT_ERR_MEMORY;
      goto done;
    }
    memcpy(xs, x, (size_t)n * sizeof *xs);
    xs[k / 2] += (k % 2) ? -h : h;
    for (int a = 0; a < n; a++) th[(size_t)k * (size_t)n + (size_t)a] = dt_fit_to_physical(&L->par[a], xs[a]);
    jobs[k] = (dtSimJob){.model = L->model,
                         .np = n,
                         .par = L->par,
                         .theta = th + (size_t)k * (size_t)n,
                         .rec = L->rec,
                         .nrows = L->i1,
                         .rtol = L->o->rtol,
                         .atol = L->o->atol,
                         .yhat = yh[k]};
  }
  dt_sim_pool_run(L->o->pool, jobs, 2 * n, L->o->nthreads > 0 ? L->o->nthreads : 2);
  L->nsim += 2 * (long)n;
  for (int a = 0; a < n; a++) {
    double *col = jac + (size_t)a * (size_t)L->m;
    if (jobs[2 * (size_t)a].rc || jobs[2 * (size_t)a + 1].rc) {
      for (long i = 0; i < L->m; i++) col[i] = 0;
      continue;
    }
    dt_fit_chi2(L->rec, yh[2 * (size_t)a], L->i0, L->i1, r1, NULL);
    dt_fit_chi2(L->rec, yh[2 * a + 1], L->i0, L->i1, r2, NULL);
    for (long i = 0; i < L->m; i++) col[i] = (r1[i] - r2[i]) / (2 * h);
  }
done:
  if (yh)
    for (int k = 0; k < 2 * n; k++) free(yh[k]);
  free(yh);
  free(jobs);
  free(th);
  free(xs);
  free(r1);
  free(r2);
  return rc;
}

int dt_fit_run(const dtModel *model, const dtRecording *rec, int np, const dtFitParam *par,
               const dtFitOptions *opt, dtFitResult *res, dtError *err) {
  double t0 = now_s();
  dtFitOptions o = opt ? *opt : (dtFitOptions){0};
  memset(res, 0, sizeof *res);
  long i0 = o.i0 > 0 ? o.i0 : 0, i1 = o.i1 > 0 && o.i1 <= rec->n ? o.i1 : rec->n;
  if (i1 - i0 < 2)
    return dt_error_set(err, DT_ERR_INPUT, rec->path, 0, 0, NULL, "the fit window has %ld rows", i1 - i0);
  long m = dt_fit_nres(rec, i1 - i0);
  int noff = dt_fit_noffset(rec);
  if (m <= np + noff)
    return dt_error_set(err, DT_ERR_INPUT, rec->path, 0, 0, NULL,
                        "recording too short to fit: %ld residuals for %d parameters", m, np + noff);
  if (m > INT_MAX / 2)
    return dt_error_set(err, DT_ERR_INPUT, rec->path, 0, 0, NULL, "recording too long to fit");
  const int nch = rec->nch;
  LmCtx L = {.model = model,
             .rec = rec,
             .np = np,
             .par = par,
             .o = &o,
             .i0 = i0,
             .i1 = i1,
             .m = m,
             .best_chi2 = HUGE_VAL};
  dt_error_clear(&L.err);
  res->np = np;
  res->theta = calloc((size_t)np + 1, sizeof *res->theta);
  res->se = calloc((size_t)np + 1, sizeof *res->se);
  res->corr = calloc((size_t)np * (size_t)np + 1, sizeof *res->corr);
  res->at_bound = calloc((size_t)np + 1, sizeof *res->at_bound);
  res->nrmse_start = calloc((size_t)nch, sizeof *res->nrmse_start);
  res->nrmse = calloc((size_t)nch, sizeof *res->nrmse);
  res->yhat = calloc((size_t)i1 * (size_t)nch, sizeof *res->yhat);
  L.yh = calloc((size_t)np + 1, sizeof *L.yh);
  L.rv = calloc((size_t)np + 1, sizeof *L.rv);
  L.theta = calloc((size_t)(np + 1) * (size_t)(np + 1), sizeof *L.theta);
  L.jobs = calloc((size_t)np + 1, sizeof *L.jobs);
  L.best_x = calloc((size_t)np + 1, sizeof *L.best_x);
  L.last_x = calloc((size_t)np + 1, sizeof *L.last_x);
  L.last_f = malloc((size_t)m * sizeof *L.last_f);
  L.best_yhat = res->yhat;
  if (np > 0) {
    L.jac0 = malloc((size_t)m * (size_t)np * sizeof *L.jac0);
    L.jac0_x = calloc((size_t)np, sizeof *L.jac0_x);
    L.batch_start = 1; /* optional: without the buffers the start is evaluated alone */
  }
  double *x = calloc((size_t)np + 1, sizeof *x), *fvec = malloc((size_t)m * sizeof *fvec);
  double *fjac = malloc((size_t)m * (size_t)(np > 0 ? np : 1) * sizeof *fjac);
  double *diag = calloc((size_t)np + 1, sizeof *diag), *qtf = calloc((size_t)np + 1, sizeof *qtf);
  double *wa1 = calloc((size_t)np + 1, sizeof *wa1), *wa2 = calloc((size_t)np + 1, sizeof *wa2);
  double *wa3 = calloc((size_t)np + 1, sizeof *wa3), *wa4 = malloc((size_t)m * sizeof *wa4);
  int *ipvt = calloc((size_t)np + 1, sizeof *ipvt);
  int rc = 0;
  if (!res->theta || !res->se || !res->corr || !res->at_bound || !res->nrmse_start || !res->nrmse ||
      !res->yhat || !L.yh || !L.rv || !L.theta || !L.jobs || !L.best_x || !x || !fvec || !fjac || !diag ||
      !qtf || !wa1 || !wa2 || !wa3 || !wa4 || !ipvt) {
    rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
    goto done;
  }
  for (int k = 0; k <= np; k++) {
    L.yh[k] = malloc((size_t)i1 * (size_t)nch * sizeof **L.yh);
    L.rv[k] = malloc((size_t)m * sizeof **L.rv);
    if (!L.yh[k] || !L.rv[k]) {
      rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
      goto done;
    }
  }
  for (int a = 0; a < np; a++) {
    x[a] = dt_fit_to_internal(&par[a], par[a].start);
    diag[a] = 1.0;
  }
  /* start */
  if (lm_fcn(&L, (int)m, np, x, fvec, NULL, (int)m, 1) < 0) {
    if (err) *err = L.err;
    rc = L.err.code ? L.err.code : DT_ERR_SOLVER;
    goto done;
  }
  res->chi2_start = L.best_chi2;
  dt_fit_nrmse(rec, L.yh[0], i0, i1, res->nrmse_start);
  res->nobs = m;
  res->loglik_start = dt_fit_loglik(rec, i0, i1, res->chi2_start);
  res->aic_start = 2.0 * noff - 2 * res->loglik_start;
  res->bic_start = noff * log((double)m) - 2 * res->loglik_start;
  if (np > 0) {
    int nfev = 0, njev = 0;
    int maxfev = o.max_fev > 0 ? o.max_fev : 60;
    double ftol = o.ftol > 0 ? o.ftol : 1e-6, xtol = o.xtol > 0 ? o.xtol : 1e-6;
    res->info = lmder(lm_fcn, &L, (int)m, np, x, fvec, fjac, (int)m, ftol, xtol, 0.0, maxfev, diag, 2, 1.0, 0,
                      &nfev, &njev, ipvt, qtf, wa1, wa2, wa3, wa4);
    res->nfev = nfev + 1;
    res->njev = njev;
    if (res->info == 0) {
      rc = dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "improper input to the minimiser");
      goto done;
    }
    memcpy(x, L.best_x, (size_t)np * sizeof *x);
  }
  res->chi2 = L.best_chi2;
  for (int a = 0; a < np; a++) res->theta[a] = dt_fit_to_physical(&par[a], x[a]);
  dt_fit_nrmse(rec, res->yhat, i0, i1, res->nrmse);
  res->k = np + noff;
  res->loglik = dt_fit_loglik(rec, i0, i1, res->chi2);
  res->aic = 2.0 * res->k - 2 * res->loglik;
  res->bic = res->k * log((double)m) - 2 * res->loglik;
  res->s2 = m > res->k ? res->chi2 / (double)(m - res->k) : NAN;
  for (int a = 0; a < np; a++) res->se[a] = NAN;
  for (int a = 0; a < np * np; a++) res->corr[a] = NAN;
  if (np > 0 && o.covariance && central_jacobian(&L, x, fjac) == 0) {
    /* standard errors of a white residual at the noise estimate's level,
     * then made honest (dt_fit.h): scaled by chi2/(N-k) when the noise
     * cannot explain it and by the residual's autocorrelation */
    res->rank = dt_fit_covariance(np, par, res->theta, fjac, m, 1.0, res->se, res->corr, res->at_bound);
    double *rv = malloc((size_t)m * sizeof *rv);
    if (rv) {
      dt_fit_chi2(rec, res->yhat, i0, i1, rv, NULL);
      if (dt_fit_uncertainty(rec, i0, i1, rv, fjac, m, np, par, res->theta, res->chi2, res->k, &res->unc) ==
          0)
        for (int a = 0; a < np; a++) res->se[a] *= sqrt(res->unc.factor[a]);
    }
    free(rv);
    res->jac = fjac; /* kept for profiles and combinations */
    fjac = NULL;
  }
done:
  if (L.yh)
    for (int k = 0; k <= np; k++) free(L.yh[k]);
  if (L.rv)
    for (int k = 0; k <= np; k++) free(L.rv[k]);
  free(L.yh);
  free(L.rv);
  free(L.theta);
  free(L.jobs);
  free(L.best_x);
  free(L.last_x);
  free(L.last_f);
  free(L.jac0);
  free(L.jac0_x);
  free(x);
  free(fvec);
  free(fjac);
  free(diag);
  free(qtf);
  free(wa1);
  free(wa2);
  free(wa3);
  free(wa4);
  free(ipvt);
  res->nsim = L.nsim;
  res->wall = now_s() - t0;
  if (rc) {
    long ns = res->nsim;
    double w = res->wall;
    dt_fit_result_free(res);
    res->nsim = ns;
    res->wall = w;
  }
  return rc;
}

/* ================================================================ determination */

long dt_fit_determination(const dtModel *model, const dtRecording *rec, int np, const dtFitParam *par,
                          const double *theta, int nprobe, long i0, long i1, double rel, double dangle,
                          double chi2_ref, dtSimPool *pool, int nthreads, double *dchi2) {
  if (nprobe > np) nprobe = np;
  for (int k = 0; k < 2 * nprobe; k++) dchi2[k] = NAN;
  if (nprobe <= 0 || i1 <= i0 || i1 > rec->n) return 0;
  const size_t nr = (size_t)i1 * (size_t)rec->nch;
  dtSimJob *jobs = calloc(2 * (size_t)nprobe, sizeof *jobs);
  double *th = malloc((size_t)(2 * nprobe) * (size_t)np * sizeof *th);
  double *y = malloc((size_t)(2 * nprobe) * nr * sizeof *y);
  int *slot = malloc((size_t)(2 * nprobe) * sizeof *slot);
  long nsim = 0;
  if (!jobs || !th || !y || !slot) goto done;
  int nj = 0;
  for (int a = 0; a < nprobe; a++)
    for (int side = 0; side < 2; side++) {
      double s = side ? 1.0 : -1.0, v;
      if (par[a].tr == DT_TR_ANGLE)
        v = theta[a] + s * dangle;
      else
        v = theta[a] * (1.0 + s * rel);
      if (par[a].tr == DT_TR_LOGISTIC || par[a].tr == DT_TR_LOGLOGISTIC)
        v = fmin(fmax(v, par[a].lo), par[a].hi);
      if (par[a].tr == DT_TR_LOG || par[a].tr == DT_TR_LOGLOGISTIC) {
        if (!(v > 0)) continue;
      }
      if (!(fabs(v - theta[a]) > 1e-12 * fmax(fabs(theta[a]), 1e-300))) continue; /* pinned at a bound */
      double *t = th + (size_t)nj * (size_t)np;
      memcpy(t, theta, (size_t)np * sizeof *t);
      t[a] = v;
      jobs[nj] = (dtSimJob){.model = model,
                            .np = np,
                            .par = par,
                            .theta = t,
                            .rec = rec,
                            .nrows = i1,
                            .yhat = y + (size_t)nj * nr};
      slot[nj++] = 2 * a + side;
    }
  dt_sim_pool_run(pool, jobs, nj, nthreads);
  nsim = nj;
  for (int k = 0; k < nj; k++)
    if (!jobs[k].rc) dchi2[slot[k]] = dt_fit_chi2(rec, jobs[k].yhat, i0, i1, NULL, NULL) - chi2_ref;
done:
  free(jobs);
  free(th);
  free(y);
  free(slot);
  return nsim;
}
