/* dtsim: the CVODE driver.  BDF + Newton on the analytic sparse Jacobian
 * (CSR, pattern built once, diagonal always present) factored by KLU.
 * Kinks (spline contact changes, mesh backlash) and stick/slip switches are
 * located with CVODE root finding, then the integrator is re-initialised;
 * signal steps are stop times (dt_run.c).  Output rows are interpolated
 * (CVodeGetDky) at every dt_out inside each step; steps are not forced to
 * the output grid.  Rows go into the dtResult or, one by one as they are
 * computed, to the caller's row sink. */
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dt_run.h"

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
  d->pdone = calloc(2 * E, sizeof *d->pdone);
  d->pT = calloc(2 * E, sizeof *d->pT);
  d->sdS = calloc(E, sizeof *d->sdS);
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
      !d->zA || !d->upar || !d->ugid || !d->uzid || !d->gfill || !d->redundant || !d->pdone || !d->pT || !d->sdS || !d->tpar || !d->tord ||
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
  free(d->pdone);
  free(d->pT);
  free(d->sdS);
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

/* Rows of the output grid 0, dt_out, ..., t_end. */
static long grid_rows(double t_end, double dt_out) {
  double n = floor(t_end / dt_out * (1 + 1e-12) + 1e-9) + 1;
  return n < 9e18 ? (long)n : LONG_MAX;
}

long dt_sim_rows(const dtModel *m, const dtSimOptions *opt) {
  dtSimOptions o = opt ? *opt : (dtSimOptions){0};
  if (o.t_out) return o.n_out > 0 ? o.n_out : 0;
  return grid_rows(o.t_end > 0 ? o.t_end : m->sim.t_end, o.dt_out > 0 ? o.dt_out : m->sim.dt_out);
}

int dt_elem_torques(const dtModel *m, dtData *d, double t, const double *y, double *T) {
  double *yc = malloc(((size_t)m->nstate + 1) * sizeof *yc);
  if (!yc) return DT_ERR_MEMORY;
  memcpy(yc, y, (size_t)m->nstate * sizeof *yc);
  dt_ss_engage(m, d, t, yc);
  dt_ss_resolve(m, d, t, yc);
  int rc = dt_eval_state(m, d, t, yc, 1);
  for (int e = 0; rc == 0 && e < m->nelem; e++) T[e] = dt_elem_reported_torque(m, d, e);
  free(yc);
  return rc;
}

/* Start state: the model's initial state, or opt->y0 with the modes made
 * consistent with it.  0 or error. */
static int start_state(const dtModel *m, dtData *d, const dtSimOptions *o, double *yv, dtError *err) {
  int rc = dt_initial_state(m, d, yv, err);
  if (rc || !o->y0) return rc;
  for (int i = 0; i < m->nstate; i++)
    if (!isfinite(o->y0[i]))
      return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "start state: value %d is not finite", i);
  memcpy(yv, o->y0, (size_t)m->nstate * sizeof *yv);
  memset(d->ms, 0, (size_t)m->nms * sizeof *d->ms);
  dt_update_brackets(m, d, 0.0, yv);
  for (int s = 0; s < m->nss; s++) {
    d->ssmode[s] = DT_SS_FREE;
    d->wsign[s] = 0;
    d->lgq[s] = 0;
  }
  dt_ss_engage(m, d, 0.0, yv);
  dt_ss_resolve(m, d, 0.0, yv);
  return 0;
}

/* Output times: ascending, >= 0; the run ends at the last one. */
static int check_t_out(const dtSimOptions *o, dtError *err) {
  for (long k = 1; k < o->n_out; k++)
    if (!(o->t_out[k] >= o->t_out[k - 1]))
      return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "output times must be ascending");
  if (o->n_out < 1 || o->t_out[0] < 0)
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "output times must be >= 0 (at least one)");
  return 0;
}

