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
  if (dt_elem_framed(el)) {
    const dtInertia *sp = &m->inertia[el->support];
    dt_elem_kin_frame(k, dt_in_state(sp, y, 0), dt_in_state(sp, y, 1));
  }
}

int dt_elem_port_terms(const dtModel *m, const dtElem *el, int j, int *tb, double *ts) {
  int n = 0;
  for (int pass = 0; pass < 2; pass++) {
    int i = pass ? (dt_elem_framed(el) ? el->support : -1) : el->node[j];
    if (i < 0) continue;
    const dtInertia *in = &m->inertia[i];
    for (int k = 0; k < in->nt; k++) {
      int q = 0;
      while (q < n && tb[q] != in->tb[k]) q++;
      if (q == n) {
        tb[n] = in->tb[k];
        ts[n++] = 0.0;
      }
      ts[q] += pass ? -in->ts[k] : in->ts[k];
    }
  }
  return n;
}

void dt_elem_scatter(const dtModel *m, const dtElem *el, const dtElemOut *o, double *tau) {
  if (el->node[0] >= 0) tau[el->node[0]] += o->Q[0];
  if (el->node[1] >= 0) tau[el->node[1]] += o->Q[1];
  if (dt_elem_framed(el)) tau[el->support] -= o->Q[0] + o->Q[1];
  (void)m;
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
  if (el->rigid) return el->support >= 0 || el->tri ? 3 : 1;
  return 0;
}

/* Torque of link e (kind 1, 2 or 3) on its node slot k (0 from, 1 to, 2
 * support) per unit of its torque T on `to`. */
static double link_coef(const dtElem *el, int k) {
  if (el->tri) return el->cc[k] / el->cc[1];
  double r = el->rigid ? el->ratio : 1.0;
  return k == 1 ? 1.0 : k == 0 ? -1.0 / r : 1.0 / r - 1.0;
}

/* Torque of a link on node `nd` for transmitted torque T (on `to`). */
static double link_Q(const dtElem *el, int nd, double T) {
  double r = el->rigid ? el->ratio : 1.0;
  if (nd == el->node[1]) return T;
  if (nd == el->node[0]) return -T / r;
  return (1.0 / r - 1.0) * T; /* support */
}

/* The unknowns of the peeling: link l < E is element l's torque T (on
 * `to`; a stuck lossy gear: the torque on `to`), l = E + e the torque a
 * stuck lossy gear e applies on `from`.  Its nodes and their coefficients;
 * returns the number of nodes on inertias (0: not a link now). */
static int peel_link(const dtModel *m, const dtData *d, int l, int nd[3], double co[3]) {
  int E = m->nelem, e = l < E ? l : l - E, kind = link_kind(m, d, e), n = 0;
  const dtElem *el = &m->elem[e];
  if (kind == 0 || (l >= E && kind != 4)) return 0;
  if (kind == 4) {
    int i = el->node[l < E ? 1 : 0];
    if (i >= 0) {
      nd[0] = i;
      co[0] = 1.0;
      n = 1;
    }
    return n;
  }
  const int all[3] = {el->node[0], el->node[1], kind == 3 ? el->support : -1};
  for (int k = 0; k < 3; k++)
    if (all[k] >= 0) {
      nd[n] = all[k];
      co[n++] = link_coef(el, k);
    }
  return n;
}

/* The links left in loops (torques determinate but not by peeling, or a
 * split that is not): least squares over the inertias they touch, with a
 * tiny ridge that takes the smallest torques of an indeterminate split. */
