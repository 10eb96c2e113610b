/* dtsim: evaluation of the network at a state: element torques through the
 * element table, body accelerations (stuck clusters and mass-coupled bodies
 * as groups), loss torques of lossy gears, torques of rigid and stuck elements
 * from the tree of links, the analytic Jacobian in the model's CSR pattern,
 * and sensor values. */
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
      if (in->nt == 1) {
        k->th[j] = in->s * y[2 * in->body];
        k->w[j] = in->s * y[2 * in->body + 1];
      } else {
        k->th[j] = dt_in_state(in, y, 0);
        k->w[j] = dt_in_state(in, y, 1);
      }
    }
  }
}

double dt_ss_wrel(const dtModel *m, const dtElem *el, const double *y) {
  dtKin k;
  dt_elem_kin(m, el, 0.0, y, &k);
  return el->lossy ? k.w[0] : k.w[0] - k.w[1];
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

void dt_eval_F(const dtModel *m, dtData *d) {
  memset(d->F, 0, (size_t)m->nbody * sizeof *d->F);
  for (int i = 0; i < m->ninertia; i++) {
    const dtInertia *in = &m->inertia[i];
    if (in->nt == 1) {
      d->F[in->body] += in->s * d->tau[i];
    } else {
      for (int k = 0; k < in->nt; k++) d->F[in->tb[k]] += in->ts[k] * d->tau[i];
    }
  }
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
      o->dQ[0][2] = -dT;
      o->dQ[0][3] = dT;
      o->dQ[1][2] = dT;
      o->dQ[1][3] = -dT;
      o->torque = T;
      o->rel = k.th[0] - k.th[1];
    } else {
      int rc = el->type->eval(el, &k, d->ms + m->ms_off[e], o);
      if (rc) return rc;
    }
    if (el->node[0] >= 0) d->tau[el->node[0]] += o->Q[0];
    if (el->node[1] >= 0) d->tau[el->node[1]] += o->Q[1];
  }
  const dtDrive *dr = &d->drive;
  for (int l = 0; l < m->nload; l++) {
    const dtSignal *sg = &m->load[l].torque;
    d->tau[m->load[l].inertia] +=
        dr->load_scale * (dr->mean_loads ? dt_signal_mean(sg) : dt_signal_eval(sg, t));
  }
  if (dr->x_inertia >= 0 && dr->x_amp != 0.0)
    d->tau[dr->x_inertia] += dr->x_amp * cos(2.0 * M_PI * dr->x_freq * t + dr->x_phase);
  dt_eval_F(m, d);
  return 0;
}

void dt_eval_accel(const dtModel *m, dtData *d) {
  for (int b = 0; b < m->nbody; b++)
    if (d->clus[b] < 0) d->alpha[b] = d->F[b] / m->body[b].J;
  for (int c = 0; c < d->nclus; c++) {
    int nz = d->gz[c];
    const double *Mi = d->zpool + d->goff[c];
    double *Fz = d->zF, *az = d->zA;
    for (int z = 0; z < nz; z++) Fz[z] = 0;
    for (int k = d->cptr[c]; k < d->cptr[c + 1]; k++) {
      int b = d->cmem[k];
      if (d->zi[b] >= 0) Fz[d->zi[b]] += d->cf[b] * d->F[b];
    }
    for (int z = 0; z < nz; z++) {
      double v = 0;
      for (int q = 0; q < nz; q++) v += Mi[z * nz + q] * Fz[q];
      az[z] = v;
    }
    for (int k = d->cptr[c]; k < d->cptr[c + 1]; k++) {
      int b = d->cmem[k];
      d->alpha[b] = d->zi[b] >= 0 ? d->cf[b] * az[d->zi[b]] : 0.0;
    }
  }
}

/* Kind of link an element is in the current modes: 0 none, 1 two-node
 * (rigid, or a stuck friction between inertias), 2 a stuck friction to
 * ground, 3 a supported gear (three nodes), 4 a stuck lossy gear (holds
 * `from` and `to` against ground separately). */
