/* dtsim element `planetary`: a simple planetary gear stage of sun, ring
 * gear and carrier with `planets` planets (MSL IdealPlanetary and more).
 *
 *   {type: planetary, sun: S, ring: R, carrier: C, teeth_sun: z_s,
 *    teeth_ring: z_r, planets: N, planet_J: J_p}   (`ratio: z_r/z_s` instead
 *   of the teeth; any one of S, R, C may be `ground`)
 *
 * Ideal (no `meshes`): the Willis equation, a rigid three-node constraint
 *   z_s theta_s + z_r theta_r - (z_s + z_r) theta_c = 0
 * eliminated like a supported gear (core/dt_model.h, `tri`); torques on sun,
 * ring and carrier in the ratio z_s : z_r : -(z_s + z_r).  The planets'
 * inertia is exact: with planet_J > 0 each planet is a generated inertia
 * NAME.planet.i (i = 1..N) turning at w_c + (z_r / z_p)(w_r - w_c), held by
 * a generated rigid gear NAME.ring.i (an ideal_gear from the ring with the
 * carrier as its support; from the sun, NAME.sun.i, when the ring is on
 * ground); with planet_mass > 0 their orbit is a generated inertia
 * NAME.orbit of N planet_mass orbit_radius^2 turning with the carrier
 * (joined by the rigid NAME.orbit.link).  z_p = teeth_planet, default
 * (z_r - z_s)/2.
 *
 * Compliant (`meshes: {k_sun, k_ring, c_sun, c_ring, r_sun, r_ring,
 * backlash_sun, backlash_ring, stiffness_variation_sun/_ring: {amplitude,
 * phase}}`): every planet is a body on its own coordinate (NAME.planet.i,
 * planet_J > 0 required) and every mesh a generated `planet_mesh` in the
 * carrier's frame, NAME.sun.i (external, base radii r_sun, r_planet) and
 * NAME.ring.i (internal, r_ring, r_planet), with r_ring = r_sun z_r / z_s
 * and r_planet = r_sun z_p / z_s (the radii of one set of teeth).  A mesh's
 * stiffness varies with its own tooth passing: at angle psi_i of planet i
 * on the carrier (`planet_phases: [psi_1, ..]`, default 2 pi (i-1)/N),
 *   sun mesh i:  k_sun (1 + A_s cos(z_s (theta_s - theta_c) + phase_s - z_s psi_i))
 *   ring mesh i: k_ring (1 + A_r cos(z_r (theta_r - theta_c) + phase_r - z_r psi_i))
 * (the usual planetary mesh phasing: both at the mesh frequency
 * z_r |w_r - w_c| = z_s |w_s - w_c|; phase_r - phase_s is the sun-ring
 * phase of the tooth geometry).  The parameters (`--set NAME.meshes.k_sun`,
 * NAME.planet_J, ...) are this element's; the generated elements follow
 * them (sync).  Its own `torque` is what the stage applies on its ring (on
 * ground: the reaction), `relative_angle` theta_sun - theta_ring. */
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dt_element.h"

#define PLANETS_MAX 12

typedef struct {
  int compliant;              /* 1: `meshes` given */
  int teeth;                  /* 1: tooth counts given (else ratio) */
  int N;                      /* planets */
  double zs, zr, zp;          /* tooth counts (from a ratio: 1, ratio, (ratio - 1) / 2) */
  double pJ;                  /* spin inertia of one planet [kg·m²] */
  double pm;                  /* mass of one planet [kg] */
  double ra;                  /* orbit radius of the planets' centres [m] */
  int gen_planets, gen_orbit; /* generated inertias (structure) */
  int gen_bs, gen_br;         /* meshes generated with backlash (root functions: structure) */
  /* meshes */
  double ks, kr;           /* mesh stiffness [N/m] */
  double cs, cr;           /* mesh damping [N·s/m] */
  double rs;               /* sun base radius [m] (ring and planet follow) */
  double bs, br;           /* backlash half-widths [m] */
  double as, ps;           /* sun mesh stiffness variation: amplitude [-], phase [rad] */
  double ar, pr;           /* ring mesh */
  double psi[PLANETS_MAX]; /* planet positions on the carrier [rad] */
} Planetary;

