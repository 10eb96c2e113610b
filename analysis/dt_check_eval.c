/* dtsim: the value of every check kind from a simulation's rows (or the
 * modes of a model), then its verdict and margin (see dt_check.h). */
#include "dt_check.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../models/dt_model_api.h"
#include "dt_campbell.h"
#include "dt_rainflow.h"

static const char *const kind_names[] = {"?",
                                         "signal",
                                         "min_teeth_in_contact",
                                         "no_separation",
                                         "max_tooth_torque",
                                         "max_separation_fraction",
                                         "max_impacts_per_s",
                                         "mode_margin",
                                         "fatigue",
                                         "rigid_ok_within"};

const char *dt_check_kind_name(int kind) {
  return kind >= DT_CK_SIGNAL && kind <= DT_CK_ASSUME ? kind_names[kind] : "?";
}

const char *dt_check_status_name(int status) {
  switch (status) {
    case DT_CK_PASS: return "pass";
    case DT_CK_FAIL: return "FAIL";
    case DT_CK_ERROR: return "ERROR";
    default: return "-";
  }
}

void dt_checks_count(const dtChecks *c, int *pass, int *fail, int *error) {
  int p = 0, f = 0, e = 0;
  for (int i = 0; i < c->nres; i++) {
    p += c->res[i].status == DT_CK_PASS;
    f += c->res[i].status == DT_CK_FAIL;
    e += c->res[i].status == DT_CK_ERROR;
  }
  if (pass) *pass = p;
  if (fail) *fail = f;
  if (error) *error = e;
}

/* What a check measures, for the table: "shaft_torque abs_max", "sp1 teeth". */
void dt_check_label(const dtCheck *k, char *buf, size_t n) {
  switch (k->kind) {
    case DT_CK_SIGNAL: snprintf(buf, n, "%s %s", k->signal, dt_stat_name(k->stat)); break;
    case DT_CK_FATIGUE: snprintf(buf, n, "%s damage", k->signal); break;
    case DT_CK_MODES: snprintf(buf, n, "mode margin"); break;
    case DT_CK_ASSUME: snprintf(buf, n, "%s rigid vs compliant", k->elem_name); break;
    default: snprintf(buf, n, "%s %s", k->elem_name, dt_check_kind_name(k->kind)); break;
  }
}

const char *dt_check_unit(const dtCheck *k) { return k->unit && strcmp(k->unit, "1") != 0 ? k->unit : ""; }
const char *dt_check_unit_sep(const dtCheck *k) { return dt_check_unit(k)[0] ? " " : ""; }

static int column(const dtModel *m, const char *name) {
  for (int s = 0; s < m->nsensor; s++)
    if (strcmp(m->sensor[s].name, name) == 0) return 1 + s;
  return -1;
}

static int elem_column(const dtModel *m, const char *elem, const char *what) {
  char n[300];
  snprintf(n, sizeof n, "__check_%s_%s", elem, what);
  return column(m, n);
}

/* Teeth / flank contact statistics over rows [i0, i1). */
static double contact_value(const dtCheck *k, const double *v, int ncol, int cc, int ct, long i0, long i1) {
  double best = k->kind == DT_CK_TEETH_MIN || k->kind == DT_CK_NO_SEP ? INFINITY : 0;
  long apart = 0, impacts = 0;
  for (long i = i0; i < i1; i++) {
    const double *row = v + (size_t)i * (size_t)ncol;
    double n = row[cc];
    switch (k->kind) {
      case DT_CK_TEETH_MIN:
      case DT_CK_NO_SEP: best = fmin(best, n); break;
      case DT_CK_TOOTH_TORQUE:
        if (n > 0.5) best = fmax(best, fabs(row[ct]) / n);
        break;
      default:
        apart += n < 0.5;
        /* an impact: the flanks meet again after being apart */
        impacts += i > i0 && n >= 0.5 && v[(size_t)(i - 1) * (size_t)ncol + (size_t)cc] < 0.5;
    }
  }
  double dur = v[(size_t)(i1 - 1) * (size_t)ncol] - v[(size_t)i0 * (size_t)ncol];
  if (k->kind == DT_CK_SEPARATION) return (double)apart / (double)(i1 - i0);
  if (k->kind == DT_CK_IMPACTS) return dur > 0 ? (double)impacts / dur : NAN;
  return best;
}

static double fatigue_value(const dtCheck *k, const double *v, int ncol, int col, long i0, long i1,
                            dtError *err) {
  dtRfCycle *cyc = NULL;
  long n = 0;
  if (dt_rainflow(v + (size_t)i0 * (size_t)ncol + (size_t)col, i1 - i0, ncol, &cyc, &n, err)) return NAN;
  double d = dt_miner_damage(cyc, n, k->m, k->N_ref, k->S_ref, k->amplitude);
  free(cyc);
  /* the window stands for `hours` of operation */
  double dur = v[(size_t)(i1 - 1) * (size_t)ncol] - v[(size_t)i0 * (size_t)ncol];
  if (k->hours > 0) d = dur > 0 ? d * k->hours * 3600.0 / dur : NAN;
  return d;
}

