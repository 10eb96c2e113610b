/* dtsim: operating point and linearised modes (see dt_linear.h). */
#include "dt_linear.h"

#include <klu.h>
#include <lapacke.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../elements/dt_element.h"
#include "../solver/dt_sim.h"

/* ---- linear coordinates ----
 * Bodies joined by locked clutches share one linear coordinate:
 * q_b = g_b * p_{pc_b}.  An inertia's angle is then theta_i = sum_k c_k p_{j_k}. */
typedef struct Lin {
  int n;                    /* linear coordinates */
  int *pc;                  /* per body: coordinate */
  double *g;                /* per body: factor */
  int *tn;                  /* per inertia: terms */
  int (*tj)[DT_MAXTERM];    /* per inertia: coordinates */
  double (*tc)[DT_MAXTERM]; /* per inertia: factors */
  int *locked;              /* per element */
  int *slipping;            /* per element: stick-slip element that slips (or holds nothing) */
} Lin;

static void lin_free(Lin *L) {
  free(L->pc);
  free(L->g);
  free(L->tn);
  free(L->tj);
  free(L->tc);
  free(L->locked);
  free(L->slipping);
  memset(L, 0, sizeof *L);
}

static int uf_find(int *par, double *f, int a, double *fa) {
  /* returns root r with q_a = fa * q_r */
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
  double t = m->sim.t_end > 0 ? m->sim.t_end : 1.0;
  if (el->lossy) return 0;
  if (el->type->engagement && !(el->type->engagement(el, t) > 0)) return 0;
  if (!el->type->friction) return 0;
  double ts = 0, dts = 0, fwd = 0, bwd = 0;
  el->type->friction(el, t, 0.0, &ts, &dts, &fwd, &bwd);
  return fwd > 0 || bwd > 0;
}

/* lock: NULL (engaged clutches between two inertias lock) or a per element
 * flag of the stick-slip elements to lock, to ground too (held bodies have
 * no coordinate). */