enum { P_PJ, P_PM, P_RA, P_KS, P_KR, P_CS, P_CR, P_RS, P_BS, P_BR, P_AS, P_PS, P_AR, P_PR, P_PSI, P_N };

static const dtParamDesc params[] = {
    [P_PJ] = {.key = "planet_J", .unit = "kg.m2", .rule = DT_PR_NONNEG, .off = offsetof(Planetary, pJ)},
    [P_PM] = {.key = "planet_mass", .unit = "kg", .rule = DT_PR_NONNEG, .off = offsetof(Planetary, pm)},
    [P_RA] = {.key = "orbit_radius", .unit = "m", .rule = DT_PR_NONNEG, .off = offsetof(Planetary, ra)},
    [P_KS] = {.key = "meshes.k_sun", .unit = "N/m", .rule = DT_PR_NONNEG, .off = offsetof(Planetary, ks)},
    [P_KR] = {.key = "meshes.k_ring", .unit = "N/m", .rule = DT_PR_NONNEG, .off = offsetof(Planetary, kr)},
    [P_CS] = {.key = "meshes.c_sun", .unit = "N.s/m", .rule = DT_PR_NONNEG, .off = offsetof(Planetary, cs)},
    [P_CR] = {.key = "meshes.c_ring", .unit = "N.s/m", .rule = DT_PR_NONNEG, .off = offsetof(Planetary, cr)},
    [P_RS] = {.key = "meshes.r_sun", .unit = "m", .rule = DT_PR_POS, .off = offsetof(Planetary, rs)},
    [P_BS] = {.key = "meshes.backlash_sun",
              .unit = "m",
              .rule = DT_PR_NONNEG,
              .off = offsetof(Planetary, bs)},
    [P_BR] = {.key = "meshes.backlash_ring",
              .unit = "m",
              .rule = DT_PR_NONNEG,
              .off = offsetof(Planetary, br)},
    [P_AS] = {.key = "meshes.stiffness_variation_sun.amplitude",
              .unit = "1",
              .rule = DT_PR_RANGE,
              .lo = 0,
              .hi = 1,
              .rule_text = "must be in [0, 1)",
              .off = offsetof(Planetary, as)},
    [P_PS] = {.key = "meshes.stiffness_variation_sun.phase",
              .unit = "rad",
              .rule = DT_PR_ANY,
              .off = offsetof(Planetary, ps)},
    [P_AR] = {.key = "meshes.stiffness_variation_ring.amplitude",
              .unit = "1",
              .rule = DT_PR_RANGE,
              .lo = 0,
              .hi = 1,
              .rule_text = "must be in [0, 1)",
              .off = offsetof(Planetary, ar)},
    [P_PR] = {.key = "meshes.stiffness_variation_ring.phase",
              .unit = "rad",
              .rule = DT_PR_ANY,
              .off = offsetof(Planetary, pr)},
    [P_PSI] = {.key = "planet_phases", .unit = "rad", .kind = DT_PD_ARRAY, .rule = DT_PR_ANY},
};

static const char *const node_keys[] = {"sun", "ring", "carrier", NULL};

static int oom(const dtParseCtx *c, dtError *err) {
  return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, c->name, "out of memory");
}

/* ---- parse ---- */

