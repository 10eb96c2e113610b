/* dtsim: a study's summary: statistics and pass rates per metric, Spearman
 * rank correlations with every factor, Sobol first-order and total indices
 * (Saltelli 2010's first-order estimator on centred values, Jansen's total) with bootstrap
 * percentile intervals. */
#include "dt_study.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_rng.h>

#include "dt_rainflow.h"

/* s1, st of every factor from the groups g[0..ng) (indices of base rows). */
static void sobol_once(const double *f, int d, const long *g, long ng, double *s1, double *st) {
  double sum = 0, sum2 = 0;
  for (long a = 0; a < ng; a++) {
    const double *r = f + (size_t)g[a] * (size_t)(d + 2);
    sum += r[0] + r[1];
    sum2 += r[0] * r[0] + r[1] * r[1];
  }
  double n2 = 2.0 * (double)ng, mean = sum / n2, V = sum2 / n2 - mean * mean;
  for (int i = 0; i < d; i++) {
    double a1 = 0, at = 0;
    for (long a = 0; a < ng; a++) {
      const double *r = f + (size_t)g[a] * (size_t)(d + 2);
      /* f_B centred: the same expectation, far less variance when the
       * metric's mean is large against its spread (a peak torque) */
      a1 += (r[1] - mean) * (r[2 + i] - r[0]);
      at += (r[0] - r[2 + i]) * (r[0] - r[2 + i]);
    }
    s1[i] = V > 0 ? a1 / (double)ng / V : NAN;
    st[i] = V > 0 ? at / (2.0 * (double)ng) / V : NAN;
  }
}

long dt_sobol_indices(const double *f, long nbase, int d, int nboot, unsigned long seed, dtSensIndex *ix) {
  long *g = malloc((size_t)(nbase ? nbase : 1) * sizeof *g), ng = 0;
  long *bg = malloc((size_t)(nbase ? nbase : 1) * sizeof *bg);
  double *s1 = malloc((size_t)d * sizeof *s1), *st = malloc((size_t)d * sizeof *st);
  double *b1 = malloc((size_t)d * (size_t)(nboot + 1) * sizeof *b1);
  double *bt = malloc((size_t)d * (size_t)(nboot + 1) * sizeof *bt);
  gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
  for (int i = 0; i < d; i++)
    ix[i].s1 = ix[i].st = ix[i].s1_lo = ix[i].s1_hi = ix[i].st_lo = ix[i].st_hi = NAN;
  if (!g || !bg || !s1 || !st || !b1 || !bt || !r) goto done;
  /* a group with a failed row is dropped whole */
  for (long j = 0; j < nbase; j++) {
    int ok = 1;
    for (int k = 0; k < d + 2; k++) ok &= isfinite(f[(size_t)j * (size_t)(d + 2) + (size_t)k]);
    if (ok) g[ng++] = j;
  }
  if (ng < 2) goto done;
  sobol_once(f, d, g, ng, s1, st);
  for (int i = 0; i < d; i++) ix[i].s1 = s1[i], ix[i].st = st[i];
  if (nboot < 2) goto done;
  gsl_rng_set(r, dt_study_stream(seed, 0xB007, 0, 0));
  for (int b = 0; b < nboot; b++) {
    for (long a = 0; a < ng; a++) bg[a] = g[gsl_rng_uniform_int(r, (unsigned long)ng)];
    sobol_once(f, d, bg, ng, s1, st);
    for (int i = 0; i < d; i++)
      b1[(size_t)i * (size_t)nboot + (size_t)b] = s1[i], bt[(size_t)i * (size_t)nboot + (size_t)b] = st[i];
  }
  for (int i = 0; i < d; i++) {
    double *x1 = b1 + (size_t)i * (size_t)nboot, *xt = bt + (size_t)i * (size_t)nboot;
    ix[i].s1_lo = dt_quantile(x1, nboot, 0.025);
    ix[i].s1_hi = dt_quantile(x1, nboot, 0.975);
    ix[i].st_lo = dt_quantile(xt, nboot, 0.025);
    ix[i].st_hi = dt_quantile(xt, nboot, 0.975);
  }
done:
  if (r) gsl_rng_free(r);
  free(g);
  free(bg);
  free(s1);
  free(st);
  free(b1);
  free(bt);
  return ng;
}

double dt_study_factor_value(const dtStudy *s, const double *row, int f) {
  if (f < s->np) return row[f];
  int k = s->np;
  for (int q = 0; q < f - s->np; q++) k += s->pat[q].teeth;
  double mx = -INFINITY;
  for (int t = 0; t < s->pat[f - s->np].teeth; t++) mx = fmax(mx, row[k + t]);
  return mx;
}

