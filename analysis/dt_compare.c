/* dtsim: rigid against compliant splines (see dt_compare.h): variants built
 * on the parsed document (G overrides and measuring sensors added before
 * compiling), simulated once per distinct model, steady-window statistics,
 * modes at the operating point, MAC mode matching and verdicts.
 * Reports (text, JSON, plots) are in dt_compare_report.c. */
#include "dt_compare.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "../elements/dt_element.h"
#include "../models/dt_loader.h"
#include "../solver/dt_sim.h"
#include "dt_linear.h"

static const char *const assume_names[DT_NASSUME] = {"rigid", "linear", "approximate", "exact"};

const char *dt_compare_assume_name(int a) { return a >= 0 && a < DT_NASSUME ? assume_names[a] : "?"; }

int dt_compare_assume_parse(const char *s) {
  for (int a = 0; a < DT_NASSUME; a++)
    if (s && strcmp(s, assume_names[a]) == 0) return a;
  return -1;
}

/* ------------------------------------------------------------ the document */

static int add_sensor(dtNode *sensors, const char *name, const char *quantity, const char *of) {
  dtNode *s = dt_node_new_map(sensors->file, sensors->line, sensors->column);
  if (!s) return DT_ERR_MEMORY;
  dtNode *q = dt_node_new_scalar(quantity, sensors->file, sensors->line, sensors->column);
  dtNode *o = dt_node_new_scalar(of, sensors->file, sensors->line, sensors->column);
  int rc = (q && o) ? 0 : DT_ERR_MEMORY;
  if (!rc)
    rc = dt_node_map_set(s, "quantity", q) ? DT_ERR_MEMORY : 0;
  else
    dt_node_free(q);
  if (!rc)
    rc = dt_node_map_set(s, "of", o) ? DT_ERR_MEMORY : 0;
  else
    dt_node_free(o);
  if (!rc)
    rc = dt_node_map_set(sensors, name, s) ? DT_ERR_MEMORY : 0;
  else
    dt_node_free(s);
  return rc;
}

/* The element type of tree node el when compare varies its modelling
 * assumption (dtElemType.assume_key: a spline's G), else NULL. */
static const dtElemType *varied_type(const dtNode *el) {
  const dtNode *ty = dt_node_get(el, "type");
  const dtElemType *t = ty && ty->kind == DT_NODE_SCALAR ? dt_elem_type(ty->str) : NULL;
  return t && t->assume_key && t->assume_values ? t : NULL;
}

/* The splines of the document (after the overrides), their measuring
 * sensors added.  Leaves invalid splines to the compiler's messages. */
static int scan_splines(dtDoc *doc, dtCompare *c, dtError *err) {
  dtNode *els = dt_node_get(doc->root, "elements");
  if (!els || els->kind != DT_NODE_MAP) return 0;
  size_t cnt = 0;
  for (size_t i = 0; i < els->n; i++) cnt += varied_type(els->items[i]) != NULL;
  if (!cnt) return 0;
  dtNode *sens = dt_node_get(doc->root, "sensors");
  if (!sens) {
    sens = dt_node_new_map(doc->file, doc->root->line, doc->root->column);
    if (!sens || dt_node_map_set(doc->root, "sensors", sens)) {
      dt_node_free(sens);
      return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
    }
  } else if (sens->kind != DT_NODE_MAP) {
    return 0; /* the compiler says what is wrong with it */
  }
  c->nsensor_model = (int)sens->n;
  c->sp = calloc(cnt, sizeof *c->sp);
  if (!c->sp) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  for (size_t i = 0; i < els->n; i++) {
    const dtNode *el = els->items[i];
    if (!varied_type(el)) continue;
    dtCmpSpline *s = &c->sp[c->nspline++];
    s->name = strdup(els->keys[i]->str);
    s->elem = -1;
    s->ref = -1;
    if (!s->name) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
    const dtNode *tn = dt_node_get(el, "teeth"), *gn = dt_node_get(el, varied_type(el)->assume_key);
    const dtNode *se = dt_node_get(el, "spacing_errors");
    if (tn && tn->kind == DT_NODE_SCALAR) s->teeth = atoi(tn->str);
    s->G_file = DT_G_EXACT_A;
    if (gn && gn->kind == DT_NODE_SCALAR && dt_compare_assume_parse(gn->str) >= 0)
      s->G_file = dt_compare_assume_parse(gn->str);
    s->sample = se && se->kind == DT_NODE_MAP && dt_node_get(se, "sample") != NULL;
    char nt[300], ncn[300];
    snprintf(nt, sizeof nt, "__%s_torque", s->name);
    snprintf(ncn, sizeof ncn, "__%s_contact", s->name);
    const dtNode *clash = dt_node_get(sens, nt) ? dt_node_get(sens, nt) : dt_node_get(sens, ncn);
    if (clash)
      return dt_node_error(clash, err, s->name,
                           "sensor names '%s' and '%s' are reserved for "
                           "compare's own measurements; rename the sensor",
                           nt, ncn);
    int rc = add_sensor(sens, nt, "torque", s->name);
    if (!rc) rc = add_sensor(sens, ncn, "teeth_in_contact", s->name);
    if (rc) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  }
  return 0;
}

