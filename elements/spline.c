/* dtsim element `spline`: spline joint with backlash and tooth spacing
 * errors (Kahraman 2001).
 *   x = phi/a,  T = k_tooth * a * G(x) + c * dphi/dt,
 *   G exact (eq. 9b), approximate (eq. 10/13), linear (G = n x) or rigid
 *   (the two inertias become one body; the solver reports the torque).
 * Root functions: the nearest kink of G on each side of the current x
 * (2 per spline, whatever the number of teeth). */
#include <stddef.h>
#include <stdio.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "dt_element.h"
#include "spline_g.h"

typedef struct {
  int n;            /* teeth */
  double kt;        /* stiffness of one tooth contact [N·m/rad] */
  double c;         /* damping of the joint [N·m·s/rad] */
  double a;         /* smallest clearance per flank [rad] */
  dtGKind kind;     /* exact | approximate | linear | rigid */
  dtSpacingKind sk; /* spacing errors: none, linear pattern, tooth values, a sample */
  double step;      /* linear pattern: alpha (units of a) */
  int m;            /* tooth values / sample: how many */
  double *beta;     /* their spacing errors beta [rad] (owned) */
  dtSplineG g;      /* displacement function, built from the above */
} Spline;

static void spline_free(void *pv) {
  Spline *p = pv;
  if (!p) return;
  dt_spline_g_free(&p->g);
  free(p->beta);
  free(p);
}

static const dtParamDesc params[] = {
    {.key = "k_tooth", .unit = "N.m/rad", .rule = DT_PR_NONNEG, .off = offsetof(Spline, kt)},
    {.key = "c", .unit = "N.m.s/rad", .rule = DT_PR_NONNEG, .off = offsetof(Spline, c)},
    {.key = "backlash", .unit = "rad", .rule = DT_PR_NONNEG, .off = offsetof(Spline, a)},
    {.key = "spacing_errors.alpha", .unit = "1", .rule = DT_PR_NONNEG, .off = offsetof(Spline, step)},
    {.key = "spacing_errors.values", .unit = "rad", .kind = DT_PD_ARRAY, .rule = DT_PR_NONNEG},
    {.key = "spacing_errors.sample", .unit = "rad", .kind = DT_PD_ARRAY, .rule = DT_PR_NONNEG},
};
enum { P_ALPHA = 3, P_VALUES = 4, P_SAMPLE = 5 };

/* Build G from the parameters: alpha_i = beta_i / a.  The rules that join
 * keys, in the loader's words. */
static int build(Spline *p, const char *what, dtError *err) {
  if ((p->kind == DT_G_EXACT || p->kind == DT_G_APPROX) && !(p->a > 0))
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL,
                        "%s: G %s needs 'backlash' > 0 rad (the smallest clearance a); use G: "
                        "linear for a joint without clearance",
                        what, p->kind == DT_G_EXACT ? "exact" : "approximate");
  if (p->sk != DT_SE_NONE && !(p->a > 0))
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "%s: spacing_errors need 'backlash' > 0", what);
  double *alpha = NULL;
  if (p->m > 0) {
    alpha = malloc((size_t)p->m * sizeof *alpha);
    if (!alpha) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
    for (int i = 0; i < p->m; i++) alpha[i] = p->beta[i] / p->a;
  }
  dtSplineG g;
  dtError gerr;
  dt_error_clear(&gerr);
  int rc = dt_spline_g_init(&g, p->n, p->kind, p->a > 0 ? p->sk : DT_SE_NONE, p->step, alpha, p->m, &gerr);
  free(alpha);
  if (rc) return dt_error_set(err, rc, NULL, 0, 0, NULL, "%s: %s", what, gerr.msg);
  dt_spline_g_free(&p->g);
  p->g = g;
  return 0;
}

static int refresh(dtElem *e, dtError *err) {
  char what[200];
  snprintf(what, sizeof what, "element '%s' (spline)", e->name);
  return build(e->p, what, err);
}

