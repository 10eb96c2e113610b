/* dtsim: profile-likelihood intervals (see dt_fit_profile.h): walks outward
 * from the optimum along each parameter, the others re-optimised by
 * Gauss-Newton on a Broyden-updated Jacobian, on threads that share the
 * caller's simulation pool. */
#include "dt_fit_profile.h"

#include <lapacke.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define LEVEL95 3.841458820694124
#define MAXPT   16

static double cpu_now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static double wall_now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* One side of one parameter. */
typedef struct {
  int a, s; /* parameter, direction -1 / +1 */
  int npt;  /* points (the optimum is not among them) */
  double d[MAXPT], chi2[MAXPT];
  double x[MAXPT][DT_COMBO_MAXP * 2];
  int reached_end, cut;
  long nevals;
} Side;

typedef struct {
  dtResidualFn fn;
  void *ctx;
  long m;
  int np;
  const dtFitParam *par;
  const double *x0, *jac0, *r0;
  double chi2_0, level;
  const dtProfileOptions *o;
  pthread_mutex_t lock;
  int next, nside;
  Side *side;
  long nevals;
} Shared;

/* Distance in x from x0 to the end of the range on side s. */
static double range_end(const dtFitParam *p, double x0, int s) {
  switch (p->tr) {
    case DT_TR_LOGISTIC:
    case DT_TR_LOGLOGISTIC: {
      const double lim = log(1e4 - 1); /* 1e-4 of the span from a bound */
      return s > 0 ? fmax(lim - x0, 0) : fmax(x0 + lim, 0);
    }
    case DT_TR_ANGLE: return M_PI;
    case DT_TR_LINEAR: return 100.0;
    default: return 0; /* log: set by the options */
  }
}

static int eval_x(Shared *S, const double *x, double *r) {
  double th[DT_COMBO_MAXP * 2] = {0};
  for (int b = 0; b < S->np; b++) th[b] = dt_fit_to_physical(&S->par[b], x[b]);
  int ok = 0;
  double *rr[1] = {r};
  S->fn(S->ctx, 1, th, rr, &ok);
  return ok;
}

static double sumsq(const double *r, long m) {
  double s = 0;
  for (long i = 0; i < m; i++) s += r[i] * r[i];
  return s;
}

/* Broyden's update of J (m x np, column major) for the step dx, dr. */
static void broyden(double *J, long m, int np, const double *dx, const double *r, const double *rprev) {
  double dd = 0;
  for (int b = 0; b < np; b++) dd += dx[b] * dx[b];
  if (!(dd > 1e-300)) return;
  for (long i = 0; i < m; i++) {
    double jd = 0;
    for (int b = 0; b < np; b++) jd += J[(size_t)b * (size_t)m + (size_t)i] * dx[b];
    double c = (r[i] - rprev[i] - jd) / dd;
    for (int b = 0; b < np; b++) J[(size_t)b * (size_t)m + (size_t)i] += c * dx[b];
  }
}

/* Normal matrix H = J'J (np x np row major) and g = J'r (r may be NULL). */
static void normal(const double *J, long m, int np, const double *r, double *H, double *g) {
  for (int a = 0; a < np; a++) {
    const double *ja = J + (size_t)a * (size_t)m;
    for (int b = 0; b <= a; b++) {
      const double *jb = J + (size_t)b * (size_t)m;
      double s = 0;
      for (long i = 0; i < m; i++) s += ja[i] * jb[i];
      H[a * np + b] = H[b * np + a] = s;
    }
    if (r && g) {
      double s = 0;
      for (long i = 0; i < m; i++) s += ja[i] * r[i];
      g[a] = s;
    }
  }
}

/* Solve (H_oo + lambda diag) y = rhs over the parameters other than a
 * (n = np - 1 unknowns, LU); 0 on success. */
