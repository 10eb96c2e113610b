/* dtsim: a study's summary as text and as JSON (see dt_study.h). */
#include "dt_study.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cjson/cJSON.h>

#include "../core/dt_file_write.h"

static const char *sampling_name(int s) {
  return s == DT_SAMPLING_LHS ? "latin_hypercube" : s == DT_SAMPLING_SOBOL ? "sobol" : "monte_carlo";
}

static void g(char *b, size_t n, double v) {
  if (isfinite(v))
    snprintf(b, n, "%.4g", v);
  else
    snprintf(b, n, "-");
}

static double pass_rate(const dtStudyStat *st) {
  long n = st->npass + st->nfail + st->nerror;
  return n ? (double)st->npass / (double)n : NAN;
}

void dt_study_print(const dtStudy *s, const dtStudySummary *sum, FILE *f) {
  fprintf(f, "study %s on %s: %ld samples%s, %ld rows run, %ld ok, %ld failed; %s, seed %lu\n", s->file,
          s->model, s->nbase, s->saltelli ? " (Saltelli)" : "", sum->nrow, sum->nok, sum->nfailed,
          sampling_name(s->sampling), s->seed);
  fprintf(f, "%-32s %6s %11s %11s %11s %11s %11s %11s %9s\n", "metric", "n", "mean", "sd", "P5", "P50", "P95",
          "P99", "pass");
  for (int m = 0; m < sum->nmetric; m++) {
    const dtStudyStat *st = &sum->st[m];
    char c[8][24];
    g(c[0], 24, st->mean), g(c[1], 24, st->sd), g(c[2], 24, st->p5), g(c[3], 24, st->p50);
    g(c[4], 24, st->p95), g(c[5], 24, st->p99);
    if (st->is_check)
      snprintf(c[6], 24, "%.1f%%", 100 * pass_rate(st));
    else
      snprintf(c[6], 24, "-");
    fprintf(f, "%-32s %6ld %11s %11s %11s %11s %11s %11s %9s\n", st->name, st->n, c[0], c[1], c[2], c[3],
            c[4], c[5], c[6]);
  }
  fprintf(f, "\nsensitivity: Spearman rank correlation%s\n",
          sum->saltelli ? "; Sobol first-order S1 and total ST with 95 % bootstrap intervals" : "");
  fprintf(f, "%-32s %-36s %7s", "metric", "factor", "rho");
  if (sum->saltelli) fprintf(f, " %10s %-23s %10s %s", "S1", "[95% CI]", "ST", "[95% CI]");
  fputc('\n', f);
  for (int m = 0; m < sum->nmetric; m++) {
    int top = -1;
    for (int q = 0; q < sum->nfactor; q++) {
      const dtSensIndex *ix = &sum->ix[(size_t)m * (size_t)sum->nfactor + (size_t)q];
      char r[24], a[3][24], b[3][24];
      g(r, 24, ix->rho);
      fprintf(f, "%-32s %-36s %7s", sum->st[m].name, sum->factor[q], r);
      if (sum->saltelli) {
        char s1[80], st[80];
        g(a[0], 24, ix->s1), g(a[1], 24, ix->s1_lo), g(a[2], 24, ix->s1_hi);
        g(b[0], 24, ix->st), g(b[1], 24, ix->st_lo), g(b[2], 24, ix->st_hi);
        snprintf(s1, sizeof s1, "[%s, %s]", a[1], a[2]);
        snprintf(st, sizeof st, "[%s, %s]", b[1], b[2]);
        fprintf(f, " %10s %-23s %10s %s", a[0], s1, b[0], st);
        if (isfinite(ix->s1) &&
            (top < 0 || ix->s1 > sum->ix[(size_t)m * (size_t)sum->nfactor + (size_t)top].s1))
          top = q;
      }
      fputc('\n', f);
    }
    if (top >= 0)
      fprintf(f, "  -> %s explains %.0f %% of the variance of %s (first-order index)\n", sum->factor[top],
              100 * fmin(1, fmax(0, sum->ix[(size_t)m * (size_t)sum->nfactor + (size_t)top].s1)),
              sum->st[m].name);
  }
}

static cJSON *num(double v) { return isfinite(v) ? cJSON_CreateNumber(v) : cJSON_CreateNull(); }

static cJSON *ci(double lo, double hi) {
  cJSON *a = cJSON_CreateArray();
  cJSON_AddItemToArray(a, num(lo));
  cJSON_AddItemToArray(a, num(hi));
  return a;
}