static int lin_build(const dtModel *m, Lin *L, dtError *err, const int *lock) {
  int B = m->nbody, N = m->ninertia, E = m->nelem;
  memset(L, 0, sizeof *L);
  L->pc = malloc(((size_t)B + 1) * sizeof *L->pc);
  L->g = malloc(((size_t)B + 1) * sizeof *L->g);
  L->tn = calloc((size_t)N + 1, sizeof *L->tn);
  L->tj = calloc((size_t)N + 1, sizeof *L->tj);
  L->tc = calloc((size_t)N + 1, sizeof *L->tc);
  L->locked = calloc((size_t)E + 1, sizeof *L->locked);
  L->slipping = calloc((size_t)E + 1, sizeof *L->slipping);
  int *par = malloc(((size_t)B + 1) * sizeof *par);
  double *f = malloc(((size_t)B + 1) * sizeof *f);
  if (!L->pc || !L->g || !L->tn || !L->tj || !L->tc || !L->locked || !L->slipping || !par || !f) {
    free(par);
    free(f);
    lin_free(L);
    return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  }
  for (int b = 0; b < B; b++) {
    par[b] = b;
    f[b] = 1.0;
  }
  for (int e = 0; e < E; e++) {
    const dtElem *el = &m->elem[e];
    if (!el->stickslip || el->rigid) continue;
    int a = el->node[0], c = el->node[1];
    int want = lock ? lock[e] : ss_can_lock(m, el);
    if (want && lock && (a < 0 || c < 0)) {
      int i = a >= 0 ? a : c;
      if (i >= 0 && m->inertia[i].nt == 1) {
        L->locked[e] = 1;
        continue;
      } /* held: below */
    }
    if (a >= 0 && c >= 0 && m->inertia[a].nt == 1 && m->inertia[c].nt == 1 && want) {
      /* s_a q_ba = s_c q_bc */
      double fa, fc;
      int ra = uf_find(par, f, m->inertia[a].body, &fa), rc = uf_find(par, f, m->inertia[c].body, &fc);
      if (ra != rc) {
        /* q_ra = q_ba / fa = (s_c / s_a) q_bc / fa = (s_c fc / (s_a fa)) q_rc */
        par[ra] = rc;
        f[ra] = m->inertia[c].s * fc / (m->inertia[a].s * fa);
        L->locked[e] = 1;
      } else {
        L->locked[e] = 1; /* closes a loop of locked links: redundant */
      }
    } else {
      L->slipping[e] = 1;
    }
  }
  int n = 0;
  int *root_id = malloc(((size_t)B + 1) * sizeof *root_id);
  if (!root_id) {
    free(par);
    free(f);
    lin_free(L);
    return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  }
  for (int b = 0; b < B; b++) root_id[b] = -1;
  for (int e = 0; e < E; e++) {
    const dtElem *el = &m->elem[e];
    if (!L->locked[e] || (el->node[0] >= 0 && el->node[1] >= 0)) continue;
    double fb;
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
  for (int i = 0; i < N; i++) {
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
  free(par);
  free(f);
  free(root_id);
  return 0;
}

static inline double lin_val(const Lin *L, int i, const double *p) {
  double v = 0;
  for (int k = 0; k < L->tn[i]; k++) v += L->tc[i][k] * p[L->tj[i][k]];
  return v;
}

/* ---- triplets -> CSC ---- */
typedef struct Trip {
  int n, cap;
  int *r, *c;
  double *v;
} Trip;

static int trip_add(Trip *t, int r, int c, double v) {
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
static void trip_free(Trip *t) {
  free(t->r);
  free(t->c);
  free(t->v);
  memset(t, 0, sizeof *t);
}

/* CSC of an n x n matrix from triplets, duplicates summed, diagonal always present. */
static int csc_build(const Trip *t, int n, int **Ap, int **Ai, double **Ax) {
  int *cnt = calloc((size_t)n + 1, sizeof *cnt);
  int *p = malloc(((size_t)n + 1) * sizeof *p);
  int tot = t->n + n;
  int *ri = malloc((size_t)tot * sizeof *ri);
  double *rv = malloc((size_t)tot * sizeof *rv);
  int *mark = malloc((size_t)n * sizeof *mark);
  if (!cnt || !p || !ri || !rv || !mark) {
    free(cnt);
    free(p);
    free(ri);
    free(rv);
    free(mark);
    return -1;
  }
  for (int k = 0; k < t->n; k++) cnt[t->c[k]]++;
  for (int j = 0; j < n; j++) cnt[j]++;
  p[0] = 0;
  for (int j = 0; j < n; j++) p[j + 1] = p[j] + cnt[j];
  int *pos = cnt;
  for (int j = 0; j < n; j++) pos[j] = p[j];
  for (int j = 0; j < n; j++) {
    ri[pos[j]] = j;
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
  int *np_ = malloc(((size_t)n + 1) * sizeof *np_);
  if (!np_) {
    free(cnt);
    free(p);
    free(ri);
    free(rv);
    free(mark);
    return -1;
  }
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

/* ---- evaluation at a linear state ---- */
typedef struct Ev {
  const dtModel *m;
  const Lin *L;
  double *ms;     /* element discrete state scratch */
  double *th, *w; /* per inertia */
  double *tau;    /* per inertia */
  double load_scale;
  int side;                  /* 1: evaluate tangents on the loaded side of kinks */
  double *eT, *erel, *econ;  /* per element outputs */
  double (*Ke)[4], (*Ce)[4]; /* per element 2x2 tangents (row major, inertia angles / speeds) */
} Ev;

/* Element torques at (th, w) into tau; tangents into Ke/Ce. */
static int ev_elems(Ev *v) {
  const dtModel *m = v->m;
  double t = m->sim.t_end > 0 ? m->sim.t_end : 1.0;
  memset(v->tau, 0, (size_t)m->ninertia * sizeof *v->tau);
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    memset(v->Ke[e], 0, sizeof v->Ke[e]);
    memset(v->Ce[e], 0, sizeof v->Ce[e]);
    v->eT[e] = 0;
    v->erel[e] = 0;
    v->econ[e] = NAN;
    if (el->rigid || v->L->locked[e]) continue;
    dtKin k;
    k.t = t;
    for (int j = 0; j < 2; j++) {
      int i = el->node[j];
      k.th[j] = i >= 0 ? v->th[i] : 0.0;
      k.w[j] = i >= 0 ? v->w[i] : 0.0;
    }
    dtElemOut o;
    memset(&o, 0, sizeof o);
    if (el->stickslip) {
      /* slipping Coulomb friction at the sign of the relative speed; none at rest */
      double wr = k.w[0] - k.w[1];
      double ts = 0, dts = 0, fwd = 0, bwd = 0;
      int eng = !el->type->engagement || el->type->engagement(el, t) > 0;
      if (eng && el->type->friction && wr != 0.0) {
        el->type->friction(el, t, fabs(wr), &ts, &dts, &fwd, &bwd);
        double T = wr > 0 ? ts : -ts;
        o.Q[0] = -T;
        o.Q[1] = T;
        o.torque = T;
        v->Ce[e][0] = dts;
        v->Ce[e][1] = -dts;
        v->Ce[e][2] = -dts;
        v->Ce[e][3] = dts;
      }
      o.rel = k.th[0] - k.th[1];
    } else {
      double *ms = v->ms + m->ms_off[e];
      if (el->type->update && el->nms) el->type->update(el, &k, ms);
      const dtElemType *ty = el->type;
      int (*ev)(const dtElem *, const dtKin *, const double *, dtElemOut *) =
          ty->eval_mean ? ty->eval_mean : ty->eval;
      int rc = ev(el, &k, ms, &o);
      if (rc) return rc;
      if (v->side) {
        /* tangent on the side the load is on: move the relative angle a
         * hair in the direction of the transmitted torque */
        double sg = o.torque > 0 ? 1.0 : o.torque < 0 ? -1.0 : 0.0;
        /* unloaded: the softer of the two sides (a zero-backlash mesh at
         * delta = 0 is stiff on both; a spline on a kink is not loaded) */
        double best = HUGE_VAL;
        for (int sd = 0; sd < 2; sd++) {
          double dir = sg != 0.0 ? sg : (sd ? -1.0 : 1.0);
          if (sg != 0.0 && sd) break;
          dtKin k2 = k;
          double eps = 1e-10 * (1.0 + fabs(k.th[0]));
          k2.th[0] += dir * eps;
          k2.w[0] = k.w[1] + dir * 1e-30; /* direction of motion for brackets */
          if (el->type->update && el->nms) el->type->update(el, &k2, ms);
          dtElemOut o2;
          memset(&o2, 0, sizeof o2);
          if (ev(el, &k2, ms, &o2) == 0) {
            double stiff = fabs(o2.dQ[0][0]) + fabs(o2.dQ[1][1]);
            if (stiff < best) {
              best = stiff;
              memcpy(o.dQ, o2.dQ, sizeof o.dQ);
              o.contact = o2.contact;
            }
          }
        }
      }
      for (int i = 0; i < 2; i++)
        for (int j = 0; j < 2; j++) {
          v->Ke[e][2 * i + j] = -o.dQ[i][j];
          v->Ce[e][2 * i + j] = -o.dQ[i][2 + j];
        }
      v->econ[e] = o.contact;
    }
    v->eT[e] = o.torque;
    v->erel[e] = o.rel;
    if (el->node[0] >= 0) v->tau[el->node[0]] += o.Q[0];
    if (el->node[1] >= 0) v->tau[el->node[1]] += o.Q[1];
  }
  for (int l = 0; l < m->nload; l++)
    v->tau[m->load[l].inertia] += v->load_scale * dt_signal_mean(&m->load[l].torque);
  return 0;
}

/* state of inertias from linear coordinates p and speeds pw */
static void ev_kin(Ev *v, const double *p, const double *pw) {
  for (int i = 0; i < v->m->ninertia; i++) {
    v->th[i] = lin_val(v->L, i, p);
    v->w[i] = lin_val(v->L, i, pw);
  }
}

/* generalised force R_j = sum_i c_ij tau_i */
static void ev_force(const Ev *v, double *R) {
  memset(R, 0, (size_t)v->L->n * sizeof *R);
  for (int i = 0; i < v->m->ninertia; i++)
    for (int k = 0; k < v->L->tn[i]; k++) R[v->L->tj[i][k]] += v->L->tc[i][k] * v->tau[i];
}

/* Add sum_e T_e' X_e T_e (X = Ke or Ce, scaled by s) into triplets. */
static int assemble(const Ev *v, double (*X)[4], double s, Trip *tr) {
  const dtModel *m = v->m;
  const Lin *L = v->L;
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    const double *x = X[e];
    if (x[0] == 0 && x[1] == 0 && x[2] == 0 && x[3] == 0) continue;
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
            if (trip_add(tr, L->tj[ia][ka], L->tj[ib][kb], L->tc[ia][ka] * xv * L->tc[ib][kb])) return -1;
      }
    }
  }
  return 0;
}

static int assemble_mass(const dtModel *m, const Lin *L, Trip *tr) {
  for (int i = 0; i < m->ninertia; i++) {
    double J = m->inertia[i].J;
    if (J == 0.0) continue;
    for (int a = 0; a < L->tn[i]; a++)
      for (int b = 0; b < L->tn[i]; b++)
        if (trip_add(tr, L->tj[i][a], L->tj[i][b], L->tc[i][a] * J * L->tc[i][b])) return -1;
  }
  return 0;
}

/* ---- speed ratios over linear coordinates ---- */
static double elem_ratio(const dtElem *el) {
  if (el->rigid) return 0.0;
  if (el->stickslip) return 0.0;
  double r = el->type->kin_ratio ? el->type->kin_ratio(el) : 0.0;
  if (r == 0.0 && el->type->static_ratio) r = el->type->static_ratio(el);
  return r;
}

/* Components over linear coordinates: comp[j], grounded flags, ratio rho[j]
 * (speed of p_j per unit speed of the component's reference coordinate). */
static int components(const dtModel *m, const Lin *L, int *comp, int *ncomp, int **grounded, double *rho,
                      int **ref) {
  int n = L->n;
  int *par = malloc((size_t)n * sizeof *par);
  if (!par) return -1;
  for (int j = 0; j < n; j++) par[j] = j;
  int *gr_coord = calloc((size_t)n, sizeof *gr_coord);
  if (!gr_coord) {
    free(par);
    return -1;
  }
  for (int i = 0; i < m->ninertia; i++)
    for (int k = 1; k < L->tn[i]; k++) {
      int a = L->tj[i][0], b = L->tj[i][k];
      while (par[a] != a) a = par[a];
      while (par[b] != b) b = par[b];
      if (a != b) par[a] = b;
    }
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    if (elem_ratio(el) == 0.0) continue;
    int f = el->node[0], t = el->node[1];
    if (f >= 0 && L->tn[f] == 0) f = -1; /* held to ground by a locked friction */
    if (t >= 0 && L->tn[t] == 0) t = -1;
    if (f < 0 && t < 0) continue;
    if (f < 0 || t < 0) {
      int i = f >= 0 ? f : t;
      if (i >= 0)
        for (int k = 0; k < L->tn[i]; k++) gr_coord[L->tj[i][k]] = 1;
      continue;
    }
    int a = L->tj[f][0], b = L->tj[t][0];
    while (par[a] != a) a = par[a];
    while (par[b] != b) b = par[b];
    if (a != b) par[a] = b;
  }
  int *id = malloc((size_t)n * sizeof *id);
  if (!id) {
    free(par);
    free(gr_coord);
    return -1;
  }
  for (int j = 0; j < n; j++) id[j] = -1;
  int nc = 0;
  for (int j = 0; j < n; j++) {
    int r = j;
    while (par[r] != r) r = par[r];
    if (id[r] < 0) id[r] = nc++;
    comp[j] = id[r];
  }
  int *g = calloc((size_t)nc + 1, sizeof *g), *rf = malloc(((size_t)nc + 1) * sizeof *rf);
  if (!g || !rf) {
    free(par);
    free(gr_coord);
    free(id);
    free(g);
    free(rf);
    return -1;
  }
  for (int j = 0; j < n; j++)
    if (gr_coord[j]) g[comp[j]] = 1;
  /* speed ratios by propagation through ratio elements, from each component's
   * first coordinate */
  int *set = calloc((size_t)n, sizeof *set);
  if (!set) {
    free(par);
    free(gr_coord);
    free(id);
    free(g);
    free(rf);
    return -1;
  }
  for (int c = 0; c < nc; c++) rf[c] = -1;
  for (int j = 0; j < n; j++) {
    rho[j] = 0.0;
    if (rf[comp[j]] < 0) {
      rf[comp[j]] = j;
      rho[j] = 1.0;
      set[j] = 1;
    }
  }
  for (int pass = 0, progress = 1; progress && pass < 4 * n + 4; pass++) {
    progress = 0;
    for (int e = 0; e < m->nelem; e++) {
      const dtElem *el = &m->elem[e];
      double r = elem_ratio(el);
      int f = el->node[0], t = el->node[1];
      if (r == 0.0 || f < 0 || t < 0 || L->tn[f] == 0 || L->tn[t] == 0) continue;
      /* w_t = r w_f, each a sum of terms; solve for a single unknown term */
      for (int side = 0; side < 2; side++) {
        int a = side ? t : f, b = side ? f : t; /* know a, find b */
        double ra = side ? 1.0 / r : r;         /* w_b = ra * w_a */
        int ok = 1;
        double wa = 0;
        for (int k = 0; k < L->tn[a]; k++) {
          if (!set[L->tj[a][k]]) {
            ok = 0;
            break;
          }
          wa += L->tc[a][k] * rho[L->tj[a][k]];
        }
        if (!ok) continue;
        int unk = -1, nunk = 0;
        double known = 0;
        for (int k = 0; k < L->tn[b]; k++) {
          if (set[L->tj[b][k]])
            known += L->tc[b][k] * rho[L->tj[b][k]];
          else {
            unk = k;
            nunk++;
          }
        }
        if (nunk != 1 || L->tc[b][unk] == 0.0) continue;
        int j = L->tj[b][unk];
        rho[j] = (ra * wa - known) / L->tc[b][unk];
        set[j] = 1;
        progress = 1;
      }
    }
  }
  for (int c = 0; c < nc; c++)
    if (g[c])
      for (int j = 0; j < n; j++)
        if (comp[j] == c) rho[j] = 0.0;
  /* A component holding an inertia on several coordinates (a gear on a
   * supported housing) may turn freely although part of it is held: its
   * steady speed pattern is the null space of the speed ties, by SVD. */
  int *multi = calloc((size_t)nc + 1, sizeof *multi);
  if (!multi) {
    free(par);
    free(gr_coord);
    free(id);
    free(set);
    free(g);
    free(rf);
    return -1;
  }
  for (int i = 0; i < m->ninertia; i++)
    if (L->tn[i] > 1) multi[comp[L->tj[i][0]]] = 1;
  int bad = 0;
  for (int c = 0; c < nc && !bad; c++) {
    if (!multi[c]) continue;
    int nj = 0;
    for (int j = 0; j < n; j++)
      if (comp[j] == c) id[j] = nj++;
    int nr = 0;
    for (int e = 0; e < m->nelem; e++) {
      const dtElem *el = &m->elem[e];
      if (elem_ratio(el) == 0.0) continue;
      int i = el->node[0] >= 0 ? el->node[0] : el->node[1];
      if (i >= 0 && comp[L->tj[i][0]] == c) nr++;
    }
    int rows = nr > nj ? nr : nj;
    double *A = calloc((size_t)rows * nj + 1, sizeof *A), *S = calloc((size_t)nj + 1, sizeof *S);
    double *VT = calloc((size_t)nj * nj + 1, sizeof *VT), *sup = calloc((size_t)nj + 1, sizeof *sup);
    if (!A || !S || !VT || !sup) {
      free(A);
      free(S);
      free(VT);
      free(sup);
      bad = -1;
      break;
    }
    int r = 0;
    for (int e = 0; e < m->nelem; e++) {
      const dtElem *el = &m->elem[e];
      double ra = elem_ratio(el);
      if (ra == 0.0) continue;
      int i0 = el->node[0] >= 0 ? el->node[0] : el->node[1];
      if (i0 < 0 || comp[L->tj[i0][0]] != c) continue;
      /* w_to - ra * w_from = 0 (ground: 0) */
      for (int side = 0; side < 2; side++) {
        int i = el->node[side];
        if (i < 0) continue;
        double f = side ? 1.0 : -ra;
        for (int k = 0; k < L->tn[i]; k++) A[(size_t)r * nj + id[L->tj[i][k]]] += f * L->tc[i][k];
      }
      r++;
    }
    lapack_int info = LAPACKE_dgesvd(LAPACK_ROW_MAJOR, 'N', 'A', rows, nj, A, nj, S, NULL, 1, VT, nj, sup);
    if (info != 0) {
      free(A);
      free(S);
      free(VT);
      free(sup);
      bad = -1;
      break;
    }
    double smax = nj ? S[0] : 0;
    int rank = 0;
    for (int k = 0; k < nj; k++)
      if (S[k] > 1e-10 * smax && smax > 0) rank++;
    int nul = nj - rank;
    if (nul > 1) {
      free(A);
      free(S);
      free(VT);
      free(sup);
      bad = -2;
      break;
    }
    g[c] = nul == 0;
    int best = -1;
    for (int j = 0; j < n; j++) {
      if (comp[j] != c) continue;
      rho[j] = nul ? VT[(size_t)(nj - 1) * nj + id[j]] : 0.0;
      if (best < 0 || fabs(rho[j]) > fabs(rho[best])) best = j;
    }
    if (nul && best >= 0) {
      double s0 = rho[best];
      for (int j = 0; j < n; j++)
        if (comp[j] == c) {
          rho[j] /= s0;
          if (fabs(rho[j]) < 1e-13) rho[j] = 0.0;
        }
      rf[c] = best;
    }
    free(A);
    free(S);
    free(VT);
    free(sup);
  }
  free(multi);
  if (bad) {
    free(par);
    free(gr_coord);
    free(id);
    free(set);
    free(g);
    free(rf);
    return bad;
  }
  free(par);
  free(gr_coord);
  free(id);
  free(set);
  *ncomp = nc;
  *grounded = g;
  *ref = rf;
  return 0;
}

