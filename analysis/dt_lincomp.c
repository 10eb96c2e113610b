/* dtsim: components of steady rotation over the linear coordinates and
 * their speed ratios (see dt_lin_internal.h), and dt_speed_ratios. */
#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "dt_lin_internal.h"
#include "dt_linear.h"

double dt_lin_elem_ratio(const dtElem *el) {
  if (el->rigid) return 0.0;
  if (el->stickslip) return 0.0;
  if (dt_lin_elem_tie(el)) return 0.0; /* a tie of three nodes */
  double r = el->type->kin_ratio ? el->type->kin_ratio(el) : 0.0;
  if (r == 0.0 && el->type->static_ratio) r = el->type->static_ratio(el);
  return r;
}

int dt_lin_elem_tie(const dtElem *el) { return el->has_tie && !el->rigid && el->support >= 0; }

/* A speed tie's nodes (from, to, support: -1 ground, or held by a locked
 * friction). */
static void tie_nodes(const dtLin *L, const dtElem *el, int nd[3]) {
  const int all[3] = {el->node[0], el->node[1], el->support};
  for (int k = 0; k < 3; k++) nd[k] = all[k] >= 0 && L->tn[all[k]] ? all[k] : -1;
}

void dt_lin_comp_free(dtLinComp *C) {
  free(C->comp);
  free(C->nfree);
  free(C->nb);
  free(C->grounded);
  free(C->ref);
  free(C->rho);
  memset(C, 0, sizeof *C);
}

static int root_of(const int *par, int a) {
  while (par[a] != a) a = par[a];
  return a;
}

/* Components by union-find over the ratio elements and multi-term inertias;
 * grounded flags of those tied to ground by a ratio element. */
static int comp_union(const dtModel *m, const dtLin *L, dtLinComp *C) {
  int n = L->n;
  int *par = malloc(((size_t)n + 1) * sizeof *par), *gr = calloc((size_t)n + 1, sizeof *gr);
  int *id = malloc(((size_t)n + 1) * sizeof *id);
  if (!par || !gr || !id) {
    free(par);
    free(gr);
    free(id);
    return -1;
  }
  for (int j = 0; j < n; j++) par[j] = j;
  for (int i = 0; i < m->ninertia; i++)
    for (int k = 1; k < L->tn[i]; k++) {
      int a = root_of(par, L->tj[i][0]), b = root_of(par, L->tj[i][k]);
      if (a != b) par[a] = b;
    }
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    if (dt_lin_elem_ratio(el) == 0.0) continue;
    int f = el->node[0], t = el->node[1];
    if (f >= 0 && L->tn[f] == 0) f = -1; /* held to ground by a locked friction */
    if (t >= 0 && L->tn[t] == 0) t = -1;
    if (f < 0 && t < 0) continue;
    if (f < 0 || t < 0) {
      int i = f >= 0 ? f : t;
      for (int k = 0; k < L->tn[i]; k++) gr[L->tj[i][k]] = 1;
      continue;
    }
    int a = root_of(par, L->tj[f][0]), b = root_of(par, L->tj[t][0]);
    if (a != b) par[a] = b;
  }
  /* three-node ties (a framed mesh, a compliant planetary): one component */
  for (int e = 0; e < m->nelem; e++) {
    int nd[3], first = -1;
    if (!dt_lin_elem_tie(&m->elem[e])) continue;
    tie_nodes(L, &m->elem[e], nd);
    for (int k = 0; k < 3; k++) {
      if (nd[k] < 0) continue;
      if (first < 0) first = L->tj[nd[k]][0];
      int a = root_of(par, first), b = root_of(par, L->tj[nd[k]][0]);
      if (a != b) par[a] = b;
    }
  }
  for (int j = 0; j < n; j++) id[j] = -1;
  int nc = 0;
  for (int j = 0; j < n; j++) {
    int r = root_of(par, j);
    if (id[r] < 0) id[r] = nc++;
    C->comp[j] = id[r];
  }
  C->nc = nc;
  C->grounded = calloc((size_t)nc + 1, sizeof *C->grounded);
  C->ref = malloc(((size_t)nc + 1) * sizeof *C->ref);
  if (C->grounded && C->ref)
    for (int j = 0; j < n; j++)
      if (gr[j]) C->grounded[C->comp[j]] = 1;
  free(par);
  free(gr);
  free(id);
  return C->grounded && C->ref ? 0 : -1;
}

