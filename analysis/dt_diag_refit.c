/* dtsim diagnose: the verdict's joint refit (see dt_diag_internal.h).  An
 * effect fitted alone leaves the nominal parameters at values a model
 * without it absorbed (a friction torque the viscous coefficient and an
 * offset took up).  At the verdict's optimum one batch of simulations gives
 * the Jacobian of its own parameters and of candidate nominal ones: the
 * recalibrations the screening ranked highest, the damping of the elements
 * next to the effect, constant loads (offsets).  A candidate enters the
 * joint fit when the score test predicts that freeing it lowers chi2 by more
 * than its BIC cost ln N; the joint fit is kept when BIC and the held-out
 * chi2 drop and the record determines each kept parameter (honest standard
 * error below half its value).  The Jacobian and residual at the final
 * optimum are left for the profiles. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../models/dt_param.h"
#include "dt_diag_internal.h"

#define FD_STEP    1e-2 /* forward-difference step in x (as the fits) */
#define MAX_SCREEN 3    /* recalibration candidates taken from the screening */
#define MAX_CAND   6    /* candidates scored at most (one simulation each) */

/* The inertias the effect sits at: itself (an inertia), or an element's ends. */
static int effect_inertias(const Diag *D, const dtHypothesis *h, const char *at[2]) {
  const dtNode *ins = dt_node_get(D->base->root, "inertias"), *els = dt_node_get(D->base->root, "elements");
  if (ins && dt_node_get(ins, h->element)) {
    at[0] = h->element;
    return 1;
  }
  const dtNode *e = els ? dt_node_get(els, h->element) : NULL;
  int n = 0;
  for (int k = 0; e && k < 2; k++) {
    const dtNode *v = dt_node_get(e, k ? "to" : "from");
    if (v && v->kind == DT_NODE_SCALAR && strcmp(v->str, "ground") != 0) at[n++] = v->str;
  }
  return n;
}

static int add_cand(const Diag *D, dtHypothesis *h, const char *path) {
  if (h->ncand >= DT_HYP_MAXC || h->ncand >= MAX_CAND) return 0;
  for (int a = 0; a < h->np; a++)
    if (strcmp(h->par[a].path, path) == 0) return 0;
  for (int a = 0; a < D->nfree; a++)
    if (strcmp(D->freep[a].path, path) == 0) return 0;
  for (int q = 0; q < h->ncand; q++)
    if (strcmp(h->cand_path[q], path) == 0) return 0;
  dtParam hp;
  if (!h->model || dt_param_find(h->model, path, &hp, NULL)) return 0;
  double v = dt_param_get(h->model, &hp);
  if (!isfinite(v) || v == 0) return 0;
  dtFitParam p;
  if (dt_fit_param_init(&p, path, v, NULL, NULL, NULL)) return 0;
  snprintf(h->cand_path[h->ncand++], sizeof h->cand_path[0], "%s", path);
  return 1;
}

/* Candidates: screening's recalibrations, offsets (constant loads), the
damping of the elements next to the effect. */
static void candidates(const Diag *D, dtHypothesis *h) {
  h->ncand = 0;
  int *ord = malloc((size_t)D->nhyp * sizeof *ord + 1), n = 0;
  for (int k = 0; ord && k < D->nhyp; k++)
    if (D->hyp[k].effect == DT_FX_RECALIBRATE && D->hyp[k].score > 0) ord[n++] = k;
  for (int a = 0; a < n; a++)
    for (int b = a + 1; b < n; b++)
      if (D->hyp[ord[b]].score > D->hyp[ord[a]].score) {
        int t = ord[a];
        ord[a] = ord[b];
        ord[b] = t;
      }
  for (int a = 0, taken = 0; a < n && taken < MAX_SCREEN; a++)
    taken += add_cand(D, h, D->hyp[ord[a]].par[0].path);
  free(ord);
  const dtNode *loads = dt_node_get(D->base->root, "loads");
  for (size_t i = 0; loads && loads->kind == DT_NODE_SEQ && i < loads->n; i++) {
    const dtNode *tq = dt_node_get(loads->items[i], "torque");
    char path[64];
    if (tq && tq->kind == DT_NODE_SCALAR)
      snprintf(path, sizeof path, "loads.%zu.torque", i);
    else if (tq && tq->kind == DT_NODE_MAP && dt_node_get(tq, "mean"))
      snprintf(path, sizeof path, "loads.%zu.torque.mean", i);
    else
      continue;
    add_cand(D, h, path);
  }
  const char *at[2];
  int nat = effect_inertias(D, h, at);
  const dtNode *els = dt_node_get(D->base->root, "elements");
  for (size_t i = 0; els && els->kind == DT_NODE_MAP && i < els->n; i++) {
    int touch = 0;
    for (int k = 0; k < 2; k++) {
      const dtNode *v = dt_node_get(els->items[i], k ? "to" : "from");
      for (int q = 0; q < nat && v && v->kind == DT_NODE_SCALAR; q++) touch |= strcmp(v->str, at[q]) == 0;
    }
    char path[300];
    snprintf(path, sizeof path, "%s.c", els->keys[i]->str);
    if (touch) add_cand(D, h, path);
  }
}

