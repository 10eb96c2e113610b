/* dtsim: the stick/slip mode machine for friction-type elements.
 *
 * Each stick-slip element is backward (-1), stuck (0), forward (1) or free (2)
 * (MSL numbering).  Slipping, it applies mode * t_slip.  Stuck, the relative
 * speed is held at exactly zero: the bodies it joins move as one cluster
 * (w_b = cf_b * w_cluster, one acceleration from the summed forces), and its
 * torque is what the link must transmit (dt_eval.c, link_torques); a stuck
 * element is released when that torque exceeds what it can hold.  Root
 * functions (dt_sim.c) locate w_rel = 0 while slipping and the torque limit
 * while stuck; there is no regularisation, so a stuck body does not creep. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "dt_internal.h"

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

int dt_ss_engage(const dtModel *m, dtData *d, double t, const double *y) {
  int changes = 0;
  for (int s = 0; s < m->nss; s++) {
    const dtElem *el = &m->elem[m->ss_elem[s]];
    double wr = dt_ss_wrel(m, el, y);
    dtSsLim L;
    dt_ss_limits(el, t, wr, &L);
    int mode = d->ssmode[s];
    if (!L.engaged && mode != DT_SS_FREE) {
      d->ssmode[s] = DT_SS_FREE;
      changes++;
    } else if (L.engaged && mode == DT_SS_FREE) {
      double scale = 0;
      for (int j = 0; j < 2; j++)
        if (el->node[j] >= 0) {
          const dtInertia *in = &m->inertia[el->node[j]];
          scale += fabs(in->s * y[2 * in->body + 1]);
        }
      d->ssmode[s] = fabs(wr) <= 1e-12 * (1.0 + scale) ? DT_SS_STUCK
                     : wr > 0                         ? DT_SS_FORWARD
                                                      : DT_SS_BACKWARD;
      changes++;
    }
  }
  return changes;
}

int dt_ss_clusters(const dtModel *m, dtData *d) {
  int B = m->nbody;
  int *cg = d->tseen; /* per provisional cluster id: locked to ground */
  for (int b = 0; b < B; b++) { d->clus[b] = -1; d->cf[b] = 1.0; }
  int nprov = 0;
  /* one pass of union by relabelling: an element that joins two clusters is a
   * tree link; one inside a cluster closes a loop (redundant, torque 0) */
  for (int s = 0; s < m->nss; s++) {
    d->redundant[s] = 0;
    if (d->ssmode[s] != DT_SS_STUCK) continue;
    const dtElem *el = &m->elem[m->ss_elem[s]];
    int u = el->node[0], v = el->node[1];
    int bu = u >= 0 ? m->inertia[u].body : -1, bv = v >= 0 ? m->inertia[v].body : -1;
    for (int k = 0; k < 2; k++) {
      int b = k ? bv : bu;
      if (b >= 0 && d->clus[b] < 0) { cg[nprov] = 0; d->clus[b] = nprov++; d->cf[b] = 1.0; }
    }
    if (bu < 0 || bv < 0) {
      int c = d->clus[bu >= 0 ? bu : bv];
      if (cg[c]) d->redundant[s] = 1;
      cg[c] = 1;
      continue;
    }
    int cu = d->clus[bu], cv = d->clus[bv];
    double su = m->inertia[u].s, sv = m->inertia[v].s;
    if (cu == cv) {
      /* inconsistent speed ratios around a loop allow only standstill */
      if (fabs(su * d->cf[bu] - sv * d->cf[bv]) > 1e-12 * fabs(su * d->cf[bu])) cg[cu] = 1;
      d->redundant[s] = 1;
      continue;
    }
    double scale = su * d->cf[bu] / (sv * d->cf[bv]);
    for (int b = 0; b < B; b++)
      if (d->clus[b] == cv) { d->clus[b] = cu; d->cf[b] *= scale; }
    if (cg[cv]) cg[cu] = 1;
  }
  /* compact ids, collect members and cluster inertia */
  int *map = d->tord;
  for (int c = 0; c < nprov; c++) map[c] = -1;
  int nc = 0;
  for (int b = 0; b < B; b++) {
    int c = d->clus[b];
    if (c >= 0 && map[c] < 0) map[c] = nc++;
  }
  for (int c = 0; c < nprov; c++)
    if (map[c] >= 0) d->cground[map[c]] = cg[c];
  for (int b = 0; b < B; b++)
    if (d->clus[b] >= 0) d->clus[b] = map[d->clus[b]];
  d->nclus = nc;
  memset(d->cptr, 0, (size_t)(nc + 1) * sizeof *d->cptr);
  for (int b = 0; b < B; b++)
    if (d->clus[b] >= 0) d->cptr[d->clus[b] + 1]++;
  for (int c = 0; c < nc; c++) d->cptr[c + 1] += d->cptr[c];
  int *fill = d->tpar;
  for (int c = 0; c < nc; c++) { fill[c] = 0; d->cJ[c] = 0; }
  for (int b = 0; b < B; b++) {
    int c = d->clus[b];
    if (c < 0) continue;
    d->cmem[d->cptr[c] + fill[c]++] = b;
    d->cJ[c] += d->cf[b] * d->cf[b] * m->body[b].J;
  }
  return 0;
}

/* Put the speeds of clustered bodies on their constraint (momentum kept). */
static void project(const dtModel *m, dtData *d, double *y) {
  for (int c = 0; c < d->nclus; c++) {
    double p = 0;
    for (int k = d->cptr[c]; k < d->cptr[c + 1]; k++) {
      int b = d->cmem[k];
      p += d->cf[b] * m->body[b].J * y[2 * b + 1];
    }
    double wc = d->cground[c] ? 0.0 : p / d->cJ[c];
    for (int k = d->cptr[c]; k < d->cptr[c + 1]; k++) {
      int b = d->cmem[k];
      y[2 * b + 1] = d->cf[b] * wc;
    }
  }
}

int dt_ss_resolve(const dtModel *m, dtData *d, double t, double *y) {
  int changes = 0;
  for (int iter = 0; iter <= m->nss + 1; iter++) {
    dt_ss_clusters(m, d);
    project(m, d, y);
    dt_eval_state(m, d, t, y, 1);
    /* the stuck element most over its limit is released first */
    int worst = -1;
    double wr = 1.0 + 1e-9;
    for (int s = 0; s < m->nss; s++) {
      if (d->ssmode[s] != DT_SS_STUCK || d->redundant[s]) continue;
      const dtElem *el = &m->elem[m->ss_elem[s]];
      dtSsLim L;
      dt_ss_limits(el, t, 0.0, &L);
      double T = d->linkT[m->ss_elem[s]], lim = T > 0 ? L.fwd : L.bwd;
      double ratio = isinf(lim) ? 0.0 : lim > 0 ? fabs(T) / lim : (fabs(T) > 1e-12 ? HUGE_VAL : 0.0);
      if (ratio > wr) { wr = ratio; worst = s; }
    }
    if (worst < 0) break;
    d->ssmode[worst] = d->linkT[m->ss_elem[worst]] > 0 ? DT_SS_FORWARD : DT_SS_BACKWARD;
    changes++;
  }
  return changes;
}
