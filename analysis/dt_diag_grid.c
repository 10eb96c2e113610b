/* dtsim diagnose: the start of a spline clearance fit: a (backlash, alpha)
 * grid on the screening window with a Gauss-Newton step per alpha, and the
 * one-tooth plateau edge (see dt_diagnose.h step 4). */
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dt_diag_internal.h"

/* Spline clearance with spacing errors: the objective has local minima
 * along a curved valley in (backlash, alpha).  A log grid on the screening
 * window: 5 backlash values across the decade of the probe ladder that
 * brackets the start, times alpha 0.04 .. 0.8; the fit starts from the best
 * point. */
/* Gauss-Newton step along one parameter from two simulations y1 (at the
 * point) and y2 (the parameter one step further) over rows [0, n): beta in
 * steps (limited to +-lim) minimising the linearised chi2; r1, r2 are
 * dt_fit_nres(rec, n) work arrays. */
static double gn_step(const dtRecording *rec, const double *y1, const double *y2, long n, double *r1,
                      double *r2, double lim) {
  long m = dt_fit_nres(rec, n);
  dt_fit_chi2(rec, y1, 0, n, r1, NULL);
  dt_fit_chi2(rec, y2, 0, n, r2, NULL);
  double dr = 0, dd = 0;
  for (long i = 0; i < m; i++) {
    double d = r2[i] - r1[i];
    dr += d * r1[i];
    dd += d * d;
  }
  return dd > 0 ? fmin(fmax(-dr / dd, -lim), lim) : 0;
}

/* A simulation of h at theta on the first nrows rows of the record into a
 * buffer it allocates (returned; NULL when out of memory: the job then
 * computes nothing and reports no rows). */
static double *grid_job(const Diag *D, const dtHypothesis *h, const double *theta, long nrows, dtSimJob *j) {
  double *y = malloc((size_t)nrows * (size_t)D->nch * sizeof *y);
  *j = (dtSimJob){.model = h->model,
                  .np = h->np,
                  .par = h->par,
                  .theta = theta,
                  .rec = D->rec,
                  .nrows = y ? nrows : 0,
                  .yhat = y};
  return y;
}

/* a spline clearance's grid: at most 7 x 6 points, and the Gauss-Newton steps after it */
enum { MAXG = 42, MAXC = MAXG + 12 };

/* The points simulated so far (theta, screening chi2) and the best chi2. */
typedef struct {
  double ct[MAXC][DT_HYP_MAXP], cc[MAXC];
  int nc;
  double best;
} GridPoints;

/* the valley is narrow in the backlash: for the best point of every
   * alpha, one Gauss-Newton step in log(backlash) (a 5 % difference) and a
   * simulation at the step */
