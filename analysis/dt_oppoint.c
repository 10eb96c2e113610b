/* dtsim: the operating point under the mean loads (see dt_linear.h):
 * components, their kind (static, steady, accelerating, held by friction),
 * damped Newton with dead-zone models, and the reported torques. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../solver/dt_sim.h"
#include "dt_lin_internal.h"
#include "dt_linear.h"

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
  const dtModel *m;
  dtLinEv v;
  dtLin L;
  dtLinComp C;
  int n, nc;
  int *comp, *cref, *kind; /* aliases of C.comp and C.ref; per component kind */
  double *rho;             /* alias of C.rho */
  double *p, *pw, *R, *Rt, *x, *dx, *acc, *Omega;
  double *Mr_rho; /* per coordinate: sum over component columns of M rho */
  double load_scale, tol, Tscale;
  int maxit, iterations;
  double res;
} OpWork;

static void work_free(OpWork *w) {
  dt_lin_ev_free(&w->v);
  dt_lin_comp_free(&w->C);
  dt_lin_free(&w->L);
  free(w->p);
  free(w->pw);
  free(w->R);
  free(w->Rt);
  free(w->x);
  free(w->dx);
  free(w->Mr_rho);
  free(w->kind);
  free(w->acc);
  free(w->Omega);
}

static int oom(dtError *err) { return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory"); }

/* Coordinates, components and scratch of one solve. */
static int work_init(OpWork *w, const dtModel *m, const int *lock, dtError *err) {
  memset(w, 0, sizeof *w);
  w->m = m;
  int rc = dt_lin_build(m, &w->L, err, lock);
  if (rc) return rc;
  int n = w->n = w->L.n;
  size_t sz = (size_t)n + 1;
  w->p = calloc(sz, sizeof *w->p);
  w->pw = calloc(sz, sizeof *w->pw);
  w->R = calloc(sz, sizeof *w->R);
  w->Rt = calloc(sz, sizeof *w->Rt);
  w->x = calloc(sz, sizeof *w->x);
  w->dx = calloc(sz, sizeof *w->dx);
  w->Mr_rho = calloc(sz, sizeof *w->Mr_rho);
  if (!w->p || !w->pw || !w->R || !w->Rt || !w->x || !w->dx || !w->Mr_rho || dt_lin_ev_alloc(&w->v, m, &w->L))
    return oom(err);
  if ((rc = dt_lin_components(m, &w->L, &w->C)))
    return rc == -2 ? dt_error_set(err, DT_ERR_INPUT, m->file, 0, 0, NULL,
                                   "operating point: a part of the network has more than one "
                                   "independent free rotation (e.g. an open differential): its "
                                   "steady motion is not determined")
                    : oom(err);
  w->nc = w->C.nc;
  w->comp = w->C.comp;
  w->cref = w->C.ref;
  w->rho = w->C.rho;
  w->kind = calloc((size_t)w->nc + 1, sizeof *w->kind);
  w->acc = calloc((size_t)w->nc + 1, sizeof *w->acc);
  w->Omega = calloc((size_t)w->nc + 1, sizeof *w->Omega);
  return w->kind && w->acc && w->Omega ? 0 : oom(err);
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
static int op_resid(OpWork *w, const double *x, double *R) {
  op_unpack(w, x);
  for (int j = 0; j < w->n; j++) {
    int c = w->comp[j];
    double Om = w->kind[c] == DT_OP_STEADY ? x[w->cref[c]] : w->kind[c] == DT_OP_ACCEL ? w->Omega[c] : 0.0;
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

static int dead_probe(OpWork *w, int e, DeadSide side[2]) {
  const dtModel *m = w->m;
  const dtElem *el = &m->elem[e];
  dtKin k0;
  k0.t = dt_lin_time(m);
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

/* Is column col the gauge slot of a floating component? */
static int gauge_col(const OpWork *w, int col) {
  int c = w->comp[col];
  return w->kind[c] != DT_OP_STATIC && col == w->cref[c];
}

/* Add an element's model: wsd[0], wsd[1] weights of the two sides; with
 * offsets (affine) when affine != 0. */
static int dead_add(OpWork *w, int e, const DeadSide side[2], const double wsd[2], int affine, dtTrip *tr,
                    double *rhs) {
  const dtElem *el = &w->m->elem[e];
  const dtLin *L = &w->L;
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
            int col = L->tj[ib][kb];
            if (gauge_col(w, col)) continue;
            if (dt_trip_add(tr, L->tj[ia][ka], col, wsd[sd] * L->tc[ia][ka] * S->dQ[a][b] * L->tc[ib][kb]))
              return -1;
          }
        }
      }
    }
  }
  return 0;
}