/* Names of the base model: inertias, elements, sensor columns. */
static int take_names(const dtModel *m, dtCompare *c, dtError *err) {
  c->ninertia = m->ninertia;
  c->nelem = m->nelem;
  c->ncol = m->nsensor;
  c->inertia = calloc((size_t)m->ninertia, sizeof *c->inertia);
  c->elem = calloc((size_t)(m->nelem ? m->nelem : 1), sizeof *c->elem);
  c->col = calloc((size_t)m->nsensor, sizeof *c->col);
  c->col_unit = calloc((size_t)m->nsensor, sizeof *c->col_unit);
  c->col_torque = calloc((size_t)m->nsensor, sizeof *c->col_torque);
  if (!c->inertia || !c->elem || !c->col || !c->col_unit || !c->col_torque)
    return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  for (int i = 0; i < m->ninertia; i++)
    if (!(c->inertia[i] = strdup(m->inertia[i].name)))
      return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  for (int e = 0; e < m->nelem; e++)
    if (!(c->elem[e] = strdup(m->elem[e].name)))
      return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  for (int k = 0; k < m->nsensor; k++) {
    const dtSensor *s = &m->sensor[k];
    char buf[300];
    snprintf(buf, sizeof buf, "%s", s->name);
    if (k >= c->nsensor_model)
      snprintf(buf, sizeof buf, "%s.%s", m->elem[s->index].name,
               s->q == DT_Q_TORQUE ? "torque" : "teeth_in_contact");
    c->col[k] = strdup(buf);
    c->col_unit[k] = strdup(dt_sensor_unit(m, k));
    if (!c->col[k] || !c->col_unit[k])
      return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
    c->col_torque[k] = s->q == DT_Q_TORQUE;
  }
  for (int i = 0; i < c->nspline; i++) {
    dtCmpSpline *s = &c->sp[i];
    s->elem = dt_model_elem(m, s->name);
    s->col_torque = c->nsensor_model + 2 * i;
    s->col_contact = s->col_torque + 1;
  }
  return 0;
}

/* ------------------------------------------------------------ one run */

static void stats_of(const double *v, long r0, long r1, int ncolv, int col, dtCmpStats *st) {
  double sum = 0.0, sq = 0.0, lo = HUGE_VAL, hi = -HUGE_VAL;
  long n = 0;
  for (long r = r0; r < r1; r++) {
    double x = v[(size_t)r * (size_t)ncolv + (size_t)col];
    if (!isfinite(x)) continue;
    sum += x;
    sq += x * x;
    lo = fmin(lo, x);
    hi = fmax(hi, x);
    n++;
  }
  if (!n) {
    st->mean = st->rms = st->min = st->max = st->peak = st->p2p = NAN;
    return;
  }
  st->mean = sum / (double)n;
  st->rms = sqrt(sq / (double)n);
  st->min = lo;
  st->max = hi;
  st->peak = fmax(fabs(lo), fabs(hi));
  st->p2p = hi - lo;
}

