/* dtsim: the CVODE driver.  BDF + Newton on the analytic sparse Jacobian
 * (CSR, pattern built once, diagonal always present) factored by KLU.
 * Kinks (spline contact changes, mesh backlash) and stick/slip switches are
 * located with CVODE root finding, then the integrator is re-initialised;
 * signal steps are stop times.  Output rows are interpolated (CVodeGetDky) at
 * every dt_out inside each step; steps are not forced to the output grid. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunlinsol/sunlinsol_klu.h>
#include <sunmatrix/sunmatrix_dense.h>
#include <sunmatrix/sunmatrix_sparse.h>

#include "dt_stickslip.h"

/* CVODE reports through this handler instead of printing to stderr: the
 * library never prints; the failure is returned as a dtError. */
static void cv_quiet(int code, const char *module, const char *function, char *msg, void *ud) {
  (void)code;
  (void)module;
  (void)function;
  (void)msg;
  (void)ud;
  if (getenv("DT_CVODE_DEBUG")) fprintf(stderr, "[%s] %s: %s\n", module, function, msg);
}

static double now_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

dtData *dt_data_new(const dtModel *m, dtError *err) {
  dtData *d = calloc(1, sizeof *d);
  if (!d) goto oom;
  d->m = m;
  size_t N = (size_t)m->ninertia + 1, B = (size_t)m->nbody + 1, E = (size_t)m->nelem + 1;
  size_t S = (size_t)m->nss + 1, X = (size_t)m->nstate + 1, NL = (size_t)m->nlossy + 1;
  size_t R = 1; /* longest Jacobian row */
  for (int r = 0; r < m->nstate; r++)
    if ((size_t)(m->rowptr[r + 1] - m->rowptr[r]) > R) R = (size_t)(m->rowptr[r + 1] - m->rowptr[r]);
  d->rowmax = R;
  d->ms = calloc((size_t)m->nms + 1, sizeof *d->ms);
  d->ssmode = calloc(S, sizeof *d->ssmode);
  d->ss_of = malloc(E * sizeof *d->ss_of);
  d->wsign = calloc(S, sizeof *d->wsign);
  d->tau = calloc(N, sizeof *d->tau);
  d->F = calloc(B, sizeof *d->F);
  d->alpha = calloc(B, sizeof *d->alpha);
  d->eo = calloc(E, sizeof *d->eo);
  d->linkT = calloc(E, sizeof *d->linkT);
  d->clus = malloc(B * sizeof *d->clus);
  d->zi = calloc(B, sizeof *d->zi);
  d->cf = calloc(B, sizeof *d->cf);
  d->cptr = calloc(B + 1, sizeof *d->cptr);
  d->cmem = calloc(B, sizeof *d->cmem);
  d->gz = calloc(B + 1, sizeof *d->gz);
  d->goff = calloc(B + 1, sizeof *d->goff);
  d->zF = calloc(B, sizeof *d->zF);
  d->zA = calloc(B, sizeof *d->zA);
  d->upar = calloc(2 * B + 1, sizeof *d->upar);
  d->ugid = calloc(2 * B + 1, sizeof *d->ugid);
  d->uzid = calloc(2 * B + 1, sizeof *d->uzid);
  d->gfill = calloc(B + 1, sizeof *d->gfill);
  d->redundant = calloc(S, sizeof *d->redundant);
  d->tpar = calloc(N, sizeof *d->tpar);
  d->tord = calloc(N, sizeof *d->tord);
  d->tseen = calloc(N, sizeof *d->tseen);
  d->tres = calloc(N, sizeof *d->tres);
  d->rowtmp = calloc(R, sizeof *d->rowtmp);
  d->ytmp = calloc(X, sizeof *d->ytmp);
  d->lgq = calloc(S, sizeof *d->lgq);
  d->lgL = calloc(E, sizeof *d->lgL);
  d->lgta = calloc(E, sizeof *d->lgta);
  d->lgQa = calloc(E, sizeof *d->lgQa);
  d->lgr = calloc(NL, sizeof *d->lgr);
  d->lgh = calloc(NL * N, sizeof *d->lgh);
  d->lghn = calloc(NL, sizeof *d->lghn);
  d->lghi = calloc(NL * N, sizeof *d->lghi);
  d->lgA = calloc(NL * NL, sizeof *d->lgA);
  d->lgW = calloc(NL * NL, sizeof *d->lgW);
  d->lgb = calloc(NL, sizeof *d->lgb);
  d->lgx = calloc(NL, sizeof *d->lgx);
  d->lgc1 = calloc(NL, sizeof *d->lgc1);
  d->lgdc = calloc(2 * NL, sizeof *d->lgdc);
  d->lgrow = calloc(NL + NL * R, sizeof *d->lgrow);
  d->lgset = calloc(N, sizeof *d->lgset);
  d->yfin = calloc(X, sizeof *d->yfin);
  d->drive = (dtDrive){.mean_loads = 0, .load_scale = 1.0, .x_inertia = -1};
  if (!d->ms || !d->ssmode || !d->ss_of || !d->wsign || !d->tau || !d->F || !d->alpha || !d->eo ||
      !d->linkT || !d->clus || !d->zi || !d->cf || !d->cptr || !d->cmem || !d->gz || !d->goff || !d->zF ||
      !d->zA || !d->upar || !d->ugid || !d->uzid || !d->gfill || !d->redundant || !d->tpar || !d->tord ||
      !d->tseen || !d->tres || !d->rowtmp || !d->ytmp || !d->lgq || !d->lgL || !d->lgta || !d->lgQa ||
      !d->lgr || !d->lgh || !d->lghn || !d->lghi || !d->lgA || !d->lgW || !d->lgb || !d->lgx || !d->lgc1 ||
      !d->lgdc || !d->lgrow || !d->lgset || !d->yfin)
    goto oom;
  for (int e = 0; e < m->nelem; e++) d->ss_of[e] = -1;
  for (int s = 0; s < m->nss; s++) {
    d->ss_of[m->ss_elem[s]] = s;
    d->ssmode[s] = DT_SS_FREE;
  }
  for (int b = 0; b < m->nbody; b++) d->clus[b] = -1;
  /* the mass blocks are groups from the start (no friction element stuck) */
  if (m->nmblk && dt_ss_clusters(m, d)) goto oom;
  return d;
oom:
  dt_data_free(d);
  dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory allocating simulation data");
  return NULL;
}