int dt_check_reduce(const dtChecks *c, int unit, const dtModel *m, const double *v, long nrow, int ncol,
                    dtCkResult *res) {
  const dtCkUnit *un = &c->unit[unit];
  for (int i = 0; i < c->nres; i++) {
    dtCkResult *r = &res[i];
    const dtCheck *k = &c->ck[r->check];
    if (r->lcase != un->lcase || k->kind == DT_CK_MODES) continue;
    int role = un->rigid < 0 ? 0 : (k->kind == DT_CK_ASSUME && un->rigid == k->elem) ? 1 : -1;
    if (role < 0 || (role == 0 && un->rigid >= 0)) continue;
    long i0, i1;
    if (dt_window_rows(v, nrow, ncol, k->t0, k->t1, &i0, &i1) < 2) {
      if (role == 1) continue; /* the compliant unit says so (one writer per result) */
      r->status = DT_CK_ERROR;
      snprintf(r->msg, sizeof r->msg, "the window [%g, %g] s holds fewer than 2 output rows", k->t0, k->t1);
      continue;
    }
    if (k->kind == DT_CK_ASSUME) {
      for (int s = 0; s < k->nsig; s++) {
        int col = column(m, k->sigs[s]);
        r->aux[role * k->nsig + s] = col > 0 ? dt_stat_rows(v, ncol, col, i0, i1, k->stat) : NAN;
      }
      continue;
    }
    if (k->kind == DT_CK_SIGNAL || k->kind == DT_CK_FATIGUE) {
      int col = column(m, k->signal);
      if (col < 0) {
        r->status = DT_CK_ERROR;
        snprintf(r->msg, sizeof r->msg, "load case '%s' has no sensor '%s'", c->lc[r->lcase].name, k->signal);
        continue;
      }
      dtError err;
      dt_error_clear(&err);
      r->value = k->kind == DT_CK_SIGNAL ? dt_stat_rows(v, ncol, col, i0, i1, k->stat)
                                         : fatigue_value(k, v, ncol, col, i0, i1, &err);
      if (err.code) {
        r->status = DT_CK_ERROR;
        snprintf(r->msg, sizeof r->msg, "%s", err.msg);
      }
      continue;
    }
    int cc = elem_column(m, k->elem_name, "contact"), ct = elem_column(m, k->elem_name, "torque");
    if (cc < 0 || ct < 0) {
      r->status = DT_CK_ERROR;
      snprintf(r->msg, sizeof r->msg, "no contact sensor of '%s' in the compiled model", k->elem_name);
      continue;
    }
    r->value = contact_value(k, v, ncol, cc, ct, i0, i1);
  }
  return 0;
}

/* Relative distance of frequency f from the order line q*rpm/60 over
 * [rpm0, rpm1] (0 when the line passes through f). */
static double line_margin(double f, double q, double rpm0, double rpm1, double *at_rpm) {
  double lo = q * rpm0 / 60.0, hi = q * rpm1 / 60.0;
  if (f >= lo && f <= hi) {
    *at_rpm = 60.0 * f / q;
    return 0;
  }
  if (f < lo) {
    *at_rpm = rpm0;
    return (lo - f) / lo;
  }
  *at_rpm = rpm1;
  return (f - hi) / hi;
}

