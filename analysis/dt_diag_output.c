/* dtsim diagnose: outputs: the JSON contract, the summary table and the
 * augmented model (see dt_diagnose.h step 7). */
#include <cjson/cJSON.h>
#include <limits.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../core/dt_file_write.h"
#include "dt_diag_internal.h"

static void json_channels(cJSON *obj, const char *key, const dtRecording *r, const double *v) {
  cJSON *o = cJSON_AddObjectToObject(obj, key);
  for (int c = 0; c < r->nch; c++) {
    if (v && isfinite(v[c]))
      cJSON_AddNumberToObject(o, r->name[c], v[c]);
    else
      cJSON_AddNullToObject(o, r->name[c]);
  }
}

static void add_num(cJSON *o, const char *k, double v) {
  if (isfinite(v))
    cJSON_AddNumberToObject(o, k, v);
  else
    cJSON_AddNullToObject(o, k);
}

static cJSON *pair(double lo, double hi) {
  cJSON *a = cJSON_CreateArray();
  cJSON_AddItemToArray(a, isfinite(lo) ? cJSON_CreateNumber(lo) : cJSON_CreateNull());
  cJSON_AddItemToArray(a, isfinite(hi) ? cJSON_CreateNumber(hi) : cJSON_CreateNull());
  return a;
}

/* The verdict's determination (the -/+ 10 % screening of the effect's
 * parameters and, per parameter, the profile interval), its combinations,
 * joint refit and honest uncertainty. */
static void json_determination(const Diag *D, const dtHypothesis *h, cJSON *o) {
  cJSON *dt = cJSON_AddObjectToObject(o, "determination");
  int n = h->prof_done ? h->nall : h->np;
  for (int k = 0; k < n; k++) {
    const dtFitParam *par = k < h->np               ? &h->par[k]
                            : k < h->np + h->nrefit ? &h->refit_par[k - h->np]
                                                    : &D->freep[k - h->np - h->nrefit];
    cJSON *e = cJSON_AddObjectToObject(dt, k < h->np ? h->key[k] : par->path);
    if (k < h->np && h->det_done) {
      add_num(e, "step", h->par[k].tr == DT_TR_ANGLE ? DET_ANGLE : DET_REL);
      cJSON_AddStringToObject(e, "step_kind", h->par[k].tr == DT_TR_ANGLE ? "absolute (rad)" : "relative");
      add_num(e, "dchi2_down", h->det[k][0]);
      add_num(e, "dchi2_up", h->det[k][1]);
      cJSON_AddBoolToObject(e, "determined_screening", dt_diag_screen_determined(h, k));
    }
    const dtProfile *p = h->prof_done ? dt_profile_of(&h->prof, k) : NULL;
    cJSON_AddBoolToObject(e, "determined", p ? p->determined : dt_diag_screen_determined(h, k));
    if (!p) {
      cJSON_AddStringToObject(e, "method", "screening");
      continue;
    }
    double ks = k < h->np ? h->kscale[k] : 1.0;
    cJSON_AddItemToObject(e, "interval", pair(ks * p->lo, ks * p->hi));
    cJSON_AddStringToObject(e, "method", "profile");
    add_num(e, "value",
            k < h->np ? dt_diag_reported(h, k) : dt_fit_report_value(par, h->refit_to[k - h->np]));
    add_num(e, "threshold", p->threshold);
    if (h->unc.factor) {
      add_num(e, "factor", h->unc.factor[k]);
      cJSON_AddStringToObject(e, "uncertainty_method", dt_fit_uncert_method(&h->unc, k));
    }
    cJSON_AddItemToObject(e, "range", pair(p->range_lo, p->range_hi));
    cJSON_AddBoolToObject(e, "open_below", p->lo_open);
    cJSON_AddBoolToObject(e, "open_above", p->hi_open);
    cJSON_AddBoolToObject(e, "stopped_below", p->lo_cut);
    cJSON_AddBoolToObject(e, "stopped_above", p->hi_cut);
    cJSON_AddNumberToObject(e, "simulations", (double)p->nevals);
    cJSON *pts = cJSON_AddArrayToObject(e, "points");
    for (int i = 0; i < p->npt; i++) {
      cJSON *q = cJSON_CreateArray();
      cJSON_AddItemToArray(q, cJSON_CreateNumber(p->value[i] * ks));
      cJSON_AddItemToArray(q, cJSON_CreateNumber(p->chi2[i] - h->prof.chi2_min));
      cJSON_AddItemToArray(pts, q);
    }
  }
  cJSON *cb = cJSON_AddArrayToObject(o, "combinations");
  for (int q = 0; q < h->ncb; q++) {
    cJSON *c = cJSON_CreateObject();
    cJSON_AddStringToObject(c, "expr", h->cb[q].expr);
    add_num(c, "value", h->cb[q].value);
    cJSON_AddItemToObject(c, "interval", pair(h->cb[q].lo, h->cb[q].hi));
    cJSON_AddStringToObject(c, "unit", h->cb[q].unit);
    cJSON_AddBoolToObject(c, "confirmed_by_profile", h->cb[q].confirmed);
    cJSON_AddItemToArray(cb, c);
  }
  cJSON *rf = cJSON_AddObjectToObject(o, "refit");
  for (int k = 0; k < h->nrefit; k++) {
    cJSON *e = cJSON_AddObjectToObject(rf, h->refit_par[k].path);
    add_num(e, "from", h->refit_from[k]);
    add_num(e, "to", h->refit_to[k]);
  }
  cJSON *rc = cJSON_AddObjectToObject(o, "refit_candidates");
  for (int q = 0; q < h->ncand; q++) {
    cJSON *e = cJSON_AddObjectToObject(rc, h->cand_path[q]);
    add_num(e, "predicted_dchi2", h->cand_drop[q]);
    add_num(e, "sensitivity_correlation", h->cand_corr[q]);
  }
  cJSON_AddBoolToObject(o, "refit_tried", h->refit_tried);
  if (h->refit_tried) {
    add_num(o, "refit_bic_drop", h->refit_dbic);
    add_num(o, "refit_heldout_dchi2", h->refit_dheld);
  }
  if (h->unc.factor) {
    cJSON *u = cJSON_AddObjectToObject(o, "uncertainty");
    add_num(u, "chi2_per_dof", h->unc.s2);
    add_num(u, "chi2_per_dof_allowed", h->unc.s2_allowed);
    cJSON_AddBoolToObject(u, "scaled_by_chi2_per_dof", h->unc.s2_used);
    add_num(u, "largest_autocorrelation_factor", h->unc.tau_max);
    cJSON_AddNumberToObject(u, "newey_west_lags", (double)h->unc.lags);
  }
  cJSON_AddNumberToObject(o, "identification_simulations", (double)h->nsim_post);
  add_num(o, "identification_cpu_s", h->cpu_post);
  add_num(o, "identification_wall_s", h->wall_post);
}

