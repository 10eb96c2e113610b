/* dtsim diagnose: refinement and fits of the best candidates on the shared
 * simulation pool within the CPU budget, validation on held-out data,
 * determination of the verdict's parameters and the ranking (see
 * dt_diagnose.h steps 4-6). */
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dt_diag_internal.h"

typedef struct {
  Diag *D;
  int max_fev;
} FitCtx;

/* Evaluate the fitted hypothesis over the whole record and on held-out data. */
void dt_diag_evaluate(Diag *D, dtHypothesis *h, int np, const dtFitParam *par, const double *th,
                            const double *yfit) {
  h->nrmse_after = calloc((size_t)D->nch, sizeof *h->nrmse_after);
  h->yhat_full = dt_diag_alloc_y(D->rec);
  double *yv = D->val ? dt_diag_alloc_y(D->val) : NULL;
  if (!h->nrmse_after || !h->yhat_full || (D->val && !yv)) goto fail;
  int ok_full = 0, ok_val = 0;
  if (D->uni) {
    /* one run over data and validation times */
    double *yu = dt_diag_alloc_y(D->uni);
    if (!yu) goto fail;
    dtSimJob j = {
        .model = h->model, .np = np, .par = par, .theta = th, .rec = D->uni, .nrows = D->uni->n, .yhat = yu};
    dt_sim_pool_run(D->pool, &j, 1, 1);
    h->nsim++;
    if (!j.rc) {
      size_t nr = (size_t)D->n * (size_t)D->nch;
      memcpy(h->yhat_full, yu, nr * sizeof *yu);
      memcpy(yv, yu + nr, (size_t)D->val->n * (size_t)D->nch * sizeof *yu);
      ok_full = ok_val = 1;
    }
    free(yu);
  } else {
    if (D->n_fit == D->n && yfit) {
      memcpy(h->yhat_full, yfit, (size_t)D->n * (size_t)D->nch * sizeof *h->yhat_full);
      ok_full = 1;
    } else {
      dtSimJob j = {.model = h->model,
                    .np = np,
                    .par = par,
                    .theta = th,
                    .rec = D->rec,
                    .nrows = D->n,
                    .yhat = h->yhat_full};
      dt_sim_pool_run(D->pool, &j, 1, 1);
      h->nsim++;
      ok_full = !j.rc;
    }
    if (D->val && ok_full) {
      dtSimJob j = {.model = h->vmodel ? h->vmodel : h->model,
                    .np = np,
                    .par = par,
                    .theta = th,
                    .rec = D->val,
                    .nrows = D->val->n,
                    .yhat = yv};
      dt_sim_pool_run(D->pool, &j, 1, 1);
      h->nsim++;
      ok_val = !j.rc;
    }
  }
  if (!ok_full) {
    snprintf(h->note, sizeof h->note, "the fitted model fails over the whole record");
    goto fail;
  }
  dt_fit_nrmse(D->rec, h->yhat_full, 0, D->n, h->nrmse_after);
  if (D->val) {
    h->nrmse_val = calloc((size_t)D->val->nch, sizeof *h->nrmse_val);
    if (ok_val) {
      h->dchi2_val = D->chi2_val_nom - dt_fit_chi2(D->val, yv, 0, D->val->n, NULL, NULL);
      if (h->nrmse_val) dt_fit_nrmse(D->val, yv, 0, D->val->n, h->nrmse_val);
    } else {
      h->dchi2_val = -HUGE_VAL;
    }
  } else {
    h->dchi2_val = D->chi2_val_nom - dt_fit_chi2(D->rec, h->yhat_full, D->v0, D->v1, NULL, NULL);
    h->nrmse_val = calloc((size_t)D->nch, sizeof *h->nrmse_val);
    if (h->nrmse_val) dt_fit_nrmse(D->rec, h->yhat_full, D->v0, D->v1, h->nrmse_val);
  }
  /* the improvement holds out of sample: more than 2 per added parameter */
  h->validated = h->dchi2_val > 2.0 * h->np;
  h->fitted = 1;
  free(yv);
  return;
fail:
  free(yv);
  free(h->yhat_full);
  h->yhat_full = NULL;
}