static int solve_others(const double *H, int np, int a, double lambda, const double *rhs, double *y) {
  int n = np - 1, ix[DT_COMBO_MAXP * 2] = {0}, k = 0;
  double A[DT_COMBO_MAXP * DT_COMBO_MAXP * 4], b[DT_COMBO_MAXP * 2];
  lapack_int piv[DT_COMBO_MAXP * 2];
  for (int i = 0; i < np; i++)
    if (i != a) ix[k++] = i;
  for (int i = 0; i < n; i++) {
    for (int j = 0; j < n; j++) A[i * n + j] = H[ix[i] * np + ix[j]];
    A[i * n + i] *= 1 + lambda;
    if (!(A[i * n + i] > 0)) A[i * n + i] = 1e-300;
    b[i] = rhs[ix[i]];
  }
  if (LAPACKE_dgesv(LAPACK_ROW_MAJOR, n, 1, A, n, piv, b, 1) != 0) return -1;
  for (int i = 0; i < np; i++) y[i] = 0;
  for (int i = 0; i < n; i++) y[ix[i]] = isfinite(b[i]) ? b[i] : 0;
  return 0;
}

/* chi2 at x with the others re-optimised (x updated); J, xp, rp: the
 * walk's Jacobian and last evaluated point, updated.  NAN on failure. */
static double optimise_point(Shared *S, Side *sd, double *J, double *x, double *r, double *rt, double *xp,
                             double *rp, double T) {
  const int np = S->np, a = sd->a;
  const long m = S->m;
  double dx[DT_COMBO_MAXP * 2], H[DT_COMBO_MAXP * DT_COMBO_MAXP * 4], g[DT_COMBO_MAXP * 2],
      del[DT_COMBO_MAXP * 2], xt[DT_COMBO_MAXP * 2];
  sd->nevals++;
  if (!eval_x(S, x, r)) return NAN;
  for (int b = 0; b < np; b++) dx[b] = x[b] - xp[b];
  broyden(J, m, np, dx, r, rp);
  memcpy(xp, x, (size_t)np * sizeof *xp);
  memcpy(rp, r, (size_t)m * sizeof *rp);
  double chi2 = sumsq(r, m), lambda = 0;
  int iters = S->o->max_iter > 0 ? S->o->max_iter : 4;
  for (int it = 0; np > 1 && it < iters; it++) {
    normal(J, m, np, r, H, g);
    double rhs[DT_COMBO_MAXP * 2];
    for (int b = 0; b < np; b++) rhs[b] = -g[b];
    if (solve_others(H, np, a, lambda, rhs, del)) break;
    double big = 0, pred = 0;
    for (int b = 0; b < np; b++) big = fmax(big, fabs(del[b]));
    if (big > 2)
      for (int b = 0; b < np; b++) del[b] *= 2 / big;
    /* predicted reduction of |r + J del|^2 */
    for (int b = 0; b < np; b++) {
      pred -= 2 * g[b] * del[b];
      for (int c = 0; c < np; c++) pred -= del[b] * H[b * np + c] * del[c];
    }
    if (!(pred > 0.02 * T)) break;
    for (int b = 0; b < np; b++) xt[b] = x[b] + del[b];
    sd->nevals++;
    if (!eval_x(S, xt, rt)) {
      lambda = lambda > 0 ? 10 * lambda : 1.0;
      continue;
    }
    for (int b = 0; b < np; b++) dx[b] = xt[b] - xp[b];
    broyden(J, m, np, dx, rt, rp);
    memcpy(xp, xt, (size_t)np * sizeof *xp);
    memcpy(rp, rt, (size_t)m * sizeof *rp);
    double c2 = sumsq(rt, m);
    if (c2 < chi2) {
      double gain = chi2 - c2;
      chi2 = c2;
      memcpy(x, xt, (size_t)np * sizeof *x);
      memcpy(r, rt, (size_t)m * sizeof *r);
      lambda *= 0.1;
      if (gain < 0.02 * T) break;
    } else {
      lambda = lambda > 0 ? 10 * lambda : 1.0;
    }
  }
  return chi2;
}

