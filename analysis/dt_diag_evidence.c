/* dtsim diagnose: the evidence before any hypothesis: is the residual
 * noise (level, whiteness, DC of speeds), where is it in frequency (Welch
 * peaks matched to loads, shaft orders and mesh frequencies), in time
 * (windows above the noise), in state (reversals, mesh angle) and which mesh
 * order the residual shows where the model gives none (see dt_diagnose.h). */
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dt_diag_internal.h"
#include "dt_residual.h"

/* Frequencies the model already knows: load harmonics, shaft rotation and
 * mesh frequencies (for naming the residual's peaks). */
typedef struct {
  double f;
  char what[96];
} Known;

/* Mesh orders.  A mesh whose model gives no tooth count (teeth_from is
 * optional without a stiffness variation) may still vary its stiffness at
 * z times its `from` shaft's angle.  Order scan: for z = 4 .. 400 the power
 * of each channel's weighted residual r along that shaft's (nominal) angle q,
 * P_c(z) = |sum_i r_ci exp(i z q_i)|^2 / sum_i r_ci^2 x 2 (chance level 1
 * for white noise, exponentially distributed), tracks the mesh frequency
 * through speed fluctuations that smear a spectral line into sidebands.  The
 * best z counts when its power (the largest over the channels) exceeds 25
 * (the chance maximum over 400 orders is about ln 400 = 6). */
#define MESH_ZMIN 4
#define MESH_ZMAX 400

void dt_diag_channel_tests(Diag *D) {
  const dtRecording *r = D->rec;
  long n = D->n;
  double *res = malloc((size_t)dt_fit_nres(r, n) * sizeof *res),
         *chi2c = calloc((size_t)r->nch, sizeof *chi2c);
  D->ct = calloc((size_t)r->nch, sizeof *D->ct);
  if (!res || !chi2c || !D->ct) {
    free(res);
    free(chi2c);
    return;
  }
  dt_fit_chi2(r, D->yhat_nom, 0, n, res, chi2c);
  int all = 1;
  for (int c = 0; c < r->nch; c++) {
    ChanTest *t = &D->ct[c];
    const double *x = res + (size_t)c * (size_t)n;
    t->chi2n = chi2c[c] / (double)n;
    t->level = sqrt(t->chi2n);
    /* the DC residual of a speed channel (after the rows of all channels) */
    t->dcz = 0;
    if (r->tau[c] > 0 && isfinite(r->tau[c])) {
      long k = (long)r->nch * n;
      for (int q = 0; q < c; q++) k += r->tau[q] > 0 && isfinite(r->tau[q]);
      t->dcz = res[k];
    }
    dt_ljung_box(x, n, 20, &t->lb_p);
    double c0 = 0, c1 = 0, m = 0;
    for (long i = 0; i < n; i++) m += x[i];
    m /= (double)n;
    for (long i = 0; i < n; i++) c0 += (x[i] - m) * (x[i] - m);
    for (long i = 1; i < n; i++) c1 += (x[i] - m) * (x[i - 1] - m);
    t->lag1 = c0 > 0 ? c1 / c0 : 0;
    /* at the noise level (within the estimator's few %) and white, or so
     * close to the level that nothing systematic is left to explain */
    int ok = ((t->level <= 1.10 && t->lb_p >= 1e-3) || t->level <= 1.03) && fabs(t->dcz) < 3;
    all &= ok;
  }
  D->noise_only = all;
  free(res);
  free(chi2c);
}

