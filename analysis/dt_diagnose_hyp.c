/* dtsim diagnose: the catalogue of hypotheses (place, effect).  Each
 * candidate is the nominal tree plus one change, with the parameters of the
 * change, one or two probe values for the screening and the rule that turns
 * the probe coefficients into start values (see dt_diagnose.h). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../models/dt_model_api.h"
#include "../models/dt_param.h"
#include "dt_diagnose.h"

#define PROBE_FACTOR 1.5 /* recalibration probes: value x 1.5 */

const char *dt_effect_name(dtEffect e) {
  switch (e) {
    case DT_FX_SPLINE_CLEARANCE: return "spline_clearance";
    case DT_FX_MESH_BACKLASH: return "mesh_backlash";
    case DT_FX_MESH_STIFFNESS: return "mesh_stiffness_variation";
    case DT_FX_FRICTION: return "coulomb_friction";
    case DT_FX_COMPLIANCE: return "missing_compliance";
    case DT_FX_HARMONIC: return "excitation_harmonic";
    case DT_FX_RECALIBRATE: return "recalibrate";
    default: return "none";
  }
}

void dt_diag_hyp_free(dtHypothesis *h) {
  if (!h) return;
  dt_doc_free(h->doc);
  dt_model_free(h->model);
  dt_model_free(h->vmodel);
  free(h->chsens);
  free(h->free_theta);
  free(h->nrmse_after);
  free(h->nrmse_val);
  free(h->yhat_full);
  free(h->jac);
  free(h->r0);
  dt_fit_uncert_free(&h->unc);
  dt_profile_free(&h->prof);
  memset(h, 0, sizeof *h);
}

double dt_diag_reported(const dtHypothesis *h, int k) {
  const double *th = h->fitted ? h->theta : h->init;
  return h->kscale[k] * dt_fit_report_value(&h->par[k], th[k]);
}

/* ------------------------------------------------------------ tree helpers */

static dtNode *elem_node(dtDoc *d, const char *name) {
  dtNode *els = d && d->root ? dt_node_get(d->root, "elements") : NULL;
  return els ? dt_node_get(els, name) : NULL;
}

static const char *sget(const dtNode *map, const char *key) {
  const dtNode *n = map ? dt_node_get(map, key) : NULL;
  return n && n->kind == DT_NODE_SCALAR ? n->str : NULL;
}

static int sset(dtNode *map, const char *key, const char *text) {
  dtNode *v = dt_node_new_scalar(text, map->file, map->line, map->column);
  if (!v) return -1;
  if (dt_node_map_set(map, key, v)) {
    dt_node_free(v);
    return -1;
  }
  return 0;
}

static int nset(dtNode *map, const char *key, double x) {
  char b[64];
  snprintf(b, sizeof b, "%.17g", x);
  return sset(map, key, b);
}

/* SI value at path in the compiled nominal model (a parameter handle), or
 * a plain number of the tree (counts such as a spline's teeth, which are
 * structure, not parameters); dflt when neither has it. */
static double num_at(const dtDiagNominal *nom, const char *path, double dflt) {
  dtParam h;
  if (nom->model && dt_param_find(nom->model, path, &h, NULL) == 0) return dt_param_get(nom->model, &h);
  double v;
  dtNode *n = dt_doc_find_path((dtDoc *)nom->doc, path, NULL);
  if (n && dt_node_number(n, &v, path, NULL, NULL) == 0) return v;
  return dflt;
}

static double rms_of(const double *x, long n) {
  if (!x || n <= 0) return 0;
  double s = 0;
  for (long i = 0; i < n; i++) s += x[i] * x[i];
  return sqrt(s / (double)n);
}

static int trace_index(char **names, int n, const char *name) {
  for (int i = 0; i < n; i++)
    if (names[i] && strcmp(names[i], name) == 0) return i;
  return -1;
}

/* Torque scale at an inertia: the largest rms torque of the elements on it. */
static double torque_scale(const dtDiagNominal *nom, const char *inertia) {
  double s = 0;
  const dtNode *els = dt_node_get(nom->doc->root, "elements");
  for (size_t i = 0; els && els->kind == DT_NODE_MAP && i < els->n; i++) {
    const char *f = sget(els->items[i], "from"), *t = sget(els->items[i], "to");
    if (!((f && strcmp(f, inertia) == 0) || (t && strcmp(t, inertia) == 0))) continue;
    int k = trace_index(nom->ename, nom->nelem, els->keys[i]->str);
    if (k >= 0 && nom->T[k]) s = fmax(s, rms_of(nom->T[k], nom->rec->n));
  }
  return s;
}

