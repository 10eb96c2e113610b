/* dtsim: one integration with CVODE, the piece of dt_simulate that talks to
 * it: set-up (BDF, KLU or dense LU, roots), the callbacks, events (contact
 * changes, stick/slip switches, stop times; chattering) and the watchdog
 * that ends a run that cannot finish: a step that never ends, steps below
 * 1e-14 t, the step cap, a Jacobian that overflows, the wall-clock limit, and
 * the caller's row sink or progress callback asking to stop. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <sunlinsol/sunlinsol_dense.h>
#include <sunlinsol/sunlinsol_klu.h>
#include <sunmatrix/sunmatrix_dense.h>
#include <sunmatrix/sunmatrix_sparse.h>

#include "dt_run.h"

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

double dt_run_clock(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Wall-clock limit and progress callback; returns (and sets) r->reason. */
static int run_watch(dtRun *r) {
  double now = dt_run_clock();
  if (r->max_wall > 0 && now - r->t0w > r->max_wall) {
    r->reason = RUN_WALL;
  } else if (r->o->progress && now - r->tprog >= (r->o->progress_s > 0 ? r->o->progress_s : 0.1)) {
    r->tprog = now;
    dtProgress p = {
        .t = r->t_acc, .t_end = r->t_end, .wall_s = now - r->t0w, .steps = r->nstep, .rows = r->res->nrow};
    if (r->o->progress(r->o->progress_ctx, &p)) r->reason = RUN_STOP;
  }
  return r->reason;
}

/* ---- CVODE callbacks (user data: the dtRun) ---- */

static int cv_rhs(sunrealtype t, N_Vector y, N_Vector ydot, void *ud) {
  dtRun *r = ud;
  dtData *d = r->d;
  d->st.rhs_evals++;
  /* a step that never ends (nan in CVODE's step-size logic) must still
   * stop, and the wall limit and the caller be heard inside a long step */
  if (r->reason) return -1;
  if (!isfinite(t) || ++r->nrhs > DT_MAX_RHS_PER_STEP) {
    r->reason = RUN_ENDLESS;
    return -1;
  }
  if (r->nrhs % 64 == 0 && run_watch(r)) return -1;
  int rc = dt_rhs_eval(d->m, d, t, N_VGetArrayPointer(y), N_VGetArrayPointer(ydot));
  return rc ? 1 : 0;
}

/* A Jacobian value that is not finite (parameters whose products overflow)
 * is fatal: KLU would factor nan and CVODE shrink the step forever. */
static int jac_overflow(dtRun *r, const double *vals) {
  int e = dt_guard_jac(r->d->m, r->d, vals, &r->jslope);
  if (e == -1) return 0;
  r->reason = RUN_JAC;
  r->jelem = e;
  return -1;
}

static int cv_jac(sunrealtype t, N_Vector y, N_Vector fy, SUNMatrix J, void *ud, N_Vector t1, N_Vector t2,
                  N_Vector t3) {
  (void)fy;
  (void)t1;
  (void)t2;
  (void)t3;
  dtRun *run = ud;
  dtData *d = run->d;
  const dtModel *m = d->m;
  d->st.jac_evals++;
  if (SUNMatGetID(J) == SUNMATRIX_SPARSE) {
    sunindextype *rp = SUNSparseMatrix_IndexPointers(J), *ci = SUNSparseMatrix_IndexValues(J);
    for (int r = 0; r <= m->nstate; r++) rp[r] = m->rowptr[r];
    for (int k = 0; k < m->nnz; k++) ci[k] = m->colind[k];
    if (dt_jac_eval(m, d, t, N_VGetArrayPointer(y), SUNSparseMatrix_Data(J))) return 1;
    run->stiff = dt_guard_stiffest(m, d, &run->stiff_ts); /* for a stall's message */
    return jac_overflow(run, SUNSparseMatrix_Data(J));
  }
  /* dense (benchmark comparison only) */
  double *vals = malloc((size_t)m->nnz * sizeof *vals);
  if (!vals) return -1;
  int rc = dt_jac_eval(m, d, t, N_VGetArrayPointer(y), vals) ? 1 : 0;
  SUNMatZero(J);
  for (int r = 0; r < m->nstate; r++)
    for (int k = m->rowptr[r]; k < m->rowptr[r + 1]; k++) SM_ELEMENT_D(J, r, m->colind[k]) = vals[k];
  if (!rc) run->stiff = dt_guard_stiffest(m, d, &run->stiff_ts);
  if (!rc) rc = jac_overflow(run, vals);
  free(vals);
  return rc;
}

static int any_stuck(const dtModel *m, const dtData *d) {
  if (d->nlr) return 1; /* rolling lossy gears: their roots need tau_a */
  for (int s = 0; s < m->nss; s++)
    if (d->ssmode[s] == DT_SS_STUCK) return 1;
  return 0;
}