static double *param_ptr(dtElem *e, const dtParamDesc *d, int i, char *why, size_t n) {
  Spline *p = e->p;
  int k = (int)(d - params);
  if (k == P_ALPHA && p->sk != DT_SE_LINEAR) {
    snprintf(why, n, "its spacing errors are not 'pattern: linear'");
    return NULL;
  }
  if ((k == P_VALUES && p->sk != DT_SE_VALUES) || (k == P_SAMPLE && p->sk != DT_SE_SAMPLE)) {
    snprintf(why, n, "its spacing errors are not given as '%s'", k == P_VALUES ? "values" : "sample");
    return NULL;
  }
  if (k == P_VALUES || k == P_SAMPLE) return i >= 0 && i < p->m ? &p->beta[i] : NULL;
  /* a double member at its offsetof() in the parameter struct */
  // cppcheck-suppress invalidPointerCast
  return (double *)((char *)p + d->off);
}

static int param_len(const dtElem *e, const dtParamDesc *d) {
  const Spline *p = e->p;
  int k = (int)(d - params);
  return (k == P_VALUES && p->sk == DT_SE_VALUES) || (k == P_SAMPLE && p->sk == DT_SE_SAMPLE) ? p->m : 0;
}

static int copy(const dtElem *src, void **dst) {
  const Spline *s = src->p;
  Spline *p = malloc(sizeof *p);
  if (!p) return DT_ERR_MEMORY;
  *p = *s;
  p->beta = NULL;
  memset(&p->g, 0, sizeof p->g);
  if (s->m > 0 && !(p->beta = malloc((size_t)s->m * sizeof *p->beta))) {
    free(p);
    return DT_ERR_MEMORY;
  }
  if (s->m > 0) memcpy(p->beta, s->beta, (size_t)s->m * sizeof *p->beta);
  dtError err;
  if (build(p, "", &err)) {
    spline_free(p);
    return DT_ERR_MEMORY;
  }
  *dst = p;
  return 0;
}

/* spacing_errors: exactly one of pattern linear + alpha, values (one beta per
 * tooth) or sample (inspected teeth, approximate G only). */
static int parse_errors(const dtNode *se, Spline *p, const dtParseCtx *c, const dtNode **at, dtError *err) {
  static const char *const keys[] = {"pattern", "alpha", "values", "sample", NULL};
  char what[200];
  int rc;
  snprintf(what, sizeof what, "%s spacing_errors", c->what);
  if (se->kind != DT_NODE_MAP)
    return dt_node_error(se, err, c->name, "%s: 'spacing_errors' must be a map", c->what);
  if ((rc = dt_node_check_keys(se, keys, what, c->name, err))) return rc;
  const dtNode *pat = dt_node_get(se, "pattern"), *al = dt_node_get(se, "alpha");
  const dtNode *va = dt_node_get(se, "values"), *sa = dt_node_get(se, "sample");
  int nforms = (pat || al) + (va != NULL) + (sa != NULL);
  if (nforms != 1)
    return dt_node_error(se, err, c->name,
                         "%s: give exactly one of 'pattern: linear' + 'alpha', 'values' or 'sample'", what);
  if (pat || al) {
    const char *ps = "linear";
    if (pat && (rc = dt_node_string(pat, &ps, "'pattern'", c->name, err))) return rc;
    if (strcmp(ps, "linear") != 0)
      return dt_node_error(pat, err, c->name, "%s: unknown pattern '%s' (expected 'linear')", what, ps);
    if (!al) return dt_node_error(se, err, c->name, "%s: pattern linear needs 'alpha'", what);
    char aw[300];
    snprintf(aw, sizeof aw, "%s: 'alpha'", what);
    if ((rc = dt_node_number(al, &p->step, aw, c->name, err))) return rc;
    dtError e2;
    if (dt_elem_param_check(&params[P_ALPHA], c->what, p->step, &e2))
      return dt_node_error(al, err, c->name, "%s", e2.msg);
    p->sk = DT_SE_LINEAR;
    return 0;
  }
  const dtNode *vn = va ? va : sa;
  *at = vn;
  p->sk = va ? DT_SE_VALUES : DT_SE_SAMPLE;
  if (vn->kind != DT_NODE_SEQ)
    return dt_node_error(vn, err, c->name, "%s: '%s' must be a list of angles [rad]", what,
                         va ? "values" : "sample");
  p->m = (int)vn->n;
  p->beta = malloc((size_t)(p->m ? p->m : 1) * sizeof *p->beta);
  if (!p->beta) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, c->name, "out of memory");
  for (int i = 0; i < p->m; i++) {
    if ((rc = dt_units_value(c->units, vn->items[i], "rad", &p->beta[i], va ? "values" : "sample", c->name,
                             err)))
      return rc;
    dtError e2;
    if (dt_elem_param_check(&params[va ? P_VALUES : P_SAMPLE], c->what, p->beta[i], &e2))
      return dt_node_error(vn->items[i], err, c->name, "%s", e2.msg);
  }
  if (p->sk == DT_SE_VALUES && p->m != p->n)
    return dt_node_error(vn, err, c->name, "%s: 'values' needs one beta per tooth (%d), got %d", what, p->n,
                         p->m);
  return 0;
}

