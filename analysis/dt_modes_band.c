/* dtsim: the banded path of the modes (see dt_lin_internal.h): reverse
 * Cuthill-McKee order of the K + M pattern, LAPACKE dsbgvx for every
 * frequency and shifted inverse iteration on the band LU for the lowest
 * shapes (no n x n matrix), and the damping estimates both paths share. */
#include <lapacke.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dt_lin_internal.h"
#include "dt_linear.h"

static int oom(dtError *err) { return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory"); }

void dt_modes_mark_rigid(dtModes *md, const double *lam, int n) {
  double lmax = 0;
  for (int k = 0; k < n; k++)
    if (fabs(lam[k]) > lmax) lmax = fabs(lam[k]);
  for (int k = 0; k < n; k++) md->rigid[k] = lam[k] <= 1e-10 * lmax || lmax == 0;
}

void dt_modes_modal_estimate(dtModes *md, int k, double lam, double num, double den) {
  double om = sqrt(lam);
  md->zeta[k] = den > 0 ? num / (2 * om * den) : NAN;
  md->dfreq_hz[k] = md->zeta[k] < 1 ? om * sqrt(1 - md->zeta[k] * md->zeta[k]) / (2 * M_PI) : NAN;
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

typedef struct Band {
  int kd, ld;
  int *perm, *inv;
  double *AB, *BB; /* column-major upper band of K and M (RCM order), kept */
} Band;

#define SYMB(B_, A_, i_, j_)                                                       \
  ((i_) <= (j_) ? (A_)[(size_t)((B_)->kd + (i_) - (j_)) + (size_t)(j_) * (B_)->ld] \
                : (A_)[(size_t)((B_)->kd + (j_) - (i_)) + (size_t)(i_) * (B_)->ld])

/* RCM order of the K + M pattern and the upper bands AB (K), BB (M). */
static int band_build(dtModesWork *W, Band *B) {
  int n = W->n, *Ap = NULL, *Ai = NULL, rc = -1;
  double *Ax = NULL;
  dtTrip ta = {0};
  for (int k = 0; k < W->tk.n; k++)
    if (dt_trip_add(&ta, W->tk.r[k], W->tk.c[k], 1.0)) goto out;
  for (int k = 0; k < W->tm.n; k++)
    if (dt_trip_add(&ta, W->tm.r[k], W->tm.c[k], 1.0)) goto out;
  B->perm = malloc((size_t)n * sizeof *B->perm);
  B->inv = malloc((size_t)n * sizeof *B->inv);
  if (!B->perm || !B->inv || dt_csc_build(&ta, n, &Ap, &Ai, &Ax) || rcm(n, Ap, Ai, B->perm)) goto out;
  for (int k = 0; k < n; k++) B->inv[B->perm[k]] = k;
  B->kd = 0;
  for (int j = 0; j < n; j++)
    for (int k = Ap[j]; k < Ap[j + 1]; k++) {
      int d = abs(B->inv[Ai[k]] - B->inv[j]);
      if (d > B->kd) B->kd = d;
    }
  B->ld = B->kd + 1;
  B->AB = calloc((size_t)B->ld * n, sizeof *B->AB);
  B->BB = calloc((size_t)B->ld * n, sizeof *B->BB);
  if (!B->AB || !B->BB) goto out;
  const dtTrip *src[2] = {&W->tk, &W->tm};
  double *dst[2] = {B->AB, B->BB};
  for (int s = 0; s < 2; s++)
    for (int k = 0; k < src[s]->n; k++) {
      int i = B->inv[src[s]->r[k]], j = B->inv[src[s]->c[k]];
      double v = src[s]->v[k];
      if (i <= j)
        dst[s][(size_t)(B->kd + i - j) + (size_t)j * B->ld] += i == j ? v : 0.5 * v;
      else
        dst[s][(size_t)(B->kd + j - i) + (size_t)i * B->ld] += 0.5 * v;
    }
  rc = 0;
out:
  dt_trip_free(&ta);
  free(Ap);
  free(Ai);
  free(Ax);
  return rc;
}

/* y <- y - (f' M y) f, or y M-normalised when f is NULL. */
static void band_morth(const Band *B, int n, const double *f, double *y) {
  double mn = 0;
  for (int i = 0; i < n; i++) {
    double acc = 0;
    for (int j = i - B->kd < 0 ? 0 : i - B->kd; j <= i + B->kd && j < n; j++)
      acc += SYMB(B, B->BB, i, j) * y[j];
    mn += (f ? f[i] : y[i]) * acc;
  }
  if (f) {
    for (int i = 0; i < n; i++) y[i] -= mn * f[i];
  } else {
    double sc = mn > 0 ? 1.0 / sqrt(mn) : 1.0;
    for (int i = 0; i < n; i++) y[i] *= sc;
  }
}

/* The lowest nshape vectors by shifted inverse iteration on the band pencil
 * (banded LU, M-orthogonalised): O(n kd^2) each, where the eigenvector
 * option of dsbgvx would form an n x n matrix.  LAPACK info (0 ok). */
static int band_vectors(dtModesWork *W, const Band *B, double *vec) {
  int n = W->n, kd = B->kd, info = 0, ldg = 3 * kd + 1;
  double lmx = 0;
  for (int k = 0; k < n; k++)
    if (fabs(W->lam[k]) > lmx) lmx = fabs(W->lam[k]);
  double *G = malloc((size_t)ldg * n * sizeof *G), *xv = malloc((size_t)n * sizeof *xv);
  double *bv = malloc((size_t)n * sizeof *bv);
  lapack_int *ipv = malloc((size_t)n * sizeof *ipv);
  if (!G || !xv || !bv || !ipv) {
    info = -1000;
    goto out;
  }
  for (int k = 0; k < W->nshape && info == 0; k++) {
    double sig = W->lam[k] - 1e-9 * (fabs(W->lam[k]) + 1e-6 * lmx) - 1e-12 * lmx;
    memset(G, 0, (size_t)ldg * n * sizeof *G);
    for (int j = 0; j < n; j++)
      for (int i = j - kd < 0 ? 0 : j - kd; i <= j + kd && i < n; i++)
        G[(size_t)(2 * kd + i - j) + (size_t)j * ldg] = SYMB(B, B->AB, i, j) - sig * SYMB(B, B->BB, i, j);
    info = LAPACKE_dgbtrf(LAPACK_COL_MAJOR, n, n, kd, kd, G, ldg, ipv);
    if (info > 0) info = 0; /* an exactly singular pivot: the solve still gives the direction */
    for (int i = 0; i < n; i++) xv[i] = 1.0 + 0.3 * sin(1.7 * i + 0.9 * k);
    for (int itr = 0; itr < 4 && info == 0; itr++) {
      for (int i = 0; i < n; i++) {
        double acc = 0;
        for (int j = i - kd < 0 ? 0 : i - kd; j <= i + kd && j < n; j++) acc += SYMB(B, B->BB, i, j) * xv[j];
        bv[i] = acc;
      }
      info = LAPACKE_dgbtrs(LAPACK_COL_MAJOR, 'N', n, kd, kd, 1, G, ldg, ipv, bv, n);
      /* M-orthogonal to the vectors found so far, M-normalised */
      for (int q = 0; q < k; q++) band_morth(B, n, vec + (size_t)q * n, bv);
      band_morth(B, n, NULL, bv);
      memcpy(xv, bv, (size_t)n * sizeof *xv);
    }
    memcpy(vec + (size_t)k * n, xv, (size_t)n * sizeof *xv);
  }
out:
  free(G);
  free(xv);
  free(bv);
  free(ipv);
  return info;
}

int dt_modes_banded(dtModesWork *W, dtError *err) {
  const dtModel *m = W->m;
  dtModes *md = W->md;
  int n = W->n, rc = 0;
  Band B = {0};
  double *vec = NULL, *Mdiag = NULL;
  lapack_int *ifail = NULL, mfound = 0;
  if (band_build(W, &B)) goto oom;
  /* the mass must be positive definite here */
  Mdiag = calloc((size_t)n + 1, sizeof *Mdiag);
  if (!Mdiag) goto oom;
  for (int k = 0; k < W->tm.n; k++)
    if (W->tm.r[k] == W->tm.c[k]) Mdiag[W->tm.r[k]] += W->tm.v[k];
  for (int j = 0; j < n; j++)
    if (!(Mdiag[j] > 0)) {
      rc = dt_error_set(err, DT_ERR_INPUT, m->file, 0, 0, NULL,
                        "modes: massless inertias (J = 0) need the dense solver (%d coordinates > %d)", n,
                        W->dense_limit);
      goto out;
    }
  double *AB = malloc((size_t)B.ld * n * sizeof *AB), *BB = malloc((size_t)B.ld * n * sizeof *BB);
  ifail = calloc((size_t)n + 1, sizeof *ifail);
  vec = calloc((size_t)n * W->nshape + 1, sizeof *vec);
  if (!AB || !BB || !ifail || !vec) {
    free(AB);
    free(BB);
    goto oom;
  }
  memcpy(AB, B.AB, (size_t)B.ld * n * sizeof *AB); /* dsbgvx destroys its copies */
  memcpy(BB, B.BB, (size_t)B.ld * n * sizeof *BB);
  int info = LAPACKE_dsbgvx(LAPACK_COL_MAJOR, 'N', 'A', 'U', n, B.kd, B.kd, AB, B.ld, BB, B.ld, NULL, n, 0, 0,
                            0, 0, 0.0, &mfound, W->lam, NULL, n, ifail);
  free(AB);
  free(BB);
  if (info == 0 && W->nshape > 0) info = band_vectors(W, &B, vec);
  if (info == -1000) goto oom;
  if (info != 0) {
    rc =
        dt_error_set(err, DT_ERR_SOLVER, m->file, 0, 0, NULL, "modes: LAPACKE_dsbgvx failed (info %d)", info);
    goto out;
  }
  for (int k = 0; k < W->nshape; k++)
    for (int i = 0; i < n; i++) W->phi[(size_t)k * n + B.perm[i]] = vec[(size_t)k * n + i];
  snprintf(md->method, sizeof md->method, "banded dsbgvx (bandwidth %d after RCM)", B.kd);
  dt_modes_mark_rigid(md, W->lam, n);
  /* modal damping estimate for the shaped modes */
  for (int k = 0; k < n; k++) {
    md->zeta[k] = md->dfreq_hz[k] = NAN;
    if (k >= W->nshape || md->rigid[k]) continue;
    const double *f = W->phi + (size_t)k * n;
    double num = 0, den = 0;
    for (int q = 0; q < W->tc.n; q++) num += f[W->tc.r[q]] * W->tc.v[q] * f[W->tc.c[q]];
    for (int q = 0; q < W->tm.n; q++) den += f[W->tm.r[q]] * W->tm.v[q] * f[W->tm.c[q]];
    dt_modes_modal_estimate(md, k, W->lam[k], num, den);
  }
  snprintf(md->damped_method, sizeof md->damped_method,
           "modal estimate phi'C phi / (2 w phi'M phi), lowest %d modes", W->nshape);
  goto out;
oom:
  rc = oom(err);
out:
  free(B.perm);
  free(B.inv);
  free(B.AB);
  free(B.BB);
  free(vec);
  free(Mdiag);
  free(ifail);
  return rc;
}
#undef SYMB