static void backlash_steps(Diag *D, dtHypothesis *h, int NA, int NL, double (*theta)[DT_HYP_MAXP],
                           const double *cg, double *const *yh, GridPoints *P) {
  double(*ct)[DT_HYP_MAXP] = P->ct, *cc = P->cc;
  int nc = P->nc;
  double best = P->best;
  enum { MAXL = 6 };
  int bi[MAXL];
  double th2[2 * MAXL][DT_HYP_MAXP];
  dtSimJob j2[2 * MAXL];
  double *y2[2 * MAXL];
  long m = dt_fit_nres(D->rec, D->n_s);
  double *r1 = malloc((size_t)m * sizeof *r1), *r2 = malloc((size_t)m * sizeof *r2);
  for (int j = 0; j < NL; j++) {
    bi[j] = -1;
    for (int i = 0; i < NA; i++) {
      int q = i * NL + j;
      if (isfinite(cg[q]) && (bi[j] < 0 || cg[q] < cg[bi[j]])) bi[j] = q;
    }
  }
  int nl = 0;
  for (int j = 0; j < NL; j++) {
    if (bi[j] < 0) continue;
    memcpy(th2[nl], theta[bi[j]], sizeof th2[nl]);
    th2[nl][0] *= 1.05;
    y2[nl] = grid_job(D, h, th2[nl], D->n_s, &j2[nl]);
    nl++;
  }
  if (r1 && r2 && nl > 0) {
    dt_sim_pool_run(D->pool, j2, nl, dt_diag_threads_now(D));
    h->nsim += nl;
    h->nsim_grid += nl;
    int n3 = 0;
    for (int j = 0, l = 0; j < NL; j++) {
      if (bi[j] < 0) continue;
      int q = bi[j];
      if (!j2[l].rc && y2[l]) {
        double beta = gn_step(D->rec, yh[q], y2[l], D->n_s, r1, r2, 15.0);
        if (fabs(beta) > 0.2) {
          memcpy(th2[nl + n3], theta[q], sizeof th2[0]);
          th2[nl + n3][0] = theta[q][0] * pow(1.05, beta);
          n3++;
        }
      }
      l++;
    }
    for (int k = 0; k < n3; k++) { y2[nl + k] = grid_job(D, h, th2[nl + k], D->n_s, &j2[nl + k]); }
    if (n3 > 0) {
      dt_sim_pool_run(D->pool, j2 + nl, n3, dt_diag_threads_now(D));
      h->nsim += n3;
      h->nsim_grid += n3;
    }
    for (int k = 0; k < nl + n3; k++) {
      if (j2[k].rc || !y2[k]) continue;
      double c = dt_fit_chi2(D->rec, y2[k], 0, D->n_s, NULL, NULL);
      if (nc < MAXC) {
        memcpy(ct[nc], th2[k], sizeof ct[nc]);
        cc[nc++] = c;
      }
      if (D->o.verbose && D->o.log)
        fprintf(D->o.log, "gn %s a=%g alpha=%g chi2=%g\n", h->label, th2[k][0], th2[k][1], c);
      if (c < best) {
        best = c;
        memcpy(h->init, th2[k], sizeof h->init);
      }
    }
    for (int k = 0; k < nl + n3; k++) free(y2[k]);
  } else {
    for (int k = 0; k < nl; k++) free(y2[k]);
  }
  free(r1);
  free(r2);
  P->nc = nc;
  P->best = best;
}

/* The screening window is short: a plateau (alpha so large that only the
   * first tooth ever engages, where alpha has no gradient) or another
   * alpha's valley can beat the true one there by less than the noise.  The
   * best points of the three best distinct alphas (within 30 of the best:
   * more is a real difference) are simulated on the fit window, five times
   * longer, and the start is the best of them there. */