int dt_speed_ratios(const dtModel *m, int ref, double *ratio, dtError *err) {
  Lin L;
  int rc = lin_build(m, &L, err, NULL);
  if (rc) return rc;
  int n = L.n, nc = 0, *g = NULL, *rf = NULL;
  int *comp = malloc(((size_t)n + 1) * sizeof *comp);
  double *rho = malloc(((size_t)n + 1) * sizeof *rho);
  if (!comp || !rho || components(m, &L, comp, &nc, &g, rho, &rf)) {
    free(comp);
    free(rho);
    lin_free(&L);
    return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  }
  double wr = lin_val(&L, ref, rho);
  int cref = L.tn[ref] ? comp[L.tj[ref][0]] : -1;
  for (int i = 0; i < m->ninertia; i++) {
    int ci = L.tn[i] ? comp[L.tj[i][0]] : -2;
    ratio[i] = (ci == cref && wr != 0.0) ? lin_val(&L, i, rho) / wr : 0.0;
  }
  free(comp);
  free(rho);
  free(g);
  free(rf);
  lin_free(&L);
  return 0;
}

/* ---- operating point ---- */

void dt_op_free(dtOpPoint *op) {
  if (!op) return;
  free(op->y);
  free(op->comp_of);
  free(op->comp_kind);
  free(op->comp_ref);
  free(op->comp_speed);
  free(op->comp_accel);
  free(op->ratio);
  free(op->torque);
  free(op->rel);
  free(op->contact);
  free(op->locked);
  memset(op, 0, sizeof *op);
}

typedef struct OpWork {
  Ev v;
  Lin L;
  int n, nc;
  int *comp, *grounded, *cref, *kind;
  double *rho;
  double *p, *pw, *R, *Rt, *x, *dx, *acc;
  double *Cr_rho, *Mr_rho; /* per coordinate: sum over component columns */
} OpWork;

static int ev_alloc(Ev *v, const dtModel *m, const Lin *L) {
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
  v->Ke = calloc(E, sizeof *v->Ke);
  v->Ce = calloc(E, sizeof *v->Ce);
  v->load_scale = 1.0;
  return (v->ms && v->th && v->w && v->tau && v->eT && v->erel && v->econ && v->Ke && v->Ce) ? 0 : -1;
}

static void ev_free(Ev *v) {
  free(v->ms);
  free(v->th);
  free(v->w);
  free(v->tau);
  free(v->eT);
  free(v->erel);
  free(v->econ);
  free(v->Ke);
  free(v->Ce);
}

/* unknown vector x -> p and accelerations (a floating component's gauge slot
 * holds its speed (steady) or acceleration (accelerating)) */
static void op_unpack(OpWork *w, const double *x) {
  for (int j = 0; j < w->n; j++) w->p[j] = x[j];
  for (int c = 0; c < w->nc; c++) {
    int r = w->cref[c];
    w->acc[c] = 0.0;
    if (w->kind[c] == DT_OP_STEADY)
      w->p[r] = 0.0;
    else if (w->kind[c] == DT_OP_ACCEL) {
      w->acc[c] = x[r];
      w->p[r] = 0.0;
    }
  }
}

/* residual R(x): generalised force minus inertia forces of uniform acceleration */
static int op_resid(OpWork *w, const double *x, const double *Omega, double *R) {
  op_unpack(w, x);
  for (int j = 0; j < w->n; j++) {
    int c = w->comp[j];
    double Om = w->kind[c] == DT_OP_STEADY ? x[w->cref[c]] : w->kind[c] == DT_OP_ACCEL ? Omega[c] : 0.0;
    w->pw[j] = w->rho[j] * Om;
  }
  ev_kin(&w->v, w->p, w->pw);
  int rc = ev_elems(&w->v);
  if (rc) return rc;
  ev_force(&w->v, R);
  if (w->Mr_rho)
    for (int j = 0; j < w->n; j++) {
      int c = w->comp[j];
      if (w->kind[c] == DT_OP_ACCEL) R[j] -= w->Mr_rho[j] * w->acc[c];
    }
  return 0;
}

static double vmaxabs(const double *a, int n) {
  double v = 0;
  for (int i = 0; i < n; i++)
    if (fabs(a[i]) > v) v = fabs(a[i]);
  return v;
}

/* Solve (J + mu D) dx = -R with KLU (J from triplets). */
static int klu_solve_trip(int n, const Trip *t, double *rhs) {
  int *Ap = NULL, *Ai = NULL;
  double *Ax = NULL;
  if (csc_build(t, n, &Ap, &Ai, &Ax)) return -1;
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

/* An element in a dead zone (clearance, backlash) has no tangent there, so
 * Newton cannot cross the gap.  For such an element probe along theta_from
 * on both sides for the nearest point where it has one (Q_p, dQ_p at offset
 * d).  A first solve uses the mean of the two sides' stiffness to see which
 * way the element is pushed; the Newton step then uses the affine model of
 * that side, Q(u + du) ~ Q_p + dQ_p (du - d e_from). */
typedef struct DeadSide {
  int found;
  double d, Q[2], dQ[2][2];
} DeadSide;

static int dead_probe(OpWork *w, int e, DeadSide side[2]) {
  const dtModel *m = w->v.m;
  const dtElem *el = &m->elem[e];
  double t = m->sim.t_end > 0 ? m->sim.t_end : 1.0;
  dtKin k0;
  k0.t = t;
  for (int j = 0; j < 2; j++) {
    int i = el->node[j];
    k0.th[j] = i >= 0 ? w->v.th[i] : 0.0;
    k0.w[j] = i >= 0 ? w->v.w[i] : 0.0;
  }
  double *ms = w->v.ms + m->ms_off[e];
  int (*ev)(const dtElem *, const dtKin *, const double *, dtElemOut *) =
      el->type->eval_mean ? el->type->eval_mean : el->type->eval;
  int any = 0;
  for (int sd = 0; sd < 2; sd++) {
    double s = sd ? -1.0 : 1.0, h = 1e-12 * (1.0 + fabs(k0.th[0]));
    side[sd].found = 0;
    for (int it = 0; it < 90; it++, h *= 2) {
      dtKin k2 = k0;
      k2.th[0] += s * h;
      k2.w[0] = k0.w[1] + s * 1e-30;
      if (el->type->update && el->nms) el->type->update(el, &k2, ms);
      dtElemOut o;
      memset(&o, 0, sizeof o);
      if (ev(el, &k2, ms, &o)) break;
      if (o.dQ[0][0] == 0 && o.dQ[0][1] == 0 && o.dQ[1][0] == 0 && o.dQ[1][1] == 0) continue;
      side[sd].found = 1;
      side[sd].d = s * h;
      for (int a = 0; a < 2; a++) {
        side[sd].Q[a] = o.Q[a];
        for (int b = 0; b < 2; b++) side[sd].dQ[a][b] = o.dQ[a][b];
      }
      any = 1;
      break;
    }
  }
  if (el->type->update && el->nms) el->type->update(el, &k0, ms);
  return any;
}

/* Add an element's model: wsd[0], wsd[1] weights of the two sides; with
 * offsets (affine) when affine != 0. */
static int dead_add(OpWork *w, int e, const DeadSide side[2], const double wsd[2], int affine, Trip *tr,
                    double *rhs) {
  const dtModel *m = w->v.m;
  const dtElem *el = &m->elem[e];
  const Lin *L = &w->L;
  for (int sd = 0; sd < 2; sd++) {
    if (!side[sd].found || wsd[sd] == 0.0) continue;
    const DeadSide *S = &side[sd];
    for (int a = 0; a < 2; a++) {
      int ia = el->node[a];
      if (ia < 0) continue;
      double off = S->Q[a] - S->dQ[a][0] * S->d;
      for (int ka = 0; ka < L->tn[ia]; ka++) {
        if (affine) rhs[L->tj[ia][ka]] -= wsd[sd] * L->tc[ia][ka] * off;
        for (int b = 0; b < 2; b++) {
          int ib = el->node[b];
          if (ib < 0) continue;
          for (int kb = 0; kb < L->tn[ib]; kb++) {
            int col = L->tj[ib][kb], c = w->comp[col];
            if (w->kind[c] != DT_OP_STATIC && col == w->cref[c]) continue; /* gauge slot */
            if (trip_add(tr, L->tj[ia][ka], col, wsd[sd] * L->tc[ia][ka] * S->dQ[a][b] * L->tc[ib][kb]))
              return -1;
          }
        }
      }
    }
  }
  return 0;
}

/* Newton step with dead-zone models; dx holds -R on entry, the step on exit.
 * tr holds the Jacobian (restored on exit).  0, 1 (singular) or -1 (memory). */
static int newton_step(OpWork *w, Trip *tr, double *dx) {
  const dtModel *m = w->v.m;
  int n = w->n, base = tr->n, rc = 0;
  int *dead = calloc((size_t)m->nelem + 1, sizeof *dead);
  DeadSide(*sides)[2] = calloc((size_t)m->nelem + 1, sizeof *sides);
  double *rhs0 = malloc(((size_t)n + 1) * sizeof *rhs0), *tmp = malloc(((size_t)n + 1) * sizeof *tmp);
  if (!dead || !sides || !rhs0 || !tmp) {
    rc = -1;
    goto out;
  }
  memcpy(rhs0, dx, (size_t)n * sizeof *dx);
  int nd = 0;
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    if (el->rigid || el->stickslip || w->L.locked[e]) continue; /* (a zero-backlash mesh has no roots) */
    const double *x = w->v.Ke[e];
    if (x[0] != 0 || x[1] != 0 || x[2] != 0 || x[3] != 0) continue;
    if (dead_probe(w, e, sides[e])) {
      dead[e] = 1;
      nd++;
    }
  }
  if (nd) {
    /* which way is each dead element pushed? solve with both sides' mean stiffness */
    for (int e = 0; e < m->nelem; e++)
      if (dead[e]) {
        const double wm[2] = {0.5, 0.5};
        if (dead_add(w, e, sides[e], wm, 0, tr, NULL)) {
          rc = -1;
          goto out;
        }
      }
    memcpy(tmp, rhs0, (size_t)n * sizeof *tmp);
    int ls = klu_solve_trip(n, tr, tmp);
    tr->n = base;
    for (int e = 0; e < m->nelem; e++) {
      if (!dead[e]) continue;
      const dtElem *el = &m->elem[e];
      double du[2] = {0, 0};
      if (!ls)
        for (int j = 0; j < 2; j++) {
          int i = el->node[j];
          if (i < 0) continue;
          for (int k = 0; k < w->L.tn[i]; k++) {
            int col = w->L.tj[i][k], c = w->comp[col];
            if (w->kind[c] != DT_OP_STATIC && col == w->cref[c]) continue;
            du[j] += w->L.tc[i][k] * tmp[col];
          }
        }
      double push = du[0] - du[1];
      double wsd[2] = {push > 0 ? 1.0 : 0.0, push < 0 ? 1.0 : 0.0};
      if (push == 0.0) continue;
      if (dead_add(w, e, sides[e], wsd, 1, tr, dx)) {
        rc = -1;
        goto out;
      }
    }
  }
  rc = klu_solve_trip(n, tr, dx) ? 1 : 0;
out:
  tr->n = base;
  free(dead);
  free(sides);
  free(rhs0);
  free(tmp);
  return rc;
}