/* "fit_before" and "residual_test": the nominal model against the record. */
static void json_before(cJSON *j, const Diag *D) {
  const dtRecording *r = D->rec;
  cJSON *fb = cJSON_AddObjectToObject(j, "fit_before");
  json_channels(fb, "nrmse", r, D->nrmse_nom);
  add_num(fb, "loglik", dt_fit_loglik(r, 0, D->n, D->chi2_full_nom));
  add_num(fb, "loglik_fit_window", dt_fit_loglik(r, 0, D->n_fit, D->chi2_fit_nom));
  int noff = dt_fit_noffset(r), k0 = noff + D->nfree;
  add_num(fb, "bic", k0 * log((double)D->n * r->nch) - 2 * dt_fit_loglik(r, 0, D->n, D->chi2_full_nom));
  cJSON *rt = cJSON_AddObjectToObject(j, "residual_test");
  cJSON_AddBoolToObject(rt, "noise_only", D->noise_only);
  cJSON *rc = cJSON_AddObjectToObject(rt, "channels");
  for (int c = 0; c < r->nch && D->ct; c++) {
    cJSON *o = cJSON_AddObjectToObject(rc, r->name[c]);
    add_num(o, "level", D->ct[c].level);
    add_num(o, "ljung_box_p", D->ct[c].lb_p);
    add_num(o, "lag1_autocorrelation", D->ct[c].lag1);
    if (r->tau[c] > 0 && isfinite(r->tau[c])) add_num(o, "dc_z", D->ct[c].dcz);
  }
}

