/* dtsim: linear coordinates, triplet matrices and the evaluation of the
 * elements at a linear state, for the operating point and the modes (see
 * dt_lin_internal.h). */
#include <klu.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "dt_lin_internal.h"

#include "../models/dt_structure.h"

double dt_lin_time(const dtModel *m) { return m->sim.t_end > 0 ? m->sim.t_end : 1.0; }

void dt_lin_free(dtLin *L) {
  free(L->pc);
  free(L->g);
  free(L->tn);
  free(L->tj);
  free(L->tc);
  free(L->locked);
  free(L->slipping);
  memset(L, 0, sizeof *L);
}

/* root r of a with q_a = fa * q_r */
static int uf_find(const int *par, const double *f, int a, double *fa) {
  double acc = 1.0;
  while (par[a] != a) {
    acc *= f[a];
    a = par[a];
  }
  *fa = acc;
  return a;
}

/* Is a stick-slip element engaged in the long run and able to hold a torque? */
static int ss_can_lock(const dtModel *m, const dtElem *el) {
  double t = dt_lin_time(m);
  if (el->lossy) return 0;
  if (el->type->engagement && !(el->type->engagement(el, t) > 0)) return 0;
  if (!el->type->friction) return 0;
  double ts = 0, dts = 0, fwd = 0, bwd = 0;
  el->type->friction(el, t, 0.0, &ts, &dts, &fwd, &bwd);
  return fwd > 0 || bwd > 0;
}

/* Union of the bodies that locked stick-slip elements join (par, f), and
 * the locked / slipping flags. */
/* A stick-slip element on an inertia of several coordinates (models with
 * three-node constraints): stuck, it ties at most two bodies; as a two-node
 * lock of bodies ba, bc with q_ba = (sc / sa) q_bc, or held (*ba only). */
static int multi_tie(const dtModel *m, const dtElem *el, int *ba, double *sa, int *bc, double *sc) {
  int tb[2 * DT_MAXTERM];
  double ts[2 * DT_MAXTERM];
  int n = dt_model_wrel_terms(m, el, tb, ts);
  *ba = n > 0 ? tb[0] : -1;
  *sa = n > 0 ? ts[0] : 0.0;
  *bc = n > 1 ? tb[1] : -1;
  *sc = n > 1 ? -ts[1] : 0.0;
  return n;
}

static int on_multi(const dtModel *m, const dtElem *el) {
  for (int j = 0; j < 2; j++)
    if (el->node[j] >= 0 && m->inertia[el->node[j]].nt > 1) return 1;
  return 0;
}

static void lock_multi(const dtModel *m, dtLin *L, int e, int want, const int *lock, int *par, double *f) {
  int ba, bc;
  double sa, sc;
  int n = multi_tie(m, &m->elem[e], &ba, &sa, &bc, &sc);
  if (want && n == 2) {
    double fa, fc;
    int ra = uf_find(par, f, ba, &fa), rc = uf_find(par, f, bc, &fc);
    if (ra != rc) {
      par[ra] = rc;
      f[ra] = sc * fc / (sa * fa);
    }
    L->locked[e] = 1;
  } else if (want && lock && n == 1) {
    L->locked[e] = 1; /* held */
  } else {
    L->slipping[e] = 1;
  }
}

static void lock_bodies(const dtModel *m, dtLin *L, const int *lock, int *par, double *f) {
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    if (!el->stickslip || el->rigid) continue;
    int a = el->node[0], c = el->node[1];
    int want = lock ? lock[e] : ss_can_lock(m, el);
    if (m->peel && on_multi(m, el)) {
      lock_multi(m, L, e, want, lock, par, f);
      continue;
    }
    if (want && lock && (a < 0 || c < 0)) {
      int i = a >= 0 ? a : c;
      if (i >= 0 && m->inertia[i].nt == 1) {
        L->locked[e] = 1; /* held: its body gets no coordinate */
        continue;
      }
    }
    if (a >= 0 && c >= 0 && m->inertia[a].nt == 1 && m->inertia[c].nt == 1 && want) {
      /* s_a q_ba = s_c q_bc */
      double fa, fc;
      int ra = uf_find(par, f, m->inertia[a].body, &fa), rc = uf_find(par, f, m->inertia[c].body, &fc);
      if (ra != rc) {
        /* q_ra = q_ba / fa = (s_c / s_a) q_bc / fa = (s_c fc / (s_a fa)) q_rc */
        par[ra] = rc;
        f[ra] = m->inertia[c].s * fc / (m->inertia[a].s * fa);
      } /* else: closes a loop of locked links (redundant) */
      L->locked[e] = 1;
    } else {
      L->slipping[e] = 1;
    }
  }
}