/* teeth_sun + teeth_ring, or ratio = z_r / z_s (> 1); teeth_planet. */
static int parse_teeth(Planetary *p, const dtNode *n, const dtParseCtx *c, dtError *err) {
  const dtNode *ts = dt_node_get(n, "teeth_sun"), *tr = dt_node_get(n, "teeth_ring"),
               *rn = dt_node_get(n, "ratio");
  int rc;
  if (rn && (ts || tr))
    return dt_node_error(rn, err, c->name,
                         "%s: give either 'ratio' or 'teeth_sun' and 'teeth_ring', not both", c->what);
  if (!rn && !(ts && tr))
    return dt_node_error(n, err, c->name,
                         "%s: missing required key '%s' (the tooth counts teeth_sun and teeth_ring, or ratio "
                         "= teeth_ring / teeth_sun)",
                         c->what, ts ? "teeth_ring" : "teeth_sun");
  if (rn) {
    char w[320];
    snprintf(w, sizeof w, "%s: 'ratio'", c->what);
    double r;
    if ((rc = dt_units_value(c->units, rn, "1", &r, w, c->name, err))) return rc;
    if (!(r > 1) || !isfinite(r))
      return dt_node_error(rn, err, c->name,
                           "%s: 'ratio' (teeth_ring / teeth_sun) must be a finite number > 1, got %g",
                           c->what, r);
    p->zs = 1.0;
    p->zr = r;
  } else {
    long z[2];
    const dtNode *tn[2] = {ts, tr};
    for (int i = 0; i < 2; i++) {
      char w[320];
      snprintf(w, sizeof w, "%s: '%s'", c->what, i ? "teeth_ring" : "teeth_sun");
      if ((rc = dt_node_int(tn[i], &z[i], 1, 100000, w, c->name, err))) return rc;
    }
    if (z[1] <= z[0])
      return dt_node_error(tr, err, c->name, "%s: 'teeth_ring' (%ld) must be larger than 'teeth_sun' (%ld)",
                           c->what, z[1], z[0]);
    p->zs = (double)z[0];
    p->zr = (double)z[1];
    p->teeth = 1;
  }
  p->zp = 0.5 * (p->zr - p->zs);
  const dtNode *tp = dt_node_get(n, "teeth_planet");
  if (tp) {
    long z;
    char w[320];
    snprintf(w, sizeof w, "%s: 'teeth_planet'", c->what);
    if (!p->teeth)
      return dt_node_error(tp, err, c->name, "%s: 'teeth_planet' needs 'teeth_sun' and 'teeth_ring'",
                           c->what);
    if ((rc = dt_node_int(tp, &z, 1, 100000, w, c->name, err))) return rc;
    p->zp = (double)z;
  }
  return 0;
}

/* planet_phases: N angles (default equally spaced). */
static int parse_phases(Planetary *p, const dtNode *n, const dtParseCtx *c, dtError *err) {
  const dtNode *pp = dt_node_get(n, "planet_phases");
  for (int i = 0; i < p->N; i++) p->psi[i] = 2.0 * M_PI * i / p->N;
  if (!pp) return 0;
  if (pp->kind != DT_NODE_SEQ || (int)pp->n != p->N)
    return dt_node_error(
        pp, err, c->name,
        "%s: 'planet_phases' must be a list of %d angles (the planets' positions on the carrier)", c->what,
        p->N);
  for (int i = 0; i < p->N; i++) {
    char w[320];
    snprintf(w, sizeof w, "%s: 'planet_phases' item %d", c->what, i + 1);
    int rc = dt_units_value(c->units, pp->items[i], "rad", &p->psi[i], w, c->name, err);
    if (rc) return rc;
  }
  return 0;
}

static int parse_sv(const dtNode *m, const char *key, int ia, double *a, double *ph, const Planetary *p,
                    const dtParseCtx *c, dtError *err) {
  const dtNode *sv = dt_node_get(m, key);
  if (!sv) return 0;
  static const char *const sk[] = {"amplitude", "phase", NULL};
  char what[300];
  snprintf(what, sizeof what, "%s meshes.%s", c->what, key);
  if (sv->kind != DT_NODE_MAP)
    return dt_node_error(sv, err, c->name, "%s: must be a map {amplitude, phase}", what);
  int rc = dt_node_check_keys(sv, sk, what, c->name, err);
  if (!rc) rc = dt_elem_param_d(sv, &params[ia], 0, 0, a, c, err);
  if (!rc) rc = dt_elem_param_d(sv, &params[ia + 1], 0, 0, ph, c, err);
  if (!rc && *a > 0 && !p->teeth)
    return dt_node_error(sv, err, c->name,
                         "%s: a stiffness variation needs the tooth counts 'teeth_sun' and 'teeth_ring' (not "
                         "'ratio')",
                         what);
  return rc;
}