/* "hypotheses": every fitted one in the order of its score. */
static void json_hypotheses(cJSON *j, const Diag *D) {
  const dtRecording *r = D->rec;
  cJSON *hs = cJSON_AddArrayToObject(j, "hypotheses");
  for (int a = 0; a < D->nhyp && D->order; a++) {
    const dtHypothesis *h = &D->hyp[D->order[a]];
    if (!h->fitted) continue;
    cJSON *o = cJSON_CreateObject();
    cJSON_AddStringToObject(o, "element", h->element);
    cJSON_AddStringToObject(o, "effect", dt_effect_name(h->effect));
    cJSON *p = cJSON_AddObjectToObject(o, "params");
    for (int k = 0; k < h->np; k++) add_num(p, h->key[k], dt_diag_reported(h, k));
    json_channels(o, "nrmse_after", r, h->nrmse_after);
    add_num(o, "bic_gain", h->bic_gain);
    cJSON_AddBoolToObject(o, "validated", h->validated);
    cJSON_AddBoolToObject(o, "accepted", h->accepted);
    cJSON_AddStringToObject(o, "label", h->label);
    cJSON *fp = cJSON_AddObjectToObject(o, "fitted_paths");
    for (int k = 0; k < h->np; k++) add_num(fp, h->par[k].path, dt_fit_report_value(&h->par[k], h->theta[k]));
    add_num(o, "heldout_dchi2", h->dchi2_val);
    if (h->nrmse_val) json_channels(o, "nrmse_heldout", D->val ? D->val : r, h->nrmse_val);
    add_num(o, "screening_score", h->score);
    add_num(o, "refined_score", h->score2);
    cJSON_AddNumberToObject(o, "simulations", (double)h->nsim);
    cJSON_AddNumberToObject(o, "grid_simulations", (double)h->nsim_grid);
    cJSON_AddNumberToObject(o, "lm_simulations", (double)h->nsim_lm);
    cJSON_AddNumberToObject(o, "lm_evaluations", h->lm_nfev);
    cJSON_AddNumberToObject(o, "lm_jacobians", h->lm_njev);
    add_num(o, "wall_s", h->wall);
    for (int k = 0; k < h->nrefit; k++)
      add_num(fp, h->refit_par[k].path, dt_fit_report_value(&h->refit_par[k], h->refit_to[k]));
    if (h->det_done || h->prof_done) json_determination(D, h, o);
    cJSON_AddItemToArray(hs, o);
  }
}

/* "localisation": where and when the residual is (time windows, spectral peaks, contact states, network). */
static void json_localisation(cJSON *j, const Diag *D) {
  const dtRecording *r = D->rec;
  /* localisation evidence */
  cJSON *lo = cJSON_AddObjectToObject(j, "localisation");
  cJSON *tw = cJSON_AddArrayToObject(lo, "time");
  for (int w = 0; w < D->nwin; w++) {
    cJSON *o = cJSON_CreateObject();
    long a = D->n * w / D->nwin, b = D->n * (w + 1) / D->nwin;
    add_num(o, "t0", r->t[a]);
    add_num(o, "t1", r->t[b - 1]);
    add_num(o, "rms_over_sigma", D->win_ratio[w]);
    add_num(o, "rms_over_sigma_after", D->win_after[w]);
    cJSON_AddItemToArray(tw, o);
  }
  cJSON *fq = cJSON_AddArrayToObject(lo, "frequency");
  for (int q = 0; q < D->npeak; q++) {
    cJSON *o = cJSON_CreateObject();
    add_num(o, "freq", D->peaks[q].f);
    add_num(o, "power_over_noise", D->peaks[q].power);
    cJSON_AddStringToObject(o, "match", D->peaks[q].match);
    cJSON_AddItemToArray(fq, o);
  }
  cJSON *st = cJSON_AddArrayToObject(lo, "state");
  for (int s = 0; s < D->nsev; s++) {
    cJSON *o = cJSON_CreateObject();
    cJSON_AddStringToObject(o, "element", D->sev[s].element);
    cJSON_AddNumberToObject(o, "torque_reversals", D->sev[s].ntrev);
    add_num(o, "residual_after_torque_reversals", D->sev[s].trev);
    cJSON_AddNumberToObject(o, "relative_speed_reversals", D->sev[s].nwrev);
    add_num(o, "residual_after_speed_reversals", D->sev[s].wrev);
    add_num(o, "residual_vs_mesh_angle", D->sev[s].mesh_r2);
    cJSON_AddItemToArray(st, o);
  }
  /* network: best screening score per element and its per-channel sensitivity */
  cJSON *nw = cJSON_AddArrayToObject(lo, "network");
  char(*seen)[128] = calloc((size_t)D->nhyp + 1, sizeof *seen);
  int nseen = 0;
  for (int pass = 0; seen && pass < D->nhyp; pass++) {
    int best = -1;
    for (int k = 0; k < D->nhyp; k++) {
      int dup = 0;
      for (int s = 0; s < nseen; s++)
        if (strcmp(seen[s], D->hyp[k].element) == 0) dup = 1;
      if (dup) continue;
      if (best < 0 || D->hyp[k].score > D->hyp[best].score) best = k;
    }
    if (best < 0) break;
    snprintf(seen[nseen++], 128, "%s", D->hyp[best].element);
    cJSON *o = cJSON_CreateObject();
    cJSON_AddStringToObject(o, "element", D->hyp[best].element);
    add_num(o, "score", D->hyp[best].score);
    cJSON_AddStringToObject(o, "best_effect", dt_effect_name(D->hyp[best].effect));
    json_channels(o, "channel_sensitivity", r, D->hyp[best].chsens);
    cJSON_AddItemToArray(nw, o);
  }
  free(seen);
}