/* One batch at (par, th) over the fit window: the residual r0 and the
 * forward-difference columns of the first n parameters (jac, nres x n) and of
 * the extra candidates ex (nex, columns jex); returns 0 when the centre ran. */
static int jacobian_batch(Diag *D, dtHypothesis *h, int n, const dtFitParam *par, const double *th, int nex,
                          const dtFitParam *ex, double *r0, double *jac, double *jex) {
  int nj = 1 + n + nex, rc = -1;
  long m = dt_fit_nres(D->rec, D->n_fit);
  dtSimJob *jobs = calloc((size_t)nj, sizeof *jobs);
  dtFitParam *P = malloc((size_t)nj * (size_t)(n + 1) * sizeof *P);
  double *T = malloc((size_t)nj * (size_t)(n + 1) * sizeof *T);
  double *y = malloc((size_t)nj * (size_t)D->n_fit * (size_t)D->nch * sizeof *y);
  double *r = malloc((size_t)m * sizeof *r);
  if (!jobs || !P || !T || !y || !r) goto done;
  for (int k = 0; k < nj; k++) {
    dtFitParam *pk = P + (size_t)k * (size_t)(n + 1);
    double *tk = T + (size_t)k * (size_t)(n + 1);
    memcpy(pk, par, (size_t)n * sizeof *pk);
    memcpy(tk, th, (size_t)n * sizeof *tk);
    int np = n;
    if (k >= 1 && k <= n) {
      const dtFitParam *p = &par[k - 1];
      tk[k - 1] = dt_fit_to_physical(p, dt_fit_to_internal(p, th[k - 1]) + FD_STEP);
    } else if (k > n) {
      const dtFitParam *p = &ex[k - 1 - n];
      pk[n] = *p;
      tk[n] = dt_fit_to_physical(p, dt_fit_to_internal(p, p->start) + FD_STEP);
      np = n + 1;
    }
    jobs[k] = (dtSimJob){.model = h->model,
                         .np = np,
                         .par = pk,
                         .theta = tk,
                         .rec = D->rec,
                         .nrows = D->n_fit,
                         .rtol = dt_diag_ident_rtol(h->model),
                         .yhat = y + (size_t)k * (size_t)D->n_fit * (size_t)D->nch};
  }
  dt_sim_pool_run(D->pool, jobs, nj, D->o.nthreads);
  h->nsim_post += nj;
  D->nsim_total += nj;
  if (jobs[0].rc) goto done;
  dt_fit_chi2(D->rec, jobs[0].yhat, 0, D->n_fit, r0, NULL);
  for (int k = 1; k < nj; k++) {
    double *col = k <= n ? jac + (size_t)(k - 1) * (size_t)m : jex + (size_t)(k - 1 - n) * (size_t)m;
    if (jobs[k].rc) {
      memset(col, 0, (size_t)m * sizeof *col);
      continue;
    }
    dt_fit_chi2(D->rec, jobs[k].yhat, 0, D->n_fit, r, NULL);
    for (long i = 0; i < m; i++) col[i] = (r[i] - r0[i]) / FD_STEP;
  }
  rc = 0;
done:
  free(jobs);
  free(P);
  free(T);
  free(y);
  free(r);
  return rc;
}