void dt_data_free(dtData *d) {
  if (!d) return;
  free(d->ms);
  free(d->ssmode);
  free(d->ss_of);
  free(d->wsign);
  free(d->tau);
  free(d->F);
  free(d->alpha);
  free(d->eo);
  free(d->linkT);
  free(d->clus);
  free(d->zi);
  free(d->cf);
  free(d->cptr);
  free(d->cmem);
  free(d->gz);
  free(d->goff);
  free(d->zpool);
  free(d->zF);
  free(d->zA);
  free(d->gtmp);
  free(d->upar);
  free(d->ugid);
  free(d->uzid);
  free(d->gfill);
  free(d->redundant);
  free(d->tpar);
  free(d->tord);
  free(d->tseen);
  free(d->tres);
  free(d->rowtmp);
  free(d->ytmp);
  free(d->lgq);
  free(d->lgL);
  free(d->lgta);
  free(d->lgQa);
  free(d->lgr);
  free(d->lgh);
  free(d->lghn);
  free(d->lghi);
  free(d->lgA);
  free(d->lgW);
  free(d->lgb);
  free(d->lgx);
  free(d->lgc1);
  free(d->lgdc);
  free(d->lgrow);
  free(d->lgset);
  free(d->yfin);
  free(d);
}

const dtStats *dt_data_stats(const dtData *d) { return &d->st; }

int dt_data_set_drive(dtData *d, const dtDrive *dr, dtError *err) {
  if (!isfinite(dr->load_scale) || !isfinite(dr->x_amp) || !isfinite(dr->x_freq) || !isfinite(dr->x_phase) ||
      dr->x_freq < 0)
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL,
                        "load drive: scale, amplitude, frequency (>= 0) and phase must be finite");
  if (dr->x_inertia >= d->m->ninertia || dr->x_inertia < -1)
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "load drive: no inertia %d", dr->x_inertia);
  d->drive = *dr;
  return 0;
}

dtDrive dt_data_drive(const dtData *d) { return d->drive; }

int dt_data_final_state(const dtData *d, double *y, double *t) {
  if (!d->has_fin) return -1;
  memcpy(y, d->yfin, (size_t)d->m->nstate * sizeof *y);
  if (t) *t = d->tfin;
  return 0;
}