static int known_freqs(const Diag *D, Known *k, int cap) {
  int n = 0;
  const dtNode *root = D->base->root;
  const dtNode *loads = dt_node_get(root, "loads");
  for (size_t l = 0; loads && loads->kind == DT_NODE_SEQ && l < loads->n; l++) {
    const dtNode *tq = dt_node_get(loads->items[l], "torque");
    const dtNode *stack[16];
    int ns = 0;
    if (tq) stack[ns++] = tq;
    while (ns > 0 && n < cap) {
      const dtNode *s = stack[--ns];
      if (s->kind == DT_NODE_SEQ) {
        for (size_t i = 0; i < s->n && ns < 16; i++) stack[ns++] = s->items[i];
        continue;
      }
      if (s->kind != DT_NODE_MAP) continue;
      const dtNode *hs = dt_node_get(s, "harmonics");
      for (size_t i = 0; hs && hs->kind == DT_NODE_SEQ && i < hs->n && n < cap; i++) {
        const dtNode *fn = dt_node_get(hs->items[i], "freq");
        if (fn && fn->kind == DT_NODE_SCALAR) {
          k[n].f = atof(fn->str);
          snprintf(k[n].what, sizeof k[n].what, "load %zu harmonic %.4g Hz", l, k[n].f);
          n++;
        }
      }
    }
  }
  const dtDiagNominal *nm = &D->nom;
  for (int i = 0; i < nm->ninertia && n < cap; i++) {
    if (!nm->w[i]) continue;
    double m = 0;
    for (long r = 0; r < D->n; r++) m += nm->w[i][r];
    m = fabs(m / (double)D->n) / (2 * M_PI);
    if (m > 0.05) {
      k[n].f = m;
      snprintf(k[n].what, sizeof k[n].what, "rotation of %s (%.4g Hz)", nm->iname[i], m);
      n++;
    }
  }
  /* mesh frequencies: the tooth order of an element (dtElemType.excite_order) times its `from` speed */
  const dtModel *md = D->model;
  for (int e = 0; md && e < md->nelem && n < cap; e++) {
    const dtElem *el = &md->elem[e];
    double z = el->type->excite_order ? el->type->excite_order(el) : 0;
    if (!(z > 0) || el->node[0] == DT_GROUND) continue;
    const char *from = md->inertia[el->node[0]].name;
    for (int i = 0; i < nm->ninertia; i++)
      if (nm->w[i] && strcmp(nm->iname[i], from) == 0) {
        double m = 0;
        for (long r = 0; r < D->n; r++) m += nm->w[i][r];
        m = fabs(m / (double)D->n) / (2 * M_PI) * z;
        if (m > 0.05) {
          k[n].f = m;
          snprintf(k[n].what, sizeof k[n].what, "mesh %s (%.4g Hz)", el->name, m);
          n++;
        }
      }
  }
  return n;
}

/* Uniformly sampled copy of channel residuals (linear interpolation if needed). */
static double *uniform_copy(const dtRecording *r, const double *x, long n, double *dt) {
  double *u = malloc((size_t)n * sizeof *u);
  if (!u) return NULL;
  if (r->uniform) {
    memcpy(u, x, (size_t)n * sizeof *u);
    *dt = r->dt;
    return u;
  }
  double t0 = r->t[0], h = (r->t[n - 1] - t0) / (double)(n - 1);
  long j = 0;
  for (long i = 0; i < n; i++) {
    double t = t0 + h * (double)i;
    while (j < n - 2 && r->t[j + 1] < t) j++;
    double a = (t - r->t[j]) / (r->t[j + 1] - r->t[j]);
    u[i] = x[j] + fmin(fmax(a, 0), 1) * (x[j + 1] - x[j]);
  }
  *dt = h;
  return u;
}

