/* dtsim diagnose: screening of the candidates (a score test on the first
 * 20 % of the fit window, see dt_diagnose.h step 4). */
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dt_diag_internal.h"

/* Priority of an effect class when the time budget does not allow every probe. */
static int effect_priority(const dtHypothesis *h) {
  switch (h->effect) {
    case DT_FX_SPLINE_CLEARANCE:
    case DT_FX_COMPLIANCE:
    case DT_FX_MESH_BACKLASH:
    case DT_FX_MESH_STIFFNESS: return 0;
    case DT_FX_HARMONIC: return 1;
    case DT_FX_RECALIBRATE:
      /* an inertia's J last: usually known better than damping or stiffness */
      if (strcmp(h->key[0], "J") == 0) return 4;
      return strcmp(h->key[0], "c") == 0 || strcmp(h->key[0], "torque") == 0 ? 1 : 2;
    case DT_FX_FRICTION: return strstr(h->label, "to ground") ? 1 : 3;
    default: return 4;
  }
}

/* Mark in keep the candidates screened, in priority order while their
 * probes (t_sim CPU seconds each) fit in allow; a note on the others.
 * Returns the number of probe simulations. */
static int select_probes(Diag *D, int *keep, double t_sim, double allow) {
  int nj = 0;
  double cost = 0;
  for (int pr = 0; pr <= 5; pr++)
    for (int k = 0; k < D->nhyp; k++) {
      dtHypothesis *h = &D->hyp[k];
      if (effect_priority(h) != pr) continue;
      double c = h->nprobe * t_sim;
      if (cost + c <= allow || cost == 0) {
        keep[k] = 1;
        cost += c;
        nj += h->nprobe;
      } else {
        snprintf(h->note, sizeof h->note, "not screened: time budget");
      }
    }
  return nj;
}

/* Score h from the probes that ran (ok[p]): dv[p] the change of the
 * weighted residual a probe made (m values), r0 the nominal residual.  The
 * score is the chi2 reduction the change promises (probe_mode 0: the best
 * probe alone, its linear extrapolation trusted to twice the probe; 1: the
 * probes jointly), beta the step, chsens the per-channel sensitivity. */
static void score_hypothesis(const Diag *D, dtHypothesis *h, const int *ok, double *const *dv,
                             const double *r0, long m) {
  double G[DT_HYP_MAXPROBE][DT_HYP_MAXPROBE] = {{0}}, b[DT_HYP_MAXPROBE] = {0};
  h->direct_best = -HUGE_VAL;
  h->direct_probe = -1;
  for (int p = 0; p < h->nprobe; p++) {
    if (!ok[p]) continue;
    for (long i = 0; i < m; i++) b[p] += dv[p][i] * r0[i];
    for (int q = 0; q <= p; q++) {
      if (!ok[q]) continue;
      double s = 0;
      for (long i = 0; i < m; i++) s += dv[p][i] * dv[q][i];
      G[p][q] = G[q][p] = s;
    }
  }
  for (int p = 0; p < h->nprobe; p++) {
    double direct = -(2 * b[p] + G[p][p]);
    h->direct[p] = ok[p] ? direct : NAN;
    if (ok[p] && direct > h->direct_best) {
      h->direct_best = direct;
      h->direct_probe = p;
    }
  }
  int best = -1;
  if (h->probe_mode == 0) {
    double bs = 0;
    for (int p = 0; p < h->nprobe; p++) {
      if (!ok[p] || !(G[p][p] > 0)) continue;
      double beta = -b[p] / G[p][p], lin = b[p] * b[p] / G[p][p];
      /* the reduction the probe itself achieved, and the linear
       * extrapolation, trusted up to twice the probe */
      double direct = -(2 * b[p] + G[p][p]);
      h->beta[p] = beta;
      double s = direct;
      if (beta > 0)
        s = fmax(direct, lin * fmin(1.0, 2.0 / beta));
      else if (direct <= 0)
        continue; /* the change would have to go the impossible way */
      if (beta <= 0) h->beta[p] = 1.0;
      if (s > bs) {
        bs = s;
        best = p;
      }
    }
    h->score = bs;
    h->best_probe = best >= 0 ? best : 0;
  } else {
    /* joint: solve G beta = -b on the probes that ran (2x2 or 1x1) */
    int idx[DT_HYP_MAXPROBE], nk = 0;
    for (int p = 0; p < h->nprobe; p++)
      if (ok[p] && G[p][p] > 0) idx[nk++] = p;
    for (int p = 0; p < DT_HYP_MAXPROBE; p++) h->beta[p] = 0;
    if (nk == 1) {
      int p = idx[0];
      h->beta[p] = -b[p] / G[p][p];
      h->score = b[p] * b[p] / G[p][p];
    } else if (nk >= 2) {
      int p = idx[0], q = idx[1];
      double det = G[p][p] * G[q][q] - G[p][q] * G[p][q];
      if (det > 1e-12 * G[p][p] * G[q][q]) {
        h->beta[p] = -(G[q][q] * b[p] - G[p][q] * b[q]) / det;
        h->beta[q] = -(G[p][p] * b[q] - G[p][q] * b[p]) / det;
        h->score = -(h->beta[p] * b[p] + h->beta[q] * b[q]);
      } else {
        h->beta[p] = -b[p] / G[p][p];
        h->score = b[p] * b[p] / G[p][p];
      }
    }
    for (int k = 0; k < nk; k++) h->score = fmax(h->score, -(2 * b[idx[k]] + G[idx[k]][idx[k]]));
    best = nk > 0 ? idx[0] : -1;
    h->best_probe = best >= 0 ? best : 0;
  }
  /* sensitivity of each channel to this change (chi2 units) */
  if (best >= 0) {
    double scale = h->probe_mode == 0 ? h->beta[best] : 1.0;
    for (int c = 0; c < D->nch; c++) {
      double s = 0;
      for (long i = 0; i < D->n_s; i++) {
        double v = 0;
        if (h->probe_mode == 0)
          v = scale * dv[best][(size_t)c * (size_t)D->n_s + (size_t)i];
        else
          for (int p = 0; p < h->nprobe; p++)
            if (ok[p]) v += h->beta[p] * dv[p][(size_t)c * (size_t)D->n_s + (size_t)i];
        s += v * v;
      }
      if (h->chsens) h->chsens[c] = s;
    }
  }
}

