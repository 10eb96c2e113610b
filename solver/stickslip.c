/* dtsim: the stick/slip mode machine for friction-type elements and lossy
 * gears.
 *
 * Each stick-slip element is backward (-1), stuck (0), forward (1) or free (2)
 * (MSL numbering).  Slipping, it applies mode * t_slip.  Stuck, the relative
 * speed is held at exactly zero: the bodies it joins move as one cluster
 * (w_b = cf_b * w_cluster), and its torque is what the link must transmit
 * (dt_eval.c, dt_eval_links); a stuck element is released when that torque
 * exceeds what it can hold.  A stuck lossy gear holds its body against
 * ground (its limits depend on the torque it transmits: lossy.c).  Root
 * functions (dt_sim.c) locate w_rel = 0 while slipping and the torque limit
 * while stuck; there is no regularisation, so a stuck body does not creep.
 *
 * Groups: clusters and the bodies of a mass block (inertias depending on
 * several coordinates, core/dt_structure.c) do not accelerate alone; each
 * group has reduced coordinates z (one per cluster not held by ground, one
 * per other body), w_b = cf_b z[zi_b], and its accelerations are
 * C (C^T M C)^-1 C^T F, with the small dense inverse computed here whenever
 * the modes change.  Bodies in no group keep alpha = F / J. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "dt_stickslip.h"

#include "../models/dt_structure.h"

int dt_ss_engage(const dtModel *m, dtData *d, double t, const double *y) {
  int changes = 0;
  for (int s = 0; s < m->nss; s++) {
    const dtElem *el = &m->elem[m->ss_elem[s]];
    double wr = dt_ss_wrel(m, el, y);
    double scale = 0;
    for (int j = 0; j < 2; j++)
      if (el->node[j] >= 0) scale += fabs(dt_in_state(&m->inertia[el->node[j]], y, 1));
    int mode = d->ssmode[s];
    if (el->lossy) { /* always engaged */
      if (mode == DT_SS_FREE) {
        d->ssmode[s] = fabs(wr) <= 1e-12 * (1.0 + scale) ? DT_SS_STUCK
                       : wr > 0                          ? DT_SS_FORWARD
                                                         : DT_SS_BACKWARD;
        d->lgq[s] = 0;
        changes++;
      }
      continue;
    }
    dtSsLim L;
    dt_ss_limits(el, t, wr, &L);
    if (!L.engaged && mode != DT_SS_FREE) {
      d->ssmode[s] = DT_SS_FREE;
      changes++;
    } else if (L.engaged && mode == DT_SS_FREE) {
      d->ssmode[s] = fabs(wr) <= 1e-12 * (1.0 + scale) ? DT_SS_STUCK
                     : wr > 0                          ? DT_SS_FORWARD
                                                       : DT_SS_BACKWARD;
      changes++;
    }
  }
  return changes;
}

static int ufind(int *par, int i) {
  while (par[i] != i) i = par[i] = par[par[i]];
  return i;
}

/* Mass matrix entry M[b][b2] of two bodies of one mass block (b2 in block). */
static double mass_entry(const dtModel *m, int k, int ia, int ib) {
  int n = m->mb_ptr[k + 1] - m->mb_ptr[k];
  return m->mb_M[m->mb_off[k] + ia * n + ib];
}

/* The bodies a stuck element ties (models with peeled links): its relative
 * speed over the body coordinates, su w_bu - sv w_bv (bv -1: bu held).
 * Returns 0 when it ties nothing (identically 0). */
static int tie_bodies(const dtModel *m, const dtElem *el, int *bu, double *su, int *bv, double *sv) {
  int tb[2 * DT_MAXTERM];
  double ts[2 * DT_MAXTERM];
  int n = dt_model_wrel_terms(m, el, tb, ts);
  if (n == 0) return 0;
  *bu = tb[0];
  *su = ts[0];
  *bv = n > 1 ? tb[1] : -1;
  *sv = n > 1 ? -ts[1] : 0.0;
  return 1;
}

