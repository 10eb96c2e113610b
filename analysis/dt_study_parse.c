/* dtsim: the study file -> dtStudy (see dt_study.h): distributions by
 * parameter path, spacing-error patterns (the spline's spacing errors made
 * per-tooth values in the document, compiled once), sampling, the checks and
 * metrics prepared on the compiled load cases. */
#include "dt_study.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../core/dt_units.h"
#include "../elements/dt_element.h"
#include "../models/dt_loader.h"
#include "../models/dt_param.h"

static int oom(dtError *err) { return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory"); }

static char *xstrdup(const char *s) {
  if (!s) return NULL;
  size_t n = strlen(s) + 1;
  char *r = malloc(n);
  if (r) memcpy(r, s, n);
  return r;
}

static int number(dtUnits *u, const dtNode *map, const char *key, const char *unit, double *out,
                  const char *what, int required, dtError *err) {
  const dtNode *n = dt_node_get(map, key);
  if (!n) return required ? dt_node_error(map, err, NULL, "%s: missing required key '%s'", what, key) : 0;
  char w[400];
  snprintf(w, sizeof w, "%s: '%s'", what, key);
  if (n->kind != DT_NODE_SCALAR) return dt_node_error(n, err, NULL, "%s must be a number", w);
  int rc = dt_units_value(u, n, unit, out, w, NULL, err);
  if (!rc && !isfinite(*out)) return dt_node_error(n, err, NULL, "%s must be finite", w);
  return rc;
}

/* ---------------------------------------------------------------- parameters */

static int parse_dist(dtUnits *u, const char *unit, const dtNode *kn, const dtNode *v, dtStudyParam *p,
                      dtError *err) {
  static const char *const dists[] = {"uniform", "normal", "truncated_normal", "grid", "list", NULL};
  static const char *const keys[] = {"dist", "lo", "hi", "mean", "sd", "n", "values", NULL};
  char what[400];
  snprintf(what, sizeof what, "parameter '%s'", kn->str);
  if (v->kind != DT_NODE_MAP) return dt_node_error(v, err, NULL, "%s must be a map {dist: ..., ...}", what);
  int rc = dt_node_check_keys(v, keys, what, NULL, err);
  if (rc) return rc;
  const dtNode *dn = dt_node_get(v, "dist");
  int d = -1;
  for (int i = 0; dn && dn->kind == DT_NODE_SCALAR && dists[i]; i++)
    if (strcmp(dn->str, dists[i]) == 0) d = i + 1;
  if (d < 0) {
    const char *dym = dn && dn->kind == DT_NODE_SCALAR ? dt_did_you_mean(dn->str, dists) : NULL;
    char hint[100] = "";
    if (dym) snprintf(hint, sizeof hint, " (did you mean '%s'?)", dym);
    return dt_node_error(dn ? dn : v, err, NULL,
                         "%s: 'dist' must be one of uniform, normal, truncated_normal, grid, list%s", what,
                         hint);
  }
  p->dist = d;
  if (d == DT_DIST_LIST) {
    const dtNode *vs = dt_node_get(v, "values");
    if (!vs || vs->kind != DT_NODE_SEQ || vs->n == 0)
      return dt_node_error(vs ? vs : v, err, NULL, "%s: a list needs 'values: [V1, V2, ...]'", what);
    if (!(p->val = calloc(vs->n, sizeof *p->val))) return oom(err);
    for (size_t i = 0; i < vs->n; i++, p->nval++) {
      char w[420];
      snprintf(w, sizeof w, "%s: 'values'", what);
      if ((rc = dt_units_value(u, vs->items[i], unit, &p->val[i], w, NULL, err))) return rc;
    }
    return 0;
  }
  int needs_lohi = d == DT_DIST_UNIFORM || d == DT_DIST_GRID || d == DT_DIST_TRUNCNORM;
  int needs_ms = d == DT_DIST_NORMAL || d == DT_DIST_TRUNCNORM;
  if ((rc = number(u, v, "lo", unit, &p->lo, what, needs_lohi, err)) ||
      (rc = number(u, v, "hi", unit, &p->hi, what, needs_lohi, err)) ||
      (rc = number(u, v, "mean", unit, &p->mean, what, needs_ms, err)) ||
      (rc = number(u, v, "sd", unit, &p->sd, what, needs_ms, err)))
    return rc;
  if (needs_lohi && !(p->hi > p->lo)) return dt_node_error(v, err, NULL, "%s: needs lo < hi", what);
  if (needs_ms && !(p->sd > 0))
    return dt_node_error(dt_node_get(v, "sd"), err, NULL, "%s: 'sd' must be > 0", what);
  if (d == DT_DIST_TRUNCNORM && !(dt_study_truncnorm_mass(p) >= 1e-300))
    return dt_node_error(v, err, NULL,
                         "%s: N(mean, sd) has no probability on [lo, hi] (%.3g to %.3g sd from the mean): "
                         "a truncated normal needs an interval within some 37 sd of its mean",
                         what, (p->lo - p->mean) / p->sd, (p->hi - p->mean) / p->sd);
  if (d == DT_DIST_GRID) {
    long n = 0;
    const dtNode *nn = dt_node_get(v, "n");
    if (!nn) return dt_node_error(v, err, NULL, "%s: a grid needs 'n' (points from lo to hi)", what);
    if ((rc = dt_node_int(nn, &n, 2, 1000000, "'n'", NULL, err))) return rc;
    if (!(p->val = calloc((size_t)n, sizeof *p->val))) return oom(err);
    for (long i = 0; i < n; i++) p->val[i] = p->lo + (p->hi - p->lo) * (double)i / (double)(n - 1);
    p->nval = (int)n;
  }
  const char *stray = d == DT_DIST_UNIFORM  ? (dt_node_get(v, "mean") ? "mean"
                                               : dt_node_get(v, "sd") ? "sd"
                                                                      : NULL)
                      : d == DT_DIST_NORMAL ? (dt_node_get(v, "lo")   ? "lo"
                                               : dt_node_get(v, "hi") ? "hi"
                                                                      : NULL)
                                            : NULL;
  if (stray)
    return dt_node_error(dt_node_get(v, stray), err, NULL, "%s: '%s' does not belong to dist %s", what, stray,
                         dists[d - 1]);
  return 0;
}

/* ---------------------------------------------------------------- patterns */

/* sp1: {pattern: random, sigma} | {pattern: uniform, tol}, [radius]: the
 * document's spline gets spacing_errors: {values: [0, ...]} (one per tooth). */
static int parse_pattern(dtUnits *u, dtDoc *doc, const dtModel *m, const dtNode *kn, const dtNode *v,
                         dtStudyPattern *p, dtError *err) {
  static const char *const keys[] = {"pattern", "sigma", "tol", "radius", NULL};
  char what[300];
  snprintf(what, sizeof what, "spacing_errors of '%s'", kn->str);
  snprintf(p->elem, sizeof p->elem, "%s", kn->str);
  p->line = kn->line;
  p->column = kn->column;
  int e = dt_model_elem(m, kn->str);
  if (e < 0 || m->elem[e].type->contact != DT_CONTACT_TEETH)
    return dt_node_error(kn, err, NULL, "%s: '%s' is not a spline (an element with teeth in contact)", what,
                         kn->str);
  if (v->kind != DT_NODE_MAP)
    return dt_node_error(v, err, NULL, "%s must be a map {pattern, sigma | tol}", what);
  int rc = dt_node_check_keys(v, keys, what, NULL, err);
  if (rc) return rc;
  const dtNode *pn = dt_node_get(v, "pattern");
  if (!pn || pn->kind != DT_NODE_SCALAR ||
      (strcmp(pn->str, "random") != 0 && strcmp(pn->str, "uniform") != 0))
    return dt_node_error(pn ? pn : v, err, NULL,
                         "%s: 'pattern' must be random (normal, sigma) or uniform (+-tol)", what);
  p->uniform = strcmp(pn->str, "uniform") == 0;
  double radius = 0;
  if ((rc = number(u, v, "radius", "m", &radius, what, 0, err))) return rc;
  const char *wk = p->uniform ? "tol" : "sigma";
  if ((rc = number(u, v, wk, radius > 0 ? "m" : "rad", &p->width, what, 1, err))) return rc;
  if (!(p->width > 0)) return dt_node_error(dt_node_get(v, wk), err, NULL, "%s: '%s' must be > 0", what, wk);
  if (radius > 0) p->width /= radius; /* a tolerance along the pitch circle, as an angle */
  dtNode *el = dt_doc_find_path(doc, kn->str, err);
  const dtNode *tn = el ? dt_node_get(el, "teeth") : NULL;
  long teeth = 0;
  if (!el || !tn || dt_node_int(tn, &teeth, 1, 100000, "'teeth'", kn->str, err))
    return dt_node_error(kn, err, NULL, "%s: the spline's 'teeth' is not a number", what);
  p->teeth = (int)teeth;
  dt_node_map_remove(el, "spacing_errors");
  dtNode *se = dt_node_new_map(kn->file, kn->line, kn->column),
         *vs = dt_node_new_seq(kn->file, kn->line, kn->column);
  if (!se || !vs || dt_node_map_set(el, "spacing_errors", se)) {
    dt_node_free(se);
    dt_node_free(vs);
    return oom(err);
  }
  if (dt_node_map_set(se, "values", vs)) return oom(err);
  for (int i = 0; i < p->teeth; i++) {
    dtNode *z = dt_node_new_scalar("0", kn->file, kn->line, kn->column);
    if (!z || dt_node_seq_append(vs, z)) return oom(err);
  }
  return 0;
}

/* ---------------------------------------------------------------- study */

static int parse_top(dtStudy *s, dtUnits *u, const dtNode *r, dtError *err) {
  static const char *const samp[] = {"monte_carlo", "latin_hypercube", "sobol", NULL};
  long n = 0;
  const dtNode *nn = dt_node_get(r, "samples"), *sd = dt_node_get(r, "seed"),
               *sm = dt_node_get(r, "sampling");
  int rc;
  if (!nn) return dt_node_error(r, err, NULL, "study: missing required key 'samples' (how many)");
  if ((rc = dt_node_int(nn, &n, 1, 100000000, "'samples'", NULL, err))) return rc;
  s->nbase = n;
  long seed = 1;
  if (sd && (rc = dt_node_int(sd, &seed, 0, 4294967295L, "'seed'", NULL, err))) return rc;
  s->seed = (unsigned long)seed;
  s->sampling = DT_SAMPLING_MC;
  if (sm) {
    s->sampling = 0;
    for (int i = 0; sm->kind == DT_NODE_SCALAR && samp[i]; i++)
      if (!strcmp(sm->str, samp[i])) s->sampling = i + 1;
    if (!s->sampling)
      return dt_node_error(sm, err, NULL, "study: 'sampling' must be monte_carlo, latin_hypercube or sobol");
  }
  s->nboot = 200;
  const dtNode *se = dt_node_get(r, "sensitivity");
  if (se) {
    static const char *const keys[] = {"sobol", "bootstrap", NULL};
    if (se->kind != DT_NODE_MAP)
      return dt_node_error(se, err, NULL, "study: 'sensitivity' must be a map {sobol, bootstrap}");
    if ((rc = dt_node_check_keys(se, keys, "study 'sensitivity'", NULL, err))) return rc;
    const dtNode *so = dt_node_get(se, "sobol"), *bo = dt_node_get(se, "bootstrap");
    if (so && (so->kind != DT_NODE_SCALAR || (strcmp(so->str, "true") != 0 && strcmp(so->str, "false") != 0)))
      return dt_node_error(so, err, NULL, "study: 'sobol' must be true or false");
    s->saltelli = so && !strcmp(so->str, "true");
    long nb = 0;
    if (bo && (rc = dt_node_int(bo, &nb, 0, 100000, "'bootstrap'", NULL, err))) return rc;
    if (bo) s->nboot = (int)nb;
  }
  (void)u;
  return 0;
}

/* "path=value" strings of the study's `set:` map. */
static int fixed_sets(const dtNode *st, char ***out, int *n, dtError *err) {
  *out = NULL;
  *n = 0;
  if (!st) return 0;
  if (st->kind != DT_NODE_MAP) return dt_node_error(st, err, NULL, "study: 'set' must be a map PATH: VALUE");
  if (!(*out = calloc(st->n + 1, sizeof **out))) return oom(err);
  for (size_t i = 0; i < st->n; i++) {
    if (st->items[i]->kind != DT_NODE_SCALAR)
      return dt_node_error(st->items[i], err, NULL, "study: 'set': '%s' must be a value", st->keys[i]->str);
    size_t len = strlen(st->keys[i]->str) + strlen(st->items[i]->str) + 2;
    if (!((*out)[i] = malloc(len))) return oom(err);
    snprintf((*out)[i], len, "%s=%s", st->keys[i]->str, st->items[i]->str);
    (*n)++;
  }
  return 0;
}

static int parse_params(dtStudy *s, dtUnits *u, const dtNode *ps, dtError *err) {
  if (!ps) return 0;
  if (ps->kind != DT_NODE_MAP)
    return dt_node_error(ps, err, NULL, "study: 'parameters' must be a map PATH: {dist, ...}");
  if (!(s->par = calloc(ps->n + 1, sizeof *s->par))) return oom(err);
  for (size_t i = 0; i < ps->n; i++) {
    const dtNode *kn = ps->keys[i];
    dtStudyParam *p = &s->par[s->np++];
    snprintf(p->path, sizeof p->path, "%s", kn->str);
    p->line = kn->line;
    p->column = kn->column;
    /* resolved on every compiled load case: what a sample sets exists in each */
    const char *unit = NULL;
    for (int k = 0; k < s->ck.nunit; k++) {
      dtParam h;
      dtError e2;
      if (dt_param_find(s->ck.unit[k].m, kn->str, &h, &e2))
        return dt_node_error(kn, err, NULL, "parameter '%s': %s", kn->str, e2.msg);
      if (!unit) unit = dt_param_unit(s->ck.unit[k].m, &h);
    }
    for (int j = 0; j + 1 < s->np; j++)
      if (!strcmp(s->par[j].path, p->path))
        return dt_node_error(kn, err, NULL, "parameter '%s' given twice", kn->str);
    int rc = parse_dist(u, unit ? unit : "1", kn, ps->items[i], p, err);
    if (rc) return rc;
  }
  return 0;
}

/* The sample's parameter vector and the results file's columns. */
static int make_columns(dtStudy *s, dtError *err) {
  s->nin = s->np;
  for (int p = 0; p < s->npat; p++) s->nin += s->pat[p].teeth;
  int nv = 0;
  for (int i = 0; i < s->ck.nres; i++) nv += 1 + (s->ck.ck[s->ck.res[i].check].sense != DT_CK_NOLIMIT);
  s->ncol = s->nin + nv;
  s->in_path = calloc((size_t)s->nin + 1, sizeof *s->in_path);
  s->col = calloc((size_t)s->ncol + 1, sizeof *s->col);
  if (!s->in_path || !s->col) return oom(err);
  int k = 0;
  for (int p = 0; p < s->np; p++)
    if (!(s->in_path[k++] = xstrdup(s->par[p].path))) return oom(err);
  for (int p = 0; p < s->npat; p++)
    for (int t = 0; t < s->pat[p].teeth; t++) {
      char b[300];
      snprintf(b, sizeof b, "%s.spacing_errors.values.%d", s->pat[p].elem, t);
      if (!(s->in_path[k++] = xstrdup(b))) return oom(err);
    }
  for (k = 0; k < s->nin; k++)
    if (!(s->col[k] = xstrdup(s->in_path[k]))) return oom(err);
  for (int pass = 0; pass < 2; pass++)
    for (int i = 0; i < s->ck.nres; i++) {
      const dtCheck *c = &s->ck.ck[s->ck.res[i].check];
      if (pass && c->sense == DT_CK_NOLIMIT) continue;
      char b[400];
      snprintf(b, sizeof b, "%s[%s]%s", c->name, s->ck.lc[s->ck.res[i].lcase].name, pass ? ".pass" : "");
      if (!(s->col[k++] = xstrdup(b))) return oom(err);
    }
  const char *mb = strrchr(s->model, '/'), *sb = strrchr(s->file, '/');
  static const char *const samp[] = {"", "monte_carlo", "latin_hypercube", "sobol"};
  snprintf(s->header, sizeof s->header,
           "# dtsim study: model %.200s, study %.200s, %ld samples%s, %s, seed %lu, %ld rows",
           mb ? mb + 1 : s->model, sb ? sb + 1 : s->file, s->nbase, s->saltelli ? " (Saltelli)" : "",
           samp[s->sampling], s->seed, s->nrow);
  return 0;
}

static int load_study(dtStudy *s, dtDoc *doc, const dtDoc *sdoc, dtUnits *u, dtError *err) {
  static const char *const top[] = {"samples", "seed",       "sampling",       "sensitivity", "set",
                                    "checks",  "parameters", "spacing_errors", "metrics",     NULL};
  const dtNode *r = sdoc ? sdoc->root : NULL;
  if (!r || r->kind != DT_NODE_MAP)
    return dt_error_set(err, DT_ERR_INPUT, s->file, 1, 1, NULL,
                        "a study file is a map (samples, parameters, ...)");
  int rc = dt_node_check_keys(r, top, "the study file", NULL, err);
  if (rc || (rc = parse_top(s, u, r, err))) return rc;
  char **sets = NULL;
  int nsets = 0;
  rc = fixed_sets(dt_node_get(r, "set"), &sets, &nsets, err);
  dtModel *base = NULL;
  if (!rc && dt_doc_apply_sets(doc, (const char *const *)sets, nsets, err)) rc = err->code;
  if (!rc && !(base = dt_model_compile(doc, err))) rc = err->code ? err->code : DT_ERR_INPUT;
  const dtNode *pats = dt_node_get(r, "spacing_errors");
  if (!rc && pats && pats->kind != DT_NODE_MAP)
    rc = dt_node_error(pats, err, NULL,
                       "study: 'spacing_errors' must be a map SPLINE: {pattern, sigma | tol}");
  if (!rc && pats && !(s->pat = calloc(pats->n + 1, sizeof *s->pat))) rc = oom(err);
  for (size_t i = 0; !rc && pats && i < pats->n; i++)
    rc = parse_pattern(u, doc, base, pats->keys[i], pats->items[i], &s->pat[s->npat++], err);
  dt_model_free(base);
  const dtNode *ck = dt_node_get(r, "checks"), *mt = dt_node_get(r, "metrics");
  int with_checks = 1;
  if (!rc && ck &&
      (ck->kind != DT_NODE_SCALAR || (strcmp(ck->str, "true") != 0 && strcmp(ck->str, "false") != 0)))
    rc = dt_node_error(ck, err, NULL,
                       "study: 'checks' must be true (the model's checks are metrics) or false");
  if (!rc && ck) with_checks = !strcmp(ck->str, "true");
  const dtNode *mc = with_checks ? dt_node_get(doc->root, "checks") : NULL;
  if (!rc && !mc && !mt)
    rc = dt_node_error(r, err, NULL, "study: nothing to measure: give 'metrics:' or a model with 'checks:'");
  if (!rc) {
    dtCheckSource src = {
        .model = doc, .cases = dt_node_get(doc->root, "load_cases"), .checks = mc, .metrics = mt};
    rc = dt_checks_prepare(&src, &s->ck, err);
  }
  for (int i = 0; i < nsets; i++) free(sets[i]);
  free(sets);
  if (rc || (rc = parse_params(s, u, dt_node_get(r, "parameters"), err))) return rc;
  s->nfactor = s->np + s->npat;
  if (s->nfactor == 0)
    return dt_node_error(r, err, NULL, "study: no 'parameters' and no 'spacing_errors' to vary");
  s->ndim = s->saltelli ? 2 * s->nfactor : s->nfactor;
  s->nrow = s->saltelli ? s->nbase * (s->nfactor + 2) : s->nbase;
  if (s->saltelli && s->nbase < 2)
    return dt_node_error(r, err, NULL, "study: Sobol indices need samples >= 2");
  if ((rc = make_columns(s, err))) return rc;
  return dt_study_design(s, err);
}

int dt_study_load(const char *model_path, const char *study_path, dtStudy *s, dtError *err) {
  return dt_study_load_paths(model_path, study_path, NULL, 0, s, err);
}

int dt_study_load_paths(const char *model_path, const char *study_path, const char *const *data_path,
                        int ndata, dtStudy *s, dtError *err) {
  memset(s, 0, sizeof *s);
  snprintf(s->file, sizeof s->file, "%s", study_path);
  snprintf(s->model, sizeof s->model, "%s", model_path);
  dtDoc *doc = dt_doc_load_paths(model_path, data_path, ndata, err), *sdoc = NULL;
  dtUnits *u = dt_units_new();
  int rc = 0;
  if (!doc) rc = err->code;
  if (!rc && !(sdoc = dt_doc_load(study_path, err))) rc = err->code;
  if (!rc && !u) rc = oom(err);
  if (!rc) rc = load_study(s, doc, sdoc, u, err);
  dt_units_free(u);
  dt_doc_free(sdoc);
  dt_doc_free(doc);
  return rc;
}

void dt_study_free(dtStudy *s) {
  if (!s) return;
  for (int p = 0; p < s->np; p++) free(s->par[p].val);
  for (int i = 0; i < s->nin && s->in_path; i++) free(s->in_path[i]);
  for (int i = 0; i < s->ncol && s->col; i++) free(s->col[i]);
  free(s->par);
  free(s->pat);
  free(s->U);
  free(s->in_path);
  free(s->col);
  dt_checks_free(&s->ck);
  memset(s, 0, sizeof *s);
}