int dt_simulate(const dtModel *m, dtData *d, const dtSimOptions *opt, dtResult *res, dtError *err) {
  dtSimOptions o = opt ? *opt : (dtSimOptions){0};
  double rtol = o.rtol > 0 ? o.rtol : m->sim.rtol, atol = o.atol > 0 ? o.atol : m->sim.atol;
  double t_end = o.t_end > 0 ? o.t_end : m->sim.t_end, dt_out = o.dt_out > 0 ? o.dt_out : m->sim.dt_out;
  int rc = 0, flag;
  double t0w = dt_run_clock();
  memset(&d->st, 0, sizeof d->st);
  memset(res, 0, sizeof *res);
  res->ncol = 1 + m->nsensor;
  dtRun run = {
      .d = d, .o = &o, .res = res, .dt_out = dt_out, .t0w = t0w, .tprog = t0w, .jelem = -1, .stiff = -1};
  run.max_wall = o.max_wall_s > 0 ? o.max_wall_s : m->sim.max_wall_s;
  SUNContext ctx = NULL;
  N_Vector y = NULL, ydky = NULL;
  SUNMatrix A = NULL;
  SUNLinearSolver LS = NULL;
  void *cv = NULL;
  int *rootsfound = NULL;
  /* row buffer: time, then the sensor values (svals) */
  run.row = malloc((size_t)(m->nsensor + 2) * sizeof *run.row);
  double *svals = run.row ? run.row + 1 : NULL;
  long nout = grid_rows(t_end, dt_out), k_out = 0;
  if (o.t_out) {
    nout = o.n_out;
    if ((rc = check_t_out(&o, err))) goto cleanup;
    t_end = o.t_out[nout - 1] > 0 ? o.t_out[nout - 1] : dt_out;
  }
  run.t_end = t_end;
  /* what cannot finish is refused before anything is computed */
  if (m->sim.max_step > 0 && !(t_end / m->sim.max_step <= (double)DT_MAX_STEPS)) {
    rc = dt_error_set(err, DT_ERR_INPUT, m->file, 0, 0, NULL,
                      "t_end / max_step = %.3g steps is beyond the solver's cap of %ld steps: max_step must "
                      "be >= %.3g s for t_end = %g s",
                      t_end / m->sim.max_step, DT_MAX_STEPS, t_end / (double)DT_MAX_STEPS, t_end);
    goto cleanup;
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
  if ((rc = start_state(m, d, &o, yv, err)) || (rc = dt_guard_initial(m, yv, t_end, err))) goto cleanup;
  d->has_fin = 0;
  /* rows at t = 0 */
  dt_sensors_eval(m, d, 0.0, yv, svals);
  while (k_out < nout && (o.t_out ? o.t_out[k_out] <= 0.0 : k_out == 0)) {
    if ((rc = dt_run_emit(&run, 0.0, svals, err))) goto cleanup;
    k_out++;
  }
  if ((rc = dt_run_cvode(m, &run, ctx, y, rtol, atol, &cv, &A, &LS, err))) goto cleanup;
  double t = 0.0, tstop = dt_run_next_stop(m, d, 0.0, t_end), burst_t = 0.0;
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
      double tc = t;
      CVodeGetCurrentTime(cv, &tc);
      /* the last accepted state, not the failed iterate (CVODE's history
       * times 0 is nan when a failed first step left inf in it) */
      const double *ygood = CVodeGetDky(cv, tc, 0, ydky) == CV_SUCCESS ? N_VGetArrayPointer(ydky) : yv;
      for (int i = 0; i < m->nstate; i++)
        if (!isfinite(ygood[i])) ygood = yv;
      rc = dt_run_fail(&run, tc, ygood, flag, err);
      goto cleanup;
    }
    /* rows inside this step, by interpolation */
    while (k_out < nout) {
      double tk = o.t_out ? o.t_out[k_out] : (double)k_out * dt_out;
      if (!o.t_out && k_out == nout - 1 && fabs(tk - t_end) < 1e-9 * dt_out) tk = t_end;
      if (tk > t * (1 + 1e-15) + 1e-300) break;
      if (CVodeGetDky(cv, tk, 0, ydky) < 0) break;
      dt_sensors_eval(m, d, tk, N_VGetArrayPointer(ydky), svals);
      if ((rc = dt_run_emit(&run, tk, svals, err))) {
        res->t_fail = tk;
        goto cleanup;
      }
      k_out++;
    }
    if ((rc = dt_run_check(&run, cv, t, yv, err))) goto cleanup;
    if (flag == CV_ROOT_RETURN || (flag == CV_TSTOP_RETURN && t < t_end)) {
      if ((rc = dt_run_event(&run, cv, y, flag, t, rootsfound, &burst_t, &burst_n, &tstop, err)))
        goto cleanup;
    }
    if (t >= t_end * (1 - 1e-15)) break;
  }
  res->complete = 1;
  dt_run_counters(cv, &d->st, 1);
cleanup:
  if (cv && !res->complete) dt_run_counters(cv, &d->st, 1);
  if (cv && y) dt_run_keep_final(m, d, cv, y, ydky, t_end, res->complete);
  d->st.wall_s = dt_run_clock() - t0w;
  CVodeFree(&cv);
  SUNLinSolFree(LS);
  SUNMatDestroy(A);
  N_VDestroy(y);
  N_VDestroy(ydky);
  SUNContext_Free(&ctx);
  free(rootsfound);
  free(run.row);
  return rc;
}