#define OP_HELD 100 /* a component is held at rest by friction: solve again with it locked */

static int op_solve(const dtModel *m, const dtOpOptions *o, dtOpPoint *op, dtError *err, int *lock,
                    int use_lock);

int dt_operating_point(const dtModel *m, const dtOpOptions *o, dtOpPoint *op, dtError *err) {
  int *lock = calloc((size_t)m->nelem + 1, sizeof *lock);
  if (!lock) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  int rc = op_solve(m, o, op, err, lock, 0);
  if (rc == OP_HELD) rc = op_solve(m, o, op, err, lock, 1);
  if (rc == OP_HELD)
    rc = dt_error_set(err, DT_ERR_SOLVER, m->file, 0, 0, NULL,
                      "operating point: friction lock did not settle");
  free(lock);
  return rc;
}

static int op_solve(const dtModel *m, const dtOpOptions *o, dtOpPoint *op, dtError *err, int *lock,
                    int use_lock) {
  memset(op, 0, sizeof *op);
  dtOpOptions opt = o ? *o : (dtOpOptions){.load_scale = 1.0, .speed = NAN};
  if (!isfinite(opt.load_scale))
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL,
                        "operating point: the load scale must be finite");
  double tol = opt.tol > 0 ? opt.tol : 1e-10;
  int maxit = opt.max_iter > 0 ? opt.max_iter : 200;
  double speed0 = isfinite(opt.speed) ? opt.speed : m->init_speed;
  OpWork w;
  memset(&w, 0, sizeof w);
  int rc = lin_build(m, &w.L, err, use_lock ? lock : NULL);
  if (rc) return rc;
  int n = w.n = w.L.n;
  Trip tr = {0};
  double *Omega = NULL;
  w.comp = malloc(((size_t)n + 1) * sizeof *w.comp);
  w.rho = malloc(((size_t)n + 1) * sizeof *w.rho);
  w.p = calloc((size_t)n + 1, sizeof *w.p);
  w.pw = calloc((size_t)n + 1, sizeof *w.pw);
  w.R = calloc((size_t)n + 1, sizeof *w.R);
  w.Rt = calloc((size_t)n + 1, sizeof *w.Rt);
  w.x = calloc((size_t)n + 1, sizeof *w.x);
  w.dx = calloc((size_t)n + 1, sizeof *w.dx);
  w.Mr_rho = calloc((size_t)n + 1, sizeof *w.Mr_rho);
  w.Cr_rho = calloc((size_t)n + 1, sizeof *w.Cr_rho);
  if (!w.comp || !w.rho || !w.p || !w.pw || !w.R || !w.Rt || !w.x || !w.dx || !w.Mr_rho || !w.Cr_rho ||
      ev_alloc(&w.v, m, &w.L)) {
    rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
    goto done;
  }
  if ((rc = components(m, &w.L, w.comp, &w.nc, &w.grounded, w.rho, &w.cref))) {
    rc = rc == -2 ? dt_error_set(err, DT_ERR_INPUT, m->file, 0, 0, NULL,
                                 "operating point: a part of the network has more than one "
                                 "independent free rotation (e.g. an open differential): its "
                                 "steady motion is not determined")
                  : dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
    goto done;
  }
  w.v.load_scale = opt.load_scale;
  w.kind = calloc((size_t)w.nc + 1, sizeof *w.kind);
  w.acc = calloc((size_t)w.nc + 1, sizeof *w.acc);
  Omega = calloc((size_t)w.nc + 1, sizeof *Omega);
  if (!w.kind || !w.acc || !Omega) {
    rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
    goto done;
  }
  /* reference speed of each component from the given speed at the initial inertia */
  {
    int ia = m->init_at >= 0 && m->init_at < m->ninertia ? m->init_at : 0;
    double wr = lin_val(&w.L, ia, w.rho);
    int cia = w.L.tn[ia] ? w.comp[w.L.tj[ia][0]] : -1;
    for (int c = 0; c < w.nc; c++) Omega[c] = (c == cia && wr != 0.0) ? speed0 / wr : 0.0;
  }
  /* mass and drag seen by each component's uniform motion */
  {
    Trip tm = {0};
    if (assemble_mass(m, &w.L, &tm)) {
      trip_free(&tm);
      rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
      goto done;
    }
    for (int k = 0; k < tm.n; k++) w.Mr_rho[tm.r[k]] += tm.v[k] * w.rho[tm.c[k]];
    trip_free(&tm);
    for (int j = 0; j < n; j++) w.pw[j] = w.rho[j] * Omega[w.comp[j]];
    ev_kin(&w.v, w.p, w.pw);
    if ((rc = ev_elems(&w.v))) {
      rc = dt_error_set(err, DT_ERR_SOLVER, m->file, 0, 0, NULL,
                        "operating point: an element failed to evaluate");
      goto done;
    }
    Trip tc = {0};
    if (assemble(&w.v, w.v.Ce, 1.0, &tc)) {
      trip_free(&tc);
      rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
      goto done;
    }
    double *drag = calloc((size_t)w.nc + 1, sizeof *drag), *dsc = calloc((size_t)w.nc + 1, sizeof *dsc);
    if (!drag || !dsc) {
      free(drag);
      free(dsc);
      trip_free(&tc);
      rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
      goto done;
    }
    for (int k = 0; k < tc.n; k++) {
      int c = w.comp[tc.r[k]];
      drag[c] += w.rho[tc.r[k]] * tc.v[k] * w.rho[tc.c[k]];
      if (tc.r[k] == tc.c[k]) dsc[c] += fabs(tc.v[k]) * w.rho[tc.r[k]] * w.rho[tc.r[k]];
    }
    /* a slipping Coulomb friction has no drag: a friction-only component is
     * accelerated unless its friction makes it steady (checked below) */
    for (int c = 0; c < w.nc; c++) {
      if (w.grounded[c])
        w.kind[c] = DT_OP_STATIC;
      else
        w.kind[c] = drag[c] > 1e-12 * dsc[c] && drag[c] > 0 ? DT_OP_STEADY : DT_OP_ACCEL;
      if (w.kind[c] == DT_OP_STEADY) w.x[w.cref[c]] = Omega[c];
    }
    free(drag);
    free(dsc);
    trip_free(&tc);
  }
  /* a moving component whose drive cannot overcome its Coulomb friction to
   * ground at rest is held by it: lock that friction and solve again */
  if (!use_lock) {
    int held = 0;
    double t = m->sim.t_end > 0 ? m->sim.t_end : 1.0;
    double *L0 = calloc((size_t)w.nc + 1, sizeof *L0), *Fc = calloc((size_t)w.nc + 1, sizeof *Fc);
    if (!L0 || !Fc) {
      free(L0);
      free(Fc);
      goto oom;
    }
    for (int l = 0; l < m->nload; l++) {
      int i = m->load[l].inertia;
      double T = opt.load_scale * dt_signal_mean(&m->load[l].torque);
      if (w.L.tn[i]) L0[w.comp[w.L.tj[i][0]]] += T * lin_val(&w.L, i, w.rho);
    }
    for (int e = 0; e < m->nelem; e++) {
      const dtElem *el = &m->elem[e];
      int i = el->node[0] >= 0 ? el->node[0] : el->node[1];
      if (!el->stickslip || el->lossy || w.L.locked[e] || i < 0 || !w.L.tn[i] ||
          (el->node[0] >= 0 && el->node[1] >= 0) || !el->type->friction)
        continue;
      if (el->type->engagement && !(el->type->engagement(el, t) > 0)) continue;
      double ts = 0, dts = 0, f = 0, b = 0;
      el->type->friction(el, t, 0.0, &ts, &dts, &f, &b);
      Fc[w.comp[w.L.tj[i][0]]] += fmax(f, b) * fabs(lin_val(&w.L, i, w.rho));
    }
    for (int e = 0; e < m->nelem; e++) {
      const dtElem *el = &m->elem[e];
      if (!el->stickslip) continue;
      lock[e] = w.L.locked[e];
      int i = el->node[0] >= 0 ? el->node[0] : el->node[1];
      if (el->lossy || i < 0 || !w.L.tn[i] || (el->node[0] >= 0 && el->node[1] >= 0)) continue;
      int c = w.comp[w.L.tj[i][0]];
      if (w.kind[c] != DT_OP_STATIC && Fc[c] > 0 && fabs(L0[c]) <= Fc[c]) {
        lock[e] = 1;
        held = 1;
      }
    }
    free(L0);
    free(Fc);
    if (held) {
      rc = OP_HELD;
      goto done;
    }
  }
  /* Newton / Levenberg-Marquardt */
  double Tscale = 0.0;
  for (int l = 0; l < m->nload; l++) Tscale += fabs(opt.load_scale * dt_signal_mean(&m->load[l].torque));
  for (int e = 0; e < m->nelem; e++)
    if (m->elem[e].stickslip && !w.L.locked[e] && m->elem[e].type->friction) {
      double ts = 0, dts = 0, f = 0, b = 0;
      m->elem[e].type->friction(&m->elem[e], m->sim.t_end, 1.0, &ts, &dts, &f, &b);
      Tscale += ts;
    }
  if (Tscale == 0.0) Tscale = 1.0;
  double mu = 0.0, res = 0.0;
  int it = 0, conv = 0;
  if ((rc = op_resid(&w, w.x, Omega, w.R))) goto evalfail;
  res = vmaxabs(w.R, n);
  for (it = 0; it < maxit; it++) {
    if (res <= tol * Tscale) {
      conv = 1;
      break;
    }
    /* Jacobian: dR/dp = -K (tangent), columns of gauge slots replaced */
    tr.n = 0;
    double dmax = 0.0;
    if (assemble(&w.v, w.v.Ke, -1.0, &tr)) goto oom;
    /* drop columns of gauge slots, add the Omega / accel columns */
    {
      int k2 = 0;
      for (int k = 0; k < tr.n; k++) {
        int c = w.comp[tr.c[k]];
        if (w.kind[c] != DT_OP_STATIC && tr.c[k] == w.cref[c]) continue;
        if (fabs(tr.v[k]) > dmax && tr.r[k] == tr.c[k]) dmax = fabs(tr.v[k]);
        tr.r[k2] = tr.r[k];
        tr.c[k2] = tr.c[k];
        tr.v[k2] = tr.v[k];
        k2++;
      }
      tr.n = k2;
      Trip tc = {0};
      if (assemble(&w.v, w.v.Ce, -1.0, &tc)) {
        trip_free(&tc);
        goto oom;
      }
      for (int k = 0; k < tc.n; k++) {
        int c = w.comp[tc.c[k]];
        if (w.kind[c] != DT_OP_STEADY) continue;
        if (trip_add(&tr, tc.r[k], w.cref[c], tc.v[k] * w.rho[tc.c[k]])) {
          trip_free(&tc);
          goto oom;
        }
      }
      trip_free(&tc);
      for (int j = 0; j < n; j++) {
        int c = w.comp[j];
        if (w.kind[c] == DT_OP_ACCEL && w.Mr_rho[j] != 0.0 && trip_add(&tr, j, w.cref[c], -w.Mr_rho[j]))
          goto oom;
      }
    }
    if (dmax == 0.0) dmax = 1.0;
    int accepted = 0;
    for (int tries = 0; tries < 30 && !accepted; tries++) {
      int base = tr.n;
      double reg = mu * dmax;
      if (reg > 0)
        for (int j = 0; j < n; j++)
          if (trip_add(&tr, j, j, -reg)) goto oom;
      for (int j = 0; j < n; j++) w.dx[j] = -w.R[j];
      int ls = newton_step(&w, &tr, w.dx);
      tr.n = base;
      if (ls < 0) goto oom;
      if (ls || !isfinite(vmaxabs(w.dx, n))) {
        mu = mu > 0 ? mu * 10 : 1e-12;
        continue;
      }
      /* backtracking on max |R| */
      double lam = 1.0;
      for (int bt = 0; bt < 12; bt++, lam *= 0.5) {
        for (int j = 0; j < n; j++) w.Rt[j] = w.x[j] + lam * w.dx[j];
        if ((rc = op_resid(&w, w.Rt, Omega, w.R))) goto evalfail;
        double r2 = vmaxabs(w.R, n);
        if (r2 < res * (1 - 1e-4 * lam) || r2 <= tol * Tscale) {
          memcpy(w.x, w.Rt, (size_t)n * sizeof *w.x);
          res = r2;
          accepted = 1;
          break;
        }
      }
      if (!accepted) {
        if ((rc = op_resid(&w, w.x, Omega, w.R))) goto evalfail;
        mu = mu > 0 ? mu * 10 : 1e-9;
      } else {
        mu = mu / 10 < 1e-14 ? 0.0 : mu / 10;
      }
    }
    if (!accepted) break;
  }
  if (!conv && res <= tol * Tscale) conv = 1;
  if (!conv) {
    /* element with the largest imbalance */
    int worst = 0;
    for (int j = 0; j < n; j++)
      if (fabs(w.R[j]) > fabs(w.R[worst])) worst = j;
    const char *nm = NULL;
    for (int i = 0; i < m->ninertia && !nm; i++)
      for (int k = 0; k < w.L.tn[i]; k++)
        if (w.L.tj[i][k] == worst) nm = m->inertia[i].name;
    rc = dt_error_set(err, DT_ERR_SOLVER, m->file, 0, 0, NULL,
                      "operating point: no convergence after %d iterations (torque residual "
                      "%.3g N.m at inertia '%s')",
                      it, res, nm ? nm : "?");
    goto done;
  }
  /* outputs */
  op->nstate = m->nstate;
  op->iterations = it;
  op->residual = res;
  op->ncomp = w.nc;
  op->y = calloc((size_t)m->nstate + 1, sizeof *op->y);
  op->comp_of = calloc((size_t)m->ninertia + 1, sizeof *op->comp_of);
  op->comp_kind = calloc((size_t)w.nc + 1, sizeof *op->comp_kind);
  op->comp_ref = calloc((size_t)w.nc + 1, sizeof *op->comp_ref);
  op->comp_speed = calloc((size_t)w.nc + 1, sizeof *op->comp_speed);
  op->comp_accel = calloc((size_t)w.nc + 1, sizeof *op->comp_accel);
  op->ratio = calloc((size_t)m->ninertia + 1, sizeof *op->ratio);
  op->torque = calloc((size_t)m->nelem + 1, sizeof *op->torque);
  op->rel = calloc((size_t)m->nelem + 1, sizeof *op->rel);
  op->contact = calloc((size_t)m->nelem + 1, sizeof *op->contact);
  op->locked = calloc((size_t)m->nelem + 1, sizeof *op->locked);
  if (!op->y || !op->comp_of || !op->comp_kind || !op->comp_ref || !op->comp_speed || !op->comp_accel ||
      !op->ratio || !op->torque || !op->rel || !op->contact || !op->locked)
    goto oom;
  if ((rc = op_resid(&w, w.x, Omega, w.R))) goto evalfail;
  /* element outputs on the loaded side */
  w.v.side = 1;
  if ((rc = ev_elems(&w.v))) goto evalfail;
  for (int e = 0; e < m->nelem; e++) {
    op->torque[e] = w.v.eT[e];
    op->rel[e] = w.v.erel[e];
    op->contact[e] = w.v.econ[e];
    op->locked[e] = w.L.locked[e];
  }
  for (int b = 0; b < m->nbody; b++) {
    int j = w.L.pc[b];
    op->y[2 * b] = j >= 0 ? w.L.g[b] * w.p[j] : 0.0;
    op->y[2 * b + 1] = j >= 0 ? w.L.g[b] * w.pw[j] : 0.0;
  }
  /* torques of rigid links (and locked clutches) from the simulator's own
   * link tree at the operating state under the mean loads */
  {
    int anyrigid = 0;
    for (int e = 0; e < m->nelem; e++) anyrigid |= m->elem[e].rigid || w.L.locked[e];
    if (anyrigid) {
      dtData *d = dt_data_new(m, err);
      double *tq = malloc(((size_t)m->nelem + 1) * sizeof *tq);
      dtDrive dr = {.mean_loads = 1, .load_scale = opt.load_scale, .x_inertia = -1};
      double t = m->sim.t_end > 0 ? m->sim.t_end : 1.0;
      if (!d || !tq || dt_data_set_drive(d, &dr, err)) {
        dt_data_free(d);
        free(tq);
        goto oom;
      }
      if (dt_elem_torques(m, d, t, op->y, tq) == 0)
        for (int e = 0; e < m->nelem; e++)
          if (m->elem[e].rigid || w.L.locked[e]) op->torque[e] = tq[e];
      dt_data_free(d);
      free(tq);
    }
  }
  for (int c = 0; c < w.nc; c++) {
    op->comp_kind[c] = w.kind[c];
    op->comp_speed[c] = w.kind[c] == DT_OP_STEADY ? w.x[w.cref[c]] : Omega[c];
    op->comp_accel[c] = w.kind[c] == DT_OP_ACCEL ? w.acc[c] : 0.0;
    op->comp_ref[c] = -1;
  }
  for (int i = 0; i < m->ninertia; i++) {
    int c = w.L.tn[i] ? w.comp[w.L.tj[i][0]] : 0;
    op->comp_of[i] = c;
    double wi = lin_val(&w.L, i, w.rho);
    if (op->comp_ref[c] < 0 && w.L.tn[i] == 1 && w.L.tj[i][0] == w.cref[c] && w.L.tc[i][0] != 0.0)
      op->comp_ref[c] = i;
    op->ratio[i] = wi;
  }
  /* ratios relative to the reference inertia of each component */
  for (int c = 0; c < w.nc; c++) {
    if (op->comp_ref[c] < 0)
      for (int i = 0; i < m->ninertia && op->comp_ref[c] < 0; i++)
        if (op->comp_of[i] == c) op->comp_ref[c] = i;
    int r = op->comp_ref[c];
    double wr = lin_val(&w.L, r, w.rho);
    for (int i = 0; i < m->ninertia; i++)
      if (op->comp_of[i] == c) op->ratio[i] = wr != 0.0 ? op->ratio[i] / wr : 0.0;
    op->comp_speed[c] *= wr;
    op->comp_accel[c] *= wr;
    if (w.kind[c] == DT_OP_STATIC) op->comp_speed[c] = 0.0;
  }
  rc = 0;
  goto done;
