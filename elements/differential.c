/* dtsim element `differential`: an open bevel-gear differential between a
 * case (or the pinion shaft that drives it) and two outputs.
 *
 *   {type: differential, case: K, left: L, right: R, ratio: i}
 *   w_case = i (w_left + w_right) / 2        (i = 1: the case itself;
 *                                             i != 0: a final drive in it)
 *   torques: left and right i T_in / 2 each (equal), case -T_in
 *
 * A rigid three-node constraint 1 theta_L + 1 theta_R - (2 / i) theta_K = 0
 * (core/dt_model.h `tri`), eliminated like a supported gear: the case (or,
 * without a clutch on the outputs, the right output) is expressed through
 * the other two.  Any one of case, left and right may be `ground`.
 *
 * Limited slip: `lsd: {preload, bias_ratio}` and/or `locking: SIGNAL` add a
 * clutch between the outputs, the generated element NAME.lsd of type
 * `limited_slip`: the outputs' torques may differ by the locking torque
 * preload + (bias_ratio - 1)/(bias_ratio + 1) |i T_case| + locking(t)
 * (T_case: the torque the case receives; the clutch carries half of it),
 * so T_high / T_low <= bias_ratio under torque; stuck while the torque it
 * must carry is within it: the stick-slip machinery of the friction
 * elements).
 * Its parameters are this element's (NAME.lsd.preload, NAME.lsd.bias_ratio,
 * NAME.locking...).  The reported `torque` is what the differential (and its
 * clutch) apply on `right`; `relative_angle` theta_left - theta_right. */
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dt_element.h"

typedef struct {
  double ratio;   /* w_case / mean output speed [-] */
  int has_lsd;    /* `lsd:` given */
  int has_lock;   /* `locking:` given */
  double preload; /* [N·m] */
  double bias;    /* torque bias ratio [-] */
  dtSignal lock;  /* commanded clutch capacity [N·m] */
} Diff;

static const dtParamDesc params[] = {
    {.key = "lsd.preload", .unit = "N.m", .rule = DT_PR_NONNEG, .off = offsetof(Diff, preload)},
    {.key = "lsd.bias_ratio",
     .unit = "1",
     .rule = DT_PR_RANGE,
     .lo = 1,
     .hi = HUGE_VAL,
     .rule_text = "must be >= 1 (T_high / T_low)",
     .off = offsetof(Diff, bias)},
    {.key = "locking", .unit = "N.m", .kind = DT_PD_SIGNAL},
};

static const char *const node_keys[] = {"left", "right", "case", NULL};

static void diff_free(void *pv) {
  Diff *p = pv;
  if (!p) return;
  dt_signal_free(&p->lock);
  free(p);
}

static int copy(const dtElem *src, void **dst) {
  const Diff *s = src->p;
  Diff *d = malloc(sizeof *d);
  if (!d) return -1;
  *d = *s;
  memset(&d->lock, 0, sizeof d->lock);
  if (dt_signal_copy(&d->lock, &s->lock)) {
    free(d);
    return -1;
  }
  *dst = d;
  return 0;
}

static double *param_ptr(dtElem *e, const dtParamDesc *d, int i, char *why, size_t n) {
  (void)i;
  Diff *p = e->p;
  if (!p->has_lsd) {
    snprintf(why, n, "an open differential without 'lsd'");
    return NULL;
  }
  /* a double member at its offsetof() in the parameter struct */
  // cppcheck-suppress invalidPointerCast
  return (double *)((char *)p + d->off);
}

static dtSignal *param_signal(dtElem *e, const dtParamDesc *d) {
  (void)d;
  return &((Diff *)e->p)->lock;
}

static int parse_lsd(Diff *p, const dtNode *n, const dtParseCtx *c, dtError *err) {
  const dtNode *ln = dt_node_get(n, "lsd");
  p->bias = 1.0;
  if (!ln) return 0;
  static const char *const lk[] = {"preload", "bias_ratio", NULL};
  char what[300];
  snprintf(what, sizeof what, "%s lsd", c->what);
  if (ln->kind != DT_NODE_MAP)
    return dt_node_error(ln, err, c->name, "%s: must be a map {preload, bias_ratio}", what);
  int rc = dt_node_check_keys(ln, lk, what, c->name, err);
  if (!rc) rc = dt_elem_param_d(ln, &params[0], 0, 0, &p->preload, c, err);
  if (!rc) rc = dt_elem_param_d(ln, &params[1], 0, 1, &p->bias, c, err);
  p->has_lsd = 1;
  return rc;
}