/* Ridge of the quadratic model at the optimum: slope[b] = dx_b/dx_a of the
 * others' conditional optimum; returns the Schur complement of H_aa (the
 * profile's curvature, 0 when flat). */
static double ridge(const double *J, long m, int np, int a, double *slope) {
  double H[DT_COMBO_MAXP * DT_COMBO_MAXP * 4], rhs[DT_COMBO_MAXP * 2];
  normal(J, m, np, NULL, H, NULL);
  for (int b = 0; b < np; b++) {
    rhs[b] = -H[b * np + a];
    slope[b] = 0;
  }
  if (np > 1 && solve_others(H, np, a, 1e-9, rhs, slope)) memset(slope, 0, (size_t)np * sizeof *slope);
  double sc = H[a * np + a];
  for (int b = 0; b < np; b++)
    if (b != a) sc += H[a * np + b] * slope[b];
  return sc > 1e-12 * H[a * np + a] ? sc : 0;
}

/* The working state of one walk. */
typedef struct {
  Shared *S;
  Side *sd;
  double *J, *r, *rt, *rp, *xp; /* Broyden Jacobian, residual work arrays, last evaluated point */
  double slope[DT_COMBO_MAXP * 2];
  double T;
} Walk;

/* The point at distance d: the others guessed along the secant of the two
 * nearest points below the threshold closer to the optimum (the optimum
 * and the quadratic model's ridge to begin with), re-optimised, stored (a
 * repeat of d keeps the better chi2).  Returns chi2 - chi2_0, NAN on failure. */
static double walk_point(Walk *W, double d) {
  Shared *S = W->S;
  Side *sd = W->sd;
  const int np = S->np, a = sd->a;
  double x[DT_COMBO_MAXP * 2];
  int i1 = -1, i2 = -1; /* nearest and second nearest below-threshold points inside d */
  for (int k = 0; k < sd->npt; k++) {
    if (!(sd->d[k] < d - 1e-12) || !(sd->chi2[k] - S->chi2_0 < W->T)) continue;
    if (i1 < 0 || sd->d[k] > sd->d[i1]) {
      i2 = i1;
      i1 = k;
    } else if (i2 < 0 || sd->d[k] > sd->d[i2]) {
      i2 = k;
    }
  }
  double d1 = i2 >= 0 ? sd->d[i2] : 0, d2 = i1 >= 0 ? sd->d[i1] : 0;
  const double *x1 = i2 >= 0 ? sd->x[i2] : S->x0, *x2 = i1 >= 0 ? sd->x[i1] : S->x0;
  memcpy(x, S->x0, (size_t)np * sizeof *x);
  x[a] = S->x0[a] + sd->s * d;
  for (int b = 0; b < np; b++) {
    if (b == a) continue;
    if (i1 >= 0 && fabs(d2 - d1) > 1e-12)
      x[b] = x2[b] + (x2[b] - x1[b]) * (d - d2) / (d2 - d1);
    else
      x[b] = S->x0[b] + W->slope[b] * sd->s * d;
  }
  double chi2 = optimise_point(S, sd, W->J, x, W->r, W->rt, W->xp, W->rp, W->T);
  if (!isfinite(chi2)) return NAN;
  int k = 0;
  while (k < sd->npt && fabs(sd->d[k] - d) > 1e-12) k++;
  if (k == sd->npt) {
    if (sd->npt >= MAXPT) return chi2 - S->chi2_0;
    sd->npt++;
  } else if (sd->chi2[k] <= chi2) {
    return sd->chi2[k] - S->chi2_0;
  }
  sd->d[k] = d;
  sd->chi2[k] = chi2;
  memcpy(sd->x[k], x, (size_t)np * sizeof *x);
  return chi2 - S->chi2_0;
}