/* The side each dead element is pushed to by the mean-stiffness solve tmp. */
static int dead_push(const OpWork *w, const dtElem *el, const double *tmp) {
  double du[2] = {0, 0};
  for (int j = 0; j < 2; j++) {
    int i = el->node[j];
    if (i < 0) continue;
    for (int k = 0; k < w->L.tn[i]; k++) {
      int col = w->L.tj[i][k];
      if (!gauge_col(w, col)) du[j] += w->L.tc[i][k] * tmp[col];
    }
  }
  double push = du[0] - du[1];
  return push > 0 ? 1 : push < 0 ? -1 : 0;
}

/* Newton step with dead-zone models; dx holds -R on entry, the step on exit.
 * tr holds the Jacobian (restored on exit).  0, 1 (singular) or -1 (memory). */
static int newton_step(OpWork *w, dtTrip *tr, double *dx) {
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
  rc = dt_klu_solve_trip(n, tr, dx) ? 1 : 0;
out:
  tr->n = base;
  free(dead);
  free(sides);
  free(tmp);
  return rc;
}

/* ---- set-up ---- */

/* Reference speed of each component from the speed at the initial inertia,
 * and the mass each component's uniform motion sees. */
static int op_speeds_mass(OpWork *w, double speed0) {
  const dtModel *m = w->m;
  int ia = m->init_at >= 0 && m->init_at < m->ninertia ? m->init_at : 0;
  double wr = dt_lin_val(&w->L, ia, w->rho);
  int cia = w->L.tn[ia] ? w->comp[w->L.tj[ia][0]] : -1;
  for (int c = 0; c < w->nc; c++) w->Omega[c] = (c == cia && wr != 0.0) ? speed0 / wr : 0.0;
  dtTrip tm = {0};
  if (dt_lin_assemble_mass(m, &w->L, &tm)) {
    dt_trip_free(&tm);
    return -1;
  }
  for (int k = 0; k < tm.n; k++) w->Mr_rho[tm.r[k]] += tm.v[k] * w->rho[tm.c[k]];
  dt_trip_free(&tm);
  return 0;
}

/* Kind of every component: static when grounded; steady when a drag (a
 * damper to ground, a slipping friction's slope) depends on its speed; else
 * accelerating.  A slipping Coulomb friction has no drag: a friction-only
 * component is accelerated unless its friction holds it (op_held). */
static int op_classify(OpWork *w) {
  int n = w->n, nc = w->nc, rc = 0;
  for (int j = 0; j < n; j++) w->pw[j] = w->rho[j] * w->Omega[w->comp[j]];
  dt_lin_ev_kin(&w->v, w->p, w->pw);
  if ((rc = dt_lin_ev_elems(&w->v))) return 1;
  dtTrip tc = {0};
  double *drag = calloc((size_t)nc + 1, sizeof *drag), *dsc = calloc((size_t)nc + 1, sizeof *dsc);
  if (!drag || !dsc || dt_lin_assemble(&w->v, w->v.Ce, 1.0, &tc)) {
    rc = -1;
    goto out;
  }
  for (int k = 0; k < tc.n; k++) {
    int c = w->comp[tc.r[k]];
    drag[c] += w->rho[tc.r[k]] * tc.v[k] * w->rho[tc.c[k]];
    if (tc.r[k] == tc.c[k]) dsc[c] += fabs(tc.v[k]) * w->rho[tc.r[k]] * w->rho[tc.r[k]];
  }
  for (int c = 0; c < nc; c++) {
    if (w->C.grounded[c])
      w->kind[c] = DT_OP_STATIC;
    else
      w->kind[c] = drag[c] > 1e-12 * dsc[c] && drag[c] > 0 ? DT_OP_STEADY : DT_OP_ACCEL;
    if (w->kind[c] == DT_OP_STEADY) w->x[w->cref[c]] = w->Omega[c];
  }
out:
  free(drag);
  free(dsc);
  dt_trip_free(&tc);
  return rc;
}

/* A moving component whose drive cannot overcome its Coulomb friction to
 * ground at rest is held by it: lock (flags in lock) and solve again.
 * 1 if some component is held, 0 if none, -1 (memory). */