void dt_result_free(dtResult *r) {
  if (!r) return;
  free(r->v);
  r->v = NULL;
  r->nrow = r->cap = 0;
}

/* ---- initial state ---- */

/* Speeds: initial.speed at the reference inertia, propagated through every
 * element that ties speeds (kin_ratio: gear ratios r_from/r_to), then the
 * per-inertia overrides. Angles 0 (all elements untwisted) unless overridden. */
static int initial_speeds(const dtModel *m, double *w, double *th, dtError *err) {
  int N = m->ninertia;
  int *seen = calloc((size_t)N, sizeof *seen), *q = malloc((size_t)N * sizeof *q);
  if (!seen || !q) {
    free(seen);
    free(q);
    return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  }
  for (int i = 0; i < N; i++) {
    w[i] = 0;
    th[i] = 0;
  }
  int qh = 0, qt = 0;
  w[m->init_at] = m->init_speed;
  seen[m->init_at] = 1;
  q[qt++] = m->init_at;
  for (;;) {
    while (qh < qt) {
      int u = q[qh++];
      for (int k = m->inc_ptr[u]; k < m->inc_ptr[u + 1]; k++) {
        const dtElem *el = &m->elem[m->inc_elem[k]];
        if (el->node[0] < 0 || el->node[1] < 0 || el->support >= 0) continue;
        double r = el->rigid ? 1.0 / el->ratio : (el->type->kin_ratio ? el->type->kin_ratio(el) : 0.0);
        if (r == 0.0) continue;
        int v = el->node[0] == u ? el->node[1] : el->node[0];
        if (v < 0 || seen[v]) continue;
        w[v] = el->node[0] == u ? w[u] * r : w[u] / r;
        seen[v] = 1;
        q[qt++] = v;
      }
    }
    /* supported gears: w_f - w_s = ratio (w_t - w_s) gives the third speed
     * from two; with only one of from / to known the housing is at rest */
    int progress = 0;
    for (int pass = 0; pass < 2 && !progress; pass++)
      for (int e = 0; e < m->nelem && !progress; e++) {
        const dtElem *el = &m->elem[e];
        if (el->support < 0) continue;
        int f = el->node[0], t = el->node[1], sp = el->support;
        double r = el->ratio;
        int nk = seen[f] + seen[t] + seen[sp];
        if (nk == 3 || nk == 0) continue;
        if (nk == 1 && pass == 0) continue;
        if (nk == 1) {
          if (seen[sp]) continue;
          w[sp] = 0.0;
          seen[sp] = 1;
          q[qt++] = sp;
          progress = 1;
          continue;
        }
        int v = !seen[f] ? f : !seen[t] ? t : sp;
        if (v == f)
          w[f] = w[sp] + r * (w[t] - w[sp]);
        else if (v == t)
          w[t] = w[sp] + (w[f] - w[sp]) / r;
        else
          w[sp] = (w[f] - r * w[t]) / (1.0 - r);
        seen[v] = 1;
        q[qt++] = v;
        progress = 1;
      }
    if (!progress) break;
  }
  for (int i = 0; i < N; i++) {
    if (m->inertia[i].has_speed0) w[i] = m->inertia[i].speed0;
    if (m->inertia[i].has_angle0) th[i] = m->inertia[i].angle0;
  }
  free(seen);
  free(q);
  return 0;
}

static void update_brackets(const dtModel *m, dtData *d, double t, const double *y) {
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    if (el->rigid || !el->type->update || el->nms == 0) continue;
    dtKin k;
    dt_elem_kin(m, el, t, y, &k);
    el->type->update(el, &k, d->ms + m->ms_off[e]);
  }
}

int dt_initial_state(const dtModel *m, dtData *d, double *y0, dtError *err) {
  int N = m->ninertia;
  double *w = malloc((size_t)N * sizeof *w), *th = malloc((size_t)N * sizeof *th);
  if (!w || !th) {
    free(w);
    free(th);
    return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  }
  int rc = initial_speeds(m, w, th, err);
  if (!rc) {
    /* a body takes the state of an overridden member if any, else its lead */
    for (int b = 0; b < m->nbody; b++) {
      int i = m->body[b].lead;
      y0[2 * b] = th[i] / m->inertia[i].s;
      y0[2 * b + 1] = w[i] / m->inertia[i].s;
    }
    for (int i = 0; i < N; i++) {
      const dtInertia *in = &m->inertia[i];
      if (in->has_speed0) y0[2 * in->body + 1] = w[i] / in->s;
      if (in->has_angle0) y0[2 * in->body] = th[i] / in->s;
    }
    memset(d->ms, 0, (size_t)m->nms * sizeof *d->ms);
    update_brackets(m, d, 0.0, y0);
    for (int s = 0; s < m->nss; s++) {
      d->ssmode[s] = DT_SS_FREE;
      d->wsign[s] = 0;
      d->lgq[s] = 0;
    }
    dt_ss_engage(m, d, 0.0, y0);
    dt_ss_resolve(m, d, 0.0, y0);
  }
  free(w);
  free(th);
  return rc;
}

