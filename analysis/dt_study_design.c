/* dtsim: a study's design: uniform numbers per sample from the seed (Monte
 * Carlo, Latin hypercube, Sobol sequence; Saltelli's A, B, AB_i rows) and
 * their parameter values (inverse CDFs, spacing-error patterns). */
#include "dt_study.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_cdf.h>
#include <gsl/gsl_qrng.h>
#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>

/* splitmix64 over the words: independent seeds for (seed, a, b, c). */
unsigned long dt_study_stream(unsigned long seed, unsigned long a, unsigned long b, unsigned long c) {
  unsigned long long z = (unsigned long long)seed * 0x9E3779B97F4A7C15ULL;
  const unsigned long long w[3] = {a, b, c};
  for (int i = 0; i < 3; i++) {
    z += 0x9E3779B97F4A7C15ULL + w[i];
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    z ^= z >> 31;
  }
  return (unsigned long)(z & 0xFFFFFFFFUL); /* gsl_rng_mt19937 takes 32 bits */
}

static double clamp01(double u) { return fmin(fmax(u, 1e-12), 1 - 1e-12); }

enum { STREAM_ROW = 1, STREAM_LHS_PERM, STREAM_PATTERN };

int dt_design_matrix(int sampling, long n, int d, unsigned long seed, double *U, dtError *err) {
  if (sampling == DT_SAMPLING_SOBOL) {
    if (d > 40)
      return dt_error_set(
          err, DT_ERR_INPUT, NULL, 0, 0, NULL,
          "sampling sobol: %d dimensions, GSL's Sobol sequence has at most 40 (use latin_hypercube)", d);
    gsl_qrng *q = gsl_qrng_alloc(gsl_qrng_sobol, (unsigned)d);
    if (!q) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
    double x[40]; /* GSL's sequence starts at (0.5, ...), not at the origin */
    for (long i = 0; i < n; i++) {
      gsl_qrng_get(q, x);
      for (int k = 0; k < d; k++) U[i * d + k] = clamp01(x[k]);
    }
    gsl_qrng_free(q);
    return 0;
  }
  gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
  if (!r) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  /* every row from its own stream: row i is the same whatever n */
  for (long i = 0; i < n; i++) {
    gsl_rng_set(r, dt_study_stream(seed, STREAM_ROW, (unsigned long)i, 0));
    for (int k = 0; k < d; k++) U[i * d + k] = clamp01(gsl_rng_uniform_pos(r));
  }
  if (sampling == DT_SAMPLING_LHS) {
    size_t *perm = malloc((size_t)n * sizeof *perm);
    if (!perm) {
      gsl_rng_free(r);
      return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
    }
    /* one stratum of 1/n per sample and dimension, in a random order */
    for (int k = 0; k < d; k++) {
      gsl_rng_set(r, dt_study_stream(seed, STREAM_LHS_PERM, (unsigned long)k, 0));
      for (long i = 0; i < n; i++) perm[i] = (size_t)i;
      gsl_ran_shuffle(r, perm, (size_t)n, sizeof *perm);
      for (long i = 0; i < n; i++) U[i * d + k] = clamp01(((double)perm[i] + U[i * d + k]) / (double)n);
    }
    free(perm);
  }
  gsl_rng_free(r);
  return 0;
}

int dt_study_design(dtStudy *s, dtError *err) {
  free(s->U);
  s->U = malloc((size_t)s->nbase * (size_t)s->ndim * sizeof *s->U);
  if (!s->U) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  return dt_design_matrix(s->sampling, s->nbase, s->ndim, s->seed, s->U, err);
}

double dt_study_quantile(const dtStudyParam *p, double u) {
  switch (p->dist) {
    case DT_DIST_UNIFORM: return p->lo + u * (p->hi - p->lo);
    case DT_DIST_NORMAL: return p->mean + gsl_cdf_gaussian_Pinv(u, p->sd);
    case DT_DIST_TRUNCNORM: {
      double za = (p->lo - p->mean) / p->sd, zb = (p->hi - p->mean) / p->sd, x;
      if (za > 0) { /* [lo, hi] above the mean: upper tail probabilities keep their digits */
        double a = gsl_cdf_ugaussian_Q(za), b = gsl_cdf_ugaussian_Q(zb);
        x = p->mean + p->sd * gsl_cdf_ugaussian_Qinv(a - u * (a - b));
      } else {
        double a = gsl_cdf_ugaussian_P(za), b = gsl_cdf_ugaussian_P(zb);
        x = p->mean + p->sd * gsl_cdf_ugaussian_Pinv(a + u * (b - a));
      }
      return fmin(fmax(x, p->lo), p->hi);
    }
    case DT_DIST_GRID:
    case DT_DIST_LIST: {
      long k = (long)floor(u * p->nval);
      if (k >= p->nval) k = p->nval - 1;
      return p->val[k < 0 ? 0 : k];
    }
    default: return NAN;
  }
}

double dt_study_truncnorm_mass(const dtStudyParam *p) {
  double za = (p->lo - p->mean) / p->sd, zb = (p->hi - p->mean) / p->sd;
  return za > 0 ? gsl_cdf_ugaussian_Q(za) - gsl_cdf_ugaussian_Q(zb)
                : gsl_cdf_ugaussian_P(zb) - gsl_cdf_ugaussian_P(za);
}

/* Which design column factor f reads in row i: A (its own) or B (Saltelli). */
static int from_b(const dtStudy *s, long i, int f) {
  if (!s->saltelli) return 0;
  long k = i % (s->nfactor + 2);
  return k == 1 || k == 2 + f;
}

void dt_study_inputs(const dtStudy *s, long i, double *theta) {
  long j = s->saltelli ? i / (s->nfactor + 2) : i;
  const double *u = s->U + (size_t)j * (size_t)s->ndim;
  for (int p = 0; p < s->np; p++)
    theta[p] = dt_study_quantile(&s->par[p], u[from_b(s, i, p) ? s->nfactor + p : p]);
  int k = s->np;
  gsl_rng *r = s->npat ? gsl_rng_alloc(gsl_rng_mt19937) : NULL;
  if (s->npat && !r) {
    for (; k < s->nin; k++) theta[k] = NAN; /* out of memory: the sample fails */
    return;
  }
  for (int q = 0; q < s->npat; q++) {
    const dtStudyPattern *pt = &s->pat[q];
    int f = s->np + q, b = from_b(s, i, f);
    /* the pattern of (design row j, factor f, A or B): its own stream */
    gsl_rng_set(r, dt_study_stream(s->seed, STREAM_PATTERN, (unsigned long)j,
                                   2UL * (unsigned long)f + (unsigned long)b));
    double mn = INFINITY;
    for (int t = 0; t < pt->teeth; t++) {
      double e =
          pt->uniform ? gsl_ran_flat(r, -pt->width, pt->width) : gsl_ran_gaussian_ziggurat(r, pt->width);
      theta[k + t] = e;
      mn = fmin(mn, e);
    }
    for (int t = 0; t < pt->teeth; t++) theta[k + t] -= mn; /* relative to the first tooth to engage */
    k += pt->teeth;
  }
  if (r) gsl_rng_free(r);
}