void dt_diag_spectral_peaks(Diag *D) {
  const dtRecording *r = D->rec;
  long n = D->n;
  int nch = r->nch;
  D->npeak = 0;
  double *res = malloc((size_t)dt_fit_nres(r, n) * sizeof *res);
  if (!res) return;
  dt_fit_chi2(r, D->yhat_nom, 0, n, res, NULL);
  long maxseg = 4096;
  while (maxseg > 64 && maxseg > n / 4) maxseg /= 2;
  double *comb = NULL, *freq = NULL;
  long nf = 0;
  for (int c = 0; c < nch; c++) {
    double dt;
    double *u = uniform_copy(r, res + (size_t)c * (size_t)n, n, &dt);
    double *f, *p;
    long k = u ? dt_psd_welch(u, n, dt, maxseg, &f, &p) : 0;
    free(u);
    if (!k) continue;
    if (!comb) {
      comb = calloc((size_t)k, sizeof *comb);
      freq = f;
      f = NULL;
      nf = k;
    }
    for (long i = 0; comb && i < k && i < nf; i++) comb[i] += p[i] * 0.5 / dt / nch; /* 1 = noise floor */
    free(f);
    free(p);
  }
  if (!comb || nf < 16) {
    free(comb);
    free(freq);
    free(res);
    return;
  }
  double df = freq[1] - freq[0];
  Peak cand[64];
  int nc = 0;
  double *win = malloc(40 * sizeof *win);
  for (long k = 2; win && k < nf - 1; k++) {
    if (!(comb[k] >= comb[k - 1] && comb[k] >= comb[k + 1] && comb[k] > 10)) continue;
    int m = 0;
    for (long j = k - 16; j <= k + 16; j++)
      if (j >= 1 && j < nf && labs(j - k) > 1) win[m++] = comb[j];
    double med = m ? dt_median(win, m) : 0;
    if (comb[k] < 4 * med) continue;
    if (nc < 64)
      cand[nc++] = (Peak){.f = freq[k], .power = comb[k]};
    else {
      int w = 0;
      for (int q = 1; q < nc; q++)
        if (cand[q].power < cand[w].power) w = q;
      if (cand[w].power < comb[k]) cand[w] = (Peak){.f = freq[k], .power = comb[k]};
    }
  }
  free(win);
  /* strongest first */
  for (int a = 0; a < nc; a++)
    for (int b = a + 1; b < nc; b++)
      if (cand[b].power > cand[a].power) {
        Peak t = cand[a];
        cand[a] = cand[b];
        cand[b] = t;
      }
  Known known[64];
  int nk = known_freqs(D, known, 64);
  for (int a = 0; a < nc && D->npeak < 6; a++) {
    /* refine on the whole record */
    double best = cand[a].f, bp = -1;
    for (int g = -15; g <= 15; g++) {
      double f = cand[a].f + df * g / 10.0;
      if (f <= 0) continue;
      double pw = 0;
      for (int c = 0; c < nch; c++) pw += dt_dft_power(res + (size_t)c * (size_t)n, r->t, n, f);
      if (pw > bp) {
        bp = pw;
        best = f;
      }
    }
    /* golden-section search for the maximum within one grid step: a line
     * with a high signal-to-noise ratio is located far below the bin width */
    {
      double a = best - df / 10.0, b = best + df / 10.0;
      const double g = 0.6180339887498949;
      double x1 = b - g * (b - a), x2 = a + g * (b - a), p1 = 0, p2 = 0;
      for (int c = 0; c < nch; c++) {
        p1 += dt_dft_power(res + (size_t)c * (size_t)n, r->t, n, x1);
        p2 += dt_dft_power(res + (size_t)c * (size_t)n, r->t, n, x2);
      }
      for (int it = 0; it < 30 && b - a > 1e-6 * best; it++) {
        if (p1 > p2) {
          b = x2;
          x2 = x1;
          p2 = p1;
          x1 = b - g * (b - a);
          p1 = 0;
          for (int c = 0; c < nch; c++) p1 += dt_dft_power(res + (size_t)c * (size_t)n, r->t, n, x1);
        } else {
          a = x1;
          x1 = x2;
          p1 = p2;
          x2 = a + g * (b - a);
          p2 = 0;
          for (int c = 0; c < nch; c++) p2 += dt_dft_power(res + (size_t)c * (size_t)n, r->t, n, x2);
        }
      }
      double fm = 0.5 * (a + b), pm = 0;
      for (int c = 0; c < nch; c++) pm += dt_dft_power(res + (size_t)c * (size_t)n, r->t, n, fm);
      if (pm > bp) best = fm;
    }
    int dup = 0;
    for (int q = 0; q < D->npeak; q++)
      if (fabs(D->peaks[q].f - best) < 2 * df) dup = 1;
    if (dup) continue;
    Peak *pk = &D->peaks[D->npeak++];
    *pk = cand[a];
    pk->f = best;
    double berr = HUGE_VAL;
    snprintf(pk->match, sizeof pk->match, "unexplained");
    for (int q = 0; q < nk; q++)
      for (int h = 1; h <= 8; h++) {
        double e = fabs(best - h * known[q].f);
        if (e <= fmax(2.0 / (r->t[n - 1] - r->t[0]), 0.005 * best) && e < berr) {
          berr = e;
          snprintf(pk->match, sizeof pk->match, "%d x %s", h, known[q].what);
        }
      }
  }
  D->nom.npeak = D->npeak;
  D->nom.peak_f = calloc((size_t)D->npeak + 1, sizeof *D->nom.peak_f);
  D->nom.peak_unexplained = calloc((size_t)D->npeak + 1, sizeof *D->nom.peak_unexplained);
  for (int q = 0; D->nom.peak_f && D->nom.peak_unexplained && q < D->npeak; q++) {
    D->nom.peak_f[q] = D->peaks[q].f;
    D->nom.peak_unexplained[q] = strcmp(D->peaks[q].match, "unexplained") == 0;
  }
  if (!D->nom.peak_f || !D->nom.peak_unexplained) D->nom.npeak = 0;
  free(comb);
  free(freq);
  free(res);
}