/* Coordinates of the union roots (held bodies: none) and the terms of every
 * inertia's angle. */
static void lin_terms(const dtModel *m, dtLin *L, const int *par, const double *f, int *root_id) {
  int B = m->nbody, n = 0;
  for (int b = 0; b < B; b++) root_id[b] = -1;
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    if (!L->locked[e]) continue;
    double fb;
    if (m->peel && on_multi(m, el)) {
      int ba, bc;
      double sa, sc;
      if (multi_tie(m, el, &ba, &sa, &bc, &sc) == 1) root_id[uf_find(par, f, ba, &fb)] = -2;
      continue;
    }
    if (el->node[0] >= 0 && el->node[1] >= 0) continue;
    int i = el->node[0] >= 0 ? el->node[0] : el->node[1];
    root_id[uf_find(par, f, m->inertia[i].body, &fb)] = -2; /* held to ground */
  }
  for (int b = 0; b < B; b++) {
    double fb;
    int r = uf_find(par, f, b, &fb);
    if (root_id[r] == -2) {
      L->pc[b] = -1;
      L->g[b] = 0.0;
      continue;
    }
    if (root_id[r] < 0) root_id[r] = n++;
    L->pc[b] = root_id[r];
    L->g[b] = fb;
  }
  L->n = n;
  for (int i = 0; i < m->ninertia; i++) {
    const dtInertia *in = &m->inertia[i];
    int nt = 0;
    for (int k = 0; k < in->nt; k++) {
      int j = L->pc[in->tb[k]];
      if (j < 0) continue; /* held */
      double c = in->ts[k] * L->g[in->tb[k]];
      int found = 0;
      for (int q = 0; q < nt; q++)
        if (L->tj[i][q] == j) {
          L->tc[i][q] += c;
          found = 1;
        }
      if (!found) {
        L->tj[i][nt] = j;
        L->tc[i][nt] = c;
        nt++;
      }
    }
    L->tn[i] = nt;
  }
}

int dt_lin_build(const dtModel *m, dtLin *L, dtError *err, const int *lock) {
  int B = m->nbody, N = m->ninertia, E = m->nelem;
  memset(L, 0, sizeof *L);
  L->pc = malloc(((size_t)B + 1) * sizeof *L->pc);
  L->g = malloc(((size_t)B + 1) * sizeof *L->g);
  L->tn = calloc((size_t)N + 1, sizeof *L->tn);
  L->tj = calloc((size_t)N + 1, sizeof *L->tj);
  L->tc = calloc((size_t)N + 1, sizeof *L->tc);
  L->locked = calloc((size_t)E + 1, sizeof *L->locked);
  L->slipping = calloc((size_t)E + 1, sizeof *L->slipping);
  int *par = malloc(((size_t)B + 1) * sizeof *par), *root_id = malloc(((size_t)B + 1) * sizeof *root_id);
  double *f = malloc(((size_t)B + 1) * sizeof *f);
  if (!L->pc || !L->g || !L->tn || !L->tj || !L->tc || !L->locked || !L->slipping || !par || !f || !root_id) {
    free(par);
    free(f);
    free(root_id);
    dt_lin_free(L);
    return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  }
  for (int b = 0; b < B; b++) {
    par[b] = b;
    f[b] = 1.0;
  }
  lock_bodies(m, L, lock, par, f);
  lin_terms(m, L, par, f, root_id);
  free(par);
  free(f);
  free(root_id);
  return 0;
}

int dt_lin_port(const dtModel *m, const dtLin *L, const dtElem *el, int j, int *tj, double *tc) {
  int n = 0;
  for (int pass = 0; pass < 2; pass++) {
    int i = pass ? (dt_elem_framed(el) ? el->support : -1) : el->node[j];
    if (i < 0) continue;
    for (int k = 0; k < L->tn[i]; k++) {
      int q = 0;
      while (q < n && tj[q] != L->tj[i][k]) q++;
      if (q == n) {
        tj[n] = L->tj[i][k];
        tc[n++] = 0.0;
      }
      tc[q] += pass ? -L->tc[i][k] : L->tc[i][k];
    }
  }
  (void)m;
  return n;
}

