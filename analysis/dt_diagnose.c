/* dtsim diagnose: nominal simulation, noise test, localisation, screening
 * and fitting of hypotheses, verdict and outputs (see dt_diagnose.h). */
#include "dt_diagnose.h"

#include <cjson/cJSON.h>
#include <limits.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "../models/dt_loader.h"
#include "dt_residual.h"

static double now_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* CPU seconds of the process (all threads).  The time budget is counted in
 * CPU time / threads, so that what the diagnosis does (and its verdict)
 * does not depend on what else the machine is running. */
static double cpu_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

#define LOG(D, ...)                                                                     \
  do {                                                                                  \
    if ((D)->o.log) {                                                                   \
      fprintf((D)->o.log, "dtsim diagnose [%5.1f s, cpu %5.1f s]: ", now_s() - (D)->t0, \
              cpu_s() - (D)->cpu0);                                                     \
      fprintf((D)->o.log, __VA_ARGS__);                                                 \
      fflush((D)->o.log);                                                               \
    }                                                                                   \
  } while (0)

#define BIC_THRESHOLD 10.0

typedef struct {
  double level, lb_p, lag1, chi2n;
  double dcz; /* DC mismatch of a speed channel in units of its uncertainty */
} ChanTest;

typedef struct {
  double f, power; /* Hz, combined residual power / noise floor */
  char match[160];
} Peak;

typedef struct {
  char element[128];
  int ntrev, nwrev;
  double trev, wrev; /* residual energy ratio just after reversals (NAN: none) */
  double mesh_r2;    /* chance-normalised residual variance explained by mesh angle (NAN: n/a) */
} StateEv;

/* Everything of one diagnosis. */
typedef struct {
  dtDiagOptions o;
  double t0, cpu0;
  dtDoc *base; /* nominal tree (with fitted user-free parameters) */
  dtModel *model;
  dtRecording *rec, *val; /* data, validation (NULL) */
  long n, n_fit;          /* rows, fit window [0, n_fit) */
  long n_s;               /* screening window [0, n_s) */
  dtRecording *uni;       /* times of data + validation in one run (NULL: separate runs) */
  double t_nom_end;       /* last simulated time of the nominal run */
  double chi2_s_nom;      /* nominal chi2 over the screening window */
  long v0, v1;            /* held-out rows in the data (no --validate) */
  int nch;
  dtFitParam *freep; /* user-free parameters */
  int nfree;
  double *free_theta;
  double *yhat_nom;     /* whole record */
  double *yhat_val_nom; /* validation record (--validate) */
  double chi2_fit_nom, chi2_full_nom, chi2_val_nom;
  double *nrmse_nom, *nrmse_val_nom;
  ChanTest *ct;
  int noise_only;
  dtDiagNominal nom;
  Peak peaks[8];
  int npeak;
  double *win_t, *win_ratio, *win_after;
  int nwin;
  StateEv *sev;
  int nsev;
  dtHypothesis *hyp;
  int nhyp;
  int *order; /* hypotheses ranked */
  int nfit;   /* fitted */
  long nsim_total, nsim_screen, nsim_refine;
  double wall_nominal, wall_screen, wall_refine, wall_fits;
  double cpu_nominal; /* CPU seconds of the nominal run (the unit of the cost estimates) */
  double cpu_screen, cpu_refine, cpu_fits;
  char swap_from[PATH_MAX], swap_to[PATH_MAX];
  int swap;
  char aug_path[PATH_MAX];
  int verdict;     /* index into hyp, -1 none */
  dtSimPool *pool; /* the simulation threads (NULL: each stage starts its own) */
  pthread_mutex_t lock;
  pthread_cond_t grid_cv; /* a spline grid finished */
  int next_fit;
  int fit_started;
  int must_fit;     /* hypothesis fitted whatever the budget (-1 none) */
  int idle;         /* fit workers with nothing left to do */
  double committed; /* estimated CPU seconds of the fits running */
  int *fit_list;
  int nfit_list;
} Diag;

/* ------------------------------------------------------------ helpers */

static int swap_tables(dtNode *n, const char *dir, const char *from_real, const char *to) {
  if (!n) return 0;
  int k = 0;
  if (n->kind == DT_NODE_MAP) {
    for (size_t i = 0; i < n->n; i++) {
      dtNode *v = n->items[i];
      if (strcmp(n->keys[i]->str, "table") == 0 && v->kind == DT_NODE_SCALAR) {
        char joined[PATH_MAX], real[PATH_MAX];
        if (v->str[0] == '/')
          snprintf(joined, sizeof joined, "%s", v->str);
        else
          snprintf(joined, sizeof joined, "%s/%s", dir, v->str);
        if (realpath(joined, real) && strcmp(real, from_real) == 0) {
          char *s = strdup(to);
          if (s) {
            free(v->str);
            v->str = s;
            k++;
          }
        }
      } else {
        k += swap_tables(v, dir, from_real, to);
      }
    }
  } else if (n->kind == DT_NODE_SEQ) {
    for (size_t i = 0; i < n->n; i++) k += swap_tables(n->items[i], dir, from_real, to);
  }
  return k;
}

/* A copy of doc for the validation recording (table inputs read from the
 * data file are read from the validation file instead). */
static dtDoc *val_doc(const Diag *D, const dtDoc *doc) {
  dtDoc *c = dt_doc_clone(doc);
  if (c && D->swap) swap_tables(c->root, doc->dir ? doc->dir : ".", D->swap_from, D->swap_to);
  return c;
}

static double *alloc_y(const dtRecording *r) {
  return calloc((size_t)r->n * (size_t)r->nch + 1, sizeof(double));
}

/* Estimated seconds of one simulation up to t_end (from the nominal run). */
static double sim_cost(const Diag *D, double t_end) {
  return D->t_nom_end > 0 ? D->cpu_nominal * t_end / D->t_nom_end : D->cpu_nominal;
}

/* The times of the data and the validation recording in one ascending
 * list, when the validation follows the data and shares its channels: one
 * simulation then serves both. */
static dtRecording *union_times(const dtRecording *a, const dtRecording *b) {
  if (!a || !b || a->nch != b->nch || !(b->t[0] > a->t[a->n - 1])) return NULL;
  for (int c = 0; c < a->nch; c++)
    if (strcmp(a->name[c], b->name[c])) return NULL;
  dtRecording *u = calloc(1, sizeof *u);
  if (!u) return NULL;
  u->n = a->n + b->n;
  u->t = malloc((size_t)u->n * sizeof *u->t);
  if (!u->t) {
    free(u);
    return NULL;
  }
  memcpy(u->t, a->t, (size_t)a->n * sizeof *u->t);
  memcpy(u->t + a->n, b->t, (size_t)b->n * sizeof *u->t);
  u->nch = a->nch;
  u->name = a->name; /* borrowed */
  return u;
}

