/* dtsim: model file -> dtModel.  Pipeline: YAML tree (models/dt_node.c, marks
 * kept) -> per-section parsing and validation here -> element specs via the
 * element table -> structure (bodies, Jacobian pattern: core/dt_structure.c). */
#include "dt_loader.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dt_structure.h"
#include "../core/dt_units.h"
#include "../elements/dt_element.h"

static char *xstrdup(const char *s) {
  size_t n = strlen(s) + 1;
  char *r = malloc(n);
  if (r) memcpy(r, s, n);
  return r;
}

static int oom(dtError *err) { return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory"); }

/* "unknown inertia 'x' (did you mean 'y'?)" against the inertia names. */
static int unknown_name(const dtModel *m, const dtNode *n, const char *what, const char *elem,
                        int allow_ground, dtError *err) {
  const char **names = calloc((size_t)m->ninertia + 2, sizeof *names);
  if (!names) return oom(err);
  int k = 0;
  for (int i = 0; i < m->ninertia; i++) names[k++] = m->inertia[i].name;
  if (allow_ground) names[k++] = "ground";
  const char *dym = dt_did_you_mean(n->str, names);
  char hint[200] = "";
  if (dym) snprintf(hint, sizeof hint, " (did you mean '%s'?)", dym);
  free(names);
  return dt_node_error(n, err, elem, "%s: unknown inertia '%s'%s", what, n->str, hint);
}

/* The entries of an inertias map appended to m->inertia: the model file's,
 * then those an element's type generates (expand_element). */
static int inertia_entries(dtModel *m, const dtNode *sec, dtUnits *u, dtError *err) {
  dtInertia *grown = realloc(m->inertia, ((size_t)m->ninertia + sec->n + 1) * sizeof *grown);
  if (!grown) return oom(err);
  m->inertia = grown;
  memset(m->inertia + m->ninertia, 0, (sec->n + 1) * sizeof *grown);
  static const char *const keys[] = {"J", "speed", "angle", NULL};
  for (size_t i = 0; i < sec->n; i++) {
    const dtNode *kn = sec->keys[i], *v = sec->items[i];
    dtInertia *in = &m->inertia[m->ninertia];
    if (strcmp(kn->str, "ground") == 0)
      return dt_node_error(kn, err, kn->str, "'ground' is reserved for the fixed frame; rename the inertia");
    if (dt_model_inertia(m, kn->str) >= 0 || dt_model_elem(m, kn->str) >= 0)
      return dt_node_error(kn, err, kn->str, "duplicate name '%s': already used by an %s", kn->str,
                           dt_model_inertia(m, kn->str) >= 0 ? "inertia" : "element");
    in->name = xstrdup(kn->str);
    if (!in->name) return oom(err);
    m->ninertia++;
    dt_model_index_last_inertia(m);
    in->line = kn->line;
    in->column = kn->column;
    char what[200];
    snprintf(what, sizeof what, "inertia '%s'", kn->str);
    if (v->kind != DT_NODE_MAP) return dt_node_error(v, err, kn->str, "%s must be a map {J: ...}", what);
    int rc = dt_node_check_keys(v, keys, what, kn->str, err);
    if (rc) return rc;
    const dtNode *jn = dt_node_get(v, "J");
    if (!jn) return dt_node_error(v, err, kn->str, "%s: missing required key 'J' [kg.m2]", what);
    char jw[300];
    snprintf(jw, sizeof jw, "%s: 'J'", what);
    if ((rc = dt_units_value(u, jn, "kg.m2", &in->J, jw, kn->str, err))) return rc;
    /* J = 0 (a massless connection node) is accepted here; the structure
     * builder rejects it unless other inertias fix the node's motion */
    if (!(in->J >= 0))
      return dt_node_error(jn, err, kn->str, "%s: 'J' must be > 0 kg.m2 (or 0 for a massless node), got %g",
                           what, in->J);
    in->jline = jn->line;
    in->jcolumn = jn->column;
    const dtNode *sn = dt_node_get(v, "speed"), *an = dt_node_get(v, "angle");
    if (sn) {
      snprintf(jw, sizeof jw, "%s: 'speed'", what);
      if ((rc = dt_units_value(u, sn, "rad/s", &in->speed0, jw, kn->str, err))) return rc;
      in->has_speed0 = 1;
    }
    if (an) {
      snprintf(jw, sizeof jw, "%s: 'angle'", what);
      if ((rc = dt_units_value(u, an, "rad", &in->angle0, jw, kn->str, err))) return rc;
      in->has_angle0 = 1;
    }
  }
  return 0;
}

static int parse_inertias(dtModel *m, const dtNode *sec, dtUnits *u, dtError *err) {
  if (!sec)
    return dt_error_set(err, DT_ERR_INPUT, m->file, 1, 1, NULL,
                        "missing required section 'inertias' (name -> {J: ...})");
  if (sec->kind != DT_NODE_MAP || sec->n == 0)
    return dt_node_error(sec, err, NULL, "'inertias' must be a non-empty map of name -> {J: ...}");
  return inertia_entries(m, sec, u, err);
}

static int parse_node_ref(const dtModel *m, const dtNode *el, const char *key, int allow_ground,
                          const char *what, const char *elem, int *out, dtError *err) {
  const dtNode *n = dt_node_get(el, key);
  if (!n)
    return dt_node_error(el, err, elem, "%s: missing required key '%s' (an inertia name%s)", what, key,
                         allow_ground ? " or 'ground'" : "");
  if (n->kind != DT_NODE_SCALAR)
    return dt_node_error(n, err, elem, "%s: '%s' must be an inertia name", what, key);
  if (strcmp(n->str, "ground") == 0) {
    if (!allow_ground)
      return dt_node_error(n, err, elem, "%s: '%s: ground' is not allowed for this element type", what, key);
    *out = DT_GROUND;
    return 0;
  }
  *out = dt_model_inertia(m, n->str);
  if (*out < 0) return unknown_name(m, n, what, elem, allow_ground, err);
  return 0;
}

/* The nodes of a type with its own node keys (node_keys: any may be
 * ground), read before its parse; the support must be a third inertia. */
static int node_key_refs(const dtModel *m, const dtNode *v, const char *const *nk, const char *what,
                         const char *name, dtElem *e, dtError *err) {
  if (!dt_node_get(v, nk[2])) return 0;
  int rc = parse_node_ref(m, v, nk[2], 1, what, name, &e->support, err);
  if (!rc && e->support >= 0 && (e->support == e->node[0] || e->support == e->node[1]))
    return dt_node_error(dt_node_get(v, nk[2]), err, name,
                         "%s: '%s' must be a third inertia, not '%s' or '%s'", what, nk[2], nk[0], nk[1]);
  return rc;
}

static int element_entries(dtModel *m, const dtNode *sec, dtUnits *u, const dtFiles *files, dtError *err);

/* An element whose type stands for several (dtElemType.expand): its
 * generated inertias and elements, compiled as if the file gave them. */
static int expand_element(dtModel *m, int ie, const dtNode *v, const dtParseCtx *c, dtUnits *u,
                          const dtFiles *files, dtError *err) {
  dtNode *ins = dt_node_new_map(v->file, v->line, v->column),
         *els = dt_node_new_map(v->file, v->line, v->column);
  int rc = ins && els ? m->elem[ie].type->expand(&m->elem[ie], v, c, ins, els, err) : oom(err);
  int i0 = m->ninertia, e0 = m->nelem;
  if (!rc && ins && ins->n) rc = inertia_entries(m, ins, u, err);
  for (int i = i0; i < m->ninertia; i++) m->inertia[i].gen = ie + 1;
  if (!rc && els && els->n) rc = element_entries(m, els, u, files, err);
  for (int k = e0; k < m->nelem; k++)
    if (!m->elem[k].gen) m->elem[k].gen = ie + 1;
  dtElem *e = &m->elem[ie];
  e->gin0 = i0;
  e->ngin = m->ninertia - i0;
  e->child0 = e0;
  e->nchild = m->nelem - e0;
  dt_node_free(ins);
  dt_node_free(els);
  return rc;
}

static int parse_elements(dtModel *m, const dtNode *sec, dtUnits *u, const dtFiles *files, dtError *err) {
  if (!sec) return 0;
  if (sec->kind != DT_NODE_MAP)
    return dt_node_error(sec, err, NULL, "'elements' must be a map of name -> element");
  return element_entries(m, sec, u, files, err);
}

/* The entries of an elements map appended to m->elem (the file's; those a
 * type generates follow the element that made them). */
static int element_entries(dtModel *m, const dtNode *sec, dtUnits *u, const dtFiles *files, dtError *err) {
  for (size_t i = 0; i < sec->n; i++) {
    const dtNode *kn = sec->keys[i], *v = sec->items[i];
    const char *name = kn->str;
    if (dt_model_inertia(m, name) >= 0 || strcmp(name, "ground") == 0)
      return dt_node_error(kn, err, name, "duplicate name '%s': already used by an inertia", name);
    if (dt_model_elem(m, name) >= 0)
      return dt_node_error(kn, err, name, "duplicate name '%s': already used by an element", name);
    if (m->nelem + 2 > m->elem_cap) {
      /* geometric growth: a 100,000-element file is not copied 100,000 times */
      int cap = m->elem_cap > 0 ? 2 * m->elem_cap : 16;
      if (cap < m->nelem + 2) cap = m->nelem + 2;
      dtElem *grown = realloc(m->elem, (size_t)cap * sizeof *grown);
      if (!grown) return oom(err);
      m->elem = grown;
      m->elem_cap = cap;
    }
    memset(m->elem + m->nelem, 0, 2 * sizeof *m->elem);
    dtElem *e = &m->elem[m->nelem];
    e->name = xstrdup(name);
    if (!e->name) return oom(err);
    m->nelem++;
    dt_model_index_last_elem(m);
    e->line = kn->line;
    e->column = kn->column;
    if (v->kind != DT_NODE_MAP)
      return dt_node_error(v, err, name, "element '%s' must be a map {type: ..., from: ..., to: ...}", name);
    const dtNode *tn = dt_node_get(v, "type");
    if (!tn || tn->kind != DT_NODE_SCALAR || !(e->type = dt_elem_type(tn->str))) {
      const char *names[64];
      char list[600], hint[100] = "";
      dt_elem_type_list(NULL, names, 64, ", ", list, sizeof list);
      if (!tn)
        return dt_node_error(v, err, name, "element '%s': missing required key 'type' (one of: %s)", name,
                             list);
      if (tn->kind != DT_NODE_SCALAR)
        return dt_node_error(tn, err, name, "element '%s': 'type' must be a name", name);
      const char *dym = dt_did_you_mean(tn->str, names);
      if (dym) snprintf(hint, sizeof hint, " (did you mean '%s'?)", dym);
      return dt_node_error(tn, err, name, "element '%s': unknown type '%s'%s; expected one of: %s", name,
                           tn->str, hint, list);
    }
    char what[200];
    snprintf(what, sizeof what, "element '%s' (%s)", name, e->type->name);
    int rc;
    static const char *const fromto[] = {"from", "to", "support"};
    const char *const *nk = e->type->node_keys ? e->type->node_keys : fromto;
    int own = e->type->node_keys != NULL;
    if ((rc = parse_node_ref(m, v, nk[0], own || e->type->ground_from, what, name, &e->node[0], err)))
      return rc;
    if ((rc = parse_node_ref(m, v, nk[1], own || e->type->ground_to, what, name, &e->node[1], err)))
      return rc;
    if (e->node[0] == e->node[1] && !(own && e->node[0] < 0))
      return dt_node_error(dt_node_get(v, nk[1]), err, name, "%s: '%s' and '%s' are the same inertia", what,
                           nk[0], nk[1]);
    dtParseCtx ctx = {.units = u, .dir = files->dir, .files = files, .name = name, .what = what};
    e->ratio = 1.0;
    e->support = DT_GROUND;
    if (own && (rc = node_key_refs(m, v, nk, what, name, e, err))) return rc;
    if ((rc = e->type->parse(e, v, &ctx, err))) return rc;
    /* `support: INERTIA` (the housing of a gear); the type's parse has
     * accepted the key (others reject it as unknown) */
    if (!own && dt_node_get(v, "support")) {
      if ((rc = parse_node_ref(m, v, "support", 1, what, name, &e->support, err))) return rc;
      if (e->support >= 0 && (e->support == e->node[0] || e->support == e->node[1]))
        return dt_node_error(dt_node_get(v, "support"), err, name,
                             "%s: 'support' must be a third inertia (the housing), not 'from' or 'to'", what);
    }
    if (e->type->expand && (rc = expand_element(m, m->nelem - 1, v, &ctx, u, files, err))) return rc;
  }
  return 0;
}

static int parse_loads(dtModel *m, const dtNode *sec, dtUnits *u, const dtFiles *files, dtError *err) {
  if (!sec) return 0;
  if (sec->kind != DT_NODE_SEQ)
    return dt_node_error(sec, err, NULL, "'loads' must be a list of {on: INERTIA, torque: SIGNAL}");
  m->load = calloc(sec->n ? sec->n : 1, sizeof *m->load);
  if (!m->load) return oom(err);
  static const char *const keys[] = {"on", "torque", NULL};
  for (size_t i = 0; i < sec->n; i++) {
    const dtNode *v = sec->items[i];
    char what[64];
    snprintf(what, sizeof what, "load %zu", i + 1);
    if (v->kind != DT_NODE_MAP) return dt_node_error(v, err, NULL, "%s must be a map {on, torque}", what);
    int rc = dt_node_check_keys(v, keys, what, NULL, err);
    if (rc) return rc;
    const dtNode *on = dt_node_get(v, "on"), *tq = dt_node_get(v, "torque");
    if (!on) return dt_node_error(v, err, NULL, "%s: missing required key 'on' (an inertia name)", what);
    if (!tq) return dt_node_error(v, err, NULL, "%s: missing required key 'torque' (a signal)", what);
    if (on->kind != DT_NODE_SCALAR)
      return dt_node_error(on, err, NULL, "%s: 'on' must be an inertia name", what);
    dtLoad *l = &m->load[m->nload];
    l->inertia = dt_model_inertia(m, on->str);
    if (l->inertia < 0) return unknown_name(m, on, what, NULL, 0, err);
    if ((rc = dt_signal_parse(&l->torque, tq, u, "N.m", files, what, on->str, err))) return rc;
    m->nload++;
  }
  return 0;
}

static int has_contact(const dtElemType *t) { return t->contact != DT_CONTACT_NONE; }
static int has_force(const dtElemType *t) { return t->mesh_force; }

static int parse_sensors(dtModel *m, const dtNode *sec, dtError *err) {
  if (!sec) return 0;
  if (sec->kind != DT_NODE_MAP)
    return dt_node_error(sec, err, NULL, "'sensors' must be a map of name -> {quantity, of}");
  m->sensor = calloc(sec->n ? sec->n : 1, sizeof *m->sensor);
  if (!m->sensor) return oom(err);
  static const char *const keys[] = {"quantity", "of", NULL};
  static const char *const qn[] = {
      "speed",          "angle", "acceleration", "torque", "relative_angle", "teeth_in_contact",
      "relative_speed", "mode",  "mesh_force",   NULL};
  static const dtQuantity qv[] = {DT_Q_SPEED,   DT_Q_ANGLE,    DT_Q_ACCEL, DT_Q_TORQUE, DT_Q_RELANGLE,
                                  DT_Q_CONTACT, DT_Q_RELSPEED, DT_Q_MODE,  DT_Q_FORCE};
  for (size_t i = 0; i < sec->n; i++) {
    const dtNode *kn = sec->keys[i], *v = sec->items[i];
    char what[200];
    snprintf(what, sizeof what, "sensor '%s'", kn->str);
    if (strcmp(kn->str, "time") == 0)
      return dt_node_error(kn, err, kn->str, "sensor name 'time' is reserved for the time column");
    if (v->kind != DT_NODE_MAP)
      return dt_node_error(v, err, kn->str, "%s must be a map {quantity, of}", what);
    int rc = dt_node_check_keys(v, keys, what, kn->str, err);
    if (rc) return rc;
    const dtNode *q = dt_node_get(v, "quantity"), *of = dt_node_get(v, "of");
    if (!q) return dt_node_error(v, err, kn->str, "%s: missing required key 'quantity'", what);
    if (!of) return dt_node_error(v, err, kn->str, "%s: missing required key 'of'", what);
    if (q->kind != DT_NODE_SCALAR || of->kind != DT_NODE_SCALAR)
      return dt_node_error(q->kind != DT_NODE_SCALAR ? q : of, err, kn->str, "%s: expected a name", what);
    int k = -1;
    for (int j = 0; qn[j]; j++)
      if (strcmp(q->str, qn[j]) == 0) k = j;
    if (k < 0) {
      const char *dym = dt_did_you_mean(q->str, qn);
      char hint[100] = "";
      if (dym) snprintf(hint, sizeof hint, " (did you mean '%s'?)", dym);
      return dt_node_error(q, err, kn->str,
                           "%s: unknown quantity '%s'%s; expected one of: speed, angle, "
                           "acceleration, torque, relative_angle, relative_speed, "
                           "teeth_in_contact, mode, mesh_force",
                           what, q->str, hint);
    }
    dtSensor *s = &m->sensor[m->nsensor];
    s->q = qv[k];
    int of_inertia = (s->q == DT_Q_SPEED || s->q == DT_Q_ANGLE || s->q == DT_Q_ACCEL);
    s->index = of_inertia ? dt_model_inertia(m, of->str) : dt_model_elem(m, of->str);
    if (s->index < 0) {
      if (of_inertia) return unknown_name(m, of, what, kn->str, 0, err);
      const char **names = calloc((size_t)m->nelem + 1, sizeof *names);
      if (!names) return oom(err);
      for (int e = 0; e < m->nelem; e++) names[e] = m->elem[e].name;
      const char *dym = dt_did_you_mean(of->str, names);
      char hint[200] = "";
      if (dym) snprintf(hint, sizeof hint, " (did you mean '%s'?)", dym);
      free(names);
      return dt_node_error(of, err, kn->str, "%s: quantity '%s' needs an element, unknown element '%s'%s",
                           what, q->str, of->str, hint);
    }
    if (s->q == DT_Q_CONTACT && m->elem[s->index].type->contact == DT_CONTACT_NONE) {
      char list[300];
      dt_elem_type_list(has_contact, NULL, 0, ", ", list, sizeof list);
      return dt_node_error(of, err, kn->str,
                           "%s: teeth_in_contact needs an element with a contact state (%s), '%s' is a %s",
                           what, list, of->str, m->elem[s->index].type->name);
    }
    if (s->q == DT_Q_FORCE && !m->elem[s->index].type->mesh_force) {
      char list[300];
      dt_elem_type_list(has_force, NULL, 0, ", ", list, sizeof list);
      return dt_node_error(of, err, kn->str, "%s: mesh_force needs a gear mesh (%s), '%s' is a %s", what,
                           list, of->str, m->elem[s->index].type->name);
    }
    if (s->q == DT_Q_MODE && !m->elem[s->index].stickslip)
      return dt_node_error(of, err, kn->str, "%s: 'mode' needs a friction or clutch element, '%s' is a %s",
                           what, of->str, m->elem[s->index].type->name);
    s->name = xstrdup(kn->str);
    if (!s->name) return oom(err);
    m->nsensor++;
  }
  return 0;
}

static int parse_simulation(dtModel *m, const dtNode *sec, dtUnits *u, dtError *err) {
  m->sim = (dtSimSettings){.t_end = 1.0, .dt_out = 1e-3, .rtol = 1e-6, .atol = 1e-9, .max_step = 0};
  if (!sec)
    return dt_error_set(err, DT_ERR_INPUT, m->file, 1, 1, NULL,
                        "missing required section 'simulation' ({t_end, dt_out, rtol, atol})");
  if (sec->kind != DT_NODE_MAP) return dt_node_error(sec, err, NULL, "'simulation' must be a map");
  static const char *const keys[] = {"t_end",      "dt_out",           "rtol", "atol", "max_step",
                                     "max_wall_s", "restart_at_kinks", NULL};
  int rc = dt_node_check_keys(sec, keys, "'simulation'", NULL, err);
  if (rc) return rc;
  const dtNode *rk = dt_node_get(sec, "restart_at_kinks");
  if (rk) {
    if (rk->kind != DT_NODE_SCALAR || (strcmp(rk->str, "true") != 0 && strcmp(rk->str, "false") != 0))
      return dt_node_error(rk, err, NULL, "'simulation': 'restart_at_kinks' must be true or false");
    m->sim.restart_at_kinks = strcmp(rk->str, "true") == 0;
  }
  const char *units[] = {"s", "s", "1", "1", "s", "s"};
  double *dst[] = {&m->sim.t_end, &m->sim.dt_out,   &m->sim.rtol,
                   &m->sim.atol,  &m->sim.max_step, &m->sim.max_wall_s};
  for (int i = 0; i < 6; i++) {
    const dtNode *v = dt_node_get(sec, keys[i]);
    if (!v) {
      if (i < 2) return dt_node_error(sec, err, NULL, "'simulation': missing required key '%s' [s]", keys[i]);
      continue;
    }
    char w[80];
    snprintf(w, sizeof w, "'simulation': '%s'", keys[i]);
    if ((rc = dt_units_value(u, v, units[i], dst[i], w, NULL, err))) return rc;
    /* max_step, max_wall_s: 0 means none */
    if (i >= 4 ? *dst[i] < 0 : !(*dst[i] > 0))
      return dt_node_error(v, err, NULL, "'simulation': '%s' must be %s 0, got %g", keys[i],
                           i >= 4 ? ">=" : ">", *dst[i]);
  }
  if (m->sim.dt_out > m->sim.t_end)
    return dt_node_error(dt_node_get(sec, "dt_out"), err, NULL,
                         "'simulation': 'dt_out' (%g s) is longer than 't_end' (%g s)", m->sim.dt_out,
                         m->sim.t_end);
  if (m->sim.t_end / m->sim.dt_out > 5e7)
    return dt_node_error(dt_node_get(sec, "dt_out"), err, NULL,
                         "'simulation': t_end/dt_out gives more than 5e7 output rows");
  /* a run that needs more steps than the solver may take cannot finish */
  if (m->sim.max_step > 0 && !(m->sim.t_end / m->sim.max_step <= (double)DT_MAX_STEPS))
    return dt_node_error(dt_node_get(sec, "max_step"), err, NULL,
                         "'simulation': t_end/max_step = %.3g steps is beyond the solver's cap of %ld steps: "
                         "'max_step' must be 0 (none) or >= %.3g s",
                         m->sim.t_end / m->sim.max_step, DT_MAX_STEPS, m->sim.t_end / (double)DT_MAX_STEPS);
  return 0;
}

static int parse_initial(dtModel *m, const dtNode *sec, dtUnits *u, dtError *err) {
  m->init_at = 0;
  m->init_speed = 0;
  if (!sec) return 0;
  if (sec->kind != DT_NODE_MAP) return dt_node_error(sec, err, NULL, "'initial' must be a map {speed, at}");
  static const char *const keys[] = {"speed", "at", NULL};
  int rc = dt_node_check_keys(sec, keys, "'initial'", NULL, err);
  if (rc) return rc;
  const dtNode *s = dt_node_get(sec, "speed"), *at = dt_node_get(sec, "at");
  if (s && (rc = dt_units_value(u, s, "rad/s", &m->init_speed, "'speed'", NULL, err))) return rc;
  if (at) {
    if (at->kind != DT_NODE_SCALAR)
      return dt_node_error(at, err, NULL, "'initial': 'at' must be an inertia name");
    m->init_at = dt_model_inertia(m, at->str);
    if (m->init_at < 0) return unknown_name(m, at, "'initial'", NULL, 0, err);
  }
  return 0;
}

dtModel *dt_model_compile(const dtDoc *doc, dtError *err) {
  dtModel *m = calloc(1, sizeof *m);
  dtUnits *u = dt_units_new();
  if (!m || !u) {
    oom(err);
    goto fail;
  }
  m->file = xstrdup(doc->file ? doc->file : "");
  const dtNode *r = doc->root;
  const dtFiles files = {.dir = doc->dir, .data = doc->data_path, .ndata = doc->ndata};
  if (!r || r->kind != DT_NODE_MAP) {
    dt_error_set(err, DT_ERR_INPUT, m->file, r ? r->line : 1, r ? r->column : 1, NULL,
                 "a model file must be a map with sections inertias, elements, loads, sensors, simulation");
    goto fail;
  }
  /* load_cases and checks are read by the checks (analysis/dt_check*), not compiled */
  static const char *const top[] = {"model",      "inertias", "elements", "loads",      "sensors",
                                    "simulation", "initial",  "checks",   "load_cases", NULL};
  if (dt_node_check_keys(r, top, "the model file", NULL, err)) goto fail;
  const dtNode *mn = dt_node_get(r, "model");
  m->name = xstrdup(mn && mn->kind == DT_NODE_SCALAR ? mn->str : "model");
  if (parse_inertias(m, dt_node_get(r, "inertias"), u, err)) goto fail;
  dt_model_index_names(m); /* O(1) name look-ups: loading stays linear in the model's size */
  if (parse_elements(m, dt_node_get(r, "elements"), u, &files, err)) goto fail;
  dt_model_index_names(m);
  if (parse_loads(m, dt_node_get(r, "loads"), u, &files, err)) goto fail;
  if (parse_sensors(m, dt_node_get(r, "sensors"), err)) goto fail;
  if (parse_simulation(m, dt_node_get(r, "simulation"), u, err)) goto fail;
  if (parse_initial(m, dt_node_get(r, "initial"), u, err)) goto fail;
  if (dt_model_build_structure(m, err)) goto fail;
  dt_units_free(u);
  return m;
fail:
  dt_units_free(u);
  dt_model_free(m);
  return NULL;
}

int dt_doc_apply_sets(dtDoc *doc, const char *const *sets, int nsets, dtError *err) {
  for (int i = 0; i < nsets; i++) {
    const char *eq = strchr(sets[i], '=');
    if (!eq || eq == sets[i])
      return dt_error_set(err, DT_ERR_INPUT, "--set", 0, 0, NULL,
                          "'--set %s': expected PATH=VALUE, e.g. sp1.G=rigid", sets[i]);
    char path[512];
    size_t n = (size_t)(eq - sets[i]);
    if (n >= sizeof path) n = sizeof path - 1;
    memcpy(path, sets[i], n);
    path[n] = '\0';
    int rc = dt_doc_set_path(doc, path, eq + 1, 1, err);
    if (rc) return rc;
  }
  return 0;
}

dtDoc *dt_doc_load_paths(const char *path, const char *const *data_path, int ndata, dtError *err) {
  dtDoc *doc = dt_doc_load(path, err);
  for (int i = 0; doc && i < ndata; i++)
    if (dt_doc_add_data_path(doc, data_path[i], err)) {
      dt_doc_free(doc);
      doc = NULL;
    }
  return doc;
}

dtModel *dt_model_load(const char *path, const char *const *sets, int nsets, dtError *err) {
  return dt_model_load_paths(path, sets, nsets, NULL, 0, err);
}

dtModel *dt_model_load_paths(const char *path, const char *const *sets, int nsets,
                             const char *const *data_path, int ndata, dtError *err) {
  dtDoc *doc = dt_doc_load_paths(path, data_path, ndata, err);
  if (!doc) return NULL;
  dtModel *m = NULL;
  if (dt_doc_apply_sets(doc, sets, nsets, err) == 0) m = dt_model_compile(doc, err);
  dt_doc_free(doc);
  return m;
}
