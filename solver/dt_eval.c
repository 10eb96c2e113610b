/* dtsim: evaluation of the network at a state: element torques through the
 * element table, body accelerations (stuck clusters move as one), torques of
 * rigid and stuck elements from the tree of links, the analytic Jacobian in
 * the model's CSR pattern, and sensor values. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "dt_internal.h"

void dt_elem_kin(const dtModel *m, const dtElem *el, double t, const double *y, dtKin *k) {
  k->t = t;
  for (int j = 0; j < 2; j++) {
    int i = el->node[j];
    if (i < 0) {
      k->th[j] = k->w[j] = 0.0;
    } else {
      const dtInertia *in = &m->inertia[i];
      k->th[j] = in->s * y[2 * in->body];
      k->w[j] = in->s * y[2 * in->body + 1];
    }
  }
}

double dt_ss_wrel(const dtModel *m, const dtElem *el, const double *y) {
  dtKin k;
  dt_elem_kin(m, el, 0.0, y, &k);
  return k.w[0] - k.w[1];
}

/* Torque of a slipping stick-slip element and dT/dw_rel. */
static double ss_torque(const dtElem *el, int mode, double t, double wrel, double *dTdw) {
  double ts = 0, dts = 0, f = 0, b = 0;
  *dTdw = 0;
  if (mode != DT_SS_FORWARD && mode != DT_SS_BACKWARD) return 0.0;
  el->type->friction(el, t, wrel, &ts, &dts, &f, &b);
  *dTdw = dts; /* d(mode*t_slip(|w|))/dw = t_slip'(|w|) when mode = sign(w) */
  return mode * ts;
}

static int eval_forces(const dtModel *m, dtData *d, double t, const double *y) {
  memset(d->tau, 0, (size_t)m->ninertia * sizeof *d->tau);
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    dtElemOut *o = &d->eo[e];
    if (el->rigid) continue;
    dtKin k;
    dt_elem_kin(m, el, t, y, &k);
    if (el->stickslip) {
      int mode = d->ssmode[d->ss_of[e]];
      double dT, T = ss_torque(el, mode, t, k.w[0] - k.w[1], &dT);
      memset(o, 0, sizeof *o);
      o->Q[0] = -T;
      o->Q[1] = T;
      o->dQ[0][2] = -dT; o->dQ[0][3] = dT;
      o->dQ[1][2] = dT;  o->dQ[1][3] = -dT;
      o->torque = T;
      o->rel = k.th[0] - k.th[1];
    } else {
      int rc = el->type->eval(el, &k, d->ms + m->ms_off[e], o);
      if (rc) return rc;
    }
    if (el->node[0] >= 0) d->tau[el->node[0]] += o->Q[0];
    if (el->node[1] >= 0) d->tau[el->node[1]] += o->Q[1];
  }
  for (int l = 0; l < m->nload; l++) d->tau[m->load[l].inertia] += dt_signal_eval(&m->load[l].torque, t);
  memset(d->F, 0, (size_t)m->nbody * sizeof *d->F);
  for (int i = 0; i < m->ninertia; i++) d->F[m->inertia[i].body] += m->inertia[i].s * d->tau[i];
  return 0;
}

static void accelerations(const dtModel *m, dtData *d) {
  for (int b = 0; b < m->nbody; b++)
    if (d->clus[b] < 0) d->alpha[b] = d->F[b] / m->body[b].J;
  for (int c = 0; c < d->nclus; c++) {
    double num = 0;
    for (int k = d->cptr[c]; k < d->cptr[c + 1]; k++) num += d->cf[d->cmem[k]] * d->F[d->cmem[k]];
    double ac = d->cground[c] ? 0.0 : num / d->cJ[c];
    for (int k = d->cptr[c]; k < d->cptr[c + 1]; k++) d->alpha[d->cmem[k]] = d->cf[d->cmem[k]] * ac;
  }
}