/* Score test: the chi2 drop predicted for freeing candidate column c (the
 * columns J, n of them, re-optimised: c projected off their span), and c's
 * largest |correlation| with them. */
static double score_drop(const double *J, int n, long m, const double *c, const double *r0, double *corr) {
  double H[(DT_HYP_MAXP + 16) * (DT_HYP_MAXP + 16)], g[DT_HYP_MAXP + 16],
      hinv[(DT_HYP_MAXP + 16) * (DT_HYP_MAXP + 16)];
  double *cp = malloc((size_t)m * sizeof *cp);
  *corr = NAN;
  if (!cp || n > 16) {
    free(cp);
    return NAN;
  }
  memcpy(cp, c, (size_t)m * sizeof *cp);
  if (n > 0 && dt_fit_normal_pinv(n, J, m, hinv) >= 0) {
    for (int a = 0; a < n; a++) {
      double s = 0;
      for (long i = 0; i < m; i++) s += J[(size_t)a * (size_t)m + (size_t)i] * c[i];
      g[a] = s;
    }
    for (int a = 0; a < n; a++) {
      double w = 0;
      for (int b = 0; b < n; b++) w += hinv[a * n + b] * g[b];
      for (long i = 0; i < m; i++) cp[i] -= w * J[(size_t)a * (size_t)m + (size_t)i];
    }
    /* correlation of the candidate's estimate with each effect parameter's */
    double cc = 0, best = 0;
    for (long i = 0; i < m; i++) cc += c[i] * c[i];
    for (int a = 0; a < n; a++) {
      H[0] = 0;
      for (long i = 0; i < m; i++)
        H[0] += J[(size_t)a * (size_t)m + (size_t)i] * J[(size_t)a * (size_t)m + (size_t)i];
      if (H[0] > 0 && cc > 0) best = fmax(best, fabs(g[a]) / sqrt(H[0] * cc));
    }
    *corr = best;
  }
  double num = 0, den = 0;
  for (long i = 0; i < m; i++) {
    num += cp[i] * r0[i];
    den += cp[i] * cp[i];
  }
  free(cp);
  return den > 0 ? num * num / den : 0;
}

/* Joint fit of par (n: effect, sel nominal, user-free) from th; 0 and res. */
static int joint_fit(Diag *D, dtHypothesis *h, int n, dtFitParam *par, const double *th, dtFitResult *res) {
  for (int a = 0; a < n; a++) {
    par[a].start = th[a];
    if (par[a].tr == DT_TR_LOG || par[a].tr == DT_TR_ANGLE) par[a].ref = th[a];
  }
  dtFitOptions fo = {.i1 = D->n_fit,
                     .nthreads = 1,
                     .max_fev = 12,
                     .fd_step = FD_STEP,
                     .ftol = 3e-5,
                     .xtol = 1e-4,
                     .rtol = dt_diag_ident_rtol(h->model),
                     .pool = D->pool};
  dtError err;
  dt_error_clear(&err);
  int rc = dt_fit_run(h->model, D->rec, n, par, &fo, res, &err);
  h->nsim_post += res->nsim;
  D->nsim_total += res->nsim;
  return rc;
}

/* The joint fit of the effect with the selected candidates ex[sel[0..nsel)),
 * kept or not (see the top); r0 and jac are work arrays (nres, nres x
 * (n + DT_HYP_MAXR)). */