/* Speed ratios by propagation through ratio elements, from each component's
 * first coordinate (grounded components: 0). */
static int comp_propagate(const dtModel *m, const dtLin *L, dtLinComp *C) {
  int n = L->n;
  int *set = calloc((size_t)n + 1, sizeof *set);
  if (!set) return -1;
  for (int c = 0; c < C->nc; c++) C->ref[c] = -1;
  for (int j = 0; j < n; j++) {
    C->rho[j] = 0.0;
    if (C->ref[C->comp[j]] < 0) {
      C->ref[C->comp[j]] = j;
      C->rho[j] = 1.0;
      set[j] = 1;
    }
  }
  for (int pass = 0, progress = 1; progress && pass < 4 * n + 4; pass++) {
    progress = 0;
    for (int e = 0; e < m->nelem; e++) {
      const dtElem *el = &m->elem[e];
      double r = dt_lin_elem_ratio(el);
      int f = el->node[0], t = el->node[1];
      if (r == 0.0 || f < 0 || t < 0 || L->tn[f] == 0 || L->tn[t] == 0) continue;
      /* w_t = r w_f, each a sum of terms; solve for a single unknown term */
      for (int side = 0; side < 2; side++) {
        int a = side ? t : f, b = side ? f : t; /* know a, find b */
        double ra = side ? 1.0 / r : r;         /* w_b = ra * w_a */
        int ok = 1;
        double wa = 0;
        for (int k = 0; k < L->tn[a] && ok; k++) {
          ok = set[L->tj[a][k]];
          wa += L->tc[a][k] * C->rho[L->tj[a][k]];
        }
        if (!ok) continue;
        int unk = -1, nunk = 0;
        double known = 0;
        for (int k = 0; k < L->tn[b]; k++) {
          if (set[L->tj[b][k]])
            known += L->tc[b][k] * C->rho[L->tj[b][k]];
          else {
            unk = k;
            nunk++;
          }
        }
        if (nunk != 1 || L->tc[b][unk] == 0.0) continue;
        int j = L->tj[b][unk];
        C->rho[j] = (ra * wa - known) / L->tc[b][unk];
        set[j] = 1;
        progress = 1;
      }
    }
  }
  for (int j = 0; j < n; j++)
    if (C->grounded[C->comp[j]]) C->rho[j] = 0.0;
  free(set);
  return 0;
}

/* Is element el a three-node speed tie in component c? */
static int tie_in(const dtLin *L, const dtLinComp *C, const dtElem *el, int c) {
  if (!dt_lin_elem_tie(el)) return 0;
  int nd[3];
  tie_nodes(L, el, nd);
  for (int k = 0; k < 3; k++)
    if (nd[k] >= 0) return C->comp[L->tj[nd[k]][0]] == c;
  return 0;
}

/* A component holding an inertia on several coordinates (a gear on a
 * supported housing) may turn freely although part of it is held: its
 * steady speed pattern is the null space of the speed ties, by SVD.
 * 0, -1 (memory or LAPACK) or -2 (more than one free rotation). */