static int cv_roots(sunrealtype t, N_Vector yv, sunrealtype *g, void *ud) {
  dtData *d = ((dtRun *)ud)->d;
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
      dt_ss_limits_at(m, d, el, t, 0.0, &L);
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

/* One output row at t: to the sink, else into the result. */
int dt_run_emit(dtRun *r, double t, const double *svals, dtError *err) {
  dtResult *res = r->res;
  if (!r->o->row) {
    if (append_row(res, t, svals, res->ncol - 1) == 0) return 0;
    return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  }
  r->row[0] = t;
  memcpy(r->row + 1, svals, (size_t)(res->ncol - 1) * sizeof *svals);
  res->nrow++;
  if (r->o->row(r->o->row_ctx, r->row, res->ncol) == 0) return 0;
  r->reason = RUN_STOP;
  return dt_error_set(err, DT_ERR_STOPPED, NULL, 0, 0, NULL,
                      "stopped by the caller at t = %.9g s after %ld rows", t, res->nrow);
}

/* Add CVODE's counters (reset by CVodeReInit) to the totals. */
void dt_run_counters(void *cv, dtStats *st, long sign) {
  long ns = 0, ne = 0, nc = 0;
  CVodeGetNumSteps(cv, &ns);
  CVodeGetNumErrTestFails(cv, &ne);
  CVodeGetNumNonlinSolvConvFails(cv, &nc);
  st->steps += sign * ns;
  st->err_fails += sign * ne;
  st->conv_fails += sign * nc;
}

double dt_run_next_stop(const dtModel *m, const dtData *d, double t, double t_end) {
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

/* CVODE on y with the run as user data: BDF, KLU (or dense), roots. */
int dt_run_cvode(const dtModel *m, dtRun *run, SUNContext ctx, N_Vector y, double rtol, double atol,
                 void **cvp, SUNMatrix *A, SUNLinearSolver *LS, dtError *err) {
  void *cv = *cvp = CVodeCreate(CV_BDF, ctx);
  if (!cv || CVodeInit(cv, cv_rhs, 0.0, y) || CVodeSStolerances(cv, rtol, atol) ||
      CVodeSetUserData(cv, run) || CVodeSetErrHandlerFn(cv, cv_quiet, NULL))
    return dt_error_set(err, DT_ERR_SOLVER, NULL, 0, 0, NULL, "CVODE setup failed");
  if (run->o->dense_lsolver) {
    *A = SUNDenseMatrix(m->nstate, m->nstate, ctx);
    *LS = *A ? SUNLinSol_Dense(y, *A, ctx) : NULL;
  } else {
    *A = SUNSparseMatrix(m->nstate, m->nstate, m->nnz, CSR_MAT, ctx);
    *LS = *A ? SUNLinSol_KLU(y, *A, ctx) : NULL;
  }
  if (!*A || !*LS || CVodeSetLinearSolver(cv, *LS, *A) || CVodeSetJacFn(cv, cv_jac) ||
      (m->nroots && CVodeRootInit(cv, m->nroots, cv_roots)) ||
      (m->sim.max_step > 0 && CVodeSetMaxStep(cv, m->sim.max_step)))
    return dt_error_set(err, DT_ERR_SOLVER, NULL, 0, 0, NULL, "CVODE linear solver / root setup failed");
  CVodeSetMaxNumSteps(cv, DT_MAX_STEPS);
  if (m->nroots) {
    /* a slip-speed root only counts when the slip ends (falls through 0): a
     * round-off sign of w_rel just after a break-away must not re-stick it */
    int *rdir = calloc((size_t)m->nroots, sizeof *rdir);
    if (!rdir) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
    for (int s = 0; s < m->nss; s++) rdir[m->root_off[m->ss_elem[s]] + m->elem[m->ss_elem[s]].nroots] = -1;
    CVodeSetRootDirection(cv, rdir);
    free(rdir);
  }
  return 0;
}

/* The run cannot go on at time tc (last accepted state y): a CVODE failure
 * (flag), or the watchdog said why (r->reason).  Fills err, sets t_fail. */
int dt_run_fail(dtRun *r, double tc, const double *y, int flag, dtError *err) {
  const dtModel *m = r->d->m;
  char what[300];
  dt_error_clear(err);
  r->res->t_fail = tc;
  switch (r->reason) {
    case RUN_STOP:
      return dt_error_set(err, DT_ERR_STOPPED, NULL, 0, 0, NULL,
                          "stopped by the caller at t = %.9g s after %ld rows", tc, r->res->nrow);
    case RUN_WALL:
      r->res->wall_limit = 1;
      return dt_error_set(err, DT_ERR_SOLVER, m->file, 0, 0, NULL,
                          "wall-clock limit of %g s reached at t = %.9g s of %g s (simulation.max_wall_s, "
                          "--max-wall)",
                          r->max_wall, tc, r->t_end);
    case RUN_ENDLESS:
      snprintf(what, sizeof what,
               "solver stalled at t = %.9g s: a step did not end after %d right-hand side evaluations", tc,
               DT_MAX_RHS_PER_STEP);
      break;
    case RUN_JAC:
      snprintf(what, sizeof what, "solver failure at t = %.9g s (Jacobian not finite)", tc);
      break;
    default: {
      char *fname = CVodeGetReturnFlagName(flag);
      snprintf(what, sizeof what, "solver failure at t = %.9g s (%s)", tc, fname ? fname : "?");
      free(fname);
    }
  }
  if (r->reason == RUN_ENDLESS)
    return dt_guard_stall(m, r->d, tc, y, r->stiff, r->stiff_ts, fmax(tc, r->dt_out), what, err);
  return dt_guard_fail(m, r->d, tc, y, r->reason == RUN_JAC ? r->jelem : -1, r->jslope, what, err);
}

/* After an accepted step at t: a stall (steps below 1e-14 t in a row, or
 * a window of steps that together barely move t), the step cap, the
 * wall-clock limit and the caller (every 16 steps).  0 or the error. */
int dt_run_check(dtRun *r, void *cv, double t, const double *y, dtError *err) {
  double h = 0.0, scale = fmax(fabs(t), r->dt_out);
  r->nrhs = 0;
  r->t_acc = t;
  r->nstep++;
  CVodeGetLastStep(cv, &h);
  r->tiny = h < 1e-14 * scale ? r->tiny + 1 : 0;
  char what[300] = "";
  if (r->tiny > DT_TINY_STEPS)
    snprintf(what, sizeof what, "solver stalled at t = %.9g s: %d steps in a row below 1e-14 t (last %.3g s)",
             t, DT_TINY_STEPS, h);
  else if (r->nstep % DT_STALL_WINDOW == 0 && t - r->t_win < 1e-9 * scale)
    snprintf(what, sizeof what, "solver stalled at t = %.9g s: %d steps advanced t by only %.3g s", t,
             DT_STALL_WINDOW, t - r->t_win);
  else if (r->nstep > DT_MAX_STEPS)
    snprintf(what, sizeof what, "solver failure at t = %.9g s: the cap of %ld steps is reached", t,
             DT_MAX_STEPS);
  if (r->nstep % DT_STALL_WINDOW == 0) r->t_win = t;
  if (what[0]) {
    r->res->t_fail = t;
    return dt_guard_stall(r->d->m, r->d, t, y, r->stiff, r->stiff_ts, scale, what, err);
  }
  if (r->nstep % 16 == 0 && run_watch(r)) return dt_run_fail(r, t, y, 0, err);
  return 0;
}

/* A root or a stop time at t: update the discrete states, detect
 * chattering, restart CVODE where the right-hand side jumps.  0 or error. */
int dt_run_event(dtRun *run, void *cv, N_Vector y, int flag, double t, int *rootsfound, double *burst_t,
                 long *burst_n, double *tstop, dtError *err) {
  const dtModel *m = run->d->m;
  dtData *d = run->d;
  double *yv = N_VGetArrayPointer(y), t_end = run->t_end;
  dt_run_counters(cv, &d->st, 1);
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
  if (t - *burst_t <= 1e-9 * (1.0 + t_end)) {
    *burst_n += nsw;
    if (*burst_n > 1000) {
      double rate;
      int e = dt_guard_fastest(m, d, t, yv, &rate);
      run->res->t_fail = t;
      return dt_error_set(err, DT_ERR_SOLVER, m->file, 0, 0, e >= 0 ? m->elem[e].name : NULL,
                          "chattering: %ld events within %.3g s at t = %.9g s%s%s%s", *burst_n, t - *burst_t,
                          t, e >= 0 ? " (element '" : "", e >= 0 ? m->elem[e].name : "", e >= 0 ? "')" : "");
    }
  } else {
    *burst_t = t;
    *burst_n = nsw;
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
    dt_run_counters(cv, &d->st, -1); /* no restart: CVODE's counters go on */
  } else if (CVodeReInit(cv, t, y)) {
    return dt_error_set(err, DT_ERR_SOLVER, NULL, 0, 0, NULL, "CVodeReInit failed at t = %g", t);
  }
  if (hard) {
    d->st.reinits++;
    *tstop = dt_run_next_stop(m, d, t, t_end);
    CVodeSetStopTime(cv, *tstop);
  }
  return 0;
}

/* The last accepted state into d->yfin (after a failure: not the failed iterate). */
void dt_run_keep_final(const dtModel *m, dtData *d, void *cv, N_Vector y, N_Vector ydky, double t_end,
                       int complete) {
  double tc = 0.0;
  CVodeGetCurrentTime(cv, &tc);
  if (complete) {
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