/* Walk one side: steps out while below the threshold, to the end of the
 * range (open) or to a point above it; then the bracket is narrowed (the
 * signed-root interpolation, or halving when the point above is far above:
 * a long step may have left the others' guess far from their optimum, so
 * the point above is evaluated once more from the nearer points). */
static void walk(Shared *S, Side *sd) {
  const int np = S->np, a = sd->a;
  const long m = S->m;
  const dtProfileOptions *o = S->o;
  Walk W = {.S = S, .sd = sd, .T = S->level * (o->factor && o->factor[a] > 0 ? o->factor[a] : 1.0)};
  W.J = malloc((size_t)m * (size_t)np * sizeof *W.J);
  W.r = malloc((size_t)m * sizeof *W.r);
  W.rt = malloc((size_t)m * sizeof *W.rt);
  W.rp = malloc((size_t)m * sizeof *W.rp);
  W.xp = malloc((size_t)np * sizeof *W.xp);
  if (!W.J || !W.r || !W.rt || !W.rp || !W.xp) {
    sd->cut = 1;
    goto done;
  }
  memcpy(W.J, S->jac0, (size_t)m * (size_t)np * sizeof *W.J);
  memcpy(W.rp, S->r0, (size_t)m * sizeof *W.rp);
  memcpy(W.xp, S->x0, (size_t)np * sizeof *W.xp);
  const double T = W.T;
  double dend = range_end(&S->par[a], S->x0[a], sd->s);
  if (S->par[a].tr == DT_TR_LOG) dend = o->range_log > 0 ? o->range_log : log(100.0);
  /* W.J and the others are freed at done: (the analyzer loses them in ridge) */
  double sc = ridge(W.J, m, np, a, W.slope); // NOLINT(clang-analyzer-unix.Malloc)
  double d = sc > 0 ? sqrt(T / sc) : HUGE_VAL;
  if (!(d < 0.25 * dend)) d = 0.25 * dend;
  if (d < 1e-4) d = fmin(1e-4, dend);
  int maxpt = o->max_points > 0 ? o->max_points : 6;
  if (maxpt > MAXPT - 4) maxpt = MAXPT - 4;
#define OUT_OF_TIME() (o->cpu_until > 0 && cpu_now() > o->cpu_until)
  double lo = 0, qlo = 0;
  while (dend > 0 && sd->npt < maxpt) {
    if (OUT_OF_TIME()) break;
    int last = d >= dend;
    if (last) d = dend;
    double q = walk_point(&W, d);
    if (!isfinite(q)) break;
    if (q < T) {
      lo = d;
      qlo = q;
      if (last) {
        sd->reached_end = 1;
        break;
      }
      double dn = q > 0.05 * T ? d * sqrt(T / q) * 1.1 : 2.5 * d;
      d = fmin(fmax(dn, 1.3 * d), 2.5 * d);
      continue;
    }
    /* above: narrow the bracket (lo, hi) */
    double hi = d, qhi = q;
    int rechecked = 0;
    for (int nb = 0; nb < 4 && sd->npt < maxpt + 4 && !OUT_OF_TIME(); nb++) {
      if (qhi <= 3 * T && hi - lo <= 0.5) break;
      double u1 = sqrt(fmax(qlo, 0)), u2 = sqrt(qhi), f = (sqrt(T) - u1) / (u2 - u1);
      double mid = lo + (hi - lo) * (qhi > 10 * T ? 0.5 : fmin(fmax(f, 0.2), 0.8));
      double qm = walk_point(&W, mid);
      if (!isfinite(qm)) break;
      if (qm < T) {
        lo = mid;
        qlo = qm;
        /* the point above once more, from the nearer points below */
        if (!rechecked && hi - lo < 0.3 * (hi - 0)) {
          rechecked = 1;
          double q2 = walk_point(&W, hi);
          if (isfinite(q2) && q2 < T) {
            lo = hi;
            qlo = q2;
            if (hi >= dend) {
              sd->reached_end = 1;
              break;
            }
            d = fmin(2.5 * hi, dend);
            hi = -1; /* go on stepping out */
            break;
          }
          if (isfinite(q2)) qhi = fmin(qhi, q2);
        }
      } else {
        hi = mid;
        qhi = qm;
      }
    }
    if (hi < 0 && !sd->reached_end) continue;
    break;
  }
#undef OUT_OF_TIME
  int crossed = 0;
  for (int k = 0; k < sd->npt; k++) crossed |= sd->chi2[k] - S->chi2_0 >= T;
  if (!sd->reached_end && !crossed) sd->cut = 1;
done:
  free(W.J);
  free(W.r);
  free(W.rt);
  free(W.rp);
  free(W.xp);
}