void dt_lin_elem_kin(const dtLinEv *v, const dtElem *el, dtKin *k) {
  k->t = dt_lin_time(v->m);
  for (int j = 0; j < 2; j++) {
    int i = el->node[j];
    k->th[j] = i >= 0 ? v->th[i] : 0.0;
    k->w[j] = i >= 0 ? v->w[i] : 0.0;
  }
  if (dt_elem_framed(el)) dt_elem_kin_frame(k, v->th[el->support], v->w[el->support]);
}

/* ---- triplets -> CSC ---- */

int dt_trip_add(dtTrip *t, int r, int c, double v) {
  if (t->n == t->cap) {
    int nc = t->cap ? 2 * t->cap : 1024;
    int *nr = realloc(t->r, (size_t)nc * sizeof *nr);
    if (!nr) return -1;
    t->r = nr;
    int *ncc = realloc(t->c, (size_t)nc * sizeof *ncc);
    if (!ncc) return -1;
    t->c = ncc;
    double *nv = realloc(t->v, (size_t)nc * sizeof *nv);
    if (!nv) return -1;
    t->v = nv;
    t->cap = nc;
  }
  t->r[t->n] = r;
  t->c[t->n] = c;
  t->v[t->n] = v;
  t->n++;
  return 0;
}

void dt_trip_free(dtTrip *t) {
  free(t->r);
  free(t->c);
  free(t->v);
  memset(t, 0, sizeof *t);
}

int dt_csc_build(const dtTrip *t, int n, int **Ap, int **Ai, double **Ax) {
  int tot = t->n + n;
  int *cnt = calloc((size_t)n + 1, sizeof *cnt), *p = malloc(((size_t)n + 1) * sizeof *p);
  /* ri, rv zeroed: every slot is written by the counting sort below, but the
   * analyzer cannot follow it */
  int *ri = calloc((size_t)tot, sizeof *ri), *mark = malloc((size_t)n * sizeof *mark);
  int *np_ = malloc(((size_t)n + 1) * sizeof *np_);
  double *rv = calloc((size_t)tot, sizeof *rv);
  if (!cnt || !p || !ri || !rv || !mark || !np_) {
    free(cnt);
    free(p);
    free(ri);
    free(rv);
    free(mark);
    free(np_);
    return -1;
  }
  for (int k = 0; k < t->n; k++) cnt[t->c[k]]++;
  for (int j = 0; j < n; j++) cnt[j]++;
  p[0] = 0;
  for (int j = 0; j < n; j++) p[j + 1] = p[j] + cnt[j];
  int *pos = cnt;
  for (int j = 0; j < n; j++) pos[j] = p[j];
  for (int j = 0; j < n; j++) {
    ri[pos[j]] = j; /* the diagonal */
    rv[pos[j]] = 0.0;
    pos[j]++;
  }
  for (int k = 0; k < t->n; k++) {
    int j = t->c[k];
    ri[pos[j]] = t->r[k];
    rv[pos[j]] = t->v[k];
    pos[j]++;
  }
  /* sum duplicates per column */
  for (int i = 0; i < n; i++) mark[i] = -1;
  int w = 0;
  for (int j = 0; j < n; j++) {
    np_[j] = w;
    int start = w;
    for (int k = p[j]; k < p[j + 1]; k++) {
      int r = ri[k];
      if (mark[r] >= start)
        rv[mark[r]] += rv[k];
      else {
        mark[r] = w;
        ri[w] = r;
        rv[w] = rv[k];
        w++;
      }
    }
  }
  np_[n] = w;
  free(cnt);
  free(p);
  free(mark);
  *Ap = np_;
  *Ai = ri;
  *Ax = rv;
  return 0;
}

int dt_klu_solve_trip(int n, const dtTrip *t, double *rhs) {
  int *Ap = NULL, *Ai = NULL;
  double *Ax = NULL;
  if (dt_csc_build(t, n, &Ap, &Ai, &Ax)) return -1;
  klu_common C;
  klu_defaults(&C);
  klu_symbolic *S = klu_analyze(n, Ap, Ai, &C);
  klu_numeric *Nm = S ? klu_factor(Ap, Ai, Ax, S, &C) : NULL;
  int ok = Nm && klu_solve(S, Nm, n, 1, rhs, &C);
  if (Nm) klu_free_numeric(&Nm, &C);
  if (S) klu_free_symbolic(&S, &C);
  free(Ap);
  free(Ai);
  free(Ax);
  return ok ? 0 : -1;
}

/* ---- evaluation at a linear state ---- */

