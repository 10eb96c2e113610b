/* dtsim: the operating point under the mean loads (see dt_linear.h):
 * components, their kind (static, steady, accelerating, held by friction),
 * damped Newton with dead-zone models, and the reported torques. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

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

static void work_free(dtOpWork *w) {
  dt_lin_ev_free(&w->v);
  dt_lin_comp_free(&w->C);
  dt_lin_groups_free(&w->G);
  dt_lin_free(&w->L);
  free(w->speedslot);
  free(w->lead);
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
  free(w->xn);
  free(w->xu);
}

static int oom(dtError *err) { return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory"); }

static int evalfail(const dtModel *m, dtError *err) {
  return dt_error_set(err, DT_ERR_SOLVER, m->file, 0, 0, NULL,
                      "operating point: an element failed to evaluate");
}

/* Coordinates, components and scratch of one solve. */
static int work_init(dtOpWork *w, const dtModel *m, const int *lock, dtError *err) {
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
                                   "operating point: a part of the network has more than %d "
                                   "independent free rotations: its steady motion is not determined",
                                   DT_LIN_MAXFREE)
                    : oom(err);
  w->nc = w->C.nc;
  w->comp = w->C.comp;
  w->cref = w->C.ref;
  w->rho = w->C.rho;
  w->kind = calloc((size_t)w->nc + 1, sizeof *w->kind);
  w->acc = calloc((size_t)w->nc + 1, sizeof *w->acc);
  w->Omega = calloc((size_t)w->nc + 1, sizeof *w->Omega);
  w->speedslot = calloc((size_t)w->nc + 1, sizeof *w->speedslot);
  w->lead = calloc((size_t)w->nc + 1, sizeof *w->lead);
  return w->kind && w->acc && w->Omega && w->speedslot && w->lead ? 0 : oom(err);
}

/* ---- set-up ---- */

/* Reference speed of each component from the speed at the initial inertia,
 * and the mass each component's uniform motion sees. */
