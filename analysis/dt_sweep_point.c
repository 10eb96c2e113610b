/* dtsim: one point of a stepped-sine sweep (see dt_sweep.h): the linear
 * start, chunks of whole periods, and the convergence tests: periodic at the
 * forcing period, or for a parametrically excited (quasi-periodic) response
 * periodic over the common period, else by its statistics per block of
 * forcing periods. */
#include <lapacke.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../solver/dt_sim.h"
#include "dt_sweep_internal.h"

/* Shift every rotating component back by a whole number of its angle
 * periods (mesh stiffness variation: 2 pi / (teeth ratio)) so that its
 * reference angle is near 0.  Element torques depend on relative angles only
 * (and on mesh angles modulo the period), so the motion is unchanged. */
static void regauge(const dtSweepJob *j, double *y) {
  if (!j->g_ratio) return;
  for (int c = 0; c < j->g_ncomp; c++) {
    double th = j->g_refs[c] * y[2 * j->g_refbody[c]], P = j->g_period[c];
    double sh = P > 0 ? P * floor(th / P + 0.5) : th;
    if (sh == 0.0) continue;
    for (int b = 0; b < j->m->nbody; b++)
      if (j->g_comp[b] == c) y[2 * b] -= j->g_ratio[b] * sh;
  }
}

/* (i w I - J) Y = B as the real 2n x 2n system [-J, -w I; w I, -J] [Yr; Yi]
 * = [B; 0].  Without it every point starts with the transient of a suddenly
 * applied excitation, which in a lightly damped drive takes seconds to
 * decay; with it only the nonlinear part of the response has to settle. */
int dt_sweep_linear_start(const dtSweepJob *j, const dtSweepStart *st, double f, double *y) {
  int n = j->m->nstate, N2 = 2 * n;
  double w = 2.0 * M_PI * f;
  memcpy(y, st->y, (size_t)n * sizeof *y);
  if (!st->guess) return 0;
  double *A = calloc((size_t)N2 * (size_t)N2, sizeof *A), *b = calloc((size_t)N2, sizeof *b);
  lapack_int *ip = malloc((size_t)N2 * sizeof *ip);
  int rc = -1;
  if (A && b && ip) {
    for (int r = 0; r < n; r++) {
      for (int c = 0; c < n; c++) {
        double jv = st->Jl[(size_t)r * n + c];
        A[(size_t)r * N2 + c] = -jv;
        A[(size_t)(n + r) * N2 + n + c] = -jv;
      }
      A[(size_t)r * N2 + n + r] = -w;
      A[(size_t)(n + r) * N2 + r] = w;
      b[r] = st->Bl[r];
    }
    if (LAPACKE_dgesv(LAPACK_ROW_MAJOR, N2, 1, A, N2, ip, b, 1) == 0) {
      int finite = 1;
      for (int r = 0; r < n; r++) finite &= isfinite(b[r]);
      if (finite) {
        for (int r = 0; r < n; r++) y[r] += j->r->amp_used * b[r];
        rc = 0;
      }
    }
  }
  free(A);
  free(b);
  free(ip);
  return rc;
}

/* The point's drive: mean loads times st->scale, the excitation at f. */
static dtDrive point_drive(const dtSweepJob *j, const dtSweepStart *st, double amp, double f) {
  return (dtDrive){.mean_loads = 1,
                   .load_scale = st->scale,
                   .x_inertia = amp != 0.0 ? j->o.excite : -1,
                   .x_amp = amp,
                   .x_freq = f,
                   .x_phase = st->phase,
                   .x_order = j->o.order};
}

int dt_sweep_linearise(const dtSweepJob *j, dtSweepStart *st, dtError *err) {
  const dtModel *m = j->m;
  int n = m->nstate, rc = 0;
  if (n > DT_SWEEP_GUESS_MAX) return 1;
  dtData *d = dt_data_new(m, err);
  st->Jl = calloc((size_t)n * (size_t)n, sizeof *st->Jl);
  st->Bl = calloc((size_t)n, sizeof *st->Bl);
  double *vals = calloc((size_t)m->nnz + 1, sizeof *vals), *f1 = calloc((size_t)n, sizeof *f1);
  if (!d || !st->Jl || !st->Bl || !vals || !f1) {
    rc = d ? dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory") : err->code;
    goto cleanup;
  }
  dtDrive dr = point_drive(j, st, 0.0, 0.0);
  double tv = 1e-12;
  dtSimOptions so = {.t_out = &tv, .n_out = 1, .y0 = st->y};
  dtResult res = {0};
  dtError e2;
  if (dt_data_set_drive(d, &dr, &e2) || dt_simulate(m, d, &so, &res, &e2)) {
    dt_result_free(&res);
    rc = 1;
    goto cleanup;
  }
  dt_result_free(&res);
  if (dt_jac_eval(m, d, 0.0, st->y, vals) || dt_rhs_eval(m, d, 0.0, st->y, st->Bl)) {
    rc = 1;
    goto cleanup;
  }
  for (int r = 0; r < n; r++)
    for (int k = m->rowptr[r]; k < m->rowptr[r + 1]; k++) st->Jl[(size_t)r * n + m->colind[k]] += vals[k];
  /* a unit torque (cos 0: in phase at the start) on the excited inertia, minus none */
  dr = point_drive(j, st, 1.0, 0.0);
  if (dt_data_set_drive(d, &dr, &e2) || dt_rhs_eval(m, d, 0.0, st->y, f1)) {
    rc = 1;
    goto cleanup;
  }
  for (int r = 0; r < n; r++) st->Bl[r] = f1[r] - st->Bl[r];
  for (int r = 0; r < n * n && rc == 0; r++)
    if (!isfinite(st->Jl[r])) rc = 1;
cleanup:
  dt_data_free(d);
  free(vals);
  free(f1);
  return rc;
}