/* "screening": every candidate and its score. */
static void json_screening(cJSON *j, const Diag *D) {
  cJSON *sc = cJSON_AddArrayToObject(j, "screening");
  for (int a = 0; a < D->nhyp && D->order; a++) {
    const dtHypothesis *h = &D->hyp[D->order[a]];
    cJSON *o = cJSON_CreateObject();
    cJSON_AddStringToObject(o, "effect", dt_effect_name(h->effect));
    cJSON_AddStringToObject(o, "element", h->element);
    cJSON_AddStringToObject(o, "label", h->label);
    add_num(o, "score", h->score);
    cJSON_AddBoolToObject(o, "fitted", h->fitted);
    if (h->note[0]) cJSON_AddStringToObject(o, "note", h->note);
    cJSON_AddItemToArray(sc, o);
  }
}

/* "timing" and "windows". */
static void json_timing(cJSON *j, const Diag *D) {
  const dtRecording *r = D->rec;
  cJSON *ti = cJSON_AddObjectToObject(j, "timing");
  add_num(ti, "total_s", dt_diag_now() - D->t0);
  add_num(ti, "cpu_s", dt_diag_cpu() - D->cpu0);
  add_num(ti, "nominal_cpu_s", D->cpu_nominal);
  add_num(ti, "screening_cpu_s", D->cpu_screen);
  add_num(ti, "refinement_cpu_s", D->cpu_refine);
  add_num(ti, "fits_cpu_s", D->cpu_fits);
  add_num(ti, "nominal_simulation_s", D->wall_nominal);
  add_num(ti, "screening_s", D->wall_screen);
  cJSON_AddNumberToObject(ti, "screening_simulations", (double)D->nsim_screen);
  add_num(ti, "refinement_s", D->wall_refine);
  cJSON_AddNumberToObject(ti, "refinement_simulations", (double)D->nsim_refine);
  add_num(ti, "fits_s", D->wall_fits);
  cJSON_AddNumberToObject(ti, "hypotheses_fitted", D->nfit);
  cJSON_AddNumberToObject(ti, "simulations", (double)D->nsim_total);
  cJSON *win = cJSON_AddObjectToObject(j, "windows");
  cJSON *fw = cJSON_AddArrayToObject(win, "fit");
  cJSON_AddItemToArray(fw, cJSON_CreateNumber(r->t[0]));
  cJSON_AddItemToArray(fw, cJSON_CreateNumber(r->t[D->n_fit - 1]));
  if (D->val)
    cJSON_AddStringToObject(win, "heldout", D->o.validate_path);
  else {
    cJSON *hw = cJSON_AddArrayToObject(win, "heldout");
    cJSON_AddItemToArray(hw, cJSON_CreateNumber(r->t[D->v0]));
    cJSON_AddItemToArray(hw, cJSON_CreateNumber(r->t[D->v1 - 1]));
  }
}
int dt_diag_write_json(const Diag *D, dtError *err) {
  cJSON *j = cJSON_CreateObject();
  const dtRecording *r = D->rec;
  cJSON_AddStringToObject(j, "data", D->o.data_path);
  cJSON_AddStringToObject(j, "model", D->o.model_path ? D->o.model_path : "");
  if (D->o.validate_path)
    cJSON_AddStringToObject(j, "validate", D->o.validate_path);
  else
    cJSON_AddNullToObject(j, "validate");
  json_channels(j, "noise_rms", r, r->sigma);
  json_before(j, D);
  json_hypotheses(j, D);
  cJSON *v = cJSON_AddObjectToObject(j, "verdict");
  if (D->verdict >= 0) {
    cJSON_AddStringToObject(v, "element", D->hyp[D->verdict].element);
    cJSON_AddStringToObject(v, "effect", dt_effect_name(D->hyp[D->verdict].effect));
  } else {
    cJSON_AddNullToObject(v, "element");
    cJSON_AddStringToObject(v, "effect", "none");
  }
  cJSON_AddStringToObject(j, "augmented_model", D->aug_path);
  json_localisation(j, D);
  json_screening(j, D);
  json_timing(j, D);
  char *s = cJSON_Print(j);
  cJSON_Delete(j);
  if (!s) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  int rcw = dt_file_write_line(D->o.json_path, s, err);
  free(s);
  return rcw;
}