typedef struct {
  const dtStudy *s;
  const dtStudySummary *sum;
} Ctx;

static int json_fn(FILE *f, const void *ctx) {
  const dtStudy *s = ((const Ctx *)ctx)->s;
  const dtStudySummary *sum = ((const Ctx *)ctx)->sum;
  cJSON *root = cJSON_CreateObject(), *ms = cJSON_CreateArray(), *fs = cJSON_CreateArray(),
        *sens = cJSON_CreateArray();
  cJSON_AddStringToObject(root, "study", s->file);
  cJSON_AddStringToObject(root, "model", s->model);
  cJSON_AddNumberToObject(root, "samples", (double)s->nbase);
  cJSON_AddNumberToObject(root, "rows", (double)s->nrow);
  cJSON_AddNumberToObject(root, "run", (double)sum->nrow);
  cJSON_AddNumberToObject(root, "ok", (double)sum->nok);
  cJSON_AddNumberToObject(root, "failed", (double)sum->nfailed);
  cJSON_AddStringToObject(root, "sampling", sampling_name(s->sampling));
  cJSON_AddNumberToObject(root, "seed", (double)s->seed);
  cJSON_AddBoolToObject(root, "saltelli", s->saltelli);
  for (int m = 0; m < sum->nmetric; m++) {
    const dtStudyStat *st = &sum->st[m];
    cJSON *o = cJSON_CreateObject();
    cJSON_AddStringToObject(o, "name", st->name);
    cJSON_AddNumberToObject(o, "n", (double)st->n);
    cJSON_AddItemToObject(o, "mean", num(st->mean));
    cJSON_AddItemToObject(o, "sd", num(st->sd));
    cJSON_AddItemToObject(o, "min", num(st->min));
    cJSON_AddItemToObject(o, "max", num(st->max));
    cJSON_AddItemToObject(o, "p5", num(st->p5));
    cJSON_AddItemToObject(o, "p50", num(st->p50));
    cJSON_AddItemToObject(o, "p95", num(st->p95));
    cJSON_AddItemToObject(o, "p99", num(st->p99));
    cJSON_AddBoolToObject(o, "check", st->is_check);
    if (st->is_check) {
      cJSON_AddItemToObject(o, "limit", num(st->limit));
      cJSON_AddStringToObject(o, "sense", st->sense == DT_CK_BELOW ? "below" : "above");
      cJSON_AddNumberToObject(o, "pass", (double)st->npass);
      cJSON_AddNumberToObject(o, "fail", (double)st->nfail);
      cJSON_AddNumberToObject(o, "error", (double)st->nerror);
      cJSON_AddItemToObject(o, "pass_rate", num(pass_rate(st)));
    }
    cJSON_AddItemToArray(ms, o);
  }
  for (int q = 0; q < sum->nfactor; q++) cJSON_AddItemToArray(fs, cJSON_CreateString(sum->factor[q]));
  for (int m = 0; m < sum->nmetric; m++)
    for (int q = 0; q < sum->nfactor; q++) {
      const dtSensIndex *ix = &sum->ix[(size_t)m * (size_t)sum->nfactor + (size_t)q];
      cJSON *o = cJSON_CreateObject();
      cJSON_AddStringToObject(o, "metric", sum->st[m].name);
      cJSON_AddStringToObject(o, "factor", sum->factor[q]);
      cJSON_AddItemToObject(o, "spearman", num(ix->rho));
      if (sum->saltelli) {
        cJSON_AddItemToObject(o, "S1", num(ix->s1));
        cJSON_AddItemToObject(o, "S1_ci", ci(ix->s1_lo, ix->s1_hi));
        cJSON_AddItemToObject(o, "ST", num(ix->st));
        cJSON_AddItemToObject(o, "ST_ci", ci(ix->st_lo, ix->st_hi));
      }
      cJSON_AddItemToArray(sens, o);
    }
  cJSON_AddItemToObject(root, "metrics", ms);
  cJSON_AddItemToObject(root, "factors", fs);
  cJSON_AddItemToObject(root, "sensitivity", sens);
  char *txt = cJSON_Print(root);
  cJSON_Delete(root);
  if (!txt) return -1;
  int bad = fputs(txt, f) < 0 || fputc('\n', f) == EOF;
  cJSON_free(txt);
  return bad;
}

int dt_study_write_json(const dtStudy *s, const dtStudySummary *sum, const char *path, dtError *err) {
  Ctx c = {s, sum};
  return dt_file_write(path, json_fn, &c, err);
}