static void joint(Diag *D, dtHypothesis *h, int n, const dtFitParam *par, const double *th,
                  const dtFitParam *ex, int *sel, int nsel, double chi2_eff, long m, double *r0,
                  double *jac) {
  dtFitResult res = {0};
  dtFitUncert u = {0};
  /* effect, selected nominal, user-free: the order of dt_diag_all_params */
  for (int pass = 0; pass < 2 && nsel > 0; pass++) {
    dtFitParam pj[DT_HYP_MAXP + DT_HYP_MAXR + 16];
    double tj[DT_HYP_MAXP + DT_HYP_MAXR + 16];
    int nj = 0;
    if (n + nsel > DT_HYP_MAXP + 16) goto out;
    for (int a = 0; a < h->np; a++, nj++) {
      pj[nj] = par[a];
      tj[nj] = th[a];
    }
    for (int k = 0; k < nsel; k++, nj++) {
      pj[nj] = ex[sel[k]];
      tj[nj] = ex[sel[k]].start;
    }
    for (int a = h->np; a < n; a++, nj++) {
      pj[nj] = par[a];
      tj[nj] = th[a];
    }
    dt_fit_result_free(&res);
    if (joint_fit(D, h, nj, pj, tj, &res)) goto out;
    h->refit_tried = 1;
    h->refit_dbic = (chi2_eff - res.chi2) - nsel * log((double)m);
    if (!(h->refit_dbic > 0)) goto out;
    /* determined: the honest standard error at the joint optimum */
    if (jacobian_batch(D, h, nj, pj, res.theta, 0, NULL, r0, jac, NULL)) goto out;
    dt_fit_uncert_free(&u);
    if (dt_fit_uncertainty(D->rec, 0, D->n_fit, r0, jac, m, nj, pj, res.theta, res.chi2,
                           nj + dt_fit_noffset(D->rec), &u))
      goto out;
    /* each kept parameter is determined (honest standard error below half
     * its value) and pays its own BIC cost: moving it back to the nominal
     * value would raise chi2 by more than ln N (Wald, at the noise level) */
    int keep[DT_HYP_MAXC], nkeep = 0;
    for (int k = 0; k < nsel; k++) {
      int a = h->np + k;
      double se = u.se_white[a] * sqrt(u.factor[a]);
      double z = (dt_fit_to_internal(&pj[a], res.theta[a]) - dt_fit_to_internal(&pj[a], ex[sel[k]].start)) /
                 (u.se_white[a] / fabs(dt_fit_dtheta_dx(&pj[a], dt_fit_to_internal(&pj[a], res.theta[a]))));
      keep[nkeep] = sel[k];
      nkeep += isfinite(se) && se < 0.5 * fabs(res.theta[a]) && z * z > log((double)m);
    }
    if (nkeep < nsel) {
      /* refit with the determined ones only */
      memcpy(sel, keep, (size_t)nkeep * sizeof *sel);
      nsel = nkeep;
      continue;
    }
    /* held out: the joint fit must not do worse than the effect alone */
    double *old_y = h->yhat_full, *old_n = h->nrmse_after, *old_v = h->nrmse_val, old_d = h->dchi2_val;
    int old_valid = h->validated;
    h->yhat_full = h->nrmse_after = h->nrmse_val = NULL;
    dt_diag_evaluate(D, h, nj, pj, res.theta, D->n_fit == D->n ? res.yhat : NULL);
    h->nsim_post += 2;
    h->refit_dheld = h->dchi2_val - old_d;
    if (!h->yhat_full || !(h->refit_dheld > -2.0 * nsel)) {
      free(h->yhat_full);
      free(h->nrmse_after);
      free(h->nrmse_val);
      h->yhat_full = old_y;
      h->nrmse_after = old_n;
      h->nrmse_val = old_v;
      h->dchi2_val = old_d;
      h->validated = old_valid;
      goto out;
    }
    free(old_y);
    free(old_n);
    free(old_v);
    /* kept: the effect's new values, the nominal ones moved, the Jacobian there */
    for (int a = 0; a < h->np; a++) h->theta[a] = res.theta[a];
    h->nrefit = nsel;
    for (int k = 0; k < nsel; k++) {
      h->refit_par[k] = ex[sel[k]];
      h->refit_from[k] = ex[sel[k]].start;
      h->refit_to[k] = res.theta[h->np + k];
    }
    for (int a = 0; a < D->nfree && h->free_theta; a++) h->free_theta[a] = res.theta[h->np + nsel + a];
    h->chi2_fit = res.chi2;
    h->nall = nj;
    free(h->jac);
    h->jac = malloc((size_t)m * (size_t)nj * sizeof *h->jac);
    if (h->jac) memcpy(h->jac, jac, (size_t)m * (size_t)nj * sizeof *jac);
    memcpy(h->r0, r0, (size_t)m * sizeof *r0);
    LOG(D, "joint refit kept %d nominal parameter(s): BIC -%.1f, held-out chi2 %+.1f\n", nsel, h->refit_dbic,
        -h->refit_dheld);
    break;
  }
out:
  dt_fit_result_free(&res);
  dt_fit_uncert_free(&u);
}