/* A name not used by an inertia or an element. */
static void unique_name(const dtDoc *d, const char *base, char *out, size_t size) {
  const dtNode *els = dt_node_get(d->root, "elements"), *ins = dt_node_get(d->root, "inertias");
  for (int k = 0; k < 1000; k++) {
    if (k == 0)
      snprintf(out, size, "%s", base);
    else
      snprintf(out, size, "%s_%d", base, k);
    if ((!els || !dt_node_get(els, out)) && (!ins || !dt_node_get(ins, out))) return;
  }
}

/* ------------------------------------------------------------ building */

typedef struct {
  dtHypothesis *h;
  int n, cap;
} HypList;

static dtHypothesis *push(HypList *L, const dtDiagNominal *nom, dtEffect fx, const char *element) {
  if (L->n == L->cap) {
    int nc = L->cap ? 2 * L->cap : 32;
    dtHypothesis *nh = realloc(L->h, (size_t)nc * sizeof *nh);
    if (!nh) return NULL;
    L->h = nh;
    L->cap = nc;
  }
  dtHypothesis *h = &L->h[L->n];
  memset(h, 0, sizeof *h);
  h->effect = fx;
  snprintf(h->element, sizeof h->element, "%s", element);
  h->doc = dt_doc_clone(nom->doc);
  if (!h->doc) return NULL;
  L->n++;
  return h;
}

static void drop_last(HypList *L) {
  if (L->n <= 0) return;
  dt_diag_hyp_free(&L->h[L->n - 1]);
  L->n--;
}

/* Add parameter path (key reported as `key` times kscale) starting at start. */
static int add_par(dtHypothesis *h, const char *path, const char *key, double start, double kscale,
                   const double *lo, const double *hi) {
  if (h->np >= DT_HYP_MAXP) return -1;
  dtError e;
  dt_error_clear(&e);
  if (dt_fit_param_init(&h->par[h->np], path, start, lo, hi, &e)) return -1;
  if (dt_doc_set_number(h->doc, path, h->par[h->np].start, 0, &e)) return -1;
  snprintf(h->key[h->np], sizeof h->key[0], "%s", key);
  h->kscale[h->np] = kscale;
  h->init[h->np] = h->par[h->np].start;
  h->np++;
  return 0;
}

/* Probe k: the start vector with parameter j set to v (j < 0: unchanged). */
static void set_probe(dtHypothesis *h, int k, int j, double v) {
  for (int a = 0; a < h->np; a++) h->probe[k][a] = h->par[a].start;
  if (j >= 0) h->probe[k][j] = v;
  if (k + 1 > h->nprobe) h->nprobe = k + 1;
}

/* Recalibration of the existing parameters keys of element (or inertia)
 * name: one candidate per value present and > 0. */
static int add_recalibrate(HypList *L, const dtDiagNominal *nom, const char *name, const char *const *keys) {
  for (int i = 0; keys && keys[i]; i++) {
    char path[300];
    snprintf(path, sizeof path, "%s.%s", name, keys[i]);
    double v = num_at(nom, path, 0);
    if (!(v > 0)) continue;
    dtHypothesis *h = push(L, nom, DT_FX_RECALIBRATE, name);
    if (!h) return -1;
    if (add_par(h, path, keys[i], v, 1.0, NULL, NULL)) {
      drop_last(L);
      continue;
    }
    set_probe(h, 0, 0, v * PROBE_FACTOR);
    h->probe_mode = 1;
    h->init_kind = IK_LOGSTEP;
    snprintf(h->label, sizeof h->label, "recalibrate %s.%s", name, keys[i]);
  }
  return 0;
}

/* The softest torsional stiffness (dtElemType.stiffness_at: shafts,
 * compliant splines, meshes as k r^2 on the shared wheel) of the elements
 * next to element `self` (sharing one of its inertias); 0: none. */