static int alloc_run(dtCmpRun *r, int nspline, int ncol) {
  size_t ns = (size_t)(nspline ? nspline : 1);
  r->G = calloc(ns, sizeof *r->G);
  r->st = calloc((size_t)(ncol ? ncol : 1), sizeof *r->st);
  r->c_min = calloc(ns, sizeof(double));
  r->c_max = calloc(ns, sizeof(double));
  r->c_partial = calloc(ns, sizeof(double));
  r->c_sep = calloc(ns, sizeof(double));
  r->c_full = calloc(ns, sizeof(double));
  r->ncol = ncol;
  return (r->G && r->st && r->c_min && r->c_max && r->c_partial && r->c_sep && r->c_full) ? 0 : DT_ERR_MEMORY;
}

/* Elastic modes of m at its operating point into r. */
static void run_modes(const dtModel *m, dtCmpRun *r) {
  dtError err;
  dt_error_clear(&err);
  dtOpOptions oo = {.load_scale = 1.0, .speed = NAN};
  dtOpPoint op;
  dtModes md;
  memset(&op, 0, sizeof op);
  memset(&md, 0, sizeof md);
  dtModesOptions mo = {0};
  int rc = dt_operating_point(m, &oo, &op, &err);
  if (!rc) rc = dt_modes(m, &op, &mo, &md, &err);
  if (rc) {
    char buf[1400];
    r->modes_status = rc;
    snprintf(r->modes_error, sizeof r->modes_error, "%s", dt_error_format(&err, buf, sizeof buf));
  } else {
    int ne = 0;
    for (int k = 0; k < md.nmodes; k++) ne += !md.rigid[k];
    size_t nz = (size_t)(ne ? ne : 1);
    r->freq = malloc(nz * sizeof *r->freq);
    r->zeta = malloc(nz * sizeof *r->zeta);
    r->govern = malloc(nz * sizeof *r->govern);
    r->shape = malloc(nz * (size_t)m->ninertia * sizeof *r->shape);
    if (!r->freq || !r->zeta || !r->govern || !r->shape) {
      r->modes_status = DT_ERR_MEMORY;
      snprintf(r->modes_error, sizeof r->modes_error, "out of memory");
    } else {
      for (int k = 0; k < md.nmodes; k++) {
        if (md.rigid[k]) continue;
        int j = r->nfreq++;
        r->freq[j] = md.freq_hz[k];
        r->zeta[j] = md.zeta ? md.zeta[k] : NAN;
        r->govern[j] = (k < md.nshape && md.govern) ? md.govern[k] : -1;
        for (int i = 0; i < m->ninertia; i++)
          r->shape[(size_t)j * (size_t)m->ninertia + (size_t)i] =
              (k < md.nshape && md.shape) ? md.shape[(size_t)k * (size_t)md.ninertia + (size_t)i] : NAN;
      }
    }
  }
  dt_modes_free(&md);
  dt_op_free(&op);
}