static int comp_nullspace(const dtModel *m, const dtLin *L, dtLinComp *C, int c, int *id) {
  int n = L->n, nj = 0, nr = 0;
  for (int j = 0; j < n; j++)
    if (C->comp[j] == c) id[j] = nj++;
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    int i = el->node[0] >= 0 ? el->node[0] : el->node[1];
    if (dt_lin_elem_ratio(el) != 0.0 && i >= 0 && L->tn[i] && C->comp[L->tj[i][0]] == c) nr++;
    nr += tie_in(L, C, el, c);
  }
  int rows = nr > nj ? nr : nj, rc = 0;
  double *A = calloc((size_t)rows * nj + 1, sizeof *A), *S = calloc((size_t)nj + 1, sizeof *S);
  double *VT = calloc((size_t)nj * nj + 1, sizeof *VT), *sup = calloc((size_t)nj + 1, sizeof *sup);
  if (!A || !S || !VT || !sup) {
    rc = -1;
    goto out;
  }
  int r = 0;
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    double ra = dt_lin_elem_ratio(el);
    int i0 = el->node[0] >= 0 ? el->node[0] : el->node[1];
    if (ra == 0.0 || i0 < 0 || !L->tn[i0] || C->comp[L->tj[i0][0]] != c) continue;
    /* w_to - ra * w_from = 0 (ground: 0) */
    for (int side = 0; side < 2; side++) {
      int i = el->node[side];
      if (i < 0) continue;
      double f = side ? 1.0 : -ra;
      for (int k = 0; k < L->tn[i]; k++) A[(size_t)r * nj + id[L->tj[i][k]]] += f * L->tc[i][k];
    }
    r++;
  }
  /* tie[0] w_from + tie[1] w_to + tie[2] w_support = 0 */
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    if (!tie_in(L, C, el, c)) continue;
    int nd[3];
    tie_nodes(L, el, nd);
    for (int q = 0; q < 3; q++)
      for (int k = 0; nd[q] >= 0 && k < L->tn[nd[q]]; k++)
        A[(size_t)r * nj + id[L->tj[nd[q]][k]]] += el->tie[q] * L->tc[nd[q]][k];
    r++;
  }
  if (LAPACKE_dgesvd(LAPACK_ROW_MAJOR, 'N', 'A', rows, nj, A, nj, S, NULL, 1, VT, nj, sup) != 0) {
    rc = -1;
    goto out;
  }
  double smax = nj ? S[0] : 0;
  int rank = 0;
  for (int k = 0; k < nj; k++)
    if (S[k] > 1e-10 * smax && smax > 0) rank++;
  int nul = nj - rank;
  if (nul > DT_LIN_MAXFREE) {
    rc = -2;
    goto out;
  }
  C->grounded[c] = nul == 0;
  C->nfree[c] = nul;
  for (int j = 0; nul > 1 && j < n; j++)
    if (C->comp[j] == c)
      for (int q = 0; q < nul; q++) C->nb[j][q] = VT[(size_t)(nj - 1 - q) * nj + id[j]];
  int best = -1;
  for (int j = 0; j < n; j++) {
    if (C->comp[j] != c) continue;
    C->rho[j] = nul ? VT[(size_t)(nj - 1) * nj + id[j]] : 0.0;
    if (best < 0 || fabs(C->rho[j]) > fabs(C->rho[best])) best = j;
  }
  if (nul && best >= 0) {
    double s0 = C->rho[best];
    for (int j = 0; j < n; j++)
      if (C->comp[j] == c) {
        C->rho[j] /= s0;
        if (fabs(C->rho[j]) < 1e-13) C->rho[j] = 0.0;
      }
    C->ref[c] = best;
  }
out:
  free(A);
  free(S);
  free(VT);
  free(sup);
  return rc;
}