static double neighbour_stiffness(const dtDiagNominal *nom, const dtElem *self) {
  const dtModel *m = nom->model;
  double kmin = 0;
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    if (el == self || el->rigid || !el->type->stiffness_at) continue;
    for (int i = 0; i < 2; i++) {
      int x = self->node[i];
      if (x == DT_GROUND || (el->node[0] != x && el->node[1] != x)) continue;
      double k = el->type->stiffness_at(el, el->node[0] == x ? 0 : 1);
      if (k > 0 && (kmin == 0 || k < kmin)) kmin = k;
      break;
    }
  }
  return kmin;
}

static dtEffect effect_of(int kind) {
  switch (kind) {
    case DT_CHANGE_CLEARANCE: return DT_FX_SPLINE_CLEARANCE;
    case DT_CHANGE_BACKLASH: return DT_FX_MESH_BACKLASH;
    case DT_CHANGE_VARIATION: return DT_FX_MESH_STIFFNESS;
    case DT_CHANGE_COMPLIANCE: return DT_FX_COMPLIANCE;
    default: return DT_FX_NONE;
  }
}

/* A change of kind at element el, made by its type in the element's own
 * keys (dtElemType.change); the probes and start rule follow from the kind. */
static int add_change(HypList *L, const dtDiagNominal *nom, const dtElem *el, int kind,
                      const dtChangeHints *hi) {
  dtHypothesis *h = push(L, nom, effect_of(kind), el->name);
  if (!h) return -1;
  dtNode *node = elem_node(h->doc, el->name);
  dtChange c;
  if (!node || el->type->change(el, node, kind, hi, &c)) {
    drop_last(L);
    return 0;
  }
  for (int k = 0; k < c.np; k++) {
    char path[300];
    snprintf(path, sizeof path, "%s.%s", el->name, c.par[k].key);
    if (add_par(h, path, c.par[k].report, c.par[k].start, c.par[k].kscale, NULL, NULL)) {
      drop_last(L);
      return 0;
    }
  }
  double x0 = h->par[0].start;
  if (kind == DT_CHANGE_VARIATION) {
    /* amplitude and phase: the start and a quarter period on */
    set_probe(h, 0, -1, 0);
    set_probe(h, 1, 1, M_PI / 2);
    h->probe_mode = 1;
    h->init_kind = IK_PHASOR;
  } else if (kind == DT_CHANGE_COMPLIANCE) {
    set_probe(h, 0, 0, 4 * x0);
    set_probe(h, 1, 0, x0);
    set_probe(h, 2, 0, x0 / 5);
    /* and where the joint is as stiff as its softest neighbour, when the
     * model's value (a rigid joint's is often a placeholder) is far from
     * that, else a decade further down: the probes must reach a compliance
     * far softer than the model says */
    double knb = neighbour_stiffness(nom, el), ks = h->kscale[0];
    double kp = knb > 0 && ks > 0 ? knb / ks : 0;
    set_probe(h, 3, 0, kp > 0 && (kp > 16 * x0 || kp < x0 / 16) ? kp : x0 / 25);
    h->probe_mode = 0;
    h->init_kind = IK_INV;
  } else if (c.fresh) {
    /* an effect the model lacks may act below or far beyond the elastic
     * motion: probes over three decades */
    set_probe(h, 0, 0, 0.1 * x0);
    set_probe(h, 1, 0, x0);
    set_probe(h, 2, 0, 10 * x0);
    set_probe(h, 3, 0, 100 * x0);
    h->probe_mode = 0;
    h->init_kind = IK_SCALE;
  } else {
    set_probe(h, 0, 0, x0 * PROBE_FACTOR);
    if (h->np > 1) set_probe(h, 1, 1, fmin(h->par[1].start + 0.1, 4.5));
    h->probe_mode = 1;
    h->init_kind = IK_MIXED;
  }
  if (c.label[0])
    snprintf(h->label, sizeof h->label, "%s at %s (%s)", dt_effect_name(h->effect), el->name, c.label);
  else
    snprintf(h->label, sizeof h->label, "%s at %s", dt_effect_name(h->effect), el->name);
  return 0;
}