int dt_lin_ev_alloc(dtLinEv *v, const dtModel *m, const dtLin *L) {
  memset(v, 0, sizeof *v);
  v->m = m;
  v->L = L;
  size_t N = (size_t)m->ninertia + 1, E = (size_t)m->nelem + 1;
  v->ms = calloc((size_t)m->nms + 1, sizeof *v->ms);
  v->th = calloc(N, sizeof *v->th);
  v->w = calloc(N, sizeof *v->w);
  v->tau = calloc(N, sizeof *v->tau);
  v->eT = calloc(E, sizeof *v->eT);
  v->erel = calloc(E, sizeof *v->erel);
  v->econ = calloc(E, sizeof *v->econ);
  v->eQ = calloc(E, sizeof *v->eQ);
  v->Ke = calloc(E, sizeof *v->Ke);
  v->Ce = calloc(E, sizeof *v->Ce);
  v->load_scale = 1.0;
  return (v->ms && v->th && v->w && v->tau && v->eT && v->erel && v->econ && v->eQ && v->Ke && v->Ce) ? 0
                                                                                                      : -1;
}

void dt_lin_ev_free(dtLinEv *v) {
  free(v->ms);
  free(v->th);
  free(v->w);
  free(v->tau);
  free(v->eT);
  free(v->erel);
  free(v->econ);
  free(v->eQ);
  free(v->Ke);
  free(v->Ce);
  memset(v, 0, sizeof *v);
}

void dt_lin_ev_kin(dtLinEv *v, const double *p, const double *pw) {
  for (int i = 0; i < v->m->ninertia; i++) {
    v->th[i] = dt_lin_val(v->L, i, p);
    v->w[i] = dt_lin_val(v->L, i, pw);
  }
}

void dt_lin_ev_force(const dtLinEv *v, double *R) {
  memset(R, 0, (size_t)v->L->n * sizeof *R);
  for (int i = 0; i < v->m->ninertia; i++)
    for (int k = 0; k < v->L->tn[i]; k++) R[v->L->tj[i][k]] += v->L->tc[i][k] * v->tau[i];
}

/* A slipping Coulomb friction at the sign of the relative speed; none at rest. */
static void ev_slipping(dtLinEv *v, int e, const dtKin *k, dtElemOut *o) {
  const dtElem *el = &v->m->elem[e];
  double wr = k->w[0] - k->w[1], ts = 0, dts = 0, fwd = 0, bwd = 0;
  int eng = !el->type->engagement || el->type->engagement(el, k->t) > 0;
  if (eng && el->type->friction && wr != 0.0) {
    el->type->friction(el, k->t, fabs(wr), &ts, &dts, &fwd, &bwd);
    double T = wr > 0 ? ts : -ts;
    o->Q[0] = -T;
    o->Q[1] = T;
    o->torque = T;
    v->Ce[e][0] = dts;
    v->Ce[e][1] = -dts;
    v->Ce[e][2] = -dts;
    v->Ce[e][3] = dts;
  }
  o->rel = k->th[0] - k->th[1];
}

/* Tangent on the side the load is on: move the relative angle a hair in the
 * direction of the transmitted torque; unloaded: the softer of the two sides
 * (a zero-backlash mesh at delta = 0 is stiff on both; a spline on a kink is
 * not loaded). */
static void ev_loaded_side(const dtElem *el, const dtKin *k, double *ms, dtElemOut *o,
                           int (*ev)(const dtElem *, const dtKin *, const double *, dtElemOut *)) {
  double sg = o->torque > 0 ? 1.0 : o->torque < 0 ? -1.0 : 0.0;
  double best = HUGE_VAL;
  for (int sd = 0; sd < 2; sd++) {
    double dir = sg != 0.0 ? sg : (sd ? -1.0 : 1.0);
    if (sg != 0.0 && sd) break;
    dtKin k2 = *k;
    double eps = 1e-10 * (1.0 + fabs(k->th[0]));
    k2.th[0] += dir * eps;
    k2.w[0] = k->w[1] + dir * 1e-30; /* direction of motion for brackets */
    if (el->type->update && el->nms) el->type->update(el, &k2, ms);
    dtElemOut o2;
    memset(&o2, 0, sizeof o2);
    if (ev(el, &k2, ms, &o2) == 0) {
      double stiff = fabs(o2.dQ[0][0]) + fabs(o2.dQ[1][1]);
      if (stiff < best) {
        best = stiff;
        memcpy(o->dQ, o2.dQ, sizeof o->dQ);
        o->contact = o2.contact;
      }
    }
  }
}