int dt_check_modes(const dtCheck *k, const dtModel *m, dtCkResult *r) {
  dtCampbellOptions o = {.orders = k->orders,
                         .norders = k->norders,
                         .rpm0 = k->rpm0,
                         .rpm1 = k->rpm1,
                         .shaft = k->shaft[0] ? dt_model_inertia(m, k->shaft) : -1,
                         .mesh_orders = k->mesh_orders,
                         .load_scale = k->load_scale,
                         .load_exp = k->load_exp,
                         .rpm_ref = k->rpm_ref,
                         .max_zeta = k->max_zeta};
  dtCampbell cb;
  memset(&cb, 0, sizeof cb);
  dtError err;
  dt_error_clear(&err);
  if (dt_campbell(m, &o, &cb, &err)) {
    char buf[1100];
    r->status = DT_CK_ERROR;
    snprintf(r->msg, sizeof r->msg, "modes: %s", dt_error_format(&err, buf, sizeof buf));
    dt_campbell_free(&cb);
    return err.code;
  }
  double best = INFINITY, best_rpm = NAN, best_f = NAN;
  int bm = -1, bo = -1;
  int judged = 0;
  for (int i = 0; i < cb.nmode; i++) {
    /* as campbell: a mode too damped to resonate (zeta >= max_zeta, or
     * overdamped) has no interference points, and no margin either */
    if (cb.mode[i].left_out) continue;
    judged++;
    for (int q = 0; q < cb.norder; q++) {
      double oq = cb.ord[q].order;
      if (!cb.fgrid) {
        double at, g = line_margin(cb.mode[i].freq_hz, oq, cb.rpm0, cb.rpm1, &at);
        if (g < best) best = g, best_rpm = at, best_f = cb.mode[i].freq_hz, bm = i, bo = q;
        continue;
      }
      /* a load law bends the mode lines: their distance at every grid speed */
      for (int p = 0; p < cb.points; p++) {
        double rpm = cb.rpm0 + (cb.rpm1 - cb.rpm0) * p / (cb.points - 1);
        double f = cb.fgrid[(size_t)i * (size_t)cb.points + (size_t)p], fo = oq * rpm / 60.0;
        if (!isfinite(f) || !(fo > 0)) continue;
        double g = fabs(f - fo) / fo;
        if (g < best) best = g, best_rpm = rpm, best_f = f, bm = i, bo = q;
      }
    }
  }
  if (cb.npoint > 0) { /* crossings: a margin of 0, the lowest speed named first */
    const dtCampbellPoint *p = &cb.pt[0];
    best = 0, best_rpm = p->rpm, best_f = p->freq_hz, bm = p->mode, bo = p->order;
  }
  r->value = best;
  if (bm >= 0)
    snprintf(r->msg, sizeof r->msg, "mode %d (%.4g Hz%s%s) is %.3g %% from order %s at %.0f rpm",
             cb.mode[bm].index, best_f, cb.mode[bm].govern_name[0] ? ", governed by " : "",
             cb.mode[bm].govern_name, 100 * best, cb.ord[bo].label, best_rpm);
  else if (cb.nmode > judged)
    snprintf(r->msg, sizeof r->msg, "no elastic mode with a damping ratio below max_zeta = %g (%d left out)",
             cb.max_zeta, cb.nmode - judged);
  else
    snprintf(r->msg, sizeof r->msg, "no elastic mode");
  for (int p = 1; p < cb.npoint && p < 6; p++) {
    char more[200];
    snprintf(more, sizeof more, "%s mode %d x order %s at %.0f rpm", p == 1 ? "; also" : ",",
             cb.mode[cb.pt[p].mode].index, cb.ord[cb.pt[p].order].label, cb.pt[p].rpm);
    strncat(r->msg, more, sizeof r->msg - strlen(r->msg) - 1);
  }
  if (bm < 0) r->value = INFINITY;
  dt_campbell_free(&cb);
  return 0;
}

void dt_check_finish(const dtChecks *c, dtCkResult *r) {
  const dtCheck *k = &c->ck[r->check];
  if (r->status == DT_CK_ERROR) return;
  if (k->kind == DT_CK_ASSUME) {
    /* the largest relative difference of rigid against compliant */
    double worst = -1;
    int ws = 0;
    for (int s = 0; s < k->nsig; s++) {
      double a = r->aux[s], b = r->aux[k->nsig + s];
      double d = fabs(b - a) / fmax(fabs(a), 1e-300);
      if (!(d <= worst)) worst = d, ws = s;
    }
    r->value = worst;
    snprintf(r->msg, sizeof r->msg, "%s %s: compliant %.6g, rigid %.6g (%s made rigid)", k->sigs[ws],
             dt_stat_name(k->stat), r->aux[ws], r->aux[k->nsig + ws], k->elem_name);
  }
  if (k->sense == DT_CK_NOLIMIT) {
    r->status = isfinite(r->value) ? DT_CK_INFO : DT_CK_ERROR;
    r->margin = NAN;
    if (r->status == DT_CK_ERROR && !r->msg[0]) snprintf(r->msg, sizeof r->msg, "no value (empty window?)");
    return;
  }
  double scale = fabs(r->limit) > 0 ? fabs(r->limit) : 1.0;
  if (isnan(r->value)) {
    r->status = DT_CK_ERROR;
    if (!r->msg[0]) snprintf(r->msg, sizeof r->msg, "no value");
    return;
  }
  r->margin = k->sense == DT_CK_BELOW ? (r->limit - r->value) / scale : (r->value - r->limit) / scale;
  if (isinf(r->value)) r->margin = k->sense == DT_CK_BELOW ? -INFINITY : INFINITY;
  r->status = r->margin >= 0 ? DT_CK_PASS : DT_CK_FAIL;
  char detail[sizeof r->msg], lab[300];
  snprintf(detail, sizeof detail, "%s", r->msg);
  dt_check_label(k, lab, sizeof lab);
  if (r->status == DT_CK_FAIL)
    snprintf(r->msg, sizeof r->msg, "%s = %.6g%s%s, limit %s %.6g, margin %.3g %%%s%.600s", lab, r->value,
             dt_check_unit_sep(k), dt_check_unit(k), k->sense == DT_CK_BELOW ? "<=" : ">=", r->limit,
             100 * r->margin, detail[0] ? ": " : "", detail);
}