/* Compile the document with the run's G of every spline, simulate, measure. */
static int do_run(const dtDoc *base, dtCompare *c, const dtCompareOptions *o, dtCmpRun *r) {
  dtError err;
  dt_error_clear(&err);
  char buf[1400];
  dtDoc v = {.file = base->file,
             .dir = base->dir,
             .root = dt_node_copy(base->root),
             .data_path = base->data_path,
             .ndata = base->ndata};
  if (!v.root) {
    r->status = DT_ERR_MEMORY;
    snprintf(r->error, sizeof r->error, "out of memory");
    return DT_ERR_MEMORY;
  }
  int rc = 0;
  for (int i = 0; !rc && i < c->nspline; i++) {
    char path[300];
    const dtNode *el = dt_node_get(dt_node_get(base->root, "elements"), c->sp[i].name);
    snprintf(path, sizeof path, "%s.%s", c->sp[i].name,
             el && varied_type(el) ? varied_type(el)->assume_key : "G");
    rc = dt_doc_set_path(&v, path, dt_compare_assume_name(r->G[i]), 1, &err);
  }
  dtModel *m = rc ? NULL : dt_model_compile(&v, &err);
  dt_node_free(v.root);
  if (!m) {
    r->status = err.code ? err.code : DT_ERR_INPUT;
    snprintf(r->error, sizeof r->error, "%s", dt_error_format(&err, buf, sizeof buf));
    return 0;
  }
  dtData *d = dt_data_new(m, &err);
  dtResult res = {0};
  dtSimOptions so = {0};
  so.t_end = o->t_end > 0 ? o->t_end : 0.0;
  rc = d ? dt_simulate(m, d, &so, &res, &err) : err.code;
  if (d) {
    const dtStats *st = dt_data_stats(d);
    r->steps = st->steps;
    r->wall_s = st->wall_s;
  }
  if (rc || res.nrow < 1 || m->nsensor != c->ncol) {
    r->status = rc ? rc : DT_ERR_SOLVER;
    snprintf(r->error, sizeof r->error, "%s",
             rc ? dt_error_format(&err, buf, sizeof buf) : "the simulation gave no output");
    c->nfail++;
  } else {
    r->nrow = res.nrow;
    r->v = res.v;
    res.v = NULL;
    int nc = 1 + c->ncol;
    long r0 = 0;
    while (r0 < r->nrow - 1 && r->v[(size_t)r0 * (size_t)nc] < c->steady_from - 1e-12 * (1.0 + c->t_end))
      r0++;
    r->steady0 = r0;
    for (int k = 0; k < c->ncol; k++) stats_of(r->v, r0, r->nrow, nc, 1 + k, &r->st[k]);
    for (int i = 0; i < c->nspline; i++) {
      const dtCmpSpline *s = &c->sp[i];
      double n = (double)s->teeth, tol = 1e-9 * (n > 1.0 ? n : 1.0);
      long np = 0, nsep = 0, nfull = 0, cnt = 0;
      for (long q = r0; q < r->nrow; q++) {
        double x = r->v[(size_t)q * (size_t)nc + (size_t)(1 + s->col_contact)];
        if (!isfinite(x)) continue;
        cnt++;
        if (x <= tol)
          nsep++;
        else if (x >= n - tol)
          nfull++;
        else
          np++;
      }
      r->c_min[i] = r->st[s->col_contact].min;
      r->c_max[i] = r->st[s->col_contact].max;
      r->c_partial[i] = cnt ? (double)np / (double)cnt : NAN;
      r->c_sep[i] = cnt ? (double)nsep / (double)cnt : NAN;
      r->c_full[i] = cnt ? (double)nfull / (double)cnt : NAN;
    }
  }
  dt_result_free(&res);
  dt_data_free(d);
  if (r->status == 0) run_modes(m, r);
  dt_model_free(m);
  return 0;
}

/* ------------------------------------------------------------ matching */

static double mac(const double *a, const double *b, int n) {
  double ab = 0.0, aa = 0.0, bb = 0.0;
  for (int i = 0; i < n; i++) {
    if (!isfinite(a[i]) || !isfinite(b[i])) return NAN;
    ab += a[i] * b[i];
    aa += a[i] * a[i];
    bb += b[i] * b[i];
  }
  return (aa > 0.0 && bb > 0.0) ? ab * ab / (aa * bb) : NAN;
}

void dt_compare_match_modes(int na, const double *fa, const double *sa, int nb, const double *fb,
                            const double *sb, int nin, int *match) {
  (void)fa;
  (void)fb;
  for (int i = 0; i < na; i++) match[i] = -1;
  if (na <= 0 || nb <= 0) return;
  int shapes = sa && sb && nin > 0;
  double *M = shapes ? malloc((size_t)na * (size_t)nb * sizeof *M) : NULL;
  int *used = calloc((size_t)nb, sizeof *used);
  if (M && used) {
    for (int i = 0; i < na; i++)
      for (int j = 0; j < nb; j++) {
        double v = mac(sa + (size_t)i * (size_t)nin, sb + (size_t)j * (size_t)nin, nin);
        M[(size_t)i * (size_t)nb + (size_t)j] = v;
        if (!isfinite(v)) shapes = 0;
      }
  } else {
    shapes = 0;
  }
  if (shapes) {
    /* greedy: the pair of highest MAC first, each mode used once */
    for (;;) {
      double best = 0.1;
      int bi = -1, bj = -1;
      for (int i = 0; i < na; i++) {
        if (match[i] >= 0) continue;
        for (int j = 0; j < nb; j++)
          if (!used[j] && M[(size_t)i * (size_t)nb + (size_t)j] >= best) {
            best = M[(size_t)i * (size_t)nb + (size_t)j];
            bi = i;
            bj = j;
          }
      }
      if (bi < 0) break;
      match[bi] = bj;
      used[bj] = 1;
    }
  } else {
    for (int i = 0; i < na && i < nb; i++) match[i] = i;
  }
  free(M);
  free(used);
}

