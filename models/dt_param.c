/* dtsim: parameter handles on a compiled model (see dt_param.h).  What a
 * path may name comes from the element table (each type's params[]), the
 * signals' own paths (core/dt_signal.c) and the fixed keys of inertias,
 * simulation and initial; the rules are the loader's. */
#include "dt_param.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../core/dt_units.h"
#include "../elements/dt_element.h"
#include "dt_structure.h"

static const char *const inertia_keys[] = {"J", "speed", "angle", NULL};
static const char *const inertia_units[] = {"kg.m2", "rad/s", "rad"};
static const char *const sim_keys[] = {"t_end", "dt_out", "rtol", "atol", "max_step", NULL};
static const char *const sim_units[] = {"s", "s", "1", "1", "s"};

static void elem_what(const dtElem *e, char *buf, size_t n) {
  snprintf(buf, n, "element '%s' (%s)", e->name, e->type->name);
}

/* "a, b, c" of a NULL-terminated list into buf. */
static void join_list(const char *const *list, char *buf, size_t n) {
  buf[0] = '\0';
  for (int i = 0; list[i]; i++) {
    size_t l = strlen(buf);
    snprintf(buf + l, n - l, "%s%s", i ? ", " : "", list[i]);
  }
}

static int key_error(const char *path, const char *what, const char *key, const char *const *keys,
                     const char *tail, dtError *err) {
  char list[600], hint[120] = "";
  join_list(keys, list, sizeof list);
  const char *dym = dt_did_you_mean(key, keys);
  if (dym) snprintf(hint, sizeof hint, " (did you mean '%s'?)", dym);
  return dt_error_set(err, DT_ERR_INPUT, "--set", 0, 0, NULL,
                      "'%s': %s has no numeric parameter '%s'%s; it has: %s%s", path, what, key, hint,
                      list[0] ? list : "none", tail ? tail : "");
}

static int find_elem(const dtModel *m, int e, const char *path, const char *key, dtParam *h, dtError *err) {
  const dtElem *el = &m->elem[e];
  const dtElemType *t = el->type;
  char what[200];
  elem_what(el, what, sizeof what);
  h->owner = DT_PO_ELEM;
  h->index = e;
  for (int i = 0; i < t->nparams; i++) {
    const dtParamDesc *d = &t->params[i];
    size_t lk = strlen(d->key);
    if (strncmp(key, d->key, lk) != 0 || (key[lk] != '\0' && key[lk] != '.')) continue;
    h->field = i;
    char why[200] = "";
    if (d->kind == DT_PD_VALUE && key[lk] == '\0') {
      if (t->param_ptr && !t->param_ptr((dtElem *)el, d, 0, why, sizeof why))
        return dt_error_set(err, DT_ERR_INPUT, "--set", 0, 0, el->name, "'%s': %s has no '%s': %s", path,
                            what, d->key, why);
      return 0;
    }
    if (d->kind == DT_PD_ARRAY && key[lk] == '.') {
      char *end = NULL;
      long k = strtol(key + lk + 1, &end, 10);
      int len = t->param_len ? t->param_len(el, d) : 0;
      if (!t->param_ptr((dtElem *)el, d, 0, why, sizeof why) && why[0])
        return dt_error_set(err, DT_ERR_INPUT, "--set", 0, 0, el->name, "'%s': %s has no '%s': %s", path,
                            what, d->key, why);
      if (!end || *end || end == key + lk + 1 || k < 0 || k >= len)
        return dt_error_set(err, DT_ERR_INPUT, "--set", 0, 0, el->name,
                            "'%s': %s: '%s' is numbered 0 .. %d, got '%s'", path, what, d->key, len - 1,
                            key + lk + 1);
      h->item = (int)k;
      return 0;
    }
    if (d->kind == DT_PD_SIGNAL) {
      dtSignal *s = t->param_signal((dtElem *)el, d);
      const char *unit;
      dtError e2;
      if (dt_signal_param(s, key[lk] ? key + lk + 1 : "", d->unit, &h->term, &h->slot, &unit, &e2))
        return dt_error_set(err, DT_ERR_INPUT, "--set", 0, 0, el->name, "'%s': %s '%s': %s", path, what,
                            d->key, e2.msg);
      return 0;
    }
  }
  const char *keys[64];
  int nk = 0;
  for (int i = 0; i < t->nparams && nk < 63; i++) keys[nk++] = t->params[i].key;
  keys[nk] = NULL;
  return key_error(
      path, what, key, keys,
      " (keys that set the structure, such as the type, G, teeth or a ratio, change in the model "
      "file or with --set before compiling)",
      err);
}