/* The verdict: what the record determines first (profile intervals,
 * combinations), then what it does not, the joint refit, how the
 * uncertainty was made honest and the -/+ 10 % screening. */
static void print_verdict(const Diag *D, FILE *o) {
  const dtHypothesis *h = &D->hyp[D->verdict];
  fprintf(o, "\nverdict: %s at %s (BIC gain %.1f, held-out chi2 drop %.1f)\n", dt_effect_name(h->effect),
          h->element, h->bic_gain, h->dchi2_val);
  if (h->prof_done) {
    int nund = 0;
    fprintf(o, "  determined by the record (95 %% profile-likelihood intervals):\n");
    for (int k = 0; k < h->nall; k++) {
      char w[300];
      if (!dt_diag_determined(h, k)) {
        nund++;
        continue;
      }
      const char *nm = k < h->np ? h->key[k]
                                 : (k < h->np + h->nrefit ? h->refit_par[k - h->np].path
                                                          : D->freep[k - h->np - h->nrefit].path);
      double v = k < h->np ? dt_diag_reported(h, k) : (k < h->np + h->nrefit ? h->refit_to[k - h->np] : NAN);
      const dtProfile *p = dt_profile_of(&h->prof, k);
      double ks = k < h->np ? h->kscale[k] : 1.0;
      dt_diag_param_words(D, h, k, w, sizeof w);
      if (ks != 1.0 && p) snprintf(w, sizeof w, "95 %% [%.4g, %.4g]", ks * p->lo, ks * p->hi);
      fprintf(o, "    %s = %.5g: %s (%s)\n", nm, v, w, h->unc.factor ? dt_fit_uncert_method(&h->unc, k) : "");
    }
    for (int q = 0; q < h->ncb; q++)
      fprintf(o, "    %s = %.4g%s%s, 95 %% [%.4g, %.4g]%s\n", h->cb[q].expr, h->cb[q].value,
              strcmp(h->cb[q].unit, "1") ? " " : "", strcmp(h->cb[q].unit, "1") ? h->cb[q].unit : "",
              h->cb[q].lo, h->cb[q].hi, h->cb[q].confirmed ? " (constant along the profile's ridge)" : "");
    if (nund) {
      fprintf(o, "  NOT determined by the record (the value is one of those that fit equally):\n");
      for (int k = 0; k < h->nall; k++) {
        if (dt_diag_determined(h, k)) continue;
        char w[300];
        const char *nm = k < h->np ? h->key[k]
                                   : (k < h->np + h->nrefit ? h->refit_par[k - h->np].path
                                                            : D->freep[k - h->np - h->nrefit].path);
        double v =
            k < h->np ? dt_diag_reported(h, k) : (k < h->np + h->nrefit ? h->refit_to[k - h->np] : NAN);
        fprintf(o, "    %s = %.5g: %s\n", nm, v,
                dt_diag_param_words(D, h, k, w, sizeof w) ? w : "not profiled");
      }
    }
  }
  if (h->nrefit) {
    fprintf(o, "  joint refit (BIC -%.1f, held-out chi2 %+.1f):", h->refit_dbic, -h->refit_dheld);
    for (int k = 0; k < h->nrefit; k++)
      fprintf(o, "%s %s %.5g -> %.5g (%+.1f %%)", k ? "," : "", h->refit_par[k].path, h->refit_from[k],
              h->refit_to[k], 100 * (h->refit_to[k] / h->refit_from[k] - 1));
    for (int a = 0; a < h->np; a++)
      if (h->theta_effect_only[a] != h->theta[a])
        fprintf(o, "; %s %.5g alone", h->key[a],
                h->kscale[a] * dt_fit_report_value(&h->par[a], h->theta_effect_only[a]));
    fprintf(o, "\n");
  } else if (h->ncand > 0) {
    int b = 0;
    for (int q = 1; q < h->ncand; q++)
      if (h->cand_drop[q] > h->cand_drop[b]) b = q;
    fprintf(o, "  joint refit: no nominal parameter kept (%d scored; best %s, predicted chi2 drop %.1f%s)\n",
            h->ncand, h->cand_path[b], h->cand_drop[b],
            h->refit_tried ? ", not kept: BIC, held-out or not determined" : " < ln N");
  }
  if (h->unc.factor) {
    fprintf(o, "  uncertainty: chi2/(N-k) = %.4g, %s what the noise estimate allows (%.3g)", h->unc.s2,
            h->unc.s2_used ? "above" : "within", h->unc.s2_allowed);
    fprintf(o,
            h->unc.tau_max > 1 + 1e-9 ? "; residual autocorrelation: variance x %.3g at most (%ld lags)\n"
                                      : "; the residual is white\n",
            h->unc.tau_max, h->unc.lags);
  }
  for (int k = 0; k < h->np && h->det_done; k++) {
    const char *step = h->par[k].tr == DT_TR_ANGLE ? "0.15 rad" : "10 %";
    fprintf(o, "  screening: %s chi2 %+.1f / %+.1f for -/+ %s, the others held%s\n", h->key[k], h->det[k][0],
            h->det[k][1], step, dt_diag_screen_determined(h, k) ? "" : " (flat on a side)");
  }
  if (h->prof_done)
    fprintf(o, "  identification: %ld simulations, %.1f s CPU (%.1f s wall)\n", h->nsim_post, h->cpu_post,
            h->wall_post);
}