/* ------------------------------------------------------------ verdicts */

static void verdict(const dtCompare *c, dtCmpSpline *s, const dtCmpVariant *vv, dtCmpVerdict *vd) {
  const dtCmpVariant *rv = &s->var[s->ref];
  const dtCmpRun *R = &c->run[rv->run], *V = &c->run[vv->run];
  memset(vd, 0, sizeof *vd);
  vd->assume = vv->assume;
  vd->against = rv->assume;
  vd->mode = vd->removed_mode = -1;
  vd->f_ref = vd->f_var = vd->shift_pct = vd->torque_pct = NAN;
  vd->have_modes = R->modes_status == 0 && V->modes_status == 0 && vv->match;
  if (vd->have_modes) {
    for (int i = 0; i < R->nfreq; i++) {
      int j = vv->match[i];
      if (R->freq[i] > c->band_hz) {
        vd->above_band++;
        continue;
      }
      if (j < 0) {
        if (vd->removed_mode < 0) vd->removed_mode = i;
        vd->removed++;
        continue;
      }
      if (!(R->freq[i] > 0.0)) continue;
      double sh = (V->freq[j] - R->freq[i]) / R->freq[i] * 100.0;
      if (vd->mode < 0 || fabs(sh) > fabs(vd->shift_pct)) {
        vd->mode = i;
        vd->shift_pct = sh;
        vd->f_ref = R->freq[i];
        vd->f_var = V->freq[j];
      }
    }
  }
  /* the spline's own torque first, then the model's torque sensors */
  for (int pass = 0; pass < 2; pass++)
    for (int k = 0; k < c->ncol; k++) {
      if (pass == 0 ? k != s->col_torque : (k >= c->nsensor_model || !c->col_torque[k])) continue;
      double pr = R->st[k].peak, pv = V->st[k].peak;
      if (!(pr > 1e-300) || !isfinite(pv)) continue;
      double pct = (pv - pr) / pr * 100.0;
      if (!isfinite(vd->torque_pct) || fabs(pct) > fabs(vd->torque_pct)) {
        vd->torque_pct = pct;
        if (k == s->col_torque)
          snprintf(vd->torque, sizeof vd->torque, "%s torque", s->name);
        else
          snprintf(vd->torque, sizeof vd->torque, "%s", c->col[k]);
      }
    }
  vd->compliant = (isfinite(vd->shift_pct) && fabs(vd->shift_pct) > c->shift_tol) || vd->removed ||
                  (isfinite(vd->torque_pct) && fabs(vd->torque_pct) > c->torque_tol);
  /* the line */
  char part[3][200] = {"", "", ""};
  int np = 0;
  if (vd->mode >= 0)
    snprintf(part[np++], sizeof part[0], "shifts mode %d (%.4g Hz) by %+.1f %%", vd->mode + 1, vd->f_ref,
             vd->shift_pct);
  else if (!vd->have_modes)
    snprintf(part[np++], sizeof part[0], "(modes unavailable)");
  if (vd->removed_mode >= 0)
    snprintf(part[np++], sizeof part[0], "removes mode %d (%.4g Hz)", vd->removed_mode + 1,
             R->freq[vd->removed_mode]);
  if (isfinite(vd->torque_pct))
    snprintf(part[np++], sizeof part[0], "%s peak %s by %.1f %%",
             vd->torque_pct < 0 ? "understates" : "overstates", vd->torque, fabs(vd->torque_pct));
  char note[120] = "";
  if (vd->above_band)
    snprintf(note, sizeof note, "; %d mode%s above %.4g Hz not judged", vd->above_band,
             vd->above_band > 1 ? "s" : "", c->band_hz);
  char body[640] = "";
  for (int q = 0; q < np; q++) {
    size_t L = strlen(body);
    snprintf(body + L, sizeof body - L, "%s%s", q == 0 ? "" : (q == np - 1 ? " and " : ", "), part[q]);
  }
  const char *advice;
  char ok[120];
  if (!vd->compliant) {
    snprintf(ok, sizeof ok, "%s is adequate here", dt_compare_assume_name(vd->assume));
    advice = ok;
  } else if (vd->assume == DT_G_RIGID_A) {
    advice = "model it compliant";
  } else if (vd->assume == DT_G_LINEAR_A) {
    advice = "model its clearance (G: approximate or exact)";
  } else {
    advice = "use G: exact";
  }
  snprintf(vd->text, sizeof vd->text, "%s: %s %s (against %s%s): %s", s->name,
           dt_compare_assume_name(vd->assume), np ? body : "agrees", dt_compare_assume_name(vd->against),
           note, advice);
}