static void *walker(void *arg) {
  Shared *S = arg;
  for (;;) {
    pthread_mutex_lock(&S->lock);
    int k = S->next < S->nside ? S->next++ : -1;
    pthread_mutex_unlock(&S->lock);
    if (k < 0) break;
    walk(S, &S->side[k]);
  }
  return NULL;
}

/* ------------------------------------------------------------ assembly */

typedef struct {
  double x, chi2;
  const double *xs; /* np internal values */
  int side;         /* -1, 0 (the optimum), +1 */
} Pt;

static int cmp_pt(const void *a, const void *b) {
  const Pt *p = a, *q = b;
  return (p->x > q->x) - (p->x < q->x);
}

/* Where the signed root sqrt(q) reaches sqrt(T) between an inner point
 * (q_in < T) and an outer one (q_out >= T). */
static double crossing(double x_in, double q_in, double x_out, double q_out, double T) {
  double u1 = sqrt(fmax(q_in, 0)), u2 = sqrt(fmax(q_out, 0));
  if (!(u2 > u1)) return x_out;
  return x_in + (x_out - x_in) * (sqrt(T) - u1) / (u2 - u1);
}

static int assemble(const Shared *S, const Side *lo, const Side *hi, double chi2_min, dtProfile *p) {
  const int np = S->np, a = lo->a;
  int n = 1 + lo->npt + hi->npt;
  Pt *pt = malloc((size_t)n * sizeof *pt);
  p->value = malloc((size_t)n * sizeof *p->value);
  p->chi2 = malloc((size_t)n * sizeof *p->chi2);
  p->theta = malloc((size_t)n * (size_t)np * sizeof *p->theta);
  if (!pt || !p->value || !p->chi2 || !p->theta) {
    free(pt);
    return DT_ERR_MEMORY;
  }
  int k = 0;
  pt[k++] = (Pt){S->x0[a], S->chi2_0, S->x0, 0};
  for (int i = 0; i < lo->npt; i++) pt[k++] = (Pt){lo->x[i][a], lo->chi2[i], lo->x[i], -1};
  for (int i = 0; i < hi->npt; i++) pt[k++] = (Pt){hi->x[i][a], hi->chi2[i], hi->x[i], +1};
  qsort(pt, (size_t)n, sizeof *pt, cmp_pt);
  p->param = a;
  p->npt = n;
  p->nevals = lo->nevals + hi->nevals;
  const double T = p->threshold;
  int im = 0;
  for (int i = 0; i < n; i++) {
    p->value[i] = dt_fit_to_physical(&S->par[a], pt[i].x);
    p->chi2[i] = pt[i].chi2;
    for (int b = 0; b < np; b++)
      p->theta[(size_t)i * (size_t)np + (size_t)b] = dt_fit_to_physical(&S->par[b], pt[i].xs[b]);
    if (pt[i].chi2 < pt[im].chi2) im = i;
  }
  p->lo = p->hi = NAN;
  int j = im - 1;
  while (j >= 0 && pt[j].chi2 - chi2_min < T) j--;
  if (j >= 0)
    p->lo = dt_fit_to_physical(
        &S->par[a], crossing(pt[j + 1].x, pt[j + 1].chi2 - chi2_min, pt[j].x, pt[j].chi2 - chi2_min, T));
  else if (lo->reached_end)
    p->lo_open = 1;
  else
    p->lo_cut = 1;
  j = im + 1;
  while (j < n && pt[j].chi2 - chi2_min < T) j++;
  if (j < n)
    p->hi = dt_fit_to_physical(
        &S->par[a], crossing(pt[j - 1].x, pt[j - 1].chi2 - chi2_min, pt[j].x, pt[j].chi2 - chi2_min, T));
  else if (hi->reached_end)
    p->hi_open = 1;
  else
    p->hi_cut = 1;
  p->range_lo = n > 0 ? p->value[0] : NAN;
  p->range_hi = n > 0 ? p->value[n - 1] : NAN;
  /* closed on both sides, and narrow enough to be an estimate rather than
   * bounds: a positive parameter within a factor DT_PROFILE_SPAN, another
   * within its size either way (a phase: +-pi/2) */
  const dtFitParam *pa = &S->par[a];
  double v = dt_fit_to_physical(pa, S->x0[a]), wid = p->hi - p->lo;
  int narrow;
  if (pa->tr == DT_TR_ANGLE)
    narrow = wid <= M_PI;
  else if (p->lo > 0 && (pa->tr == DT_TR_LOG || pa->tr == DT_TR_LOGISTIC || pa->tr == DT_TR_LOGLOGISTIC))
    narrow = p->hi / p->lo <= DT_PROFILE_SPAN;
  else
    narrow = wid <= 2 * fabs(v);
  p->determined = isfinite(p->lo) && isfinite(p->hi) && narrow;
  free(pt);
  return 0;
}