static int parse_meshes(Planetary *p, const dtNode *n, const dtParseCtx *c, dtError *err) {
  const dtNode *mn = dt_node_get(n, "meshes");
  if (!mn) return 0;
  static const char *const mk[] = {"k_sun",
                                   "k_ring",
                                   "c_sun",
                                   "c_ring",
                                   "r_sun",
                                   "r_ring",
                                   "backlash_sun",
                                   "backlash_ring",
                                   "stiffness_variation_sun",
                                   "stiffness_variation_ring",
                                   NULL};
  char what[300];
  snprintf(what, sizeof what, "%s meshes", c->what);
  if (mn->kind != DT_NODE_MAP)
    return dt_node_error(mn, err, c->name, "%s: must be a map {k_sun, k_ring, r_sun, ...}", what);
  int rc = dt_node_check_keys(mn, mk, what, c->name, err);
  if (rc) return rc;
  p->compliant = 1;
  const int idx[] = {P_KS, P_KR, P_CS, P_CR, P_RS, P_BS, P_BR};
  double *dst[] = {&p->ks, &p->kr, &p->cs, &p->cr, &p->rs, &p->bs, &p->br};
  for (int k = 0; k < 7; k++)
    if ((rc = dt_elem_param_d(mn, &params[idx[k]], idx[k] <= P_KR || idx[k] == P_RS, 0, dst[k], c, err)))
      return rc;
  const dtNode *rr = dt_node_get(mn, "r_ring");
  if (rr) {
    double v, want = p->rs * p->zr / p->zs;
    char w[320];
    snprintf(w, sizeof w, "%s: 'r_ring'", what);
    if ((rc = dt_units_value(c->units, rr, "m", &v, w, c->name, err))) return rc;
    if (!(fabs(v - want) <= 1e-9 * want))
      return dt_node_error(
          rr, err, c->name,
          "%s: 'r_ring' must be r_sun teeth_ring / teeth_sun = %.9g m (the radii of one set of "
          "teeth), got %g",
          what, want, v);
  }
  if ((rc = parse_sv(mn, "stiffness_variation_sun", P_AS, &p->as, &p->ps, p, c, err))) return rc;
  return parse_sv(mn, "stiffness_variation_ring", P_AR, &p->ar, &p->pr, p, c, err);
}

/* The Willis equation over (sun, ring, carrier), as constraint and speed tie. */
static void set_willis(dtElem *e, const Planetary *p) {
  double r = p->zr / p->zs;
  const double cc[3] = {1.0, r, -(1.0 + r)};
  for (int k = 0; k < 3; k++) {
    e->cc[k] = e->tie[k] = cc[k];
    e->block[k] = 1.0; /* locked: sun, ring and carrier at one speed */
  }
  e->has_tie = 1;
}