evalfail:
  rc =
      dt_error_set(err, DT_ERR_SOLVER, m->file, 0, 0, NULL, "operating point: an element failed to evaluate");
  goto done;
oom:
  rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
done:
  if (rc) dt_op_free(op);
  if (rc == OP_HELD) dt_error_clear(err);
  trip_free(&tr);
  ev_free(&w.v);
  lin_free(&w.L);
  free(w.comp);
  free(w.rho);
  free(w.p);
  free(w.pw);
  free(w.R);
  free(w.Rt);
  free(w.x);
  free(w.dx);
  free(w.Mr_rho);
  free(w.Cr_rho);
  free(w.grounded);
  free(w.cref);
  free(w.kind);
  free(w.acc);
  free(Omega);
  return rc;
}

/* ---- modes ---- */

void dt_modes_free(dtModes *md) {
  if (!md) return;
  free(md->freq_hz);
  free(md->rigid);
  free(md->zeta);
  free(md->dfreq_hz);
  free(md->shape);
  free(md->energy);
  free(md->govern);
  free(md->K);
  free(md->C);
  free(md->M);
  free(md->T);
  memset(md, 0, sizeof *md);
}

/* Reverse Cuthill-McKee order of the n x n symmetric pattern in CSC (Ap, Ai). */
static int rcm(int n, const int *Ap, const int *Ai, int *perm) {
  int *deg = malloc((size_t)n * sizeof *deg), *seen = calloc((size_t)n, sizeof *seen);
  int *q = malloc((size_t)n * sizeof *q);
  if (!deg || !seen || !q) {
    free(deg);
    free(seen);
    free(q);
    return -1;
  }
  for (int j = 0; j < n; j++) deg[j] = Ap[j + 1] - Ap[j];
  int nq = 0;
  while (nq < n) {
    int s = -1;
    for (int j = 0; j < n; j++)
      if (!seen[j] && (s < 0 || deg[j] < deg[s])) s = j;
    int head = nq;
    q[nq++] = s;
    seen[s] = 1;
    while (head < nq) {
      int u = q[head++];
      int start = nq;
      for (int k = Ap[u]; k < Ap[u + 1]; k++) {
        int v = Ai[k];
        if (!seen[v]) {
          seen[v] = 1;
          q[nq++] = v;
        }
      }
      /* neighbours by ascending degree (insertion sort: rows are short) */
      for (int a = start + 1; a < nq; a++) {
        int x = q[a], b = a - 1;
        while (b >= start && deg[q[b]] > deg[x]) {
          q[b + 1] = q[b];
          b--;
        }
        q[b + 1] = x;
      }
    }
  }
  for (int k = 0; k < n; k++) perm[k] = q[n - 1 - k];
  free(deg);
  free(seen);
  free(q);
  return 0;
}