static int find_inertia(const dtModel *m, int i, const char *path, const char *key, dtParam *h,
                        dtError *err) {
  h->owner = DT_PO_INERTIA;
  h->index = i;
  for (int k = 0; inertia_keys[k]; k++)
    if (strcmp(key, inertia_keys[k]) == 0) {
      h->field = k;
      return 0;
    }
  char what[200];
  snprintf(what, sizeof what, "inertia '%s'", m->inertia[i].name);
  return key_error(path, what, key, inertia_keys, NULL, err);
}

static int find_load(const dtModel *m, const char *path, const char *rest, dtParam *h, dtError *err) {
  char *end = NULL;
  long l = strtol(rest, &end, 10);
  if (!end || end == rest || (*end && *end != '.') || l < 0 || l >= m->nload)
    return dt_error_set(err, DT_ERR_INPUT, "--set", 0, 0, NULL, "'%s': loads are numbered 0 .. %d", path,
                        m->nload - 1);
  const char *sub = *end ? end + 1 : "";
  if (strncmp(sub, "torque", 6) != 0 || (sub[6] && sub[6] != '.'))
    return dt_error_set(err, DT_ERR_INPUT, "--set", 0, 0, NULL,
                        "'%s': the numbers of a load are in its 'torque' signal (loads.%ld.torque...)", path,
                        l);
  h->owner = DT_PO_LOAD;
  h->index = (int)l;
  const char *unit;
  dtError e2;
  if (dt_signal_param(&m->load[l].torque, sub[6] ? sub + 7 : "", "N.m", &h->term, &h->slot, &unit, &e2))
    return dt_error_set(err, DT_ERR_INPUT, "--set", 0, 0, NULL, "'%s': load %ld torque: %s", path, l, e2.msg);
  return 0;
}

static int find_fixed(const char *path, const char *key, const char *section, const char *const *keys,
                      int owner, dtParam *h, dtError *err) {
  h->owner = owner;
  for (int k = 0; keys[k]; k++)
    if (strcmp(key, keys[k]) == 0) {
      h->field = k;
      return 0;
    }
  char what[64];
  snprintf(what, sizeof what, "'%s'", section);
  return key_error(path, what, key, keys, NULL, err);
}

int dt_param_find(const dtModel *m, const char *path, dtParam *h, dtError *err) {
  memset(h, 0, sizeof *h);
  h->index = h->term = h->slot = -1;
  snprintf(h->path, sizeof h->path, "%s", path);
  char first[256];
  size_t k = strcspn(path, ".");
  if (k >= sizeof first || path[k] != '.')
    return dt_error_set(
        err, DT_ERR_INPUT, "--set", 0, 0, NULL,
        "'%s' is not a parameter path (NAME.KEY, e.g. sp1.backlash, motor.J, simulation.t_end)", path);
  memcpy(first, path, k);
  first[k] = '\0';
  const char *rest = path + k + 1;
  if (strcmp(first, "simulation") == 0)
    return find_fixed(path, rest, "simulation", sim_keys, DT_PO_SIM, h, err);
  if (strcmp(first, "initial") == 0) {
    static const char *const ik[] = {"speed", NULL};
    return find_fixed(path, rest, "initial", ik, DT_PO_INITIAL, h, err);
  }
  if (strcmp(first, "loads") == 0) return find_load(m, path, rest, h, err);
  int section = 0; /* 1: elements., 2: inertias. written out */
  if (strcmp(first, "elements") == 0 || strcmp(first, "inertias") == 0) {
    section = first[0] == 'e' ? 1 : 2;
    k = strcspn(rest, ".");
    if (k >= sizeof first || rest[k] != '.')
      return dt_error_set(err, DT_ERR_INPUT, "--set", 0, 0, NULL, "'%s': expected %s.NAME.KEY", path,
                          section == 1 ? "elements" : "inertias");
    memcpy(first, rest, k);
    first[k] = '\0';
    rest += k + 1;
  }
  int e = section == 2 ? -1 : dt_model_elem(m, first);
  if (e >= 0) return find_elem(m, e, path, rest, h, err);
  int i = section == 1 ? -1 : dt_model_inertia(m, first);
  if (i >= 0) return find_inertia(m, i, path, rest, h, err);
  /* unknown name: suggest among elements, inertias and sections */
  size_t n = (size_t)m->nelem + (size_t)m->ninertia + 6;
  const char **names = calloc(n, sizeof *names);
  if (!names) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  size_t c = 0;
  for (int q = 0; q < m->nelem; q++) names[c++] = m->elem[q].name;
  for (int q = 0; q < m->ninertia; q++) names[c++] = m->inertia[q].name;
  names[c++] = "simulation";
  names[c++] = "initial";
  names[c++] = "loads";
  const char *dym = dt_did_you_mean(first, names);
  char hint[300] = "";
  if (dym) snprintf(hint, sizeof hint, " (did you mean '%s'?)", dym);
  free(names);
  return dt_error_set(err, DT_ERR_INPUT, "--set", 0, 0, NULL,
                      "'%s': no element or inertia '%s'%s (a path starts with an element, an inertia, loads, "
                      "simulation or initial)",
                      path, first, hint);
}