static int parse(dtElem *e, const dtNode *n, const dtParseCtx *c, dtError *err) {
  static const char *const keys[] = {"type",        "sun",          "ring",          "carrier", "teeth_sun",
                                     "teeth_ring",  "teeth_planet", "ratio",         "planets", "planet_J",
                                     "planet_mass", "orbit_radius", "planet_phases", "meshes",  NULL};
  int rc = dt_node_check_keys(n, keys, c->what, c->name, err);
  if (rc) return rc;
  Planetary *p = calloc(1, sizeof *p);
  if (!p) return oom(c, err);
  e->p = p;
  if (!dt_node_get(n, "carrier"))
    return dt_node_error(n, err, c->name, "%s: missing required key 'carrier' (an inertia name or 'ground')",
                         c->what);
  int ng = (e->node[0] < 0) + (e->node[1] < 0) + (e->support < 0);
  if (ng > 1)
    return dt_node_error(n, err, c->name,
                         "%s: at most one of 'sun', 'ring' and 'carrier' may be ground (two hold the third)",
                         c->what);
  if ((rc = parse_teeth(p, n, c, err))) return rc;
  long N = 3;
  const dtNode *pn = dt_node_get(n, "planets");
  char w[320];
  snprintf(w, sizeof w, "%s: 'planets'", c->what);
  if (pn && (rc = dt_node_int(pn, &N, 1, PLANETS_MAX, w, c->name, err))) return rc;
  p->N = (int)N;
  if ((rc = dt_elem_param_d(n, &params[P_PJ], 0, 0, &p->pJ, c, err))) return rc;
  if ((rc = dt_elem_param_d(n, &params[P_PM], 0, 0, &p->pm, c, err))) return rc;
  if ((rc = dt_elem_param_d(n, &params[P_RA], 0, 0, &p->ra, c, err))) return rc;
  if (p->pm > 0 && !(p->ra > 0))
    return dt_node_error(n, err, c->name,
                         "%s: 'planet_mass' > 0 needs 'orbit_radius' > 0 (the radius of the "
                         "planets' centres), got %g",
                         c->what, p->ra);
  if ((rc = parse_phases(p, n, c, err))) return rc;
  if ((rc = parse_meshes(p, n, c, err))) return rc;
  if (p->compliant && !(p->pJ > 0))
    return dt_node_error(
        n, err, c->name,
        "%s: a stage with 'meshes' needs 'planet_J' > 0 kg.m2 (every planet is a body on its "
        "own coordinate)",
        c->what);
  p->gen_planets = p->pJ > 0;
  p->gen_orbit = p->pm > 0 && p->ra > 0 && e->support >= 0;
  p->gen_bs = p->bs > 0;
  p->gen_br = p->br > 0;
  set_willis(e, p);
  e->rigid = !p->compliant;
  e->tri = !p->compliant;
  e->ratio = p->zr / p->zs;
  return 0;
}

/* ---- the generated inertias and elements ---- */

static int put(dtNode *map, const char *key, const char *text) { return dt_elem_node_set(map, key, text); }
static int putnum(dtNode *map, const char *key, double v) { return dt_elem_node_setnum(map, key, v); }

static dtNode *new_entry(dtNode *map, const char *name) {
  dtNode *e = dt_node_new_map(map->file, map->line, map->column);
  if (e && dt_node_map_set(map, name, e)) {
    dt_node_free(e);
    return NULL;
  }
  return e;
}

static const char *node_name(const dtNode *n, const char *key) {
  const dtNode *v = dt_node_get(n, key);
  return v && v->kind == DT_NODE_SCALAR ? v->str : "ground";
}

/* One planet's mesh with the sun (ring = 0) or the ring. */
static int mesh_entry(const Planetary *p, const dtNode *n, const char *name, int i, int ring, dtNode *els) {
  char nm[300], pl[300];
  snprintf(nm, sizeof nm, "%s.%s.%d", name, ring ? "ring" : "sun", i + 1);
  snprintf(pl, sizeof pl, "%s.planet.%d", name, i + 1);
  dtNode *m = new_entry(els, nm);
  double rp = p->rs * p->zp / p->zs, rcen = ring ? p->rs * p->zr / p->zs : p->rs, z = ring ? p->zr : p->zs;
  double a = ring ? p->ar : p->as, ph = (ring ? p->pr : p->ps) - z * p->psi[i];
  if (!m || put(m, "type", "planet_mesh") || put(m, "from", node_name(n, ring ? "ring" : "sun")) ||
      put(m, "to", pl) || put(m, "carrier", node_name(n, "carrier")) ||
      put(m, "mesh", ring ? "internal" : "external") || putnum(m, "r_from", rcen) || putnum(m, "r_to", rp) ||
      putnum(m, "k", ring ? p->kr : p->ks) || putnum(m, "c", ring ? p->cr : p->cs) ||
      putnum(m, "backlash", ring ? p->br : p->bs))
    return -1;
  if (!p->teeth) return 0;
  dtNode *sv = dt_elem_node_submap(m, "stiffness_variation");
  return putnum(m, "teeth_from", z) || !sv || putnum(sv, "amplitude", a) || putnum(sv, "phase", ph) ? -1 : 0;
}