/* Damped problem in state space: eigenvalues of [0 I; -M^-1 K, -M^-1 C]. */
static int damped_ss(int n, const double *K, const double *C, const double *M, double *wr, double *wi) {
  int N2 = 2 * n;
  double *A = calloc((size_t)N2 * N2, sizeof *A), *Mf = malloc((size_t)n * n * sizeof *Mf);
  double *X = malloc((size_t)n * 2 * n * sizeof *X);
  lapack_int *ipiv = malloc((size_t)n * sizeof *ipiv);
  if (!A || !Mf || !X || !ipiv) {
    free(A);
    free(Mf);
    free(X);
    free(ipiv);
    return -1;
  }
  memcpy(Mf, M, (size_t)n * n * sizeof *Mf);
  for (int i = 0; i < n; i++)
    for (int j = 0; j < n; j++) {
      X[i * 2 * n + j] = K[i * n + j];
      X[i * 2 * n + n + j] = C[i * n + j];
    }
  int info = LAPACKE_dgesv(LAPACK_ROW_MAJOR, n, 2 * n, Mf, n, ipiv, X, 2 * n);
  if (info == 0) {
    for (int i = 0; i < n; i++) A[(size_t)i * N2 + n + i] = 1.0;
    for (int i = 0; i < n; i++)
      for (int j = 0; j < 2 * n; j++) A[(size_t)(n + i) * N2 + j] = -X[i * 2 * n + j];
    info = LAPACKE_dgeev(LAPACK_ROW_MAJOR, 'N', 'N', N2, A, N2, wr, wi, NULL, 1, NULL, 1);
  }
  free(A);
  free(Mf);
  free(X);
  free(ipiv);
  return info == 0 ? 0 : -1;
}