void dt_diag_print_summary(const Diag *D) {
  FILE *o = D->o.out;
  if (!o) return;
  const dtRecording *r = D->rec;
  fprintf(o, "dtsim diagnose: %s vs %s: %d channels x %ld rows (t = %g .. %g s)\n",
          D->o.model_path ? D->o.model_path : "model", D->o.data_path, r->nch, D->n, r->t[0], r->t[D->n - 1]);
  fprintf(o, "fit window t = %g .. %g s; held out: %s\n", r->t[0], r->t[D->n_fit - 1],
          D->val ? D->o.validate_path : "the last part of the record");
  fprintf(o, "\n%-22s %10s %10s %10s %12s\n", "channel", "sigma", "NRMSE", "rms/sigma", "Ljung-Box p");
  for (int c = 0; c < r->nch; c++)
    fprintf(o, "%-22s %10.4g %10.4f %10.3f %12.3g\n", r->name[c], r->sigma[c], D->nrmse_nom[c],
            D->ct ? D->ct[c].level : NAN, D->ct ? D->ct[c].lb_p : NAN);
  fprintf(o, "log-likelihood %.1f (fit window %.1f)\n", dt_fit_loglik(r, 0, D->n, D->chi2_full_nom),
          dt_fit_loglik(r, 0, D->n_fit, D->chi2_fit_nom));
  if (D->noise_only) fprintf(o, "\nthe residual is at the noise level and white: nothing to explain\n");
  if (D->npeak) {
    fprintf(o, "\nresidual spectrum peaks:\n");
    for (int q = 0; q < D->npeak; q++)
      fprintf(o, "  %9.3f Hz  %10.1f x noise floor  %s\n", D->peaks[q].f, D->peaks[q].power,
              D->peaks[q].match);
  }
  if (D->nwin > 0) {
    /* localisation in time: the three windows with the largest residual */
    int top[3] = {-1, -1, -1};
    for (int k = 0; k < 3; k++)
      for (int w = 0; w < D->nwin; w++) {
        int used = 0;
        for (int q = 0; q < k; q++) used |= top[q] == w;
        if (!used && (top[k] < 0 || D->win_ratio[w] > D->win_ratio[top[k]])) top[k] = w;
      }
    fprintf(o, "\nresidual in time (rms/sigma), largest windows:");
    for (int k = 0; k < 3 && top[k] >= 0; k++) {
      long a = D->n * top[k] / D->nwin, b = D->n * (top[k] + 1) / D->nwin;
      fprintf(o, "  %.3g-%.3g s: %.2f", r->t[a], r->t[b - 1], D->win_ratio[top[k]]);
    }
    fprintf(o, "\n");
  }
  if (D->nsev > 0) {
    fprintf(
        o,
        "residual conditioned on state (mean residual energy just after reversals / overall; mesh angle: x chance):\n");
    for (int k = 0; k < D->nsev; k++) {
      const StateEv *e = &D->sev[k];
      if (!isfinite(e->trev) && !isfinite(e->wrev) && !isfinite(e->mesh_r2)) continue;
      char tr[32] = "     -", wr[32] = "     -"; /* no reversal: no ratio (never "nan") */
      if (isfinite(e->trev)) snprintf(tr, sizeof tr, "%6.2f", e->trev);
      if (isfinite(e->wrev)) snprintf(wr, sizeof wr, "%6.2f", e->wrev);
      fprintf(o, "  %-16s torque reversals %5d: %s   speed reversals %5d: %s", e->element, e->ntrev, tr,
              e->nwrev, wr);
      if (isfinite(e->mesh_r2)) fprintf(o, "   mesh angle: %.1f", e->mesh_r2);
      fprintf(o, "\n");
    }
  }
  if (D->nhyp && D->order) {
    /* localisation in the network: the best screening score per element */
    fprintf(o, "network (largest linearised chi2 reduction of a change at each element):");
    char seen[16][128];
    int ns = 0;
    for (int pass = 0; pass < 16; pass++) {
      int best = -1;
      for (int k = 0; k < D->nhyp; k++) {
        int dup = 0;
        for (int q = 0; q < ns; q++) dup |= strcmp(seen[q], D->hyp[k].element) == 0;
        if (!dup && (best < 0 || D->hyp[k].score > D->hyp[best].score)) best = k;
      }
      if (best < 0 || ns >= 6) break;
      snprintf(seen[ns++], 128, "%s", D->hyp[best].element);
      fprintf(o, " %s %.3g;", D->hyp[best].element, D->hyp[best].score);
    }
    fprintf(o, "\n");
    fprintf(o, "\n%-4s %-70s %12s %12s %9s %8s %7s\n", "rank", "hypothesis", "BIC gain", "held-out",
            "accepted", "sims", "time s");
    int shown = 0;
    for (int a = 0; a < D->nhyp && shown < 12; a++) {
      const dtHypothesis *h = &D->hyp[D->order[a]];
      if (!h->fitted) continue;
      char lab[200];
      snprintf(lab, sizeof lab, "%.199s", h->label);
      fprintf(o, "%-4d %-70s %12.1f %12.1f %9s %8ld %7.1f\n", shown + 1, lab, h->bic_gain, h->dchi2_val,
              h->accepted ? "yes" : (h->validated ? "no (BIC)" : "no"), h->nsim, h->wall);
      fprintf(o, "     params:");
      for (int k = 0; k < h->np; k++) fprintf(o, " %s=%.5g", h->key[k], dt_diag_reported(h, k));
      fprintf(o, "   NRMSE after:");
      for (int c = 0; c < r->nch && h->nrmse_after; c++)
        fprintf(o, " %s %.4f", r->name[c], h->nrmse_after[c]);
      fprintf(o, "\n");
      shown++;
    }
    fprintf(o, "\nscreening (linearised chi2 reduction), best 8:\n");
    int *ord = malloc((size_t)D->nhyp * sizeof *ord + 1);
    if (ord) {
      for (int k = 0; k < D->nhyp; k++) ord[k] = k;
      for (int a = 0; a < D->nhyp; a++)
        for (int b = a + 1; b < D->nhyp; b++)
          if (D->hyp[ord[b]].score > D->hyp[ord[a]].score) {
            int t = ord[a];
            ord[a] = ord[b];
            ord[b] = t;
          }
      for (int a = 0; a < D->nhyp && a < 8; a++)
        fprintf(o, "  %12.1f  %s%s%s\n", D->hyp[ord[a]].score, D->hyp[ord[a]].label,
                D->hyp[ord[a]].note[0] ? "  -- " : "", D->hyp[ord[a]].note);
      free(ord);
    }
  }
  if (D->verdict >= 0)
    print_verdict(D, o);
  else
    fprintf(o, "\nverdict: none\n");
  fprintf(o, "augmented model: %s\n", D->aug_path);
  fprintf(o,
          "time: %.1f s, CPU %.1f s (nominal simulation %.2f s, screening %.1f s with %ld simulations, "
          "refinement %.1f s with %ld, fits %.1f s); %ld simulations\n",
          dt_diag_now() - D->t0, dt_diag_cpu() - D->cpu0, D->wall_nominal, D->wall_screen, D->nsim_screen,
          D->wall_refine, D->nsim_refine, D->wall_fits, D->nsim_total);
}