static void start_on_fit_window(Diag *D, dtHypothesis *h, GridPoints *P) {
  double(*ct)[DT_HYP_MAXP] = P->ct, *cc = P->cc;
  int nc = P->nc;
  double best = P->best;
  enum { K = 5 };
  int pick[K] = {0}, np_ = 0;
  for (int r = 0; r < 3; r++) {
    int bq = -1;
    for (int q = 0; q < nc; q++) {
      if (!isfinite(cc[q]) || cc[q] > best + 30) continue;
      int dup = 0;
      for (int u = 0; u < np_; u++) dup |= fabs(ct[pick[u]][1] - ct[q][1]) <= 1e-9 * fabs(ct[q][1]);
      if (!dup && (bq < 0 || cc[q] < cc[bq])) bq = q;
    }
    if (bq < 0) break;
    pick[np_++] = bq;
  }
  /* Plateau: with one tooth of a flank carrying the torque the
   * penetration beyond the backlash is T / (k_tooth a), so above alpha* =
   * max|T| / (k_tooth a) the second tooth never engages and alpha has no
   * gradient.  A start there also tries 0.5 and 0.85 alpha*, where it has. */
  int nbase = np_;
  int ti = -1;
  for (int k = 0; k < D->nom.nelem; k++)
    if (strcmp(D->nom.ename[k], h->element) == 0) ti = k;
  char kp[300];
  snprintf(kp, sizeof kp, "%s.k_tooth", h->element);
  double kt = 0, tmax = 0;
  dtParam hk;
  if (ti >= 0 && D->nom.T[ti] && h->model && dt_param_find(h->model, kp, &hk, NULL) == 0 &&
      (kt = dt_param_get(h->model, &hk)) > 0) {
    for (long i = 0; i < D->n_fit; i++) tmax = fmax(tmax, fabs(D->nom.T[ti][i]));
    double astar = tmax / (kt * h->init[0]);
    if (astar > 0 && h->init[1] >= 0.9 * astar && nc + 2 <= MAXC)
      for (int u = 0; u < 2 && np_ < K; u++) {
        memcpy(ct[nc], h->init, sizeof ct[nc]);
        ct[nc][1] = (u ? 0.85 : 0.5) * astar;
        cc[nc] = best;
        pick[np_++] = nc++;
      }
  }
  if (np_ > 1) {
    /* the picks on the fit window; each plateau-edge point also at a 5 %
     * larger backlash, for a Gauss-Newton step along the backlash (the
     * valley is curved: a smaller alpha needs another backlash), then at
     * that step */
    enum { KJ = 3 * K };
    dtSimJob jf[KJ];
    double *yf[KJ], tf[KJ][DT_HYP_MAXP], cf[KJ] = {0};
    int nf = 0;
    for (int u = 0; u < np_; u++) memcpy(tf[nf++], ct[pick[u]], sizeof tf[0]);
    for (int u = nbase; u < np_; u++) {
      memcpy(tf[nf], ct[pick[u]], sizeof tf[0]);
      tf[nf++][0] *= 1.05;
    }
    for (int u = 0; u < KJ; u++) yf[u] = NULL;
    for (int u = 0; u < nf; u++) { yf[u] = grid_job(D, h, tf[u], D->n_fit, &jf[u]); }
    dt_sim_pool_run(D->pool, jf, nf, dt_diag_threads_now(D));
    h->nsim += nf;
    h->nsim_grid += nf;
    for (int u = 0; u < nf; u++)
      cf[u] = (jf[u].rc || !yf[u]) ? HUGE_VAL : dt_fit_chi2(D->rec, yf[u], 0, D->n_fit, NULL, NULL);
    int ne = np_ - nbase, n1 = nf;
    long m = dt_fit_nres(D->rec, D->n_fit);
    double *r1 = ne > 0 ? malloc((size_t)m * sizeof *r1) : NULL,
           *r2 = ne > 0 ? malloc((size_t)m * sizeof *r2) : NULL;
    for (int e = 0; r1 && r2 && e < ne; e++) {
      int u = nbase + e, v = np_ + e;
      if (!isfinite(cf[u]) || !isfinite(cf[v])) continue;
      double beta = gn_step(D->rec, yf[u], yf[v], D->n_fit, r1, r2, 6.0);
      if (fabs(beta) > 0.2 && nf < KJ) {
        memcpy(tf[nf], tf[u], sizeof tf[0]);
        tf[nf++][0] *= pow(1.05, beta);
      }
    }
    free(r1);
    free(r2);
    if (nf > n1) {
      for (int u = n1; u < nf; u++) { yf[u] = grid_job(D, h, tf[u], D->n_fit, &jf[u]); }
      dt_sim_pool_run(D->pool, jf + n1, nf - n1, dt_diag_threads_now(D));
      h->nsim += nf - n1;
      h->nsim_grid += nf - n1;
      for (int u = n1; u < nf; u++)
        cf[u] = (jf[u].rc || !yf[u]) ? HUGE_VAL : dt_fit_chi2(D->rec, yf[u], 0, D->n_fit, NULL, NULL);
    }
    double bf = HUGE_VAL;
    for (int u = 0; u < nf; u++) {
      if (D->o.verbose && D->o.log)
        fprintf(D->o.log, "start %s a=%g alpha=%g chi2 fit window %g\n", h->label, tf[u][0], tf[u][1], cf[u]);
      if (cf[u] < bf) {
        bf = cf[u];
        memcpy(h->init, tf[u], sizeof h->init);
      }
      free(yf[u]);
    }
  }
  P->nc = nc;
  P->best = best;
}