void dt_profile_free(dtProfileSet *s) {
  if (!s) return;
  for (int k = 0; s->prof && k < s->nprof; k++) {
    free(s->prof[k].value);
    free(s->prof[k].chi2);
    free(s->prof[k].theta);
  }
  free(s->prof);
  free(s->theta_min);
  memset(s, 0, sizeof *s);
}

const dtProfile *dt_profile_of(const dtProfileSet *s, int a) {
  for (int k = 0; s && k < s->nprof; k++)
    if (s->prof[k].param == a) return &s->prof[k];
  return NULL;
}

/* The Jacobian at x0 by forward differences (np evaluations in one batch). */
static int fd_jacobian(Shared *S, const double *r0, double *jac) {
  const int np = S->np;
  const long m = S->m;
  const double h = 1e-2;
  double *th = malloc((size_t)np * (size_t)np * sizeof *th);
  double **rr = calloc((size_t)np, sizeof *rr);
  int *ok = calloc((size_t)np, sizeof *ok), rc = 0;
  if (!th || !rr || !ok) rc = DT_ERR_MEMORY;
  for (int k = 0; !rc && k < np; k++) {
    rr[k] = jac + (size_t)k * (size_t)m;
    for (int b = 0; b < np; b++) th[k * np + b] = dt_fit_to_physical(&S->par[b], S->x0[b] + (b == k ? h : 0));
  }
  if (!rc) S->fn(S->ctx, np, th, rr, ok);
  for (int k = 0; !rc && k < np; k++)
    for (long i = 0; i < m; i++) rr[k][i] = ok[k] ? (rr[k][i] - r0[i]) / h : 0;
  S->nevals += np;
  free(th);
  free(rr);
  free(ok);
  return rc;
}