/* Racing: a candidate optimised on the screening window (chi2_s, after its
 * grid) that is still clearly worse there than the best chi2 known of
 * another fit candidate (its start values, or its own grid optimum) cannot
 * win on the fit window (the fits that follow change the chi2 by a small
 * fraction of the gain): its fit is skipped.  Clearly: by 1 % of the
 * other's gain and by far more than the chi2 difference can fluctuate
 * (4 sqrt(delta)).  Returns the index of the dominating candidate, or -1. */
static int dominated_by(Diag *D, const dtHypothesis *h, double chi2_s) {
  pthread_mutex_lock(&D->lock);
  /* the grids of the other candidates that are running finish first (they
   * never wait: no deadlock), so that the comparison is between optimised values */
  for (;;) {
    int running = 0;
    for (int a = 0; a < D->nfit_list; a++) {
      const dtHypothesis *o = &D->hyp[D->fit_list[a]];
      running |= o != h && o->grid_state == 1;
    }
    if (!running) break;
    pthread_cond_wait(&D->grid_cv, &D->lock);
  }
  int k = -1;
  for (int a = 0; a < D->nfit_list && k < 0; a++) {
    const dtHypothesis *o = &D->hyp[D->fit_list[a]];
    if (o == h || !isfinite(o->chi2_s_best) || !(o->chi2_s_best < D->chi2_s_nom)) continue;
    double gain = D->chi2_s_nom - o->chi2_s_best, delta = chi2_s - o->chi2_s_best;
    if (delta > fmax(0.01 * gain, 25 + 4 * sqrt(delta))) k = D->fit_list[a];
  }
  pthread_mutex_unlock(&D->lock);
  return k;
}

static void fit_one(Diag *D, dtHypothesis *h, int max_fev) {
  double t0 = dt_diag_now();
  if (h->effect == DT_FX_SPLINE_CLEARANCE && h->np >= 2 && strcmp(h->key[1], "alpha") == 0) {
    pthread_mutex_lock(&D->lock);
    h->grid_state = 1;
    pthread_mutex_unlock(&D->lock);
    double chi2_s = dt_diag_spline_grid(D, h);
    pthread_mutex_lock(&D->lock);
    h->grid_state = 2;
    if (chi2_s < h->chi2_s_best) h->chi2_s_best = chi2_s;
    pthread_cond_broadcast(&D->grid_cv);
    pthread_mutex_unlock(&D->lock);
    int k = h != &D->hyp[D->must_fit] ? dominated_by(D, h, chi2_s) : -1;
    if (k >= 0) {
      snprintf(h->note, sizeof h->note,
               "not fitted: dominated on the screening window by %.120s (chi2 %.1f vs %.1f)", D->hyp[k].label,
               chi2_s, D->hyp[k].chi2_s_best);
      LOG(D, "%s: %s\n", h->label, h->note);
      h->wall += dt_diag_now() - t0;
      return;
    }
  }
  int np = h->np + D->nfree;
  dtFitParam *par = calloc((size_t)np, sizeof *par);
  double *th = calloc((size_t)np, sizeof *th);
  if (!par || !th) {
    free(par);
    free(th);
    snprintf(h->note, sizeof h->note, "out of memory");
    return;
  }
  for (int a = 0; a < h->np; a++) {
    par[a] = h->par[a];
    par[a].start = h->init[a];
    if (par[a].tr == DT_TR_LOG || par[a].tr == DT_TR_ANGLE) par[a].ref = h->init[a];
  }
  for (int a = 0; a < D->nfree; a++) {
    par[h->np + a] = D->freep[a];
    par[h->np + a].start = D->free_theta[a];
    if (par[h->np + a].tr == DT_TR_LOG || par[h->np + a].tr == DT_TR_ANGLE)
      par[h->np + a].ref = D->free_theta[a];
  }
  /* a 1 % step in the transformed parameters: well above the solver noise in the outputs */
  dtFitOptions fo = {.i1 = D->n_fit,
                     .nthreads = 1,
                     .max_fev = max_fev,
                     .fd_step = 1e-2,
                     .ftol = 3e-5,
                     .xtol = 1e-4,
                     .threads_now = dt_diag_threads_now,
                     .threads_ctx = D,
                     .pool = D->pool};
  dtFitResult res;
  dtError err;
  dt_error_clear(&err);
  if (D->o.verbose && D->o.log) {
    fprintf(D->o.log, "fit %s from", h->label);
    for (int a = 0; a < h->np; a++) fprintf(D->o.log, " %s=%g", h->key[a], h->init[a]);
    fprintf(D->o.log, " (score %g, refined %g)\n", h->score, h->score2);
  }
  int rc = dt_fit_run(h->model, D->rec, np, par, &fo, &res, &err);
  h->nsim += res.nsim;
  h->nsim_lm = res.nsim;
  h->lm_nfev = res.nfev;
  h->lm_njev = res.njev;
  h->lm_info = res.info;
  h->chi2_lm_start = res.chi2_start;
  if (D->o.verbose && D->o.log)
    fprintf(D->o.log, "lm %s: %d evaluations, %d Jacobians, %ld simulations, info %d, chi2 %.1f -> %.1f\n",
            h->label, res.nfev, res.njev, res.nsim, res.info, res.chi2_start, res.chi2);
  if (rc) {
    char buf[600];
    snprintf(h->note, sizeof h->note, "fit failed: %s", dt_error_format(&err, buf, sizeof buf));
  } else {
    for (int a = 0; a < h->np; a++) h->theta[a] = res.theta[a];
    h->free_theta = calloc((size_t)D->nfree + 1, sizeof *h->free_theta);
    for (int a = 0; a < D->nfree && h->free_theta; a++) h->free_theta[a] = res.theta[h->np + a];
    h->chi2_fit = res.chi2;
    h->bic_gain = (D->chi2_fit_nom - res.chi2) - h->np * log((double)res.nobs);
    for (int a = 0; a < np; a++) th[a] = res.theta[a];
    dt_diag_evaluate(D, h, np, par, th, res.yhat);
    h->accepted = h->fitted && h->bic_gain >= BIC_THRESHOLD && h->validated;
  }
  free(th);
  free(par);
  dt_fit_result_free(&res);
  h->wall += dt_diag_now() - t0;
}