int dt_ss_clusters(const dtModel *m, dtData *d) {
  int B = m->nbody;
  int *cg = d->tseen; /* per provisional cluster id: locked to ground */
  for (int b = 0; b < B; b++) {
    d->clus[b] = -1;
    d->cf[b] = 1.0;
  }
  int nprov = 0;
  /* one pass of union by relabelling: an element that joins two clusters is a
   * tree link; one inside a cluster closes a loop (redundant: torque 0, or
   * for one to ground the torque on its own inertia, dt_eval_links).  A stuck
   * lossy gear holds its `from` (and with it the whole body) against ground;
   * lossy gears are taken first, so that they are the holding links. */
  for (int s = 0; s < m->nss; s++) d->redundant[s] = 0;
  for (int pass = 0; pass < 2; pass++)
    for (int s = 0; s < m->nss; s++) {
      if (d->ssmode[s] != DT_SS_STUCK) continue;
      const dtElem *el = &m->elem[m->ss_elem[s]];
      if (el->lossy != (pass == 0)) continue; /* lossy gears first: they hold */
      int u = el->node[0], v = el->lossy ? DT_GROUND : el->node[1];
      int bu = u >= 0 ? m->inertia[u].body : -1, bv = v >= 0 ? m->inertia[v].body : -1;
      double su = u >= 0 ? m->inertia[u].s : 0.0, sv = v >= 0 ? m->inertia[v].s : 0.0;
      if (m->peel && !tie_bodies(m, el, &bu, &su, &bv, &sv)) {
        d->redundant[s] = 1; /* w_rel is 0 in every motion */
        continue;
      }
      for (int k = 0; k < 2; k++) {
        int b = k ? bv : bu;
        if (b >= 0 && d->clus[b] < 0) {
          cg[nprov] = 0;
          d->clus[b] = nprov++;
          d->cf[b] = 1.0;
        }
      }
      if (bu < 0 || bv < 0) {
        int c = d->clus[bu >= 0 ? bu : bv];
        if (cg[c]) d->redundant[s] = 1;
        cg[c] = 1;
        continue;
      }
      int cu = d->clus[bu], cv = d->clus[bv];
      if (cu == cv) {
        /* inconsistent speed ratios around a loop allow only standstill */
        if (fabs(su * d->cf[bu] - sv * d->cf[bv]) > 1e-12 * fabs(su * d->cf[bu])) cg[cu] = 1;
        d->redundant[s] = 1;
        continue;
      }
      double scale = su * d->cf[bu] / (sv * d->cf[bv]);
      for (int b = 0; b < B; b++)
        if (d->clus[b] == cv) {
          d->clus[b] = cu;
          d->cf[b] *= scale;
        }
      if (cg[cv]) cg[cu] = 1;
    }
  /* groups: clusters joined by mass blocks.  Units: provisional clusters
   * 0..nprov-1, then every body nprov + b. */
  int *par = d->upar;
  for (int u = 0; u < nprov + B; u++) par[u] = u;
  for (int b = 0; b < B; b++) {
    int ub = d->clus[b] >= 0 ? d->clus[b] : nprov + b;
    if (m->mblk[b] >= 0) {
      int b0 = m->mb_mem[m->mb_ptr[m->mblk[b]]];
      int u0 = d->clus[b0] >= 0 ? d->clus[b0] : nprov + b0;
      int ra = ufind(par, ub), rb = ufind(par, u0);
      if (ra != rb) par[ra] = rb;
    }
  }
  /* group ids (compact), reduced coordinates */
  int *gid = d->ugid, *zid = d->uzid; /* per unit */
  for (int u = 0; u < nprov + B; u++) {
    gid[u] = -1;
    zid[u] = -1;
  }
  int ng = 0;
  for (int b = 0; b < B; b++) {
    int pc = d->clus[b];
    if (pc < 0 && m->mblk[b] < 0) continue; /* alone */
    int r = ufind(par, pc >= 0 ? pc : nprov + b);
    if (gid[r] < 0) gid[r] = ng++;
  }
  memset(d->cptr, 0, (size_t)(ng + 1) * sizeof *d->cptr);
  for (int g = 0; g < ng; g++) d->gz[g] = 0;
  for (int b = 0; b < B; b++) {
    int pc = d->clus[b];
    if (pc < 0 && m->mblk[b] < 0) {
      d->zi[b] = -1;
      continue;
    }
    int unit = pc >= 0 ? pc : nprov + b, g = gid[ufind(par, unit)];
    if (pc >= 0 && cg[pc])
      d->zi[b] = -1;
    else {
      if (zid[unit] < 0) zid[unit] = d->gz[g]++;
      d->zi[b] = zid[unit];
    }
    d->clus[b] = g;
    d->cptr[g + 1]++;
  }
  for (int g = 0; g < ng; g++) d->cptr[g + 1] += d->cptr[g];
  int *fill = d->gfill;
  for (int g = 0; g < ng; g++) fill[g] = 0;
  for (int b = 0; b < B; b++) {
    int g = d->clus[b];
    if (g >= 0) d->cmem[d->cptr[g] + fill[g]++] = b;
  }
  d->nclus = ng;
  /* Mr^-1 per group */
  size_t need = 0, gt = 0;
  for (int g = 0; g < ng; g++) {
    d->goff[g] = (int)need;
    need += 2 * (size_t)d->gz[g] * (size_t)d->gz[g];
    int b0 = d->cmem[d->cptr[g]];
    size_t len = (size_t)(m->rowptr[2 * b0 + 2] - m->rowptr[2 * b0 + 1]);
    if (2 * (size_t)d->gz[g] * len > gt) gt = 2 * (size_t)d->gz[g] * len;
  }
  if (need + 1 > d->zcap) {
    double *np = realloc(d->zpool, (need + 1) * sizeof *np);
    if (!np) {
      d->oom = 1;
      d->nclus = 0;
      return -1;
    }
    d->zpool = np;
    d->zcap = need + 1;
  }
  if (gt + 1 > d->gtcap) {
    double *np = realloc(d->gtmp, (gt + 1) * sizeof *np);
    if (!np) {
      d->oom = 1;
      d->nclus = 0;
      return -1;
    }
    d->gtmp = np;
    d->gtcap = gt + 1;
  }
  for (int g = 0; g < ng; g++) {
    int nz = d->gz[g];
    double *Mr = d->zpool + d->goff[g] + (size_t)nz * (size_t)nz, *Mi = d->zpool + d->goff[g];
    for (int q = 0; q < nz * nz; q++) Mr[q] = 0;
    for (int k = d->cptr[g]; k < d->cptr[g + 1]; k++) {
      int b = d->cmem[k], za = d->zi[b];
      if (za < 0) continue;
      int blk = m->mblk[b];
      if (blk < 0) {
        Mr[za * nz + za] += d->cf[b] * d->cf[b] * m->body[b].J;
        continue;
      }
      int p0 = m->mb_ptr[blk], nb = m->mb_ptr[blk + 1] - p0, ia = 0;
      while (m->mb_mem[p0 + ia] != b) ia++;
      for (int ib = 0; ib < nb; ib++) {
        int b2 = m->mb_mem[p0 + ib], zb = d->zi[b2];
        if (zb < 0) continue;
        Mr[za * nz + zb] += d->cf[b] * d->cf[b2] * mass_entry(m, blk, ia, ib);
      }
    }
    if (nz > 0 && dt_small_inverse(nz, Mr, Mi)) {
      d->oom = 1;
      return -1;
    } /* cannot happen: M > 0 */
  }
  if (m->nlossy) dt_lg_prepare(m, d);
  return 0;
}