static int op_held(OpWork *w, int *lock) {
  const dtModel *m = w->m;
  double t = dt_lin_time(m);
  int held = 0;
  double *L0 = calloc((size_t)w->nc + 1, sizeof *L0), *Fc = calloc((size_t)w->nc + 1, sizeof *Fc);
  if (!L0 || !Fc) {
    free(L0);
    free(Fc);
    return -1;
  }
  for (int l = 0; l < m->nload; l++) {
    int i = m->load[l].inertia;
    double T = w->load_scale * dt_signal_mean(&m->load[l].torque);
    if (w->L.tn[i]) L0[w->comp[w->L.tj[i][0]]] += T * dt_lin_val(&w->L, i, w->rho);
  }
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    int i = el->node[0] >= 0 ? el->node[0] : el->node[1];
    if (!el->stickslip || el->lossy || w->L.locked[e] || i < 0 || !w->L.tn[i] ||
        (el->node[0] >= 0 && el->node[1] >= 0) || !el->type->friction)
      continue;
    if (el->type->engagement && !(el->type->engagement(el, t) > 0)) continue;
    double ts = 0, dts = 0, f = 0, b = 0;
    el->type->friction(el, t, 0.0, &ts, &dts, &f, &b);
    Fc[w->comp[w->L.tj[i][0]]] += fmax(f, b) * fabs(dt_lin_val(&w->L, i, w->rho));
  }
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    if (!el->stickslip) continue;
    lock[e] = w->L.locked[e];
    int i = el->node[0] >= 0 ? el->node[0] : el->node[1];
    if (el->lossy || i < 0 || !w->L.tn[i] || (el->node[0] >= 0 && el->node[1] >= 0)) continue;
    int c = w->comp[w->L.tj[i][0]];
    if (w->kind[c] != DT_OP_STATIC && Fc[c] > 0 && fabs(L0[c]) <= Fc[c]) {
      lock[e] = 1;
      held = 1;
    }
  }
  free(L0);
  free(Fc);
  return held;
}

/* Torque scale of the residual tolerance: the mean loads and the slipping
 * friction torques. */
static double op_tscale(const OpWork *w) {
  const dtModel *m = w->m;
  double s = 0.0;
  for (int l = 0; l < m->nload; l++) s += fabs(w->load_scale * dt_signal_mean(&m->load[l].torque));
  for (int e = 0; e < m->nelem; e++)
    if (m->elem[e].stickslip && !w->L.locked[e] && m->elem[e].type->friction) {
      double ts = 0, dts = 0, f = 0, b = 0;
      m->elem[e].type->friction(&m->elem[e], m->sim.t_end, 1.0, &ts, &dts, &f, &b);
      s += ts;
    }
  return s == 0.0 ? 1.0 : s;
}

/* ---- Newton / Levenberg-Marquardt ---- */

/* Jacobian dR/dx into tr: -K with the gauge slots' columns replaced by the
 * speed (steady: -C rho) or acceleration (-M rho) columns; *dmax receives
 * the largest diagonal.  0 or -1 (memory). */
static int op_jacobian(OpWork *w, dtTrip *tr, double *dmax) {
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
    if (w->kind[c] == DT_OP_STEADY) rc = dt_trip_add(tr, tc.r[k], w->cref[c], tc.v[k] * w->rho[tc.c[k]]);
  }
  dt_trip_free(&tc);
  for (int j = 0; !rc && j < w->n; j++) {
    int c = w->comp[j];
    if (w->kind[c] == DT_OP_ACCEL && w->Mr_rho[j] != 0.0) rc = dt_trip_add(tr, j, w->cref[c], -w->Mr_rho[j]);
  }
  if (*dmax == 0.0) *dmax = 1.0;
  return rc;
}

/* One accepted Levenberg-Marquardt step (regularisation mu adapted,
 * backtracking on max |R|).  1 accepted, 0 none found, -1 memory, or an
 * element's failure code (> 1 after negation: returned as rc + 1000). */
