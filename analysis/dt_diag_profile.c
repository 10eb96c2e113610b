/* dtsim diagnose: what the record determines about the verdict (see
 * dt_diag_internal.h): the honest scale of its uncertainty at the optimum
 * (chi2/(N-k) against the noise estimate, the residual's autocorrelation),
 * the profile likelihood of every parameter (effect, refitted nominal,
 * user-free) on the fit window with its simulations on the diagnosis' pool,
 * the combinations the record determines when a parameter is not, and one
 * plot per profile (dt_fit_profile.h explains the method). */
#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../models/dt_param.h"
#include "dt_diag_internal.h"
#include "dt_plot_xy.h"

/* Name of parameter k of the all-parameter order: the contract key of an
 * effect parameter, else the path. */
static const char *param_name(const Diag *D, const dtHypothesis *h, int k) {
  if (k < h->np) return h->key[k];
  if (k < h->np + h->nrefit) return h->refit_par[k - h->np].path;
  return D->freep[k - h->np - h->nrefit].path;
}

static const char *param_unit(const dtHypothesis *h, const dtFitParam *p) {
  dtParam hp;
  if (h->model && dt_param_find(h->model, p->path, &hp, NULL) == 0) return dt_param_unit(h->model, &hp);
  return "";
}

/* Move the verdict to a better point a profile found (its values over the
 * whole record and held-out data again). */
static void move_to(Diag *D, dtHypothesis *h, const dtFitParam *par, int n) {
  const double *th = h->prof.theta_min;
  for (int a = 0; a < h->np; a++) h->theta[a] = th[a];
  for (int a = 0; a < h->nrefit; a++) h->refit_to[a] = th[h->np + a];
  for (int a = 0; a < D->nfree && h->free_theta; a++) h->free_theta[a] = th[h->np + h->nrefit + a];
  h->chi2_fit = h->prof.chi2_min;
  free(h->yhat_full);
  free(h->nrmse_after);
  free(h->nrmse_val);
  h->yhat_full = h->nrmse_after = h->nrmse_val = NULL;
  dt_diag_evaluate(D, h, n, par, th, NULL);
  h->nsim_post += 2;
}

void dt_diag_identify(Diag *D) {
  if (D->verdict < 0) return;
  dtHypothesis *h = &D->hyp[D->verdict];
  if (!h->jac || !h->r0 || h->nall != h->np + h->nrefit + D->nfree) return;
  double c0 = dt_diag_cpu(), t0 = dt_diag_now();
  const int n = h->nall;
  const long m = h->nres;
  dtFitParam *par = calloc((size_t)n, sizeof *par);
  double *th = calloc((size_t)n, sizeof *th);
  const char **names = calloc((size_t)n, sizeof *names), **units = calloc((size_t)n, sizeof *units);
  int *und = calloc((size_t)n, sizeof *und);
  if (!par || !th || !names || !units || !und) goto done;
  dt_diag_all_params(D, h, par, th);
  double chi2 = 0;
  for (long i = 0; i < m; i++) chi2 += h->r0[i] * h->r0[i];
  dt_fit_uncert_free(&h->unc);
  if (dt_fit_uncertainty(D->rec, 0, D->n_fit, h->r0, h->jac, m, n, par, th, chi2, n + dt_fit_noffset(D->rec),
                         &h->unc))
    goto done;
  /* the profiles may use what the fits left of the budget, at least their share */
  const double budget = D->o.budget_s * D->o.nthreads, now = dt_diag_cpu();
  double until = D->cpu0 + budget;
  if (until < now + DIAG_POST_SHARE * budget) until = now + DIAG_POST_SHARE * budget;
  dtProfileModel pm = {.model = h->model,
                       .rec = D->rec,
                       .par = par,
                       .np = n,
                       .i0 = 0,
                       .i1 = D->n_fit,
                       .rtol = dt_diag_ident_rtol(h->model),
                       .pool = D->pool,
                       .nthreads = D->o.nthreads};
  dtProfileOptions po = {.factor = h->unc.factor, .cpu_until = until};
  dtError err;
  dt_error_clear(&err);
  LOG(D, "profiles of %d parameter(s) of %s\n", n, h->label);
  dt_profile_free(&h->prof);
  if (dt_profile_run(dt_profile_model_fn, &pm, m, n, par, th, chi2, h->jac, h->r0, NULL, 0, &po, &h->prof,
                     &err)) {
    LOG(D, "profiles failed: %s\n", err.msg);
    goto done;
  }
  h->prof_done = 1;
  h->nsim_post += h->prof.nevals;
  D->nsim_total += h->prof.nevals;
  /* a better point than the fit's: the profile walked into a lower valley */
  double tmin = HUGE_VAL;
  for (int k = 0; k < h->prof.nprof; k++) tmin = fmin(tmin, h->prof.prof[k].threshold);
  if (h->prof.chi2_opt - h->prof.chi2_min > 0.25 * tmin) {
    LOG(D, "a profile found a better fit (chi2 %.1f against %.1f): moved there\n", h->prof.chi2_min,
        h->prof.chi2_opt);
    move_to(D, h, par, n);
    dt_diag_all_params(D, h, par, th);
  }
  for (int k = 0; k < n; k++) {
    const dtProfile *p = dt_profile_of(&h->prof, k);
    names[k] = param_name(D, h, k);
    units[k] = param_unit(h, &par[k]);
    und[k] = p && !p->determined;
  }
  h->ncb =
      dt_fit_combinations(n, par, names, units, th, h->jac, m, h->unc.factor, und, &h->prof, 0, h->cb, 4);
  LOG(D, "profiles: %ld simulations, %.1f s CPU; %d combination(s)\n", h->prof.nevals, h->prof.cpu_s, h->ncb);
done:
  free(par);
  free(th);
  free(names);
  free(units);
  free(und);
  h->cpu_post += dt_diag_cpu() - c0;
  h->wall_post += dt_diag_now() - t0;
}

