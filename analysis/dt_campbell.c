/* dtsim: Campbell diagram (see dt_campbell.h): modes at the operating point,
 * user, mesh and load orders, interference points (the reports are in
 * dt_campbell_report.c). */
#include "dt_campbell.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_fft_real.h>

#include "../elements/dt_element.h"
#include "dt_linear.h"

static int add_note(dtCampbell *c, const char *fmt, const char *a, const char *b) {
  char(*nn)[300] = realloc(c->note, (size_t)(c->nnote + 1) * sizeof *nn);
  if (!nn) return DT_ERR_MEMORY;
  c->note = nn;
  snprintf(c->note[c->nnote++], sizeof c->note[0], fmt, a, b);
  return 0;
}

static int cmp_point(const void *a, const void *b) {
  const dtCampbellPoint *p = a, *q = b;
  if (p->rpm != q->rpm) return p->rpm < q->rpm ? -1 : 1;
  return p->order != q->order ? p->order - q->order : p->mode - q->mode;
}

/* Modes too damped to resonate get no interference points: overdamped
 * (zeta >= 1) and zeta >= max_zeta; an unknown damping is judged. */
static void judge_damping(dtCampbell *c) {
  for (int k = 0; k < c->nmode; k++) {
    double z = c->mode[k].zeta;
    c->mode[k].left_out = !isfinite(z)       ? 0
                          : z >= 1           ? DT_CAMPBELL_OVERDAMPED
                          : z >= c->max_zeta ? DT_CAMPBELL_DAMPED
                                             : 0;
  }
}

/* Colours of the plot: one per mode; the user's orders, the mesh orders and
 * the loads' orders from three other families (a mesh's x2 harmonic in its
 * mesh's colour, dash-dotted). */
static void assign_colors(dtCampbell *c) {
  static const int mode_pal[] = {0, 1, 2, 3, 4, 5, 12, 15}, user_pal[] = {6, 7, 14},
                   mesh_pal[] = {8, 10, 11, 9};
  static const int load_pal[] = {13, 17, 20, 16};
  for (int k = 0; k < c->nmode; k++) c->mode[k].color = mode_pal[k % 8];
  int nu = 0, nm = 0, nl = 0;
  for (int q = 0; q < c->norder; q++) {
    dtCampbellOrder *o = &c->ord[q];
    if (o->elem >= 0)
      o->color = mesh_pal[(o->harmonic == 2 && nm > 0 ? nm - 1 : nm++) % 4]; /* x2 follows its x1 */
    else if (o->load >= 0)
      o->color = load_pal[nl++ % 4];
    else
      o->color = user_pal[nu++ % 3];
  }
}

/* Notes on what the interference table leaves out. */
static int left_out_notes(dtCampbell *c) {
  char buf[300];
  int rc = 0;
  for (int k = 0; k < c->nmode && !rc; k++) {
    const dtCampbellMode *q = &c->mode[k];
    if (!q->left_out) continue;
    if (q->left_out == DT_CAMPBELL_OVERDAMPED)
      snprintf(buf, sizeof buf, "mode %d (%.4g Hz, %s) is overdamped (zeta %.3g): no interference points",
               q->index, q->freq_hz, q->govern_name, q->zeta);
    else
      snprintf(buf, sizeof buf,
               "mode %d (%.4g Hz, %s) has zeta %.3g >= %g (--max-zeta): no interference points", q->index,
               q->freq_hz, q->govern_name, q->zeta, c->max_zeta);
    rc = add_note(c, "%s%s", buf, "");
  }
  if (!rc && c->nbelow) {
    snprintf(buf, sizeof buf, "%d crossing%s below the speed range's start (%g rpm) left out", c->nbelow,
             c->nbelow == 1 ? "" : "s", c->rpm0);
    rc = add_note(c, "%s%s", buf, "");
  }
  return rc;
}

static double grid_rpm(const dtCampbell *c, int i) {
  return c->rpm0 + (c->rpm1 - c->rpm0) * i / (c->points - 1);
}