/* Coulomb friction from `from` to `to` (an inertia or ground), reported at `element`. */
static int add_friction(HypList *L, const dtDiagNominal *nom, const char *element, const char *from,
                        const char *to, double tscale) {
  dtHypothesis *h = push(L, nom, DT_FX_FRICTION, element);
  if (!h) return -1;
  char base[200], fname[240];
  snprintf(base, sizeof base, "friction_%s", element);
  unique_name(h->doc, base, fname, sizeof fname);
  dtNode *els = dt_node_get(h->doc->root, "elements");
  if (!els || els->kind != DT_NODE_MAP) {
    drop_last(L);
    return 0;
  }
  double tp = 0.02 * tscale;
  if (!(tp > 0)) tp = 0.01;
  dtNode *fm = dt_node_new_map(els->file, els->line, els->column);
  if (!fm || dt_node_map_set(els, fname, fm)) {
    dt_node_free(fm);
    return -1;
  }
  if (sset(fm, "type", "friction") || sset(fm, "from", from) || sset(fm, "to", to) || nset(fm, "torque", tp))
    return -1;
  char path[300];
  snprintf(path, sizeof path, "%s.torque", fname);
  if (add_par(h, path, "torque", tp, 1.0, NULL, NULL)) {
    drop_last(L);
    return 0;
  }
  set_probe(h, 0, -1, 0);
  h->probe_mode = 0;
  h->init_kind = IK_SCALE;
  if (strcmp(to, "ground") == 0)
    snprintf(h->label, sizeof h->label, "coulomb_friction at %s (to ground)", element);
  else
    snprintf(h->label, sizeof h->label, "coulomb_friction across %s (%s - %s)", element, from, to);
  return 0;
}

/* A harmonic at f on load l (on inertia `on`). */
static int add_harmonic(HypList *L, const dtDiagNominal *nom, int l, const char *on, double f,
                        double ascale) {
  dtHypothesis *h = push(L, nom, DT_FX_HARMONIC, on);
  if (!h) return -1;
  dtNode *loads = dt_node_get(h->doc->root, "loads");
  dtNode *ld = loads && loads->kind == DT_NODE_SEQ && (size_t)l < loads->n ? loads->items[l] : NULL;
  dtNode *tq = ld && ld->kind == DT_NODE_MAP ? dt_node_get(ld, "torque") : NULL;
  if (!tq) {
    drop_last(L);
    return 0;
  }
  char prefix[200];
  dtNode *hm = dt_node_new_map(tq->file, tq->line, tq->column);
  if (!hm) return -1;
  if (tq->kind == DT_NODE_SCALAR) {
    dtNode *mm = dt_node_new_map(tq->file, tq->line, tq->column);
    dtNode *mean = dt_node_copy(tq), *seq = dt_node_new_seq(tq->file, tq->line, tq->column);
    if (!mm || !mean || !seq || dt_node_map_set(mm, "mean", mean) || dt_node_map_set(mm, "harmonics", seq) ||
        dt_node_seq_append(seq, hm) || dt_node_map_set(ld, "torque", mm))
      return -1;
    snprintf(prefix, sizeof prefix, "loads.%d.torque.harmonics.0", l);
  } else if (tq->kind == DT_NODE_MAP) {
    dtNode *seq = dt_node_get(tq, "harmonics");
    if (!seq) {
      seq = dt_node_new_seq(tq->file, tq->line, tq->column);
      if (!seq || dt_node_map_set(tq, "harmonics", seq)) return -1;
    }
    if (seq->kind != DT_NODE_SEQ) {
      dt_node_free(hm);
      drop_last(L);
      return 0;
    }
    if (dt_node_seq_append(seq, hm)) return -1;
    snprintf(prefix, sizeof prefix, "loads.%d.torque.harmonics.%zu", l, seq->n - 1);
  } else {
    dtNode *wm = dt_node_new_map(tq->file, tq->line, tq->column);
    dtNode *seq = dt_node_new_seq(tq->file, tq->line, tq->column);
    if (!wm || !seq || dt_node_map_set(wm, "harmonics", seq) || dt_node_seq_append(seq, hm) ||
        dt_node_seq_append(tq, wm))
      return -1;
    snprintf(prefix, sizeof prefix, "loads.%d.torque.%zu.harmonics.0", l, tq->n - 1);
  }
  double ap = 0.02 * ascale;
  if (!(ap > 0)) ap = 0.01;
  if (nset(hm, "freq", f) || nset(hm, "amp", ap) || nset(hm, "phase", 0)) return -1;
  char pf[300], pa[300], pp[300];
  snprintf(pf, sizeof pf, "%s.freq", prefix);
  snprintf(pa, sizeof pa, "%s.amp", prefix);
  snprintf(pp, sizeof pp, "%s.phase", prefix);
  double flo = fmax(f - 1.5 * nom->df, 0.5 * f), fhi = f + 1.5 * nom->df;
  if (add_par(h, pa, "amp", ap, 1.0, NULL, NULL) || add_par(h, pp, "phase", 0.0, 1.0, NULL, NULL) ||
      add_par(h, pf, "freq", f, 1.0, &flo, &fhi)) {
    drop_last(L);
    return 0;
  }
  set_probe(h, 0, -1, 0);
  set_probe(h, 1, 1, M_PI / 2);
  h->probe_mode = 1;
  h->init_kind = IK_PHASOR;
  snprintf(h->label, sizeof h->label, "excitation_harmonic %.4g Hz on load %d (on %s)", f, l, on);
  return 0;
}

