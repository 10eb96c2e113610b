/* dtsim diagnose: nominal simulation, noise test, localisation, screening
 * and fitting of hypotheses, verdict and outputs (see dt_diagnose.h). */
#include "dt_diag_internal.h"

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

#include "../core/dt_file_write.h"
#include "../elements/dt_element.h"
#include "../models/dt_loader.h"
#include "../models/dt_param.h"
#include "dt_residual.h"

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
    free(nm->T[i]);
    free(nm->rel[i]);
    free(nm->wrel[i]);
  }
  free(nm->iname);
  free(nm->w);
  free(nm->q);
  free(nm->ename);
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
  double t0 = dt_diag_now(), c0 = dt_diag_cpu();
  /* the nominal model with localisation sensors, compiled once here (all
   * compiles happen on the calling thread: UDUNITS-2's parser is not
   * thread-safe) */
  dtDoc *ld = loc_doc(D->base);
  if (!ld) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  dtError lerr;
  dtModel *lm = dt_model_compile(ld, &lerr); /* NULL: an element type without those sensors */
  dt_doc_free(ld);
  const dtRecording *rr = D->uni ? D->uni : D->rec;
  double *yu = D->uni ? dt_diag_alloc_y(D->uni) : D->yhat_nom;
  if (!yu) {
    dt_model_free(lm);
    return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  }
  dtSimJob j = {.model = lm ? lm : D->model, .rec = rr, .nrows = rr->n, .yhat = yu, .keep_result = 1};
  dt_sim_pool_run(D->pool, &j, 1, 1);
  D->nsim_total++;
  if (j.rc) {
    dt_model_free(lm);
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
  nm->T = calloc((size_t)ne + 1, sizeof *nm->T);
  nm->rel = calloc((size_t)ne + 1, sizeof *nm->rel);
  nm->wrel = calloc((size_t)ne + 1, sizeof *nm->wrel);
  nm->iname = calloc((size_t)ni + 1, sizeof *nm->iname);
  nm->w = calloc((size_t)ni + 1, sizeof *nm->w);
  nm->q = calloc((size_t)ni + 1, sizeof *nm->q);
  int rc = 0;
  if (!nm->ename || !nm->T || !nm->rel || !nm->wrel || !nm->iname || !nm->w || !nm->q) {
    rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  } else {
    for (int i = 0; i < ne; i++) {
      const char *nmn = els->keys[i]->str;
      nm->ename[i] = strdup(nmn);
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
  dt_model_free(lm);
  D->wall_nominal = dt_diag_now() - t0;
  D->cpu_nominal = dt_diag_cpu() - c0;
  if (!(D->cpu_nominal > 0)) D->cpu_nominal = D->wall_nominal;
  return rc;
}

/* Each hypothesis' tree compiled once, here on the calling thread (UDUNITS-2
 * is not thread-safe); every simulation of it then runs on a clone with its
 * parameters set through handles. */
static void compile_hypotheses(Diag *D) {
  for (int k = 0; k < D->nhyp; k++) {
    dtHypothesis *h = &D->hyp[k];
    dtError e;
    dt_error_clear(&e);
    h->model = dt_model_compile(h->doc, &e);
    if (!h->model) {
      snprintf(h->note, sizeof h->note, "the changed model does not compile: %.200s", e.msg);
      continue;
    }
    if (D->swap) {
      dtDoc *vd = val_doc(D, h->doc);
      h->vmodel = vd ? dt_model_compile(vd, &e) : NULL;
      dt_doc_free(vd);
    }
  }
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

/* The validation record (or the held-out part of the record), the fit and
 * screening windows, the augmented model's name; the outputs checked
 * writable.  0 or an error. */
static int set_windows(Diag *D, dtError *err) {
  int rc = 0;
  if (D->o.validate_path) {
    D->val = dt_recording_load(D->o.validate_path, D->model, D->base, 32, err);
    if (!D->val) {
      rc = err && err->code ? err->code : DT_ERR_INPUT;
      return rc;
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
    return rc;
  }
  /* screening window: the first 20 % of the fit window (at least 1000 rows) */
  D->n_s = (long)(0.2 * (double)D->n_fit);
  if (D->n_s < 1000) D->n_s = D->n_fit < 1000 ? D->n_fit : 1000;
  augmented_name(D);
  /* outputs must be writable before a minute is spent */
  const char *outs[2] = {D->aug_path, D->o.json_path};
  for (int k = 0; k < 2; k++)
    if (outs[k] && (rc = dt_file_check(outs[k], err))) return rc;
  return 0;
}

/* The user's --free parameters fitted in the nominal model first; their
 * values go into the model and the tree the hypotheses start from. */
static int fit_free(Diag *D, dtError *err) {
  int rc = 0;
  D->nfree = D->o.nfree;
  D->freep = calloc((size_t)D->nfree, sizeof *D->freep);
  D->free_theta = calloc((size_t)D->nfree, sizeof *D->free_theta);
  if (!D->freep || !D->free_theta) {
    rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
    return rc;
  }
  for (int k = 0; k < D->nfree; k++) {
    double v;
    dtParam hf;
    if ((rc = dt_param_find(D->model, D->o.free_paths[k], &hf, err))) return rc;
    v = dt_param_get(D->model, &hf);
    if ((rc = dt_fit_param_init(&D->freep[k], D->o.free_paths[k], v, NULL, NULL, err))) return rc;
  }
  dtFitOptions fo = {.i1 = D->n_fit, .nthreads = D->o.nthreads, .max_fev = 20};
  dtFitResult fr;
  LOG(D, "fitting the free parameters in the nominal model\n");
  if ((rc = dt_fit_run(D->model, D->rec, D->nfree, D->freep, &fo, &fr, err))) return rc;
  D->nsim_total += fr.nsim;
  /* the fitted values in the model and in the tree the hypotheses start from */
  for (int k = 0; k < D->nfree; k++) {
    D->free_theta[k] = fr.theta[k];
    dtParam hf;
    if (dt_param_find(D->model, D->freep[k].path, &hf, NULL) == 0)
      dt_param_set(D->model, &hf, fr.theta[k], NULL);
    dt_doc_set_number(D->base, D->freep[k].path, fr.theta[k], 1, NULL);
  }
  dt_fit_result_free(&fr);
  return 0;
}

/* The --report directory: the recording against the nominal and augmented
 * models, the residual per time window, the contact state of the verdict's
 * element (else the one with the strongest evidence), the profiles. */
static int write_report(Diag *D, dtError *err) {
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
  if (dt_diag_plots(D->o.report_dir, &pd, &perr) || dt_diag_profile_plots(D, D->o.report_dir, &perr))
    return dt_error_set(err, DT_ERR_IO, NULL, 0, 0, NULL, "report: %s", perr.msg);
  return 0;
}

/* The nominal model's residual on the record and the held-out data (the
 * validation record simulated on its own when its time base differs), the
 * noise levels refined from it.  0 or an error. */
static int nominal_residual(Diag *D, dtError *err) {
  int rc = 0;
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
    dtModel *vm = vd ? dt_model_compile(vd, err) : NULL;
    dt_doc_free(vd);
    if (!vm) {
      rc = err && err->code ? err->code : dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
      return rc;
    }
    dtSimJob j = {.model = vm, .rec = D->val, .nrows = D->val->n, .yhat = D->yhat_val_nom};
    dt_sim_pool_run(D->pool, &j, 1, 1);
    D->nsim_total++;
    dt_model_free(vm);
    if (j.rc) {
      if (err) *err = j.err;
      rc = j.rc;
      return rc;
    }
    dt_recording_refine_sigma(D->val, D->yhat_val_nom, D->val->n, NULL);
    D->chi2_val_nom = dt_fit_chi2(D->val, D->yhat_val_nom, 0, D->val->n, NULL, NULL);
  } else {
    D->chi2_val_nom = dt_fit_chi2(D->rec, D->yhat_nom, D->v0, D->v1, NULL, NULL);
  }
  return 0;
}

int dt_diagnose(const dtDoc *doc, const dtDiagOptions *opt, dtError *err) {
  Diag Dd, *D = &Dd;
  memset(D, 0, sizeof *D);
  D->o = *opt;
  D->t0 = dt_diag_now();
  D->cpu0 = dt_diag_cpu();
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
  if ((rc = set_windows(D, err))) goto done;
  D->yhat_nom = dt_diag_alloc_y(D->rec);
  D->nrmse_nom = calloc((size_t)D->nch, sizeof *D->nrmse_nom);
  if (D->val) D->yhat_val_nom = dt_diag_alloc_y(D->val);
  if (!D->yhat_nom || !D->nrmse_nom || (D->val && !D->yhat_val_nom)) {
    rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
    goto done;
  }
  /* user-free parameters: fitted in the nominal model first */
  if (D->o.nfree > 0 && (rc = fit_free(D, err))) goto done;
  LOG(D, "nominal simulation (%ld rows)\n", D->n);
  if ((rc = run_nominal(D, err))) {
    if (rc == DT_ERR_SOLVER && err) {
      char msg[sizeof err->msg];
      snprintf(msg, sizeof msg, "the model fails to simulate: %.990s", err->msg);
      snprintf(err->msg, sizeof err->msg, "%s", msg);
    }
    goto done;
  }
  if ((rc = nominal_residual(D, err))) goto done;
  dt_diag_channel_tests(D);
  dt_diag_spectral_peaks(D);
  dt_diag_time_windows(D);
  dt_diag_state_evidence(D);
  dt_diag_mesh_orders(D);
  if (!D->noise_only) {
    int nh = dt_diag_candidates(&D->nom, &D->hyp, err);
    if (nh < 0) {
      rc = -nh;
      goto done;
    }
    D->nhyp = nh;
    compile_hypotheses(D);
    if ((rc = dt_diag_screen(D, err))) goto done;
    dt_diag_fit_hypotheses(D);
  }
  dt_diag_rank(D);
  dt_diag_determine(D);
  /* what the record determines about the verdict: joint refit, profiles */
  dt_diag_refit(D);
  dt_diag_identify(D);
  LOG(D, "done: %ld simulations\n", D->nsim_total);
  /* time windows after the change */
  if (D->verdict >= 0 && D->hyp[D->verdict].yhat_full) {
    double *e = dt_diag_row_energy(D, D->hyp[D->verdict].yhat_full);
    for (int w = 0; e && w < D->nwin; w++) {
      long a = D->n * w / D->nwin, b = D->n * (w + 1) / D->nwin;
      double s = 0;
      for (long i = a; i < b; i++) s += e[i];
      D->win_after[w] = sqrt(s / (double)(b - a) / D->nch);
    }
    free(e);
  }
  if ((rc = dt_diag_write_augmented(D, err))) goto done;
  if (D->o.report_dir && (rc = write_report(D, err))) goto done;
  if (D->o.json_path && (rc = dt_diag_write_json(D, err))) goto done;
  dt_diag_print_summary(D);
done:
  diag_free(D);
  return rc;
}
