/* dtsim: the `load_cases:` and `checks:` sections -> validated checks and the
 * compiled models they read (see dt_check.h).  Every name a check gives is
 * looked up here, before anything simulates, with file:line:column errors. */
#include "dt_check.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../core/dt_units.h"
#include "../elements/dt_element.h"
#include "../models/dt_loader.h"
#include "dt_rainflow.h"

static int oom(dtError *err) { return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory"); }

static void copy_str(char *dst, size_t n, const char *s) { snprintf(dst, n, "%s", s ? s : ""); }

/* msg (size n) with prefix put in front, cut to fit. */
static void prefix_msg(char *msg, size_t n, const char *prefix) {
  size_t lp = strlen(prefix), lm = strlen(msg);
  if (lp >= n) lp = n - 1;
  if (lp + lm >= n) lm = n - 1 - lp;
  memmove(msg + lp, msg, lm);
  msg[lp + lm] = '\0';
  memcpy(msg, prefix, lp);
}

/* " (did you mean 'x'?)" for s against names (n of them), or "". */
static void hint_of(const char *s, const char *const *names, int n, char *buf, size_t size) {
  const char **list = calloc((size_t)n + 1, sizeof *list);
  buf[0] = '\0';
  if (!list) return;
  for (int i = 0; i < n; i++) list[i] = names[i];
  const char *d = dt_did_you_mean(s, list);
  if (d) snprintf(buf, size, " (did you mean '%s'?)", d);
  free(list);
}

static int sensor_index(const dtModel *m, const char *name) {
  for (int s = 0; s < m->nsensor; s++)
    if (strcmp(m->sensor[s].name, name) == 0) return s;
  return -1;
}

/* ---------------------------------------------------------------- load cases */

static int case_index(const dtChecks *c, const char *name) {
  for (int i = 0; i < c->nlc; i++)
    if (strcmp(c->lc[i].name, name) == 0) return i;
  return -1;
}

static int add_set(dtLoadCase *lc, const char *path, const char *value) {
  char **p = realloc(lc->sets, (size_t)(lc->nsets + 1) * sizeof *p);
  if (!p) return -1;
  lc->sets = p;
  size_t n = strlen(path) + strlen(value) + 2;
  if (!(p[lc->nsets] = malloc(n))) return -1;
  snprintf(p[lc->nsets], n, "%s%s%s", path, *value ? "=" : "", value);
  lc->nsets++;
  return 0;
}

/* A load case: a map PATH: VALUE, or a list of "PATH=VALUE". */
static int parse_case(dtChecks *c, const dtNode *kn, const dtNode *v, dtError *err) {
  dtLoadCase *lc = &c->lc[c->nlc++];
  copy_str(lc->name, sizeof lc->name, kn->str);
  copy_str(lc->file, sizeof lc->file, kn->file);
  lc->line = kn->line;
  lc->column = kn->column;
  if (v->kind == DT_NODE_MAP) {
    for (size_t i = 0; i < v->n; i++) {
      if (v->items[i]->kind != DT_NODE_SCALAR)
        return dt_node_error(v->items[i], err, NULL, "load case '%s': '%s' must be a value", kn->str,
                             v->keys[i]->str);
      if (add_set(lc, v->keys[i]->str, v->items[i]->str)) return oom(err);
    }
    return 0;
  }
  if (v->kind == DT_NODE_SEQ) {
    for (size_t i = 0; i < v->n; i++) {
      const dtNode *s = v->items[i];
      if (s->kind != DT_NODE_SCALAR || !strchr(s->str, '=') || s->str[0] == '=')
        return dt_node_error(s, err, NULL, "load case '%s': expected PATH=VALUE, e.g. loads.0.torque.mean=80",
                             kn->str);
      if (add_set(lc, s->str, "")) return oom(err);
    }
    return 0;
  }
  if (v->kind == DT_NODE_SCALAR && v->str[0] == '\0') return 0; /* an empty case: the model as is */
  return dt_node_error(
      v, err, NULL, "load case '%s' must be a map PATH: VALUE or a list of PATH=VALUE (as --set)", kn->str);
}

static int parse_cases(dtChecks *c, const dtNode *sec, dtError *err) {
  size_t n = sec ? sec->n : 0;
  if (sec && sec->kind != DT_NODE_MAP)
    return dt_node_error(sec, err, NULL, "'load_cases' must be a map of name -> overrides");
  c->lc = calloc(n + 1, sizeof *c->lc);
  if (!c->lc) return oom(err);
  for (size_t i = 0; i < n; i++) {
    if (case_index(c, sec->keys[i]->str) >= 0)
      return dt_node_error(sec->keys[i], err, NULL, "duplicate load case '%s'", sec->keys[i]->str);
    int rc = parse_case(c, sec->keys[i], sec->items[i], err);
    if (rc) return rc;
  }
  return 0;
}

/* The load case(s) of a check: one name or a list; none: "nominal" (the
 * model as it is, made when first needed unless the file defines it). */
static int check_cases(dtChecks *c, dtCheck *k, const dtNode *n, dtError *err) {
  size_t cnt = !n ? 1 : n->kind == DT_NODE_SEQ ? n->n : 1;
  k->cases = calloc(cnt ? cnt : 1, sizeof *k->cases);
  if (!k->cases) return oom(err);
  if (n && n->kind == DT_NODE_MAP)
    return dt_node_error(n, err, NULL, "check '%s': 'load_case' must be a name or a list of names", k->name);
  if (n && n->kind == DT_NODE_SEQ && n->n == 0)
    return dt_node_error(n, err, NULL, "check '%s': 'load_case' is an empty list", k->name);
  for (size_t i = 0; i < cnt; i++) {
    const dtNode *s = !n ? NULL : n->kind == DT_NODE_SEQ ? n->items[i] : n;
    const char *name = s ? s->str : "nominal";
    if (s && s->kind != DT_NODE_SCALAR)
      return dt_node_error(s, err, NULL, "check '%s': 'load_case' must name a load case", k->name);
    int ci = case_index(c, name);
    if (ci < 0 && strcmp(name, "nominal") == 0) {
      /* the implicit case: c->lc has room for one more */
      ci = c->nlc++;
      copy_str(c->lc[ci].name, sizeof c->lc[ci].name, "nominal");
      copy_str(c->lc[ci].file, sizeof c->lc[ci].file, k->file);
    }
    if (ci < 0) {
      const char **names = calloc((size_t)c->nlc + 1, sizeof *names);
      if (!names) return oom(err);
      for (int j = 0; j < c->nlc; j++) names[j] = c->lc[j].name;
      char hint[200];
      hint_of(name, names, c->nlc, hint, sizeof hint);
      free(names);
      return dt_node_error(s, err, NULL, "check '%s': unknown load case '%s'%s (the load_cases: section %s)",
                           k->name, name, hint, c->nlc ? "defines the cases" : "is missing");
    }
    for (int j = 0; j < k->ncase; j++)
      if (k->cases[j] == ci)
        return dt_node_error(s, err, NULL, "check '%s': load case '%s' named twice", k->name, name);
    k->cases[k->ncase++] = ci;
  }
  return 0;
}

/* ---------------------------------------------------------------- values */

static int num(dtUnits *u, const dtNode *n, const char *unit, double *out, const dtCheck *k, const char *key,
               dtError *err) {
  char what[300];
  snprintf(what, sizeof what, "check '%s': '%s'", k->name, key);
  if (!n || n->kind != DT_NODE_SCALAR) return dt_node_error(n, err, NULL, "%s must be a number", what);
  int rc = dt_units_value(u, n, unit, out, what, NULL, err);
  if (!rc && !isfinite(*out)) return dt_node_error(n, err, NULL, "%s must be finite", what);
  return rc;
}

static int need(const dtNode *map, const char *key, const dtCheck *k, const char *hint, const dtNode **out,
                dtError *err) {
  *out = dt_node_get(map, key);
  if (!*out)
    return dt_node_error(map, err, NULL, "check '%s': missing required key '%s'%s", k->name, key, hint);
  return 0;
}

static int parse_window(dtUnits *u, const dtNode *w, dtCheck *k, dtError *err) {
  k->t0 = 0;
  k->t1 = INFINITY;
  if (!w) return 0;
  if (w->kind != DT_NODE_SEQ || w->n != 2)
    return dt_node_error(w, err, NULL, "check '%s': 'window' must be [t0, t1] (seconds)", k->name);
  int rc = num(u, w->items[0], "s", &k->t0, k, "window", err);
  if (!rc) rc = num(u, w->items[1], "s", &k->t1, k, "window", err);
  if (rc) return rc;
  if (!(k->t0 >= 0 && k->t1 > k->t0))
    return dt_node_error(w, err, NULL, "check '%s': 'window' needs 0 <= t0 < t1, got [%g, %g]", k->name,
                         k->t0, k->t1);
  return 0;
}

/* The sensor `name` of m (the node for messages). */
static int find_signal(const dtModel *m, const dtNode *n, const dtCheck *k, char *dst, dtError *err) {
  if (!n || n->kind != DT_NODE_SCALAR)
    return dt_node_error(n, err, NULL, "check '%s': expected a sensor name", k->name);
  if (sensor_index(m, n->str) < 0) {
    const char **names = calloc((size_t)m->nsensor + 1, sizeof *names);
    if (!names) return oom(err);
    char list[600] = "", hint[200];
    size_t ln = 0;
    for (int s = 0; s < m->nsensor; s++) {
      names[s] = m->sensor[s].name;
      if (ln + strlen(names[s]) + 3 < sizeof list)
        ln += (size_t)snprintf(list + ln, sizeof list - ln, "%s%s", s ? ", " : "", names[s]);
    }
    hint_of(n->str, names, m->nsensor, hint, sizeof hint);
    free(names);
    return dt_node_error(n, err, NULL, "check '%s': unknown signal '%s'%s; the model's sensors are: %s",
                         k->name, n->str, hint, m->nsensor ? list : "(none)");
  }
  copy_str(dst, 128, n->str);
  return 0;
}

/* The element `n` of m, of contact kind `contact` (or with an assumption key
 * when contact < 0). */
static int find_elem(const dtModel *m, const dtNode *n, dtCheck *k, int contact, const char *role,
                     dtError *err) {
  if (n->kind != DT_NODE_SCALAR)
    return dt_node_error(n, err, NULL, "check '%s': expected an element name", k->name);
  int e = dt_model_elem(m, n->str);
  if (e < 0) {
    const char **names = calloc((size_t)m->nelem + 1, sizeof *names);
    if (!names) return oom(err);
    for (int i = 0; i < m->nelem; i++) names[i] = m->elem[i].name;
    char hint[200];
    hint_of(n->str, names, m->nelem, hint, sizeof hint);
    free(names);
    return dt_node_error(n, err, NULL, "check '%s': unknown element '%s'%s", k->name, n->str, hint);
  }
  const dtElemType *t = m->elem[e].type;
  int ok = contact >= 0 ? t->contact == contact : t->assume_key && t->assume_values && t->assume_values[0];
  if (!ok)
    return dt_node_error(n, err, n->str, "check '%s': '%s' is a %s, not a %s", k->name, n->str, t->name,
                         role);
  k->elem = e;
  copy_str(k->elem_name, sizeof k->elem_name, n->str);
  return 0;
}

static int parse_bool(const dtNode *n, int *out, const dtCheck *k, const char *key, dtError *err) {
  if (n->kind == DT_NODE_SCALAR && (!strcmp(n->str, "true") || !strcmp(n->str, "false"))) {
    *out = strcmp(n->str, "true") == 0;
    return 0;
  }
  return dt_node_error(n, err, NULL, "check '%s': '%s' must be true or false", k->name, key);
}

/* ---------------------------------------------------------------- kinds */

static int parse_modes(dtUnits *u, const dtModel *m, const dtNode *mm, dtCheck *k, dtError *err) {
  static const char *const keys[] = {"orders",     "rpm",   "min_margin",  "load_law", "rpm_ref",
                                     "load_scale", "shaft", "mesh_orders", "max_zeta", NULL};
  char what[200];
  snprintf(what, sizeof what, "check '%s' mode_margin", k->name);
  if (mm->kind != DT_NODE_MAP)
    return dt_node_error(mm, err, NULL, "%s must be a map {orders, rpm, min_margin}", what);
  int rc = dt_node_check_keys(mm, keys, what, NULL, err);
  const dtNode *o, *r, *mg;
  if (rc || (rc = need(mm, "orders", k, " (a list of orders > 0)", &o, err)) ||
      (rc = need(mm, "rpm", k, " ([rpm0, rpm1])", &r, err)) ||
      (rc = need(mm, "min_margin", k, " (e.g. 0.10)", &mg, err)))
    return rc;
  if (o->kind != DT_NODE_SEQ || o->n == 0)
    return dt_node_error(o, err, NULL, "%s: 'orders' must be a non-empty list of numbers > 0", what);
  if (!(k->orders = calloc(o->n, sizeof *k->orders))) return oom(err);
  for (size_t i = 0; i < o->n; i++) {
    if ((rc = num(u, o->items[i], "1", &k->orders[i], k, "orders", err))) return rc;
    if (!(k->orders[i] > 0)) return dt_node_error(o->items[i], err, NULL, "%s: orders must be > 0", what);
    k->norders++;
  }
  if (r->kind != DT_NODE_SEQ || r->n != 2)
    return dt_node_error(r, err, NULL, "%s: 'rpm' must be [rpm0, rpm1] (plain numbers in rpm)", what);
  if ((rc = num(u, r->items[0], "1", &k->rpm0, k, "rpm", err)) ||
      (rc = num(u, r->items[1], "1", &k->rpm1, k, "rpm", err)))
    return rc;
  if (!(k->rpm0 >= 0 && k->rpm1 > k->rpm0))
    return dt_node_error(r, err, NULL, "%s: 'rpm' needs 0 <= rpm0 < rpm1", what);
  if ((rc = num(u, mg, "1", &k->limit, k, "min_margin", err))) return rc;
  if (!(k->limit >= 0 && k->limit < 1))
    return dt_node_error(mg, err, NULL,
                         "%s: 'min_margin' must be in [0, 1) (a fraction of the order frequency)", what);
  k->sense = DT_CK_ABOVE;
  k->load_scale = 1;
  const dtNode *n;
  if ((n = dt_node_get(mm, "load_law")) && (rc = num(u, n, "1", &k->load_exp, k, "load_law", err))) return rc;
  if ((n = dt_node_get(mm, "rpm_ref")) && (rc = num(u, n, "1", &k->rpm_ref, k, "rpm_ref", err))) return rc;
  if ((n = dt_node_get(mm, "load_scale")) && (rc = num(u, n, "1", &k->load_scale, k, "load_scale", err)))
    return rc;
  if ((n = dt_node_get(mm, "mesh_orders")) && (rc = parse_bool(n, &k->mesh_orders, k, "mesh_orders", err)))
    return rc;
  if ((n = dt_node_get(mm, "max_zeta"))) {
    if ((rc = num(u, n, "1", &k->max_zeta, k, "max_zeta", err))) return rc;
    if (!(k->max_zeta > 0) || !isfinite(k->max_zeta))
      return dt_node_error(n, err, NULL, "%s: 'max_zeta' must be a damping ratio > 0", what);
  }
  if ((n = dt_node_get(mm, "shaft"))) {
    if (n->kind != DT_NODE_SCALAR || dt_model_inertia(m, n->str) < 0)
      return dt_node_error(n, err, NULL, "%s: 'shaft' must name an inertia of the model", what);
    copy_str(k->shaft, sizeof k->shaft, n->str);
  }
  k->unit = "1";
  return 0;
}

static int parse_fatigue(dtUnits *u, const dtNode *v, dtCheck *k, dtError *err) {
  static const char *const keys[] = {"m", "N_ref", "S_ref", "measure", "hours", NULL};
  const dtNode *rf = dt_node_get(v, "rainflow"), *md;
  char what[200];
  snprintf(what, sizeof what, "check '%s' rainflow", k->name);
  if (rf->kind != DT_NODE_MAP)
    return dt_node_error(rf, err, NULL, "%s must be a map {m, N_ref, S_ref}", what);
  int rc = dt_node_check_keys(rf, keys, what, NULL, err);
  const dtNode *a, *b, *s;
  if (rc || (rc = need(rf, "m", k, " (S-N slope)", &a, err)) ||
      (rc = need(rf, "N_ref", k, " (cycles)", &b, err)) ||
      (rc = need(rf, "S_ref", k, " (signal units)", &s, err)) ||
      (rc = need(v, "max_damage", k, "", &md, err)))
    return rc;
  if ((rc = num(u, a, "1", &k->m, k, "m", err)) || (rc = num(u, b, "1", &k->N_ref, k, "N_ref", err)) ||
      (rc = num(u, s, k->unit, &k->S_ref, k, "S_ref", err)) ||
      (rc = num(u, md, "1", &k->limit, k, "max_damage", err)))
    return rc;
  if (!(k->m > 0 && k->N_ref > 0 && k->S_ref > 0))
    return dt_node_error(rf, err, NULL, "%s: m, N_ref and S_ref must be > 0", what);
  if (!(k->limit > 0)) return dt_node_error(md, err, NULL, "check '%s': 'max_damage' must be > 0", k->name);
  k->amplitude = 1;
  const dtNode *n;
  if ((n = dt_node_get(rf, "measure"))) {
    if (n->kind != DT_NODE_SCALAR || (strcmp(n->str, "amplitude") != 0 && strcmp(n->str, "range") != 0))
      return dt_node_error(n, err, NULL, "%s: 'measure' must be amplitude or range", what);
    k->amplitude = strcmp(n->str, "amplitude") == 0;
  }
  if ((n = dt_node_get(rf, "hours"))) {
    if ((rc = num(u, n, "1", &k->hours, k, "hours", err))) return rc;
    if (!(k->hours > 0)) return dt_node_error(n, err, NULL, "%s: 'hours' must be > 0", what);
  }
  k->kind = DT_CK_FATIGUE;
  k->sense = DT_CK_BELOW;
  k->unit = "1";
  return 0;
}

/* {signal, stat, window, below | above} or fatigue. */
static int parse_signal(dtUnits *u, const dtModel *m, const dtNode *v, dtCheck *k, int metric, dtError *err) {
  static const char *const ks[] = {"signal", "stat", "window", "below", "above", "load_case", NULL};
  static const char *const kf[] = {"signal", "rainflow", "max_damage", "window", "load_case", NULL};
  int fat = dt_node_get(v, "rainflow") != NULL;
  char what[200];
  snprintf(what, sizeof what, "check '%s'", k->name);
  int rc = dt_node_check_keys(v, fat ? kf : ks, what, NULL, err);
  if (rc || (rc = find_signal(m, dt_node_get(v, "signal"), k, k->signal, err)) ||
      (rc = parse_window(u, dt_node_get(v, "window"), k, err)))
    return rc;
  const char *su = dt_sensor_unit(m, sensor_index(m, k->signal));
  k->unit = (!strcmp(su, "teeth") || !strcmp(su, "-")) ? "1" : su;
  if (fat) return parse_fatigue(u, v, k, err);
  k->kind = DT_CK_SIGNAL;
  k->stat = DT_STAT_ABS_MAX;
  const dtNode *st = dt_node_get(v, "stat"), *be = dt_node_get(v, "below"), *ab = dt_node_get(v, "above");
  if (st && (st->kind != DT_NODE_SCALAR || (k->stat = dt_stat_parse(st->str)) < 0))
    return dt_node_error(st, err, NULL,
                         "%s: unknown stat '%s'; expected one of: abs_max, max, min, rms, p2p, mean", what,
                         st->kind == DT_NODE_SCALAR ? st->str : "?");
  if (be && ab) return dt_node_error(ab, err, NULL, "%s: give one of 'below' and 'above', not both", what);
  if (!be && !ab) {
    if (metric) {
      k->sense = DT_CK_NOLIMIT;
      return 0;
    }
    return dt_node_error(v, err, NULL, "%s: missing the limit: 'below: VALUE' or 'above: VALUE'", what);
  }
  k->sense = be ? DT_CK_BELOW : DT_CK_ABOVE;
  return num(u, be ? be : ab, k->unit, &k->limit, k, be ? "below" : "above", err);
}

/* {spline, ...} or {mesh, ...}. */
static int parse_elem_check(dtUnits *u, const dtModel *m, const dtNode *v, dtCheck *k, int spline,
                            dtError *err) {
  static const char *const kspl[] = {"spline",
                                     "min_teeth_in_contact",
                                     "no_separation",
                                     "max_tooth_torque",
                                     "rigid_ok_within",
                                     "signals",
                                     "stat",
                                     "window",
                                     "load_case",
                                     NULL};
  static const char *const kmesh[] = {
      "mesh", "max_separation_fraction", "max_impacts_per_s", "window", "load_case", NULL};
  static const char *const spl_kinds[] = {"min_teeth_in_contact", "no_separation", "max_tooth_torque",
                                          "rigid_ok_within", NULL};
  static const char *const mesh_kinds[] = {"max_separation_fraction", "max_impacts_per_s", NULL};
  char what[200];
  snprintf(what, sizeof what, "check '%s'", k->name);
  int rc = dt_node_check_keys(v, spline ? kspl : kmesh, what, NULL, err);
  if (rc || (rc = parse_window(u, dt_node_get(v, "window"), k, err))) return rc;
  const char *const *kinds = spline ? spl_kinds : mesh_kinds;
  const dtNode *lim = NULL;
  int which = -1;
  for (int i = 0; kinds[i]; i++)
    if (dt_node_get(v, kinds[i])) {
      if (lim)
        return dt_node_error(dt_node_get(v, kinds[i]), err, NULL,
                             "%s: one requirement per check ('%s' and '%s')", what, kinds[which], kinds[i]);
      lim = dt_node_get(v, kinds[i]);
      which = i;
    }
  if (!lim)
    return dt_node_error(v, err, NULL, "%s: say what to check: one of %s", what,
                         spline ? "min_teeth_in_contact, no_separation, max_tooth_torque, rigid_ok_within"
                                : "max_separation_fraction, max_impacts_per_s");
  const dtNode *en = dt_node_get(v, spline ? "spline" : "mesh");
  int assume = spline && which == 3;
  if ((rc = find_elem(m, en, k,
                      assume   ? -1
                      : spline ? DT_CONTACT_TEETH
                               : DT_CONTACT_FLANK,
                      assume   ? "spline with a rigid assumption"
                      : spline ? "spline (teeth in contact)"
                               : "gear mesh (flank contact)",
                      err)))
    return rc;
  if ((dt_node_get(v, "signals") || dt_node_get(v, "stat")) && !assume)
    return dt_node_error(dt_node_get(v, "signals") ? dt_node_get(v, "signals") : dt_node_get(v, "stat"), err,
                         NULL, "%s: 'signals' and 'stat' belong to rigid_ok_within", what);
  if (!spline) {
    k->kind = which == 0 ? DT_CK_SEPARATION : DT_CK_IMPACTS;
    k->sense = DT_CK_BELOW;
    k->unit = which == 0 ? "1" : "1/s";
    return num(u, lim, "1", &k->limit, k, kinds[which], err);
  }
  if (which == 1) {
    int yes;
    if ((rc = parse_bool(lim, &yes, k, "no_separation", err))) return rc;
    if (!yes)
      return dt_node_error(lim, err, NULL, "%s: 'no_separation: false' checks nothing; remove the check",
                           what);
    k->kind = DT_CK_NO_SEP;
    k->sense = DT_CK_ABOVE;
    k->limit = 1;
    k->unit = "teeth";
    return 0;
  }
  k->kind = which == 0 ? DT_CK_TEETH_MIN : which == 2 ? DT_CK_TOOTH_TORQUE : DT_CK_ASSUME;
  k->sense = which == 0 ? DT_CK_ABOVE : DT_CK_BELOW;
  k->unit = which == 0 ? "teeth" : which == 2 ? "N.m" : "1";
  if ((rc = num(u, lim, which == 2 ? "N.m" : "1", &k->limit, k, kinds[which], err))) return rc;
  if (!assume) return 0;
  const dtNode *sg = dt_node_get(v, "signals"), *st = dt_node_get(v, "stat");
  if (!sg || sg->kind != DT_NODE_SEQ || sg->n == 0)
    return dt_node_error(sg ? sg : v, err, NULL, "%s: rigid_ok_within needs 'signals: [SENSOR, ...]'", what);
  if (!(k->sigs = calloc(sg->n, sizeof *k->sigs))) return oom(err);
  for (size_t i = 0; i < sg->n; i++, k->nsig++)
    if ((rc = find_signal(m, sg->items[i], k, k->sigs[i], err))) return rc;
  k->stat = DT_STAT_ABS_MAX;
  if (st && (st->kind != DT_NODE_SCALAR || (k->stat = dt_stat_parse(st->str)) < 0))
    return dt_node_error(st, err, NULL,
                         "%s: unknown stat; expected one of: abs_max, max, min, rms, p2p, mean", what);
  return 0;
}

static int parse_check(dtChecks *c, dtUnits *u, const dtModel *m, const dtNode *kn, const dtNode *v,
                       int metric, dtError *err) {
  dtCheck *k = &c->ck[c->ncheck++];
  copy_str(k->name, sizeof k->name, kn->str);
  copy_str(k->file, sizeof k->file, kn->file);
  k->line = kn->line;
  k->column = kn->column;
  k->elem = -1;
  k->t1 = INFINITY;
  for (int i = 0; i < c->ncheck - 1; i++)
    if (strcmp(c->ck[i].name, k->name) == 0)
      return dt_node_error(kn, err, NULL, "duplicate check name '%s' (checks and metrics share names)",
                           k->name);
  if (v->kind != DT_NODE_MAP) return dt_node_error(v, err, NULL, "check '%s' must be a map", k->name);
  int rc = check_cases(c, k, dt_node_get(v, "load_case"), err);
  if (rc) return rc;
  if (metric && !dt_node_get(v, "signal"))
    return dt_node_error(v, err, NULL, "metric '%s': a metric is {signal, stat, window} (limits optional)",
                         k->name);
  const dtNode *mm = dt_node_get(v, "mode_margin");
  if (mm) {
    static const char *const km[] = {"mode_margin", "load_case", NULL};
    char what[200];
    snprintf(what, sizeof what, "check '%s'", k->name);
    if ((rc = dt_node_check_keys(v, km, what, NULL, err))) return rc;
    k->kind = DT_CK_MODES;
    return parse_modes(u, m, mm, k, err);
  }
  if (dt_node_get(v, "signal")) return parse_signal(u, m, v, k, metric, err);
  if (dt_node_get(v, "spline")) return parse_elem_check(u, m, v, k, 1, err);
  if (dt_node_get(v, "mesh")) return parse_elem_check(u, m, v, k, 0, err);
  return dt_node_error(v, err, NULL,
                       "check '%s': say what it checks: one of the keys signal, spline, mesh, mode_margin",
                       k->name);
}

static int parse_checks(dtChecks *c, const dtCheckSource *src, const dtModel *m, dtError *err) {
  const dtNode *secs[2] = {src->checks, src->metrics};
  size_t n = 0;
  for (int i = 0; i < 2; i++) {
    if (secs[i] && secs[i]->kind != DT_NODE_MAP)
      return dt_node_error(secs[i], err, NULL, "'%s' must be a map of name -> check",
                           i ? "metrics" : "checks");
    n += secs[i] ? secs[i]->n : 0;
  }
  c->ck = calloc(n ? n : 1, sizeof *c->ck);
  if (!c->ck) return oom(err);
  dtUnits *u = dt_units_new();
  if (!u) return oom(err);
  int rc = 0;
  for (int i = 0; i < 2 && !rc; i++)
    for (size_t j = 0; secs[i] && j < secs[i]->n && !rc; j++)
      rc = parse_check(c, u, m, secs[i]->keys[j], secs[i]->items[j], i, err);
  dt_units_free(u);
  return rc;
}

/* ---------------------------------------------------------------- units */

static int add_sensor(dtNode *root, const char *name, const char *quantity, const char *of) {
  dtNode *sens = dt_node_get(root, "sensors");
  if (!sens) {
    if (!(sens = dt_node_new_map(root->file, root->line, root->column)) ||
        dt_node_map_set(root, "sensors", sens))
      return -1;
  }
  if (sens->kind != DT_NODE_MAP) return -1;
  dtNode *s = dt_node_new_map(sens->file, sens->line, sens->column);
  dtNode *q = dt_node_new_scalar(quantity, sens->file, sens->line, sens->column);
  dtNode *o = dt_node_new_scalar(of, sens->file, sens->line, sens->column);
  if (!s || !q || !o || dt_node_map_set(s, "quantity", q) || ((q = NULL), dt_node_map_set(s, "of", o)) ||
      ((o = NULL), dt_node_map_set(sens, name, s))) {
    dt_node_free(q);
    dt_node_free(o);
    dt_node_free(s);
    return -1;
  }
  return 0;
}

/* Compile load case ci (rigid: the element made rigid, -1 none) into unit u. */
static int compile_unit(dtChecks *c, const dtCheckSource *src, const dtModel *base, int ci, int rigid,
                        dtCkUnit *un, dtError *err) {
  const dtLoadCase *lc = &c->lc[ci];
  dtDoc *d = dt_doc_clone(src->model);
  if (!d) return oom(err);
  int rc = dt_doc_apply_sets(d, src->sets, src->nsets, err);
  if (!rc && (rc = dt_doc_apply_sets(d, (const char *const *)lc->sets, lc->nsets, err))) {
    char pre[200];
    snprintf(pre, sizeof pre, "load case '%s': ", lc->name);
    prefix_msg(err->msg, sizeof err->msg, pre);
    copy_str(err->file, sizeof err->file, lc->file);
    err->line = lc->line;
    err->column = lc->column;
  }
  if (!rc && rigid >= 0) {
    const dtElemType *t = base->elem[rigid].type;
    char path[300];
    snprintf(path, sizeof path, "%s.%s", base->elem[rigid].name, t->assume_key);
    rc = dt_doc_set_path(d, path, t->assume_values[0], 1, err);
  }
  /* the element sensors the checks of this case read */
  for (int k = 0; k < c->ncheck && !rc && rigid < 0; k++) {
    const dtCheck *ck = &c->ck[k];
    int uses = 0;
    for (int j = 0; j < ck->ncase; j++) uses |= ck->cases[j] == ci;
    if (!uses || ck->elem < 0 || ck->kind == DT_CK_ASSUME) continue;
    char nc[300], nt[300];
    snprintf(nc, sizeof nc, "__check_%s_contact", ck->elem_name);
    snprintf(nt, sizeof nt, "__check_%s_torque", ck->elem_name);
    if (sensor_index(base, nc) >= 0 || sensor_index(base, nt) >= 0) continue; /* added for an earlier check */
    const dtNode *sens = dt_node_get(d->root, "sensors");
    if (sens && dt_node_get(sens, nc)) continue;
    if (add_sensor(d->root, nc, "teeth_in_contact", ck->elem_name) ||
        add_sensor(d->root, nt, "torque", ck->elem_name))
      rc = oom(err);
  }
  if (!rc && !(un->m = dt_model_compile(d, err))) {
    rc = err->code ? err->code : DT_ERR_INPUT;
    if (lc->nsets || rigid >= 0) {
      /* the base model compiled: the case's overrides are the cause, shown
       * where the case is defined, with the model's position in the text */
      char pre[900];
      snprintf(pre, sizeof pre, "load case '%s'%s%.100s%s: %.500s:%d:%d: ", lc->name,
               rigid >= 0 ? " with " : "", rigid >= 0 ? base->elem[rigid].name : "",
               rigid >= 0 ? " made rigid" : "", err->file, err->line, err->column);
      prefix_msg(err->msg, sizeof err->msg, pre);
      copy_str(err->file, sizeof err->file, lc->file);
      err->line = lc->line;
      err->column = lc->column;
    }
  }
  un->lcase = ci;
  un->rigid = rigid;
  dt_doc_free(d);
  return rc;
}

static int unit_of(const dtChecks *c, int ci, int rigid) {
  for (int i = 0; i < c->nunit; i++)
    if (c->unit[i].lcase == ci && c->unit[i].rigid == rigid) return i;
  return -1;
}

/* Windows and signals against each unit (a load case may change t_end). */
static int check_unit(const dtChecks *c, const dtCkUnit *un, dtError *err) {
  for (int k = 0; k < c->ncheck; k++) {
    const dtCheck *ck = &c->ck[k];
    int uses = 0;
    for (int j = 0; j < ck->ncase; j++) uses |= ck->cases[j] == un->lcase;
    if (!uses || ck->kind == DT_CK_MODES || !un->m) continue;
    double te = un->m->sim.t_end;
    if (isfinite(ck->t1) && ck->t1 > te * (1 + 1e-12))
      return dt_error_set(err, DT_ERR_INPUT, ck->file, ck->line, ck->column, NULL,
                          "check '%s': window [%g, %g] s ends after t_end = %g s of load case '%s'", ck->name,
                          ck->t0, ck->t1, te, c->lc[un->lcase].name);
    if (ck->t0 >= te)
      return dt_error_set(err, DT_ERR_INPUT, ck->file, ck->line, ck->column, NULL,
                          "check '%s': window starts at %g s, after t_end = %g s of load case '%s'", ck->name,
                          ck->t0, te, c->lc[un->lcase].name);
  }
  return 0;
}

static int build_units(dtChecks *c, const dtCheckSource *src, const dtModel *base, dtError *err) {
  c->unit = calloc((size_t)(2 * c->nlc * (c->ncheck + 1)) + 1, sizeof *c->unit);
  if (!c->unit) return oom(err);
  for (int k = 0; k < c->ncheck; k++) {
    const dtCheck *ck = &c->ck[k];
    for (int j = 0; j < ck->ncase; j++) {
      int ci = ck->cases[j];
      int roles[2] = {-1, ck->kind == DT_CK_ASSUME ? ck->elem : -2};
      for (int r = 0; r < 2; r++) {
        if (roles[r] == -2) continue;
        int ui = unit_of(c, ci, roles[r]);
        if (ui < 0) {
          ui = c->nunit;
          int rc = compile_unit(c, src, base, ci, roles[r], &c->unit[ui], err);
          c->nunit++;
          if (rc || (rc = check_unit(c, &c->unit[ui], err))) return rc;
        }
        c->unit[ui].need_sim |= ck->kind != DT_CK_MODES;
      }
    }
  }
  return 0;
}

static int make_results(dtChecks *c, dtError *err) {
  int n = 0;
  for (int k = 0; k < c->ncheck; k++) n += c->ck[k].ncase;
  c->res = calloc((size_t)(n ? n : 1), sizeof *c->res);
  if (!c->res) return oom(err);
  for (int k = 0; k < c->ncheck; k++)
    for (int j = 0; j < c->ck[k].ncase; j++) {
      dtCkResult *r = &c->res[c->nres++];
      r->check = k;
      r->lcase = c->ck[k].cases[j];
      r->limit = c->ck[k].limit;
      r->value = r->margin = NAN;
      if (c->ck[k].nsig && !(r->aux = calloc(2 * (size_t)c->ck[k].nsig, sizeof *r->aux))) return oom(err);
    }
  return 0;
}

int dt_checks_prepare(const dtCheckSource *src, dtChecks *c, dtError *err) {
  memset(c, 0, sizeof *c);
  copy_str(c->model, sizeof c->model, src->model->file);
  dtDoc *d = dt_doc_clone(src->model);
  if (!d) return oom(err);
  /* names are checked against the model with the study's overrides */
  int rc = dt_doc_apply_sets(d, src->sets, src->nsets, err);
  dtModel *base = rc ? NULL : dt_model_compile(d, err);
  dt_doc_free(d);
  if (!base) return err->code ? err->code : DT_ERR_INPUT;
  if (!(rc = parse_cases(c, src->cases, err)) && !(rc = parse_checks(c, src, base, err)) &&
      !(rc = build_units(c, src, base, err)))
    rc = make_results(c, err);
  dt_model_free(base);
  return rc;
}

void dt_checks_free(dtChecks *c) {
  if (!c) return;
  for (int i = 0; i < c->nlc; i++) {
    for (int j = 0; j < c->lc[i].nsets; j++) free(c->lc[i].sets[j]);
    free(c->lc[i].sets);
  }
  for (int k = 0; k < c->ncheck; k++) {
    free(c->ck[k].cases);
    free(c->ck[k].orders);
    free(c->ck[k].sigs);
  }
  for (int i = 0; i < c->nunit; i++) dt_model_free(c->unit[i].m);
  for (int i = 0; i < c->nres; i++) free(c->res[i].aux);
  free(c->lc);
  free(c->ck);
  free(c->unit);
  free(c->res);
  memset(c, 0, sizeof *c);
}

int dt_checks_load(const char *path, const char *checks_path, const char *const *sets, int nsets, dtChecks *c,
                   dtError *err) {
  return dt_checks_load_paths(path, checks_path, sets, nsets, NULL, 0, c, err);
}

int dt_checks_load_paths(const char *path, const char *checks_path, const char *const *sets, int nsets,
                         const char *const *data_path, int ndata, dtChecks *c, dtError *err) {
  memset(c, 0, sizeof *c);
  dtDoc *doc = dt_doc_load_paths(path, data_path, ndata, err), *cdoc = NULL;
  if (!doc) return err->code;
  int rc = 0;
  if (checks_path) {
    static const char *const top[] = {"load_cases", "checks", NULL};
    if (!(cdoc = dt_doc_load(checks_path, err)))
      rc = err->code ? err->code : DT_ERR_INPUT;
    else if (!cdoc->root || cdoc->root->kind != DT_NODE_MAP)
      rc = dt_error_set(err, DT_ERR_INPUT, checks_path, 1, 1, NULL,
                        "a checks file is a map with the sections load_cases and checks");
    else
      rc = dt_node_check_keys(cdoc->root, top, "the checks file", NULL, err);
  }
  const dtNode *from = cdoc ? cdoc->root : doc->root;
  if (!rc && doc->root && doc->root->kind == DT_NODE_MAP && !dt_node_get(from, "checks"))
    rc = dt_error_set(err, DT_ERR_INPUT, cdoc ? checks_path : path, 1, 1, NULL,
                      "no 'checks:' section in %s (name -> {signal: ..., below: ...}; see the README)",
                      cdoc ? "the checks file" : "the model file (or give --checks FILE)");
  if (!rc) {
    dtCheckSource src = {.model = doc,
                         .cases = dt_node_get(from, "load_cases"),
                         .checks = dt_node_get(from, "checks"),
                         .sets = sets,
                         .nsets = nsets};
    rc = dt_checks_prepare(&src, c, err);
  }
  dt_doc_free(cdoc);
  dt_doc_free(doc);
  return rc;
}
