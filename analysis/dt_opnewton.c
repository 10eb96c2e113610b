/* dtsim: the damped Newton of the operating point (see dt_lin_internal.h):
 * residual, Jacobian with the gauge slots' speed and acceleration columns,
 * dead-zone models for elements in a gap, Levenberg-Marquardt steps with
 * backtracking. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dt_lin_internal.h"
#include "dt_linear.h"

static int oom(dtError *err) { return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory"); }

/* unknown vector x -> p and accelerations (a floating component's gauge slot
 * holds its speed (steady) or acceleration (accelerating)) */
static void op_unpack(dtOpWork *w, const double *x) {
  for (int j = 0; j < w->n; j++) w->p[j] = x[j];
  for (int c = 0; c < w->nc; c++) {
    w->acc[c] = w->kind[c] == DT_OP_ACCEL ? w->sig[c] * x[w->cref[w->lead[c]]] : 0.0;
    if (w->kind[c] != DT_OP_STATIC) w->p[w->cref[c]] = 0.0;
  }
}

/* The pins of the free rotations beyond rho (dtOpWork.xn, xu): on a
 * residual R -> R - xu (xu' R) + pin_k xu (xn' p), and on a Newton system
 * (J, rhs = -R) J -> J - xu (xu' J) + pin_k xu xn', rhs likewise.  0 or -1. */
static void pin_resid(const dtOpWork *w, double *R) {
  int n = w->n;
  for (int q = 0; q < w->nxn; q++) {
    const double *u = w->xu + (size_t)q * n, *v = w->xn + (size_t)q * n;
    double d = 0, a = 0;
    for (int j = 0; j < n; j++) {
      d += u[j] * R[j];
      a += v[j] * w->p[j];
    }
    for (int j = 0; j < n; j++) R[j] += u[j] * (w->pin_k * a - d);
  }
}

static int pin_system(const dtOpWork *w, dtTrip *tr, double *rhs) {
  int n = w->n, base = tr->n;
  double *r = w->nxn ? malloc((size_t)n * sizeof *r) : NULL;
  if (w->nxn && !r) return -1;
  for (int q = 0; q < w->nxn; q++) {
    const double *u = w->xu + (size_t)q * n, *v = w->xn + (size_t)q * n;
    memset(r, 0, (size_t)n * sizeof *r);
    for (int t = 0; t < base; t++) r[tr->c[t]] += u[tr->r[t]] * tr->v[t];
    double d = 0, a = 0;
    for (int j = 0; j < n; j++) {
      d += u[j] * rhs[j];
      a += v[j] * w->p[j];
    }
    for (int j = 0; j < n; j++) rhs[j] -= u[j] * (d + w->pin_k * a);
    for (int i = 0; i < n; i++) {
      if (u[i] == 0.0) continue;
      for (int j = 0; j < n; j++) {
        double x = -u[i] * r[j] + w->pin_k * u[i] * v[j];
        if (x != 0.0 && dt_trip_add(tr, i, j, x)) {
          free(r);
          return -1;
        }
      }
    }
  }
  free(r);
  return 0;
}

/* residual R(x): generalised force minus inertia forces of uniform acceleration */
int dt_op_resid(dtOpWork *w, const double *x, double *R) {
  op_unpack(w, x);
  for (int j = 0; j < w->n; j++) {
    int c = w->comp[j];
    double Om = w->speedslot[c] ? x[w->cref[c]] : w->kind[c] == DT_OP_ACCEL ? w->Omega[c] : 0.0;
    w->pw[j] = w->rho[j] * Om;
  }
  dt_lin_ev_kin(&w->v, w->p, w->pw);
  int rc = dt_lin_ev_elems(&w->v);
  if (rc) return rc;
  dt_lin_ev_force(&w->v, R);
  for (int j = 0; j < w->n; j++) {
    int c = w->comp[j];
    if (w->kind[c] == DT_OP_ACCEL) R[j] -= w->Mr_rho[j] * w->acc[c];
  }
  pin_resid(w, R);
  return 0;
}

static double vmaxabs(const double *a, int n) {
  double v = 0;
  for (int i = 0; i < n; i++)
    if (fabs(a[i]) > v) v = fabs(a[i]);
  return v;
}

