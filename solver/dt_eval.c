/* dtsim: evaluation of the network at a state: element torques through the
 * element table, loads (of time, or following a shaft's angle), body
 * accelerations (stuck clusters and mass-coupled bodies as groups), loss
 * torques of lossy gears, torques of rigid and stuck elements from the tree
 * of links, the analytic Jacobian in the model's CSR pattern, and sensor
 * values. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "dt_eval.h"

/* Torque of a slipping stick-slip element and dT/dw_rel. */
static double ss_torque(const dtElem *el, int mode, double t, double wrel, double *dTdw) {
  double ts = 0, dts = 0, f = 0, b = 0;
  *dTdw = 0;
  if (mode != DT_SS_FORWARD && mode != DT_SS_BACKWARD) return 0.0;
  el->type->friction(el, t, wrel, &ts, &dts, &f, &b);
  *dTdw = dts; /* d(mode*t_slip(|w|))/dw = t_slip'(|w|) when mode = sign(w) */
  return mode * ts;
}

/* A slipping stick-slip element whose limits grow with the torques on its
 * inertias (friction_sensed): evaluated after every other element and the
 * loads (its own torque cancels in tau_from + tau_to). */
static void eval_sensed(const dtModel *m, dtData *d, double t, const double *y, int e) {
  const dtElem *el = &m->elem[e];
  dtElemOut *o = &d->eo[e];
  dtKin k;
  dt_elem_kin(m, el, t, y, &k);
  int mode = d->ssmode[d->ss_of[e]];
  double wrel = k.w[0] - k.w[1], T = 0, dT = 0, dS = 0;
  if (mode == DT_SS_FORWARD || mode == DT_SS_BACKWARD) {
    double ts = 0, dts = 0, dss = 0, f = 0, b = 0;
    el->type->friction_sensed(el, t, fabs(wrel), dt_ss_sensed(m, d, el), &ts, &dts, &dss, &f, &b);
    T = mode * ts;
    dT = dts;
    dS = mode * dss;
  }
  memset(o, 0, sizeof *o);
  o->Q[0] = -T;
  o->Q[1] = T;
  o->dQ[0][2] = -dT;
  o->dQ[0][3] = dT;
  o->dQ[1][2] = dT;
  o->dQ[1][3] = -dT;
  o->torque = T;
  o->rel = k.th[0] - k.th[1];
  d->sdS[e] = dS;
  dt_elem_scatter(m, el, o, d->tau);
}

static int eval_forces(const dtModel *m, dtData *d, double t, const double *y) {
  memset(d->tau, 0, (size_t)m->ninertia * sizeof *d->tau);
  int nsensed = 0;
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    dtElemOut *o = &d->eo[e];
    if (el->rigid) continue;
    if (el->stickslip && el->type->friction_sensed) {
      nsensed++;
      continue;
    }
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
    dt_elem_scatter(m, el, o, d->tau);
  }
  const dtDrive *dr = &d->drive;
  for (int l = 0; l < m->nload; l++) {
    const dtSignal *sg = &m->load[l].torque;
    double T = dr->mean_loads ? dt_signal_mean(sg) : dt_signal_eval(sg, t);
    /* terms that follow a shaft's angle (their mean is in dt_signal_mean) */
    for (int k = 0; k < sg->n && !dr->mean_loads; k++)
      if (sg->terms[k].of >= 0)
        T += dt_signal_angle_term(&sg->terms[k], dt_in_state(&m->inertia[sg->terms[k].of], y, 0), NULL);
    d->tau[m->load[l].inertia] += dr->load_scale * T;
  }
  if (dr->x_inertia >= 0 && dr->x_amp != 0.0) {
    double ph = dr->x_order > 0 ? dr->x_order * dt_in_state(&m->inertia[dr->x_inertia], y, 0)
                                : 2.0 * M_PI * dr->x_freq * t;
    d->tau[dr->x_inertia] += dr->x_amp * cos(ph + dr->x_phase);
  }
  for (int e = 0; nsensed && e < m->nelem; e++)
    if (m->elem[e].stickslip && m->elem[e].type->friction_sensed) eval_sensed(m, d, t, y, e);
  dt_eval_F(m, d);
  return 0;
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
    ydot[2 * (size_t)b] = y[2 * (size_t)b + 1];
    ydot[2 * b + 1] = d->alpha[b];
  }
  return 0;
}