/* Harmonics h = 1..H of x[0..M) (M = B N samples over B periods of N):
 * amp cos(2 pi h f t + phase) by a DFT at the bins B h; Hann-windowed when
 * hann (exact for what repeats at the forcing period: the window leaks only
 * into the neighbouring bins, B >= 2 apart), else rectangular. */
static void harmonics(const double *x, int M, int N, int H, int hann, double *re, double *im) {
  double ws = 0;
  for (int k = 0; k < M; k++) ws += hann ? 0.5 - 0.5 * cos(2.0 * M_PI * k / M) : 1.0;
  for (int h = 1; h <= H; h++) {
    double a = 0, b = 0;
    for (int k = 0; k < M; k++) {
      double w = hann ? 0.5 - 0.5 * cos(2.0 * M_PI * k / M) : 1.0, ph = 2.0 * M_PI * h * (double)k / N;
      a += w * x[k] * cos(ph);
      b -= w * x[k] * sin(ph);
    }
    re[h - 1] = 2.0 * a / ws;
    im[h - 1] = 2.0 * b / ws;
  }
}

/* Store mean, p2p and harmonics of point i, sensor s. */
static void store(dtSweepResult *r, int i, int s, double mean, double p2p, const double *re,
                  const double *im) {
  r->mean[(long)i * r->nsensor + s] = mean;
  r->p2p[(long)i * r->nsensor + s] = p2p;
  for (int h = 0; h < r->nharm; h++) {
    r->amp[dt_sweep_idx(r, i, s, h)] = hypot(re[h], im[h]);
    r->phase[dt_sweep_idx(r, i, s, h)] = atan2(im[h], re[h]);
  }
}

/* Analyse the 2N+1 samples (rows of 1 + nsensor values) of the last two
 * periods: fill point i of r; return whether periodic within tol. */
static int analyse(const dtSweepJob *j, const dtResult *res, int i, double rtol) {
  const dtModel *m = j->m;
  dtSweepResult *r = j->r;
  int N = j->o.samples, H = r->nharm, ok = 1;
  double worst = 0.0;
  double *b = malloc((size_t)N * sizeof *b), *re = malloc((size_t)H * sizeof *re),
         *im = malloc((size_t)H * sizeof *im);
  if (!b || !re || !im) {
    free(b);
    free(re);
    free(im);
    return -1;
  }
  for (int s = 0; s < m->nsensor; s++) {
    int ang = j->drift[s];
    const double *v = res->v + 1 + s; /* column s, stride ncol */
    long st = res->ncol;
    double off = 0.0, slope = 0.0;
    if (ang) {
      for (int k = 0; k < N; k++) off += v[(N + k) * st] - v[k * st];
      off /= N;
      slope = (v[2 * N * st] - v[N * st]) / N;
    }
    double mean = 0.0, lo = HUGE_VAL, hi = -HUGE_VAL, big = 0.0, diff = 0.0;
    for (int k = 0; k < N; k++) {
      double raw = v[(N + k) * st];
      mean += raw;
      b[k] = ang ? raw - slope * k : raw;
      lo = fmin(lo, b[k]);
      hi = fmax(hi, b[k]);
      big = fmax(big, fabs(ang ? b[k] - v[N * st] : b[k]));
      diff = fmax(diff, fabs(raw - v[k * st] - off));
    }
    double p2p = hi - lo;
    if (r->compared[s]) {
      if (!(diff <= j->o.tol * p2p + 10.0 * rtol * big)) ok = 0;
      double rel = p2p > 0 ? diff / p2p : (diff > 0 ? HUGE_VAL : 0.0);
      if (rel > worst) worst = rel;
    }
    harmonics(b, N, N, H, 0, re, im);
    store(r, i, s, mean / N, p2p, re, im);
  }
  free(b);
  free(re);
  free(im);
  r->change[i] = worst;
  return ok;
}