int dt_lin_components(const dtModel *m, const dtLin *L, dtLinComp *C) {
  int n = L->n;
  memset(C, 0, sizeof *C);
  C->comp = malloc(((size_t)n + 1) * sizeof *C->comp);
  C->rho = malloc(((size_t)n + 1) * sizeof *C->rho);
  int *multi = NULL, *id = malloc(((size_t)n + 1) * sizeof *id), rc = -1;
  if (!C->comp || !C->rho || !id || comp_union(m, L, C) || comp_propagate(m, L, C)) goto out;
  multi = calloc((size_t)C->nc + 1, sizeof *multi);
  C->nfree = calloc((size_t)C->nc + 1, sizeof *C->nfree);
  C->nb = calloc((size_t)n + 1, sizeof *C->nb);
  if (!multi || !C->nfree || !C->nb) goto out;
  for (int c = 0; c < C->nc; c++) C->nfree[c] = !C->grounded[c];
  for (int i = 0; i < m->ninertia; i++)
    if (L->tn[i] > 1) multi[C->comp[L->tj[i][0]]] = 1;
  for (int e = 0; e < m->nelem; e++)
    for (int c = 0; c < C->nc; c++)
      if (tie_in(L, C, &m->elem[e], c)) multi[c] = 1;
  rc = 0;
  for (int c = 0; c < C->nc && !rc; c++)
    if (multi[c]) rc = comp_nullspace(m, L, C, c, id);
out:
  free(multi);
  free(id);
  if (rc) dt_lin_comp_free(C);
  return rc;
}

int dt_speed_ratios(const dtModel *m, int ref, double *ratio, dtError *err) {
  dtLin L;
  int rc = dt_lin_build(m, &L, err, NULL);
  if (rc) return rc;
  dtLinComp C;
  if ((rc = dt_lin_components(m, &L, &C))) {
    dt_lin_free(&L);
    return rc == -2 ? dt_error_set(err, DT_ERR_INPUT, m->file, 0, 0, NULL,
                                   "a part of the network has more than %d independent free rotations",
                                   DT_LIN_MAXFREE)
                    : dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  }
  for (int c = 0; c < C.nc; c++)
    if (C.nfree[c] > 1) {
      dt_lin_comp_free(&C);
      dt_lin_free(&L);
      return dt_error_set(err, DT_ERR_INPUT, m->file, 0, 0, NULL,
                          "speed ratios: a part of the network has more than one independent free "
                          "rotation (e.g. an open differential): its speeds follow from the operating point");
    }
  double wr = dt_lin_val(&L, ref, C.rho);
  int cref = L.tn[ref] ? C.comp[L.tj[ref][0]] : -1;
  for (int i = 0; i < m->ninertia; i++) {
    int ci = L.tn[i] ? C.comp[L.tj[i][0]] : -2;
    ratio[i] = (ci == cref && wr != 0.0) ? dt_lin_val(&L, i, C.rho) / wr : 0.0;
  }
  dt_lin_comp_free(&C);
  dt_lin_free(&L);
  return 0;
}

double dt_excite_ratio(const dtElem *el, const double *ratio) {
  double a = el->node[0] >= 0 ? ratio[el->node[0]] : 0.0;
  if (dt_elem_framed(el)) a -= ratio[el->support];
  return fabs(a);
}

void dt_lin_groups_free(dtLinGroups *G) {
  free(G->grp);
  free(G->lead);
  free(G->consistent);
  free(G->sig);
  memset(G, 0, sizeof *G);
}

/* Component of inertia i (-1: held, or a grounded component). */
static int free_comp(const dtLin *L, const dtLinComp *C, int i) {
  if (i < 0 || L->tn[i] == 0) return -1;
  int c = C->comp[L->tj[i][0]];
  return C->grounded[c] ? -1 : c;
}

/* Does element e join two free components through a speed tangent? */
static int joins(const dtLinEv *v, const dtLinComp *C, int e, int *ca, int *cb) {
  const dtElem *el = &v->m->elem[e];
  const double *x = v->Ce[e];
  if (el->rigid || v->L->locked[e] || (x[1] == 0 && x[2] == 0)) return 0;
  *ca = free_comp(v->L, C, el->node[0]);
  *cb = free_comp(v->L, C, el->node[1]);
  return *ca >= 0 && *cb >= 0 && *ca != *cb;
}