static int link_kind(const dtModel *m, const dtData *d, int e) {
  const dtElem *el = &m->elem[e];
  if (el->stickslip) {
    int s = d->ss_of[e];
    int stuck = d->ssmode[s] == DT_SS_STUCK && !d->redundant[s];
    if (el->lossy) return stuck ? 4 : 1; /* rolling (or redundantly stuck): an ideal ratio */
    if (!stuck) return 0;
    return el->node[0] < 0 || el->node[1] < 0 ? 2 : 1;
  }
  if (el->rigid) return el->support >= 0 ? 3 : 1;
  return 0;
}

/* Torque of a link on node `nd` for transmitted torque T (on `to`). */
static double link_Q(const dtElem *el, int nd, double T) {
  double r = el->rigid ? el->ratio : 1.0;
  if (nd == el->node[1]) return T;
  if (nd == el->node[0]) return -T / r;
  return (1.0 / r - 1.0) * T; /* support */
}

/* Torques in the links: cut the tree at each link; the sum of J*alpha - tau
 * over the part beyond it is what the link transmits.  A supported gear is
 * a link with three nodes: its torque follows from one of the parts beyond
 * it (`to` if possible), the other being consistent with it. */
void dt_eval_links(const dtModel *m, dtData *d) {
  int N = m->ninertia, nord = 0;
  for (int e = 0; e < m->nelem; e++) d->linkT[e] = 0.0;
  for (int i = 0; i < N; i++) {
    d->tseen[i] = 0;
    d->tpar[i] = -1;
    const dtInertia *in = &m->inertia[i];
    d->tres[i] = in->J * dt_in_accel(in, d->alpha) - d->tau[i];
  }
  /* a redundant stuck friction to ground takes the torque on its own
   * inertia (its body is held by another link, which carries the rest) */
  for (int s = 0; s < m->nss; s++) {
    if (d->ssmode[s] != DT_SS_STUCK || !dt_ss_local(m, d, s)) continue;
    int e = m->ss_elem[s];
    const dtElem *el = &m->elem[e];
    int i = el->node[0] >= 0 ? el->node[0] : el->node[1];
    double X = d->tres[i], T = i == el->node[1] ? X : -X;
    d->linkT[e] = T;
    d->tres[i] = 0.0;
  }
  /* roots: inertias linked to ground first, then any unvisited linked inertia */
  for (int pass = 0; pass < 2; pass++) {
    for (int i = 0; i < N; i++) {
      if (d->tseen[i]) continue;
      int root = 0;
      for (int k = m->inc_ptr[i]; k < m->inc_ptr[i + 1]; k++) {
        int e = m->inc_elem[k], kind = link_kind(m, d, e);
        if (!kind) continue;
        if (pass == 0 && (kind == 2 || kind == 4)) {
          root = 1;
          d->tpar[i] = e;
        }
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
          int e = m->inc_elem[k], kind = link_kind(m, d, e);
          if (kind == 0 || kind == 2 || kind == 4 || e == d->tpar[u]) continue;
          const dtElem *el = &m->elem[e];
          int nodes[3] = {el->node[0], el->node[1], kind == 3 ? el->support : -1};
          for (int j = 0; j < 3; j++) {
            int v = nodes[j];
            if (v < 0 || v == u || d->tseen[v]) continue;
            d->tseen[v] = 1;
            d->tpar[v] = e;
            d->tord[nord++] = v;
          }
        }
      }
    }
  }
  for (int k = nord - 1; k >= 0; k--) {
    int c = d->tord[k], e = d->tpar[c];
    if (e < 0) continue;
    const dtElem *el = &m->elem[e];
    int kind = link_kind(m, d, e);
    double X = d->tres[c], T;
    if (kind == 4) { /* stuck lossy gear: from and to held separately */
      if (c == el->node[1])
        d->linkT[e] = X;
      else
        d->lgQa[e] = X;
      continue;
    }
    if (kind == 3) {
      /* parent: the node not reached through e; designated child: `to`
       * unless it is the parent */
      int par = -1;
      int nodes[3] = {el->node[0], el->node[1], el->support};
      for (int j = 0; j < 3; j++)
        if (d->tpar[nodes[j]] != e) par = nodes[j];
      int des = par == el->node[1] ? el->node[0] : el->node[1];
      if (c != des) continue;
      T = c == el->node[1] ? X : -el->ratio * X;
      d->linkT[e] = T;
      if (par >= 0) d->tres[par] -= link_Q(el, par, T);
      continue;
    }
    int p;
    if (el->node[1] == c) { /* c is `to`: torque on c is +T */
      T = X;
      p = el->node[0];
    } else { /* c is `from`: torque on c is -T/r */
      T = -(el->rigid ? el->ratio : 1.0) * X;
      p = el->node[1];
    }
    if (p >= 0) d->tres[p] -= link_Q(el, p, T);
    d->linkT[e] = T;
  }
}