int dt_campbell_points(dtCampbell *c, dtError *err) {
  free(c->pt);
  c->pt = NULL;
  c->npoint = 0;
  c->nbelow = 0;
  size_t cap = (size_t)(c->norder ? c->norder : 1) * (size_t)(c->nmode ? c->nmode : 1);
  if (c->fgrid) cap *= (size_t)c->points;
  c->pt = malloc(cap * sizeof *c->pt);
  if (!c->pt) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  if (c->fgrid) {
    /* mode lines that bend with the load: sign changes of f_k(rpm) - q rpm / 60 */
    for (int q = 0; q < c->norder; q++) {
      if (!(c->ord[q].order > 0)) continue;
      for (int k = 0; k < c->nmode; k++)
        for (int i = 0; i + 1 < c->points && !c->mode[k].left_out; i++) {
          double r0 = grid_rpm(c, i), r1 = grid_rpm(c, i + 1);
          double f0 = c->fgrid[(size_t)k * c->points + i], f1 = c->fgrid[(size_t)k * c->points + i + 1];
          if (!isfinite(f0) || !isfinite(f1)) continue;
          double g0 = f0 - c->ord[q].order * r0 / 60.0, g1 = f1 - c->ord[q].order * r1 / 60.0;
          if (g0 == 0.0 || (g0 > 0) == (g1 > 0)) {
            if (g0 == 0.0 && i > 0) continue; /* counted in the previous interval */
            if (g0 != 0.0) continue;
          }
          double u = g0 == g1 ? 0.0 : g0 / (g0 - g1), rpm = r0 + u * (r1 - r0);
          c->pt[c->npoint++] =
              (dtCampbellPoint){.rpm = rpm, .freq_hz = c->ord[q].order * rpm / 60.0, .order = q, .mode = k};
        }
    }
    qsort(c->pt, (size_t)c->npoint, sizeof *c->pt, cmp_point);
    return 0;
  }
  for (int q = 0; q < c->norder; q++) {
    if (!(c->ord[q].order > 0)) continue;
    for (int k = 0; k < c->nmode; k++) {
      double f = c->mode[k].freq_hz;
      if (!(f > 0) || c->mode[k].left_out) continue;
      double rpm = 60.0 * f / c->ord[q].order;
      c->nbelow += rpm < c->rpm0;
      if (rpm < c->rpm0 || rpm > c->rpm1) continue;
      c->pt[c->npoint++] = (dtCampbellPoint){.rpm = rpm, .freq_hz = f, .order = q, .mode = k};
    }
  }
  qsort(c->pt, (size_t)c->npoint, sizeof *c->pt, cmp_point);
  return 0;
}

#define TABLE_ORDERS 4   /* orders drawn per table of an angle: its strongest harmonics */
#define TABLE_FFT    512 /* samples of one cycle of the table for its harmonics */

/* The strongest harmonics of a table of an angle (at least 10 % of the
 * largest, at most TABLE_ORDERS): orders per revolution of its inertia,
 * ascending.  Returns their number (-1: memory). */
static int table_orders(const dtSignalTerm *t, double *ord) {
  double span = t->tt[t->nt - 1] - t->tt[0];
  double *x = malloc(TABLE_FFT * sizeof *x), amp[TABLE_FFT / 2];
  if (!x) return -1;
  for (int k = 0; k < TABLE_FFT; k++) x[k] = dt_signal_angle_term(t, t->tt[0] + span * k / TABLE_FFT, NULL);
  gsl_fft_real_radix2_transform(x, 1, TABLE_FFT); /* half-complex: re_k at k, im_k at N - k */
  double big = 0;
  for (int k = 1; k < TABLE_FFT / 2; k++) {
    amp[k] = hypot(x[k], x[TABLE_FFT - k]);
    big = fmax(big, amp[k]);
  }
  free(x);
  int n = 0, used[TABLE_FFT / 2] = {0};
  for (; n < TABLE_ORDERS; n++) {
    int best = -1;
    for (int k = 1; k < TABLE_FFT / 2; k++)
      if (!used[k] && amp[k] >= 0.1 * big && big > 0 && (best < 0 || amp[k] > amp[best])) best = k;
    if (best < 0) break;
    used[best] = 1;
  }
  int m = 0;
  for (int k = 1; k < TABLE_FFT / 2; k++)
    if (used[k]) ord[m++] = 2 * M_PI * k / span;
  return n;
}