int dt_modes(const dtModel *m, const dtOpPoint *op, const dtModesOptions *o, dtModes *md, dtError *err) {
  memset(md, 0, sizeof *md);
  dtModesOptions opt = o ? *o : (dtModesOptions){0};
  int dense_limit = opt.dense_limit > 0 ? opt.dense_limit : opt.dense_limit < 0 ? 0 : 1000;
  int damped_limit = opt.damped_limit > 0 ? opt.damped_limit : 500;
  Lin L;
  int rc = lin_build(m, &L, err, op->locked);
  if (rc) return rc;
  Ev v;
  memset(&v, 0, sizeof v);
  Trip tk = {0}, tc = {0}, tm = {0};
  int n = L.n, N = m->ninertia, E = m->nelem;
  double *p = calloc((size_t)n + 1, sizeof *p), *pw = calloc((size_t)n + 1, sizeof *pw);
  double *K = NULL, *C = NULL, *M = NULL, *Tg = NULL, *lam = NULL, *vec = NULL, *phi = NULL;
  int *keep = NULL, *perm = NULL, *Ap = NULL, *Ai = NULL;
  double *Ax = NULL;
  if (!p || !pw || ev_alloc(&v, m, &L)) goto oom;
  for (int b = 0; b < m->nbody; b++) {
    int j = L.pc[b];
    if (j >= 0 && L.g[b] != 0.0) {
      p[j] = op->y[2 * b] / L.g[b];
      pw[j] = op->y[2 * b + 1] / L.g[b];
    }
  }
  v.load_scale = 1.0;
  v.side = 1;
  ev_kin(&v, p, pw);
  if (ev_elems(&v)) {
    rc = dt_error_set(err, DT_ERR_SOLVER, m->file, 0, 0, NULL, "modes: an element failed to evaluate");
    goto done;
  }
  if (assemble(&v, v.Ke, 1.0, &tk) || assemble(&v, v.Ce, 1.0, &tc) || assemble_mass(m, &L, &tm)) goto oom;
  md->n = n;
  md->ninertia = N;
  md->nelem = E;
  md->nmodes = n;
  md->freq_hz = calloc((size_t)n + 1, sizeof *md->freq_hz);
  md->rigid = calloc((size_t)n + 1, sizeof *md->rigid);
  md->zeta = calloc((size_t)n + 1, sizeof *md->zeta);
  md->dfreq_hz = calloc((size_t)n + 1, sizeof *md->dfreq_hz);
  if (!md->freq_hz || !md->rigid || !md->zeta || !md->dfreq_hz) goto oom;
  int nshape = opt.max_shapes > 0 ? opt.max_shapes : (n <= 500 ? n : 20);
  if (nshape > n) nshape = n;
  lam = calloc((size_t)n + 1, sizeof *lam);
  phi = calloc((size_t)nshape * n + 1, sizeof *phi); /* shapes in linear coordinates */
  if (!lam || !phi) goto oom;
  if (n <= dense_limit) {
    K = calloc((size_t)n * n + 1, sizeof *K);
    C = calloc((size_t)n * n + 1, sizeof *C);
    M = calloc((size_t)n * n + 1, sizeof *M);
    if (!K || !C || !M) goto oom;
    for (int k = 0; k < tk.n; k++) K[(size_t)tk.r[k] * n + tk.c[k]] += tk.v[k];
    for (int k = 0; k < tc.n; k++) C[(size_t)tc.r[k] * n + tc.c[k]] += tc.v[k];
    for (int k = 0; k < tm.n; k++) M[(size_t)tm.r[k] * n + tm.c[k]] += tm.v[k];
    /* symmetric parts (a mesh's tangent is symmetric once averaged; guard round-off) */
    for (int i = 0; i < n; i++)
      for (int j = i + 1; j < n; j++) {
        double a = 0.5 * (K[i * n + j] + K[j * n + i]);
        K[i * n + j] = K[j * n + i] = a;
        double c = 0.5 * (C[i * n + j] + C[j * n + i]);
        C[i * n + j] = C[j * n + i] = c;
      }
    md->K = malloc((size_t)n * n * sizeof *md->K);
    md->C = malloc((size_t)n * n * sizeof *md->C);
    md->M = malloc((size_t)n * n * sizeof *md->M);
    md->T = calloc((size_t)N * n + 1, sizeof *md->T);
    if (!md->K || !md->C || !md->M || !md->T) goto oom;
    memcpy(md->K, K, (size_t)n * n * sizeof *K);
    memcpy(md->C, C, (size_t)n * n * sizeof *C);
    memcpy(md->M, M, (size_t)n * n * sizeof *M);
    for (int i = 0; i < N; i++)
      for (int k = 0; k < L.tn[i]; k++) md->T[(size_t)i * n + L.tj[i][k]] += L.tc[i][k];
    /* massless coordinates: static condensation x_z = -K_zz^-1 K_zm x_m */
    keep = malloc((size_t)n * sizeof *keep);
    if (!keep) goto oom;
    double mmax = 0;
    for (int i = 0; i < n; i++)
      if (M[i * n + i] > mmax) mmax = M[i * n + i];
    int nm = 0, nz = 0;
    for (int i = 0; i < n; i++) {
      int zero = M[i * n + i] <= 1e-14 * mmax;
      keep[i] = zero ? -1 : nm++;
      nz += zero;
    }
    Tg = calloc((size_t)n * (nm ? nm : 1), sizeof *Tg); /* n x nm */
    if (!Tg) goto oom;
    for (int i = 0; i < n; i++)
      if (keep[i] >= 0) Tg[(size_t)i * nm + keep[i]] = 1.0;
    if (nz) {
      double *Kzz = malloc((size_t)nz * nz * sizeof *Kzz),
             *Kzm = malloc((size_t)nz * (nm ? nm : 1) * sizeof *Kzm);
      int *zi = malloc((size_t)nz * sizeof *zi);
      lapack_int *ip = malloc((size_t)nz * sizeof *ip);
      if (!Kzz || !Kzm || !zi || !ip) {
        free(Kzz);
        free(Kzm);
        free(zi);
        free(ip);
        goto oom;
      }
      int a = 0;
      for (int i = 0; i < n; i++)
        if (keep[i] < 0) zi[a++] = i;
      for (int r = 0; r < nz; r++) {
        for (int c2 = 0; c2 < nz; c2++) Kzz[r * nz + c2] = K[(size_t)zi[r] * n + zi[c2]];
        for (int j = 0; j < n; j++)
          if (keep[j] >= 0) Kzm[(size_t)r * nm + keep[j]] = -K[(size_t)zi[r] * n + j];
      }
      int info = nm ? LAPACKE_dgesv(LAPACK_ROW_MAJOR, nz, nm, Kzz, nz, ip, Kzm, nm) : 0;
      if (info == 0)
        for (int r = 0; r < nz; r++)
          for (int j = 0; j < nm; j++) Tg[(size_t)zi[r] * nm + j] = Kzm[(size_t)r * nm + j];
      free(Kzz);
      free(Kzm);
      free(zi);
      free(ip);
      if (info != 0) {
        rc = dt_error_set(err, DT_ERR_INPUT, m->file, 0, 0, NULL,
                          "modes: massless inertias (J = 0) must be held by stiffness (singular "
                          "condensation)");
        goto done;
      }
    }
    /* reduced Kr = Tg' K Tg, Mr, Cr (nm x nm) */
    double *Kr = calloc((size_t)nm * nm + 1, sizeof *Kr), *Mr = calloc((size_t)nm * nm + 1, sizeof *Mr);
    double *Cr = calloc((size_t)nm * nm + 1, sizeof *Cr),
           *tmp = calloc((size_t)n * (nm ? nm : 1), sizeof *tmp);
    if (!Kr || !Mr || !Cr || !tmp) {
      free(Kr);
      free(Mr);
      free(Cr);
      free(tmp);
      goto oom;
    }
    const double *src[3] = {K, M, C};
    double *dst[3] = {Kr, Mr, Cr};
    for (int s = 0; s < 3; s++) {
      if (nz == 0) {
        memcpy(dst[s], src[s], (size_t)n * n * sizeof *dst[s]);
        continue;
      }
      for (int i = 0; i < n; i++)
        for (int j = 0; j < nm; j++) {
          double acc = 0;
          for (int k = 0; k < n; k++) acc += src[s][(size_t)i * n + k] * Tg[(size_t)k * nm + j];
          tmp[(size_t)i * nm + j] = acc;
        }
      for (int i = 0; i < nm; i++)
        for (int j = 0; j < nm; j++) {
          double acc = 0;
          for (int k = 0; k < n; k++) acc += Tg[(size_t)k * nm + i] * tmp[(size_t)k * nm + j];
          dst[s][(size_t)i * nm + j] = acc;
        }
    }
    free(tmp);
    double *Kw = malloc((size_t)nm * nm * sizeof *Kw + 1), *Mw = malloc((size_t)nm * nm * sizeof *Mw + 1);
    if (!Kw || !Mw) {
      free(Kr);
      free(Mr);
      free(Cr);
      free(Kw);
      free(Mw);
      goto oom;
    }
    memcpy(Kw, Kr, (size_t)nm * nm * sizeof *Kw);
    memcpy(Mw, Mr, (size_t)nm * nm * sizeof *Mw);
    int info = nm ? LAPACKE_dsygv(LAPACK_ROW_MAJOR, 1, 'V', 'U', nm, Kw, nm, Mw, nm, lam) : 0;
    if (info != 0) {
      free(Kr);
      free(Mr);
      free(Cr);
      free(Kw);
      free(Mw);
      rc = dt_error_set(err, DT_ERR_SOLVER, m->file, 0, 0, NULL, "modes: LAPACKE_dsygv failed (info %d)",
                        info);
      goto done;
    }
    md->nmodes = n = nm; /* massless coordinates carry no mode */
    if (nshape > nm) nshape = nm;
    for (int k = 0; k < nshape; k++)
      for (int i = 0; i < md->n; i++) {
        double acc = 0;
        if (nz == 0)
          acc = Kw[(size_t)i * nm + k];
        else
          for (int j = 0; j < nm; j++) acc += Tg[(size_t)i * nm + j] * Kw[(size_t)j * nm + k];
        phi[(size_t)k * md->n + i] = acc;
      }
    snprintf(md->method, sizeof md->method, "dense dsygv%s", nz ? " (massless coordinates condensed)" : "");
    /* damped problem */
    double lmax = 0;
    for (int k = 0; k < nm; k++)
      if (fabs(lam[k]) > lmax) lmax = fabs(lam[k]);
    for (int k = 0; k < nm; k++) md->rigid[k] = lam[k] <= 1e-10 * lmax || lmax == 0;
    int done_damped = 0;
    if (nm <= damped_limit && nm > 0) {
      double *wr = calloc((size_t)2 * nm, sizeof *wr), *wi = calloc((size_t)2 * nm, sizeof *wi);
      int *used = calloc((size_t)2 * nm, sizeof *used);
      if (wr && wi && used && damped_ss(nm, Kr, Cr, Mr, wr, wi) == 0) {
        for (int k = 0; k < nm; k++) {
          md->zeta[k] = md->dfreq_hz[k] = NAN;
          if (md->rigid[k]) continue;
          double om = sqrt(lam[k]);
          int best = -1;
          double bd = HUGE_VAL;
          for (int q = 0; q < 2 * nm; q++) {
            if (used[q] || wi[q] <= 0) continue;
            double dd = fabs(hypot(wr[q], wi[q]) - om);
            if (dd < bd) {
              bd = dd;
              best = q;
            }
          }
          if (best >= 0 && bd < 0.5 * om) {
            used[best] = 1;
            double mag = hypot(wr[best], wi[best]);
            md->zeta[k] = -wr[best] / mag;
            if (fabs(md->zeta[k]) < 1e-12) md->zeta[k] = 0.0; /* round-off of an undamped mode */
            md->dfreq_hz[k] = wi[best] / (2 * M_PI);
          }
        }
        done_damped = 1;
        snprintf(md->damped_method, sizeof md->damped_method, "state-space dgeev");
      }
      free(wr);
      free(wi);
      free(used);
    }
    /* modal estimate where the state space gave no pair (overdamped) or was not solved */
    for (int k = 0; k < nm; k++) {
      if (md->rigid[k]) {
        md->zeta[k] = md->dfreq_hz[k] = NAN;
        continue;
      }
      if (done_damped && isfinite(md->zeta[k])) continue;
      if (!done_damped && k >= nshape) {
        md->zeta[k] = md->dfreq_hz[k] = NAN;
        continue;
      } /* O(n^2) each */
      double om = sqrt(lam[k]), num = 0, den = 0;
      for (int i = 0; i < nm; i++)
        for (int j = 0; j < nm; j++) {
          num += Kw[(size_t)i * nm + k] * Cr[(size_t)i * nm + j] * Kw[(size_t)j * nm + k];
          den += Kw[(size_t)i * nm + k] * Mr[(size_t)i * nm + j] * Kw[(size_t)j * nm + k];
        }
      md->zeta[k] = den > 0 ? num / (2 * om * den) : NAN;
      md->dfreq_hz[k] = md->zeta[k] < 1 ? om * sqrt(1 - md->zeta[k] * md->zeta[k]) / (2 * M_PI) : NAN;
    }
    if (!done_damped)
      snprintf(md->damped_method, sizeof md->damped_method,
               "modal estimate phi'C phi / (2 w phi'M phi), lowest %d modes", nshape);
    free(Kr);
    free(Mr);
    free(Cr);
    free(Kw);
    free(Mw);
    n = L.n;
  } else {
    /* banded: RCM order of the K + M pattern, then dsbgvx */
    Trip ta = {0};
    for (int k = 0; k < tk.n; k++)
      if (trip_add(&ta, tk.r[k], tk.c[k], 1.0)) {
        trip_free(&ta);
        goto oom;
      }
    for (int k = 0; k < tm.n; k++)
      if (trip_add(&ta, tm.r[k], tm.c[k], 1.0)) {
        trip_free(&ta);
        goto oom;
      }
    perm = malloc((size_t)n * sizeof *perm);
    int *inv = malloc((size_t)n * sizeof *inv);
    if (!perm || !inv || csc_build(&ta, n, &Ap, &Ai, &Ax) || rcm(n, Ap, Ai, perm)) {
      free(inv);
      trip_free(&ta);
      goto oom;
    }
    trip_free(&ta);
    for (int k = 0; k < n; k++) inv[perm[k]] = k;
    int kd = 0;
    for (int j = 0; j < n; j++)
      for (int k = Ap[j]; k < Ap[j + 1]; k++) {
        int d = abs(inv[Ai[k]] - inv[j]);
        if (d > kd) kd = d;
      }
    /* mass must be positive definite here */
    double *Mdiag = calloc((size_t)n, sizeof *Mdiag);
    if (!Mdiag) {
      free(inv);
      goto oom;
    }
    for (int k = 0; k < tm.n; k++)
      if (tm.r[k] == tm.c[k]) Mdiag[tm.r[k]] += tm.v[k];
    for (int j = 0; j < n; j++)
      if (!(Mdiag[j] > 0)) {
        free(Mdiag);
        free(inv);
        rc = dt_error_set(err, DT_ERR_INPUT, m->file, 0, 0, NULL,
                          "modes: massless inertias (J = 0) need the dense solver (%d coordinates "
                          "> %d)",
                          n, dense_limit);
        goto done;
      }
    free(Mdiag);
    int ld = kd + 1;
    double *AB = calloc((size_t)ld * n, sizeof *AB), *BB = calloc((size_t)ld * n, sizeof *BB);
    double *AB2 = calloc((size_t)ld * n, sizeof *AB2), *BB2 = calloc((size_t)ld * n, sizeof *BB2);
    double *Q = NULL;
    lapack_int *ifail = calloc((size_t)n, sizeof *ifail), mfound = 0;
    vec = calloc((size_t)n * nshape + 1, sizeof *vec);
    if (!AB || !BB || !AB2 || !BB2 || !ifail || !vec) {
      free(AB);
      free(BB);
      free(AB2);
      free(BB2);
      free(ifail);
      free(inv);
      goto oom;
    }
    /* column-major upper band: AB[(kd + i - j) + j*ld] = A(i, j) for i <= j */
    for (int k = 0; k < tk.n; k++) {
      int i = inv[tk.r[k]], j = inv[tk.c[k]];
      if (i <= j)
        AB[(size_t)(kd + i - j) + (size_t)j * ld] += i == j ? tk.v[k] : 0.5 * tk.v[k];
      else
        AB[(size_t)(kd + j - i) + (size_t)i * ld] += 0.5 * tk.v[k];
    }
    for (int k = 0; k < tm.n; k++) {
      int i = inv[tm.r[k]], j = inv[tm.c[k]];
      if (i <= j)
        BB[(size_t)(kd + i - j) + (size_t)j * ld] += i == j ? tm.v[k] : 0.5 * tm.v[k];
      else
        BB[(size_t)(kd + j - i) + (size_t)i * ld] += 0.5 * tm.v[k];
    }
    memcpy(AB2, AB, (size_t)ld * n * sizeof *AB);
    memcpy(BB2, BB, (size_t)ld * n * sizeof *BB);
    int info = LAPACKE_dsbgvx(LAPACK_COL_MAJOR, 'N', 'A', 'U', n, kd, kd, AB, ld, BB, ld, NULL, n, 0, 0, 0, 0,
                              0.0, &mfound, lam, NULL, n, ifail);
    if (info == 0 && nshape > 0) {
      /* the lowest nshape vectors by shifted inverse iteration on the band
       * pencil (banded LU, M-orthogonalised): O(n kd^2) each, where the
       * eigenvector option of dsbgvx would form an n x n matrix */
      double lmx = 0;
      for (int k = 0; k < n; k++)
        if (fabs(lam[k]) > lmx) lmx = fabs(lam[k]);
      int ldg = 3 * kd + 1;
      double *G = malloc((size_t)ldg * n * sizeof *G), *xv = malloc((size_t)n * sizeof *xv);
      double *bv = malloc((size_t)n * sizeof *bv);
      lapack_int *ipv = malloc((size_t)n * sizeof *ipv);
      if (!G || !xv || !bv || !ipv) {
        free(G);
        free(xv);
        free(bv);
        free(ipv);
        free(AB);
        free(BB);
        free(AB2);
        free(BB2);
        free(ifail);
        free(inv);
        goto oom;
      }
#define SYMB(A_, i_, j_)                                             \
  ((i_) <= (j_) ? (A_)[(size_t)(kd + (i_) - (j_)) + (size_t)(j_)*ld] \
                : (A_)[(size_t)(kd + (j_) - (i_)) + (size_t)(i_)*ld])
      for (int k = 0; k < nshape && info == 0; k++) {
        double sig = lam[k] - 1e-9 * (fabs(lam[k]) + 1e-6 * lmx) - 1e-12 * lmx;
        memset(G, 0, (size_t)ldg * n * sizeof *G);
        for (int j = 0; j < n; j++)
          for (int i = j - kd < 0 ? 0 : j - kd; i <= j + kd && i < n; i++)
            G[(size_t)(2 * kd + i - j) + (size_t)j * ldg] = SYMB(AB2, i, j) - sig * SYMB(BB2, i, j);
        info = LAPACKE_dgbtrf(LAPACK_COL_MAJOR, n, n, kd, kd, G, ldg, ipv);
        if (info > 0) info = 0; /* an exactly singular pivot: the solve still gives the direction */
        for (int i = 0; i < n; i++) xv[i] = 1.0 + 0.3 * sin(1.7 * i + 0.9 * k);
        for (int itr = 0; itr < 4 && info == 0; itr++) {
          for (int i = 0; i < n; i++) {
            double acc = 0;
            for (int j = i - kd < 0 ? 0 : i - kd; j <= i + kd && j < n; j++) acc += SYMB(BB2, i, j) * xv[j];
            bv[i] = acc;
          }
          info = LAPACKE_dgbtrs(LAPACK_COL_MAJOR, 'N', n, kd, kd, 1, G, ldg, ipv, bv, n);
          /* M-orthogonal to the vectors found so far, M-normalised */
          for (int q = 0; q <= k; q++) {
            const double *f = q < k ? vec + (size_t)q * n : NULL;
            double *y = bv, mn = 0;
            if (f) {
              for (int i = 0; i < n; i++) {
                double acc = 0;
                for (int j = i - kd < 0 ? 0 : i - kd; j <= i + kd && j < n; j++)
                  acc += SYMB(BB2, i, j) * y[j];
                mn += f[i] * acc;
              }
              for (int i = 0; i < n; i++) y[i] -= mn * f[i];
            } else {
              for (int i = 0; i < n; i++) {
                double acc = 0;
                for (int j = i - kd < 0 ? 0 : i - kd; j <= i + kd && j < n; j++)
                  acc += SYMB(BB2, i, j) * y[j];
                mn += y[i] * acc;
              }
              double sc = mn > 0 ? 1.0 / sqrt(mn) : 1.0;
              for (int i = 0; i < n; i++) y[i] *= sc;
            }
          }
          memcpy(xv, bv, (size_t)n * sizeof *xv);
        }
        memcpy(vec + (size_t)k * n, xv, (size_t)n * sizeof *xv);
      }
#undef SYMB
      free(G);
      free(xv);
      free(bv);
      free(ipv);
      if (info == 0)
        for (int k = 0; k < nshape; k++)
          for (int i = 0; i < n; i++) phi[(size_t)k * n + perm[i]] = vec[(size_t)k * n + i];
    }
    free(Q);
    free(AB);
    free(BB);
    free(AB2);
    free(BB2);
    free(ifail);
    free(inv);
    if (info != 0) {
      rc = dt_error_set(err, DT_ERR_SOLVER, m->file, 0, 0, NULL, "modes: LAPACKE_dsbgvx failed (info %d)",
                        info);
      goto done;
    }
    snprintf(md->method, sizeof md->method, "banded dsbgvx (bandwidth %d after RCM)", kd);
    double lmax = 0;
    for (int k = 0; k < n; k++)
      if (fabs(lam[k]) > lmax) lmax = fabs(lam[k]);
    for (int k = 0; k < n; k++) md->rigid[k] = lam[k] <= 1e-10 * lmax || lmax == 0;
    /* modal damping estimate for the shaped modes */
    double *Cp = calloc((size_t)n, sizeof *Cp), *Mp = calloc((size_t)n, sizeof *Mp);
    if (!Cp || !Mp) {
      free(Cp);
      free(Mp);
      goto oom;
    }
    for (int k = 0; k < n; k++) {
      md->zeta[k] = md->dfreq_hz[k] = NAN;
      if (k >= nshape || md->rigid[k]) continue;
      const double *f = phi + (size_t)k * n;
      double num = 0, den = 0;
      for (int q = 0; q < tc.n; q++) num += f[tc.r[q]] * tc.v[q] * f[tc.c[q]];
      for (int q = 0; q < tm.n; q++) den += f[tm.r[q]] * tm.v[q] * f[tm.c[q]];
      double om = sqrt(lam[k]);
      md->zeta[k] = den > 0 ? num / (2 * om * den) : NAN;
      md->dfreq_hz[k] = md->zeta[k] < 1 ? om * sqrt(1 - md->zeta[k] * md->zeta[k]) / (2 * M_PI) : NAN;
    }
    free(Cp);
    free(Mp);
    snprintf(md->damped_method, sizeof md->damped_method,
             "modal estimate phi'C phi / (2 w phi'M phi), lowest %d modes", nshape);
  }
  for (int k = 0; k < md->nmodes; k++) md->freq_hz[k] = md->rigid[k] ? 0.0 : sqrt(lam[k]) / (2 * M_PI);
  /* shapes at the inertias and strain-energy shares */
  md->nshape = nshape;
  md->shape = calloc((size_t)nshape * N + 1, sizeof *md->shape);
  md->energy = calloc((size_t)nshape * E + 1, sizeof *md->energy);
  md->govern = calloc((size_t)nshape + 1, sizeof *md->govern);
  if (!md->shape || !md->energy || !md->govern) goto oom;
  for (int k = 0; k < nshape; k++) {
    double *th = md->shape + (size_t)k * N;
    const double *f = phi + (size_t)k * n;
    double big = 0;
    int ib = -1;
    for (int i = 0; i < N; i++) {
      th[i] = lin_val(&L, i, f);
      if (fabs(th[i]) > big) {
        big = fabs(th[i]);
        ib = i;
      }
    }
    if (ib >= 0 && big > 0) {
      double s = th[ib] > 0 ? 1.0 / big : -1.0 / big;
      for (int i = 0; i < N; i++) th[i] *= s;
    }
    double *en = md->energy + (size_t)k * E, tot = 0;
    for (int e = 0; e < E; e++) {
      const dtElem *el = &m->elem[e];
      double a[2];
      for (int j = 0; j < 2; j++) a[j] = el->node[j] >= 0 ? th[el->node[j]] : 0.0;
      const double *x = v.Ke[e];
      double Ee = 0.5 * (a[0] * (x[0] * a[0] + x[1] * a[1]) + a[1] * (x[2] * a[0] + x[3] * a[1]));
      en[e] = Ee > 0 ? Ee : 0.0;
      tot += en[e];
    }
    md->govern[k] = -1;
    if (tot > 0 && !md->rigid[k]) {
      double best = -1;
      for (int e = 0; e < E; e++) {
        en[e] /= tot;
        if (en[e] > best) {
          best = en[e];
          md->govern[k] = e;
        }
      }
    } else {
      for (int e = 0; e < E; e++) en[e] = 0.0;
    }
  }
  rc = 0;
  goto done;
oom:
  rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
done:
  if (rc) dt_modes_free(md);
  trip_free(&tk);
  trip_free(&tc);
  trip_free(&tm);
  ev_free(&v);
  lin_free(&L);
  free(p);
  free(pw);
  free(K);
  free(C);
  free(M);
  free(Tg);
  free(lam);
  free(vec);
  free(phi);
  free(keep);
  free(perm);
  free(Ap);
  free(Ai);
  free(Ax);
  return rc;
}