int dt_eval_state(const dtModel *m, dtData *d, double t, const double *y, int links) {
  if (d->oom) return DT_ERR_MEMORY;
  int rc = eval_forces(m, d, t, y);
  if (rc) return rc;
  dt_eval_accel(m, d);
  if (d->nlr) dt_lg_apply(m, d, y);
  if (links) dt_eval_links(m, d);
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

/* Slot of column col in row row (binary search; -1 if absent). */
int dt_find_slot(const dtModel *m, int row, int col) {
  int lo = m->rowptr[row], hi = m->rowptr[row + 1] - 1;
  while (lo <= hi) {
    int mid = (lo + hi) / 2;
    if (m->colind[mid] == col) return mid;
    if (m->colind[mid] < col)
      lo = mid + 1;
    else
      hi = mid - 1;
  }
  return -1;
}

/* Element rows when a node depends on several coordinates. */
static void jac_multi(const dtModel *m, const dtElem *el, const dtElemOut *o, double *vals) {
  for (int r = 0; r < 2; r++) {
    if (el->node[r] < 0) continue;
    const dtInertia *ir = &m->inertia[el->node[r]];
    for (int a = 0; a < ir->nt; a++) {
      int row = 2 * ir->tb[a] + 1;
      for (int c = 0; c < 4; c++) {
        int nd = el->node[c % 2];
        if (nd < 0 || o->dQ[r][c] == 0.0) continue;
        const dtInertia *ic = &m->inertia[nd];
        for (int q = 0; q < ic->nt; q++) {
          int k = dt_find_slot(m, row, 2 * ic->tb[q] + (c >= 2));
          if (k >= 0) vals[k] += ir->ts[a] * o->dQ[r][c] * ic->ts[q];
        }
      }
    }
  }
}

int dt_jac_eval(const dtModel *m, dtData *d, double t, const double *y, double *vals) {
  if (d->oom) return DT_ERR_MEMORY;
  int rc = eval_forces(m, d, t, y);
  if (rc) return rc;
  if (d->nlr) {
    dt_eval_accel(m, d);
    dt_lg_apply(m, d, y); /* loss torques and tau_a at y (for their slopes) */
  }
  memset(vals, 0, (size_t)m->nnz * sizeof *vals);
  for (int b = 0; b < m->nbody; b++) vals[m->rowptr[2 * b] + 1] = 1.0; /* dq/dt = w */
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    if (el->rigid) continue;
    const dtElemOut *o = &d->eo[e];
    if (el->multi) {
      jac_multi(m, el, o, vals);
      continue;
    }
    const int *slot = m->eslot + 8 * e;
    double s[2];
    for (int j = 0; j < 2; j++) s[j] = el->node[j] >= 0 ? m->inertia[el->node[j]].s : 0.0;
    for (int r = 0; r < 2; r++)
      for (int c = 0; c < 4; c++)
        if (slot[4 * r + c] >= 0) vals[slot[4 * r + c]] += s[r] * o->dQ[r][c] * s[c % 2];
  }
  if (d->nlr) dt_lg_jac(m, d, y, vals);
  for (int b = 0; b < m->nbody; b++) {
    if (d->clus[b] >= 0) continue;
    double inv = 1.0 / m->body[b].J;
    for (int k = m->rowptr[2 * b + 1]; k < m->rowptr[2 * b + 2]; k++) vals[k] *= inv;
  }
  /* groups: member rows = C Mr^-1 C^T (force rows); the rows of one group
   * share one column list (one pattern component) */
  for (int c = 0; c < d->nclus; c++) {
    int b0 = d->cmem[d->cptr[c]], nz = d->gz[c];
    int len = m->rowptr[2 * b0 + 2] - m->rowptr[2 * b0 + 1];
    const double *Mi = d->zpool + d->goff[c];
    double *R = d->gtmp, *X = d->gtmp + (size_t)nz * (size_t)len;
    memset(R, 0, (size_t)nz * (size_t)len * sizeof *R);
    for (int k = d->cptr[c]; k < d->cptr[c + 1]; k++) {
      int b = d->cmem[k];
      if (d->zi[b] < 0) continue;
      const double *row = vals + m->rowptr[2 * b + 1];
      double *Rz = R + (size_t)d->zi[b] * (size_t)len, f = d->cf[b];
      for (int j = 0; j < len; j++) Rz[j] += f * row[j];
    }
    for (int z = 0; z < nz; z++) {
      double *Xz = X + (size_t)z * (size_t)len;
      memset(Xz, 0, (size_t)len * sizeof *Xz);
      for (int q = 0; q < nz; q++) {
        double a = Mi[z * nz + q];
        if (a == 0.0) continue;
        const double *Rq = R + (size_t)q * (size_t)len;
        for (int j = 0; j < len; j++) Xz[j] += a * Rq[j];
      }
    }
    for (int k = d->cptr[c]; k < d->cptr[c + 1]; k++) {
      int b = d->cmem[k];
      double *row = vals + m->rowptr[2 * b + 1];
      if (d->zi[b] < 0) {
        memset(row, 0, (size_t)len * sizeof *row);
        continue;
      }
      const double *Xz = X + (size_t)d->zi[b] * (size_t)len;
      double f = d->cf[b];
      for (int j = 0; j < len; j++) row[j] = f * Xz[j];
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
      if (sn->q == DT_Q_SPEED)
        v = dt_in_state(in, y, 1);
      else if (sn->q == DT_Q_ANGLE)
        v = dt_in_state(in, y, 0);
      else
        v = dt_in_accel(in, d->alpha);
    } else {
      const dtElem *el = &m->elem[sn->index];
      dtKin k;
      dt_elem_kin(m, el, t, y, &k);
      int ss = el->stickslip ? d->ss_of[sn->index] : -1;
      if (el->rigid && el->type->eval)
        el->type->eval(el, &k, d->ms + m->ms_off[sn->index], &d->eo[sn->index]);
      switch (sn->q) {
        case DT_Q_TORQUE:
          v = (el->rigid || (ss >= 0 && d->ssmode[ss] == DT_SS_STUCK)) ? d->linkT[sn->index]
                                                                       : d->eo[sn->index].torque;
          break;
        case DT_Q_RELANGLE: v = el->stickslip || el->rigid ? k.th[0] - k.th[1] : d->eo[sn->index].rel; break;
        case DT_Q_RELSPEED: v = k.w[0] - k.w[1]; break;
        case DT_Q_CONTACT: v = d->eo[sn->index].contact; break;
        case DT_Q_MODE: v = ss >= 0 ? dt_ss_mode_msl(m, d, ss, y) : 0; break;
        default: break;
      }
    }
    out[s] = v;
  }
  return 0;
}

double dt_kinetic_energy(const dtModel *m, const double *y) {
  double E = 0;
  for (int i = 0; i < m->ninertia; i++) {
    double w = dt_in_state(&m->inertia[i], y, 1);
    E += 0.5 * m->inertia[i].J * w * w;
  }
  return E;
}