/* Frequencies of the harmonics a load already has. */
static int load_harmonics(const dtNode *tq, double *f, int cap) {
  int n = 0;
  if (!tq) return 0;
  if (tq->kind == DT_NODE_SEQ) {
    for (size_t i = 0; i < tq->n && n < cap; i++) n += load_harmonics(tq->items[i], f + n, cap - n);
    return n;
  }
  if (tq->kind != DT_NODE_MAP) return 0;
  const dtNode *hs = dt_node_get(tq, "harmonics");
  for (size_t i = 0; hs && hs->kind == DT_NODE_SEQ && i < hs->n && n < cap; i++) {
    const char *s = sget(hs->items[i], "freq");
    if (s) f[n++] = atof(s);
  }
  const dtNode *sn = dt_node_get(tq, "sine");
  if (sn && n < cap && sget(sn, "freq")) f[n++] = atof(sget(sn, "freq"));
  return n;
}

static const char *const inertia_keys[] = {"J", NULL};

int dt_diag_candidates(const dtDiagNominal *nom, dtHypothesis **out, dtError *err) {
  HypList L = {0};
  const dtNode *root = nom->doc->root;
  const dtNode *ins = dt_node_get(root, "inertias");
  const dtNode *loads = dt_node_get(root, "loads");
  int rc = 0;
  const dtModel *m = nom->model;
  for (int e = 0; !rc && m && e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    const dtElemType *t = el->type;
    if (el->gen) continue; /* generated (a planetary's meshes): changed through the element that made it */
    int ti = trace_index(nom->ename, nom->nelem, el->name);
    dtChangeHints hi = {
        .rel_rms = !el->rigid && ti >= 0 && nom->rel[ti] ? rms_of(nom->rel[ti], nom->rec->n) : 0,
        .torque_rms = ti >= 0 && nom->T[ti] ? rms_of(nom->T[ti], nom->rec->n) : 0,
        .order = ti >= 0 && nom->mesh_z ? nom->mesh_z[ti] : 0,
    };
    int admits = t->changes && t->change ? t->changes(el) : 0;
    for (int kind = DT_CHANGE_CLEARANCE; !rc && kind <= DT_CHANGE_COMPLIANCE; kind++)
      if (admits & (1 << kind)) rc = add_change(&L, nom, el, kind, &hi);
    /* a rigid element has nothing to recalibrate, nor can it slip */
    if (!rc && !el->rigid) rc = add_recalibrate(&L, nom, el->name, t->recal_keys);
    if (!rc && t->friction_across && !el->rigid && el->node[0] != DT_GROUND && el->node[1] != DT_GROUND)
      rc = add_friction(&L, nom, el->name, m->inertia[el->node[0]].name, m->inertia[el->node[1]].name,
                        hi.torque_rms);
  }
  /* recalibration of every inertia */
  for (size_t i = 0; !rc && ins && ins->kind == DT_NODE_MAP && i < ins->n; i++)
    rc = add_recalibrate(&L, nom, ins->keys[i]->str, inertia_keys);
  /* friction to ground at every inertia without one (one per rigid body:
   * inertias joined rigidly feel the same friction torque) */
  for (size_t i = 0; !rc && ins && ins->kind == DT_NODE_MAP && i < ins->n; i++) {
    const char *name = ins->keys[i]->str;
    int has = 0;
    if (nom->model) {
      int ii = dt_model_inertia(nom->model, name);
      for (size_t q = 0; ii >= 0 && q < i; q++) {
        int jj = dt_model_inertia(nom->model, ins->keys[q]->str);
        if (jj >= 0 && nom->model->inertia[jj].body == nom->model->inertia[ii].body) has = 1;
      }
    }
    /* a friction-type element (stick-slip) from this inertia to ground is there already */
    int ii = m ? dt_model_inertia(m, name) : -1;
    for (int k = 0; ii >= 0 && k < m->nelem; k++) {
      const dtElem *el = &m->elem[k];
      if (el->stickslip && !el->lossy &&
          ((el->node[0] == ii && el->node[1] == DT_GROUND) ||
           (el->node[1] == ii && el->node[0] == DT_GROUND)))
        has = 1;
    }
    if (!has) rc = add_friction(&L, nom, name, name, "ground", torque_scale(nom, name));
  }
  /* a missing harmonic of a load at the residual's spectral peaks */
  int nh = 0, npk = 0;
  for (int pass = 0; pass < 2; pass++)
    for (int k = 0; !rc && k < nom->npeak && npk < 2; k++) {
      /* a missing input shows as a line the model does not explain: those first */
      if ((pass == 0) != (nom->peak_unexplained && nom->peak_unexplained[k])) continue;
      npk++;
      double f = nom->peak_f[k];
      for (size_t l = 0; !rc && loads && loads->kind == DT_NODE_SEQ && l < loads->n && nh < 6; l++) {
        const char *on = sget(loads->items[l], "on");
        if (!on) continue;
        double fh[64];
        int n = load_harmonics(dt_node_get(loads->items[l], "torque"), fh, 64), dup = 0;
        for (int q = 0; q < n; q++)
          if (fabs(fh[q] - f) <= fmax(1.5 * nom->df, 0.005 * f)) dup = 1;
        if (dup) continue;
        rc = add_harmonic(&L, nom, (int)l, on, f, torque_scale(nom, on));
        nh++;
      }
    }
  if (rc) {
    for (int k = 0; k < L.n; k++) dt_diag_hyp_free(&L.h[k]);
    free(L.h);
    *out = NULL;
    return -dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory building hypotheses");
  }
  *out = L.h;
  return L.n;
}

