/* dtsim: lossy gears in the solver (the law: elements/lossy_gear.c).
 *
 * A lossy gear is a rigid ratio (its two inertias are one body) with a loss
 * torque tau_loss acting as -tau_loss on `from`.  Rolling, tau_loss =
 * c1 tau_a + c0 with c1, c0 given by the direction of motion, the driving
 * side (quadrant, a discrete mode switched where tau_eta crosses zero) and
 * the loss table at |w_from|; tau_a = T/ratio + tau_loss is itself a
 * constraint torque.  Everything is linear in the loss torques: with h_k the
 * functional that gives gear k's tau_a from the inertia torques when no loss
 * acts (tau_a0_k = sum_i h_ki tau_i; built from the link tree by unit torques
 * whenever the modes change), tau_a_k = tau_a0_k - sum_j h_k(from_j) L_j + L_k,
 * and L = c1 .* tau_a + c0 is a small dense system (one row per rolling gear).
 * Stuck, both inertias are held against ground; the link tree gives the
 * torques on `from` and `to`, hence tau_a and the holding tau_loss, which must
 * stay between the limits of the element's law (root function). */
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "dt_lossy.h"

typedef struct {
  double e1, e2, b1, b2, ba;      /* eta_mf1, eta_mf2, tau_bf1, tau_bf2, tau_bf_a */
  double de1, de2, db1, db2, dba; /* slopes in |w| */
} LV;

static void lv_eval(const dtElem *el, double w, LV *v) {
  double x[4], dx[4];
  el->type->loss(el, w, x, dx);
  v->e1 = x[0];
  v->e2 = x[1];
  v->b1 = x[2];
  v->b2 = x[3];
  v->de1 = dx[0];
  v->de2 = dx[1];
  v->db1 = dx[2];
  v->db2 = dx[3];
  if (fabs(v->e1 - 1.0) <= DBL_EPSILON && fabs(v->e2 - 1.0) <= DBL_EPSILON) {
    v->ba = 0.5 * v->b1;
    v->dba = 0.5 * v->db1;
  } else {
    double den = v->e1 - 1.0 / v->e2, dden = v->de1 + v->de2 / (v->e2 * v->e2);
    v->ba = (v->b1 - v->b2) / den;
    v->dba = ((v->db1 - v->db2) * den - (v->b1 - v->b2) * dden) / (den * den);
  }
}

/* tau_loss = c1 tau_a + c0 rolling in direction dir with driving side q. */
static void coef(const LV *v, int dir, int q, double *c1, double *c0, double *dc1, double *dc0) {
  int from_drives = (dir > 0) == (q > 0);
  if (from_drives) {
    *c1 = 1.0 - v->e1;
    *dc1 = -v->de1;
    *c0 = dir * v->b1;
    *dc0 = dir * v->db1;
  } else {
    *c1 = 1.0 - 1.0 / v->e2;
    *dc1 = v->de2 / (v->e2 * v->e2);
    *c0 = dir * v->b2;
    *dc0 = dir * v->db2;
  }
}

void dt_lg_prepare(const dtModel *m, dtData *d) {
  int N = m->ninertia;
  d->nlr = 0;
  for (int s = 0; s < m->nss; s++) {
    int e = m->ss_elem[s];
    if (m->elem[e].lossy && (d->ssmode[s] == DT_SS_FORWARD || d->ssmode[s] == DT_SS_BACKWARD))
      d->lgr[d->nlr++] = e;
  }
  int n = d->nlr;
  if (n == 0) return;
  memset(d->lgh, 0, (size_t)n * (size_t)N * sizeof *d->lgh);
  /* unit torques on the inertias of the gears' pattern components */
  int *mark = d->tseen, *set = d->lgset, nset = 0;
  for (int i = 0; i < N; i++) mark[i] = 0;
  for (int k = 0; k < n; k++) {
    int c = m->bcomp[m->inertia[m->elem[d->lgr[k]].node[0]].body];
    for (int p = m->pc_ptr[c]; p < m->pc_ptr[c + 1]; p++)
      if (!mark[m->pc_in[p]]) {
        mark[m->pc_in[p]] = 1;
        set[nset++] = m->pc_in[p];
      }
  }
  for (int q = 0; q < nset; q++) {
    int i = set[q];
    memset(d->tau, 0, (size_t)N * sizeof *d->tau);
    d->tau[i] = 1.0;
    dt_eval_F(m, d);
    dt_eval_accel(m, d);
    dt_eval_links(m, d);
    for (int k = 0; k < n; k++) {
      int e = d->lgr[k];
      d->lgh[(size_t)k * N + i] = d->linkT[e] / m->elem[e].ratio;
    }
  }
  for (int k = 0; k < n; k++) {
    d->lghn[k] = 0;
    for (int i = 0; i < N; i++)
      if (d->lgh[(size_t)k * N + i] != 0.0) d->lghi[(size_t)k * N + d->lghn[k]++] = i;
  }
}