static void peel_rest(const dtModel *m, dtData *d, const int *done, double *T) {
  int L2 = 2 * m->nelem, N = m->ninertia, nl = 0;
  int *col = malloc((size_t)(L2 + 1) * sizeof *col), *row = malloc((size_t)(N + 1) * sizeof *row);
  double *A = NULL, *G = NULL, *X = NULL, *b = NULL;
  if (!col || !row) goto out;
  for (int i = 0; i < N; i++) row[i] = -1;
  int nr = 0;
  for (int l = 0; l < L2; l++) {
    int nd[3];
    double co[3];
    int n = done[l] ? 0 : peel_link(m, d, l, nd, co);
    if (!n) continue;
    col[nl++] = l;
    for (int k = 0; k < n; k++)
      if (row[nd[k]] < 0) row[nd[k]] = nr++;
  }
  A = calloc((size_t)nr * nl + 1, sizeof *A);
  G = calloc((size_t)nl * nl + 1, sizeof *G);
  X = calloc((size_t)nl * nl + 1, sizeof *X);
  b = calloc((size_t)nr + nl + 1, sizeof *b);
  if (!A || !G || !X || !b) goto out;
  for (int c = 0; c < nl; c++) {
    int nd[3];
    double co[3];
    int n = peel_link(m, d, col[c], nd, co);
    for (int k = 0; k < n; k++) A[(size_t)row[nd[k]] * nl + c] = co[k];
  }
  for (int i = 0; i < N; i++)
    if (row[i] >= 0) b[row[i]] = d->tres[i];
  double dmax = 0;
  for (int a = 0; a < nl; a++)
    for (int c = 0; c < nl; c++) {
      double v = 0;
      for (int r = 0; r < nr; r++) v += A[(size_t)r * nl + a] * A[(size_t)r * nl + c];
      G[a * nl + c] = v;
      if (a == c) dmax = fmax(dmax, v);
    }
  for (int a = 0; a < nl; a++) G[a * nl + a] += 1e-12 * dmax;
  double *rhs = b + nr;
  for (int a = 0; a < nl; a++) {
    double v = 0;
    for (int r = 0; r < nr; r++) v += A[(size_t)r * nl + a] * b[r];
    rhs[a] = v;
  }
  if (dt_small_inverse(nl, G, X) == 0)
    for (int a = 0; a < nl; a++) {
      double v = 0;
      for (int c = 0; c < nl; c++) v += X[a * nl + c] * rhs[c];
      T[col[a]] = v;
    }
out:
  free(col);
  free(row);
  free(A);
  free(G);
  free(X);
  free(b);
}

/* Torques in the links by peeling: an inertia with one unresolved link
 * gives that link's torque from its balance (J alpha - tau = the links'
 * torques on it), which passes to the link's other nodes; what is left in
 * loops is solved together (peel_rest).  For models with three-node
 * constraints and generated elements, whose links form loops that a tree
 * does not cover (a planet's gear hangs on ring and carrier). */
static void links_peel(const dtModel *m, dtData *d) {
  int N = m->ninertia, E = m->nelem, L2 = 2 * E, nq = 0, open = 0;
  int *cnt = d->tseen, *queue = d->tord, *done = d->pdone;
  double *T = d->pT;
  for (int i = 0; i < N; i++) cnt[i] = 0;
  for (int l = 0; l < L2; l++) {
    int nd[3];
    double co[3];
    int n = peel_link(m, d, l, nd, co);
    done[l] = n == 0;
    T[l] = 0.0;
    open += n > 0;
    for (int k = 0; k < n; k++) cnt[nd[k]]++;
  }
  for (int i = 0; i < N; i++)
    if (cnt[i] == 1) queue[nq++] = i;
  for (int head = 0; head < nq && open > 0; head++) {
    int u = queue[head];
    if (cnt[u] != 1) continue;
    int l = -1, nd[3], n = 0;
    double co[3];
    for (int q = m->inc_ptr[u]; q < m->inc_ptr[u + 1] && l < 0; q++)
      for (int pass = 0; pass < 2 && l < 0; pass++) {
        int cand = m->inc_elem[q] + pass * E;
        if (done[cand] || !(n = peel_link(m, d, cand, nd, co))) continue;
        for (int k = 0; k < n; k++)
          if (nd[k] == u) l = cand;
      }
    if (l < 0) continue;
    double cu = 0;
    for (int k = 0; k < n; k++)
      if (nd[k] == u) cu = co[k];
    T[l] = d->tres[u] / cu;
    for (int k = 0; k < n; k++) {
      int v = nd[k];
      if (v != u) d->tres[v] -= co[k] * T[l];
      if (--cnt[v] == 1) queue[nq++] = v;
    }
    d->tres[u] = 0.0;
    done[l] = 1;
    open--;
  }
  if (open > 0) peel_rest(m, d, done, T);
  for (int e = 0; e < E; e++) {
    if (done[e] && !link_kind(m, d, e)) continue;
    d->linkT[e] = T[e] + 0.0;
    if (link_kind(m, d, e) == 4) d->lgQa[e] = T[E + e] + 0.0;
  }
}