/* ---- CVODE callbacks ---- */

static int cv_rhs(sunrealtype t, N_Vector y, N_Vector ydot, void *ud) {
  dtData *d = ud;
  d->st.rhs_evals++;
  int rc = dt_rhs_eval(d->m, d, t, N_VGetArrayPointer(y), N_VGetArrayPointer(ydot));
  return rc ? 1 : 0;
}

static int cv_jac(sunrealtype t, N_Vector y, N_Vector fy, SUNMatrix J, void *ud, N_Vector t1, N_Vector t2,
                  N_Vector t3) {
  (void)fy;
  (void)t1;
  (void)t2;
  (void)t3;
  dtData *d = ud;
  const dtModel *m = d->m;
  d->st.jac_evals++;
  if (SUNMatGetID(J) == SUNMATRIX_SPARSE) {
    sunindextype *rp = SUNSparseMatrix_IndexPointers(J), *ci = SUNSparseMatrix_IndexValues(J);
    for (int r = 0; r <= m->nstate; r++) rp[r] = m->rowptr[r];
    for (int k = 0; k < m->nnz; k++) ci[k] = m->colind[k];
    return dt_jac_eval(m, d, t, N_VGetArrayPointer(y), SUNSparseMatrix_Data(J)) ? 1 : 0;
  }
  /* dense (benchmark comparison only) */
  double *vals = malloc((size_t)m->nnz * sizeof *vals);
  if (!vals) return -1;
  int rc = dt_jac_eval(m, d, t, N_VGetArrayPointer(y), vals);
  SUNMatZero(J);
  for (int r = 0; r < m->nstate; r++)
    for (int k = m->rowptr[r]; k < m->rowptr[r + 1]; k++) SM_ELEMENT_D(J, r, m->colind[k]) = vals[k];
  free(vals);
  return rc ? 1 : 0;
}

static int any_stuck(const dtModel *m, const dtData *d) {
  if (d->nlr) return 1; /* rolling lossy gears: their roots need tau_a */
  for (int s = 0; s < m->nss; s++)
    if (d->ssmode[s] == DT_SS_STUCK) return 1;
  return 0;
}

static int cv_roots(sunrealtype t, N_Vector yv, sunrealtype *g, void *ud) {
  dtData *d = ud;
  const dtModel *m = d->m;
  const double *y = N_VGetArrayPointer(yv);
  int stuck = any_stuck(m, d);
  if (stuck && dt_eval_state(m, d, t, y, 1)) return 1;
  for (int r = 0; r < m->nrootel; r++) {
    int e = m->rootel[r];
    const dtElem *el = &m->elem[e];
    int off = m->root_off[e];
    if (el->nroots && el->type->roots) {
      dtKin k;
      dt_elem_kin(m, el, t, y, &k);
      el->type->roots(el, &k, d->ms + m->ms_off[e], g + off);
      off += el->nroots;
    }
    if (el->lossy) {
      dt_lg_roots(m, d, e, y, g + off);
    } else if (el->stickslip) {
      int s = d->ss_of[e];
      dtSsLim L;
      dt_ss_limits(el, t, 0.0, &L);
      switch (d->ssmode[s]) {
        case DT_SS_STUCK:
          g[off] = d->redundant[s] && !dt_ss_local(m, d, s) ? 1.0 : dt_ss_margin(&L, d->linkT[e]);
          break;
        case DT_SS_FREE: g[off] = 1.0; break;
        default: g[off] = d->ssmode[s] * dt_ss_wrel(m, el, y); break; /* > 0 while slipping */
      }
      g[off + 1] = L.eng;
    }
  }
  return 0;
}

/* ---- driver ---- */