static void union_free(dtRecording *u) {
  if (!u) return;
  free(u->t);
  free(u);
}

/* Sensors added for localisation: torque / relative angle / relative speed
 * of every element, speed / angle of every inertia. */
static dtDoc *loc_doc(const dtDoc *base) {
  dtDoc *d = dt_doc_clone(base);
  if (!d) return NULL;
  dtNode *root = d->root, *sens = dt_node_get(root, "sensors");
  if (!sens || sens->kind != DT_NODE_MAP) return d;
  const dtNode *els = dt_node_get(root, "elements"), *ins = dt_node_get(root, "inertias");
  static const struct {
    const char *pre, *q;
  } eq[] = {{"__T_", "torque"}, {"__P_", "relative_angle"}, {"__W_", "relative_speed"}};
  static const struct { const char *pre, *q; } iq[] = {{"__w_", "speed"}, {"__q_", "angle"}};
  for (size_t i = 0; els && els->kind == DT_NODE_MAP && i < els->n; i++)
    for (int k = 0; k < 3; k++) {
      char nm[300];
      snprintf(nm, sizeof nm, "%s%s", eq[k].pre, els->keys[i]->str);
      dtNode *m = dt_node_new_map(sens->file, sens->line, sens->column);
      if (!m) continue;
      dtNode *q = dt_node_new_scalar(eq[k].q, NULL, 0, 0),
             *of = dt_node_new_scalar(els->keys[i]->str, NULL, 0, 0);
      if (!q || !of || dt_node_map_set(m, "quantity", q)) {
        dt_node_free(q);
        dt_node_free(of);
        dt_node_free(m);
        continue;
      }
      if (dt_node_map_set(m, "of", of)) {
        dt_node_free(of);
        dt_node_free(m);
        continue;
      }
      if (dt_node_map_set(sens, nm, m)) dt_node_free(m);
    }
  for (size_t i = 0; ins && ins->kind == DT_NODE_MAP && i < ins->n; i++)
    for (int k = 0; k < 2; k++) {
      char nm[300];
      snprintf(nm, sizeof nm, "%s%s", iq[k].pre, ins->keys[i]->str);
      dtNode *m = dt_node_new_map(sens->file, sens->line, sens->column);
      if (!m) continue;
      dtNode *q = dt_node_new_scalar(iq[k].q, NULL, 0, 0),
             *of = dt_node_new_scalar(ins->keys[i]->str, NULL, 0, 0);
      if (!q || !of || dt_node_map_set(m, "quantity", q)) {
        dt_node_free(q);
        dt_node_free(of);
        dt_node_free(m);
        continue;
      }
      if (dt_node_map_set(m, "of", of)) {
        dt_node_free(of);
        dt_node_free(m);
        continue;
      }
      if (dt_node_map_set(sens, nm, m)) dt_node_free(m);
    }
  return d;
}

static double *trace_of(const dtSimJob *j, const char *sensor, long nrows) {
  const dtModel *m = j->model;
  if (!m || j->res.nrow < nrows) return NULL;
  for (int s = 0; s < m->nsensor; s++)
    if (strcmp(m->sensor[s].name, sensor) == 0) {
      double *x = malloc((size_t)nrows * sizeof *x);
      if (!x) return NULL;
      for (long i = 0; i < nrows; i++) x[i] = j->res.v[(size_t)i * (size_t)j->res.ncol + 1 + (size_t)s];
      return x;
    }
  return NULL;
}

static void nominal_free(dtDiagNominal *nm) {
  for (int i = 0; i < nm->ninertia; i++) {
    free(nm->iname[i]);
    free(nm->w[i]);
    free(nm->q[i]);
  }
  for (int i = 0; i < nm->nelem; i++) {
    free(nm->ename[i]);
    free(nm->etype[i]);
    free(nm->T[i]);
    free(nm->rel[i]);
    free(nm->wrel[i]);
  }
  free(nm->iname);
  free(nm->w);
  free(nm->q);
  free(nm->ename);
  free(nm->etype);
  free(nm->T);
  free(nm->rel);
  free(nm->wrel);
  free(nm->peak_f);
  free(nm->peak_unexplained);
  free(nm->mesh_z);
  free(nm->mesh_zpow);
  memset(nm, 0, sizeof *nm);
}