double dt_elem_torque_on(const dtModel *m, const dtData *d, int e, int k) {
  const dtElem *el = &m->elem[e];
  int kind = link_kind(m, d, e);
  if (kind == 4) return k == 1 ? d->linkT[e] : k == 0 ? d->lgQa[e] : 0.0;
  if (kind) return k == 2 && kind != 3 ? 0.0 : link_coef(el, k) * d->linkT[e];
  const dtElemOut *o = &d->eo[e];
  if (k < 2) return el->rigid ? 0.0 : o->Q[k];
  return dt_elem_framed(el) ? -(o->Q[0] + o->Q[1]) : 0.0;
}

/* The torque of an element that stands for several (a planetary, a
 * differential): what it and the elements it generated apply on its `to`
 * node (the ring, the right output; on ground: the reaction). */
static double parent_torque(const dtModel *m, const dtData *d, int e) {
  const dtElem *el = &m->elem[e];
  int to = el->node[1];
  double T = dt_elem_torque_on(m, d, e, 1);
  for (int c = el->child0; c < el->child0 + el->nchild; c++) {
    const dtElem *ch = &m->elem[c];
    const int nd[3] = {ch->node[0], ch->node[1], ch->support};
    for (int k = 0; k < 3; k++)
      if (nd[k] == to) {
        T += dt_elem_torque_on(m, d, c, k);
        break;
      }
  }
  return T;
}

double dt_elem_reported_torque(const dtModel *m, const dtData *d, int e) {
  const dtElem *el = &m->elem[e];
  if (el->nchild) return parent_torque(m, d, e);
  int ss = el->stickslip ? d->ss_of[e] : -1;
  return (el->rigid || (ss >= 0 && d->ssmode[ss] == DT_SS_STUCK)) ? d->linkT[e] : d->eo[e].torque;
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
  if (m->peel) {
    links_peel(m, d);
    return;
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
  /* limits that follow a sensed torque may be 0 now and not later */
  L->engaged = L->eng > 0 && (L->ts > 0 || L->fwd > 0 || L->bwd > 0 || el->type->friction_sensed);
}

int dt_ss_sense_nodes(const dtModel *m, const dtElem *el, int nd[2], double f[2]) {
  const dtElem *mk = el->gen > 0 ? &m->elem[el->gen - 1] : NULL;
  if (mk && mk->tri && mk->support >= 0 && mk->cc[2] != 0.0 && mk->node[0] == el->node[0] &&
      mk->node[1] == el->node[1]) {
    /* the support's torque as the constraint passes it to from and to */
    nd[0] = mk->support;
    f[0] = -(mk->cc[0] + mk->cc[1]) / mk->cc[2];
    return 1;
  }
  int n = 0;
  for (int j = 0; j < 2; j++)
    if (el->node[j] >= 0) {
      nd[n] = el->node[j];
      f[n++] = 1.0;
    }
  return n;
}

double dt_ss_sensed(const dtModel *m, const dtData *d, const dtElem *el) {
  int nd[2];
  double f[2], s = 0;
  int n = dt_ss_sense_nodes(m, el, nd, f);
  for (int j = 0; j < n; j++) s += f[j] * d->tau[nd[j]];
  return s;
}

void dt_ss_limits_at(const dtModel *m, const dtData *d, const dtElem *el, double t, double wrel, dtSsLim *L) {
  dt_ss_limits(el, t, wrel, L);
  if (!el->type->friction_sensed) return;
  double dss = 0;
  el->type->friction_sensed(el, t, wrel, dt_ss_sensed(m, d, el), &L->ts, &L->dts, &dss, &L->fwd, &L->bwd);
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