/* Estimated CPU seconds of fitting h with at most mf evaluations: the
 * spline grid, lmder (about 3 Jacobians of np simulations per 4
 * evaluations) on the fit window, one run over the whole record. */
static double fit_cost(const Diag *D, const dtHypothesis *h, int mf) {
  double t_s = dt_diag_sim_cost(D, D->rec->t[D->n_s - 1]),
         t_fit = dt_diag_sim_cost(D, D->rec->t[D->n_fit - 1]);
  double grid = (h->effect == DT_FX_SPLINE_CLEARANCE && h->np >= 2) ? 20 * t_s + 3 * t_fit : 0;
  return grid + (double)mf * (1 + 0.75 * (h->np + D->nfree)) * t_fit + D->cpu_nominal;
}

static void *fit_worker(void *arg) {
  FitCtx *fc = arg;
  Diag *D = fc->D;
  /* CPU seconds; the verdict's refit and profiles keep their share */
  const double budget = D->o.budget_s * D->o.nthreads * (1 - DIAG_POST_SHARE);
  for (;;) {
    pthread_mutex_lock(&D->lock);
    int k = D->next_fit < D->nfit_list ? D->fit_list[D->next_fit++] : -1;
    if (k < 0) {
      D->idle++;
      pthread_mutex_unlock(&D->lock);
      break;
    }
    dtHypothesis *h = &D->hyp[k];
    int first = !D->fit_started || k == D->must_fit;
    /* spent + what running fits will still take + this one within the
     * budget; a fit cut below 8 evaluations is not worth starting (a later,
     * cheaper candidate may fit), except the first, which always runs: no
     * verdict without a fit */
    double spent = dt_diag_cpu() - D->cpu0 + 0.5 * D->cpu_nominal * (D->o.nthreads - 1);
    int mf = fc->max_fev;
    if (k != D->must_fit) mf = mf < 9 ? mf : 9; /* the runners-up: enough to rank them */
    while (mf > 8 && spent + D->committed + fit_cost(D, h, mf) > budget) mf--;
    double cost = fit_cost(D, h, mf);
    int go = first || spent + D->committed + cost <= budget;
    if (go) {
      D->committed += cost;
      D->fit_started = 1;
    }
    pthread_mutex_unlock(&D->lock);
    if (!go) {
      snprintf(h->note, sizeof h->note, "not fitted: time budget");
      continue;
    }
    fit_one(D, h, mf);
    pthread_mutex_lock(&D->lock);
    D->committed -= cost;
    pthread_mutex_unlock(&D->lock);
    if (h->fitted)
      LOG(D, "fitted %-60s BIC gain %10.1f  held-out dchi2 %10.1f  (%ld simulations, %.1f s)\n", h->label,
          h->bic_gain, h->dchi2_val, h->nsim, h->wall);
  }
  return NULL;
}