/* Where the value lives (NULL: gone, e.g. an out-of-range handle). */
static double *locate(dtModel *m, const dtParam *h) {
  switch (h->owner) {
    case DT_PO_ELEM: {
      if (h->index < 0 || h->index >= m->nelem) return NULL;
      dtElem *e = &m->elem[h->index];
      const dtElemType *t = e->type;
      if (h->field < 0 || h->field >= t->nparams) return NULL;
      const dtParamDesc *d = &t->params[h->field];
      char why[200];
      if (d->kind == DT_PD_SIGNAL) {
        dtSignal *s = t->param_signal(e, d);
        return h->term >= 0 && h->term < s->n ? &s->terms[h->term].a[h->slot] : NULL;
      }
      if (t->param_ptr) return t->param_ptr(e, d, h->item, why, sizeof why);
      /* a double member at its offsetof() in the parameter struct */
      // cppcheck-suppress invalidPointerCast
      return (double *)((char *)e->p + d->off);
    }
    case DT_PO_INERTIA: {
      if (h->index < 0 || h->index >= m->ninertia) return NULL;
      dtInertia *in = &m->inertia[h->index];
      return h->field == 0 ? &in->J : h->field == 1 ? &in->speed0 : &in->angle0;
    }
    case DT_PO_LOAD: {
      if (h->index < 0 || h->index >= m->nload) return NULL;
      dtSignal *s = &m->load[h->index].torque;
      return h->term >= 0 && h->term < s->n ? &s->terms[h->term].a[h->slot] : NULL;
    }
    case DT_PO_SIM: {
      double *f[] = {&m->sim.t_end, &m->sim.dt_out, &m->sim.rtol, &m->sim.atol, &m->sim.max_step};
      return h->field >= 0 && h->field < 5 ? f[h->field] : NULL;
    }
    case DT_PO_INITIAL: return &m->init_speed;
    default: return NULL;
  }
}

double dt_param_get(const dtModel *m, const dtParam *h) {
  const double *p = locate((dtModel *)m, h);
  return p ? *p : NAN;
}

const char *dt_param_unit(const dtModel *m, const dtParam *h) {
  switch (h->owner) {
    case DT_PO_ELEM: {
      const dtParamDesc *d = &m->elem[h->index].type->params[h->field];
      if (d->kind != DT_PD_SIGNAL) return d->unit;
      const char *unit;
      int term, slot;
      const dtSignal *s = m->elem[h->index].type->param_signal(&m->elem[h->index], d);
      const dtSignalTerm *t = &s->terms[h->term];
      char sub[120];
      const char *key = dt_signal_slot_key(t, h->slot);
      snprintf(sub, sizeof sub, "%s%s%s", t->path, t->path[0] && key && key[0] ? "." : "", key ? key : "");
      return dt_signal_param(s, sub, d->unit, &term, &slot, &unit, NULL) ? "1" : unit;
    }
    case DT_PO_INERTIA: return inertia_units[h->field];
    case DT_PO_LOAD: {
      const char *unit;
      int term, slot;
      const dtSignal *s = &m->load[h->index].torque;
      const dtSignalTerm *t = &s->terms[h->term];
      const char *key = dt_signal_slot_key(t, h->slot);
      char sub[120];
      snprintf(sub, sizeof sub, "%s%s%s", t->path, t->path[0] && key && key[0] ? "." : "", key ? key : "");
      return dt_signal_param(s, sub, "N.m", &term, &slot, &unit, NULL) ? "N.m" : unit;
    }
    case DT_PO_SIM: return sim_units[h->field];
    default: return "rad/s";
  }
}