int dt_profile_run(dtResidualFn fn, void *ctx, long m, int np, const dtFitParam *par, const double *theta,
                   double chi2, const double *jac, const double *r0, const int *which, int nwhich,
                   const dtProfileOptions *o, dtProfileSet *out, dtError *err) {
  double t0 = wall_now(), c0 = cpu_now();
  dtProfileOptions oo = o ? *o : (dtProfileOptions){0};
  memset(out, 0, sizeof *out);
  if (np < 1 || np > 2 * DT_COMBO_MAXP || m < 1)
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "profile: %d parameters (1 to %d)", np,
                        2 * DT_COMBO_MAXP);
  Shared S = {.fn = fn, .ctx = ctx, .m = m, .np = np, .par = par, .chi2_0 = chi2, .o = &oo};
  S.level = oo.level > 0 ? oo.level : LEVEL95;
  double x0[DT_COMBO_MAXP * 2];
  for (int b = 0; b < np; b++) x0[b] = dt_fit_to_internal(&par[b], theta[b]);
  S.x0 = x0;
  double *rbuf = NULL, *jbuf = NULL;
  int nprof = which ? nwhich : np, rc = 0;
  out->np = np;
  out->prof = calloc((size_t)nprof + 1, sizeof *out->prof);
  out->theta_min = malloc((size_t)np * sizeof *out->theta_min);
  S.side = calloc((size_t)(2 * nprof) + 1, sizeof *S.side);
  if (!out->prof || !out->theta_min || !S.side) {
    rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
    goto done;
  }
  if (!r0) {
    if (!(rbuf = malloc((size_t)m * sizeof *rbuf)) || !eval_x(&S, x0, rbuf)) {
      rc = rbuf ? dt_error_set(err, DT_ERR_SOLVER, NULL, 0, 0, NULL, "profile: the optimum fails to evaluate")
                : dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
      goto done;
    }
    S.nevals++;
    S.chi2_0 = sumsq(rbuf, m);
    r0 = rbuf;
  }
  if (!jac) {
    if (!(jbuf = malloc((size_t)m * (size_t)np * sizeof *jbuf)) || fd_jacobian(&S, r0, jbuf)) {
      rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
      goto done;
    }
    jac = jbuf;
  }
  S.r0 = r0;
  S.jac0 = jac;
  S.nside = 2 * nprof;
  for (int k = 0; k < nprof; k++) {
    int a = which ? which[k] : k;
    if (a < 0 || a >= np) {
      rc = dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "profile: no parameter %d", a);
      goto done;
    }
    S.side[2 * (size_t)k] = (Side){.a = a, .s = -1};
    S.side[2 * (size_t)k + 1] = (Side){.a = a, .s = +1};
  }
  /* every walk on its own thread; the simulations share the caller's pool */
  pthread_mutex_init(&S.lock, NULL);
  int nt = oo.nthreads > 0 ? oo.nthreads : S.nside;
  if (nt > S.nside) nt = S.nside;
  if (nt > 32) nt = 32;
  pthread_t th[32];
  int started = 0;
  for (int i = 1; i < nt; i++)
    if (pthread_create(&th[started], NULL, walker, &S) == 0) started++;
  walker(&S);
  for (int i = 0; i < started; i++) pthread_join(th[i], NULL);
  pthread_mutex_destroy(&S.lock);
  /* the best point seen: the optimum or one of the profiles' */
  double cmin = S.chi2_0;
  const double *xmin = x0;
  for (int k = 0; k < S.nside; k++) {
    S.nevals += S.side[k].nevals;
    for (int i = 0; i < S.side[k].npt; i++)
      if (S.side[k].chi2[i] < cmin) {
        cmin = S.side[k].chi2[i];
        xmin = S.side[k].x[i];
      }
  }
  out->chi2_opt = S.chi2_0;
  out->chi2_min = cmin;
  /* better than the optimum by a tenth of the smallest threshold: the fit had not converged
   * there, or a profile walked into another valley */
  double tmin = HUGE_VAL;
  for (int k = 0; k < nprof; k++) {
    int a = S.side[2 * (size_t)k].a;
    tmin = fmin(tmin, S.level * (oo.factor && oo.factor[a] > 0 ? oo.factor[a] : 1.0));
  }
  out->improved = cmin < S.chi2_0 - 0.1 * tmin;
  for (int b = 0; b < np; b++) out->theta_min[b] = dt_fit_to_physical(&par[b], xmin[b]);
  for (int k = 0; k < nprof; k++) {
    dtProfile *p = &out->prof[k];
    int a = S.side[2 * (size_t)k].a;
    p->threshold = S.level * (oo.factor && oo.factor[a] > 0 ? oo.factor[a] : 1.0);
    if (assemble(&S, &S.side[2 * (size_t)k], &S.side[2 * (size_t)k + 1], cmin, p)) {
      rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
      goto done;
    }
    out->nprof++;
  }
  out->nevals = S.nevals;