/* Element rows through its ports (a node on several coordinates, or a
 * framed element: dt_elem_port_terms). */
static void jac_multi(const dtModel *m, const dtElem *el, const dtElemOut *o, double *vals) {
  int tb[2][2 * DT_MAXTERM], np[2];
  double ts[2][2 * DT_MAXTERM];
  for (int j = 0; j < 2; j++) np[j] = dt_elem_port_terms(m, el, j, tb[j], ts[j]);
  for (int r = 0; r < 2; r++)
    for (int a = 0; a < np[r]; a++) {
      int row = 2 * tb[r][a] + 1;
      for (int c = 0; c < 4; c++) {
        if (o->dQ[r][c] == 0.0) continue;
        const int *cb = tb[c % 2];
        const double *cs = ts[c % 2];
        for (int q = 0; q < np[c % 2]; q++) {
          int k = dt_find_slot(m, row, 2 * cb[q] + (c >= 2));
          if (k >= 0) vals[k] += ts[r][a] * o->dQ[r][c] * cs[q];
        }
      }
    }
}

/* d tau_on / d theta_of of a load (or the excitation) that follows the
 * angle of inertia `of`: the entries (w rows of on's bodies, q columns of
 * of's bodies) of the pattern (models/dt_structure.c adds them). */
static void jac_angle(const dtModel *m, int on, int of, double dT, double *vals) {
  if (dT == 0.0) return;
  const dtInertia *ir = &m->inertia[on], *ic = &m->inertia[of];
  for (int a = 0; a < ir->nt; a++)
    for (int q = 0; q < ic->nt; q++) {
      int k = dt_find_slot(m, 2 * ir->tb[a] + 1, 2 * ic->tb[q]);
      if (k >= 0) vals[k] += ir->ts[a] * dT * ic->ts[q];
    }
}

/* Jacobian entries of the loads that follow a shaft's angle. */
static void jac_loads(const dtModel *m, const dtData *d, const double *y, double *vals) {
  const dtDrive *dr = &d->drive;
  for (int l = 0; l < m->nload && !dr->mean_loads; l++) {
    const dtSignal *sg = &m->load[l].torque;
    for (int k = 0; k < sg->n; k++) {
      int of = sg->terms[k].of;
      if (of < 0) continue;
      double dT;
      dt_signal_angle_term(&sg->terms[k], dt_in_state(&m->inertia[of], y, 0), &dT);
      jac_angle(m, m->load[l].inertia, of, dr->load_scale * dT, vals);
    }
  }
  if (dr->x_inertia >= 0 && dr->x_amp != 0.0 && dr->x_order > 0) {
    double th = dt_in_state(&m->inertia[dr->x_inertia], y, 0);
    jac_angle(m, dr->x_inertia, dr->x_inertia, -dr->x_amp * dr->x_order * sin(dr->x_order * th + dr->x_phase),
              vals);
  }
}

/* f d tau_i / dy into g (dense over the state): the torques of the
 * compliant and slipping elements (except element skip) and of the loads
 * that follow an angle, on inertia i. */