/* Refinement of the best screened candidates on the screening window: the
 * chi2 reduction achieved at their start values (the linear extrapolation
 * of the screening can be far off for kinks). */
static void refine(Diag *D, int *ord, int nord) {
  double t0 = dt_diag_now(), c0 = dt_diag_cpu();
  enum { MAXTR = 96 };
  int owner[MAXTR];
  double theta[MAXTR][DT_HYP_MAXP];
  int nt = 0;
  for (int a = 0; a < nord; a++) {
    dtHypothesis *h = &D->hyp[ord[a]];
    if (nt + 3 > MAXTR) break;
    /* the start from the screening, and half way to it (the linear
     * extrapolation may overshoot) */
    owner[nt] = ord[a];
    memcpy(theta[nt], h->init, sizeof theta[nt]);
    nt++;
    owner[nt] = ord[a];
    for (int k = 0; k < h->np; k++) {
      const dtFitParam *p = &h->par[k];
      double x0 = dt_fit_to_internal(p, p->start), x1 = dt_fit_to_internal(p, h->init[k]);
      theta[nt][k] = dt_fit_to_physical(p, 0.5 * (x0 + x1));
      if (h->init_kind == IK_PHASOR && k == 0) theta[nt][k] = 0.5 * h->init[k];
      if (h->init_kind == IK_PHASOR && k == 1) theta[nt][k] = h->init[k];
    }
    nt++;
    /* spacing errors: a second alpha, far from the first */
    if (h->effect == DT_FX_SPLINE_CLEARANCE && h->np >= 2 && strcmp(h->key[1], "alpha") == 0) {
      owner[nt] = ord[a];
      memcpy(theta[nt], h->init, sizeof theta[nt]);
      theta[nt][1] = h->init[1] < 0.15 ? 0.3 : 0.05;
      nt++;
    }
  }
  dtSimJob jobs[MAXTR];
  double *yh[MAXTR];
  for (int q = 0; q < nt; q++) {
    dtHypothesis *h = &D->hyp[owner[q]];
    yh[q] = malloc((size_t)D->n_s * (size_t)D->nch * sizeof **yh);
    jobs[q] = (dtSimJob){.model = h->model,
                         .np = h->np,
                         .par = h->par,
                         .theta = theta[q],
                         .rec = D->rec,
                         .nrows = D->n_s,
                         .yhat = yh[q]};
    if (!yh[q]) jobs[q].nrows = 0;
  }
  LOG(D, "refining %d candidates with %d simulations\n", nord, nt);
  dt_sim_pool_run(D->pool, jobs, nt, D->o.nthreads);
  double share = (dt_diag_now() - t0) / (nt > 0 ? nt : 1);
  for (int a = 0; a < nord; a++) {
    /* what a probe itself achieved is a start too */
    dtHypothesis *h = &D->hyp[ord[a]];
    h->score2 = -HUGE_VAL;
    if (h->direct_probe >= 0) {
      h->score2 = h->direct_best;
      memcpy(h->init, h->probe[h->direct_probe], sizeof h->init);
    }
  }
  double tchi2[MAXTR];
  for (int q = 0; q < nt; q++) {
    dtHypothesis *h = &D->hyp[owner[q]];
    h->nsim++;
    h->wall += share;
    tchi2[q] = NAN;
    if (jobs[q].rc || !yh[q]) continue;
    tchi2[q] = dt_fit_chi2(D->rec, yh[q], 0, D->n_s, NULL, NULL);
    double red = D->chi2_s_nom - tchi2[q];
    if (D->o.verbose && D->o.log)
      fprintf(D->o.log, "refine %s theta0=%g chi2=%g red=%g\n", h->label, theta[q][0], tchi2[q], red);
    if (red > h->score2) {
      h->score2 = red;
      memcpy(h->init, theta[q], sizeof h->init);
    }
  }
  for (int q = 0; q < nt; q++) free(yh[q]);
  /* one-parameter candidates: a parabola through the best point and its
   * neighbours (probes, nominal, the start, half way), in the transformed
   * parameter, and one more simulation at its vertex (or a step beyond an
   * end point) */
  int n2 = 0, owner2[MAXTR];
  double theta2[MAXTR][DT_HYP_MAXP];
  for (int a = 0; a < nord && n2 < MAXTR; a++) {
    dtHypothesis *h = &D->hyp[ord[a]];
    if (h->np != 1) continue;
    const dtFitParam *p = &h->par[0];
    double xs[16], cs[16];
    int np = 0;
    for (int k = 0; k < h->nprobe && np < 16; k++)
      if (isfinite(h->direct[k])) {
        xs[np] = dt_fit_to_internal(p, h->probe[k][0]);
        cs[np++] = D->chi2_s_nom - h->direct[k];
      }
    if (h->init_kind == IK_LOGSTEP) {
      xs[np] = 0;
      cs[np++] = D->chi2_s_nom;
    } /* the start is the nominal model */
    for (int q = 0; q < nt && np < 16; q++)
      if (owner[q] == ord[a] && isfinite(tchi2[q])) {
        xs[np] = dt_fit_to_internal(p, theta[q][0]);
        cs[np++] = tchi2[q];
      }
    if (np < 2) continue;
    for (int i = 0; i < np; i++) /* sort by x */
      for (int j = i + 1; j < np; j++)
        if (xs[j] < xs[i]) {
          double t = xs[i];
          xs[i] = xs[j];
          xs[j] = t;
          t = cs[i];
          cs[i] = cs[j];
          cs[j] = t;
        }
    int ib = 0;
    for (int i = 1; i < np; i++)
      if (cs[i] < cs[ib]) ib = i;
    double xn;
    if (ib == 0)
      xn = xs[0] - (xs[1] - xs[0]);
    else if (ib == np - 1)
      xn = xs[np - 1] + (xs[np - 1] - xs[np - 2]);
    else {
      double x0 = xs[ib - 1], x1 = xs[ib], x2 = xs[ib + 1], c0 = cs[ib - 1], c1 = cs[ib], c2 = cs[ib + 1];
      double den = (x1 - x0) * (c1 - c2) - (x1 - x2) * (c1 - c0);
      if (!(fabs(den) > 0)) continue;
      xn = x1 - 0.5 * ((x1 - x0) * (x1 - x0) * (c1 - c2) - (x1 - x2) * (x1 - x2) * (c1 - c0)) / den;
      if (!(xn > x0 && xn < x2)) continue;
    }
    int near = 0;
    for (int i = 0; i < np; i++)
      if (fabs(xs[i] - xn) < 0.03) near = 1;
    if (near || !isfinite(xn)) continue;
    owner2[n2] = ord[a];
    memcpy(theta2[n2], h->init, sizeof theta2[n2]);
    theta2[n2][0] = dt_fit_to_physical(p, xn);
    n2++;
  }
  if (n2 > 0) {
    for (int q = 0; q < n2; q++) {
      dtHypothesis *h = &D->hyp[owner2[q]];
      yh[q] = malloc((size_t)D->n_s * (size_t)D->nch * sizeof **yh);
      jobs[q] = (dtSimJob){.model = h->model,
                           .np = h->np,
                           .par = h->par,
                           .theta = theta2[q],
                           .rec = D->rec,
                           .nrows = yh[q] ? D->n_s : 0,
                           .yhat = yh[q]};
    }
    dt_sim_pool_run(D->pool, jobs, n2, D->o.nthreads);
    for (int q = 0; q < n2; q++) {
      dtHypothesis *h = &D->hyp[owner2[q]];
      h->nsim++;
      if (!jobs[q].rc && yh[q]) {
        double red = D->chi2_s_nom - dt_fit_chi2(D->rec, yh[q], 0, D->n_s, NULL, NULL);
        if (D->o.verbose && D->o.log)
          fprintf(D->o.log, "parabola %s theta0=%g red=%g\n", h->label, theta2[q][0], red);
        if (red > h->score2) {
          h->score2 = red;
          memcpy(h->init, theta2[q], sizeof h->init);
        }
      }
      free(yh[q]);
    }
  }
  D->nsim_refine = nt + n2;
  D->wall_refine = dt_diag_now() - t0;
  D->cpu_refine = dt_diag_cpu() - c0;
}

