/* dtsim: recordings read and aligned with a model's sensors, their noise
 * levels (see dt_recording.h). */
#include "dt_recording.h"

#include <errno.h>
#include <limits.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "../core/dt_csv.h"
#include "dt_residual.h"

static char *xstrdup(const char *s) { return s ? strdup(s) : NULL; }

/* ================================================================ recordings */

/* Column names that table signals of the model read (inputs, not outputs). */
static void table_columns(const dtNode *n, const char **list, int *nl, int cap) {
  if (!n) return;
  if (n->kind == DT_NODE_MAP) {
    const dtNode *t = dt_node_get(n, "table"), *c = dt_node_get(n, "column");
    if (t && c && c->kind == DT_NODE_SCALAR && *nl < cap) list[(*nl)++] = c->str;
    for (size_t i = 0; i < n->n; i++) table_columns(n->items[i], list, nl, cap);
  } else if (n->kind == DT_NODE_SEQ) {
    for (size_t i = 0; i < n->n; i++) table_columns(n->items[i], list, nl, cap);
  }
}

void dt_recording_free(dtRecording *r) {
  if (!r) return;
  free(r->path);
  free(r->t);
  for (int c = 0; c < r->nch; c++) free(r->name[c]);
  free(r->name);
  free(r->quantity);
  free(r->offset);
  free(r->tau);
  free(r->y);
  free(r->sigma);
  free(r->qstep);
  free(r);
}

static void note_add(dtRecording *r, const char *fmt, const char *a, const char *b) {
  size_t len = strlen(r->note);
  if (len + 8 >= sizeof r->note) return;
  if (len) {
    strcat(r->note, "; ");
    len += 2;
  }
  snprintf(r->note + len, sizeof r->note - len, fmt, a, b);
}