void dt_diag_time_windows(Diag *D) {
  D->nwin = D->n >= 200 ? 20 : 5;
  D->win_t = calloc((size_t)D->nwin, sizeof *D->win_t);
  D->win_ratio = calloc((size_t)D->nwin, sizeof *D->win_ratio);
  D->win_after = calloc((size_t)D->nwin, sizeof *D->win_after);
  double *e = dt_diag_row_energy(D, D->yhat_nom);
  if (!e || !D->win_t || !D->win_ratio || !D->win_after) {
    free(e);
    D->nwin = 0;
    return;
  }
  for (int w = 0; w < D->nwin; w++) {
    long a = D->n * w / D->nwin, b = D->n * (w + 1) / D->nwin;
    double s = 0;
    for (long i = a; i < b; i++) s += e[i];
    D->win_t[w] = 0.5 * (D->rec->t[a] + D->rec->t[b - 1]);
    D->win_ratio[w] = sqrt(s / (double)(b - a) / D->nch);
    D->win_after[w] = NAN;
  }
  free(e);
}

/* Residual energy just after sign reversals of v (hysteresis 2 % of rms)
 * relative to the mean; NAN without reversals. */
static double reversal_alignment(const double *v, const double *e, const double *t, long n, int *nrev) {
  *nrev = 0;
  if (!v) return NAN;
  double rms = 0;
  for (long i = 0; i < n; i++) rms += v[i] * v[i];
  rms = sqrt(rms / (double)n);
  if (!(rms > 0)) return NAN;
  double thr = 0.02 * rms;
  long *rv = malloc((size_t)n * sizeof *rv);
  if (!rv) return NAN;
  int s = 0;
  for (long i = 0; i < n; i++) {
    int ns = v[i] > thr ? 1 : (v[i] < -thr ? -1 : s);
    if (s != 0 && ns != s) rv[(*nrev)++] = i;
    s = ns;
  }
  if (*nrev == 0) {
    free(rv);
    return NAN;
  }
  double span = t[n - 1] - t[0];
  double w = 0.1 * span / (double)(*nrev + 1);
  double dtm = (t[n - 1] - t[0]) / (double)(n - 1);
  if (w < 2 * dtm) w = 2 * dtm;
  double sin_ = 0, sall = 0;
  long cin = 0;
  char *near = calloc((size_t)n, 1);
  if (!near) {
    free(rv);
    return NAN;
  }
  for (int k = 0; k < *nrev; k++)
    for (long i = rv[k]; i < n && t[i] <= t[rv[k]] + w; i++) near[i] = 1;
  for (long i = 0; i < n; i++) {
    sall += e[i];
    if (near[i]) {
      sin_ += e[i];
      cin++;
    }
  }
  free(near);
  free(rv);
  if (cin == 0 || !(sall > 0)) return NAN;
  return (sin_ / (double)cin) / (sall / (double)n);
}

void dt_diag_state_evidence(Diag *D) {
  const dtDiagNominal *nm = &D->nom;
  double *e = dt_diag_row_energy(D, D->yhat_nom);
  D->sev = calloc((size_t)nm->nelem + 1, sizeof *D->sev);
  if (!e || !D->sev) {
    free(e);
    return;
  }
  long n = D->n;
  const dtRecording *r = D->rec;
  double *res = malloc((size_t)dt_fit_nres(r, n) * sizeof *res);
  if (res) dt_fit_chi2(r, D->yhat_nom, 0, n, res, NULL);
  for (int k = 0; k < nm->nelem; k++) {
    StateEv *s = &D->sev[D->nsev];
    memset(s, 0, sizeof *s);
    snprintf(s->element, sizeof s->element, "%s", nm->ename[k]);
    s->trev = reversal_alignment(nm->T[k], e, r->t, n, &s->ntrev);
    s->wrev = reversal_alignment(nm->wrel[k], e, r->t, n, &s->nwrev);
    s->mesh_r2 = NAN;
    int ei = dt_model_elem(D->model, nm->ename[k]);
    const dtElem *el = ei >= 0 ? &D->model->elem[ei] : NULL;
    double zz = el && el->type->excite_order ? el->type->excite_order(el) : 0;
    if (res && el && zz > 0 && el->node[0] != DT_GROUND) {
      const double *q = NULL;
      for (int i = 0; i < nm->ninertia; i++)
        if (strcmp(nm->iname[i], D->model->inertia[el->node[0]].name) == 0) q = nm->q[i];
      if (q && zz > 0) {
        enum { NB = 24 };
        double best = 0;
        for (int c = 0; c < r->nch; c++) {
          double sum[NB] = {0}, tot = 0;
          long cnt[NB] = {0};
          const double *x = res + (size_t)c * (size_t)n;
          for (long i = 0; i < n; i++) {
            double ph = fmod(zz * q[i], 2 * M_PI);
            if (ph < 0) ph += 2 * M_PI;
            int b = (int)(ph / (2 * M_PI) * NB);
            if (b >= NB) b = NB - 1;
            sum[b] += x[i];
            cnt[b]++;
            tot += x[i] * x[i];
          }
          double expl = 0;
          for (int b = 0; b < NB; b++)
            if (cnt[b]) expl += sum[b] * sum[b] / (double)cnt[b];
          /* chance level of expl is about NB (unit-variance noise) */
          if (tot > 0) best = fmax(best, expl / NB);
        }
        s->mesh_r2 = best;
      }
    }
    D->nsev++;
  }
  free(res);
  free(e);
}