static int append_row(dtResult *r, double t, const double *vals, int nv) {
  if (r->nrow == r->cap) {
    long nc = r->cap ? 2 * r->cap : 1024;
    double *nvv = realloc(r->v, (size_t)nc * (size_t)r->ncol * sizeof *nvv);
    if (!nvv) return DT_ERR_MEMORY;
    r->v = nvv;
    r->cap = nc;
  }
  double *row = r->v + (size_t)r->nrow * (size_t)r->ncol;
  row[0] = t;
  memcpy(row + 1, vals, (size_t)nv * sizeof *vals);
  r->nrow++;
  return 0;
}

/* Element whose torque changes fastest at (t, y): |dT/dt| = |dQ_to . xdot|. */
static int fastest_element(const dtModel *m, dtData *d, double t, const double *y, double *rate) {
  int best = -1;
  *rate = 0;
  if (dt_eval_state(m, d, t, y, 0)) return -1;
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    if (el->rigid) continue;
    double xd[4] = {0, 0, 0, 0};
    for (int j = 0; j < 2; j++) {
      int i = el->node[j];
      if (i < 0) continue;
      const dtInertia *in = &m->inertia[i];
      xd[j] = dt_in_state(in, y, 1);
      xd[2 + j] = dt_in_accel(in, d->alpha);
    }
    double r = 0;
    for (int c = 0; c < 4; c++) r += d->eo[e].dQ[1][c] * xd[c];
    if (fabs(r) > *rate || best < 0) {
      *rate = fabs(r);
      best = e;
    }
  }
  return best;
}

/* Add CVODE's counters (reset by CVodeReInit) to the totals. */
static void add_counters(void *cv, dtStats *st, long sign) {
  long ns = 0, ne = 0, nc = 0;
  CVodeGetNumSteps(cv, &ns);
  CVodeGetNumErrTestFails(cv, &ne);
  CVodeGetNumNonlinSolvConvFails(cv, &nc);
  st->steps += sign * ns;
  st->err_fails += sign * ne;
  st->conv_fails += sign * nc;
}

static double next_stop(const dtModel *m, const dtData *d, double t, double t_end) {
  double ts = t_end;
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    double b = el->type->next_break ? el->type->next_break(el, t) : HUGE_VAL;
    if (b < ts) ts = b;
  }
  for (int l = 0; l < m->nload && !d->drive.mean_loads; l++) {
    double b = dt_signal_next_break(&m->load[l].torque, t);
    if (b < ts) ts = b;
  }
  return ts;
}

int dt_elem_torques(const dtModel *m, dtData *d, double t, const double *y, double *T) {
  double *yc = malloc(((size_t)m->nstate + 1) * sizeof *yc);
  if (!yc) return DT_ERR_MEMORY;
  memcpy(yc, y, (size_t)m->nstate * sizeof *yc);
  dt_ss_engage(m, d, t, yc);
  dt_ss_resolve(m, d, t, yc);
  int rc = dt_eval_state(m, d, t, yc, 1);
  for (int e = 0; rc == 0 && e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    int ss = el->stickslip ? d->ss_of[e] : -1;
    T[e] = (el->rigid || (ss >= 0 && d->ssmode[ss] == DT_SS_STUCK)) ? d->linkT[e] : d->eo[e].torque;
  }
  free(yc);
  return rc;
}