/* An ideal stage's planet i: the rigid gear that holds its spin. */
static int spin_entry(const Planetary *p, const dtNode *n, const char *name, int i, dtNode *els) {
  int ring = strcmp(node_name(n, "ring"), "ground") != 0;
  char nm[300], pl[300];
  snprintf(nm, sizeof nm, "%s.%s.%d", name, ring ? "ring" : "sun", i + 1);
  snprintf(pl, sizeof pl, "%s.planet.%d", name, i + 1);
  dtNode *m = new_entry(els, nm);
  /* theta_from - theta_c = ratio (theta_planet - theta_c) */
  double ratio = ring ? p->zp / p->zr : -p->zp / p->zs;
  return !m || put(m, "type", "ideal_gear") || put(m, "from", node_name(n, ring ? "ring" : "sun")) ||
                 put(m, "to", pl) || put(m, "support", node_name(n, "carrier")) || putnum(m, "ratio", ratio)
             ? -1
             : 0;
}

static int expand(const dtElem *e, const dtNode *n, const dtParseCtx *c, dtNode *ins, dtNode *els,
                  dtError *err) {
  const Planetary *p = e->p;
  for (int i = 0; p->gen_planets && i < p->N; i++) {
    char nm[300];
    snprintf(nm, sizeof nm, "%s.planet.%d", c->name, i + 1);
    dtNode *in = new_entry(ins, nm);
    if (!in || putnum(in, "J", p->pJ)) return oom(c, err);
  }
  if (p->gen_orbit) {
    char nm[300], ln[300];
    snprintf(nm, sizeof nm, "%s.orbit", c->name);
    snprintf(ln, sizeof ln, "%s.orbit.link", c->name);
    dtNode *in = new_entry(ins, nm), *l = new_entry(els, ln);
    if (!in || putnum(in, "J", p->N * p->pm * p->ra * p->ra) || !l || put(l, "type", "ideal_gear") ||
        put(l, "from", node_name(n, "carrier")) || put(l, "to", nm) || putnum(l, "ratio", 1.0))
      return oom(c, err);
  }
  for (int ring = 0; p->compliant && ring < 2; ring++)
    for (int i = 0; i < p->N; i++)
      if (mesh_entry(p, n, c->name, i, ring, els)) return oom(c, err);
  for (int i = 0; !p->compliant && p->gen_planets && i < p->N; i++)
    if (spin_entry(p, n, c->name, i, els)) return oom(c, err);
  return 0;
}

/* ---- parameters after compilation ---- */

static double *param_ptr(dtElem *e, const dtParamDesc *d, int i, char *why, size_t n) {
  Planetary *p = e->p;
  int k = (int)(d - params);
  if (k >= P_KS && k <= P_PR && !p->compliant) {
    snprintf(why, n, "an ideal stage has no meshes (give 'meshes' for a compliant one)");
    return NULL;
  }
  if (k == P_PSI) return i >= 0 && i < p->N ? &p->psi[i] : NULL;
  /* a double member at its offsetof() in the parameter struct */
  // cppcheck-suppress invalidPointerCast
  return (double *)((char *)p + d->off);
}

static int param_len(const dtElem *e, const dtParamDesc *d) {
  return d == &params[P_PSI] ? ((const Planetary *)e->p)->N : 0;
}