void dt_diag_mesh_orders(Diag *D) {
  dtDiagNominal *nm = &D->nom;
  nm->mesh_z = calloc((size_t)nm->nelem + 1, sizeof *nm->mesh_z);
  nm->mesh_zpow = calloc((size_t)nm->nelem + 1, sizeof *nm->mesh_zpow);
  const dtRecording *r = D->rec;
  long n = D->n;
  double *res = malloc((size_t)dt_fit_nres(r, n) * sizeof *res);
  double *cr = malloc((size_t)n * sizeof *cr), *ci = malloc((size_t)n * sizeof *ci);
  double *sr = malloc((size_t)n * sizeof *sr), *si = malloc((size_t)n * sizeof *si);
  const dtNode *els = dt_node_get(D->base->root, "elements");
  if (!nm->mesh_z || !nm->mesh_zpow || !res || !cr || !ci || !sr || !si || !els) goto done;
  dt_fit_chi2(r, D->yhat_nom, 0, n, res, NULL);
  for (int k = 0; k < nm->nelem; k++) {
    /* an element that may get a stiffness variation but has no tooth order */
    int ei = dt_model_elem(D->model, nm->ename[k]);
    const dtElem *el = ei >= 0 ? &D->model->elem[ei] : NULL;
    if (!el || !el->type->changes || !(el->type->changes(el) & (1 << DT_CHANGE_VARIATION)) ||
        (el->type->excite_order && el->type->excite_order(el) > 0) || el->node[0] == DT_GROUND)
      continue;
    const double *q = NULL;
    for (int i = 0; i < nm->ninertia; i++)
      if (strcmp(nm->iname[i], D->model->inertia[el->node[0]].name) == 0) q = nm->q[i];
    if (!q) continue;
    /* exp(i z q) by recurrence from exp(i q) (renormalised every order) */
    for (long i = 0; i < n; i++) {
      sr[i] = cos(q[i]);
      si[i] = sin(q[i]);
      cr[i] = cos(MESH_ZMIN * q[i]);
      ci[i] = sin(MESH_ZMIN * q[i]);
    }
    double best = 0;
    long bz = 0;
    for (long z = MESH_ZMIN; z <= MESH_ZMAX; z++) {
      for (int c = 0; c < r->nch; c++) {
        const double *x = res + (size_t)c * (size_t)n;
        double a = 0, b = 0, e = 0;
        for (long i = 0; i < n; i++) {
          a += x[i] * cr[i];
          b += x[i] * ci[i];
          e += x[i] * x[i];
        }
        double pw = e > 0 ? 2.0 * (a * a + b * b) / e : 0;
        if (pw > best) {
          best = pw;
          bz = z;
        }
      }
      for (long i = 0; i < n; i++) {
        double re = cr[i] * sr[i] - ci[i] * si[i], im = cr[i] * si[i] + ci[i] * sr[i];
        double g = 1.0 / sqrt(re * re + im * im);
        cr[i] = re * g;
        ci[i] = im * g;
      }
    }
    if (best > 25) {
      nm->mesh_z[k] = bz;
      nm->mesh_zpow[k] = best;
      LOG(D, "%s has no teeth_from: the residual's strongest order on %s is %ld (%.0f x chance)\n",
          nm->ename[k], D->model->inertia[el->node[0]].name, bz, best);
    }
  }
done:
  free(res);
  free(cr);
  free(ci);
  free(sr);
  free(si);
}