double dt_diag_spline_grid(Diag *D, dtHypothesis *h) {
  /* as dense as a tenth of the budget allows: 7 x 6, 6 x 5 or 5 x 4 */
  static const double al6[] = {0.03, 0.06, 0.12, 0.25, 0.5, 1.0}, al5[] = {0.04, 0.09, 0.2, 0.4, 0.8},
                      al4[] = {0.04, 0.12, 0.3, 0.8};
  double t_s = dt_diag_sim_cost(D, D->rec->t[D->n_s - 1]);
  double afford = 0.1 * D->o.budget_s * D->o.nthreads / (t_s > 0 ? t_s : 1e-9);
  if (h != &D->hyp[D->must_fit]) afford = fmin(afford, 20); /* dense only for the best candidate */
  int NA = afford >= 42 ? 7 : (afford >= 30 ? 6 : 5), NL = NA - 1, NG = NA * NL;
  const double *al = NL == 6 ? al6 : (NL == 5 ? al5 : al4);
  double a0 = h->init[0], lo = 0, hi = HUGE_VAL;
  for (int p = 0; p < h->nprobe; p++) {
    double v = h->probe[p][0];
    if (v <= a0 && v > lo) lo = v;
    if (v >= a0 && v < hi) hi = v;
  }
  if (!(lo > 0)) lo = a0 / 3.16;
  if (!isfinite(hi)) hi = a0 * 3.16;
  if (hi / lo < 4) {
    lo = fmin(lo, a0 / 2);
    hi = fmax(hi, a0 * 2);
  }
  double theta[MAXG][DT_HYP_MAXP];
  dtSimJob jobs[MAXG];
  double *yh[MAXG];
  for (int q = 0; q < NG; q++) {
    memcpy(theta[q], h->init, sizeof theta[q]);
    int ia = q / NL; /* grid row: q = ia NL + (q % NL) */
    theta[q][0] = lo * pow(hi / lo, (double)ia / (NA - 1));
    theta[q][1] = al[q % NL];
    yh[q] = grid_job(D, h, theta[q], D->n_s, &jobs[q]);
  }
  dt_sim_pool_run(D->pool, jobs, NG, dt_diag_threads_now(D));
  h->nsim += NG;
  h->nsim_grid += NG;
  /* every point with its screening chi2: the grid, then the Gauss-Newton steps */
  GridPoints P = {.nc = 0, .best = D->chi2_s_nom - h->score2};
  double cg[MAXG] = {0};
  for (int q = 0; q < NG; q++) {
    cg[q] = (jobs[q].rc || !yh[q]) ? HUGE_VAL : dt_fit_chi2(D->rec, yh[q], 0, D->n_s, NULL, NULL);
    memcpy(P.ct[P.nc], theta[q], sizeof P.ct[0]);
    P.cc[P.nc++] = cg[q];
    if (cg[q] < P.best) {
      P.best = cg[q];
      memcpy(h->init, theta[q], sizeof h->init);
    }
  }
  if (D->o.verbose && D->o.log)
    for (int q = 0; q < NG; q++)
      fprintf(D->o.log, "grid %s a=%g alpha=%g chi2=%g\n", h->label, theta[q][0], theta[q][1], cg[q]);
  backlash_steps(D, h, NA, NL, theta, cg, yh, &P);
  for (int q = 0; q < NG; q++) free(yh[q]);
  start_on_fit_window(D, h, &P);
  return P.best;
}