/* Put the speeds of grouped bodies on their constraints (momentum kept):
 * w = C Mr^-1 C^T M w. */
static void project(const dtModel *m, dtData *d, double *y) {
  for (int c = 0; c < d->nclus; c++) {
    int nz = d->gz[c];
    const double *Mi = d->zpool + d->goff[c];
    double *pz = d->zF, *wz = d->zA;
    for (int z = 0; z < nz; z++) pz[z] = 0;
    for (int k = d->cptr[c]; k < d->cptr[c + 1]; k++) {
      int b = d->cmem[k];
      if (d->zi[b] < 0) continue;
      int blk = m->mblk[b];
      double Mw;
      if (blk < 0) {
        Mw = m->body[b].J * y[2 * b + 1];
      } else {
        int p0 = m->mb_ptr[blk], nb = m->mb_ptr[blk + 1] - p0, ia = 0;
        while (m->mb_mem[p0 + ia] != b) ia++;
        Mw = 0;
        for (int ib = 0; ib < nb; ib++) Mw += mass_entry(m, blk, ia, ib) * y[2 * m->mb_mem[p0 + ib] + 1];
      }
      pz[d->zi[b]] += d->cf[b] * Mw;
    }
    for (int z = 0; z < nz; z++) {
      double v = 0;
      for (int q = 0; q < nz; q++) v += Mi[z * nz + q] * pz[q];
      wz[z] = v;
    }
    for (int k = d->cptr[c]; k < d->cptr[c + 1]; k++) {
      int b = d->cmem[k];
      y[2 * b + 1] = d->zi[b] >= 0 ? d->cf[b] * wz[d->zi[b]] : 0.0;
    }
  }
}

/* Overload of a stuck element: |T| / limit (> 1: it cannot hold), and the
 * direction it would move. */