/* Block statistics of x[0..M): the Hann-weighted mean and RMS of the
 * fluctuation about it (sqrt 2 RMS: the amplitude envelope of the whole
 * response, harmonics of f, the mesh frequency and their combinations), and
 * max - min.  The window makes them converge on a quasi-periodic signal
 * (what does not repeat at the block leaks ~1/bins^3); a period's own
 * maximum would sample the beat of the forcing and mesh phases and change
 * by a few % from period to period in a converged response. */
static void block_stats(const double *x, int M, double st[3]) {
  double ws = 0, mean = 0, ms = 0, lo = HUGE_VAL, hi = -HUGE_VAL;
  for (int k = 0; k < M; k++) {
    double w = 0.5 - 0.5 * cos(2.0 * M_PI * k / M);
    ws += w;
    mean += w * x[k];
    lo = fmin(lo, x[k]);
    hi = fmax(hi, x[k]);
  }
  mean /= ws;
  for (int k = 0; k < M; k++) ms += (0.5 - 0.5 * cos(2.0 * M_PI * k / M)) * (x[k] - mean) * (x[k] - mean);
  st[0] = mean;
  st[1] = sqrt(2.0 * ms / ws);
  st[2] = hi - lo;
}

/* A quasi-periodic response: the samples of the last 2B periods (N per
 * period).  q > 1: judged over the common period q T (the last q periods
 * against the q before), else by the statistics of the two blocks of B
 * periods.  Fills point i (from the last block, or the last common period);
 * returns whether it converged, -1 on memory. */
static int analyse_quasi(const dtSweepJob *j, const dtResult *res, int i, double rtol, int N, int B, int q) {
  const dtModel *m = j->m;
  dtSweepResult *r = j->r;
  int H = r->nharm, M = B * N, ok = 1;
  double worst = 0.0;
  double *x = malloc((size_t)(2 * M + 1) * sizeof *x), *re = malloc((size_t)4 * H * sizeof *re);
  if (!x || !re) {
    free(x);
    free(re);
    return -1;
  }
  double *im = re + H, *re1 = re + 2 * H, *im1 = re + 3 * H;
  for (int s = 0; s < m->nsensor; s++) {
    const double *v = res->v + 1 + s;
    long stp = res->ncol;
    double m1 = 0, m2 = 0;
    for (int k = 0; k < M; k++) {
      m1 += v[k * stp];
      m2 += v[(M + k) * stp];
    }
    /* an angle that grows with the rotation: without its linear drift */
    double slope = j->drift[s] ? (m2 - m1) / ((double)M * M) : 0.0, big = 0.0;
    for (int k = 0; k <= 2 * M; k++) {
      x[k] = v[k * stp] - slope * k;
      big = fmax(big, fabs(j->drift[s] ? x[k] - x[0] : x[k]));
    }
    double s1[3], s2[3], diff = 0.0, mean = 0.0;
    int L = q > 1 ? q * N : M; /* the reported window: the last common period, or the last block */
    for (int k = 2 * M - L; k < 2 * M; k++) mean += v[k * stp];
    if (q > 1) { /* the last q periods against the q before */
      for (int k = 2 * M - L; k < 2 * M; k++) diff = fmax(diff, fabs(x[k] - x[k - L]));
      block_stats(x + 2 * M - L, L, s2);
      harmonics(x + 2 * M - L, L, N, H, 0, re, im);
    } else {
      block_stats(x, M, s1);
      block_stats(x + M, M, s2);
      harmonics(x, M, N, H, 1, re1, im1);
      harmonics(x + M, M, N, H, 1, re, im);
      if (!j->drift[s]) diff = fabs(s2[0] - s1[0]);
      diff = fmax(diff, fabs(s2[1] - s1[1]));
      for (int h = 0; h < H; h++) diff = fmax(diff, hypot(re[h] - re1[h], im[h] - im1[h]));
    }
    double p2p = s2[2];
    if (r->compared[s]) {
      if (!(diff <= j->o.tol * p2p + 10.0 * rtol * big)) ok = 0;
      double rel = p2p > 0 ? diff / p2p : (diff > 0 ? HUGE_VAL : 0.0);
      worst = fmax(worst, rel);
    }
    store(r, i, s, mean / L, p2p, re, im);
  }
  free(x);
  free(re);
  r->change[i] = worst;
  return ok;
}

/* The common period of the forcing and the parametric excitation in forcing
 * periods (2..16; 0: none within that). */
static int common_period(const dtSweepJob *j, const dtSweepStart *st, double f) {
  for (int q = 2; q <= 16; q++) {
    int ok = j->nparam > 0;
    for (int k = 0; k < j->nparam && ok; k++) {
      double x = q * j->fpar[k] * st->fpscale / f;
      ok = fabs(x - floor(x + 0.5)) <= 1e-9 * x;
    }
    if (ok) return q;
  }
  return 0;
}