done:
  free(S.side);
  free(rbuf);
  free(jbuf);
  out->cpu_s = cpu_now() - c0;
  out->wall = wall_now() - t0;
  if (rc) dt_profile_free(out);
  return rc;
}

/* ------------------------------------------------------------ a fit's objective */

void dt_profile_model_fn(void *ctx, int npt, const double *theta, double *const *r, int *ok) {
  const dtProfileModel *pm = ctx;
  const dtRecording *rec = pm->rec;
  dtSimJob *jobs = calloc((size_t)npt, sizeof *jobs);
  double *y = malloc((size_t)npt * (size_t)pm->i1 * (size_t)rec->nch * sizeof *y + 1);
  for (int k = 0; k < npt; k++) ok[k] = 0;
  if (jobs && y) {
    for (int k = 0; k < npt; k++)
      jobs[k] = (dtSimJob){.model = pm->model,
                           .np = pm->np,
                           .par = pm->par,
                           .theta = theta + (size_t)k * (size_t)pm->np,
                           .rec = rec,
                           .nrows = pm->i1,
                           .rtol = pm->rtol,
                           .atol = pm->atol,
                           .yhat = y + (size_t)k * (size_t)pm->i1 * (size_t)rec->nch};
    dt_sim_pool_run(pm->pool, jobs, npt, pm->nthreads > 0 ? pm->nthreads : 2);
    for (int k = 0; k < npt; k++) {
      if (jobs[k].rc) continue;
      dt_fit_chi2(rec, jobs[k].yhat, pm->i0, pm->i1, r[k], NULL);
      ok[k] = 1;
    }
  }
  free(jobs);
  free(y);
}

int dt_fit_profile(const dtModel *model, const dtRecording *rec, int np, const dtFitParam *par,
                   const dtFitResult *res, const dtFitOptions *fo, const dtProfileOptions *po,
                   dtProfileSet *out, dtError *err) {
  long i0 = fo && fo->i0 > 0 ? fo->i0 : 0, i1 = fo && fo->i1 > 0 && fo->i1 <= rec->n ? fo->i1 : rec->n;
  dtProfileModel pm = {.model = model,
                       .rec = rec,
                       .par = par,
                       .np = np,
                       .i0 = i0,
                       .i1 = i1,
                       .rtol = fo ? fo->rtol : 0,
                       .atol = fo ? fo->atol : 0,
                       .pool = fo ? fo->pool : NULL,
                       .nthreads = fo && fo->nthreads > 0 ? fo->nthreads : 2};
  dtProfileOptions o = po ? *po : (dtProfileOptions){0};
  if (!o.factor && res->unc.factor) o.factor = res->unc.factor;
  long m = dt_fit_nres(rec, i1 - i0);
  double *r0 = res->yhat ? malloc((size_t)m * sizeof *r0) : NULL;
  if (r0) dt_fit_chi2(rec, res->yhat, i0, i1, r0, NULL);
  int rc = dt_profile_run(dt_profile_model_fn, &pm, m, np, par, res->theta, res->chi2,
                          res->jac && res->nobs == m ? res->jac : NULL, r0, NULL, 0, &o, out, err);
  free(r0);
  return rc;
}