static int parse(dtElem *e, const dtNode *n, const dtParseCtx *c, dtError *err) {
  static const char *const keys[] = {"type",     "from",           "to", "teeth", "k_tooth", "c",
                                     "backlash", "spacing_errors", "G",  NULL};
  int rc = dt_node_check_keys(n, keys, c->what, c->name, err);
  if (rc) return rc;
  Spline *p = calloc(1, sizeof *p);
  if (!p) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, c->name, "out of memory");
  e->p = p;
  const dtNode *tn = dt_node_get(n, "teeth");
  if (!tn) return dt_node_error(n, err, c->name, "%s: missing required key 'teeth'", c->what);
  long teeth;
  char tw[300];
  snprintf(tw, sizeof tw, "%s: 'teeth'", c->what);
  if ((rc = dt_node_int(tn, &teeth, 1, 100000, tw, c->name, err))) return rc;
  p->n = (int)teeth;
  if ((rc = dt_elem_param_d(n, &params[0], 1, 0, &p->kt, c, err))) return rc;
  if ((rc = dt_elem_param_d(n, &params[1], 0, 0, &p->c, c, err))) return rc;
  if ((rc = dt_elem_param_d(n, &params[2], 0, 0, &p->a, c, err))) return rc;
  dtGKind kind = DT_G_EXACT;
  const dtNode *gn = dt_node_get(n, "G");
  if (gn) {
    const char *gs;
    if ((rc = dt_node_string(gn, &gs, "'G'", c->name, err))) return rc;
    static const char *const kinds[] = {"exact", "approximate", "linear", "rigid", NULL};
    int found = 0;
    for (int i = 0; kinds[i]; i++)
      if (strcmp(gs, kinds[i]) == 0) {
        kind = (dtGKind)i;
        found = 1;
      }
    if (!found) {
      const char *dym = dt_did_you_mean(gs, kinds);
      char hint[64] = "";
      if (dym) snprintf(hint, sizeof hint, " (did you mean '%s'?)", dym);
      return dt_node_error(gn, err, c->name,
                           "%s: 'G' must be exact, approximate, linear or rigid, got '%s'%s", c->what, gs,
                           hint);
    }
  }
  p->kind = kind;
  const dtNode *se = dt_node_get(n, "spacing_errors"), *at = NULL;
  if ((kind == DT_G_EXACT || kind == DT_G_APPROX) && !(p->a > 0)) {
    const dtNode *bn = dt_node_get(n, "backlash");
    return dt_node_error(bn ? bn : n, err, c->name,
                         "%s: G %s needs 'backlash' > 0 rad (the smallest clearance a); use G: "
                         "linear for a joint without clearance",
                         c->what, kind == DT_G_EXACT ? "exact" : "approximate");
  }
  if (se && !(p->a > 0))
    return dt_node_error(se, err, c->name, "%s: spacing_errors need 'backlash' > 0", c->what);
  if (se && (rc = parse_errors(se, p, c, &at, err))) return rc;
  dtError gerr;
  dt_error_clear(&gerr);
  if ((rc = build(p, c->what, &gerr)))
    return gerr.code == DT_ERR_MEMORY ? dt_error_set(err, rc, NULL, 0, 0, c->name, "out of memory")
                                      : dt_node_error(at ? at : (se ? se : n), err, c->name, "%s", gerr.msg);
  e->rigid = (kind == DT_G_RIGID);
  e->ratio = 1.0;
  if (kind == DT_G_EXACT || kind == DT_G_APPROX) {
    e->nroots = 2;
    e->nms = 2;
  }
  return 0;
}