void dt_diag_refit(Diag *D) {
  if (D->verdict < 0) return;
  dtHypothesis *h = &D->hyp[D->verdict];
  double c0 = dt_diag_cpu(), t0 = dt_diag_now();
  h->refit_dbic = h->refit_dheld = NAN;
  memcpy(h->theta_effect_only, h->theta, sizeof h->theta);
  if (!h->fitted || !h->model) return;
  candidates(D, h);
  const int n = h->np + D->nfree, nc = h->ncand, nmax = n + DT_HYP_MAXR;
  const long m = dt_fit_nres(D->rec, D->n_fit);
  dtFitParam *par = calloc((size_t)nmax, sizeof *par), *ex = calloc((size_t)nc + 1, sizeof *ex);
  double *th = calloc((size_t)nmax, sizeof *th), *r0 = malloc((size_t)m * sizeof *r0);
  double *jac = malloc((size_t)m * (size_t)nmax * sizeof *jac),
         *jex = malloc((size_t)m * (size_t)(nc + 1) * sizeof *jex);
  if (!par || !ex || !th || !r0 || !jac || !jex) goto done;
  dt_diag_all_params(D, h, par, th);
  for (int q = 0; q < nc; q++) {
    dtParam hp;
    dt_param_find(h->model, h->cand_path[q], &hp, NULL);
    dt_fit_param_init(&ex[q], h->cand_path[q], dt_param_get(h->model, &hp), NULL, NULL, NULL);
  }
  if (jacobian_batch(D, h, n, par, th, nc, ex, r0, jac, jex)) goto done;
  /* the verdict's own Jacobian is the profiles' start whatever follows */
  h->nall = n;
  h->nres = m;
  free(h->jac);
  free(h->r0);
  h->jac = malloc((size_t)m * (size_t)n * sizeof *h->jac);
  h->r0 = malloc((size_t)m * sizeof *h->r0);
  if (!h->jac || !h->r0) goto done;
  memcpy(h->jac, jac, (size_t)m * (size_t)n * sizeof *jac);
  memcpy(h->r0, r0, (size_t)m * sizeof *r0);
  double chi2_eff = 0; /* the effect alone, at the identification's tolerance */
  for (long i = 0; i < m; i++) chi2_eff += r0[i] * r0[i];
  /* freeing a candidate must be predicted to pay its BIC cost ln N; the
   * best DT_HYP_MAXR by predicted drop */
  int sel[DT_HYP_MAXC], nsel = 0;
  for (int q = 0; q < nc; q++) {
    h->cand_drop[q] = score_drop(jac, n, m, jex + (size_t)q * (size_t)m, r0, &h->cand_corr[q]);
    if (!(h->cand_drop[q] > log((double)m))) continue;
    sel[nsel++] = q;
    for (int k = nsel - 1; k > 0 && h->cand_drop[sel[k]] > h->cand_drop[sel[k - 1]]; k--) {
      int t = sel[k];
      sel[k] = sel[k - 1];
      sel[k - 1] = t;
    }
  }
  if (nsel > DT_HYP_MAXR) nsel = DT_HYP_MAXR;
  if (nsel == 0) goto done;
  LOG(D, "joint refit of %s with %d nominal parameter(s)\n", h->label, nsel);
  joint(D, h, n, par, th, ex, sel, nsel, chi2_eff, m, r0, jac);
done:
  free(par);
  free(ex);
  free(th);
  free(r0);
  free(jac);
  free(jex);
  h->cpu_post += dt_diag_cpu() - c0;
  h->wall_post += dt_diag_now() - t0;
}