static void conclude(dtCompare *c, dtCmpSpline *s) {
  s->ref = -1;
  for (int v = s->nvar - 1; v >= 0 && s->ref < 0; v--)
    if (!s->var[v].skipped && c->run[s->var[v].run].status == 0) s->ref = v;
  if (s->ref < 0) {
    snprintf(s->summary, sizeof s->summary, "%s: no variant could be simulated", s->name);
    return;
  }
  const dtCmpRun *R = &c->run[s->var[s->ref].run];
  for (int v = 0; v < s->nvar; v++) {
    dtCmpVariant *vv = &s->var[v];
    if (vv->skipped || c->run[vv->run].status) continue;
    const dtCmpRun *V = &c->run[vv->run];
    if (R->modes_status == 0 && V->modes_status == 0) {
      vv->match = malloc((size_t)(R->nfreq ? R->nfreq : 1) * sizeof *vv->match);
      if (vv->match)
        dt_compare_match_modes(R->nfreq, R->freq, R->shape, V->nfreq, V->freq, V->shape, c->ninertia,
                               vv->match);
    }
    if (v < s->ref) verdict(c, s, vv, &s->verdict[s->nverdict++]);
  }
  if (s->nverdict)
    snprintf(s->summary, sizeof s->summary, "%s", s->verdict[0].text);
  else
    snprintf(s->summary, sizeof s->summary, "%s: only %s could be run: nothing to compare", s->name,
             dt_compare_assume_name(s->var[s->ref].assume));
}

/* ------------------------------------------------------------ driver */

static int find_run(const dtCompare *c, const int *G) {
  for (int r = 0; r < c->nrun; r++)
    if (memcmp(c->run[r].G, G, (size_t)c->nspline * sizeof *G) == 0) return r;
  return -1;
}