/* Orders of the loads that follow a shaft's angle, referred to the shaft
 * (ratio: speed ratios to the shaft).  0, DT_ERR_MEMORY. */
static int load_orders(const dtModel *m, int shaft, const double *ratio, dtCampbell *c) {
  for (int l = 0; l < m->nload; l++) {
    const dtSignal *sg = &m->load[l].torque;
    for (int k = 0; k < sg->n; k++) {
      const dtSignalTerm *t = &sg->terms[k];
      if (t->of < 0) continue;
      double r = fabs(ratio[t->of]), ord[TABLE_ORDERS];
      char nm[40];
      snprintf(nm, sizeof nm, "load %d", l + 1);
      if (!(r > 0)) {
        if (add_note(c, "%s: its shaft does not turn with shaft '%s' in steady rotation: no order line", nm,
                     m->inertia[shaft].name))
          return DT_ERR_MEMORY;
        continue;
      }
      int n = 1;
      if (t->kind == DT_SIG_ORDER)
        ord[0] = t->a[0];
      else if ((n = table_orders(t, ord)) < 0)
        return DT_ERR_MEMORY;
      for (int h = 0; h < n; h++) {
        dtCampbellOrder *q = &c->ord[c->norder++];
        q->order = ord[h] * r;
        q->elem = -1;
        q->load = l;
        snprintf(q->label, sizeof q->label, "%s: %sorder %.4g of %s", nm,
                 t->kind == DT_SIG_ORDER ? "" : "table ", ord[h], m->inertia[t->of].name);
      }
    }
  }
  return 0;
}

/* User orders, then every gear mesh's order (and 2x) and the orders of the
 * loads that follow a shaft's angle, referred to the shaft. */
static int build_orders(const dtModel *m, const dtCampbellOptions *o, int shaft, dtCampbell *c,
                        dtError *err) {
  int nmesh = 0, nload = 0;
  for (int e = 0; e < m->nelem; e++)
    if (o->mesh_orders && m->elem[e].type->excite_order && !m->elem[e].gen) nmesh++;
  for (int l = 0; l < m->nload; l++) nload += TABLE_ORDERS * dt_signal_angle_terms(&m->load[l].torque);
  c->ord = calloc((size_t)o->norders + 2 * (size_t)nmesh + (size_t)nload + 1, sizeof *c->ord);
  double *ratio = calloc((size_t)m->ninertia, sizeof *ratio);
  if (!c->ord || !ratio) {
    free(ratio);
    return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  }
  for (int k = 0; k < o->norders; k++) {
    dtCampbellOrder *q = &c->ord[c->norder++];
    q->order = o->orders[k];
    q->elem = q->load = -1;
    snprintf(q->label, sizeof q->label, "%.6g", o->orders[k]);
  }
  int rc = 0;
  if (nmesh || nload) rc = dt_speed_ratios(m, shaft, ratio, err);
  if (rc == DT_ERR_INPUT) {
    /* several free rotations (an open differential): the operating point's speeds */
    dtOpOptions oo = {.load_scale = o->load_scale > 0 ? o->load_scale : 1.0, .speed = NAN};
    dtOpPoint op;
    dt_error_clear(err);
    rc = dt_operating_point(m, &oo, &op, err);
    for (int i = 0; !rc && i < m->ninertia; i++)
      ratio[i] =
          op.comp_of[i] == op.comp_of[shaft] && op.ratio[shaft] != 0.0 ? op.ratio[i] / op.ratio[shaft] : 0.0;
    if (!rc) dt_op_free(&op);
  }
  for (int e = 0; !rc && nmesh && e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    /* generated meshes (a planetary's) are the lines of the element that made them */
    if (!el->type->excite_order || el->gen) continue;
    double z = el->type->excite_order(el);
    if (!(z > 0)) continue;
    double r = dt_excite_ratio(el, ratio);
    if (!(r > 0)) {
      rc = add_note(c,
                    "%s: its 'from' inertia does not turn with shaft '%s' in steady "
                    "rotation: no mesh order",
                    el->name, m->inertia[shaft].name);
      continue;
    }
    for (int h = 1; h <= 2; h++) {
      dtCampbellOrder *q = &c->ord[c->norder++];
      q->order = h * z * r;
      q->elem = e;
      q->load = -1;
      q->harmonic = h;
      if (h == 1)
        snprintf(q->label, sizeof q->label, "%s mesh", el->name);
      else
        snprintf(q->label, sizeof q->label, "%s mesh x2", el->name);
    }
  }
  if (!rc && nload) rc = load_orders(m, shaft, ratio, c);
  free(ratio);
  if (rc == DT_ERR_MEMORY) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  return rc;
}