static int op_speeds_mass(dtOpWork *w, double speed0) {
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

/* Kind of every component, by groups (dt_lin_groups): static when
 * grounded; steady when a drag (a damper to ground or to a standing part, a
 * slipping friction's slope) depends on the group's common speed, or no
 * common motion leaves its joining dampers without slip; else the group
 * accelerates uniformly (the lead component's gauge slot holds the
 * acceleration, the others' their speeds).  A slipping Coulomb friction has
 * no drag: a friction-only component is accelerated unless its friction
 * holds it (op_held).  0, 1 (evaluation failed) or -1 (memory). */
static int op_classify(dtOpWork *w) {
  const dtModel *m = w->m;
  int n = w->n, nc = w->nc, rc = 0;
  for (int j = 0; j < n; j++) w->pw[j] = w->rho[j] * w->Omega[w->comp[j]];
  dt_lin_ev_kin(&w->v, w->p, w->pw);
  if (dt_lin_ev_elems(&w->v)) return 1;
  int ia = m->init_at >= 0 && m->init_at < m->ninertia ? m->init_at : 0;
  if (dt_lin_groups(&w->v, &w->C, ia, &w->G)) return -1;
  w->sig = w->G.sig;
  int ng = w->G.ng;
  dtTrip tc = {0};
  double *drag = calloc((size_t)ng + 1, sizeof *drag), *dsc = calloc((size_t)ng + 1, sizeof *dsc);
  if (!drag || !dsc || dt_lin_assemble(&w->v, w->v.Ce, 1.0, &tc)) {
    rc = -1;
    goto out;
  }
  /* dissipation of each group's common motion */
  for (int k = 0; k < tc.n; k++) {
    int cr = w->comp[tc.r[k]], cc = w->comp[tc.c[k]], g = w->G.grp[cr];
    if (g < 0) continue;
    double sc = w->G.grp[cc] == g ? w->sig[cc] : 0.0;
    drag[g] += w->rho[tc.r[k]] * w->sig[cr] * tc.v[k] * w->rho[tc.c[k]] * sc;
    if (tc.r[k] == tc.c[k]) dsc[g] += fabs(tc.v[k]) * pow(w->rho[tc.r[k]] * w->sig[cr], 2);
  }
  for (int c = 0; c < nc; c++) {
    int g = w->G.grp[c];
    w->lead[c] = g >= 0 ? w->G.lead[g] : c;
    /* speed guesses of the group's components from the lead's */
    if (g >= 0) w->Omega[c] = w->sig[c] * w->Omega[w->lead[c]];
    if (g < 0)
      w->kind[c] = DT_OP_STATIC;
    else
      w->kind[c] =
          (drag[g] > 1e-12 * dsc[g] && drag[g] > 0) || !w->G.consistent[g] ? DT_OP_STEADY : DT_OP_ACCEL;
    w->speedslot[c] = w->kind[c] == DT_OP_STEADY || (w->kind[c] == DT_OP_ACCEL && w->lead[c] != c);
    if (w->speedslot[c]) w->x[w->cref[c]] = w->Omega[c];
  }
out:
  free(drag);
  free(dsc);
  dt_trip_free(&tc);
  return rc;
}

/* A moving group whose drive cannot overcome its Coulomb friction to
 * ground at rest is held by it: lock (flags in lock) and solve again.
 * 1 if some group is held, 0 if none, -1 (memory). */
static int op_held(dtOpWork *w, int *lock) {
  const dtModel *m = w->m;
  double t = dt_lin_time(m);
  int held = 0, ng = w->G.ng;
  double *L0 = calloc((size_t)ng + 1, sizeof *L0), *Fc = calloc((size_t)ng + 1, sizeof *Fc);
  if (!L0 || !Fc) {
    free(L0);
    free(Fc);
    return -1;
  }
  for (int l = 0; l < m->nload; l++) {
    int i = m->load[l].inertia, c = w->L.tn[i] ? w->comp[w->L.tj[i][0]] : -1;
    double T = w->load_scale * dt_signal_mean(&m->load[l].torque);
    if (c >= 0 && w->G.grp[c] >= 0) L0[w->G.grp[c]] += T * dt_lin_val(&w->L, i, w->rho) * w->sig[c];
  }
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    int i = el->node[0] >= 0 ? el->node[0] : el->node[1];
    if (!el->stickslip || el->lossy || w->L.locked[e] || i < 0 || !w->L.tn[i] ||
        (el->node[0] >= 0 && el->node[1] >= 0) || !el->type->friction)
      continue;
    if (el->type->engagement && !(el->type->engagement(el, t) > 0)) continue;
    int c = w->comp[w->L.tj[i][0]];
    double ts = 0, dts = 0, f = 0, b = 0;
    el->type->friction(el, t, 0.0, &ts, &dts, &f, &b);
    if (w->G.grp[c] >= 0) Fc[w->G.grp[c]] += fmax(f, b) * fabs(dt_lin_val(&w->L, i, w->rho) * w->sig[c]);
  }
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    if (!el->stickslip) continue;
    lock[e] = w->L.locked[e];
    int i = el->node[0] >= 0 ? el->node[0] : el->node[1];
    if (el->lossy || i < 0 || !w->L.tn[i] || (el->node[0] >= 0 && el->node[1] >= 0)) continue;
    int g = w->G.grp[w->comp[w->L.tj[i][0]]];
    if (g >= 0 && Fc[g] > 0 && fabs(L0[g]) <= Fc[g]) {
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
static double op_tscale(const dtOpWork *w) {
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

/* ---- torques of links at the operating point ----
 * The torque T (on `to`) of every rigid element and every locked stick-slip
 * element from the balance of each inertia: res[i] = (element torques +
 * mean loads - J a) on inertia i, without the links (destroyed).  A link
 * puts T on `to`, -T/ratio on `from` and (1/ratio - 1) T on a support (a
 * three-node constraint: c_k / c_to T on node k); the
 * links are cut leaf by leaf (an inertia with one unresolved link gives that
 * link's torque), and a link left in a loop of locked elements
 * (indeterminate) carries 0. */

/* Is e a link at the operating point (rigid, or locked by L)? */
static int is_link(const dtLin *L, const dtElem *el, int e) { return el->rigid || L->locked[e]; }

/* The nodes of link e (up to 3, -1: ground or none). */
static void link_nodes(const dtElem *el, int nd[3]) {
  nd[0] = el->node[0];
  nd[1] = el->node[1];
  nd[2] = el->rigid ? el->support : -1;
}

/* Torque of a link on node k (0 from, 1 to, 2 support) per unit T. */
static double link_coef(const dtElem *el, int k) {
  if (el->tri) return el->cc[k] / el->cc[1]; /* a three-node constraint */
  double r = el->rigid ? el->ratio : 1.0;
  return k == 1 ? 1.0 : k == 0 ? -1.0 / r : 1.0 / r - 1.0;
}

/* Inertia u's unresolved link and the node slot u holds in it (-1: none). */
static int open_link(const dtModel *m, const dtLin *L, const int *done, int u, int *slot) {
  for (int q = m->inc_ptr[u]; q < m->inc_ptr[u + 1]; q++) {
    int e = m->inc_elem[q], nd[3];
    const dtElem *el = &m->elem[e];
    if (done[e] || !is_link(L, el, e)) continue;
    link_nodes(el, nd);
    for (int k = 0; k < 3; k++)
      if (nd[k] == u) {
        *slot = k;
        return e;
      }
  }
  return -1;
}

/* Resolve link e from the balance of its node in slot k, and pass its
 * torque to its other nodes (queueing those left with one open link). */
static void resolve(const dtModel *m, int e, int k, double *res, double *T, int *cnt, int *queue, int *nq) {
  const dtElem *el = &m->elem[e];
  int nd[3];
  link_nodes(el, nd);
  T[e] = -res[nd[k]] / link_coef(el, k) + 0.0; /* (no -0) */
  for (int j = 0; j < 3; j++) {
    int v = nd[j];
    if (v < 0 || (j > 0 && v == nd[0]) || (j > 1 && v == nd[1])) continue;
    if (j != k) res[v] += link_coef(el, j) * T[e];
    if (--cnt[v] == 1) queue[(*nq)++] = v;
  }
  res[nd[k]] = 0.0;
}

static int link_torques(const dtModel *m, const dtLin *L, double *res, double *T) {
  int N = m->ninertia, E = m->nelem, nq = 0, head = 0;
  int *cnt = calloc((size_t)N + 1, sizeof *cnt), *done = calloc((size_t)E + 1, sizeof *done);
  int *queue = malloc(((size_t)N * 3 + (size_t)E + 1) * sizeof *queue);
  if (!cnt || !done || !queue) {
    free(cnt);
    free(done);
    free(queue);
    return -1;
  }
  int open = 0;
  for (int e = 0; e < E; e++) {
    const dtElem *el = &m->elem[e];
    if (!is_link(L, el, e)) continue;
    int nd[3];
    link_nodes(el, nd);
    for (int k = 0; k < 3; k++)
      if (nd[k] >= 0 && (k == 0 || nd[k] != nd[0]) && (k < 2 || nd[k] != nd[1])) cnt[nd[k]]++;
    T[e] = 0.0;
    open++;
  }
  for (int i = 0; i < N; i++)
    if (cnt[i] == 1) queue[nq++] = i;
  while (open > 0) {
    while (head < nq) {
      int u = queue[head++], k = -1;
      if (cnt[u] != 1) continue;
      int e = open_link(m, L, done, u, &k);
      if (e < 0) continue;
      done[e] = 1;
      open--;
      resolve(m, e, k, res, T, cnt, queue, &nq);
    }
    if (open == 0) break;
    /* a loop of links: the last open locked element carries 0 */
    int cut = -1;
    for (int e = E - 1; e >= 0 && cut < 0; e--)
      if (!done[e] && is_link(L, &m->elem[e], e) && !m->elem[e].rigid) cut = e;
    for (int e = E - 1; e >= 0 && cut < 0; e--)
      if (!done[e] && is_link(L, &m->elem[e], e)) cut = e;
    done[cut] = 1;
    open--;
    int nd[3];
    link_nodes(&m->elem[cut], nd);
    for (int j = 0; j < 3; j++) {
      int v = nd[j];
      if (v < 0 || (j > 0 && v == nd[0]) || (j > 1 && v == nd[1])) continue;
      if (--cnt[v] == 1) queue[nq++] = v;
    }
  }
  free(cnt);
  free(done);
  free(queue);
  return 0;
}

/* Torques of rigid links and locked clutches from the operating point's own
 * balance (the element torques, the mean loads and the inertia torques of a
 * uniform acceleration), the same balance that gives every other element's
 * torque (dt_lin_link_torques). */
static int op_link_torques(const dtOpWork *w, dtOpPoint *op) {
  const dtModel *m = w->m;
  int any = 0;
  for (int e = 0; e < m->nelem; e++) any |= m->elem[e].rigid || w->L.locked[e];
  if (!any) return 0;
  double *res = malloc(((size_t)m->ninertia + 1) * sizeof *res);
  if (!res) return -1;
  for (int i = 0; i < m->ninertia; i++) {
    double a = 0.0;
    for (int k = 0; k < w->L.tn[i]; k++) {
      int j = w->L.tj[i][k];
      a += w->L.tc[i][k] * w->rho[j] * w->acc[w->comp[j]];
    }
    res[i] = w->v.tau[i] - m->inertia[i].J * a;
  }
  int rc = link_torques(m, &w->L, res, op->torque);
  free(res);
  return rc;
}

/* Torque of element c on its node slot k (0 from, 1 to, 2 support). */
static double torque_on(const dtOpWork *w, const dtOpPoint *op, int c, int k) {
  const dtElem *el = &w->m->elem[c];
  int three = el->rigid && (el->support >= 0 || el->tri);
  if (is_link(&w->L, el, c)) return k == 2 && !three ? 0.0 : link_coef(el, k) * op->torque[c];
  if (k < 2) return w->v.eQ[c][k];
  return dt_elem_framed(el) ? -(w->v.eQ[c][0] + w->v.eQ[c][1]) : 0.0;
}

/* An element that generated others (a planetary, a differential) reports
 * what it and they apply on its `to` node, as the simulation's sensor. */
static void op_parent_torques(const dtOpWork *w, dtOpPoint *op) {
  const dtModel *m = w->m;
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    if (!el->nchild) continue;
    int to = el->node[1];
    double T = torque_on(w, op, e, 1);
    for (int c = el->child0; c < el->child0 + el->nchild; c++) {
      const dtElem *ch = &m->elem[c];
      const int nd[3] = {ch->node[0], ch->node[1], ch->support};
      for (int k = 0; k < 3; k++)
        if (nd[k] == to) {
          T += torque_on(w, op, c, k);
          break;
        }
    }
    op->torque[e] = T + 0.0;
  }
}

/* Reported components: every group (components that move together) and
 * every grounded component, in the order of their first coordinate; oc[c]
 * receives each component's, first[k] the first component of each; returns
 * their number. */
static int op_out_comps(const dtOpWork *w, int *oc, int *first) {
  int nout = 0;
  for (int c = 0; c < w->nc; c++) oc[c] = -1;
  for (int c = 0; c < w->nc; c++) {
    if (oc[c] >= 0) continue;
    int g = w->G.grp[c];
    oc[c] = nout;
    first[nout] = c;
    for (int d = c + 1; g >= 0 && d < w->nc; d++)
      if (w->G.grp[d] == g) oc[d] = nout;
    nout++;
  }
  return nout;
}

/* Reference inertia of component c: one that is its reference coordinate. */
static int comp_ref_inertia(const dtOpWork *w, int c) {
  const dtModel *m = w->m;
  for (int i = 0; i < m->ninertia; i++)
    if (w->L.tn[i] == 1 && w->L.tj[i][0] == w->cref[c] && w->L.tc[i][0] != 0.0) return i;
  for (int i = 0; i < m->ninertia; i++)
    if (w->L.tn[i] && w->comp[w->L.tj[i][0]] == c) return i;
  return 0;
}

/* Components, references, speeds and ratios relative to each reference
 * (steady: the speeds of the solution, slip included; accelerating: the
 * ratios of the accelerations; standing: 0). */
static int op_components(const dtOpWork *w, dtOpPoint *op) {
  const dtModel *m = w->m;
  if (w->nc == 0) {
    /* every inertia held (by friction to ground): one part at rest */
    op->ncomp = 1;
    op->comp_kind[0] = DT_OP_STATIC;
    op->comp_ref[0] = 0;
    op->comp_speed[0] = op->comp_accel[0] = 0.0;
    for (int i = 0; i < m->ninertia; i++) {
      op->comp_of[i] = 0;
      op->ratio[i] = 0.0;
    }
    return 0;
  }
  int *oc = calloc((size_t)w->nc + 1, sizeof *oc), *first = calloc((size_t)w->nc + 1, sizeof *first);
  if (!oc || !first) {
    free(oc);
    free(first);
    return -1;
  }
  op->ncomp = op_out_comps(w, oc, first);
  for (int k = 0; k < op->ncomp; k++) {
    int c = first[k], ld = w->lead[c], r = comp_ref_inertia(w, ld);
    double wr = dt_lin_val(&w->L, r, w->rho);
    op->comp_kind[k] = w->kind[c];
    op->comp_ref[k] = r;
    op->comp_speed[k] = w->kind[c] == DT_OP_STATIC ? 0.0 : dt_lin_val(&w->L, r, w->pw);
    op->comp_accel[k] = w->kind[c] == DT_OP_ACCEL ? w->acc[ld] * wr : 0.0;
  }
  for (int i = 0; i < m->ninertia; i++) {
    int c = w->L.tn[i] ? w->comp[w->L.tj[i][0]] : 0, k = oc[c], r = op->comp_ref[k];
    op->comp_of[i] = k;
    double ki = dt_lin_val(&w->L, i, w->rho) * w->sig[c], kr = dt_lin_val(&w->L, r, w->rho);
    double vi = dt_lin_val(&w->L, i, w->pw), vr = op->comp_speed[k];
    if (w->kind[c] == DT_OP_STATIC)
      op->ratio[i] = kr != 0.0 ? dt_lin_val(&w->L, i, w->rho) / kr : 0.0;
    else if (w->kind[c] == DT_OP_STEADY && vr != 0.0)
      op->ratio[i] = vi / vr;
    else
      op->ratio[i] = kr != 0.0 ? ki / kr : 0.0;
  }
  free(oc);
  free(first);
  return 0;
}

static int op_outputs(dtOpWork *w, dtOpPoint *op, dtError *err) {
  const dtModel *m = w->m;
  op->iterations = w->iterations;
  op->residual = w->res;
  if (op_alloc(op, m, w->nc)) return oom(err); /* (at most nc reported components) */
  if (dt_op_resid(w, w->x, w->R)) return evalfail(m, err);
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
    op->y[2 * (size_t)b] = j >= 0 ? w->L.g[b] * w->p[j] : 0.0;
    op->y[2 * b + 1] = j >= 0 ? w->L.g[b] * w->pw[j] : 0.0;
  }
  if (op_link_torques(w, op) || op_components(w, op)) return oom(err);
  op_parent_torques(w, op);
  return 0;
}

#define OP_HELD 100 /* a component is held at rest by friction: solve again with it locked */

static int op_solve(const dtModel *m, const dtOpOptions *o, dtOpPoint *op, dtError *err, int *lock,
                    int use_lock) {
  memset(op, 0, sizeof *op);
  dtOpOptions opt = o ? *o : (dtOpOptions){.load_scale = 1.0, .speed = NAN};
  if (!isfinite(opt.load_scale))
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL,
                        "operating point: the load scale must be finite");
  dtOpWork w;
  int rc = work_init(&w, m, use_lock ? lock : NULL, err);
  if (rc) goto done;
  w.load_scale = w.v.load_scale = opt.load_scale;
  if ((rc = dt_op_free_speeds(&w, err))) goto done;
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
  if (!(rc = dt_op_newton(&w, err))) rc = op_outputs(&w, op, err);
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
    rc = dt_error_set(err, DT_ERR_SOLVER, m->file, 0, 0, NULL,
                      "operating point: friction lock did not settle");
  free(lock);
  return rc;
}