void dt_lg_apply(const dtModel *m, dtData *d, const double *y) {
  int n = d->nlr, N = m->ninertia;
  double *A = d->lgA, *W = d->lgW, *b = d->lgb, *ta0 = d->lgx;
  for (int k = 0; k < n; k++) {
    int e = d->lgr[k], s = d->ss_of[e];
    const dtElem *el = &m->elem[e];
    const dtInertia *fi = &m->inertia[el->node[0]];
    double w = fi->s * y[2 * fi->body + 1];
    LV v;
    lv_eval(el, fabs(w), &v);
    int dir = d->ssmode[s], q = d->lgq[s] ? d->lgq[s] : 1;
    double c1, c0, dc1, dc0;
    coef(&v, dir, q, &c1, &c0, &dc1, &dc0);
    d->lgc1[k] = c1;
    d->lgdc[2 * (size_t)k] = dc1;
    d->lgdc[2 * (size_t)k + 1] = dc0;
    double t0 = 0;
    const double *h = d->lgh + (size_t)k * N;
    const int *hi = d->lghi + (size_t)k * N;
    for (int j = 0; j < d->lghn[k]; j++) t0 += h[hi[j]] * d->tau[hi[j]];
    ta0[k] = t0;
    b[k] = c1 * t0 + c0;
  }
  /* A = I - diag(c1) R,  R_kj = delta_kj - h_k(from_j) */
  for (int k = 0; k < n; k++)
    for (int j = 0; j < n; j++) {
      double R = (k == j) - d->lgh[(size_t)k * N + m->elem[d->lgr[j]].node[0]];
      A[k * n + j] = (k == j) - d->lgc1[k] * R;
    }
  double *L = d->lgrow; /* n values (the rows are only needed by dt_lg_jac afterwards) */
  if (n == 1) {
    W[0] = 1.0 / A[0];
    L[0] = b[0] * W[0];
  } else {
    dt_small_inverse(n, A, W);
    for (int k = 0; k < n; k++) {
      double v = 0;
      for (int j = 0; j < n; j++) v += W[k * n + j] * b[j];
      L[k] = v;
    }
  }
  for (int k = 0; k < n; k++) {
    int e = d->lgr[k];
    double ta = ta0[k] + L[k];
    for (int j = 0; j < n; j++) ta -= d->lgh[(size_t)k * N + m->elem[d->lgr[j]].node[0]] * L[j];
    d->lgL[e] = L[k];
    d->lgta[e] = ta;
  }
  for (int k = 0; k < n; k++) {
    const dtElem *el = &m->elem[d->lgr[k]];
    const dtInertia *fi = &m->inertia[el->node[0]];
    d->tau[el->node[0]] -= d->lgL[d->lgr[k]];
    d->F[fi->body] -= fi->s * d->lgL[d->lgr[k]];
  }
  dt_eval_accel(m, d);
}

/* hv d tau_i / dy of a framed element (its support takes -(Q_from + Q_to))
 * into the row scratch rk of Jacobian row `row`. */
static void framed_row(const dtModel *m, const dtElem *oe, const dtElemOut *o, int i, double hv, int row, int base,
                       double *rk) {
  double rc[2] = {oe->node[0] == i, oe->node[1] == i};
  if (oe->support == i) rc[0] = rc[1] = -1.0;
  int tb[2][2 * DT_MAXTERM], np[2];
  double ts[2][2 * DT_MAXTERM];
  for (int j = 0; j < 2; j++) np[j] = dt_elem_port_terms(m, oe, j, tb[j], ts[j]);
  for (int c = 0; c < 4; c++) {
    double v = hv * (rc[0] * o->dQ[0][c] + rc[1] * o->dQ[1][c]);
    if (v == 0.0) continue;
    for (int k = 0; k < np[c % 2]; k++) {
      int sl = dt_find_slot(m, row, 2 * tb[c % 2][k] + (c >= 2));
      if (sl >= 0) rk[sl - base] += v * ts[c % 2][k];
    }
  }
}