/* Nominal simulation over the whole record, with localisation sensors. */
static int run_nominal(Diag *D, dtError *err) {
  double t0 = now_s(), c0 = cpu_s();
  dtDoc *ld = loc_doc(D->base);
  if (!ld) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  const dtRecording *rr = D->uni ? D->uni : D->rec;
  double *yu = D->uni ? alloc_y(D->uni) : D->yhat_nom;
  if (!yu) {
    dt_doc_free(ld);
    return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  }
  dtSimJob j = {.doc = ld, .rec = rr, .nrows = rr->n, .yhat = yu, .keep_result = 1};
  dt_sim_pool_run(D->pool, &j, 1, 1);
  D->nsim_total++;
  if (j.rc == DT_ERR_INPUT) { /* an element type without those sensors: plain model */
    dt_doc_free(ld);
    ld = NULL;
    j = (dtSimJob){.doc = D->base, .rec = rr, .nrows = rr->n, .yhat = yu, .keep_result = 1};
    dt_sim_pool_run(D->pool, &j, 1, 1);
    D->nsim_total++;
  }
  if (j.rc) {
    dt_doc_free(ld);
    if (yu != D->yhat_nom) free(yu);
    if (err) *err = j.err;
    return j.rc;
  }
  D->t_nom_end = rr->t[rr->n - 1];
  if (D->uni) {
    size_t nr = (size_t)D->n * (size_t)D->nch;
    memcpy(D->yhat_nom, yu, nr * sizeof *yu);
    memcpy(D->yhat_val_nom, yu + nr, (size_t)D->val->n * (size_t)D->nch * sizeof *yu);
    free(yu);
  }
  dtDiagNominal *nm = &D->nom;
  nominal_free(nm);
  nm->doc = D->base;
  nm->model = D->model;
  nm->rec = D->rec;
  nm->n_fit = D->n_fit;
  nm->t_span = D->rec->t[D->n_fit - 1] - D->rec->t[0];
  nm->df = nm->t_span > 0 ? 1.0 / nm->t_span : 1.0;
  const dtNode *els = dt_node_get(D->base->root, "elements"), *ins = dt_node_get(D->base->root, "inertias");
  int ne = els && els->kind == DT_NODE_MAP ? (int)els->n : 0,
      ni = ins && ins->kind == DT_NODE_MAP ? (int)ins->n : 0;
  nm->nelem = ne;
  nm->ninertia = ni;
  nm->ename = calloc((size_t)ne + 1, sizeof *nm->ename);
  nm->etype = calloc((size_t)ne + 1, sizeof *nm->etype);
  nm->T = calloc((size_t)ne + 1, sizeof *nm->T);
  nm->rel = calloc((size_t)ne + 1, sizeof *nm->rel);
  nm->wrel = calloc((size_t)ne + 1, sizeof *nm->wrel);
  nm->iname = calloc((size_t)ni + 1, sizeof *nm->iname);
  nm->w = calloc((size_t)ni + 1, sizeof *nm->w);
  nm->q = calloc((size_t)ni + 1, sizeof *nm->q);
  int rc = 0;
  if (!nm->ename || !nm->etype || !nm->T || !nm->rel || !nm->wrel || !nm->iname || !nm->w || !nm->q) {
    rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  } else {
    for (int i = 0; i < ne; i++) {
      const char *nmn = els->keys[i]->str;
      const dtNode *tn = dt_node_get(els->items[i], "type");
      nm->ename[i] = strdup(nmn);
      nm->etype[i] = strdup(tn && tn->kind == DT_NODE_SCALAR ? tn->str : "");
      char s[300];
      snprintf(s, sizeof s, "__T_%s", nmn);
      nm->T[i] = trace_of(&j, s, D->n);
      snprintf(s, sizeof s, "__P_%s", nmn);
      nm->rel[i] = trace_of(&j, s, D->n);
      snprintf(s, sizeof s, "__W_%s", nmn);
      nm->wrel[i] = trace_of(&j, s, D->n);
    }
    for (int i = 0; i < ni; i++) {
      const char *nmn = ins->keys[i]->str;
      nm->iname[i] = strdup(nmn);
      char s[300];
      snprintf(s, sizeof s, "__w_%s", nmn);
      nm->w[i] = trace_of(&j, s, D->n);
      snprintf(s, sizeof s, "__q_%s", nmn);
      nm->q[i] = trace_of(&j, s, D->n);
    }
  }
  dt_result_free(&j.res);
  dt_model_free(j.model);
  dt_doc_free(ld);
  D->wall_nominal = now_s() - t0;
  D->cpu_nominal = cpu_s() - c0;
  if (!(D->cpu_nominal > 0)) D->cpu_nominal = D->wall_nominal;
  return rc;
}

/* ------------------------------------------------------------ residual analysis */