/* The simulation settings' rules, in the loader's words. */
static int sim_check(const dtSimSettings *s, dtError *err) {
  const double v[] = {s->t_end, s->dt_out, s->rtol, s->atol, s->max_step};
  for (int i = 0; i < 5; i++)
    if (!isfinite(v[i]) || (i == 4 ? v[i] < 0 : !(v[i] > 0)))
      return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "'simulation': '%s' must be %s 0, got %g",
                          sim_keys[i], i == 4 ? ">=" : ">", v[i]);
  if (s->dt_out > s->t_end)
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL,
                        "'simulation': 'dt_out' (%g s) is longer than 't_end' (%g s)", s->dt_out, s->t_end);
  if (s->t_end / s->dt_out > 5e7)
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL,
                        "'simulation': t_end/dt_out gives more than 5e7 output rows");
  return 0;
}

/* The rules of the owner, before anything changes. */
static int check(const dtModel *m, const dtParam *h, double v, dtError *err) {
  if (!isfinite(v))
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "'%s' must be a finite number, got %g", h->path,
                        v);
  switch (h->owner) {
    case DT_PO_ELEM: {
      const dtElem *e = &m->elem[h->index];
      const dtParamDesc *d = &e->type->params[h->field];
      char what[200];
      elem_what(e, what, sizeof what);
      if (d->kind == DT_PD_SIGNAL) {
        const dtSignal *s = e->type->param_signal((dtElem *)e, d);
        return dt_signal_param_check(&s->terms[h->term], h->slot, v, err);
      }
      return dt_elem_param_check(d, what, v, err);
    }
    case DT_PO_INERTIA: {
      const dtInertia *in = &m->inertia[h->index];
      if (h->field == 0 && v < 0)
        return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL,
                            "inertia '%s': 'J' must be > 0 kg.m2 (or 0 for a massless node), got %g",
                            in->name, v);
      if (h->field == 0 && v == 0)
        return dt_error_set(
            err, DT_ERR_INPUT, NULL, 0, 0, NULL,
            "inertia '%s': J = 0 (a massless node) is part of the model's structure: give it in "
            "the model file",
            in->name);
      if (h->field == 0 && !(in->J > 0))
        return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL,
                            "inertia '%s' is a massless node (J = 0, part of the model's structure): its J "
                            "changes in the model file",
                            in->name);
      return 0;
    }
    case DT_PO_LOAD: return dt_signal_param_check(&m->load[h->index].torque.terms[h->term], h->slot, v, err);
    case DT_PO_SIM: {
      dtSimSettings s = m->sim;
      double *f[] = {&s.t_end, &s.dt_out, &s.rtol, &s.atol, &s.max_step};
      *f[h->field] = v;
      return sim_check(&s, err);
    }
    default: return 0;
  }
}

/* Position of the owner in the model file, for messages. */
static void place(const dtModel *m, const dtParam *h, dtError *err) {
  if (!err) return;
  snprintf(err->file, sizeof err->file, "%s", m->file ? m->file : "");
  if (h->owner == DT_PO_ELEM) {
    const dtElem *e = &m->elem[h->index];
    err->line = e->line, err->column = e->column;
    snprintf(err->element, sizeof err->element, "%s", e->name);
  } else if (h->owner == DT_PO_INERTIA) {
    const dtInertia *in = &m->inertia[h->index];
    int j = h->field == 0 && in->jline;
    err->line = j ? in->jline : in->line, err->column = j ? in->jcolumn : in->column;
    snprintf(err->element, sizeof err->element, "%s", in->name);
  }
}

/* What derives from the value: an element's refresh, the mass matrix. */
static int derive(dtModel *m, const dtParam *h, dtError *err) {
  if (h->owner == DT_PO_ELEM) {
    dtElem *e = &m->elem[h->index];
    int rc = e->type->refresh ? e->type->refresh(e, err) : 0;
    /* what the element generated follows it (planets, meshes, a clutch) */
    if (!rc && e->type->sync) rc = e->type->sync(m, h->index, err);
    if (!rc && m->elem[h->index].ngin) rc = dt_model_mass_values(m, err);
    return rc;
  }
  if (h->owner == DT_PO_INERTIA && h->field == 0) return dt_model_mass_values(m, err);
  if (h->owner == DT_PO_INERTIA) m->inertia[h->index].has_speed0 |= h->field == 1;
  if (h->owner == DT_PO_INERTIA) m->inertia[h->index].has_angle0 |= h->field == 2;
  return 0;
}