static int op_step(OpWork *w, dtTrip *tr, double dmax, double *mu) {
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
    double lam = 1.0;
    for (int bt = 0; bt < 12; bt++, lam *= 0.5) {
      for (int j = 0; j < n; j++) w->Rt[j] = w->x[j] + lam * w->dx[j];
      if (op_resid(w, w->Rt, w->R)) return 2;
      double r2 = vmaxabs(w->R, n);
      if (r2 < w->res * (1 - 1e-4 * lam) || r2 <= w->tol * w->Tscale) {
        memcpy(w->x, w->Rt, (size_t)n * sizeof *w->x);
        w->res = r2;
        *mu = *mu / 10 < 1e-14 ? 0.0 : *mu / 10;
        return 1;
      }
    }
    if (op_resid(w, w->x, w->R)) return 2;
    *mu = *mu > 0 ? *mu * 10 : 1e-9;
  }
  return 0;
}

static int evalfail(const dtModel *m, dtError *err) {
  return dt_error_set(err, DT_ERR_SOLVER, m->file, 0, 0, NULL, "operating point: an element failed to evaluate");
}

/* Damped Newton to |R| <= tol Tscale.  0, or the error (message: the
 * residual and the inertia with the largest imbalance). */
static int op_newton(OpWork *w, dtError *err) {
  const dtModel *m = w->m;
  dtTrip tr = {0};
  double mu = 0.0;
  int it = 0, conv = 0, rc = 0;
  if (op_resid(w, w->x, w->R)) return evalfail(m, err);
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

/* ---- outputs ---- */

static int op_alloc(dtOpPoint *op, const dtModel *m, int nc) {
  op->nstate = m->nstate;
  op->ncomp = nc;
  op->y = calloc((size_t)m->nstate + 1, sizeof *op->y);
  op->comp_of = calloc((size_t)m->ninertia + 1, sizeof *op->comp_of);
  op->comp_kind = calloc((size_t)nc + 1, sizeof *op->comp_kind);
  op->comp_ref = calloc((size_t)nc + 1, sizeof *op->comp_ref);
  op->comp_speed = calloc((size_t)nc + 1, sizeof *op->comp_speed);
  op->comp_accel = calloc((size_t)nc + 1, sizeof *op->comp_accel);
  op->ratio = calloc((size_t)m->ninertia + 1, sizeof *op->ratio);
  op->torque = calloc((size_t)m->nelem + 1, sizeof *op->torque);
  op->rel = calloc((size_t)m->nelem + 1, sizeof *op->rel);
  op->contact = calloc((size_t)m->nelem + 1, sizeof *op->contact);
  op->locked = calloc((size_t)m->nelem + 1, sizeof *op->locked);
  return op->y && op->comp_of && op->comp_kind && op->comp_ref && op->comp_speed && op->comp_accel &&
                 op->ratio && op->torque && op->rel && op->contact && op->locked
             ? 0
             : -1;
}

/* Torques of rigid links (and locked clutches) from the simulator's own link
 * tree at the operating state under the mean loads. */
static int op_link_torques(const OpWork *w, dtOpPoint *op, dtError *err) {
  const dtModel *m = w->m;
  int anyrigid = 0;
  for (int e = 0; e < m->nelem; e++) anyrigid |= m->elem[e].rigid || w->L.locked[e];
  if (!anyrigid) return 0;
  dtData *d = dt_data_new(m, err);
  double *tq = malloc(((size_t)m->nelem + 1) * sizeof *tq);
  dtDrive dr = {.mean_loads = 1, .load_scale = w->load_scale, .x_inertia = -1};
  if (!d || !tq || dt_data_set_drive(d, &dr, err)) {
    dt_data_free(d);
    free(tq);
    return -1;
  }
  if (dt_elem_torques(m, d, dt_lin_time(m), op->y, tq) == 0)
    for (int e = 0; e < m->nelem; e++)
      if (m->elem[e].rigid || w->L.locked[e]) op->torque[e] = tq[e];
  dt_data_free(d);
  free(tq);
  return 0;
}

/* Components, references, speeds and ratios relative to each reference. */
static void op_components(const OpWork *w, dtOpPoint *op) {
  const dtModel *m = w->m;
  for (int c = 0; c < w->nc; c++) {
    op->comp_kind[c] = w->kind[c];
    op->comp_speed[c] = w->kind[c] == DT_OP_STEADY ? w->x[w->cref[c]] : w->Omega[c];
    op->comp_accel[c] = w->kind[c] == DT_OP_ACCEL ? w->acc[c] : 0.0;
    op->comp_ref[c] = -1;
  }
  for (int i = 0; i < m->ninertia; i++) {
    int c = w->L.tn[i] ? w->comp[w->L.tj[i][0]] : 0;
    op->comp_of[i] = c;
    if (op->comp_ref[c] < 0 && w->L.tn[i] == 1 && w->L.tj[i][0] == w->cref[c] && w->L.tc[i][0] != 0.0)
      op->comp_ref[c] = i;
    op->ratio[i] = dt_lin_val(&w->L, i, w->rho);
  }
  for (int c = 0; c < w->nc; c++) {
    if (op->comp_ref[c] < 0)
      for (int i = 0; i < m->ninertia && op->comp_ref[c] < 0; i++)
        if (op->comp_of[i] == c) op->comp_ref[c] = i;
    int r = op->comp_ref[c];
    double wr = dt_lin_val(&w->L, r, w->rho);
    for (int i = 0; i < m->ninertia; i++)
      if (op->comp_of[i] == c) op->ratio[i] = wr != 0.0 ? op->ratio[i] / wr : 0.0;
    op->comp_speed[c] *= wr;
    op->comp_accel[c] *= wr;
    if (w->kind[c] == DT_OP_STATIC) op->comp_speed[c] = 0.0;
  }
}

static int op_outputs(OpWork *w, dtOpPoint *op, dtError *err) {
  const dtModel *m = w->m;
  op->iterations = w->iterations;
  op->residual = w->res;
  if (op_alloc(op, m, w->nc)) return oom(err);
  if (op_resid(w, w->x, w->R)) return evalfail(m, err);
  /* element outputs on the loaded side */
  w->v.side = 1;
  if (dt_lin_ev_elems(&w->v)) return evalfail(m, err);
  for (int e = 0; e < m->nelem; e++) {
    op->torque[e] = w->v.eT[e];
    op->rel[e] = w->v.erel[e];
    op->contact[e] = w->v.econ[e];
    op->locked[e] = w->L.locked[e];
  }
  for (int b = 0; b < m->nbody; b++) {
    int j = w->L.pc[b];
    op->y[2 * b] = j >= 0 ? w->L.g[b] * w->p[j] : 0.0;
    op->y[2 * b + 1] = j >= 0 ? w->L.g[b] * w->pw[j] : 0.0;
  }
  if (op_link_torques(w, op, err)) return oom(err);
  op_components(w, op);
  return 0;
}

#define OP_HELD 100 /* a component is held at rest by friction: solve again with it locked */

static int op_solve(const dtModel *m, const dtOpOptions *o, dtOpPoint *op, dtError *err, int *lock,
                    int use_lock) {
  memset(op, 0, sizeof *op);
  dtOpOptions opt = o ? *o : (dtOpOptions){.load_scale = 1.0, .speed = NAN};
  if (!isfinite(opt.load_scale))
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "operating point: the load scale must be finite");
  OpWork w;
  int rc = work_init(&w, m, use_lock ? lock : NULL, err);
  if (rc) goto done;
  w.load_scale = w.v.load_scale = opt.load_scale;
  w.tol = opt.tol > 0 ? opt.tol : 1e-10;
  w.maxit = opt.max_iter > 0 ? opt.max_iter : 200;
  if (op_speeds_mass(&w, isfinite(opt.speed) ? opt.speed : m->init_speed)) {
    rc = oom(err);
    goto done;
  }
  if ((rc = op_classify(&w))) {
    rc = rc < 0 ? oom(err) : evalfail(m, err);
    goto done;
  }
  if (!use_lock) {
    int held = op_held(&w, lock);
    if (held) {
      rc = held < 0 ? oom(err) : OP_HELD;
      goto done;
    }
  }
  w.Tscale = op_tscale(&w);
  if (!(rc = op_newton(&w, err))) rc = op_outputs(&w, op, err);
done:
  if (rc) dt_op_free(op);
  if (rc == OP_HELD) dt_error_clear(err);
  work_free(&w);
  return rc;
}

int dt_operating_point(const dtModel *m, const dtOpOptions *o, dtOpPoint *op, dtError *err) {
  int *lock = calloc((size_t)m->nelem + 1, sizeof *lock);
  if (!lock) return oom(err);
  int rc = op_solve(m, o, op, err, lock, 0);
  if (rc == OP_HELD) rc = op_solve(m, o, op, err, lock, 1);
  if (rc == OP_HELD)
    rc = dt_error_set(err, DT_ERR_SOLVER, m->file, 0, 0, NULL, "operating point: friction lock did not settle");
  free(lock);
  return rc;
}