const char *dt_diag_param_words(const Diag *D, const dtHypothesis *h, int k, char *buf, size_t size) {
  const dtProfile *p = h->prof_done ? dt_profile_of(&h->prof, k) : NULL;
  if (!p) return NULL;
  const dtFitParam *par = k < h->np               ? &h->par[k]
                          : k < h->np + h->nrefit ? &h->refit_par[k - h->np]
                                                  : &D->freep[k - h->np - h->nrefit];
  return dt_profile_words(p, param_unit(h, par), buf, size);
}

/* ------------------------------------------------------------ plots */

static void safe(const char *s, char *out, size_t size) {
  size_t k = 0;
  for (; *s && k + 1 < size; s++) {
    char c = *s;
    if (!isalnum((unsigned char)c) && c != '_' && c != '-') c = '_';
    out[k++] = c;
  }
  out[k] = '\0';
}

int dt_diag_profile_plots(const Diag *D, const char *dir, dtError *err) {
  if (D->verdict < 0) return 0;
  const dtHypothesis *h = &D->hyp[D->verdict];
  if (!h->prof_done) return 0;
  for (int q = 0; q < h->prof.nprof; q++) {
    const dtProfile *p = &h->prof.prof[q];
    int k = p->param, lg = p->range_lo > 0 && p->range_hi / p->range_lo > 20;
    const dtFitParam *par = k < h->np               ? &h->par[k]
                            : k < h->np + h->nrefit ? &h->refit_par[k - h->np]
                                                    : &D->freep[k - h->np - h->nrefit];
    double *x = malloc((size_t)p->npt * sizeof *x), *y = malloc((size_t)p->npt * sizeof *y);
    if (!x || !y) {
      free(x);
      free(y);
      return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
    }
    double ymax = p->threshold;
    for (int i = 0; i < p->npt; i++) {
      x[i] = lg ? log10(p->value[i]) : p->value[i];
      y[i] = p->chi2[i] - h->prof.chi2_min;
      ymax = fmax(ymax, y[i]);
    }
    ymax = fmin(ymax, 6 * p->threshold);
    double tx[2] = {x[0], x[p->npt - 1]}, ty[2] = {p->threshold, p->threshold};
    double lx[2], hx[2], vy[2] = {0, 1.3 * p->threshold};
    lx[0] = lx[1] = lg && p->lo > 0 ? log10(p->lo) : p->lo;
    hx[0] = hx[1] = lg && p->hi > 0 ? log10(p->hi) : p->hi;
    dtPlotSeries s[5];
    int ns = 0;
    s[ns++] = (dtPlotSeries){.n = p->npt,
                             .x = x,
                             .y = y,
                             .label = "profile (others re-optimised)",
                             .style = DT_PLOT_LINE,
                             .color = 1};
    s[ns++] = (dtPlotSeries){.n = p->npt, .x = x, .y = y, .label = NULL, .style = DT_PLOT_MARKS, .color = 1};
    s[ns++] = (dtPlotSeries){
        .n = 2, .x = tx, .y = ty, .label = "95 % threshold", .style = DT_PLOT_DASHED, .color = 3};
    if (isfinite(p->lo))
      s[ns++] =
          (dtPlotSeries){.n = 2, .x = lx, .y = vy, .label = "interval", .style = DT_PLOT_LINE, .color = 2};
    if (isfinite(p->hi)) {
      const char *lab = ns == 3 ? "interval" : NULL; /* one legend entry for the interval */
      s[ns++] = (dtPlotSeries){.n = 2, .x = hx, .y = vy, .label = lab, .style = DT_PLOT_LINE, .color = 2};
    }
    char nm[200], file[4400], title[400], xl[300];
    const char *name = param_name(D, h, k), *unit = param_unit(h, par);
    safe(name, nm, sizeof nm);
    snprintf(file, sizeof file, "%s/profile_%s.png", dir, nm);
    char w[256];
    snprintf(title, sizeof title, "%s: %s", name, dt_profile_words(p, unit, w, sizeof w));
    snprintf(xl, sizeof xl, "%s%s%s%s%s", lg ? "log10 " : "", name,
             *unit && strcmp(unit, "1") != 0 ? " [" : "", *unit && strcmp(unit, "1") != 0 ? unit : "",
             *unit && strcmp(unit, "1") != 0 ? "]" : "");
    dtPlotFrame fr = {.title = title,
                      .xlabel = xl,
                      .ylabel = "chi2 - chi2 min",
                      .fixed_y = 1,
                      .ymin = 0,
                      .ymax = 1.1 * ymax};
    int rc = dt_plot_xy(file, &fr, ns, s, err);
    free(x);
    free(y);
    if (rc) return rc;
  }
  return 0;
}