/* ---- dead zones ----
 * An element in a dead zone (clearance, backlash) has no tangent there, so
 * Newton cannot cross the gap.  For such an element probe along theta_from
 * on both sides for the nearest point where it has one (Q_p, dQ_p at offset
 * d).  A first solve uses the mean of the two sides' stiffness to see which
 * way the element is pushed; the Newton step then uses the affine model of
 * that side, Q(u + du) ~ Q_p + dQ_p (du - d e_from). */
typedef struct DeadSide {
  int found;
  double d, Q[2], dQ[2][2];
} DeadSide;

static int dead_probe(dtOpWork *w, int e, DeadSide side[2]) {
  const dtModel *m = w->m;
  const dtElem *el = &m->elem[e];
  dtKin k0;
  dt_lin_elem_kin(&w->v, el, &k0);
  double *ms = w->v.ms + m->ms_off[e];
  int (*ev)(const dtElem *, const dtKin *, const double *, dtElemOut *) =
      el->type->eval_mean ? el->type->eval_mean : el->type->eval;
  int any = 0, rolling = el->has_tie || (el->type->kin_ratio && el->type->kin_ratio(el) != 0.0);
  for (int sd = 0; sd < 2; sd++) {
    double s = sd ? -1.0 : 1.0, h0 = 1e-12 * (1.0 + fabs(k0.th[0]));
    side[sd].found = 0;
    for (int it = 0; it < 90; it++) {
      double h = ldexp(h0, it); /* h0 2^it: exact, as doubling was */
      dtKin k2 = k0;
      k2.th[0] += s * h;
      /* a rolling contact (a mesh: the speeds tie by a ratio, or three of
       * them) is probed at its own speeds, else at no relative speed */
      if (!rolling) k2.w[0] = k0.w[1] + s * 1e-30;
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

/* Is column col the gauge slot of a floating component? */
static int gauge_col(const dtOpWork *w, int col) {
  int c = w->comp[col];
  return w->kind[c] != DT_OP_STATIC && col == w->cref[c];
}

/* Add an element's model: wsd[0], wsd[1] weights of the two sides; with
 * offsets (affine) when affine != 0. */
static int dead_add(dtOpWork *w, int e, const DeadSide side[2], const double wsd[2], int affine, dtTrip *tr,
                    double *rhs) {
  const dtElem *el = &w->m->elem[e];
  int tj[2][4 * DT_MAXTERM], np[2];
  double tc[2][4 * DT_MAXTERM];
  for (int j = 0; j < 2; j++) np[j] = dt_lin_port(w->m, &w->L, el, j, tj[j], tc[j]);
  for (int sd = 0; sd < 2; sd++) {
    if (!side[sd].found || wsd[sd] == 0.0) continue;
    const DeadSide *S = &side[sd];
    for (int a = 0; a < 2; a++) {
      double off = S->Q[a] - S->dQ[a][0] * S->d;
      for (int ka = 0; ka < np[a]; ka++) {
        if (affine) rhs[tj[a][ka]] -= wsd[sd] * tc[a][ka] * off;
        for (int b = 0; b < 2; b++)
          for (int kb = 0; kb < np[b]; kb++) {
            int col = tj[b][kb];
            if (gauge_col(w, col)) continue;
            if (dt_trip_add(tr, tj[a][ka], col, wsd[sd] * tc[a][ka] * S->dQ[a][b] * tc[b][kb])) return -1;
          }
      }
    }
  }
  return 0;
}

/* The side each dead element is pushed to by the mean-stiffness solve tmp. */
static int dead_push(const dtOpWork *w, const dtElem *el, const double *tmp) {
  double du[2] = {0, 0};
  for (int j = 0; j < 2; j++) {
    int tj[4 * DT_MAXTERM];
    double tc[4 * DT_MAXTERM];
    int np = dt_lin_port(w->m, &w->L, el, j, tj, tc);
    for (int k = 0; k < np; k++)
      if (!gauge_col(w, tj[k])) du[j] += tc[k] * tmp[tj[k]];
  }
  /* the direction its relative motion (the dead zone's variable) takes */
  dtKin k0 = {.t = dt_lin_time(w->m)}, k1;
  k1 = k0;
  double sc = fmax(fabs(du[0]), fabs(du[1]));
  if (!(sc > 0)) return 0;
  for (int j = 0; j < 2; j++) k1.th[j] = du[j] / sc;
  dtElemOut o0, o1;
  memset(&o0, 0, sizeof o0);
  memset(&o1, 0, sizeof o1);
  const double *ms = w->v.ms + w->m->ms_off[el - w->m->elem];
  double push = du[0] - du[1];
  if (el->type->eval(el, &k0, ms, &o0) == 0 && el->type->eval(el, &k1, ms, &o1) == 0) push = o1.rel - o0.rel;
  return push > 0 ? 1 : push < 0 ? -1 : 0;
}

/* Newton step with dead-zone models; dx holds -R on entry, the step on exit.
 * tr holds the Jacobian (restored on exit).  0, 1 (singular) or -1 (memory). */
static int newton_step(dtOpWork *w, dtTrip *tr, double *dx) {
  const dtModel *m = w->m;
  int n = w->n, base = tr->n, rc = 0, nd = 0;
  int *dead = calloc((size_t)m->nelem + 1, sizeof *dead);
  DeadSide(*sides)[2] = calloc((size_t)m->nelem + 1, sizeof *sides);
  double *tmp = malloc(((size_t)n + 1) * sizeof *tmp);
  if (!dead || !sides || !tmp) {
    rc = -1;
    goto out;
  }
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
    const double wm[2] = {0.5, 0.5};
    for (int e = 0; e < m->nelem; e++)
      if (dead[e] && dead_add(w, e, sides[e], wm, 0, tr, NULL)) {
        rc = -1;
        goto out;
      }
    memcpy(tmp, dx, (size_t)n * sizeof *tmp);
    if (pin_system(w, tr, tmp)) {
      rc = -1;
      goto out;
    }
    int ls = dt_klu_solve_trip(n, tr, tmp);
    tr->n = base;
    for (int e = 0; e < m->nelem; e++) {
      if (!dead[e]) continue;
      int push = ls ? 0 : dead_push(w, &m->elem[e], tmp);
      double wsd[2] = {push > 0 ? 1.0 : 0.0, push < 0 ? 1.0 : 0.0};
      if (push != 0 && dead_add(w, e, sides[e], wsd, 1, tr, dx)) {
        rc = -1;
        goto out;
      }
    }
  }
  if (pin_system(w, tr, dx)) {
    rc = -1;
    goto out;
  }
  rc = dt_klu_solve_trip(n, tr, dx) ? 1 : 0;
out:
  tr->n = base;
  free(dead);
  free(sides);
  free(tmp);
  return rc;
}

/* ---- components with more than one free rotation ---- */

/* The free rotations of the components in use as columns of B (n x K,
 * dense): rho for one, the null space basis for several; col0[c] the first. */
static double *free_basis(const dtOpWork *w, const int *use, int *K, int *col0) {
  const dtLinComp *C = &w->C;
  int n = w->n, k = 0;
  for (int c = 0; c < C->nc; c++) {
    col0[c] = k;
    k += use[c] ? C->nfree[c] : 0;
  }
  *K = k;
  double *B = calloc((size_t)n * (size_t)k + 1, sizeof *B);
  if (!B) return NULL;
  for (int j = 0; j < n; j++) {
    int c = C->comp[j], nf = use[c] ? C->nfree[c] : 0;
    for (int q = 0; q < nf; q++) B[(size_t)j * k + col0[c] + q] = nf > 1 ? C->nb[j][q] : C->rho[j];
  }
  return B;
}

/* The components the speed balance needs (use[c] = 1): those with several
 * free rotations and every component joined to them through speed tangents
 * (dampers, slipping friction slopes), at rest.  0 or -1 (memory). */
static int free_parts(dtOpWork *w, int *use) {
  const dtLinComp *C = &w->C;
  int n = w->n;
  for (int j = 0; j < n; j++) w->p[j] = w->pw[j] = 0.0;
  dt_lin_ev_kin(&w->v, w->p, w->pw);
  dtTrip tc = {0};
  int rc = dt_lin_ev_elems(&w->v) ? 0 : dt_lin_assemble(&w->v, w->v.Ce, 1.0, &tc);
  for (int c = 0; c < C->nc; c++) use[c] = C->nfree[c] > 1;
  for (int grow = 1; !rc && grow;) {
    grow = 0;
    for (int t = 0; t < tc.n; t++) {
      int a = C->comp[tc.r[t]], b = C->comp[tc.c[t]];
      if (tc.v[t] == 0.0 || use[a] == use[b] || C->grounded[a] || C->grounded[b]) continue;
      use[a] = use[b] = 1;
      grow = 1;
    }
  }
  dt_trip_free(&tc);
  return rc;
}

/* g = B' R(p = 0, pw = B s), G = dg/ds = -B' C B (C: the speed tangents). */
static int free_balance(dtOpWork *w, const double *B, int K, const double *sv, double *g, double *G) {
  int n = w->n;
  for (int j = 0; j < n; j++) {
    w->p[j] = 0.0;
    w->pw[j] = 0.0;
    for (int q = 0; q < K; q++) w->pw[j] += B[(size_t)j * K + q] * sv[q];
  }
  dt_lin_ev_kin(&w->v, w->p, w->pw);
  int rc = dt_lin_ev_elems(&w->v);
  if (rc) return rc;
  dt_lin_ev_force(&w->v, w->R);
  for (int q = 0; q < K; q++) {
    g[q] = 0.0;
    for (int j = 0; j < n; j++) g[q] += B[(size_t)j * K + q] * w->R[j];
  }
  dtTrip tc = {0};
  if (dt_lin_assemble(&w->v, w->v.Ce, 1.0, &tc)) {
    dt_trip_free(&tc);
    return -1;
  }
  memset(G, 0, (size_t)K * K * sizeof *G);
  for (int t = 0; t < tc.n; t++)
    for (int a = 0; a < K; a++) {
      double ba = B[(size_t)tc.r[t] * K + a];
      if (ba == 0.0) continue;
      for (int b = 0; b < K; b++) G[(size_t)a * K + b] -= ba * tc.v[t] * B[(size_t)tc.c[t] * K + b];
    }
  dt_trip_free(&tc);
  return 0;
}

/* Solve G d = -g (K x K, Gaussian elimination with partial pivoting); 1
 * when G is singular relative to its largest entry. */
static int small_solve(int K, double *G, double *g, double *d) {
  double gmax = 0;
  for (int k = 0; k < K * K; k++) gmax = fmax(gmax, fabs(G[k]));
  for (int k = 0; k < K; k++) d[k] = -g[k];
  for (int c = 0; c < K; c++) {
    int pr = c;
    for (int r = c + 1; r < K; r++)
      if (fabs(G[(size_t)r * K + c]) > fabs(G[(size_t)pr * K + c])) pr = r;
    if (!(fabs(G[(size_t)pr * K + c]) > 1e-12 * gmax)) return 1;
    if (pr != c) {
      for (int k = 0; k < K; k++) {
        double t = G[(size_t)c * K + k];
        G[(size_t)c * K + k] = G[(size_t)pr * K + k];
        G[(size_t)pr * K + k] = t;
      }
      double t = d[c];
      d[c] = d[pr];
      d[pr] = t;
    }
    for (int r = c + 1; r < K; r++) {
      double f = G[(size_t)r * K + c] / G[(size_t)c * K + c];
      for (int k = c; k < K; k++) G[(size_t)r * K + k] -= f * G[(size_t)c * K + k];
      d[r] -= f * d[c];
    }
  }
  for (int c = K - 1; c >= 0; c--) {
    for (int k = c + 1; k < K; k++) d[c] -= G[(size_t)c * K + k] * d[k];
    d[c] /= G[(size_t)c * K + c];
  }
  return 0;
}

/* rho of component c from its basis coefficients sv, normalised at its
 * largest coordinate (the reference); the other free rotations, 0 at the
 * reference and orthonormal, into w->xn. */
static int free_pattern(dtOpWork *w, int c, const double *sv, const double *Crho) {
  dtLinComp *C = &w->C;
  int n = w->n, nf = C->nfree[c], best = -1;
  for (int j = 0; j < n; j++) {
    if (C->comp[j] != c) continue;
    double r = 0;
    for (int q = 0; q < nf; q++) r += C->nb[j][q] * sv[q];
    C->rho[j] = r;
    if (best < 0 || fabs(r) > fabs(C->rho[best])) best = j;
  }
  if (best < 0 || C->rho[best] == 0.0) return 1;
  double s0 = C->rho[best];
  for (int j = 0; j < n; j++)
    if (C->comp[j] == c) {
      C->rho[j] /= s0;
      if (fabs(C->rho[j]) < 1e-13) C->rho[j] = 0.0;
    }
  C->ref[c] = best;
  double *xn = realloc(w->xn, (size_t)(w->nxn + nf) * (size_t)n * sizeof *xn);
  double *xu = xn ? realloc(w->xu, (size_t)(w->nxn + nf) * (size_t)n * sizeof *xu) : NULL;
  if (xn) w->xn = xn;
  if (xu) w->xu = xu;
  if (!xn || !xu) return -1;
  /* the balances that hold at every scale: free rotations u with u' C rho = 0 */
  double a[DT_LIN_MAXFREE] = {0};
  int piv = 0;
  for (int q = 0; q < nf; q++) {
    for (int j = 0; j < n; j++)
      if (C->comp[j] == c) a[q] += C->nb[j][q] * Crho[j] / s0;
    if (fabs(a[q]) > fabs(a[piv])) piv = q;
  }
  if (!(fabs(a[piv]) > 0)) return 1;
  int nu = w->nxn;
  for (int q = 0; q < nf; q++) {
    if (q == piv) continue;
    double *u = xu + (size_t)nu * n;
    for (int j = 0; j < n; j++) u[j] = C->comp[j] == c ? C->nb[j][q] - a[q] / a[piv] * C->nb[j][piv] : 0.0;
    for (int k = 0; k < nu; k++) {
      const double *o = xu + (size_t)k * n;
      double dot = 0;
      for (int j = 0; j < n; j++) dot += o[j] * u[j];
      for (int j = 0; j < n; j++) u[j] -= dot * o[j];
    }
    double nv = 0;
    for (int j = 0; j < n; j++) nv += u[j] * u[j];
    if (!(nv > 1e-20)) return 1;
    for (int j = 0; j < n; j++) u[j] /= sqrt(nv);
    nu++;
  }
  for (int q = 0; q < nf; q++) {
    double *v = xn + (size_t)w->nxn * n;
    for (int j = 0; j < n; j++) v[j] = C->comp[j] == c ? C->nb[j][q] - C->nb[best][q] * C->rho[j] : 0.0;
    for (int k = 0; k < w->nxn; k++) {
      const double *u = xn + (size_t)k * n;
      double dot = 0;
      for (int j = 0; j < n; j++) dot += u[j] * v[j];
      for (int j = 0; j < n; j++) v[j] -= dot * u[j];
    }
    double nv = 0;
    for (int j = 0; j < n; j++) nv += v[j] * v[j];
    if (!(nv > 1e-20)) continue; /* rho's own direction */
    for (int j = 0; j < n; j++) v[j] /= sqrt(nv);
    w->nxn++;
  }
  return w->nxn == nu ? 0 : 1;
}

int dt_op_free_speeds(dtOpWork *w, dtError *err) {
  const dtModel *m = w->m;
  dtLinComp *C = &w->C;
  int any = 0;
  for (int c = 0; c < C->nc; c++) any |= C->nfree[c] > 1;
  if (!any) return 0;
  int K = 0, rc = 0;
  int *col0 = calloc((size_t)C->nc + 1, sizeof *col0), *use = calloc((size_t)C->nc + 1, sizeof *use);
  double *B = col0 && use && !free_parts(w, use) ? free_basis(w, use, &K, col0) : NULL;
  double *sv = calloc((size_t)K + 1, sizeof *sv), *g = calloc((size_t)K + 1, sizeof *g);
  double *G = calloc((size_t)K * K + 1, sizeof *G), *d = calloc((size_t)K + 1, sizeof *d);
  if (!B || !sv || !g || !G || !d) {
    rc = oom(err);
    goto out;
  }
  double Ts = 0;
  for (int l = 0; l < m->nload; l++) Ts += fabs(w->load_scale * dt_signal_mean(&m->load[l].torque));
  if (!(Ts > 0)) Ts = 1.0;
  int ok = 0;
  for (int it = 0; it < 60 && !ok; it++) {
    int e = free_balance(w, B, K, sv, g, G);
    if (e) {
      rc = e < 0 ? oom(err)
                 : dt_error_set(err, DT_ERR_SOLVER, m->file, 0, 0, NULL,
                                "operating point: an element failed to evaluate");
      goto out;
    }
    double gmax = 0;
    for (int q = 0; q < K; q++) gmax = fmax(gmax, fabs(g[q]));
    if (it > 0 && gmax <= 1e-12 * Ts) {
      ok = 1;
      break;
    }
    if (small_solve(K, G, g, d)) break;
    for (int q = 0; q < K; q++) sv[q] += d[q];
  }
  /* at the balanced speeds: C rho's terms (rho: the speeds, B s) and the pins' scale */
  double *Crho = calloc((size_t)w->n + 1, sizeof *Crho);
  dtTrip tt = {0};
  if (!Crho ||
      (ok && (dt_lin_assemble(&w->v, w->v.Ce, 1.0, &tt) || dt_lin_assemble(&w->v, w->v.Ke, 1.0, &tt)))) {
    free(Crho);
    dt_trip_free(&tt);
    rc = oom(err);
    goto out;
  }
  w->pin_k = 0.0;
  for (int t = 0; ok && t < tt.n; t++)
    if (tt.r[t] == tt.c[t]) w->pin_k = fmax(w->pin_k, fabs(tt.v[t]));
  if (!(w->pin_k > 0)) w->pin_k = 1.0;
  dt_trip_free(&tt);
  if (ok && dt_lin_assemble(&w->v, w->v.Ce, 1.0, &tt)) {
    free(Crho);
    rc = oom(err);
    goto out;
  }
  for (int t = 0; t < tt.n; t++) Crho[tt.r[t]] += tt.v[t] * w->pw[tt.c[t]];
  dt_trip_free(&tt);
  for (int c = 0; !rc && c < C->nc; c++) {
    if (C->nfree[c] < 2) continue;
    int f = ok ? free_pattern(w, c, sv + col0[c], Crho) : 1;
    if (f < 0) rc = oom(err);
    if (f > 0)
      rc = dt_error_set(err, DT_ERR_INPUT, m->file, 0, 0, NULL,
                        "operating point: a part of the network has more than one independent free "
                        "rotation (e.g. an open differential) and its speed-dependent torques (dampers, "
                        "slipping friction) do not determine its steady motion");
  }
  free(Crho);
  for (int j = 0; j < w->n; j++) w->p[j] = w->pw[j] = 0.0;
out:
  free(col0);
  free(use);
  free(B);
  free(sv);
  free(g);
  free(G);
  free(d);
  return rc;
}

/* ---- Newton / Levenberg-Marquardt ---- */

/* Jacobian dR/dx into tr: -K with the gauge slots' columns replaced by the
 * speed (steady: -C rho) or acceleration (-M rho) columns; *dmax receives
 * the largest diagonal.  0 or -1 (memory). */
static int op_jacobian(dtOpWork *w, dtTrip *tr, double *dmax) {
  tr->n = 0;
  *dmax = 0.0;
  if (dt_lin_assemble(&w->v, w->v.Ke, -1.0, tr)) return -1;
  int k2 = 0;
  for (int k = 0; k < tr->n; k++) {
    if (gauge_col(w, tr->c[k])) continue;
    if (fabs(tr->v[k]) > *dmax && tr->r[k] == tr->c[k]) *dmax = fabs(tr->v[k]);
    tr->r[k2] = tr->r[k];
    tr->c[k2] = tr->c[k];
    tr->v[k2] = tr->v[k];
    k2++;
  }
  tr->n = k2;
  dtTrip tc = {0};
  int rc = dt_lin_assemble(&w->v, w->v.Ce, -1.0, &tc);
  for (int k = 0; !rc && k < tc.n; k++) {
    int c = w->comp[tc.c[k]];
    if (w->speedslot[c]) rc = dt_trip_add(tr, tc.r[k], w->cref[c], tc.v[k] * w->rho[tc.c[k]]);
  }
  dt_trip_free(&tc);
  for (int j = 0; !rc && j < w->n; j++) {
    int c = w->comp[j];
    if (w->kind[c] == DT_OP_ACCEL && w->Mr_rho[j] != 0.0)
      rc = dt_trip_add(tr, j, w->cref[w->lead[c]], -w->Mr_rho[j] * w->sig[c]);
  }
  if (*dmax == 0.0) *dmax = 1.0;
  return rc;
}

/* One accepted Levenberg-Marquardt step (regularisation mu adapted,
 * backtracking on max |R|).  1 accepted, 0 none found, -1 memory, or an
 * element's failure code (> 1 after negation: returned as rc + 1000). */
static int op_step(dtOpWork *w, dtTrip *tr, double dmax, double *mu) {
  int n = w->n;
  for (int tries = 0; tries < 30; tries++) {
    int base = tr->n;
    double reg = *mu * dmax;
    if (reg > 0)
      for (int j = 0; j < n; j++)
        if (dt_trip_add(tr, j, j, -reg)) return -1;
    for (int j = 0; j < n; j++) w->dx[j] = -w->R[j];
    int ls = newton_step(w, tr, w->dx);
    tr->n = base;
    if (ls < 0) return -1;
    if (ls || !isfinite(vmaxabs(w->dx, n))) {
      *mu = *mu > 0 ? *mu * 10 : 1e-12;
      continue;
    }
    for (int bt = 0; bt < 12; bt++) {
      double lam = ldexp(1.0, -bt); /* 1, 1/2, 1/4, ... (exact) */
      for (int j = 0; j < n; j++) w->Rt[j] = w->x[j] + lam * w->dx[j];
      if (dt_op_resid(w, w->Rt, w->R)) return 2;
      double r2 = vmaxabs(w->R, n);
      if (r2 < w->res * (1 - 1e-4 * lam) || r2 <= w->tol * w->Tscale) {
        memcpy(w->x, w->Rt, (size_t)n * sizeof *w->x);
        w->res = r2;
        *mu = *mu / 10 < 1e-14 ? 0.0 : *mu / 10;
        return 1;
      }
    }
    if (dt_op_resid(w, w->x, w->R)) return 2;
    *mu = *mu > 0 ? *mu * 10 : 1e-9;
  }
  return 0;
}

static int evalfail(const dtModel *m, dtError *err) {
  return dt_error_set(err, DT_ERR_SOLVER, m->file, 0, 0, NULL,
                      "operating point: an element failed to evaluate");
}

/* Damped Newton to |R| <= tol Tscale.  0, or the error (message: the
 * residual and the inertia with the largest imbalance). */
int dt_op_newton(dtOpWork *w, dtError *err) {
  const dtModel *m = w->m;
  dtTrip tr = {0};
  double mu = 0.0;
  int it = 0, conv = 0, rc = 0;
  if (dt_op_resid(w, w->x, w->R)) return evalfail(m, err);
  w->res = vmaxabs(w->R, w->n);
  for (it = 0; it < w->maxit; it++) {
    if (w->res <= w->tol * w->Tscale) {
      conv = 1;
      break;
    }
    double dmax;
    if (op_jacobian(w, &tr, &dmax)) {
      rc = -1;
      break;
    }
    int st = op_step(w, &tr, dmax, &mu);
    if (st == -1 || st == 2) {
      rc = st;
      break;
    }
    if (!st) break;
  }
  dt_trip_free(&tr);
  if (rc == -1) return oom(err);
  if (rc == 2) return evalfail(m, err);
  w->iterations = it;
  if (conv || w->res <= w->tol * w->Tscale) return 0;
  int worst = 0;
  for (int j = 0; j < w->n; j++)
    if (fabs(w->R[j]) > fabs(w->R[worst])) worst = j;
  const char *nm = NULL;
  for (int i = 0; i < m->ninertia && !nm; i++)
    for (int k = 0; k < w->L.tn[i]; k++)
      if (w->L.tj[i][k] == worst) nm = m->inertia[i].name;
  return dt_error_set(err, DT_ERR_SOLVER, m->file, 0, 0, NULL,
                      "operating point: no convergence after %d iterations (torque residual "
                      "%.3g N.m at inertia '%s')",
                      it, w->res, nm ? nm : "?");
}