/* ---- what a diagnosis may change (dtElemType.changes / .change) ---- */

static const char *const recal_keys[] = {"c", "k_tooth", NULL};
static const char *const g_names[] = {"exact", "approximate", "linear", "rigid"};

static double stiffness_at(const dtElem *e, int node) {
  (void)node;
  const Spline *p = e->p;
  return e->rigid ? 0.0 : p->n * p->kt;
}

/* Any joint may have a clearance (or its clearance be refitted); a rigid
 * one may be compliant. */
static int changes(const dtElem *e) {
  const Spline *p = e->p;
  return 1 << DT_CHANGE_CLEARANCE | (e->rigid && p->kt > 0 ? 1 << DT_CHANGE_COMPLIANCE : 0);
}

static int change_clearance(const Spline *p, dtNode *node, const dtChangeHints *hi, dtChange *c) {
  double phis = hi->rel_rms;
  if (!(phis > 0) && p->kt > 0 && p->n > 0) phis = hi->torque_rms / (p->n * p->kt);
  if (!(phis > 0)) phis = 1e-4;
  if (p->kind == DT_G_RIGID || p->kind == DT_G_LINEAR || !(p->a > 0)) {
    /* a clearance the model lacks: G exact, backlash a, linear spacing errors alpha */
    dtNode *sm;
    if (dt_elem_node_set(node, "G", "exact") || dt_elem_node_setnum(node, "backlash", phis)) return -1;
    dt_node_map_remove(node, "spacing_errors");
    if (!(sm = dt_elem_node_submap(node, "spacing_errors")) || dt_elem_node_set(sm, "pattern", "linear") ||
        dt_elem_node_setnum(sm, "alpha", 0.05))
      return -1;
    if (p->kt <= 0 &&
        dt_elem_node_setnum(node, "k_tooth", hi->torque_rms > 0 ? hi->torque_rms / (p->n * phis) : 1e5))
      return -1;
    c->fresh = 1;
    c->np = 2;
    c->par[0] = (dtChangePar){"backlash", "backlash", phis, 1.0};
    c->par[1] = (dtChangePar){"spacing_errors.alpha", "alpha", 0.05, 1.0};
    snprintf(c->label, sizeof c->label, "G %s -> exact, backlash + spacing errors", g_names[p->kind]);
    return 0;
  }
  /* the model has a clearance: refit it (and the spacing errors of a linear pattern) */
  c->fresh = 0;
  c->np = 1;
  c->par[0] = (dtChangePar){"backlash", "backlash", p->a, 1.0};
  if (p->sk == DT_SE_NONE || p->sk == DT_SE_LINEAR) {
    double al = p->sk == DT_SE_LINEAR ? p->step : 0.01;
    if (p->sk == DT_SE_NONE) {
      dtNode *sm = dt_elem_node_submap(node, "spacing_errors");
      if (!sm || dt_elem_node_set(sm, "pattern", "linear") || dt_elem_node_setnum(sm, "alpha", al)) return -1;
    }
    if (!(al > 0)) al = 0.01;
    c->par[c->np++] = (dtChangePar){"spacing_errors.alpha", "alpha", al, 1.0};
  }
  snprintf(c->label, sizeof c->label, "refit backlash%s", c->np > 1 ? " and alpha" : "");
  return 0;
}