/* A link: a rigid element, or a stuck stick-slip element that closes no loop. */
static int is_link(const dtModel *m, const dtData *d, int e) {
  const dtElem *el = &m->elem[e];
  if (el->rigid) return 1;
  if (el->stickslip) {
    int s = d->ss_of[e];
    return d->ssmode[s] == DT_SS_STUCK && !d->redundant[s];
  }
  return 0;
}

/* Torques in the links: cut the tree at each link; the sum of J*alpha - tau
 * over the part beyond it is what the link transmits. */
static void link_torques(const dtModel *m, dtData *d) {
  int N = m->ninertia, nord = 0;
  for (int e = 0; e < m->nelem; e++) d->linkT[e] = 0.0;
  for (int i = 0; i < N; i++) {
    d->tseen[i] = 0;
    d->tpar[i] = -1;
    const dtInertia *in = &m->inertia[i];
    d->tres[i] = in->J * in->s * d->alpha[in->body] - d->tau[i];
  }
  /* roots: inertias linked to ground first, then any unvisited linked inertia */
  for (int pass = 0; pass < 2; pass++) {
    for (int i = 0; i < N; i++) {
      if (d->tseen[i]) continue;
      int root = 0;
      for (int k = m->inc_ptr[i]; k < m->inc_ptr[i + 1]; k++) {
        int e = m->inc_elem[k];
        if (!is_link(m, d, e)) continue;
        const dtElem *el = &m->elem[e];
        if (pass == 0 && (el->node[0] < 0 || el->node[1] < 0)) { root = 1; d->tpar[i] = e; }
        if (pass == 1) root = 1;
      }
      if (!root) continue;
      /* BFS from i */
      int head = nord;
      d->tseen[i] = 1;
      d->tord[nord++] = i;
      while (head < nord) {
        int u = d->tord[head++];
        for (int k = m->inc_ptr[u]; k < m->inc_ptr[u + 1]; k++) {
          int e = m->inc_elem[k];
          if (!is_link(m, d, e) || e == d->tpar[u]) continue;
          const dtElem *el = &m->elem[e];
          int v = el->node[0] == u ? el->node[1] : el->node[0];
          if (v < 0 || d->tseen[v]) continue;
          d->tseen[v] = 1;
          d->tpar[v] = e;
          d->tord[nord++] = v;
        }
      }
    }
  }
  for (int k = nord - 1; k >= 0; k--) {
    int c = d->tord[k], e = d->tpar[c];
    if (e < 0) continue;
    const dtElem *el = &m->elem[e];
    double r = el->rigid ? el->ratio : 1.0, X = d->tres[c], T;
    int p;
    if (el->node[1] == c) { /* c is `to`: torque on c is +T */
      T = X;
      p = el->node[0];
      if (p >= 0) d->tres[p] += T / r;
    } else {                /* c is `from`: torque on c is -T/r */
      T = -r * X;
      p = el->node[1];
      if (p >= 0) d->tres[p] -= T;
    }
    d->linkT[e] = T;
  }
}

int dt_eval_state(const dtModel *m, dtData *d, double t, const double *y, int links) {
  int rc = eval_forces(m, d, t, y);
  if (rc) return rc;
  accelerations(m, d);
  if (links) link_torques(m, d);
  return 0;
}

int dt_rhs_eval(const dtModel *m, dtData *d, double t, const double *y, double *ydot) {
  int rc = dt_eval_state(m, d, t, y, 0);
  if (rc) return rc;
  for (int b = 0; b < m->nbody; b++) {
    ydot[2 * b] = y[2 * b + 1];
    ydot[2 * b + 1] = d->alpha[b];
  }
  return 0;
}