void dt_diag_hyp_init(dtHypothesis *h) {
  for (int a = 0; a < h->np; a++) h->init[a] = h->par[a].start;
  const double *b = h->beta;
  switch (h->init_kind) {
    case IK_SCALE: {
      /* a ladder of probes a decade apart: stay within it */
      double lo = h->nprobe >= 3 ? 0.3 : 0.05, hi = h->nprobe >= 3 ? 3.0 : 20.0;
      double s = fmin(fmax(b[h->best_probe], lo), hi);
      h->init[0] = s * h->probe[h->best_probe][0];
      break;
    }
    case IK_INV: {
      double s = fmin(fmax(b[h->best_probe], 0.3), 3.0);
      h->init[0] = h->probe[h->best_probe][0] / s;
      break;
    }
    case IK_LOGSTEP:
      for (int a = 0; a < h->np; a++)
        h->init[a] = h->par[a].start * pow(PROBE_FACTOR, fmin(fmax(b[a], -6.0), 6.0));
      break;
    case IK_MIXED:
      h->init[0] = h->par[0].start * pow(PROBE_FACTOR, fmin(fmax(b[0], -6.0), 6.0));
      if (h->np > 1) h->init[1] = h->par[1].start + 0.1 * fmin(fmax(b[1], -10.0), 10.0);
      break;
    case IK_PHASOR: {
      double A = h->par[0].start * hypot(b[0], b[1]);
      double ph = atan2(b[1], b[0]);
      if (!(A > 0)) A = h->par[0].start * 0.1;
      h->init[0] = A;
      h->init[1] = ph;
      break;
    }
    default: break;
  }
  /* keep starts strictly inside the transforms' domains */
  for (int a = 0; a < h->np; a++) {
    const dtFitParam *p = &h->par[a];
    if (p->tr == DT_TR_LOG && !(h->init[a] > 0)) h->init[a] = p->start;
    if (p->tr == DT_TR_LOGISTIC || p->tr == DT_TR_LOGLOGISTIC) {
      double lo = p->lo, hi = p->hi, span = hi - lo;
      if (!(h->init[a] > lo + 1e-3 * span)) h->init[a] = lo + 1e-3 * span;
      if (!(h->init[a] < hi - 1e-3 * span)) h->init[a] = hi - 1e-3 * span;
    }
  }
}