/* Samples per period that resolve the parametric frequencies (4 per cycle). */
static int dense_samples(const dtSweepJob *j, const dtSweepStart *st, double f) {
  double fmx = 0;
  for (int k = 0; k < j->nparam; k++) fmx = fmax(fmx, j->fpar[k] * st->fpscale);
  double n = ceil(4.0 * fmx / f);
  int N = j->o.samples;
  if (n > N) N = n > DT_SWEEP_DENSE_MAX ? DT_SWEEP_DENSE_MAX : (int)n;
  return N;
}

/* Prefix a solver error with the point's frequency. */
static void point_error(dtError *err, double f, int periods) {
  char msg[sizeof err->msg];
  snprintf(msg, sizeof msg, "%s", err->msg);
  char pre[80];
  int np = snprintf(pre, sizeof pre, "sweep at %.6g Hz (after %d periods): ", f, periods);
  memcpy(err->msg, pre, (size_t)np);
  snprintf(err->msg + np, sizeof err->msg - (size_t)np, "%.*s", (int)(sizeof err->msg) - 1 - np, msg);
}

int dt_sweep_run_point(const dtSweepJob *j, const dtSweepStart *st, int i, const double *y, double *yend,
                       long *steps, dtError *err) {
  const dtModel *m = j->m;
  const dtSweepOptions *o = &j->o;
  dtSweepResult *r = j->r;
  double f = r->freq[i], T = 1.0 / f, rtol = o->rtol;
  int N = o->samples, Nd = dense_samples(j, st, f), q = common_period(j, st, f), rc = 0, done = 0, quasi = 0;
  int B = o->chunk / 2 > 2 ? o->chunk / 2 : 2;
  if (q > B) B = q;
  size_t nt = (size_t)2 * B * Nd + 2 * N + 2;
  double *tout = malloc(nt * sizeof *tout), *ybuf = malloc((size_t)m->nstate * sizeof *ybuf);
  dtData *d = dt_data_new(m, err);
  if (!tout || !ybuf || !d) {
    rc = d ? dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory") : err->code;
    goto cleanup;
  }
  dtDrive dr = point_drive(j, st, r->amp_used, f);
  if ((rc = dt_data_set_drive(d, &dr, err))) goto cleanup;
  r->converged[i] = r->periods[i] = r->criterion[i] = r->common[i] = 0;
  memcpy(ybuf, y, (size_t)m->nstate * sizeof *ybuf);
  while (!done) {
    regauge(j, ybuf);
    /* output: the last two periods of the chunk (quasi-periodic: the last 2 B,
     * densely); t restarts at 0 each chunk, whole periods keep the phase */
    int span = quasi ? 2 * B : 2, Ns = quasi ? Nd : N, P = o->chunk > span ? o->chunk : span;
    if (r->periods[i] + P > o->max_periods) P = o->max_periods - r->periods[i];
    if (P < span) P = span;
    long nout = (long)span * Ns + 1;
    for (long k = 0; k < nout; k++) tout[k] = ((double)(P - span) + (double)k / Ns) * T;
    tout[nout - 1] = P * T;
    dtSimOptions so = {.rtol = rtol, .atol = o->atol, .t_out = tout, .n_out = nout, .y0 = ybuf};
    dtResult res = {0};
    rc = dt_simulate(m, d, &so, &res, err);
    *steps += dt_data_stats(d)->steps;
    if (rc == 0 && res.nrow != nout)
      rc = dt_error_set(err, DT_ERR_SOLVER, m->file, 0, 0, NULL, "%ld output rows, expected %ld", res.nrow,
                        nout);
    if (rc) {
      point_error(err, f, r->periods[i]);
      dt_result_free(&res);
      goto cleanup;
    }
    r->periods[i] += P;
    int conv = quasi ? analyse_quasi(j, &res, i, rtol, Nd, B, q) : analyse(j, &res, i, rtol);
    dt_result_free(&res);
    if (conv < 0) {
      rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
      goto cleanup;
    }
    dt_data_final_state(d, ybuf, NULL);
    r->converged[i] = conv;
    if (conv) r->criterion[i] = !quasi ? DT_SWEEP_PERIODIC : q > 1 ? DT_SWEEP_COMMON : DT_SWEEP_STATS;
    if (conv && quasi && q > 1) r->common[i] = q;
    /* not periodic at the forcing period and parametrically excited: quasi-periodic */
    if (!conv && j->nparam > 0) quasi = 1;
    done = conv || r->periods[i] >= o->max_periods;
  }
  memcpy(yend, ybuf, (size_t)m->nstate * sizeof *yend);
cleanup:
  dt_data_free(d);
  free(tout);
  free(ybuf);
  return rc;
}