void dt_diag_fit_hypotheses(Diag *D) {
  double t0 = dt_diag_now(), c0 = dt_diag_cpu();
  /* rank by screening score */
  int *ord = malloc((size_t)D->nhyp * sizeof *ord + 1);
  if (!ord) return;
  for (int k = 0; k < D->nhyp; k++) {
    ord[k] = k;
    D->hyp[k].score2 = -1;
  }
  for (int a = 0; a < D->nhyp; a++)
    for (int b = a + 1; b < D->nhyp; b++)
      if (D->hyp[ord[b]].score > D->hyp[ord[a]].score) {
        int t = ord[a];
        ord[a] = ord[b];
        ord[b] = t;
      }
  /* candidates whose screening gain could reach the threshold, the best
   * 2 x max_fits of them refined */
  int nref = 0;
  double top = D->nhyp > 0 ? D->hyp[ord[0]].score : 0;
  while (nref < D->nhyp && nref < 2 * D->o.max_fits && nref < 8 &&
         D->hyp[ord[nref]].score >= 0.5 * BIC_THRESHOLD && D->hyp[ord[nref]].score >= 1e-3 * top)
    nref++;
  if (nref > 0) refine(D, ord, nref);
  for (int a = 0; a < nref; a++)
    for (int b = a + 1; b < nref; b++)
      if (D->hyp[ord[b]].score2 > D->hyp[ord[a]].score2) {
        int t = ord[a];
        ord[a] = ord[b];
        ord[b] = t;
      }
  D->fit_list = malloc((size_t)D->nhyp * sizeof *D->fit_list + 1);
  D->nfit_list = 0;
  if (!D->fit_list) {
    free(ord);
    return;
  }
  for (int a = 0; a < nref && D->nfit_list < D->o.max_fits; a++) {
    dtHypothesis *h = &D->hyp[ord[a]];
    if (!(h->score2 > 0.5 * BIC_THRESHOLD)) break;
    D->fit_list[D->nfit_list++] = ord[a];
  }
  for (int a = D->nfit_list; a < nref; a++)
    if (!D->hyp[ord[a]].note[0])
      snprintf(D->hyp[ord[a]].note, sizeof D->hyp[0].note, "not fitted: ranked below the fitted ones");
  /* Occam under a time budget: of the candidates chosen, those within 10 %
   * of the best refined gain and with fewer parameters are fitted first (at
   * equal fit they win on BIC, and they cost less) */
  int *fl = D->fit_list, nf = D->nfit_list;
  D->must_fit = nf > 0 ? fl[0] : -1; /* the best refined candidate is always fitted */
  if (nf > 1 && D->hyp[fl[0]].score2 > 0) {
    double top2 = D->hyp[fl[0]].score2;
    int m = 0;
    while (m < nf && D->hyp[fl[m]].score2 >= 0.9 * top2) m++;
    for (int a = 0; a < m; a++)
      for (int b = a + 1; b < m; b++)
        if (D->hyp[fl[b]].np < D->hyp[fl[a]].np) {
          int t = fl[a];
          fl[a] = fl[b];
          fl[b] = t;
        }
  }
  free(ord);
  for (int a = 0; a < D->nfit_list; a++)
    LOG(D, "to fit: %s (refined %.1f)\n", D->hyp[fl[a]].label, D->hyp[fl[a]].score2);
  D->next_fit = 0;
  D->fit_started = 0;
  D->committed = 0;
  D->idle = 0;
  for (int a = 0; a < D->nfit_list; a++) {
    dtHypothesis *h = &D->hyp[D->fit_list[a]];
    h->chi2_s_best = h->score2 > -HUGE_VAL ? D->chi2_s_nom - h->score2 : HUGE_VAL;
    h->grid_state = 0;
  }
  pthread_mutex_init(&D->lock, NULL);
  pthread_cond_init(&D->grid_cv, NULL);
  /* with the pool, every fit runs at once (the pool shares the cores among
   * them); without it, one fit per thread */
  int nt = D->pool ? D->nfit_list : (D->o.nthreads < D->nfit_list ? D->o.nthreads : D->nfit_list);
  if (nt > 8) nt = 8;
  FitCtx fc = {.D = D, .max_fev = 12};
  pthread_t th[8];
  int started = 0;
  for (int i = 1; i < nt; i++)
    if (pthread_create(&th[started], NULL, fit_worker, &fc) == 0) started++;
  if (D->nfit_list > 0) fit_worker(&fc);
  for (int i = 0; i < started; i++) pthread_join(th[i], NULL);
  pthread_mutex_destroy(&D->lock);
  pthread_cond_destroy(&D->grid_cv);
  long s = 0;
  for (int k = 0; k < D->nhyp; k++) {
    s += D->hyp[k].nsim;
    if (D->hyp[k].fitted) D->nfit++;
  }
  /* the probes and refinements are in the hypotheses' counts too */
  D->nsim_total += s - D->nsim_screen;
  D->wall_fits = dt_diag_now() - t0 - D->wall_refine;
  D->cpu_fits = dt_diag_cpu() - c0 - D->cpu_refine;
}