static int parse(dtElem *e, const dtNode *n, const dtParseCtx *c, dtError *err) {
  static const char *const keys[] = {"type", "left", "right", "case", "ratio", "lsd", "locking", NULL};
  int rc = dt_node_check_keys(n, keys, c->what, c->name, err);
  if (rc) return rc;
  Diff *p = calloc(1, sizeof *p);
  if (!p) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, c->name, "out of memory");
  e->p = p;
  if (!dt_node_get(n, "case"))
    return dt_node_error(n, err, c->name, "%s: missing required key 'case' (an inertia name or 'ground')",
                         c->what);
  if ((e->node[0] < 0) + (e->node[1] < 0) + (e->support < 0) > 1)
    return dt_node_error(n, err, c->name,
                         "%s: at most one of 'left', 'right' and 'case' may be ground (two hold the third)",
                         c->what);
  p->ratio = 1.0;
  const dtNode *rn = dt_node_get(n, "ratio");
  if (rn) {
    char w[300];
    snprintf(w, sizeof w, "%s: 'ratio'", c->what);
    if ((rc = dt_units_value(c->units, rn, "1", &p->ratio, w, c->name, err))) return rc;
    if (!(p->ratio != 0) || !isfinite(p->ratio))
      return dt_node_error(
          rn, err, c->name,
          "%s: 'ratio' must be a finite non-zero number (w_case = ratio (w_left + w_right) / 2), "
          "got %g",
          c->what, p->ratio);
  }
  if ((rc = parse_lsd(p, n, c, err))) return rc;
  const dtNode *ln = dt_node_get(n, "locking");
  if (ln) {
    char w[300];
    snprintf(w, sizeof w, "%s: 'locking'", c->what);
    if ((rc = dt_signal_parse(&p->lock, ln, c->units, "N.m", c->files, w, c->name, err))) return rc;
    p->has_lock = 1;
  }
  if ((p->has_lsd || p->has_lock) && (e->node[0] < 0 || e->node[1] < 0))
    return dt_node_error(n, err, c->name,
                         "%s: a clutch between the outputs ('lsd', 'locking') needs both outputs", c->what);
  const double cc[3] = {1.0, 1.0, -2.0 / p->ratio};
  const double block[3] = {1.0, 1.0, p->ratio}; /* straight ahead: w_L = w_R = w_case / ratio */
  for (int k = 0; k < 3; k++) {
    e->cc[k] = e->tie[k] = cc[k];
    e->block[k] = block[k];
  }
  e->has_tie = 1;
  e->rigid = 1;
  e->tri = 1;
  e->ratio = p->ratio;
  return 0;
}

static const char *node_name(const dtNode *n, const char *key) {
  const dtNode *v = dt_node_get(n, key);
  return v && v->kind == DT_NODE_SCALAR ? v->str : "ground";
}

static int expand(const dtElem *e, const dtNode *n, const dtParseCtx *c, dtNode *ins, dtNode *els,
                  dtError *err) {
  (void)ins;
  const Diff *p = e->p;
  if (!p->has_lsd && !p->has_lock) return 0;
  char nm[300];
  snprintf(nm, sizeof nm, "%s.lsd", c->name);
  dtNode *m = dt_node_new_map(els->file, els->line, els->column);
  if (!m || dt_node_map_set(els, nm, m)) {
    dt_node_free(m);
    return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, c->name, "out of memory");
  }
  int bad = dt_elem_node_set(m, "type", "limited_slip") ||
            dt_elem_node_set(m, "from", node_name(n, "left")) ||
            dt_elem_node_set(m, "to", node_name(n, "right")) ||
            dt_elem_node_setnum(m, "preload", p->preload) || dt_elem_node_setnum(m, "bias_ratio", p->bias);
  const dtNode *ln = dt_node_get(n, "locking");
  if (!bad && ln) {
    dtNode *cp = dt_node_copy(ln);
    bad = !cp || dt_node_map_set(m, "locking", cp);
    if (bad) dt_node_free(cp);
  }
  return bad ? dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, c->name, "out of memory") : 0;
}

/* The clutch's parameters (and the numbers of its locking signal) from this
 * element's. */
static int sync(dtModel *m, int ie, dtError *err) {
  dtElem *e = &m->elem[ie];
  const Diff *p = e->p;
  if (!e->nchild) return 0;
  dtElem *ch = &m->elem[e->child0];
  int rc = dt_elem_param_put(ch, "preload", p->preload, err);
  if (!rc) rc = dt_elem_param_put(ch, "bias_ratio", p->bias, err);
  const dtParamDesc *ld = dt_elem_param_desc(ch->type, "locking");
  dtSignal *cs = ld ? ch->type->param_signal(ch, ld) : NULL;
  for (int t = 0; !rc && cs && t < cs->n && t < p->lock.n; t++)
    memcpy(cs->terms[t].a, p->lock.terms[t].a, sizeof cs->terms[t].a);
  return rc;
}

const dtElemType dt_differential_type = {
    .name = "differential",
    .node_keys = node_keys,
    .params = params,
    .nparams = 3,
    .param_ptr = param_ptr,
    .param_signal = param_signal,
    .expand = expand,
    .sync = sync,
    .psize = sizeof(Diff),
    .copy = copy,
    .example =
        "{type: differential, left: a, right: b, case: c, ratio: 2.5, lsd: {preload: 0.3, bias_ratio: 2.0}}",
    .parse = parse,
    .free = diff_free,
    .eval = dt_elem_eval_constraint,
};