static int change(const dtElem *e, dtNode *node, int kind, const dtChangeHints *hi, dtChange *c) {
  const Spline *p = e->p;
  memset(c, 0, sizeof *c);
  if (kind == DT_CHANGE_CLEARANCE) return change_clearance(p, node, hi, c);
  if (kind != DT_CHANGE_COMPLIANCE || !e->rigid || !(p->kt > 0)) return -1;
  /* a joint modelled rigid that is compliant: G linear, k = teeth x k_tooth */
  if (dt_elem_node_set(node, "G", "linear")) return -1;
  dt_node_map_remove(node, "backlash");
  dt_node_map_remove(node, "spacing_errors");
  c->fresh = 1;
  c->np = 1;
  c->par[0] = (dtChangePar){"k_tooth", "k", p->kt, (double)p->n};
  snprintf(c->label, sizeof c->label, "G rigid -> linear, k = teeth x k_tooth");
  return 0;
}

static double kin_ratio(const dtElem *e) {
  (void)e;
  return 1.0;
}

static int eval(const dtElem *e, const dtKin *k, const double *ms, dtElemOut *o) {
  (void)ms;
  const Spline *p = e->p;
  double phi = k->th[0] - k->th[1], dphi = k->w[0] - k->w[1];
  double T, dTdphi, slope;
  if (p->g.kind == DT_G_EXACT || p->g.kind == DT_G_APPROX) {
    double G = dt_spline_g_eval(&p->g, phi / p->a, &slope);
    T = p->kt * p->a * G;
    dTdphi = p->kt * slope;
  } else {
    slope = p->n;
    T = p->n * p->kt * phi;
    dTdphi = p->n * p->kt;
  }
  T += p->c * dphi;
  o->Q[0] = -T;
  o->Q[1] = T;
  const double d[4] = {dTdphi, -dTdphi, p->c, -p->c};
  for (int j = 0; j < 4; j++) {
    o->dQ[0][j] = -d[j];
    o->dQ[1][j] = d[j];
  }
  o->torque = T;
  o->rel = phi;
  o->contact = slope;
  return 0;
}

static int roots(const dtElem *e, const dtKin *k, const double *ms, double *g) {
  const Spline *p = e->p;
  double x = (k->th[0] - k->th[1]) / p->a;
  g[0] = isinf(ms[0]) ? 1.0 : x - ms[0];
  g[1] = isinf(ms[1]) ? 1.0 : ms[1] - x;
  return 0;
}

static int update(const dtElem *e, const dtKin *k, double *ms) {
  const Spline *p = e->p;
  double x = (k->th[0] - k->th[1]) / p->a, dir = k->w[0] - k->w[1];
  double lo, hi;
  dt_spline_g_bracket(&p->g, x, dir >= 0 ? 1.0 : -1.0, &lo, &hi);
  int changed = (lo != ms[0] || hi != ms[1]);
  ms[0] = lo;
  ms[1] = hi;
  return changed;
}

static const char *const spline_assumptions[] = {"rigid", "linear", "approximate", "exact", NULL};

const dtElemType dt_spline_type = {
    .name = "spline",
    .params = params,
    .nparams = 6,
    .param_ptr = param_ptr,
    .param_len = param_len,
    .refresh = refresh,
    .psize = sizeof(Spline),
    .copy = copy,
    .recal_keys = recal_keys,
    .friction_across = 1,
    .stiffness_at = stiffness_at,
    .changes = changes,
    .change = change,
    .example =
        "{type: spline, from: a, to: b, teeth: 5, k_tooth: 2.0e5, c: 0.2, backlash: 1.0e-3, "
        "spacing_errors: {pattern: linear, alpha: 0.5}}",
    .contact = DT_CONTACT_TEETH,
    .assume_key = "G",
    .assume_values = spline_assumptions,
    .ground_from = 0,
    .ground_to = 1,
    .parse = parse,
    .free = spline_free,
    .kin_ratio = kin_ratio,
    .eval = eval,
    .roots = roots,
    .update = update,
};