int dt_simulate(const dtModel *m, dtData *d, const dtSimOptions *opt, dtResult *res, dtError *err) {
  dtSimOptions o = opt ? *opt : (dtSimOptions){0};
  double rtol = o.rtol > 0 ? o.rtol : m->sim.rtol, atol = o.atol > 0 ? o.atol : m->sim.atol;
  double t_end = o.t_end > 0 ? o.t_end : m->sim.t_end, dt_out = o.dt_out > 0 ? o.dt_out : m->sim.dt_out;
  int rc = 0, flag;
  double t0w = now_s();
  memset(&d->st, 0, sizeof d->st);
  memset(res, 0, sizeof *res);
  res->ncol = 1 + m->nsensor;
  SUNContext ctx = NULL;
  N_Vector y = NULL, ydky = NULL;
  SUNMatrix A = NULL;
  SUNLinearSolver LS = NULL;
  void *cv = NULL;
  int *rootsfound = NULL;
  double *svals = malloc((size_t)(m->nsensor + 1) * sizeof *svals);
  long nout = (long)floor(t_end / dt_out * (1 + 1e-12) + 1e-9) + 1, k_out = 0;
  if (o.t_out) {
    nout = o.n_out;
    for (long k = 1; k < nout; k++)
      if (!(o.t_out[k] >= o.t_out[k - 1])) {
        rc = dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "output times must be ascending");
        goto cleanup;
      }
    if (nout < 1 || o.t_out[0] < 0) {
      rc = dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "output times must be >= 0 (at least one)");
      goto cleanup;
    }
    t_end = o.t_out[nout - 1] > 0 ? o.t_out[nout - 1] : dt_out;
  }
  if (!svals) {
    rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
    goto cleanup;
  }
  if (SUNContext_Create(NULL, &ctx)) {
    rc = dt_error_set(err, DT_ERR_SOLVER, NULL, 0, 0, NULL, "cannot create SUNContext");
    goto cleanup;
  }
  y = N_VNew_Serial(m->nstate, ctx);
  ydky = N_VNew_Serial(m->nstate, ctx);
  rootsfound = calloc((size_t)m->nroots + 1, sizeof *rootsfound);
  if (!y || !ydky || !rootsfound) {
    rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
    goto cleanup;
  }
  double *yv = N_VGetArrayPointer(y);
  if ((rc = dt_initial_state(m, d, yv, err))) goto cleanup;
  if (o.y0) {
    for (int i = 0; i < m->nstate; i++)
      if (!isfinite(o.y0[i])) {
        rc = dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "start state: value %d is not finite", i);
        goto cleanup;
      }
    memcpy(yv, o.y0, (size_t)m->nstate * sizeof *yv);
    memset(d->ms, 0, (size_t)m->nms * sizeof *d->ms);
    update_brackets(m, d, 0.0, yv);
    for (int s = 0; s < m->nss; s++) {
      d->ssmode[s] = DT_SS_FREE;
      d->wsign[s] = 0;
      d->lgq[s] = 0;
    }
    dt_ss_engage(m, d, 0.0, yv);
    dt_ss_resolve(m, d, 0.0, yv);
  }
  d->has_fin = 0;
  /* rows at t = 0 */
  dt_sensors_eval(m, d, 0.0, yv, svals);
  while (k_out < nout && (o.t_out ? o.t_out[k_out] <= 0.0 : k_out == 0)) {
    if (append_row(res, 0.0, svals, m->nsensor)) {
      rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
      goto cleanup;
    }
    k_out++;
  }
  cv = CVodeCreate(CV_BDF, ctx);
  if (!cv || CVodeInit(cv, cv_rhs, 0.0, y) || CVodeSStolerances(cv, rtol, atol) || CVodeSetUserData(cv, d) ||
      CVodeSetErrHandlerFn(cv, cv_quiet, NULL)) {
    rc = dt_error_set(err, DT_ERR_SOLVER, NULL, 0, 0, NULL, "CVODE setup failed");
    goto cleanup;
  }
  if (o.dense_lsolver) {
    A = SUNDenseMatrix(m->nstate, m->nstate, ctx);
    LS = A ? SUNLinSol_Dense(y, A, ctx) : NULL;
  } else {
    A = SUNSparseMatrix(m->nstate, m->nstate, m->nnz, CSR_MAT, ctx);
    LS = A ? SUNLinSol_KLU(y, A, ctx) : NULL;
  }
  if (!A || !LS || CVodeSetLinearSolver(cv, LS, A) || CVodeSetJacFn(cv, cv_jac) ||
      (m->nroots && CVodeRootInit(cv, m->nroots, cv_roots)) ||
      (m->sim.max_step > 0 && CVodeSetMaxStep(cv, m->sim.max_step))) {
    rc = dt_error_set(err, DT_ERR_SOLVER, NULL, 0, 0, NULL, "CVODE linear solver / root setup failed");
    goto cleanup;
  }
  CVodeSetMaxNumSteps(cv, 100000000L);
  if (m->nroots) {
    /* a slip-speed root only counts when the slip ends (falls through 0): a
     * round-off sign of w_rel just after a break-away must not re-stick it */
    int *rdir = calloc((size_t)m->nroots, sizeof *rdir);
    if (!rdir) {
      rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
      goto cleanup;
    }
    for (int s = 0; s < m->nss; s++) rdir[m->root_off[m->ss_elem[s]] + m->elem[m->ss_elem[s]].nroots] = -1;
    CVodeSetRootDirection(cv, rdir);
    free(rdir);
  }
  double t = 0.0, tstop = next_stop(m, d, 0.0, t_end), burst_t = 0.0;
  long burst_n = 0;
  CVodeSetStopTime(cv, tstop);
  while (k_out < nout || t < t_end) {
    flag = CVode(cv, t_end, y, &t, CV_ONE_STEP);
    if (flag < 0 && d->oom) { /* a stick-slip group rebuild failed to allocate (issue 14 item 8) */
      rc = dt_error_set(err, DT_ERR_MEMORY, m->file, 0, 0, NULL, "out of memory at t = %.9g s", t);
      res->t_fail = t;
      goto cleanup;
    }
    if (flag < 0) {
      double rate;
      dt_error_clear(err);
      long ns = 0;
      CVodeGetNumSteps(cv, &ns);
      double tc = t;
      CVodeGetCurrentTime(cv, &tc);
      /* the last accepted state, not the failed iterate */
      const double *ygood = CVodeGetDky(cv, tc, 0, ydky) == CV_SUCCESS ? N_VGetArrayPointer(ydky) : yv;
      int e = fastest_element(m, d, tc, ygood, &rate);
      char *fname = CVodeGetReturnFlagName(flag);
      if (e >= 0)
        rc = dt_error_set(err, DT_ERR_SOLVER, m->file, 0, 0, m->elem[e].name,
                          "solver failure at t = %.9g s (%s): element '%s' (%s) was changing "
                          "fastest (|dT/dt| = %.3g N.m/s)",
                          tc, fname ? fname : "?", m->elem[e].name, m->elem[e].type->name, rate);
      else
        rc = dt_error_set(err, DT_ERR_SOLVER, m->file, 0, 0, NULL, "solver failure at t = %.9g s (%s)", tc,
                          fname ? fname : "?");
      free(fname);
      res->t_fail = tc;
      goto cleanup;
    }
    /* rows inside this step, by interpolation */
    while (k_out < nout) {
      double tk = o.t_out ? o.t_out[k_out] : k_out * dt_out;
      if (!o.t_out && k_out == nout - 1 && fabs(tk - t_end) < 1e-9 * dt_out) tk = t_end;
      if (tk > t * (1 + 1e-15) + 1e-300) break;
      if (CVodeGetDky(cv, tk, 0, ydky) < 0) break;
      dt_sensors_eval(m, d, tk, N_VGetArrayPointer(ydky), svals);
      if (append_row(res, tk, svals, m->nsensor)) {
        rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
        goto cleanup;
      }
      k_out++;
    }
    if (flag == CV_ROOT_RETURN || (flag == CV_TSTOP_RETURN && t < t_end)) {
      add_counters(cv, &d->st, 1);
      long ev = 0;
      int near_zero = 0;
      if (flag == CV_ROOT_RETURN) {
        CVodeGetRootInfo(cv, rootsfound);
        if (any_stuck(m, d)) dt_eval_state(m, d, t, yv, 1);
        for (int r = 0; r < m->nrootel; r++) {
          int e = m->rootel[r];
          const dtElem *el = &m->elem[e];
          int off = m->root_off[e], fired = 0;
          for (int r = 0; r < el->nroots; r++) fired |= rootsfound[off + r] != 0;
          if (fired) {
            ev++;
            dtKin k;
            dt_elem_kin(m, el, t, yv, &k);
            if (el->type->update) el->type->update(el, &k, d->ms + m->ms_off[e]);
            /* a root function that is exactly 0 here (a turning point on a
             * kink) would stop CVODE going on (cvRcheck2: "root found at and
             * very near t"); a restart masks it until it moves off zero */
            double gn[16];
            if (el->type->roots && el->nroots <= 16) {
              el->type->roots(el, &k, d->ms + m->ms_off[e], gn);
              for (int r = 0; r < el->nroots; r++)
                if (gn[r] == 0.0) near_zero = 1;
            }
          }
          if (el->stickslip && rootsfound[off + el->nroots]) {
            int s = d->ss_of[e];
            ev++;
            if (d->ssmode[s] == DT_SS_STUCK) {
              int dir = d->linkT[e] > 0 ? DT_SS_FORWARD : DT_SS_BACKWARD;
              if (el->lossy) {
                double L, Lmax, Lmin;
                dt_lg_stuck(m, d, e, &L, &Lmax, &Lmin);
                dir = L - Lmax > Lmin - L ? DT_SS_FORWARD : DT_SS_BACKWARD;
                d->lgq[s] = 0;
              }
              d->ssmode[s] = dir;
            } else if (d->ssmode[s] != DT_SS_FREE) {
              d->ssmode[s] = DT_SS_STUCK; /* tentatively; resolve releases it if it cannot hold */
            }
          }
          if (el->lossy && rootsfound[off + 1] && d->ssmode[d->ss_of[e]] != DT_SS_STUCK) {
            int s = d->ss_of[e]; /* the driving side changes (tau_eta crossed zero) */
            d->lgq[s] = d->lgq[s] > 0 ? -1 : 1;
            ev++;
          }
        }
      }
      int ssch = 0;
      if (m->nss) {
        ssch = dt_ss_engage(m, d, t, yv);
        ev += ssch;
        ssch += dt_ss_resolve(m, d, t, yv);
      }
      d->st.events += ev;
      /* chattering: many switches or input jumps (stop times) in a vanishing interval */
      long nsw = ev + (flag == CV_TSTOP_RETURN);
      if (t - burst_t <= 1e-9 * (1.0 + t_end)) {
        burst_n += nsw;
        if (burst_n > 1000) {
          double rate;
          int e = fastest_element(m, d, t, yv, &rate);
          rc =
              dt_error_set(err, DT_ERR_SOLVER, m->file, 0, 0, e >= 0 ? m->elem[e].name : NULL,
                           "chattering: %ld events within %.3g s at t = %.9g s%s%s%s", burst_n, t - burst_t,
                           t, e >= 0 ? " (element '" : "", e >= 0 ? m->elem[e].name : "", e >= 0 ? "')" : "");
          res->t_fail = t;
          goto cleanup;
        }
      } else {
        burst_t = t;
        burst_n = nsw;
      }
      /* A contact change of a spline or mesh is a kink: the torque is
       * continuous and only its slope jumps, so the BDF history stays valid
       * and the local error test controls the step across it.  Stick/slip
       * switches and signal steps change the right-hand side
       * discontinuously: there CVODE restarts. */
      int hard = flag == CV_TSTOP_RETURN || m->sim.restart_at_kinks || ssch > 0 || near_zero;
      for (int s = 0; s < m->nss && !hard; s++) {
        int off = m->root_off[m->ss_elem[s]] + m->elem[m->ss_elem[s]].nroots;
        hard = rootsfound[off] || rootsfound[off + 1];
      }
      if (!hard) {
        add_counters(cv, &d->st, -1); /* no restart: CVODE's counters go on */
      } else if (CVodeReInit(cv, t, y)) {
        rc = dt_error_set(err, DT_ERR_SOLVER, NULL, 0, 0, NULL, "CVodeReInit failed at t = %g", t);
        goto cleanup;
      }
      if (hard) {
        d->st.reinits++;
        tstop = next_stop(m, d, t, t_end);
        CVodeSetStopTime(cv, tstop);
      }
    }
    if (t >= t_end * (1 - 1e-15)) break;
  }
  res->complete = 1;
  add_counters(cv, &d->st, 1);