int dt_param_set(dtModel *m, const dtParam *h, double value, dtError *err) {
  double *p = locate(m, h);
  if (!p)
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "'%s': not a parameter of this model", h->path);
  int rc = check(m, h, value, err);
  if (rc) {
    place(m, h, err);
    return rc;
  }
  double old = *p;
  int had_speed = h->owner == DT_PO_INERTIA ? m->inertia[h->index].has_speed0 : 0;
  int had_angle = h->owner == DT_PO_INERTIA ? m->inertia[h->index].has_angle0 : 0;
  *p = value;
  if ((rc = derive(m, h, err))) {
    *p = old;
    if (h->owner == DT_PO_INERTIA) {
      m->inertia[h->index].has_speed0 = had_speed;
      m->inertia[h->index].has_angle0 = had_angle;
    }
    dtError e2;
    derive(m, h, &e2); /* back to the state that held */
    place(m, h, err);
  }
  return rc;
}

int dt_param_set_text(dtModel *m, const dtParam *h, const char *text, dtError *err) {
  dtUnits *u = dt_units_new();
  if (!u) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  double v;
  int rc = dt_units_parse(u, text, dt_param_unit(m, h), &v, err);
  dt_units_free(u);
  return rc ? rc : dt_param_set(m, h, v, err);
}

/* ---- enumeration ---- */

static int each_signal(const dtSignal *s, dtParam *h, const char *prefix, int (*fn)(const dtParam *, void *),
                       void *ctx) {
  for (int t = 0; t < s->n; t++)
    for (int k = 0;; k++) {
      const char *key = dt_signal_slot_key(&s->terms[t], k);
      if (!key) break;
      const char *tp = s->terms[t].path;
      snprintf(h->path, sizeof h->path, "%s%s%s%s%s", prefix, tp[0] ? "." : "", tp,
               tp[0] && key[0] ? "." : "", key);
      h->term = t, h->slot = k;
      int rc = fn(h, ctx);
      if (rc) return rc;
    }
  return 0;
}

int dt_param_each(const dtModel *m, int (*fn)(const dtParam *h, void *ctx), void *ctx) {
  dtParam h;
  int rc;
  /* generated inertias and elements are reached through the element that
   * made them (its parameters) */
  for (int i = 0; i < m->ninertia; i++)
    for (int k = 0; k < 3 && !m->inertia[i].gen; k++) {
      h = (dtParam){.owner = DT_PO_INERTIA, .index = i, .field = k, .term = -1, .slot = -1};
      snprintf(h.path, sizeof h.path, "%s.%s", m->inertia[i].name, inertia_keys[k]);
      if ((rc = fn(&h, ctx))) return rc;
    }
  for (int e = 0; e < m->nelem; e++) {
    dtElem *el = &m->elem[e];
    const dtElemType *t = el->type;
    for (int k = 0; k < t->nparams && !el->gen; k++) {
      const dtParamDesc *d = &t->params[k];
      h = (dtParam){.owner = DT_PO_ELEM, .index = e, .field = k, .term = -1, .slot = -1};
      char why[200] = "";
      if (d->kind == DT_PD_SIGNAL) {
        char prefix[160];
        snprintf(prefix, sizeof prefix, "%s.%s", el->name, d->key);
        if ((rc = each_signal(t->param_signal(el, d), &h, prefix, fn, ctx))) return rc;
        continue;
      }
      int len = d->kind == DT_PD_ARRAY ? (t->param_len ? t->param_len(el, d) : 0) : 1;
      if (d->kind == DT_PD_VALUE && t->param_ptr && !t->param_ptr(el, d, 0, why, sizeof why)) continue;
      for (int i = 0; i < len; i++) {
        h.item = i;
        if (d->kind == DT_PD_ARRAY)
          snprintf(h.path, sizeof h.path, "%s.%s.%d", el->name, d->key, i);
        else
          snprintf(h.path, sizeof h.path, "%s.%s", el->name, d->key);
        if ((rc = fn(&h, ctx))) return rc;
      }
    }
  }
  for (int l = 0; l < m->nload; l++) {
    char prefix[64];
    snprintf(prefix, sizeof prefix, "loads.%d.torque", l);
    h = (dtParam){.owner = DT_PO_LOAD, .index = l, .term = -1, .slot = -1};
    if ((rc = each_signal(&m->load[l].torque, &h, prefix, fn, ctx))) return rc;
  }
  for (int k = 0; k < 5; k++) {
    h = (dtParam){.owner = DT_PO_SIM, .index = -1, .field = k, .term = -1, .slot = -1};
    snprintf(h.path, sizeof h.path, "simulation.%s", sim_keys[k]);
    if ((rc = fn(&h, ctx))) return rc;
  }
  h = (dtParam){.owner = DT_PO_INITIAL, .index = -1, .term = -1, .slot = -1};
  snprintf(h.path, sizeof h.path, "initial.speed");
  return fn(&h, ctx);
}