/* Elastic modes at a load scale: frequencies (ascending), zeta, governing
 * element and, if sh is not NULL, the shapes at the inertias (ninertia each;
 * zeros where dt_modes gave none); returns their number (<= cap) or -1. */
static int modes_at(const dtModel *m, double scale, int cap, double *f, double *z, int *gov, double *sh,
                    char *method, size_t mlen, dtError *err) {
  dtOpOptions oo = {.load_scale = scale, .speed = NAN};
  dtOpPoint op;
  dtModes md;
  memset(&op, 0, sizeof op);
  memset(&md, 0, sizeof md);
  dtModesOptions mo = {0};
  int n = 0;
  int rc = dt_operating_point(m, &oo, &op, err);
  if (!rc) rc = dt_modes(m, &op, &mo, &md, err);
  if (!rc) {
    if (method) snprintf(method, mlen, "%s", md.method);
    for (int k = 0; k < md.nmodes && n < cap; k++) {
      if (md.rigid[k]) continue;
      f[n] = md.freq_hz[k];
      if (z) z[n] = md.zeta ? md.zeta[k] : NAN;
      if (gov) gov[n] = (k < md.nshape && md.govern) ? md.govern[k] : -1;
      if (sh)
        for (int i = 0; i < m->ninertia; i++)
          sh[(size_t)n * m->ninertia + i] = k < md.nshape ? md.shape[(size_t)k * md.ninertia + i] : 0.0;
      n++;
    }
  }
  dt_modes_free(&md);
  dt_op_free(&op);
  return rc ? -1 : n;
}

static double law_scale(const dtCampbell *c, double rpm) {
  if (c->load_exp == 0.0) return c->load_scale;
  double r = rpm / c->rpm_ref;
  return c->load_scale * (r > 0 ? pow(r, c->load_exp) : 0.0);
}

/* modal assurance criterion of two shapes */
static double mac(const double *a, const double *b, int n) {
  double ab = 0, aa = 0, bb = 0;
  for (int i = 0; i < n; i++) {
    ab += a[i] * b[i];
    aa += a[i] * a[i];
    bb += b[i] * b[i];
  }
  return aa > 0 && bb > 0 ? ab * ab / (aa * bb) : 0.0;
}

/* Work space of a Campbell diagram with a load law. */
typedef struct LawWork {
  const dtModel *m;
  dtCampbell *c;
  int cap, N, P, tcap, ntr;
  double *f, *z, *sh; /* modes at one speed: frequencies, damping, shapes */
  int *gov, *used;
  double *tsh;  /* last shape of each track */
  double *tshg; /* shape of each track at each speed */
  int *tgov;
  double *tz;
} LawWork;

/* The modes at grid speed i joined to the tracks: the best (track, mode)
 * pairs by MAC (above 0.5) first, the rest open new tracks. */