dtRecording *dt_recording_load(const char *path, const dtModel *m, const dtDoc *doc, long min_rows,
                               dtError *err) {
  dtError terr;
  dt_error_clear(&terr);
  dtTable *tb = dt_table_read(path, &terr);
  if (!tb) {
    if (err) *err = terr;
    if (err && !err->code) err->code = DT_ERR_INPUT;
    if (err && err->code != DT_ERR_MEMORY) err->code = DT_ERR_INPUT;
    return NULL;
  }
  dtRecording *r = calloc(1, sizeof *r);
  int *col = calloc((size_t)tb->ncol + 1, sizeof *col);
  const char *tabcols[64];
  int ntab = 0;
  table_columns(doc ? doc->root : NULL, tabcols, &ntab, 64);
  const char **snames = calloc((size_t)m->nsensor + 1, sizeof *snames);
  if (!r || !col || !snames) goto oom;
  for (int s = 0; s < m->nsensor; s++) snames[s] = m->sensor[s].name;
  r->path = xstrdup(path);
  if (!r->path) goto oom;
  int it = dt_table_col(tb, "time");
  if (it < 0) {
    const char *dym = dt_did_you_mean(tb->ncol > 0 ? tb->names[0] : "", (const char *const[]){"time", NULL});
    dt_error_set(err, DT_ERR_INPUT, path, 1, 1, NULL,
                 "recording has no 'time' column%s (columns: first is '%.40s')",
                 dym ? " (the first column looks misspelt)" : "", tb->ncol > 0 ? tb->names[0] : "");
    goto fail;
  }
  /* channels */
  int nch = 0;
  for (int c = 0; c < tb->ncol; c++) {
    if (c == it) continue;
    int s = -1;
    for (int k = 0; k < m->nsensor; k++)
      if (strcmp(m->sensor[k].name, tb->names[c]) == 0) s = k;
    if (s >= 0) {
      dtQuantity q = m->sensor[s].q;
      if (q == DT_Q_CONTACT || q == DT_Q_MODE) {
        note_add(r, "column '%s' left out (a discrete %s sensor is not fitted)", tb->names[c],
                 q == DT_Q_CONTACT ? "contact" : "mode");
        continue;
      }
      for (int k = 0; k < nch; k++)
        if (strcmp(tb->names[col[k]], tb->names[c]) == 0) {
          dt_error_set(err, DT_ERR_INPUT, path, 1, 0, NULL, "recording has column '%.40s' twice", tb->names[c]);
          goto fail;
        }
      col[nch++] = c;
      continue;
    }
    int input = 0;
    for (int k = 0; k < ntab; k++)
      if (strcmp(tabcols[k], tb->names[c]) == 0) input = 1;
    if (input) continue; /* an input the model reads through a table load */
    const char *dym = dt_did_you_mean(tb->names[c], snames);
    if (dym) {
      dt_error_set(err, DT_ERR_INPUT, path, 1, 0, NULL,
                   "recording column '%.40s' is not a sensor of the model (did you mean '%s'?)", tb->names[c],
                   dym);
      goto fail;
    }
    note_add(r, "column '%.40s' is not a sensor of the model%s: left out", tb->names[c], "");
  }
  if (nch == 0) {
    char list[600] = "";
    for (int s = 0; s < m->nsensor && strlen(list) < 500; s++) {
      if (s) strcat(list, ", ");
      strncat(list, m->sensor[s].name, 500 - strlen(list));
    }
    dt_error_set(err, DT_ERR_INPUT, path, 1, 0, NULL,
                 "no column of the recording matches a (continuous) sensor of the model "
                 "(sensors: %s)",
                 list[0] ? list : "none");
    goto fail;
  }
  long n = tb->nrow;
  if (min_rows < 2) min_rows = 2;
  if (n < min_rows) {
    dt_error_set(err, DT_ERR_INPUT, path, 0, 0, NULL,
                 "recording too short to fit: %ld rows, at least %ld needed", n, min_rows);
    goto fail;
  }
  r->n = n;
  r->nch = nch;
  r->t = malloc((size_t)n * sizeof *r->t);
  r->y = malloc((size_t)n * (size_t)nch * sizeof *r->y);
  r->name = calloc((size_t)nch, sizeof *r->name);
  r->quantity = calloc((size_t)nch, sizeof *r->quantity);
  r->offset = calloc((size_t)nch, sizeof *r->offset);
  r->tau = calloc((size_t)nch, sizeof *r->tau);
  r->sigma = calloc((size_t)nch, sizeof *r->sigma);
  r->qstep = calloc((size_t)nch, sizeof *r->qstep);
  if (!r->t || !r->y || !r->name || !r->quantity || !r->offset || !r->tau || !r->sigma || !r->qstep) goto oom;
  for (int c = 0; c < nch; c++) {
    r->name[c] = xstrdup(tb->names[col[c]]);
    if (!r->name[c]) goto oom;
    for (int k = 0; k < m->nsensor; k++)
      if (strcmp(m->sensor[k].name, r->name[c]) == 0) r->quantity[c] = (int)m->sensor[k].q;
    r->offset[c] = r->quantity[c] == DT_Q_SPEED || r->quantity[c] == DT_Q_ANGLE;
  }
  for (long i = 0; i < n; i++) {
    const double *row = tb->data + (size_t)i * (size_t)tb->ncol;
    double t = row[it];
    if (!isfinite(t)) {
      dt_error_set(err, DT_ERR_INPUT, path, 0, 0, NULL, "time is not a finite number at data row %ld", i + 1);
      goto fail;
    }
    if (t < 0) {
      dt_error_set(err, DT_ERR_INPUT, path, 0, 0, NULL,
                   "time %g at data row %ld is negative (simulations start at t = 0)", t, i + 1);
      goto fail;
    }
    if (i > 0 && !(t > r->t[i - 1])) {
      dt_error_set(err, DT_ERR_INPUT, path, 0, 0, NULL,
                   "time is not strictly increasing at data row %ld (%.10g after %.10g)", i + 1, t,
                   r->t[i - 1]);
      goto fail;
    }
    r->t[i] = t;
    for (int c = 0; c < nch; c++) {
      double v = row[col[c]];
      if (!isfinite(v)) {
        dt_error_set(err, DT_ERR_INPUT, path, 0, 0, NULL,
                     "column '%s' is not a finite number at data row %ld", r->name[c], i + 1);
        goto fail;
      }
      r->y[(size_t)i * (size_t)nch + (size_t)c] = v;
    }
  }
  /* sampling interval */
  {
    double *d = n > 1 ? malloc((size_t)(n - 1) * sizeof *d) : NULL;
    if (!d) goto oom;
    for (long i = 1; i < n; i++) d[i - 1] = r->t[i] - r->t[i - 1];
    double lo = d[0], hi = d[0];
    for (long i = 0; i < n - 1; i++) {
      lo = fmin(lo, d[i]);
      hi = fmax(hi, d[i]);
    }
    r->dt = dt_median(d, n - 1);
    r->uniform = hi - lo <= 0.01 * r->dt;
    free(d);
  }
  for (int c = 0; c < nch; c++) {
    double s = dt_noise_sigma(r->y + c, n, nch, &r->qstep[c]);
    double amax = 0, mean = 0, var = 0;
    for (long i = 0; i < n; i++) {
      double v = r->y[(size_t)i * (size_t)nch + (size_t)c];
      amax = fmax(amax, fabs(v));
      mean += v;
    }
    mean /= (double)n;
    for (long i = 0; i < n; i++) {
      double v = r->y[(size_t)i * (size_t)nch + (size_t)c] - mean;
      var += v * v;
    }
    /* a noise-free channel still needs a finite weight: print precision */
    double floor_ = fmax(1e-9 * amax, 1e-6 * sqrt(var / (double)n));
    if (!(floor_ > 0)) floor_ = 1e-12;
    r->sigma[c] = fmax(s, floor_);
    /* offset prior: angles free, speeds 20 ppm of the mean speed */
    if (r->quantity[c] == DT_Q_ANGLE)
      r->tau[c] = HUGE_VAL;
    else if (r->quantity[c] == DT_Q_SPEED)
      r->tau[c] = fmax(2e-5 * fabs(mean), 1e-300);
  }
  free(col);
  free(snames);
  dt_table_free(tb);
  return r;
oom:
  dt_error_set(err, DT_ERR_MEMORY, path, 0, 0, NULL, "out of memory reading the recording");
fail:
  free(col);
  free(snames);
  dt_table_free(tb);
  dt_recording_free(r);
  return NULL;
}

void dt_recording_refine_sigma(dtRecording *r, const double *yhat, long n, double *before) {
  if (!r || !yhat || n < 8 || n > r->n) return;
  double *e = malloc((size_t)n * sizeof *e);
  if (!e) return;
  for (int c = 0; c < r->nch; c++) {
    if (before) before[c] = r->sigma[c];
    for (long i = 0; i < n; i++)
      e[i] = r->y[(size_t)i * (size_t)r->nch + (size_t)c] - yhat[(size_t)i * (size_t)r->nch + (size_t)c];
    double s = dt_noise_sigma(e, n, 1, NULL);
    /* the quantiser's error is part of the noise however smooth the residual */
    if (r->qstep[c] > 0) s = fmax(s, r->qstep[c] / sqrt(12.0));
    if (s > 0 && s < r->sigma[c]) r->sigma[c] = s;
  }
  free(e);
}