/* The augmented model keeps a value for every parameter; a comment at its
 * top says which of them the record determines and which not. */
static void comment_lines(const Diag *D, const dtHypothesis *h, FILE *f) {
  fprintf(f, "# dtsim diagnose: %s at %s (BIC gain %.1f), from %s\n", dt_effect_name(h->effect), h->element,
          h->bic_gain, D->o.data_path);
  if (!h->prof_done) return;
  for (int pass = 0; pass < 2; pass++) {
    int any = 0;
    for (int k = 0; k < h->nall; k++) {
      if (dt_diag_determined(h, k) != !pass) continue;
      const dtFitParam *par = k < h->np               ? &h->par[k]
                              : k < h->np + h->nrefit ? &h->refit_par[k - h->np]
                                                      : &D->freep[k - h->np - h->nrefit];
      char w[300];
      if (!any)
        fprintf(f,
                pass ? "# NOT determined by the record (the value below is one of those that fit equally):\n"
                     : "# determined by the record (95 %% profile-likelihood intervals):\n");
      any = 1;
      if (!dt_diag_param_words(D, h, k, w, sizeof w)) snprintf(w, sizeof w, "not profiled");
      fprintf(f, "#   %s: %s\n", par->path, w);
    }
    for (int q = 0; pass == 0 && q < h->ncb; q++)
      fprintf(f, "#   %s = %.4g %s, 95 %% [%.4g, %.4g]\n", h->cb[q].expr, h->cb[q].value,
              strcmp(h->cb[q].unit, "1") ? h->cb[q].unit : "", h->cb[q].lo, h->cb[q].hi);
  }
  for (int k = 0; k < h->nrefit; k++)
    fprintf(f, "# joint refit: %s %.5g -> %.5g (%+.1f %%)\n", h->refit_par[k].path, h->refit_from[k],
            h->refit_to[k], 100 * (h->refit_to[k] / h->refit_from[k] - 1));
}