static int refresh(dtElem *e, dtError *err) {
  const Planetary *p = e->p;
  const char *why = NULL;
  if (p->pm > 0 && !(p->ra > 0))
    return dt_error_set(
        err, DT_ERR_INPUT, NULL, 0, 0, e->name,
        "element '%s' (planetary): 'planet_mass' > 0 needs 'orbit_radius' > 0 (the radius of the "
        "planets' centres), got %g",
        e->name, p->ra);
  if ((p->pJ > 0) != p->gen_planets)
    why =
        p->gen_planets ? "'planet_J' 0 removes the planets' inertias" : "'planet_J' > 0 adds planet inertias";
  else if ((p->pm > 0 && p->ra > 0 && e->support >= 0) != p->gen_orbit)
    why = "'planet_mass' and 'orbit_radius' > 0 add the planets' orbit inertia, 0 removes it";
  else if ((p->bs > 0) != p->gen_bs || (p->br > 0) != p->gen_br)
    why = (p->bs > 0) != p->gen_bs ? "'backlash_sun' between 0 and > 0 adds or removes contact events"
                                   : "'backlash_ring' between 0 and > 0 adds or removes contact events";
  if (why)
    return dt_error_set(
        err, DT_ERR_INPUT, NULL, 0, 0, e->name,
        "element '%s' (planetary): %s, which changes the model's structure: give it in the model "
        "file",
        e->name, why);
  if ((p->as > 0 || p->ar > 0) && !p->teeth)
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, e->name,
                        "element '%s' (planetary) meshes: a stiffness variation needs the tooth counts "
                        "'teeth_sun' and 'teeth_ring' (not 'ratio')",
                        e->name);
  return 0;
}

/* The generated elements' parameters and inertias from this element's. */
static int sync(dtModel *m, int ie, dtError *err) {
  dtElem *e = &m->elem[ie];
  const Planetary *p = e->p;
  int rc = 0;
  for (int k = 0; k < e->ngin; k++) {
    int orbit = p->gen_orbit && k == e->ngin - 1;
    m->inertia[e->gin0 + k].J = orbit ? p->N * p->pm * p->ra * p->ra : p->pJ;
  }
  int c0 = e->child0 + (p->gen_orbit ? 1 : 0);
  for (int ring = 0; p->compliant && ring < 2 && !rc; ring++)
    for (int i = 0; i < p->N && !rc; i++) {
      dtElem *ch = &m->elem[c0 + ring * p->N + i];
      double z = ring ? p->zr : p->zs;
      const char *keys[] = {"r_from",
                            "r_to",
                            "k",
                            "c",
                            "backlash",
                            "stiffness_variation.amplitude",
                            "stiffness_variation.phase"};
      const double v[] = {ring ? p->rs * p->zr / p->zs : p->rs,
                          p->rs * p->zp / p->zs,
                          ring ? p->kr : p->ks,
                          ring ? p->cr : p->cs,
                          ring ? p->br : p->bs,
                          ring ? p->ar : p->as,
                          (ring ? p->pr : p->ps) - z * p->psi[i]};
      for (int k = 0; k < 7 && !rc; k++) rc = dt_elem_param_put(ch, keys[k], v[k], err);
    }
  if (rc) snprintf(err->element, sizeof err->element, "%s", e->name);
  return rc;
}

/* ---- what analyses ask ---- */

static int eval(const dtElem *e, const dtKin *k, const double *ms, dtElemOut *o) {
  if (e->rigid) return dt_elem_eval_constraint(e, k, ms, o);
  memset(o, 0, sizeof *o); /* the generated meshes carry the forces */
  o->rel = k->th[0] - k->th[1];
  return 0;
}

static double excite_order(const dtElem *e) {
  const Planetary *p = e->p;
  return p->compliant && p->teeth ? p->zs : 0.0;
}

static const char *const recal_keys[] = {"meshes.c_sun", "meshes.k_sun", "meshes.c_ring", "meshes.k_ring",
                                         NULL};

static double stiffness_at(const dtElem *e, int node) {
  const Planetary *p = e->p;
  if (!p->compliant) return 0.0;
  double r = node ? p->rs * p->zr / p->zs : p->rs;
  return p->N * (node ? p->kr : p->ks) * r * r;
}

static int changes(const dtElem *e) {
  const Planetary *p = e->p;
  if (!p->compliant) return 0;
  int b = p->bs > 0 && p->br > 0 ? 0 : 1 << DT_CHANGE_BACKLASH;
  int v = p->teeth && !(p->as > 0 && p->ar > 0) ? 1 << DT_CHANGE_VARIATION : 0;
  return b | v;
}

