/* dtsim element `spline`: spline joint with backlash and tooth spacing
 * errors (Kahraman 2001).
 *   x = phi/a,  T = k_tooth * a * G(x) + c * dphi/dt,
 *   G exact (eq. 9b), approximate (eq. 10/13), linear (G = n x) or rigid
 *   (the two inertias become one body; the solver reports the torque).
 * Root functions: the nearest kink of G on each side of the current x
 * (2 per spline, whatever the number of teeth). */
#include <stdio.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "dt_element.h"
#include "spline_g.h"

typedef struct {
  int n;       /* teeth */
  double kt;   /* stiffness of one tooth contact [N·m/rad] */
  double c;    /* damping of the joint [N·m·s/rad] */
  double a;    /* smallest clearance per flank [rad] */
  dtSplineG g; /* displacement function */
} Spline;

static void spline_free(void *pv) {
  Spline *p = pv;
  if (!p) return;
  dt_spline_g_free(&p->g);
  free(p);
}

static int parse_errors(const dtNode *en, const dtNode *se, Spline *p, dtGKind kind, const dtParseCtx *c,
                        dtError *err) {
  dtSpacingKind sk = DT_SE_NONE;
  double step = 0;
  double *vals = NULL;
  int m = 0, rc;
  const dtNode *vn = NULL;
  if (se) {
    static const char *const keys[] = {"pattern", "alpha", "values", "sample", NULL};
    char what[200];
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
      if ((rc = dt_node_number(al, &step, aw, c->name, err))) return rc;
      if (step < 0) return dt_node_error(al, err, c->name, "%s: 'alpha' must be >= 0, got %g", what, step);
      sk = DT_SE_LINEAR;
    } else {
      vn = va ? va : sa;
      sk = va ? DT_SE_VALUES : DT_SE_SAMPLE;
      if (vn->kind != DT_NODE_SEQ)
        return dt_node_error(vn, err, c->name, "%s: '%s' must be a list of angles [rad]", what,
                             va ? "values" : "sample");
      m = (int)vn->n;
      vals = malloc((size_t)(m ? m : 1) * sizeof *vals);
      if (!vals) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, c->name, "out of memory");
      for (int i = 0; i < m; i++) {
        double b;
        if ((rc =
                 dt_units_value(c->units, vn->items[i], "rad", &b, va ? "values" : "sample", c->name, err))) {
          free(vals);
          return rc;
        }
        if (b < 0) {
          free(vals);
          return dt_node_error(vn->items[i], err, c->name, "%s: spacing errors beta must be >= 0 rad, got %g",
                               what, b);
        }
        vals[i] = b / p->a; /* alpha = beta / a */
      }
      if (sk == DT_SE_VALUES && m != p->n) {
        free(vals);
        return dt_node_error(vn, err, c->name, "%s: 'values' needs one beta per tooth (%d), got %d", what,
                             p->n, m);
      }
    }
  }
  dtError gerr;
  dt_error_clear(&gerr);
  rc = dt_spline_g_init(&p->g, p->n, kind, sk, step, vals, m, &gerr);
  free(vals);
  if (rc == DT_ERR_MEMORY) return dt_error_set(err, rc, NULL, 0, 0, c->name, "%s: %s", c->what, gerr.msg);
  if (rc) return dt_node_error(vn ? vn : (se ? se : en), err, c->name, "%s: %s", c->what, gerr.msg);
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
  if ((rc = dt_elem_param(n, "k_tooth", "N.m/rad", 1, 0, 0, &p->kt, c, err))) return rc;
  if ((rc = dt_elem_param(n, "c", "N.m.s/rad", 0, 0, 0, &p->c, c, err))) return rc;
  if ((rc = dt_elem_param(n, "backlash", "rad", 0, 0, 0, &p->a, c, err))) return rc;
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
  const dtNode *se = dt_node_get(n, "spacing_errors");
  if ((kind == DT_G_EXACT || kind == DT_G_APPROX) && !(p->a > 0)) {
    const dtNode *bn = dt_node_get(n, "backlash");
    return dt_node_error(bn ? bn : n, err, c->name,
                         "%s: G %s needs 'backlash' > 0 rad (the smallest clearance a); use G: "
                         "linear for a joint without clearance",
                         c->what, kind == DT_G_EXACT ? "exact" : "approximate");
  }
  if (p->a > 0 || se) {
    if (!(p->a > 0))
      return dt_node_error(se, err, c->name, "%s: spacing_errors need 'backlash' > 0", c->what);
    if ((rc = parse_errors(n, se, p, kind, c, err))) return rc;
  } else if ((rc = dt_spline_g_init(&p->g, p->n, kind, DT_SE_NONE, 0, NULL, 0, err))) {
    return rc;
  }
  e->rigid = (kind == DT_G_RIGID);
  e->ratio = 1.0;
  if (kind == DT_G_EXACT || kind == DT_G_APPROX) {
    e->nroots = 2;
    e->nms = 2;
  }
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