cleanup:
  if (cv && !res->complete) add_counters(cv, &d->st, 1);
  if (cv && y) {
    /* the last accepted state (after a failure: not the failed iterate) */
    double tc = 0.0;
    CVodeGetCurrentTime(cv, &tc);
    if (res->complete) {
      const double *yf = ydky && CVodeGetDky(cv, t_end, 0, ydky) == CV_SUCCESS ? N_VGetArrayPointer(ydky)
                                                                               : N_VGetArrayPointer(y);
      memcpy(d->yfin, yf, (size_t)m->nstate * sizeof *d->yfin);
      d->tfin = t_end;
      d->has_fin = 1;
    } else if (ydky && CVodeGetDky(cv, tc, 0, ydky) == CV_SUCCESS) {
      memcpy(d->yfin, N_VGetArrayPointer(ydky), (size_t)m->nstate * sizeof *d->yfin);
      d->tfin = tc;
      d->has_fin = 1;
    }
  }
  d->st.wall_s = now_s() - t0w;
  CVodeFree(&cv);
  SUNLinSolFree(LS);
  SUNMatDestroy(A);
  N_VDestroy(y);
  N_VDestroy(ydky);
  SUNContext_Free(&ctx);
  free(rootsfound);
  free(svals);
  return rc;
}