int dt_lin_ev_elems(dtLinEv *v) {
  const dtModel *m = v->m;
  double t = dt_lin_time(m);
  memset(v->tau, 0, (size_t)m->ninertia * sizeof *v->tau);
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    memset(v->Ke[e], 0, sizeof v->Ke[e]);
    memset(v->Ce[e], 0, sizeof v->Ce[e]);
    v->eT[e] = 0;
    v->erel[e] = 0;
    v->econ[e] = NAN;
    v->eQ[e][0] = v->eQ[e][1] = 0.0;
    if (el->rigid || v->L->locked[e]) continue;
    dtKin k;
    dt_lin_elem_kin(v, el, &k);
    k.t = t;
    dtElemOut o;
    memset(&o, 0, sizeof o);
    if (el->stickslip) {
      ev_slipping(v, e, &k, &o);
    } else {
      double *ms = v->ms + m->ms_off[e];
      if (el->type->update && el->nms) el->type->update(el, &k, ms);
      int (*ev)(const dtElem *, const dtKin *, const double *, dtElemOut *) =
          el->type->eval_mean ? el->type->eval_mean : el->type->eval;
      int rc = ev(el, &k, ms, &o);
      if (rc) return rc;
      if (v->side) ev_loaded_side(el, &k, ms, &o, ev);
      for (int i = 0; i < 2; i++)
        for (int j = 0; j < 2; j++) {
          v->Ke[e][2 * i + j] = -o.dQ[i][j];
          v->Ce[e][2 * i + j] = -o.dQ[i][2 + j];
        }
      v->econ[e] = o.contact;
    }
    v->eT[e] = o.torque;
    v->erel[e] = o.rel;
    v->eQ[e][0] = o.Q[0];
    v->eQ[e][1] = o.Q[1];
    if (el->node[0] >= 0) v->tau[el->node[0]] += o.Q[0];
    if (el->node[1] >= 0) v->tau[el->node[1]] += o.Q[1];
    if (dt_elem_framed(el)) v->tau[el->support] -= o.Q[0] + o.Q[1];
  }
  for (int l = 0; l < m->nload; l++)
    v->tau[m->load[l].inertia] += v->load_scale * dt_signal_mean(&m->load[l].torque);
  return 0;
}

/* T' X T of a framed element through its ports (node less support). */
static int assemble_ports(const dtLinEv *v, const dtElem *el, const double *x, double s, dtTrip *tr) {
  int tj[2][4 * DT_MAXTERM], np[2];
  double tc[2][4 * DT_MAXTERM];
  for (int j = 0; j < 2; j++) np[j] = dt_lin_port(v->m, v->L, el, j, tj[j], tc[j]);
  for (int a = 0; a < 2; a++)
    for (int b = 0; b < 2; b++) {
      double xv = s * x[2 * a + b];
      if (xv == 0.0) continue;
      for (int ka = 0; ka < np[a]; ka++)
        for (int kb = 0; kb < np[b]; kb++)
          if (dt_trip_add(tr, tj[a][ka], tj[b][kb], tc[a][ka] * xv * tc[b][kb])) return -1;
    }
  return 0;
}

int dt_lin_assemble(const dtLinEv *v, double (*X)[4], double s, dtTrip *tr) {
  const dtModel *m = v->m;
  const dtLin *L = v->L;
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    const double *x = X[e];
    if (x[0] == 0 && x[1] == 0 && x[2] == 0 && x[3] == 0) continue;
    if (dt_elem_framed(el)) {
      if (assemble_ports(v, el, x, s, tr)) return -1;
      continue;
    }
    for (int a = 0; a < 2; a++) {
      int ia = el->node[a];
      if (ia < 0) continue;
      for (int b = 0; b < 2; b++) {
        int ib = el->node[b];
        if (ib < 0) continue;
        double xv = s * x[2 * a + b];
        if (xv == 0.0) continue;
        for (int ka = 0; ka < L->tn[ia]; ka++)
          for (int kb = 0; kb < L->tn[ib]; kb++)
            if (dt_trip_add(tr, L->tj[ia][ka], L->tj[ib][kb], L->tc[ia][ka] * xv * L->tc[ib][kb])) return -1;
      }
    }
  }
  return 0;
}

int dt_lin_assemble_mass(const dtModel *m, const dtLin *L, dtTrip *tr) {
  for (int i = 0; i < m->ninertia; i++) {
    double J = m->inertia[i].J;
    if (J == 0.0) continue;
    for (int a = 0; a < L->tn[i]; a++)
      for (int b = 0; b < L->tn[i]; b++)
        if (dt_trip_add(tr, L->tj[i][a], L->tj[i][b], L->tc[i][a] * J * L->tc[i][b])) return -1;
  }
  return 0;
}