int dt_diag_screen(Diag *D, dtError *err) {
  double t0 = dt_diag_now(), c0 = dt_diag_cpu();
  int nj = 0;
  double t_sim = dt_diag_sim_cost(D, D->rec->t[D->n_s - 1]);
  double allow = 0.3 * D->o.budget_s * D->o.nthreads; /* CPU seconds for probes */
  /* keep candidates in priority order while the probes fit in the budget */
  int *keep = calloc((size_t)D->nhyp + 1, sizeof *keep);
  if (!keep) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  nj = select_probes(D, keep, t_sim, allow);
  dtSimJob *jobs = calloc((size_t)nj + 1, sizeof *jobs);
  int *owner = calloc((size_t)nj + 1, sizeof *owner), *pidx = calloc((size_t)nj + 1, sizeof *pidx);
  double **yh = calloc((size_t)nj + 1, sizeof *yh);
  if (!jobs || !owner || !pidx || !yh) {
    free(keep);
    free(jobs);
    free(owner);
    free(pidx);
    free(yh);
    return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  }
  int j = 0;
  for (int k = 0; k < D->nhyp; k++) {
    if (!keep[k]) continue;
    dtHypothesis *h = &D->hyp[k];
    for (int p = 0; p < h->nprobe; p++) {
      yh[j] = malloc((size_t)D->n_s * (size_t)D->nch * sizeof **yh);
      /* user-free parameters at their fitted values are in the base tree already */
      jobs[j] = (dtSimJob){.model = h->model,
                           .np = h->np,
                           .par = h->par,
                           .theta = h->probe[p],
                           .rec = D->rec,
                           .nrows = D->n_s,
                           .yhat = yh[j]};
      if (!yh[j]) jobs[j].rec = NULL;
      owner[j] = k;
      pidx[j] = p;
      j++;
    }
  }
  LOG(D, "screening %d candidates with %d probe simulations (%.2f s each)\n", D->nhyp, nj, t_sim);
  dt_sim_pool_run(D->pool, jobs, nj, D->o.nthreads);
  D->nsim_screen = nj;
  D->nsim_total += nj;
  long m = dt_fit_nres(D->rec, D->n_s);
  double *r0 = malloc((size_t)m * sizeof *r0), *rk = malloc((size_t)m * sizeof *rk);
  double *dv[DT_HYP_MAXPROBE];
  for (int p = 0; p < DT_HYP_MAXPROBE; p++) dv[p] = malloc((size_t)m * sizeof *dv[p]);
  int rc = 0;
  if (!r0 || !rk || !dv[0] || !dv[1] || !dv[2]) {
    rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
    goto done;
  }
  dt_fit_chi2(D->rec, D->yhat_nom, 0, D->n_s, r0, NULL);
  double share = (dt_diag_now() - t0) / (nj > 0 ? nj : 1);
  for (int k = 0; k < D->nhyp; k++) {
    dtHypothesis *h = &D->hyp[k];
    h->score = 0;
    h->chsens = calloc((size_t)D->nch, sizeof *h->chsens);
    if (!keep[k]) continue;
    int ok[DT_HYP_MAXPROBE] = {0};
    for (int q = 0; q < nj; q++) {
      if (owner[q] != k) continue;
      int p = pidx[q];
      h->nsim++;
      h->wall += share;
      if (jobs[q].rc || !yh[q]) continue;
      dt_fit_chi2(D->rec, yh[q], 0, D->n_s, rk, NULL);
      for (long i = 0; i < m; i++) dv[p][i] = rk[i] - r0[i];
      ok[p] = 1;
    }
    score_hypothesis(D, h, ok, dv, r0, m);
    if (!(h->score > 0)) h->score = 0;
    dt_diag_hyp_init(h);
  }
done:
  for (int q = 0; q < nj; q++) free(yh[q]);
  free(yh);
  free(jobs);
  free(owner);
  free(pidx);
  free(keep);
  free(r0);
  free(rk);
  for (int p = 0; p < DT_HYP_MAXPROBE; p++) free(dv[p]);
  D->wall_screen = dt_diag_now() - t0;
  D->cpu_screen = dt_diag_cpu() - c0;
  return rc;
}