static void tau_grad(const dtModel *m, const dtData *d, const double *y, int i, int skip, double f,
                     double *g) {
  for (int q = m->inc_ptr[i]; q < m->inc_ptr[i + 1]; q++) {
    int e = m->inc_elem[q];
    const dtElem *el = &m->elem[e];
    if (e == skip || el->rigid) continue;
    double rc[2] = {el->node[0] == i, el->node[1] == i}; /* the rows of Q on i */
    if (dt_elem_framed(el) && el->support == i) rc[0] = rc[1] = -1.0;
    if (rc[0] == 0.0 && rc[1] == 0.0) continue;
    int tb[2][2 * DT_MAXTERM], np[2];
    double ts[2][2 * DT_MAXTERM];
    for (int j = 0; j < 2; j++) np[j] = dt_elem_port_terms(m, el, j, tb[j], ts[j]);
    const dtElemOut *o = &d->eo[e];
    for (int c = 0; c < 4; c++) {
      double v = f * (rc[0] * o->dQ[0][c] + rc[1] * o->dQ[1][c]);
      if (v == 0.0) continue;
      for (int k = 0; k < np[c % 2]; k++) g[2 * tb[c % 2][k] + (c >= 2)] += v * ts[c % 2][k];
    }
  }
  const dtDrive *dr = &d->drive;
  for (int l = 0; l < m->nload && !dr->mean_loads; l++) {
    if (m->load[l].inertia != i) continue;
    const dtSignal *sg = &m->load[l].torque;
    for (int k = 0; k < sg->n; k++) {
      int of = sg->terms[k].of;
      if (of < 0) continue;
      double dT;
      dt_signal_angle_term(&sg->terms[k], dt_in_state(&m->inertia[of], y, 0), &dT);
      const dtInertia *ic = &m->inertia[of];
      for (int q = 0; q < ic->nt; q++) g[2 * (size_t)ic->tb[q]] += f * dr->load_scale * dT * ic->ts[q];
    }
  }
}

/* Jacobian rows of the slipping elements whose limits follow the torques on
 * their inertias: d T / d y = dT/ds (d tau_from / dy + d tau_to / dy), or
 * through the sensed support (dt_ss_sense_nodes). */
static void jac_sensed(const dtModel *m, dtData *d, const double *y, double *vals) {
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    if (!el->stickslip || !el->type->friction_sensed || d->sdS[e] == 0.0) continue;
    int mode = d->ssmode[d->ss_of[e]];
    if (mode != DT_SS_FORWARD && mode != DT_SS_BACKWARD) continue;
    double *g = d->ytmp;
    memset(g, 0, (size_t)m->nstate * sizeof *g);
    int nd[2];
    double f[2];
    int ns = dt_ss_sense_nodes(m, el, nd, f);
    for (int j = 0; j < ns; j++) tau_grad(m, d, y, nd[j], e, f[j], g);
    for (int r = 0; r < 2; r++) {
      if (el->node[r] < 0) continue;
      const dtInertia *in = &m->inertia[el->node[r]];
      double sg = r ? d->sdS[e] : -d->sdS[e];
      for (int a = 0; a < in->nt; a++) {
        int row = 2 * in->tb[a] + 1;
        for (int k = m->rowptr[row]; k < m->rowptr[row + 1]; k++) vals[k] += in->ts[a] * sg * g[m->colind[k]];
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
  for (int b = 0; b < m->nbody; b++) vals[m->rowptr[2 * (size_t)b] + 1] = 1.0; /* dq/dt = w */
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    if (el->rigid) continue;
    const dtElemOut *o = &d->eo[e];
    if (el->multi) {
      jac_multi(m, el, o, vals);
      continue;
    }
    const int *slot = m->eslot + 8 * (size_t)e;
    double s[2];
    for (int j = 0; j < 2; j++) s[j] = el->node[j] >= 0 ? m->inertia[el->node[j]].s : 0.0;
    for (int r = 0; r < 2; r++)
      for (int c = 0; c < 4; c++)
        if (slot[4 * r + c] >= 0) vals[slot[4 * r + c]] += s[r] * o->dQ[r][c] * s[c % 2];
  }
  jac_loads(m, d, y, vals);
  jac_sensed(m, d, y, vals);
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
        case DT_Q_TORQUE: v = dt_elem_reported_torque(m, d, sn->index); break;
        case DT_Q_FORCE: v = d->eo[sn->index].force; break;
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