int dt_jac_eval(const dtModel *m, dtData *d, double t, const double *y, double *vals) {
  int rc = eval_forces(m, d, t, y);
  if (rc) return rc;
  memset(vals, 0, (size_t)m->nnz * sizeof *vals);
  for (int b = 0; b < m->nbody; b++) vals[m->rowptr[2 * b] + 1] = 1.0; /* dq/dt = w */
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    if (el->rigid) continue;
    const dtElemOut *o = &d->eo[e];
    const int *slot = m->eslot + 8 * e;
    double s[2];
    for (int j = 0; j < 2; j++) s[j] = el->node[j] >= 0 ? m->inertia[el->node[j]].s : 0.0;
    for (int r = 0; r < 2; r++)
      for (int c = 0; c < 4; c++)
        if (slot[4 * r + c] >= 0) vals[slot[4 * r + c]] += s[r] * o->dQ[r][c] * s[c % 2];
  }
  for (int b = 0; b < m->nbody; b++) {
    if (d->clus[b] >= 0) continue;
    double inv = 1.0 / m->body[b].J;
    for (int k = m->rowptr[2 * b + 1]; k < m->rowptr[2 * b + 2]; k++) vals[k] *= inv;
  }
  /* stuck clusters: every member row = cf_b/J_c * sum_b' cf_b' * row_b' (rows
   * of one stick-slip component share one column list) */
  for (int c = 0; c < d->nclus; c++) {
    int b0 = d->cmem[d->cptr[c]];
    int len = m->rowptr[2 * b0 + 2] - m->rowptr[2 * b0 + 1];
    memset(d->rowtmp, 0, (size_t)len * sizeof *d->rowtmp);
    for (int k = d->cptr[c]; k < d->cptr[c + 1]; k++) {
      int b = d->cmem[k];
      const double *row = vals + m->rowptr[2 * b + 1];
      for (int j = 0; j < len; j++) d->rowtmp[j] += d->cf[b] * row[j];
    }
    for (int k = d->cptr[c]; k < d->cptr[c + 1]; k++) {
      int b = d->cmem[k];
      double f = d->cground[c] ? 0.0 : d->cf[b] / d->cJ[c];
      double *row = vals + m->rowptr[2 * b + 1];
      for (int j = 0; j < len; j++) row[j] = f * d->rowtmp[j];
    }
  }
  return 0;
}

int dt_sensors_eval(const dtModel *m, dtData *d, double t, const double *y, double *out) {
  int rc = dt_eval_state(m, d, t, y, 1);
  if (rc) return rc;
  for (int s = 0; s < m->nsensor; s++) {
    const dtSensor *sn = &m->sensor[s];
    double v = 0;
    if (sn->q == DT_Q_SPEED || sn->q == DT_Q_ANGLE || sn->q == DT_Q_ACCEL) {
      const dtInertia *in = &m->inertia[sn->index];
      if (sn->q == DT_Q_SPEED) v = in->s * y[2 * in->body + 1];
      else if (sn->q == DT_Q_ANGLE) v = in->s * y[2 * in->body];
      else v = in->s * d->alpha[in->body];
    } else {
      const dtElem *el = &m->elem[sn->index];
      dtKin k;
      dt_elem_kin(m, el, t, y, &k);
      int ss = el->stickslip ? d->ss_of[sn->index] : -1;
      if (el->rigid && el->type->eval) el->type->eval(el, &k, d->ms + m->ms_off[sn->index], &d->eo[sn->index]);
      switch (sn->q) {
        case DT_Q_TORQUE:
          v = (el->rigid || (ss >= 0 && d->ssmode[ss] == DT_SS_STUCK)) ? d->linkT[sn->index]
                                                                       : d->eo[sn->index].torque;
          break;
        case DT_Q_RELANGLE: v = el->stickslip || el->rigid ? k.th[0] - k.th[1] : d->eo[sn->index].rel; break;
        case DT_Q_RELSPEED: v = k.w[0] - k.w[1]; break;
        case DT_Q_CONTACT: v = d->eo[sn->index].contact; break;
        case DT_Q_MODE: v = ss >= 0 ? d->ssmode[ss] : 0; break;
        default: break;
      }
    }
    out[s] = v;
  }
  return 0;
}

double dt_kinetic_energy(const dtModel *m, const double *y) {
  double E = 0;
  for (int b = 0; b < m->nbody; b++) E += 0.5 * m->body[b].J * y[2 * b + 1] * y[2 * b + 1];
  return E;
}