/* The verdict's comment lines as a malloc'd string (NULL: out of memory). */
static char *comment_text(const Diag *D, const dtHypothesis *h) {
  char *s = NULL;
  size_t n = 0;
  FILE *f = open_memstream(&s, &n);
  if (!f) return NULL;
  comment_lines(D, h, f);
  if (fclose(f)) {
    free(s);
    return NULL;
  }
  return s;
}

int dt_diag_write_augmented(Diag *D, dtError *err) {
  const dtDoc *src = D->verdict >= 0 ? D->hyp[D->verdict].doc : D->base;
  dtDoc *d = dt_doc_clone(src);
  if (!d) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  int rc = 0;
  if (D->verdict >= 0) {
    const dtHypothesis *h = &D->hyp[D->verdict];
    for (int k = 0; k < h->np && !rc; k++)
      rc = dt_doc_set_number(d, h->par[k].path, dt_fit_report_value(&h->par[k], h->theta[k]), 0, err);
    for (int k = 0; k < D->nfree && !rc && h->free_theta; k++)
      rc =
          dt_doc_set_number(d, D->freep[k].path, dt_fit_report_value(&D->freep[k], h->free_theta[k]), 0, err);
    for (int k = 0; k < h->nrefit && !rc; k++)
      rc = dt_doc_set_number(d, h->refit_par[k].path, dt_fit_report_value(&h->refit_par[k], h->refit_to[k]),
                             0, err);
  }
  char *head = NULL;
  if (!rc && D->verdict >= 0 && !(head = comment_text(D, &D->hyp[D->verdict])))
    rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  if (!rc) rc = dt_fit_write_doc_head(d, D->aug_path, head, err);
  free(head);
  if (rc && err && err->code != DT_ERR_MEMORY) err->code = DT_ERR_IO;
  dt_doc_free(d);
  return rc;
}