int dt_compare_run(const char *path, const dtCompareOptions *o, dtCompare *c, dtError *err) {
  memset(c, 0, sizeof *c);
  dtCompareOptions dflt = {0};
  if (!o) o = &dflt;
  int want[DT_NASSUME] = {0};
  if (o->nassume <= 0) {
    for (int a = 0; a < DT_NASSUME; a++) want[a] = 1;
  } else {
    for (int k = 0; k < o->nassume && k < DT_NASSUME; k++) {
      if (o->assume[k] < 0 || o->assume[k] >= DT_NASSUME)
        return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "compare: unknown spline assumption %d",
                            o->assume[k]);
      want[o->assume[k]] = 1;
    }
  }
  if (!(o->shift_tol >= 0) || !(o->torque_tol >= 0) || !(o->band_hz >= 0))
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "compare: tolerances must be >= 0");
  c->shift_tol = o->shift_tol > 0 ? o->shift_tol : 5.0;
  c->torque_tol = o->torque_tol > 0 ? o->torque_tol : 10.0;
  c->model = strdup(path ? path : "");
  if (!c->model) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");

  int rc = 0;
  dtModel *m0 = NULL;
  int *G = NULL;
  dtDoc *doc = dt_doc_load_paths(path, o->data_path, o->ndata, err);
  if (!doc) return err->code ? err->code : DT_ERR_INPUT;
  if ((rc = dt_doc_apply_sets(doc, o->sets, o->nsets, err))) goto cleanup;
  if ((rc = scan_splines(doc, c, err))) goto cleanup;
  /* the model as given (with the measuring sensors) must compile */
  if (!(m0 = dt_model_compile(doc, err))) {
    rc = err->code ? err->code : DT_ERR_INPUT;
    goto cleanup;
  }
  if (c->nspline == 0) {
    rc = dt_error_set(err, DT_ERR_INPUT, doc->file, 0, 0, NULL,
                      "compare: the model has no spline joint (type: spline): nothing to compare");
    goto cleanup;
  }
  if ((rc = take_names(m0, c, err))) goto cleanup;
  c->t_end = o->t_end > 0 ? o->t_end : m0->sim.t_end;
  c->band_hz = o->band_hz > 0 ? o->band_hz : 0.5 / m0->sim.dt_out;
  c->steady_from = (isfinite(o->steady_from) && o->steady_from >= 0) ? o->steady_from : 0.5 * c->t_end;
  if (!(c->steady_from < c->t_end)) {
    rc = dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL,
                      "compare: the steady window starts at %g s, at or after t_end = %g s", c->steady_from,
                      c->t_end);
    goto cleanup;
  }
  /* variants: one spline at a time; the same model is one run */
  size_t maxrun = (size_t)c->nspline * DT_NASSUME;
  c->run = calloc(maxrun, sizeof *c->run);
  G = malloc((size_t)c->nspline * sizeof *G);
  if (!c->run || !G) {
    rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
    goto cleanup;
  }
  for (int i = 0; i < c->nspline; i++) {
    dtCmpSpline *s = &c->sp[i];
    for (int a = 0; a < DT_NASSUME; a++) {
      if (!want[a]) continue;
      dtCmpVariant *vv = &s->var[s->nvar++];
      vv->assume = a;
      vv->run = -1;
      if (a == DT_G_EXACT_A && s->sample) {
        vv->skipped = 1;
        snprintf(vv->why, sizeof vv->why,
                 "its spacing_errors are a sample of inspected teeth: "
                 "exact G needs the error of every tooth (approximate only)");
        continue;
      }
      for (int k = 0; k < c->nspline; k++) G[k] = c->sp[k].G_file;
      G[i] = a;
      int r = find_run(c, G);
      if (r < 0) {
        r = c->nrun++;
        if (alloc_run(&c->run[r], c->nspline, c->ncol)) {
          rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
          goto cleanup;
        }
        memcpy(c->run[r].G, G, (size_t)c->nspline * sizeof *G);
        if (o->progress) {
          fprintf(o->progress, "compare: %s G=%s ...", s->name, dt_compare_assume_name(a));
          fflush(o->progress);
        }
        if ((rc = do_run(doc, c, o, &c->run[r]))) {
          rc = dt_error_set(err, rc, NULL, 0, 0, NULL, "out of memory");
          goto cleanup;
        }
        if (o->progress)
          fprintf(o->progress, " %s (%.2f s, %ld steps)\n", c->run[r].status ? "failed" : "done",
                  c->run[r].wall_s, c->run[r].steps);
      }
      vv->run = r;
      if (c->run[r].status == DT_ERR_INPUT) {
        /* the assumption does not fit this spline (e.g. no backlash for exact G) */
        vv->skipped = 1;
        snprintf(vv->why, sizeof vv->why, "%s", c->run[r].error);
      }
    }
    conclude(c, s);
  }
cleanup:
  free(G);
  dt_model_free(m0);
  dt_doc_free(doc);
  return rc;
}

void dt_compare_free(dtCompare *c) {
  if (!c) return;
  for (int r = 0; r < c->nrun; r++) {
    dtCmpRun *R = &c->run[r];
    free(R->G);
    free(R->v);
    free(R->st);
    free(R->c_min);
    free(R->c_max);
    free(R->c_partial);
    free(R->c_sep);
    free(R->c_full);
    free(R->freq);
    free(R->zeta);
    free(R->govern);
    free(R->shape);
  }
  free(c->run);
  for (int i = 0; i < c->nspline; i++) {
    free(c->sp[i].name);
    for (int v = 0; v < c->sp[i].nvar; v++) free(c->sp[i].var[v].match);
  }
  free(c->sp);
  for (int i = 0; c->inertia && i < c->ninertia; i++) free(c->inertia[i]);
  for (int e = 0; c->elem && e < c->nelem; e++) free(c->elem[e]);
  for (int k = 0; c->col && k < c->ncol; k++) free(c->col[k]);
  for (int k = 0; c->col_unit && k < c->ncol; k++) free(c->col_unit[k]);
  free(c->inertia);
  free(c->elem);
  free(c->col);
  free(c->col_unit);
  free(c->col_torque);
  free(c->model);
  memset(c, 0, sizeof *c);
}