/* Speeds of the components in their group's common motion, from the lead
 * outwards through the joining elements; a loop that disagrees (or a
 * joining element at a standing node) makes the group inconsistent. */
static void group_speeds(const dtLinEv *v, const dtLinComp *C, dtLinGroups *G, int *set) {
  const dtModel *m = v->m;
  for (int c = 0; c < C->nc; c++) {
    set[c] = 0;
    G->sig[c] = 0.0;
  }
  for (int g = 0; g < G->ng; g++) {
    G->consistent[g] = 1;
    G->sig[G->lead[g]] = 1.0;
    set[G->lead[g]] = 1;
  }
  for (int pass = 0, progress = 1; pass <= C->nc && progress; pass++) {
    progress = 0;
    for (int e = 0; e < m->nelem; e++) {
      int ca, cb;
      if (!joins(v, C, e, &ca, &cb)) continue;
      const dtElem *el = &m->elem[e];
      double ra = dt_lin_val(v->L, el->node[0], C->rho), rb = dt_lin_val(v->L, el->node[1], C->rho);
      int g = G->grp[ca];
      if (set[ca] && set[cb]) {
        double a = ra * G->sig[ca], b = rb * G->sig[cb];
        if (fabs(a - b) > 1e-9 * (fabs(a) + fabs(b))) G->consistent[g] = 0;
      } else if (set[ca] || set[cb]) {
        int known = set[ca] ? ca : cb, other = set[ca] ? cb : ca;
        double rk = set[ca] ? ra : rb, ro = set[ca] ? rb : ra;
        if (ro == 0.0) {
          if (rk != 0.0) G->consistent[g] = 0;
          continue;
        }
        G->sig[other] = rk * G->sig[known] / ro;
        set[other] = 1;
        progress = 1;
      }
    }
  }
}

int dt_lin_groups(const dtLinEv *v, const dtLinComp *C, int prefer, dtLinGroups *G) {
  const dtModel *m = v->m;
  int nc = C->nc;
  memset(G, 0, sizeof *G);
  int *par = malloc(((size_t)nc + 1) * sizeof *par), *set = malloc(((size_t)nc + 1) * sizeof *set);
  G->grp = malloc(((size_t)nc + 1) * sizeof *G->grp);
  G->lead = malloc(((size_t)nc + 1) * sizeof *G->lead);
  G->consistent = calloc((size_t)nc + 1, sizeof *G->consistent);
  G->sig = calloc((size_t)nc + 1, sizeof *G->sig);
  if (!par || !set || !G->grp || !G->lead || !G->consistent || !G->sig) {
    free(par);
    free(set);
    dt_lin_groups_free(G);
    return -1;
  }
  for (int c = 0; c < nc; c++) par[c] = c;
  for (int e = 0; e < m->nelem; e++) {
    int ca, cb;
    if (!joins(v, C, e, &ca, &cb)) continue;
    int a = root_of(par, ca), b = root_of(par, cb);
    if (a != b) par[a] = b;
  }
  int pc = free_comp(v->L, C, prefer);
  for (int c = 0; c < nc; c++) G->grp[c] = -1;
  for (int c = 0; c < nc; c++) {
    if (C->grounded[c]) continue;
    int r = root_of(par, c);
    if (G->grp[r] < 0) G->grp[r] = G->ng++;
    G->grp[c] = G->grp[r];
  }
  /* the lead: prefer's component, else the group's first one */
  for (int g = 0; g < G->ng; g++) {
    G->lead[g] = -1;
    for (int c = 0; c < nc && G->lead[g] < 0; c++)
      if (G->grp[c] == g) G->lead[g] = c;
  }
  if (pc >= 0) G->lead[G->grp[pc]] = pc;
  group_speeds(v, C, G, set);
  free(par);
  free(set);
  return 0;
}
