/* dtsim: helpers shared by the element parsers. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "dt_element.h"

const dtParamDesc *dt_elem_param_desc(const dtElemType *t, const char *key) {
  for (int i = 0; t && i < t->nparams; i++)
    if (strcmp(t->params[i].key, key) == 0) return &t->params[i];
  return NULL;
}

int dt_elem_param_check(const dtParamDesc *d, const char *elem_what, double v, dtError *err) {
  const char *dot = strrchr(d->key, '.');
  const char *last = dot ? dot + 1 : d->key;
  char what[400];
  snprintf(what, sizeof what, "%s%s%.*s", elem_what, dot ? " " : "", dot ? (int)(dot - d->key) : 0, d->key);
  if (!isfinite(v))
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "%s: '%s' must be a finite number, got %g", what,
                        last, v);
  switch (d->rule) {
    case DT_PR_NONNEG:
      if (v < 0)
        return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "%s: '%s' must be >= 0, got %g", what, last,
                            v);
      break;
    case DT_PR_POS:
      if (!(v > 0))
        return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "%s: '%s' must be > 0, got %g", what, last,
                            v);
      break;
    case DT_PR_RANGE:
      if (!(v >= d->lo && v < d->hi))
        return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "%s: '%s' %s, got %g", what, last,
                            d->rule_text ? d->rule_text : "is out of range", v);
      break;
    default: break;
  }
  return 0;
}

int dt_elem_param_d(const dtNode *n, const dtParamDesc *d, int required, double dflt, double *out,
                    const dtParseCtx *c, dtError *err) {
  const char *dot = strrchr(d->key, '.');
  const char *last = dot ? dot + 1 : d->key;
  const dtNode *v = dt_node_get(n, last);
  *out = dflt;
  char what[400];
  snprintf(what, sizeof what, "%s%s%.*s", c->what, dot ? " " : "", dot ? (int)(dot - d->key) : 0, d->key);
  if (!v) {
    if (required)
      return dt_node_error(n, err, c->name, "%s: missing required key '%s' [%s]", what, last, d->unit);
    return 0;
  }
  char w[420];
  snprintf(w, sizeof w, "%s: '%s'", what, last);
  int rc = dt_units_value(c->units, v, d->unit, out, w, c->name, err);
  if (rc) return rc;
  dtError e2;
  if (dt_elem_param_check(d, c->what, *out, &e2)) return dt_node_error(v, err, c->name, "%s", e2.msg);
  return 0;
}

int dt_elem_param(const dtNode *n, const char *key, const char *unit, int required, double dflt, int positive,
                  double *out, const dtParseCtx *c, dtError *err) {
  const dtNode *v = dt_node_get(n, key);
  *out = dflt;
  if (!v) {
    if (required)
      return dt_node_error(n, err, c->name, "%s: missing required key '%s' [%s]", c->what, key, unit);
    return 0;
  }
  char w[320];
  snprintf(w, sizeof w, "%s: '%s'", c->what, key);
  int rc = dt_units_value(c->units, v, unit, out, w, c->name, err);
  if (rc) return rc;
  if (positive > 0 && !(*out > 0))
    return dt_node_error(v, err, c->name, "%s: '%s' must be > 0, got %g", c->what, key, *out);
  if (positive == 0 && *out < 0)
    return dt_node_error(v, err, c->name, "%s: '%s' must be >= 0, got %g", c->what, key, *out);
  return 0;
}

int dt_elem_eval_constraint(const dtElem *e, const dtKin *k, const double *ms, dtElemOut *o) {
  (void)e;
  (void)ms;
  for (int i = 0; i < 2; i++) {
    o->Q[i] = 0.0;
    for (int j = 0; j < 4; j++) o->dQ[i][j] = 0.0;
  }
  o->torque = 0.0;
  o->rel = k->th[0] - k->th[1];
  o->contact = 0.0;
  return 0;
}

double dt_elem_kin_ratio_rigid(const dtElem *e) { return 1.0 / e->ratio; }

int dt_elem_parse_ratio(const dtNode *n, double *ratio, const dtParseCtx *c, dtError *err) {
  const dtNode *rn = dt_node_get(n, "ratio"), *tn = dt_node_get(n, "teeth");
  int rc;
  if (rn && tn)
    return dt_node_error(tn, err, c->name, "%s: give either 'ratio' or 'teeth', not both", c->what);
  if (!rn && !tn)
    return dt_node_error(n, err, c->name,
                         "%s: missing required key 'ratio' (theta_from = ratio * theta_to) "
                         "or 'teeth: [z_from, z_to]'",
                         c->what);
  if (tn) {
    if (tn->kind != DT_NODE_SEQ || tn->n != 2)
      return dt_node_error(tn, err, c->name, "%s: 'teeth' must be a pair [z_from, z_to] of tooth counts",
                           c->what);
    long z[2];
    for (int i = 0; i < 2; i++) {
      char w[320];
      snprintf(w, sizeof w, "%s: 'teeth' %s", c->what, i ? "z_to" : "z_from");
      if ((rc = dt_node_int(tn->items[i], &z[i], 1, 1000000, w, c->name, err))) return rc;
    }
    *ratio = (double)z[1] / (double)z[0];
    return 0;
  }
  char w[320];
  snprintf(w, sizeof w, "%s: 'ratio'", c->what);
  if ((rc = dt_units_value(c->units, rn, "1", ratio, w, c->name, err))) return rc;
  if (!(*ratio != 0) || !isfinite(*ratio))
    return dt_node_error(rn, err, c->name,
                         "%s: 'ratio' must be a finite non-zero number (theta_from = ratio * "
                         "theta_to), got %g",
                         c->what, *ratio);
  return 0;
}

int dt_elem_node_set(dtNode *map, const char *key, const char *text) {
  dtNode *v = dt_node_new_scalar(text, map->file, map->line, map->column);
  if (!v) return -1;
  if (dt_node_map_set(map, key, v)) {
    dt_node_free(v);
    return -1;
  }
  return 0;
}

int dt_elem_node_setnum(dtNode *map, const char *key, double v) {
  char b[64];
  snprintf(b, sizeof b, "%.17g", v);
  return dt_elem_node_set(map, key, b);
}

dtNode *dt_elem_node_submap(dtNode *map, const char *key) {
  dtNode *m = dt_node_get(map, key);
  if (m) return m->kind == DT_NODE_MAP ? m : NULL;
  m = dt_node_new_map(map->file, map->line, map->column);
  if (!m || dt_node_map_set(map, key, m)) {
    dt_node_free(m);
    return NULL;
  }
  return m;
}

double *dt_elem_param_loc(dtElem *e, const char *key, int i) {
  const dtParamDesc *d = dt_elem_param_desc(e->type, key);
  if (!d || d->kind == DT_PD_SIGNAL) return NULL;
  char why[200];
  if (e->type->param_ptr) return e->type->param_ptr(e, d, i, why, sizeof why);
  /* a double member at its offsetof() in the parameter struct */
  // cppcheck-suppress invalidPointerCast
  return d->kind == DT_PD_VALUE ? (double *)((char *)e->p + d->off) : NULL;
}

int dt_elem_param_put(dtElem *e, const char *key, double v, dtError *err) {
  double *p = dt_elem_param_loc(e, key, 0);
  if (!p)
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, e->name, "element '%s' (%s) has no parameter '%s'",
                        e->name, e->type->name, key);
  char what[300];
  snprintf(what, sizeof what, "element '%s' (%s)", e->name, e->type->name);
  int rc = dt_elem_param_check(dt_elem_param_desc(e->type, key), what, v, err);
  if (rc) return rc;
  double old = *p;
  *p = v;
  if (e->type->refresh && (rc = e->type->refresh(e, err))) {
    *p = old;
    dtError e2;
    e->type->refresh(e, &e2);
  }
  return rc;
}

void dt_elem_kin_frame(dtKin *k, double th_s, double w_s) {
  for (int j = 0; j < 2; j++) {
    k->th[j] -= th_s;
    k->w[j] -= w_s;
  }
}