static void metric_stats(const dtStudy *s, const dtStudyRows *rows, int m, int vcol, dtStudyStat *st,
                         double *buf) {
  const dtCheck *k = &s->ck.ck[s->ck.res[m].check];
  snprintf(st->name, sizeof st->name, "%s[%s]", k->name, s->ck.lc[s->ck.res[m].lcase].name);
  st->is_check = k->sense != DT_CK_NOLIMIT;
  st->limit = k->limit;
  st->sense = k->sense;
  long n = 0;
  double sum = 0, sum2 = 0;
  st->min = INFINITY;
  st->max = -INFINITY;
  for (long i = 0; i < rows->n; i++) {
    if (rows->status[i] < 0) continue;
    const double *row = rows->v + (size_t)i * (size_t)s->ncol;
    double x = row[s->nin + m];
    if (st->is_check) {
      double p = row[vcol];
      st->npass += p == 1;
      st->nfail += p == 0;
      st->nerror += !isfinite(p);
    }
    if (rows->status[i] != 0 || !isfinite(x)) continue;
    buf[n++] = x;
    sum += x;
    sum2 += x * x;
    st->min = fmin(st->min, x);
    st->max = fmax(st->max, x);
  }
  st->n = n;
  st->mean = n ? sum / (double)n : NAN;
  st->sd = n > 1 ? sqrt(fmax(0, (sum2 - sum * sum / (double)n) / (double)(n - 1))) : NAN;
  st->p5 = dt_quantile(buf, n, 0.05);
  st->p50 = dt_quantile(buf, n, 0.50);
  st->p95 = dt_quantile(buf, n, 0.95);
  st->p99 = dt_quantile(buf, n, 0.99);
  if (!n) st->min = st->max = NAN;
}

int dt_study_summarize(const dtStudy *s, const dtStudyRows *rows, dtStudySummary *sum, dtError *err) {
  memset(sum, 0, sizeof *sum);
  int nm = s->ck.nres, nf = s->nfactor;
  sum->nmetric = nm;
  sum->nfactor = nf;
  sum->saltelli = s->saltelli;
  sum->st = calloc((size_t)nm + 1, sizeof *sum->st);
  sum->factor = calloc((size_t)nf + 1, sizeof *sum->factor);
  sum->ix = calloc((size_t)nm * (size_t)nf + 1, sizeof *sum->ix);
  double *x = malloc(((size_t)rows->n + 1) * sizeof *x), *y = malloc(((size_t)rows->n + 1) * sizeof *y);
  double *f = calloc((size_t)rows->n + 1, sizeof *f);
  int rc = 0;
  if (!sum->st || !sum->factor || !sum->ix || !x || !y || !f) {
    rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
    goto done;
  }
  for (int q = 0; q < nf; q++) {
    char b[300];
    if (q < s->np)
      snprintf(b, sizeof b, "%s", s->par[q].path);
    else
      snprintf(b, sizeof b, "%s.spacing_errors", s->pat[q - s->np].elem);
    if (!(sum->factor[q] = strdup(b))) {
      rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
      goto done;
    }
  }
  for (long i = 0; i < rows->n; i++) {
    sum->nrow += rows->status[i] >= 0;
    sum->nok += rows->status[i] == 0;
    sum->nfailed += rows->status[i] == 1;
  }
  int vcol = s->nin + nm;
  for (int m = 0; m < nm; m++) {
    int limited = s->ck.ck[s->ck.res[m].check].sense != DT_CK_NOLIMIT;
    metric_stats(s, rows, m, vcol, &sum->st[m], x);
    vcol += limited;
    for (int q = 0; q < nf; q++) {
      /* Spearman over the independent rows (Saltelli: A and B) */
      long n = 0;
      for (long i = 0; i < rows->n; i++) {
        if (rows->status[i] != 0) continue;
        if (s->saltelli && i % (nf + 2) > 1) continue;
        const double *row = rows->v + (size_t)i * (size_t)s->ncol;
        if (!isfinite(row[s->nin + m])) continue;
        x[n] = dt_study_factor_value(s, row, q);
        y[n++] = row[s->nin + m];
      }
      sum->ix[(size_t)m * (size_t)nf + (size_t)q].rho = dt_spearman(x, y, n);
    }
    if (!s->saltelli) {
      for (int q = 0; q < nf; q++) {
        dtSensIndex *ix = &sum->ix[(size_t)m * (size_t)nf + (size_t)q];
        ix->s1 = ix->st = ix->s1_lo = ix->s1_hi = ix->st_lo = ix->st_hi = NAN;
      }
      continue;
    }
    for (long i = 0; i < rows->n; i++)
      f[i] = rows->status[i] == 0 ? rows->v[(size_t)i * (size_t)s->ncol + (size_t)(s->nin + m)] : NAN;
    dtSensIndex *tmp = calloc((size_t)nf, sizeof *tmp);
    if (!tmp) {
      rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
      goto done;
    }
    /* the base groups the rows hold (all of them unless the study was cut short) */
    long nb = rows->n / (nf + 2) < s->nbase ? rows->n / (nf + 2) : s->nbase;
    sum->nbase_used =
        dt_sobol_indices(f, nb, nf, s->nboot, dt_study_stream(s->seed, 0x5E45, (unsigned long)m, 0), tmp);
    for (int q = 0; q < nf; q++) {
      dtSensIndex *ix = &sum->ix[(size_t)m * (size_t)nf + (size_t)q];
      double rho = ix->rho;
      *ix = tmp[q];
      ix->rho = rho;
    }
    free(tmp);
  }
done:
  free(x);
  free(y);
  free(f);
  return rc;
}

void dt_study_summary_free(dtStudySummary *sum) {
  if (!sum) return;
  for (int q = 0; sum->factor && q < sum->nfactor; q++) free(sum->factor[q]);
  free(sum->factor);
  free(sum->st);
  free(sum->ix);
  memset(sum, 0, sizeof *sum);
}