static double overload(const dtModel *m, const dtData *d, int s, double t, int *dir) {
  int e = m->ss_elem[s];
  const dtElem *el = &m->elem[e];
  if (el->lossy) {
    double L, Lmax, Lmin;
    dt_lg_stuck(m, d, e, &L, &Lmax, &Lmin);
    *dir = L > 0 ? DT_SS_FORWARD : DT_SS_BACKWARD;
    double lim = L > 0 ? Lmax : -Lmin;
    return lim > 0 ? fabs(L) / lim : (fabs(L) > 1e-12 ? HUGE_VAL : 0.0);
  }
  dtSsLim L;
  dt_ss_limits_at(m, d, el, t, 0.0, &L);
  double T = d->linkT[e], lim = T > 0 ? L.fwd : L.bwd;
  *dir = T > 0 ? DT_SS_FORWARD : DT_SS_BACKWARD;
  return isinf(lim) ? 0.0 : lim > 0 ? fabs(T) / lim : (fabs(T) > 1e-12 ? HUGE_VAL : 0.0);
}

/* Relative acceleration of a stick-slip element (lossy gear: of `from`). */
static double ss_arel(const dtModel *m, const dtData *d, const dtElem *el) {
  double a[2] = {0, 0};
  for (int j = 0; j < 2; j++)
    if (el->node[j] >= 0) a[j] = dt_in_accel(&m->inertia[el->node[j]], d->alpha);
  return el->lossy ? a[0] : a[0] - a[1];
}

int dt_ss_resolve(const dtModel *m, dtData *d, double t, double *y) {
  int changes = 0;
  for (int s = 0; s < m->nss; s++) {
    double wr = dt_ss_wrel(m, &m->elem[m->ss_elem[s]], y);
    if (wr != 0.0) d->wsign[s] = wr > 0 ? 1 : -1;
  }
  for (int iter = 0; iter <= 2 * m->nss + 2; iter++) {
    dt_ss_clusters(m, d);
    project(m, d, y);
    if (m->nlossy) changes += dt_lg_quadrants(m, d, t, y, 0);
    dt_eval_state(m, d, t, y, 1);
    /* the stuck element most over its limit is released first */
    int worst = -1, wdir = 0;
    double wr = 1.0 + 1e-9;
    for (int s = 0; s < m->nss; s++) {
      if (d->ssmode[s] != DT_SS_STUCK || (d->redundant[s] && !dt_ss_local(m, d, s))) continue;
      int dir;
      double ratio = overload(m, d, s, t, &dir);
      if (ratio > wr) {
        wr = ratio;
        worst = s;
        wdir = dir;
      }
    }
    if (worst >= 0) {
      d->ssmode[worst] = wdir;
      if (m->elem[m->ss_elem[worst]].lossy) d->lgq[worst] = 0;
      changes++;
      continue;
    }
    /* an element slipping at exactly w_rel = 0 (held there by another one)
     * whose bodies would now accelerate against its slip direction sticks */
    int stick = -1;
    for (int s = 0; s < m->nss; s++) {
      int mode = d->ssmode[s];
      if (mode != DT_SS_FORWARD && mode != DT_SS_BACKWARD) continue;
      const dtElem *el = &m->elem[m->ss_elem[s]];
      if (dt_ss_wrel(m, el, y) != 0.0) continue;
      double a = ss_arel(m, d, el), scale = 0;
      for (int j = 0; j < 2; j++)
        if (el->node[j] >= 0) scale += fabs(dt_in_accel(&m->inertia[el->node[j]], d->alpha));
      if (mode * a < -1e-12 * (1.0 + scale)) {
        stick = s;
        break;
      }
    }
    if (stick < 0) break;
    d->ssmode[stick] = DT_SS_STUCK;
    changes++;
  }
  return changes;
}

int dt_lg_quadrants(const dtModel *m, dtData *d, double t, const double *y, int force) {
  int changes = 0, any = 0;
  for (int k = 0; k < d->nlr; k++) {
    int s = d->ss_of[d->lgr[k]];
    if (force || d->lgq[s] == 0) {
      d->lgq[s] = 1;
      any = 1;
    }
  }
  if (!any) return 0;
  for (int iter = 0; iter <= d->nlr + 1; iter++) {
    if (dt_eval_state(m, d, t, y, 0)) return changes;
    int flip = -1;
    for (int k = 0; k < d->nlr; k++) {
      int e = d->lgr[k], s = d->ss_of[e];
      double eps, te = dt_lg_tau_eta(m, d, e, y, &eps);
      int want = te >= 0 ? 1 : -1;
      if (want != d->lgq[s] && fabs(te) > eps) {
        flip = s;
        break;
      }
    }
    if (flip < 0) break;
    d->lgq[flip] = -d->lgq[flip];
    changes++;
  }
  return changes;
}