static int law_track(LawWork *w, int i, dtError *err) {
  dtCampbell *c = w->c;
  int N = w->N, P = w->P;
  int n = modes_at(w->m, law_scale(c, grid_rpm(c, i)), w->cap, w->f, w->z, w->gov, w->sh, c->method,
                   sizeof c->method, err);
  if (n < 0) return err->code ? err->code : DT_ERR_SOLVER;
  for (int k = 0; k < n; k++) w->used[k] = -1;
  for (;;) {
    double best = 0.5;
    int bt = -1, bk = -1;
    for (int t = 0; t < w->ntr; t++) {
      if (i > 0 && isfinite(c->fgrid[(size_t)t * P + i])) continue; /* taken at this speed */
      for (int k = 0; k < n; k++) {
        if (w->used[k] >= 0) continue;
        double v = mac(w->tsh + (size_t)t * N, w->sh + (size_t)k * N, N);
        if (v > best) {
          best = v;
          bt = t;
          bk = k;
        }
      }
    }
    if (bt < 0) break;
    w->used[bk] = bt;
    c->fgrid[(size_t)bt * P + i] = w->f[bk];
  }
  for (int k = 0; k < n; k++) {
    int t = w->used[k];
    if (t < 0) {
      if (w->ntr >= w->tcap) continue;
      t = w->ntr++;
    }
    c->fgrid[(size_t)t * P + i] = w->f[k];
    w->tgov[(size_t)t * P + i] = w->gov[k];
    w->tz[(size_t)t * P + i] = w->z[k];
    memcpy(w->tsh + (size_t)t * N, w->sh + (size_t)k * N, (size_t)N * sizeof *w->sh);
    memcpy(w->tshg + ((size_t)t * P + i) * N, w->sh + (size_t)k * N, (size_t)N * sizeof *w->sh);
  }
  return 0;
}

/* The tracks as modes: their frequency, damping and governing element at
 * the reference speed (else the nearest grid speed where they exist),
 * sorted by that frequency (rows of fgrid and tshg moved along). */
static void law_modes(LawWork *w) {
  dtCampbell *c = w->c;
  int N = w->N, P = w->P, ntr = w->ntr;
  double rref = fmin(fmax(c->rpm_ref, c->rpm0), c->rpm1);
  int iref = (int)lround((rref - c->rpm0) / (c->rpm1 - c->rpm0) * (P - 1));
  for (int t = 0; t < ntr; t++) {
    int ii = -1;
    for (int d = 0; d < P && ii < 0; d++) {
      if (iref - d >= 0 && isfinite(c->fgrid[(size_t)t * P + iref - d]))
        ii = iref - d;
      else if (iref + d < P && isfinite(c->fgrid[(size_t)t * P + iref + d]))
        ii = iref + d;
    }
    dtCampbellMode *q = &c->mode[t];
    q->freq_hz = ii >= 0 ? c->fgrid[(size_t)t * P + ii] : NAN;
    q->zeta = ii >= 0 ? w->tz[(size_t)t * P + ii] : NAN;
    q->govern = ii >= 0 ? w->tgov[(size_t)t * P + ii] : -1;
    snprintf(q->govern_name, sizeof q->govern_name, "%s",
             q->govern >= 0 && q->govern < w->m->nelem ? w->m->elem[q->govern].name : "-");
  }
  for (int a2 = 1; a2 < ntr; a2++) /* insertion sort: small arrays */
    for (int b2 = a2; b2 > 0 && c->mode[b2].freq_hz < c->mode[b2 - 1].freq_hz; b2--) {
      dtCampbellMode tm = c->mode[b2];
      c->mode[b2] = c->mode[b2 - 1];
      c->mode[b2 - 1] = tm;
      for (int i = 0; i < P; i++) {
        size_t x = (size_t)b2 * P + i, y = (size_t)(b2 - 1) * P + i;
        double tf = c->fgrid[x];
        c->fgrid[x] = c->fgrid[y];
        c->fgrid[y] = tf;
        for (int j = 0; j < N; j++) {
          double ts = w->tshg[x * N + j];
          w->tshg[x * N + j] = w->tshg[y * N + j];
          w->tshg[y * N + j] = ts;
        }
      }
    }
  c->nmode = ntr;
  for (int t = 0; t < ntr; t++) c->mode[t].index = t + 1;
}

/* Refine crossing pt by bisection on g(rpm) = f(rpm) - q rpm / 60, the mode
 * at each trial speed being the one whose shape matches the track's at the
 * bracket; a mode that jumps over the order line (a contact or friction-lock
 * change) is no resonance: pt->mode = -1. */