void dt_lg_jac(const dtModel *m, dtData *d, const double *y, double *vals) {
  int n = d->nlr, N = m->ninertia;
  size_t R = d->rowmax;
  double *rows = d->lgrow + n; /* after the n loss torques */
  for (int k = 0; k < n; k++) {
    int e = d->lgr[k], s = d->ss_of[e];
    const dtElem *el = &m->elem[e];
    const dtInertia *fi = &m->inertia[el->node[0]];
    int row = 2 * fi->body + 1, base = m->rowptr[row], len = m->rowptr[row + 1] - base;
    double *rk = rows + (size_t)k * R;
    memset(rk, 0, (size_t)len * sizeof *rk);
    /* c1 * d tau_a0 / dy */
    const double *h = d->lgh + (size_t)k * N;
    const int *hi = d->lghi + (size_t)k * N;
    for (int j = 0; j < d->lghn[k]; j++) {
      int i = hi[j];
      double hv = d->lgc1[k] * h[i];
      for (int q = m->inc_ptr[i]; q < m->inc_ptr[i + 1]; q++) {
        int ee = m->inc_elem[q];
        const dtElem *oe = &m->elem[ee];
        if (oe->rigid) continue;
        if (dt_elem_framed(oe)) {
          framed_row(m, oe, &d->eo[ee], i, hv, row, base, rk);
          continue;
        }
        int r = oe->node[0] == i ? 0 : 1;
        const dtElemOut *o = &d->eo[ee];
        for (int c = 0; c < 4; c++) {
          int nd = oe->node[c % 2];
          if (nd < 0 || o->dQ[r][c] == 0.0) continue;
          const dtInertia *ic = &m->inertia[nd];
          for (int t = 0; t < ic->nt; t++) {
            int sl = dt_find_slot(m, row, 2 * ic->tb[t] + (c >= 2));
            if (sl >= 0) rk[sl - base] += hv * o->dQ[r][c] * ic->ts[t];
          }
        }
      }
    }
    /* the table's slope in |w_from| */
    double w = fi->s * y[2 * fi->body + 1];
    double sg = w > 0 ? 1.0 : w < 0 ? -1.0 : (double)d->ssmode[s];
    double g = (d->lgdc[2 * (size_t)k] * d->lgta[e] + d->lgdc[2 * (size_t)k + 1]) * sg * fi->s;
    if (g != 0.0) rk[m->diag[row] - base] += g;
  }
  /* dL = A^-1 rows (A is block diagonal over pattern components) */
  for (int k = 0; k < n; k++) {
    const dtElem *el = &m->elem[d->lgr[k]];
    const dtInertia *fi = &m->inertia[el->node[0]];
    int row = 2 * fi->body + 1, base = m->rowptr[row], len = m->rowptr[row + 1] - base;
    double *out = vals + base;
    for (int j = 0; j < n; j++) {
      double a = d->lgW[k * n + j];
      const dtInertia *fj = &m->inertia[m->elem[d->lgr[j]].node[0]];
      if (a == 0.0 || m->bcomp[fj->body] != m->bcomp[fi->body]) continue;
      const double *rj = rows + (size_t)j * R;
      for (int q = 0; q < len; q++) out[q] -= fi->s * a * rj[q];
    }
  }
}

void dt_lg_stuck(const dtModel *m, const dtData *d, int e, double *L, double *Lmax, double *Lmin) {
  const dtElem *el = &m->elem[e];
  double ta = -d->lgQa[e], T = d->linkT[e];
  LV v;
  lv_eval(el, 0.0, &v);
  *L = ta - T / el->ratio;
  *Lmax = ta - v.ba > 0 ? (1.0 - v.e1) * ta + v.b1 : (1.0 - 1.0 / v.e2) * ta + v.b2;
  *Lmin = ta + v.ba > 0 ? (1.0 - 1.0 / v.e2) * ta - v.b2 : (1.0 - v.e1) * ta - v.b1;
}

double dt_lg_tau_eta(const dtModel *m, const dtData *d, int e, const double *y, double *eps) {
  const dtElem *el = &m->elem[e];
  const dtInertia *fi = &m->inertia[el->node[0]];
  LV v;
  lv_eval(el, fabs(fi->s * y[2 * fi->body + 1]), &v);
  int dir = d->ssmode[d->ss_of[e]];
  double ta = d->lgta[e];
  *eps = 1e-10 * (fabs(ta) + fabs(v.ba) + v.b1 + v.b2) + 1e-12;
  return ta - dir * v.ba;
}

void dt_lg_roots(const dtModel *m, const dtData *d, int e, const double *y, double *g) {
  int s = d->ss_of[e];
  int mode = d->ssmode[s];
  if (mode == DT_SS_STUCK) {
    if (d->redundant[s]) {
      g[0] = 1.0;
      g[1] = 1.0;
      return;
    }
    double L, Lmax, Lmin;
    dt_lg_stuck(m, d, e, &L, &Lmax, &Lmin);
    double a = Lmax - L + 1e-9 * fabs(Lmax), b = L - Lmin + 1e-9 * fabs(Lmin);
    g[0] = a < b ? a : b;
    if (g[0] == 0.0) g[0] = -1e-300;
    g[1] = 1.0;
    return;
  }
  g[0] = mode * dt_ss_wrel(m, &m->elem[e], y);
  double eps, te = dt_lg_tau_eta(m, d, e, y, &eps);
  int q = d->lgq[s] ? d->lgq[s] : 1;
  g[1] = te + q * eps;
}
