/* dtsim solver primitives: kinematics of an element's nodes, body
 * accelerations from generalised forces (stuck clusters and mass-coupled
 * bodies as groups), torques of rigid and stuck elements from the tree of
 * links, stick-slip limits, and the slot lookup of the Jacobian pattern.
 * The bottom of the solver's chain: dt_kin.c -> lossy.c -> dt_eval.c ->
 * stickslip.c -> dt_sim.c (each file calls only those before it). */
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
        k->th[j] = in->s * y[2 * (size_t)in->body];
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

/* Dense inverse of the n x n matrix A (row major, overwritten) into X by
 * Gauss-Jordan elimination with partial pivoting.  Returns 0, or -1 when
 * singular. */
int dt_small_inverse(int n, double *A, double *X) {
  for (int i = 0; i < n; i++)
    for (int j = 0; j < n; j++) X[i * n + j] = i == j;
  for (int c = 0; c < n; c++) {
    int p = c;
    for (int r = c + 1; r < n; r++)
      if (fabs(A[r * n + c]) > fabs(A[p * n + c])) p = r;
    if (A[p * n + c] == 0.0) return -1;
    if (p != c)
      for (int j = 0; j < n; j++) {
        double t = A[c * n + j];
        A[c * n + j] = A[p * n + j];
        A[p * n + j] = t;
        t = X[c * n + j];
        X[c * n + j] = X[p * n + j];
        X[p * n + j] = t;
      }
    double inv = 1.0 / A[c * n + c];
    for (int j = 0; j < n; j++) {
      A[c * n + j] *= inv;
      X[c * n + j] *= inv;
    }
    for (int r = 0; r < n; r++) {
      if (r == c || A[r * n + c] == 0.0) continue;
      double f = A[r * n + c];
      for (int j = 0; j < n; j++) {
        A[r * n + j] -= f * A[c * n + j];
        X[r * n + j] -= f * X[c * n + j];
      }
    }
  }
  return 0;
}

void dt_ss_limits(const dtElem *el, double t, double wrel, dtSsLim *L) {
  L->ts = L->dts = L->fwd = L->bwd = 0;
  el->type->friction(el, t, wrel, &L->ts, &L->dts, &L->fwd, &L->bwd);
  L->eng = el->type->engagement ? el->type->engagement(el, t) : 1.0;
  L->engaged = L->eng > 0 && (L->ts > 0 || L->fwd > 0 || L->bwd > 0);
}

double dt_ss_margin(const dtSsLim *L, double T) {
  /* same acceptance tolerance as dt_ss_resolve */
  double a = isinf(L->fwd) ? HUGE_VAL : L->fwd * (1 + 1e-9) - T;
  double b = isinf(L->bwd) ? HUGE_VAL : T + L->bwd * (1 + 1e-9);
  double g = a < b ? a : b;
  return isinf(g) ? 1.0 : g;
}

int dt_ss_local(const dtModel *m, const dtData *d, int s) {
  const dtElem *el = &m->elem[m->ss_elem[s]];
  return d->redundant[s] && !el->lossy && (el->node[0] < 0 || el->node[1] < 0);
}

int dt_ss_mode_msl(const dtModel *m, const dtData *d, int s, const double *y) {
  int mode = d->ssmode[s];
  if (mode != DT_SS_FORWARD && mode != DT_SS_BACKWARD) return mode;
  if (dt_ss_wrel(m, &m->elem[m->ss_elem[s]], y) != 0.0) return mode;
  return d->wsign[s] * mode > 0 ? mode : DT_SS_STUCK;
}