static void channel_tests(Diag *D) {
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

/* Frequencies the model already knows: load harmonics, shaft rotation and
 * mesh frequencies (for naming the residual's peaks). */
typedef struct {
  double f;
  char what[96];
} Known;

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
  const dtNode *els = dt_node_get(root, "elements");
  for (size_t e = 0; els && els->kind == DT_NODE_MAP && e < els->n && n < cap; e++) {
    const dtNode *t = dt_node_get(els->items[e], "type"), *z = dt_node_get(els->items[e], "teeth_from"),
                 *fr = dt_node_get(els->items[e], "from");
    if (!t || strcmp(t->str, "gear_mesh") || !z || !fr || z->kind != DT_NODE_SCALAR) continue;
    for (int i = 0; i < nm->ninertia; i++)
      if (nm->w[i] && strcmp(nm->iname[i], fr->str) == 0) {
        double m = 0;
        for (long r = 0; r < D->n; r++) m += nm->w[i][r];
        m = fabs(m / (double)D->n) / (2 * M_PI) * atof(z->str);
        if (m > 0.05) {
          k[n].f = m;
          snprintf(k[n].what, sizeof k[n].what, "mesh %s (%.4g Hz)", els->keys[e]->str, m);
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

static void spectral_peaks(Diag *D) {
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

/* Residual energy per row (sum over channels of r^2), offsets profiled. */
static double *row_energy(const Diag *D, const double *yhat) {
  const dtRecording *r = D->rec;
  long n = D->n;
  double *res = malloc((size_t)dt_fit_nres(r, n) * sizeof *res), *e = calloc((size_t)n, sizeof *e);
  if (!res || !e) {
    free(res);
    free(e);
    return NULL;
  }
  dt_fit_chi2(r, yhat, 0, n, res, NULL);
  for (int c = 0; c < r->nch; c++)
    for (long i = 0; i < n; i++)
      e[i] += res[(size_t)c * (size_t)n + (size_t)i] * res[(size_t)c * (size_t)n + (size_t)i];
  free(res);
  return e;
}

static void time_windows(Diag *D) {
  D->nwin = D->n >= 200 ? 20 : 5;
  D->win_t = calloc((size_t)D->nwin, sizeof *D->win_t);
  D->win_ratio = calloc((size_t)D->nwin, sizeof *D->win_ratio);
  D->win_after = calloc((size_t)D->nwin, sizeof *D->win_after);
  double *e = row_energy(D, D->yhat_nom);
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

static void state_evidence(Diag *D) {
  const dtDiagNominal *nm = &D->nom;
  double *e = row_energy(D, D->yhat_nom);
  D->sev = calloc((size_t)nm->nelem + 1, sizeof *D->sev);
  if (!e || !D->sev) {
    free(e);
    return;
  }
  const dtNode *els = dt_node_get(D->base->root, "elements");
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
    const dtNode *en = els ? dt_node_get(els, nm->ename[k]) : NULL;
    const dtNode *z = en ? dt_node_get(en, "teeth_from") : NULL, *fr = en ? dt_node_get(en, "from") : NULL;
    if (res && z && fr && z->kind == DT_NODE_SCALAR && strcmp(nm->etype[k], "gear_mesh") == 0) {
      const double *q = NULL;
      for (int i = 0; i < nm->ninertia; i++)
        if (strcmp(nm->iname[i], fr->str) == 0) q = nm->q[i];
      double zz = atof(z->str);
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
static void mesh_orders(Diag *D) {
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
    if (strcmp(nm->etype[k], "gear_mesh")) continue;
    const dtNode *en = dt_node_get(els, nm->ename[k]);
    const dtNode *fr = en ? dt_node_get(en, "from") : NULL;
    if (!en || dt_node_get(en, "teeth_from") || !fr || fr->kind != DT_NODE_SCALAR) continue;
    const double *q = NULL;
    for (int i = 0; i < nm->ninertia; i++)
      if (strcmp(nm->iname[i], fr->str) == 0) q = nm->q[i];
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
          nm->ename[k], fr->str, bz, best);
    }
  }
done:
  free(res);
  free(cr);
  free(ci);
  free(sr);
  free(si);
}

/* ------------------------------------------------------------ screening */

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

static int screen(Diag *D, dtError *err) {
  double t0 = now_s(), c0 = cpu_s();
  int nj = 0;
  double t_sim = sim_cost(D, D->rec->t[D->n_s - 1]);
  double allow = 0.3 * D->o.budget_s * D->o.nthreads; /* CPU seconds for probes */
  /* keep candidates in priority order while the probes fit in the budget */
  int *keep = calloc((size_t)D->nhyp + 1, sizeof *keep);
  if (!keep) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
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
      jobs[j] = (dtSimJob){.doc = h->doc,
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
  double share = (now_s() - t0) / (nj > 0 ? nj : 1);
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
  D->wall_screen = now_s() - t0;
  D->cpu_screen = cpu_s() - c0;
  return rc;
}

/* ------------------------------------------------------------ fitting hypotheses */

/* Evaluate the fitted hypothesis over the whole record and on held-out data. */
static void evaluate_fitted(Diag *D, dtHypothesis *h, int np, const dtFitParam *par, const double *th,
                            const double *yfit) {
  h->nrmse_after = calloc((size_t)D->nch, sizeof *h->nrmse_after);
  h->yhat_full = alloc_y(D->rec);
  double *yv = D->val ? alloc_y(D->val) : NULL;
  if (!h->nrmse_after || !h->yhat_full || (D->val && !yv)) goto fail;
  int ok_full = 0, ok_val = 0;
  if (D->uni) {
    /* one run over data and validation times */
    double *yu = alloc_y(D->uni);
    if (!yu) goto fail;
    dtSimJob j = {
        .doc = h->doc, .np = np, .par = par, .theta = th, .rec = D->uni, .nrows = D->uni->n, .yhat = yu};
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
      dtSimJob j = {.doc = h->doc,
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
      dtDoc *vd = val_doc(D, h->doc);
      if (vd) {
        dtSimJob j = {
            .doc = vd, .np = np, .par = par, .theta = th, .rec = D->val, .nrows = D->val->n, .yhat = yv};
        dt_sim_pool_run(D->pool, &j, 1, 1);
        h->nsim++;
        ok_val = !j.rc;
      }
      dt_doc_free(vd);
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

/* Threads a running fit may use now: its own and those of the fit workers
 * that have finished. */
static int threads_now(void *ctx) {
  Diag *D = ctx;
  pthread_mutex_lock(&D->lock);
  int n = 1 + D->idle;
  pthread_mutex_unlock(&D->lock);
  return n < D->o.nthreads ? n : D->o.nthreads;
}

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

static double spline_grid(Diag *D, dtHypothesis *h) {
  /* as dense as a tenth of the budget allows: 7 x 6, 6 x 5 or 5 x 4 */
  enum { MAXG = 42 };
  static const double al6[] = {0.03, 0.06, 0.12, 0.25, 0.5, 1.0}, al5[] = {0.04, 0.09, 0.2, 0.4, 0.8},
                      al4[] = {0.04, 0.12, 0.3, 0.8};
  double t_s = sim_cost(D, D->rec->t[D->n_s - 1]);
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
    theta[q][0] = lo * pow(hi / lo, (double)(q / NL) / (NA - 1));
    theta[q][1] = al[q % NL];
    yh[q] = malloc((size_t)D->n_s * (size_t)D->nch * sizeof **yh);
    jobs[q] = (dtSimJob){.doc = h->doc,
                         .np = h->np,
                         .par = h->par,
                         .theta = theta[q],
                         .rec = D->rec,
                         .nrows = yh[q] ? D->n_s : 0,
                         .yhat = yh[q]};
  }
  dt_sim_pool_run(D->pool, jobs, NG, threads_now(D));
  h->nsim += NG;
  h->nsim_grid += NG;
  /* every point with its screening chi2: the grid, then the Gauss-Newton steps */
  enum { MAXC = MAXG + 12 };
  double ct[MAXC][DT_HYP_MAXP], cc[MAXC];
  int nc = 0;
  double best = D->chi2_s_nom - h->score2, cg[MAXG];
  for (int q = 0; q < NG; q++) {
    cg[q] = (jobs[q].rc || !yh[q]) ? HUGE_VAL : dt_fit_chi2(D->rec, yh[q], 0, D->n_s, NULL, NULL);
    memcpy(ct[nc], theta[q], sizeof ct[nc]);
    cc[nc++] = cg[q];
    if (cg[q] < best) {
      best = cg[q];
      memcpy(h->init, theta[q], sizeof h->init);
    }
  }
  if (D->o.verbose && D->o.log)
    for (int q = 0; q < NG; q++)
      fprintf(D->o.log, "grid %s a=%g alpha=%g chi2=%g\n", h->label, theta[q][0], theta[q][1], cg[q]);
  /* the valley is narrow in the backlash: for the best point of every
   * alpha, one Gauss-Newton step in log(backlash) (a 5 % difference) and a
   * simulation at the step */
  {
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
      y2[nl] = malloc((size_t)D->n_s * (size_t)D->nch * sizeof **y2);
      j2[nl] = (dtSimJob){.doc = h->doc,
                          .np = h->np,
                          .par = h->par,
                          .theta = th2[nl],
                          .rec = D->rec,
                          .nrows = y2[nl] ? D->n_s : 0,
                          .yhat = y2[nl]};
      nl++;
    }
    if (r1 && r2 && nl > 0) {
      dt_sim_pool_run(D->pool, j2, nl, threads_now(D));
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
      for (int k = 0; k < n3; k++) {
        y2[nl + k] = malloc((size_t)D->n_s * (size_t)D->nch * sizeof **y2);
        j2[nl + k] = (dtSimJob){.doc = h->doc,
                                .np = h->np,
                                .par = h->par,
                                .theta = th2[nl + k],
                                .rec = D->rec,
                                .nrows = y2[nl + k] ? D->n_s : 0,
                                .yhat = y2[nl + k]};
      }
      if (n3 > 0) {
        dt_sim_pool_run(D->pool, j2 + nl, n3, threads_now(D));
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
  }
  for (int q = 0; q < NG; q++) free(yh[q]);
  /* The screening window is short: a plateau (alpha so large that only the
   * first tooth ever engages, where alpha has no gradient) or another
   * alpha's valley can beat the true one there by less than the noise.  The
   * best points of the three best distinct alphas (within 30 of the best:
   * more is a real difference) are simulated on the fit window, five times
   * longer, and the start is the best of them there. */
  {
    enum { K = 5 };
    int pick[K], np_ = 0;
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
    if (ti >= 0 && D->nom.T[ti] && dt_doc_get_number(h->doc, kp, &kt, NULL) == 0 && kt > 0) {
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
      double *yf[KJ], tf[KJ][DT_HYP_MAXP], cf[KJ];
      int nf = 0;
      for (int u = 0; u < np_; u++) memcpy(tf[nf++], ct[pick[u]], sizeof tf[0]);
      for (int u = nbase; u < np_; u++) {
        memcpy(tf[nf], ct[pick[u]], sizeof tf[0]);
        tf[nf++][0] *= 1.05;
      }
      for (int u = 0; u < KJ; u++) yf[u] = NULL;
      for (int u = 0; u < nf; u++) {
        yf[u] = malloc((size_t)D->n_fit * (size_t)D->nch * sizeof **yf);
        jf[u] = (dtSimJob){.doc = h->doc,
                           .np = h->np,
                           .par = h->par,
                           .theta = tf[u],
                           .rec = D->rec,
                           .nrows = yf[u] ? D->n_fit : 0,
                           .yhat = yf[u]};
      }
      dt_sim_pool_run(D->pool, jf, nf, threads_now(D));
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
        for (int u = n1; u < nf; u++) {
          yf[u] = malloc((size_t)D->n_fit * (size_t)D->nch * sizeof **yf);
          jf[u] = (dtSimJob){.doc = h->doc,
                             .np = h->np,
                             .par = h->par,
                             .theta = tf[u],
                             .rec = D->rec,
                             .nrows = yf[u] ? D->n_fit : 0,
                             .yhat = yf[u]};
        }
        dt_sim_pool_run(D->pool, jf + n1, nf - n1, threads_now(D));
        h->nsim += nf - n1;
        h->nsim_grid += nf - n1;
        for (int u = n1; u < nf; u++)
          cf[u] = (jf[u].rc || !yf[u]) ? HUGE_VAL : dt_fit_chi2(D->rec, yf[u], 0, D->n_fit, NULL, NULL);
      }
      double bf = HUGE_VAL;
      for (int u = 0; u < nf; u++) {
        if (D->o.verbose && D->o.log)
          fprintf(D->o.log, "start %s a=%g alpha=%g chi2 fit window %g\n", h->label, tf[u][0], tf[u][1],
                  cf[u]);
        if (cf[u] < bf) {
          bf = cf[u];
          memcpy(h->init, tf[u], sizeof h->init);
        }
        free(yf[u]);
      }
    }
  }
  return best;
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
  double t0 = now_s();
  if (h->effect == DT_FX_SPLINE_CLEARANCE && h->np >= 2 && strcmp(h->key[1], "alpha") == 0) {
    pthread_mutex_lock(&D->lock);
    h->grid_state = 1;
    pthread_mutex_unlock(&D->lock);
    double chi2_s = spline_grid(D, h);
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
      h->wall += now_s() - t0;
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
                     .threads_now = threads_now,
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
  int rc = dt_fit_run(h->doc, D->rec, np, par, &fo, &res, &err);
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
    evaluate_fitted(D, h, np, par, th, res.yhat);
    h->accepted = h->fitted && h->bic_gain >= BIC_THRESHOLD && h->validated;
  }
  free(th);
  free(par);
  dt_fit_result_free(&res);
  h->wall += now_s() - t0;
}

typedef struct {
  Diag *D;
  int max_fev;
} FitCtx;

/* Estimated CPU seconds of fitting h with at most mf evaluations: the
 * spline grid, lmder (about 3 Jacobians of np simulations per 4
 * evaluations) on the fit window, one run over the whole record. */
static double fit_cost(const Diag *D, const dtHypothesis *h, int mf) {
  double t_s = sim_cost(D, D->rec->t[D->n_s - 1]), t_fit = sim_cost(D, D->rec->t[D->n_fit - 1]);
  double grid = (h->effect == DT_FX_SPLINE_CLEARANCE && h->np >= 2) ? 20 * t_s + 3 * t_fit : 0;
  return grid + (double)mf * (1 + 0.75 * (h->np + D->nfree)) * t_fit + D->cpu_nominal;
}

static void *fit_worker(void *arg) {
  FitCtx *fc = arg;
  Diag *D = fc->D;
  const double budget = D->o.budget_s * D->o.nthreads; /* CPU seconds */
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
    double spent = cpu_s() - D->cpu0 + 0.5 * D->cpu_nominal * (D->o.nthreads - 1);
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
  double t0 = now_s(), c0 = cpu_s();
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
    jobs[q] = (dtSimJob){.doc = h->doc,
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
  double share = (now_s() - t0) / (nt > 0 ? nt : 1);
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
      jobs[q] = (dtSimJob){.doc = h->doc,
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
  D->wall_refine = now_s() - t0;
  D->cpu_refine = cpu_s() - c0;
}

static void fit_hypotheses(Diag *D) {
  double t0 = now_s(), c0 = cpu_s();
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
  D->wall_fits = now_s() - t0 - D->wall_refine;
  D->cpu_fits = cpu_s() - c0 - D->cpu_refine;
}

/* Ranked order: accepted first, then fitted by BIC gain, then by score. */
/* How well the record determines the verdict's parameters: the fit
 * window's chi2 with each moved by -+10 % (phases -+0.15 rad), the others
 * held (dt_fit_determination).  A parameter whose move changes chi2 by less
 * than 1 on a side is reported as not determined (its value is then a bound,
 * not an estimate). */
#define DET_REL   0.10
#define DET_ANGLE 0.15
static void determine(Diag *D) {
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
    double t0 = now_s();
    long ns = dt_fit_determination(h->doc, D->rec, np, par, th, h->np, 0, D->n_fit, DET_REL, DET_ANGLE,
                                   h->chi2_fit, D->pool, D->o.nthreads, dc);
    for (int a = 0; a < h->np; a++) {
      h->det[a][0] = dc[2 * a];
      h->det[a][1] = dc[2 * a + 1];
    }
    h->det_done = 1;
    h->nsim += ns;
    D->nsim_total += ns;
    h->wall += now_s() - t0;
  }
  free(par);
  free(th);
  free(dc);
}

/* 1: parameter k of h changes chi2 by at least 1 on both sides of +-10 %. */
static int determined(const dtHypothesis *h, int k) {
  return h->det_done && isfinite(h->det[k][0]) && isfinite(h->det[k][1]) && h->det[k][0] >= 1.0 &&
         h->det[k][1] >= 1.0;
}

static void rank(Diag *D) {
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

/* ------------------------------------------------------------ outputs */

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

static int write_json(const Diag *D, dtError *err) {
  cJSON *j = cJSON_CreateObject();
  const dtRecording *r = D->rec;
  cJSON_AddStringToObject(j, "data", D->o.data_path);
  cJSON_AddStringToObject(j, "model", D->o.model_path ? D->o.model_path : "");
  if (D->o.validate_path)
    cJSON_AddStringToObject(j, "validate", D->o.validate_path);
  else
    cJSON_AddNullToObject(j, "validate");
  json_channels(j, "noise_rms", r, r->sigma);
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
    if (h->det_done) {
      cJSON *dt = cJSON_AddObjectToObject(o, "determination");
      for (int k = 0; k < h->np; k++) {
        cJSON *e = cJSON_AddObjectToObject(dt, h->key[k]);
        add_num(e, "step", h->par[k].tr == DT_TR_ANGLE ? DET_ANGLE : DET_REL);
        cJSON_AddStringToObject(e, "step_kind", h->par[k].tr == DT_TR_ANGLE ? "absolute (rad)" : "relative");
        add_num(e, "dchi2_down", h->det[k][0]);
        add_num(e, "dchi2_up", h->det[k][1]);
        cJSON_AddBoolToObject(e, "determined", determined(h, k));
      }
    }
    cJSON_AddItemToArray(hs, o);
  }
  cJSON *v = cJSON_AddObjectToObject(j, "verdict");
  if (D->verdict >= 0) {
    cJSON_AddStringToObject(v, "element", D->hyp[D->verdict].element);
    cJSON_AddStringToObject(v, "effect", dt_effect_name(D->hyp[D->verdict].effect));
  } else {
    cJSON_AddNullToObject(v, "element");
    cJSON_AddStringToObject(v, "effect", "none");
  }
  cJSON_AddStringToObject(j, "augmented_model", D->aug_path);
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
  cJSON *ti = cJSON_AddObjectToObject(j, "timing");
  add_num(ti, "total_s", now_s() - D->t0);
  add_num(ti, "cpu_s", cpu_s() - D->cpu0);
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
  char *s = cJSON_Print(j);
  cJSON_Delete(j);
  int rcw = 0;
  FILE *f = s ? fopen(D->o.json_path, "w") : NULL;
  if (!f || fputs(s, f) < 0 || fputc('\n', f) == EOF) rcw = 1;
  if (f && fclose(f)) rcw = 1;
  free(s);
  if (rcw) return dt_error_set(err, DT_ERR_IO, NULL, 0, 0, NULL, "cannot write '%s'", D->o.json_path);
  return 0;
}

static void print_summary(const Diag *D) {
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
  if (D->verdict >= 0) {
    const dtHypothesis *h = &D->hyp[D->verdict];
    fprintf(o, "\nverdict: %s at %s (BIC gain %.1f, held-out chi2 drop %.1f)\n", dt_effect_name(h->effect),
            h->element, h->bic_gain, h->dchi2_val);
    for (int k = 0; k < h->np && h->det_done; k++) {
      const char *step = h->par[k].tr == DT_TR_ANGLE ? "0.15 rad" : "10 %";
      if (determined(h, k)) {
        fprintf(o, "  %s = %.5g: determined (chi2 +%.1f / +%.1f for -/+ %s)\n", h->key[k],
                dt_diag_reported(h, k), h->det[k][0], h->det[k][1], step);
      } else {
        int flat_up = !(h->det[k][1] >= 1.0), flat_dn = !(h->det[k][0] >= 1.0);
        fprintf(o, "  %s = %.5g: NOT determined by the record (chi2 %+.2f / %+.2f for -/+ %s)%s\n", h->key[k],
                dt_diag_reported(h, k), h->det[k][0], h->det[k][1], step,
                flat_up && !flat_dn ? ": only a lower bound"
                                    : (flat_dn && !flat_up ? ": only an upper bound" : ""));
      }
    }
  } else {
    fprintf(o, "\nverdict: none\n");
  }
  fprintf(o, "augmented model: %s\n", D->aug_path);
  fprintf(o,
          "time: %.1f s, CPU %.1f s (nominal simulation %.2f s, screening %.1f s with %ld simulations, "
          "refinement %.1f s with %ld, fits %.1f s); %ld simulations\n",
          now_s() - D->t0, cpu_s() - D->cpu0, D->wall_nominal, D->wall_screen, D->nsim_screen, D->wall_refine,
          D->nsim_refine, D->wall_fits, D->nsim_total);
}

static int write_augmented(Diag *D, dtError *err) {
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
  }
  if (!rc) rc = dt_fit_write_doc(d, D->aug_path, err);
  if (rc && err && err->code != DT_ERR_MEMORY) err->code = DT_ERR_IO;
  dt_doc_free(d);
  return rc;
}

static void augmented_name(Diag *D) {
  if (D->o.augmented_path) {
    snprintf(D->aug_path, sizeof D->aug_path, "%s", D->o.augmented_path);
    return;
  }
  const char *m = D->o.model_path ? D->o.model_path : "model.yaml";
  const char *base = strrchr(m, '/');
  base = base ? base + 1 : m;
  size_t len = strlen(base);
  const char *dot = strrchr(base, '.');
  if (dot && (strcmp(dot, ".yaml") == 0 || strcmp(dot, ".yml") == 0)) len = (size_t)(dot - base);
  char dir[PATH_MAX] = ".";
  if (D->o.json_path) {
    snprintf(dir, sizeof dir, "%s", D->o.json_path);
    char *s = strrchr(dir, '/');
    if (s)
      *(s == dir ? s + 1 : s) = '\0';
    else
      snprintf(dir, sizeof dir, ".");
  }
  /* assembled piecewise: every part is bounded by the buffer (no truncation
   * warnings from a computed precision) */
  size_t cap = sizeof D->aug_path, n = 0;
  D->aug_path[0] = '\0';
  if (strcmp(dir, ".") != 0) {
    size_t dl = strlen(dir);
    if (dl > cap - 2) dl = cap - 2;
    memcpy(D->aug_path, dir, dl);
    D->aug_path[dl] = '/';
    n = dl + 1;
  }
  size_t suffix = strlen(".diagnosed.yaml");
  size_t bl = (size_t)len;
  if (n + bl + suffix + 1 > cap) bl = cap > n + suffix + 1 ? cap - n - suffix - 1 : 0;
  memcpy(D->aug_path + n, base, bl);
  memcpy(D->aug_path + n + bl, ".diagnosed.yaml", suffix + 1);
}

/* ------------------------------------------------------------ main */

static void diag_free(Diag *D) {
  for (int k = 0; k < D->nhyp; k++) dt_diag_hyp_free(&D->hyp[k]);
  free(D->hyp);
  free(D->order);
  free(D->fit_list);
  nominal_free(&D->nom);
  dt_doc_free(D->base);
  dt_model_free(D->model);
  dt_recording_free(D->rec);
  dt_recording_free(D->val);
  free(D->freep);
  free(D->free_theta);
  free(D->yhat_nom);
  free(D->yhat_val_nom);
  free(D->nrmse_nom);
  free(D->nrmse_val_nom);
  free(D->ct);
  free(D->win_t);
  free(D->win_ratio);
  free(D->win_after);
  free(D->sev);
  union_free(D->uni);
  dt_sim_pool_free(D->pool);
}

int dt_diagnose(const dtDoc *doc, const dtDiagOptions *opt, dtError *err) {
  Diag Dd, *D = &Dd;
  memset(D, 0, sizeof *D);
  D->o = *opt;
  D->t0 = now_s();
  D->cpu0 = cpu_s();
  D->verdict = -1;
  if (D->o.nthreads <= 0) D->o.nthreads = 2;
  if (D->o.budget_s <= 0) D->o.budget_s = 50;
  if (D->o.max_fits <= 0) D->o.max_fits = 3;
  if (!(D->o.holdout > 0 && D->o.holdout < 0.9)) D->o.holdout = 0.25;
  int rc = 0;
  D->pool = dt_sim_pool_new(D->o.nthreads);
  D->base = dt_doc_clone(doc);
  if (!D->base) {
    rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
    goto done;
  }
  D->model = dt_model_compile(D->base, err);
  if (!D->model) {
    rc = err && err->code ? err->code : DT_ERR_INPUT;
    goto done;
  }
  D->rec = dt_recording_load(D->o.data_path, D->model, D->base, 64, err);
  if (!D->rec) {
    rc = err && err->code ? err->code : DT_ERR_INPUT;
    goto done;
  }
  if (D->rec->note[0]) LOG(D, "%s: %s\n", D->o.data_path, D->rec->note);
  D->n = D->rec->n;
  D->nch = D->rec->nch;
  if (D->o.validate_path) {
    D->val = dt_recording_load(D->o.validate_path, D->model, D->base, 32, err);
    if (!D->val) {
      rc = err && err->code ? err->code : DT_ERR_INPUT;
      goto done;
    }
    if (D->val->note[0]) LOG(D, "%s: %s\n", D->o.validate_path, D->val->note);
    char dreal[PATH_MAX], vreal[PATH_MAX];
    if (realpath(D->o.data_path, dreal) && realpath(D->o.validate_path, vreal)) {
      snprintf(D->swap_from, sizeof D->swap_from, "%s", dreal);
      snprintf(D->swap_to, sizeof D->swap_to, "%s", vreal);
      /* only when a table load of the model reads the data file */
      dtDoc *probe = dt_doc_clone(D->base);
      D->swap =
          probe && swap_tables(probe->root, D->base->dir ? D->base->dir : ".", D->swap_from, D->swap_to) > 0;
      dt_doc_free(probe);
    }
    D->n_fit = D->n;
    if (!D->swap) D->uni = union_times(D->rec, D->val);
  } else {
    D->n_fit = (long)floor((1 - D->o.holdout) * (double)D->n);
    D->v0 = D->n_fit;
    D->v1 = D->n;
  }
  if (D->n_fit < 48 || (!D->val && D->n - D->n_fit < 16)) {
    rc = dt_error_set(err, DT_ERR_INPUT, D->o.data_path, 0, 0, NULL,
                      "recording too short to diagnose: %ld rows", D->n);
    goto done;
  }
  /* screening window: the first 20 % of the fit window (at least 1000 rows) */
  D->n_s = (long)(0.2 * (double)D->n_fit);
  if (D->n_s < 1000) D->n_s = D->n_fit < 1000 ? D->n_fit : 1000;
  augmented_name(D);
  /* outputs must be writable before a minute is spent */
  {
    const char *outs[2] = {D->aug_path, D->o.json_path};
    for (int k = 0; k < 2; k++) {
      if (!outs[k]) continue;
      char dir[PATH_MAX];
      snprintf(dir, sizeof dir, "%s", outs[k]);
      char *sl = strrchr(dir, '/');
      if (sl)
        *(sl == dir ? sl + 1 : sl) = '\0';
      else
        snprintf(dir, sizeof dir, ".");
      if (access(dir, W_OK) != 0) {
        rc =
            dt_error_set(err, DT_ERR_IO, NULL, 0, 0, NULL,
                         "cannot write '%s': directory '%s' does not exist or is not writable", outs[k], dir);
        goto done;
      }
    }
  }
  D->yhat_nom = alloc_y(D->rec);
  D->nrmse_nom = calloc((size_t)D->nch, sizeof *D->nrmse_nom);
  if (D->val) D->yhat_val_nom = alloc_y(D->val);
  if (!D->yhat_nom || !D->nrmse_nom || (D->val && !D->yhat_val_nom)) {
    rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
    goto done;
  }
  /* user-free parameters: fitted in the nominal model first */
  if (D->o.nfree > 0) {
    D->nfree = D->o.nfree;
    D->freep = calloc((size_t)D->nfree, sizeof *D->freep);
    D->free_theta = calloc((size_t)D->nfree, sizeof *D->free_theta);
    if (!D->freep || !D->free_theta) {
      rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
      goto done;
    }
    for (int k = 0; k < D->nfree; k++) {
      double v;
      if ((rc = dt_doc_get_number(D->base, D->o.free_paths[k], &v, err))) goto done;
      if ((rc = dt_fit_param_init(&D->freep[k], D->o.free_paths[k], v, NULL, NULL, err))) goto done;
    }
    dtFitOptions fo = {.i1 = D->n_fit, .nthreads = D->o.nthreads, .max_fev = 20};
    dtFitResult fr;
    LOG(D, "fitting the free parameters in the nominal model\n");
    if ((rc = dt_fit_run(D->base, D->rec, D->nfree, D->freep, &fo, &fr, err))) goto done;
    D->nsim_total += fr.nsim;
    for (int k = 0; k < D->nfree; k++) {
      D->free_theta[k] = fr.theta[k];
      dt_doc_set_number(D->base, D->freep[k].path, fr.theta[k], 0, NULL);
    }
    dt_fit_result_free(&fr);
  }
  LOG(D, "nominal simulation (%ld rows)\n", D->n);
  if ((rc = run_nominal(D, err))) {
    if (rc == DT_ERR_SOLVER && err) {
      char msg[sizeof err->msg];
      snprintf(msg, sizeof msg, "the model fails to simulate: %.990s", err->msg);
      snprintf(err->msg, sizeof err->msg, "%s", msg);
    }
    goto done;
  }
  /* noise levels from the nominal residual where that is smaller (signal
   * content the model explains no longer inflates them) */
  dt_recording_refine_sigma(D->rec, D->yhat_nom, D->n, NULL);
  if (D->val && D->uni) dt_recording_refine_sigma(D->val, D->yhat_val_nom, D->val->n, NULL);
  D->chi2_full_nom = dt_fit_chi2(D->rec, D->yhat_nom, 0, D->n, NULL, NULL);
  D->chi2_fit_nom = dt_fit_chi2(D->rec, D->yhat_nom, 0, D->n_fit, NULL, NULL);
  D->chi2_s_nom = dt_fit_chi2(D->rec, D->yhat_nom, 0, D->n_s, NULL, NULL);
  dt_fit_nrmse(D->rec, D->yhat_nom, 0, D->n, D->nrmse_nom);
  if (D->val && D->uni) {
    D->chi2_val_nom = dt_fit_chi2(D->val, D->yhat_val_nom, 0, D->val->n, NULL, NULL);
  } else if (D->val) {
    dtDoc *vd = val_doc(D, D->base);
    if (!vd) {
      rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
      goto done;
    }
    dtSimJob j = {.doc = vd, .rec = D->val, .nrows = D->val->n, .yhat = D->yhat_val_nom};
    dt_sim_pool_run(D->pool, &j, 1, 1);
    D->nsim_total++;
    dt_doc_free(vd);
    if (j.rc) {
      if (err) *err = j.err;
      rc = j.rc;
      goto done;
    }
    dt_recording_refine_sigma(D->val, D->yhat_val_nom, D->val->n, NULL);
    D->chi2_val_nom = dt_fit_chi2(D->val, D->yhat_val_nom, 0, D->val->n, NULL, NULL);
  } else {
    D->chi2_val_nom = dt_fit_chi2(D->rec, D->yhat_nom, D->v0, D->v1, NULL, NULL);
  }
  channel_tests(D);
  spectral_peaks(D);
  time_windows(D);
  state_evidence(D);
  mesh_orders(D);
  if (!D->noise_only) {
    int nh = dt_diag_candidates(&D->nom, &D->hyp, err);
    if (nh < 0) {
      rc = -nh;
      goto done;
    }
    D->nhyp = nh;
    if ((rc = screen(D, err))) goto done;
    fit_hypotheses(D);
  }
  rank(D);
  determine(D);
  LOG(D, "done: %ld simulations\n", D->nsim_total);
  /* time windows after the change */
  if (D->verdict >= 0 && D->hyp[D->verdict].yhat_full) {
    double *e = row_energy(D, D->hyp[D->verdict].yhat_full);
    for (int w = 0; e && w < D->nwin; w++) {
      long a = D->n * w / D->nwin, b = D->n * (w + 1) / D->nwin;
      double s = 0;
      for (long i = a; i < b; i++) s += e[i];
      D->win_after[w] = sqrt(s / (double)(b - a) / D->nch);
    }
    free(e);
  }
  if ((rc = write_augmented(D, err))) goto done;
  if (D->o.report_dir) {
    mkdir(D->o.report_dir, 0777);
    const dtHypothesis *vh = D->verdict >= 0 ? &D->hyp[D->verdict] : NULL;
    const char *sel = vh ? vh->element : NULL;
    const double *sT = NULL;
    for (int k = 0; sel && k < D->nom.nelem; k++)
      if (strcmp(D->nom.ename[k], sel) == 0) sT = D->nom.T[k];
    if (!sT && D->nom.nelem > 0) {
      /* the element with the strongest screening evidence */
      double bs = -1;
      for (int k = 0; k < D->nhyp; k++)
        for (int e = 0; e < D->nom.nelem; e++)
          if (strcmp(D->nom.ename[e], D->hyp[k].element) == 0 && D->nom.T[e] && D->hyp[k].score > bs) {
            bs = D->hyp[k].score;
            sT = D->nom.T[e];
            sel = D->nom.ename[e];
          }
    }
    dtDiagPlotData pd = {.rec = D->rec,
                         .model = D->model,
                         .yhat_nom = D->yhat_nom,
                         .yhat_aug = vh ? vh->yhat_full : NULL,
                         .aug_label = vh ? vh->label : NULL,
                         .win_t = D->win_t,
                         .win_ratio = D->win_ratio,
                         .win_ratio_after = D->win_after,
                         .nwin = D->nwin,
                         .state_element = sT ? sel : NULL,
                         .state_T = sT};
    dtError perr;
    dt_error_clear(&perr);
    if (dt_diag_plots(D->o.report_dir, &pd, &perr)) {
      rc = dt_error_set(err, DT_ERR_IO, NULL, 0, 0, NULL, "report: %s", perr.msg);
      goto done;
    }
  }
  if (D->o.json_path && (rc = write_json(D, err))) goto done;
  print_summary(D);
done:
  diag_free(D);
  return rc;
}