static int law_refine(LawWork *w, dtCampbellPoint *pt, dtError *err) {
  dtCampbell *c = w->c;
  int N = w->N, P = w->P;
  double h = (c->rpm1 - c->rpm0) / (P - 1);
  int i = (int)floor((pt->rpm - c->rpm0) / h);
  if (i < 0) i = 0;
  if (i > P - 2) i = P - 2;
  double a = grid_rpm(c, i), b = grid_rpm(c, i + 1), q = c->ord[pt->order].order;
  double fa = c->fgrid[(size_t)pt->mode * P + i], fb = c->fgrid[(size_t)pt->mode * P + i + 1];
  const double *ref = w->tshg + ((size_t)pt->mode * P + i) * N;
  double ga = fa - q * a / 60.0;
  for (int it = 0; it < 40 && b - a > 1e-9 * (1 + b); it++) {
    double mid = 0.5 * (a + b);
    int nn = modes_at(w->m, law_scale(c, mid), w->cap, w->f, NULL, NULL, w->sh, NULL, 0, err);
    if (nn < 0) return err->code ? err->code : DT_ERR_SOLVER;
    int kb = -1;
    double bm = 0.5;
    for (int k = 0; k < nn; k++) {
      double v = mac(ref, w->sh + (size_t)k * N, N);
      if (v > bm) {
        bm = v;
        kb = k;
      }
    }
    if (kb < 0) break;
    double gm = w->f[kb] - q * mid / 60.0;
    if ((gm > 0) == (ga > 0)) {
      a = mid;
      ga = gm;
      fa = w->f[kb];
    } else {
      b = mid;
      fb = w->f[kb];
    }
  }
  pt->rpm = 0.5 * (a + b);
  pt->freq_hz = q * pt->rpm / 60.0;
  if (fabs(fb - fa) > 1e-3 * fmax(fabs(fa), fabs(fb))) pt->mode = -1;
  return 0;
}

/* Load law: modes at every grid speed, followed from speed to speed by the
 * MAC of their shapes (a mode keeps its line when the load changes the
 * order or the number of modes, e.g. when a friction lock releases), then
 * the crossings refined by bisection (fresh operating points). */
static int campbell_law(const dtModel *m, dtCampbell *c, dtError *err) {
  LawWork w = {.m = m, .c = c, .cap = m->nbody + 1, .N = m->ninertia, .P = c->points};
  int cap = w.cap, N = w.N, P = w.P, rc = 0;
  w.tcap = 2 * cap + 2;
  w.f = malloc((size_t)cap * sizeof *w.f);
  w.z = malloc((size_t)cap * sizeof *w.z);
  w.gov = malloc((size_t)cap * sizeof *w.gov);
  w.used = malloc((size_t)cap * sizeof *w.used);
  w.sh = malloc((size_t)cap * N * sizeof *w.sh + 1);
  w.tsh = calloc((size_t)w.tcap * N + 1, sizeof *w.tsh);
  w.tshg = calloc((size_t)w.tcap * P * N + 1, sizeof *w.tshg);
  w.tgov = malloc((size_t)w.tcap * P * sizeof *w.tgov);
  w.tz = malloc((size_t)w.tcap * P * sizeof *w.tz);
  c->fgrid = malloc((size_t)w.tcap * P * sizeof *c->fgrid);
  c->mode = calloc((size_t)w.tcap, sizeof *c->mode);
  if (!w.f || !w.z || !w.gov || !w.used || !w.sh || !w.tsh || !w.tshg || !w.tgov || !w.tz || !c->fgrid ||
      !c->mode) {
    rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
    goto out;
  }
  for (size_t i = 0; i < (size_t)w.tcap * P; i++) {
    c->fgrid[i] = NAN;
    w.tgov[i] = -1;
    w.tz[i] = NAN;
  }
  for (int i = 0; i < P && !rc; i++) rc = law_track(&w, i, err);
  if (rc) goto out;
  law_modes(&w);
  judge_damping(c);
  assign_colors(c);
  rc = dt_campbell_points(c, err);
  for (int p = 0; !rc && p < c->npoint; p++) rc = law_refine(&w, &c->pt[p], err);
  if (!rc) {
    int k = 0;
    for (int p = 0; p < c->npoint; p++)
      if (c->pt[p].mode >= 0) c->pt[k++] = c->pt[p];
    c->npoint = k;
    qsort(c->pt, (size_t)c->npoint, sizeof *c->pt, cmp_point);
  }
out:
  free(w.f);
  free(w.z);
  free(w.gov);
  free(w.used);
  free(w.sh);
  free(w.tsh);
  free(w.tshg);
  free(w.tgov);
  free(w.tz);
  return rc;
}