/* Backlash on the meshes that have none; a stiffness variation on the sun
 * meshes (else the ring meshes), in the element's own `meshes` map. */
static int change(const dtElem *e, dtNode *node, int kind, const dtChangeHints *hi, dtChange *c) {
  const Planetary *p = e->p;
  memset(c, 0, sizeof *c);
  c->fresh = 1;
  dtNode *mn = dt_elem_node_submap(node, "meshes");
  if (!mn || !p->compliant) return -1;
  if (kind == DT_CHANGE_BACKLASH) {
    /* start: each mesh's deflection under the rms torque (the same force
     * F = |T_ring| / (N r_ring) on every mesh; its own `rel` is an angle
     * of the gears, no scale for a mesh) */
    double F = hi->torque_rms / (p->N * p->rs * p->zr / p->zs);
    const char *k[2] = {"backlash_sun", "backlash_ring"};
    const double have[2] = {p->bs, p->br}, kk[2] = {p->ks, p->kr};
    for (int j = 0; j < 2; j++) {
      if (have[j] > 0) continue;
      double ds = F > 0 && kk[j] > 0 ? F / kk[j] : 1e-6;
      if (dt_elem_node_setnum(mn, k[j], ds)) return -1;
      c->par[c->np++] = (dtChangePar){j ? "meshes.backlash_ring" : "meshes.backlash_sun", k[j], ds, 1.0};
    }
    snprintf(c->label, sizeof c->label, "%s",
             c->np == 2  ? "sun and ring meshes"
             : p->bs > 0 ? "ring meshes"
                         : "sun meshes");
    return c->np ? 0 : -1;
  }
  if (kind != DT_CHANGE_VARIATION || !p->teeth) return -1;
  int ring = p->as > 0;
  if (ring && p->ar > 0) return -1;
  dtNode *sm = dt_elem_node_submap(mn, ring ? "stiffness_variation_ring" : "stiffness_variation_sun");
  if (!sm || dt_elem_node_setnum(sm, "amplitude", 0.05) || dt_elem_node_setnum(sm, "phase", 0)) return -1;
  c->np = 2;
  c->par[0] = (dtChangePar){
      ring ? "meshes.stiffness_variation_ring.amplitude" : "meshes.stiffness_variation_sun.amplitude",
      "amplitude", 0.05, 1.0};
  c->par[1] =
      (dtChangePar){ring ? "meshes.stiffness_variation_ring.phase" : "meshes.stiffness_variation_sun.phase",
                    "phase", 0.0, 1.0};
  snprintf(c->label, sizeof c->label, "%s meshes: amplitude, phase", ring ? "ring" : "sun");
  return 0;
}

const dtElemType dt_planetary_type = {
    .name = "planetary",
    .node_keys = node_keys,
    .params = params,
    .nparams = P_N,
    .param_ptr = param_ptr,
    .param_len = param_len,
    .refresh = refresh,
    .expand = expand,
    .sync = sync,
    .recal_keys = recal_keys,
    .stiffness_at = stiffness_at,
    .changes = changes,
    .change = change,
    .psize = sizeof(Planetary),
    .example =
        "{type: planetary, sun: a, ring: c, carrier: b, teeth_sun: 24, teeth_ring: 72, planets: 3, "
        "planet_J: 2.0e-4, planet_mass: 0.4, orbit_radius: 0.05, meshes: {k_sun: 2.0e8, k_ring: 3.0e8, "
        "c_sun: 200, c_ring: 300, r_sun: 0.03, backlash_sun: 2.0e-5, backlash_ring: 3.0e-5, "
        "stiffness_variation_sun: {amplitude: 0.1, phase: 0.2}, stiffness_variation_ring: {amplitude: "
        "0.15, phase: 0.4}}}",
    .parse = parse,
    .free = free,
    .eval = eval,
    .excite_order = excite_order,
};