void dt_diag_determine(Diag *D) {
  if (D->verdict < 0) return;
  dtHypothesis *h = &D->hyp[D->verdict];
  int np = h->np + D->nfree;
  dtFitParam *par = calloc((size_t)np, sizeof *par);
  double *th = calloc((size_t)np, sizeof *th), *dc = calloc((size_t)(2 * h->np) + 1, sizeof *dc);
  if (par && th && dc) {
    for (int a = 0; a < h->np; a++) {
      par[a] = h->par[a];
      th[a] = h->theta[a];
    }
    for (int a = 0; a < D->nfree; a++) {
      par[h->np + a] = D->freep[a];
      th[h->np + a] = h->free_theta ? h->free_theta[a] : D->free_theta[a];
    }
    double t0 = dt_diag_now();
    long ns = dt_fit_determination(h->model, D->rec, np, par, th, h->np, 0, D->n_fit, DET_REL, DET_ANGLE,
                                   h->chi2_fit, D->pool, D->o.nthreads, dc);
    for (int a = 0; a < h->np; a++) {
      h->det[a][0] = dc[2 * a];
      h->det[a][1] = dc[2 * a + 1];
    }
    h->det_done = 1;
    h->nsim += ns;
    D->nsim_total += ns;
    h->wall += dt_diag_now() - t0;
  }
  free(par);
  free(th);
  free(dc);
}

/* Ranked order: accepted first, then fitted by BIC gain, then by score. */
void dt_diag_rank(Diag *D) {
  D->order = malloc((size_t)D->nhyp * sizeof *D->order + 1);
  if (!D->order) return;
  for (int k = 0; k < D->nhyp; k++) D->order[k] = k;
  for (int a = 0; a < D->nhyp; a++)
    for (int b = a + 1; b < D->nhyp; b++) {
      const dtHypothesis *x = &D->hyp[D->order[a]], *y = &D->hyp[D->order[b]];
      int better;
      if (y->accepted != x->accepted)
        better = y->accepted;
      else if (y->fitted != x->fitted)
        better = y->fitted;
      else if (x->fitted)
        better = y->bic_gain > x->bic_gain;
      else
        better = y->score > x->score;
      if (better) {
        int t = D->order[a];
        D->order[a] = D->order[b];
        D->order[b] = t;
      }
    }
  D->verdict = (D->nhyp > 0 && D->hyp[D->order[0]].accepted) ? D->order[0] : -1;
}