int dt_campbell(const dtModel *m, const dtCampbellOptions *o, dtCampbell *c, dtError *err) {
  memset(c, 0, sizeof *c);
  if (!o) return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "campbell: no options");
  if (!(isfinite(o->rpm0) && isfinite(o->rpm1) && o->rpm0 >= 0 && o->rpm1 > o->rpm0))
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL,
                        "campbell: the speed range must be 0 <= rpm0 < rpm1, got %g:%g", o->rpm0, o->rpm1);
  for (int k = 0; k < o->norders; k++)
    if (!(isfinite(o->orders[k]) && o->orders[k] > 0))
      return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "campbell: order %d is %g; orders must be > 0",
                          k + 1, o->orders[k]);
  if (o->points < 0 || o->points > 100000)
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL,
                        "campbell: points must be between 2 and 100000, got %d", o->points);
  double ls = o->load_scale != 0 ? o->load_scale : 1.0;
  if (!isfinite(ls))
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "campbell: load scale must be finite");
  int shaft = o->shaft >= 0 ? o->shaft : m->init_at;
  if (shaft < 0 || shaft >= m->ninertia) shaft = 0;
  snprintf(c->shaft, sizeof c->shaft, "%s", m->inertia[shaft].name);
  c->rpm0 = o->rpm0;
  c->rpm1 = o->rpm1;
  c->load_scale = ls;
  c->points = o->points >= 2 ? o->points : 61;
  if (!isfinite(o->load_exp) || !isfinite(o->rpm_ref) || o->rpm_ref < 0)
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL,
                        "campbell: the load law needs a finite exponent and a reference speed > 0");
  c->load_exp = o->load_exp;
  c->rpm_ref = o->rpm_ref > 0 ? o->rpm_ref : o->rpm1;
  if (!(o->max_zeta >= 0) || !isfinite(o->max_zeta))
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL,
                        "campbell: the damping limit (--max-zeta) must be > 0, got %g", o->max_zeta);
  c->max_zeta = o->max_zeta > 0 ? o->max_zeta : 0.3;
  int rc = build_orders(m, o, shaft, c, err);
  if (rc) return rc;
  if (c->norder == 0)
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL,
                        "campbell: no excitation orders (give orders; the model has no gear mesh "
                        "with teeth_from%s)",
                        o->mesh_orders ? "" : ", and mesh orders are off");

  if (c->load_exp != 0.0) {
    rc = campbell_law(m, c, err);
    if (!rc && left_out_notes(c)) rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
    return rc;
  }
  int cap = m->nbody + 1;
  double *f = malloc((size_t)cap * sizeof *f), *z = malloc((size_t)cap * sizeof *z);
  int *gov = malloc((size_t)cap * sizeof *gov);
  c->mode = calloc((size_t)cap, sizeof *c->mode);
  if (!f || !z || !gov || !c->mode) rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  int n = rc ? 0 : modes_at(m, ls, cap, f, z, gov, NULL, c->method, sizeof c->method, err);
  if (!rc && n < 0) rc = err->code ? err->code : DT_ERR_SOLVER;
  for (int k = 0; !rc && k < n; k++) {
    dtCampbellMode *q = &c->mode[c->nmode++];
    q->index = c->nmode;
    q->freq_hz = f[k];
    q->zeta = z[k];
    q->govern = gov[k];
    snprintf(q->govern_name, sizeof q->govern_name, "%s",
             q->govern >= 0 && q->govern < m->nelem ? m->elem[q->govern].name : "-");
  }
  free(f);
  free(z);
  free(gov);
  judge_damping(c);
  assign_colors(c);
  if (!rc) rc = dt_campbell_points(c, err);
  if (!rc && left_out_notes(c)) rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  return rc;
}

void dt_campbell_free(dtCampbell *c) {
  if (!c) return;
  free(c->ord);
  free(c->mode);
  free(c->pt);
  free(c->note);
  free(c->fgrid);
  memset(c, 0, sizeof *c);
}
