/* dtsim: weighted least-squares fits of model parameters to a recording
 * (see dt_fit.h for the objective, the minimiser and the statistics). */
#include "dt_fit.h"

#include <cminpack.h>
#include <errno.h>
#include <lapacke.h>
#include <limits.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "../core/dt_csv.h"
#include "../core/dt_units.h"
#include "../models/dt_loader.h"
#include "dt_residual.h"

static double now_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static char *xstrdup(const char *s) { return s ? strdup(s) : NULL; }

/* ================================================================ documents */

/* Element type of a path's first component ("" if it is not an element). */
static const char *path_elem_type(const dtDoc *d, const char *path) {
  const dtNode *els = d && d->root ? dt_node_get(d->root, "elements") : NULL;
  char first[256];
  size_t k = strcspn(path, ".");
  if (k >= sizeof first) return "";
  memcpy(first, path, k);
  first[k] = '\0';
  const dtNode *e = els ? dt_node_get(els, first) : NULL;
  const dtNode *t = e ? dt_node_get(e, "type") : NULL;
  return t && t->kind == DT_NODE_SCALAR ? t->str : "";
}

/* SI unit of a parameter, from its key (and the element type for k, c, backlash). */
static const char *si_unit_of(const dtDoc *d, const char *path) {
  const char *dot = strrchr(path, '.');
  const char *key = dot ? dot + 1 : path;
  int mesh = strcmp(path_elem_type(d, path), "gear_mesh") == 0;
  static const struct {
    const char *key, *unit;
  } tab[] = {
      {"J", "kg.m2"},  {"speed", "rad/s"}, {"angle", "rad"},  {"k_tooth", "N.m/rad"}, {"torque", "N.m"},
      {"r_from", "m"}, {"r_to", "m"},      {"alpha", "1"},    {"amplitude", "1"},     {"phase", "rad"},
      {"freq", "Hz"},  {"amp", "N.m"},     {"mean", "N.m"},   {"offset", "N.m"},      {"height", "N.m"},
      {"t_end", "s"},  {"dt_out", "s"},    {"t0", "s"},       {"duration", "s"},      {"period", "s"},
      {"b", "rad"},    {"phi0", "rad"},    {"max_step", "s"},
  };
  if (strcmp(key, "k") == 0) return mesh ? "N/m" : "N.m/rad";
  if (strcmp(key, "c") == 0) return mesh ? "N.s/m" : "N.m.s/rad";
  if (strcmp(key, "backlash") == 0) return mesh ? "m" : "rad";
  for (size_t i = 0; i < sizeof tab / sizeof tab[0]; i++)
    if (strcmp(tab[i].key, key) == 0) return tab[i].unit;
  return NULL;
}

int dt_doc_get_number(dtDoc *d, const char *path, double *out, dtError *err) {
  dtNode *n = dt_doc_find_path(d, path, err);
  if (!n) return err ? err->code : DT_ERR_INPUT;
  if (n->kind != DT_NODE_SCALAR)
    return dt_error_set(err, DT_ERR_INPUT, n->file, n->line, n->column, NULL,
                        "parameter '%s' is not a number", path);
  dtError e1;
  dt_error_clear(&e1);
  if (dt_units_value(NULL, n, "1", out, path, NULL, &e1) == 0) return 0;
  const char *si = si_unit_of(d, path);
  if (!si) {
    if (err) *err = e1;
    return e1.code ? e1.code : DT_ERR_INPUT;
  }
  dtUnits *u = dt_units_new();
  if (!u) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  int rc = dt_units_value(u, n, si, out, path, NULL, err);
  dt_units_free(u);
  return rc;
}

static int same_dir(const char *a, const char *b) {
  char ra[PATH_MAX], rb[PATH_MAX];
  if (!realpath(a, ra) || !realpath(b, rb)) return 0;
  return strcmp(ra, rb) == 0;
}

/* Make relative `table:` paths absolute (relative to dir). */
static int absolutise_tables(dtNode *n, const char *dir) {
  if (!n) return 0;
  if (n->kind == DT_NODE_MAP) {
    for (size_t i = 0; i < n->n; i++) {
      dtNode *v = n->items[i];
      if (strcmp(n->keys[i]->str, "table") == 0 && v->kind == DT_NODE_SCALAR && v->str[0] &&
          v->str[0] != '/') {
        char joined[PATH_MAX], real[PATH_MAX];
        snprintf(joined, sizeof joined, "%s/%s", dir, v->str);
        const char *use = realpath(joined, real) ? real : joined;
        char *s = strdup(use);
        if (!s) return DT_ERR_MEMORY;
        free(v->str);
        v->str = s;
      } else if (absolutise_tables(v, dir)) {
        return DT_ERR_MEMORY;
      }
    }
  } else if (n->kind == DT_NODE_SEQ) {
    for (size_t i = 0; i < n->n; i++)
      if (absolutise_tables(n->items[i], dir)) return DT_ERR_MEMORY;
  }
  return 0;
}

int dt_fit_write_doc(const dtDoc *d, const char *path, dtError *err) {
  char dir[PATH_MAX];
  snprintf(dir, sizeof dir, "%s", path);
  char *slash = strrchr(dir, '/');
  if (slash)
    *(slash == dir ? slash + 1 : slash) = '\0';
  else
    snprintf(dir, sizeof dir, ".");
  if (same_dir(dir, d->dir ? d->dir : ".")) return dt_doc_write(d, path, err);
  dtDoc *c = dt_doc_clone(d);
  if (!c || absolutise_tables(c->root, d->dir ? d->dir : ".")) {
    dt_doc_free(c);
    return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  }
  int rc = dt_doc_write(c, path, err);
  dt_doc_free(c);
  return rc;
}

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

/* ================================================================ parameters */

static const char *last_key(const char *path) {
  const char *dot = strrchr(path, '.');
  return dot ? dot + 1 : path;
}

int dt_fit_param_init(dtFitParam *p, const char *path, double start, const double *lo, const double *hi,
                      dtError *err) {
  memset(p, 0, sizeof *p);
  if (strlen(path) >= sizeof p->path)
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "parameter path too long: '%s'", path);
  snprintf(p->path, sizeof p->path, "%s", path);
  snprintf(p->key, sizeof p->key, "%s", last_key(path));
  p->start = start;
  const char *k = p->key;
  if (!isfinite(start))
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "parameter '%s': start value is not finite",
                        path);
  if (lo && hi) {
    if (!(*lo < *hi))
      return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL,
                          "parameter '%s': bounds need lo < hi, got %g:%g", path, *lo, *hi);
    p->lo = *lo;
    p->hi = *hi;
    p->tr = (*lo > 0 && *hi / *lo > 100) ? DT_TR_LOGLOGISTIC : DT_TR_LOGISTIC;
    if (!(start > *lo && start < *hi)) {
      /* start strictly inside: pull it in */
      double mid = p->tr == DT_TR_LOGLOGISTIC ? sqrt(*lo * *hi) : 0.5 * (*lo + *hi);
      if (start <= *lo)
        p->start = p->tr == DT_TR_LOGLOGISTIC ? *lo * pow(*hi / *lo, 0.05) : *lo + 0.05 * (*hi - *lo);
      else if (start >= *hi)
        p->start = p->tr == DT_TR_LOGLOGISTIC ? *hi / pow(*hi / *lo, 0.05) : *hi - 0.05 * (*hi - *lo);
      else
        p->start = mid;
    }
    return 0;
  }
  if (strcmp(k, "phase") == 0) {
    p->tr = DT_TR_ANGLE;
    p->ref = start;
    return 0;
  }
  if (strcmp(k, "amplitude") == 0 || strcmp(k, "alpha") == 0) {
    p->tr = DT_TR_LOGISTIC;
    p->lo = 0;
    p->hi = strcmp(k, "alpha") == 0 ? 5.0 : 0.95;
    if (!(start > p->lo && start < p->hi)) p->start = start <= p->lo ? 0.02 * p->hi : 0.98 * p->hi;
    return 0;
  }
  static const char *const pos[] = {"J",   "k",      "c",    "k_tooth", "backlash", "torque", "freq",
                                    "amp", "r_from", "r_to", "b",       "fn_max",   NULL};
  for (int i = 0; pos[i]; i++)
    if (strcmp(k, pos[i]) == 0) {
      if (!(start > 0))
        return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL,
                            "parameter '%s' is fitted on a log scale and needs a start value > 0 "
                            "(it is %g; set one with --set %s=VALUE or give --bounds)",
                            path, start, path);
      p->tr = DT_TR_LOG;
      p->ref = start;
      return 0;
    }
  p->tr = DT_TR_LINEAR;
  p->ref = start;
  p->scale = fabs(start) > 0 ? fabs(start) : 1.0;
  return 0;
}

static double logistic(double x) { return 1.0 / (1.0 + exp(-x)); }

double dt_fit_to_internal(const dtFitParam *p, double th) {
  switch (p->tr) {
    case DT_TR_LOG: return log(th / p->ref);
    case DT_TR_LOGISTIC: {
      double s = (th - p->lo) / (p->hi - p->lo);
      s = fmin(fmax(s, 1e-12), 1 - 1e-12);
      return log(s / (1 - s));
    }
    case DT_TR_LOGLOGISTIC: {
      double s = (log(th) - log(p->lo)) / (log(p->hi) - log(p->lo));
      s = fmin(fmax(s, 1e-12), 1 - 1e-12);
      return log(s / (1 - s));
    }
    case DT_TR_ANGLE: return th - p->ref;
    default: return (th - p->ref) / p->scale;
  }
}

double dt_fit_to_physical(const dtFitParam *p, double x) {
  switch (p->tr) {
    case DT_TR_LOG: return p->ref * exp(fmin(fmax(x, -700), 700));
    case DT_TR_LOGISTIC: return fmin(fmax(p->lo + (p->hi - p->lo) * logistic(x), p->lo), p->hi);
    case DT_TR_LOGLOGISTIC:
      return fmin(fmax(exp(log(p->lo) + (log(p->hi) - log(p->lo)) * logistic(x)), p->lo), p->hi);
    case DT_TR_ANGLE: return p->ref + x;
    default: return p->ref + p->scale * x;
  }
}

double dt_fit_dtheta_dx(const dtFitParam *p, double x) {
  switch (p->tr) {
    case DT_TR_LOG: return dt_fit_to_physical(p, x);
    case DT_TR_LOGISTIC: {
      double s = logistic(x);
      return (p->hi - p->lo) * s * (1 - s);
    }
    case DT_TR_LOGLOGISTIC: {
      double s = logistic(x), L = log(p->hi) - log(p->lo);
      return dt_fit_to_physical(p, x) * L * s * (1 - s);
    }
    case DT_TR_ANGLE: return 1;
    default: return p->scale;
  }
}

double dt_fit_report_value(const dtFitParam *p, double th) {
  if (p->tr == DT_TR_ANGLE) {
    double w = fmod(th, 2 * M_PI);
    if (w > M_PI) w -= 2 * M_PI;
    if (w <= -M_PI) w += 2 * M_PI;
    return w;
  }
  return th;
}

/* ================================================================ simulation */

/* UDUNITS-2 reads its XML database with process-wide parser state, so model
 * compilation (which may convert units) is serialised; compiling takes well
 * under a millisecond next to a simulation. */
static pthread_mutex_t compile_lock = PTHREAD_MUTEX_INITIALIZER;

static void run_job(dtSimJob *j) {
  double t0 = now_s();
  dt_error_clear(&j->err);
  memset(&j->res, 0, sizeof j->res);
  j->model = NULL;
  j->rc = 0;
  j->steps = 0;
  dtDoc *copy = NULL;
  const dtDoc *doc = j->doc;
  dtModel *m = NULL;
  dtData *d = NULL;
  if (j->np > 0) {
    copy = dt_doc_clone(j->doc);
    if (!copy) {
      j->rc = dt_error_set(&j->err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
      goto out;
    }
    for (int k = 0; k < j->np; k++)
      if ((j->rc = dt_doc_set_number(copy, j->par[k].path, j->theta[k], 0, &j->err))) goto out;
    doc = copy;
  }
  pthread_mutex_lock(&compile_lock);
  m = dt_model_compile(doc, &j->err);
  pthread_mutex_unlock(&compile_lock);
  if (!m) {
    j->rc = j->err.code ? j->err.code : DT_ERR_INPUT;
    goto out;
  }
  d = dt_data_new(m, &j->err);
  if (!d) {
    j->rc = j->err.code ? j->err.code : DT_ERR_MEMORY;
    goto out;
  }
  dtSimOptions so = {.rtol = j->rtol, .atol = j->atol, .t_out = j->rec->t, .n_out = j->nrows};
  j->rc = dt_simulate(m, d, &so, &j->res, &j->err);
  j->steps = dt_data_stats(d)->steps;
  if (!j->rc && j->res.nrow != j->nrows)
    j->rc = dt_error_set(&j->err, DT_ERR_SOLVER, m->file, 0, 0, NULL,
                         "the simulation gave %ld of %ld output rows", j->res.nrow, j->nrows);
  if (!j->rc && j->yhat) {
    const dtRecording *r = j->rec;
    for (int c = 0; c < r->nch && !j->rc; c++) {
      int s = -1;
      for (int k = 0; k < m->nsensor; k++)
        if (strcmp(m->sensor[k].name, r->name[c]) == 0) {
          s = k;
          break;
        }
      if (s < 0) {
        j->rc = dt_error_set(&j->err, DT_ERR_INPUT, m->file, 0, 0, NULL,
                             "the model has no sensor '%s' (a column of the recording)", r->name[c]);
        break;
      }
      const int nc = j->res.ncol;
      for (long i = 0; i < j->nrows; i++)
        j->yhat[(size_t)i * (size_t)r->nch + (size_t)c] = j->res.v[(size_t)i * (size_t)nc + 1 + (size_t)s];
    }
  }
out:
  dt_data_free(d);
  if (j->keep_result && !j->rc) {
    j->model = m;
  } else {
    dt_result_free(&j->res);
    dt_model_free(m);
  }
  dt_doc_free(copy);
  j->wall = now_s() - t0;
}

typedef struct {
  dtSimJob *jobs;
  int njobs, next;
  pthread_mutex_t lock;
} JobQueue;

static void *worker(void *arg) {
  JobQueue *q = arg;
  for (;;) {
    pthread_mutex_lock(&q->lock);
    int k = q->next < q->njobs ? q->next++ : -1;
    pthread_mutex_unlock(&q->lock);
    if (k < 0) break;
    run_job(&q->jobs[k]);
  }
  return NULL;
}

int dt_sim_jobs(dtSimJob *jobs, int njobs, int nthreads) {
  if (njobs <= 0) return 0;
  if (nthreads < 1) nthreads = 1;
  if (nthreads > njobs) nthreads = njobs;
  JobQueue q = {.jobs = jobs, .njobs = njobs, .next = 0};
  pthread_mutex_init(&q.lock, NULL);
  pthread_t th[64];
  int started = 0;
  if (nthreads > 64) nthreads = 64;
  for (int i = 1; i < nthreads; i++)
    if (pthread_create(&th[started], NULL, worker, &q) == 0) started++;
  worker(&q); /* the calling thread works too */
  for (int i = 0; i < started; i++) pthread_join(th[i], NULL);
  pthread_mutex_destroy(&q.lock);
  int nfail = 0;
  for (int i = 0; i < njobs; i++) nfail += jobs[i].rc != 0;
  return nfail;
}

/* ================================================================ pool */

typedef struct PoolBatch {
  dtSimJob *jobs;
  int n, next, running, done;
  long seq; /* submission order */
  struct PoolBatch *link;
} PoolBatch;

struct dtSimPool {
  pthread_mutex_t lock;
  pthread_cond_t work, done;
  PoolBatch *head;
  long seq;
  int nthreads, stop;
  pthread_t th[64];
};

/* The batch to serve next: fewest jobs running, the oldest at a tie. */
static PoolBatch *pool_pick(dtSimPool *p) {
  PoolBatch *best = NULL;
  for (PoolBatch *b = p->head; b; b = b->link) {
    if (b->next >= b->n) continue;
    if (!best || b->running < best->running || (b->running == best->running && b->seq < best->seq)) best = b;
  }
  return best;
}

static void *pool_worker(void *arg) {
  dtSimPool *p = arg;
  pthread_mutex_lock(&p->lock);
  for (;;) {
    PoolBatch *b = pool_pick(p);
    if (!b) {
      if (p->stop) break;
      pthread_cond_wait(&p->work, &p->lock);
      continue;
    }
    int k = b->next++;
    b->running++;
    pthread_mutex_unlock(&p->lock);
    run_job(&b->jobs[k]);
    pthread_mutex_lock(&p->lock);
    b->running--;
    b->done++;
    if (b->done == b->n) pthread_cond_broadcast(&p->done);
  }
  pthread_mutex_unlock(&p->lock);
  return NULL;
}

dtSimPool *dt_sim_pool_new(int nthreads) {
  if (nthreads < 1) nthreads = 1;
  if (nthreads > 64) nthreads = 64;
  dtSimPool *p = calloc(1, sizeof *p);
  if (!p) return NULL;
  if (pthread_mutex_init(&p->lock, NULL)) {
    free(p);
    return NULL;
  }
  if (pthread_cond_init(&p->work, NULL)) {
    pthread_mutex_destroy(&p->lock);
    free(p);
    return NULL;
  }
  if (pthread_cond_init(&p->done, NULL)) {
    pthread_cond_destroy(&p->work);
    pthread_mutex_destroy(&p->lock);
    free(p);
    return NULL;
  }
  for (int i = 0; i < nthreads; i++)
    if (pthread_create(&p->th[p->nthreads], NULL, pool_worker, p) == 0) p->nthreads++;
  if (p->nthreads == 0) {
    dt_sim_pool_free(p);
    return NULL;
  }
  return p;
}

int dt_sim_pool_threads(const dtSimPool *pool) { return pool ? pool->nthreads : 0; }

int dt_sim_pool_run(dtSimPool *p, dtSimJob *jobs, int njobs, int nthreads_fallback) {
  if (njobs <= 0) return 0;
  if (!p) return dt_sim_jobs(jobs, njobs, nthreads_fallback);
  PoolBatch b = {.jobs = jobs, .n = njobs};
  pthread_mutex_lock(&p->lock);
  b.seq = p->seq++;
  b.link = p->head;
  p->head = &b;
  pthread_cond_broadcast(&p->work);
  while (b.done < b.n) pthread_cond_wait(&p->done, &p->lock);
  PoolBatch **pp = &p->head;
  while (*pp && *pp != &b) pp = &(*pp)->link;
  if (*pp) *pp = b.link;
  pthread_mutex_unlock(&p->lock);
  int nfail = 0;
  for (int i = 0; i < njobs; i++) nfail += jobs[i].rc != 0;
  return nfail;
}

void dt_sim_pool_free(dtSimPool *p) {
  if (!p) return;
  pthread_mutex_lock(&p->lock);
  p->stop = 1;
  pthread_cond_broadcast(&p->work);
  pthread_mutex_unlock(&p->lock);
  for (int i = 0; i < p->nthreads; i++) pthread_join(p->th[i], NULL);
  pthread_cond_destroy(&p->work);
  pthread_cond_destroy(&p->done);
  pthread_mutex_destroy(&p->lock);
  free(p);
}

/* ================================================================ statistics */

int dt_fit_noffset(const dtRecording *rec) {
  int k = 0;
  for (int c = 0; c < rec->nch; c++) k += isinf(rec->tau[c]);
  return k;
}

long dt_fit_nres(const dtRecording *rec, long len) {
  long n = (long)rec->nch * len;
  for (int c = 0; c < rec->nch; c++) n += rec->tau[c] > 0 && isfinite(rec->tau[c]);
  return n;
}

double dt_fit_chi2(const dtRecording *rec, const double *yhat, long i0, long i1, double *r, double *chi2c) {
  const int nch = rec->nch;
  long len = i1 - i0, kdc = (long)nch * len;
  double chi2 = 0;
  for (int c = 0; c < nch; c++) {
    double m = 0;
    int off = rec->tau[c] > 0 && len > 0;
    if (off) {
      for (long i = i0; i < i1; i++)
        m += rec->y[(size_t)i * (size_t)nch + (size_t)c] - yhat[(size_t)i * (size_t)nch + (size_t)c];
      m /= (double)len;
    }
    double w = 1.0 / rec->sigma[c], cc = 0;
    for (long i = i0; i < i1; i++) {
      double v =
          (rec->y[(size_t)i * (size_t)nch + (size_t)c] - yhat[(size_t)i * (size_t)nch + (size_t)c] - m) * w;
      if (r) r[(size_t)c * (size_t)len + (size_t)(i - i0)] = v;
      cc += v * v;
    }
    if (off && isfinite(rec->tau[c])) {
      /* the DC part, against its prior and the noise of a mean of len rows */
      double sdc = sqrt(rec->sigma[c] * rec->sigma[c] / (double)len + rec->tau[c] * rec->tau[c]);
      double v = m / sdc;
      if (r) r[kdc] = v;
      kdc++;
      cc += v * v;
    }
    if (chi2c) chi2c[c] = cc;
    chi2 += cc;
  }
  return chi2;
}

double dt_fit_loglik(const dtRecording *rec, long i0, long i1, double chi2) {
  double ll = -0.5 * chi2;
  long len = i1 - i0;
  for (int c = 0; c < rec->nch; c++) {
    double s2 = rec->sigma[c] * rec->sigma[c];
    ll -= 0.5 * (double)len * log(2 * M_PI * s2);
    if (rec->tau[c] > 0 && isfinite(rec->tau[c]))
      ll -= 0.5 * log(1 + (double)len * rec->tau[c] * rec->tau[c] / s2);
  }
  return ll;
}

void dt_fit_nrmse(const dtRecording *rec, const double *yhat, long i0, long i1, double *nrmse) {
  const int nch = rec->nch;
  long len = i1 - i0;
  for (int c = 0; c < nch; c++) {
    double my = 0, off = 0;
    for (long i = i0; i < i1; i++) {
      double y = rec->y[(size_t)i * (size_t)nch + (size_t)c];
      my += y;
      off += y - yhat[(size_t)i * (size_t)nch + (size_t)c];
    }
    my /= (double)(len > 0 ? len : 1);
    /* NRMSE as in system identification (fit % = 100 (1 - NRMSE)); only the
     * arbitrary zero of an angle is taken out */
    off = isinf(rec->tau[c]) ? off / (double)(len > 0 ? len : 1) : 0;
    double num = 0, den = 0;
    for (long i = i0; i < i1; i++) {
      double y = rec->y[(size_t)i * (size_t)nch + (size_t)c];
      double e = y - yhat[(size_t)i * (size_t)nch + (size_t)c] - off;
      num += e * e;
      den += (y - my) * (y - my);
    }
    nrmse[c] = den > 0 ? sqrt(num / den) : (num > 0 ? HUGE_VAL : 0);
  }
}

int dt_fit_covariance(int np, const dtFitParam *par, const double *theta, const double *jac, long m,
                      double s2, double *se, double *corr, int *at_bound) {
  int rank = 0;
  double *A = calloc((size_t)np * (size_t)np, sizeof *A), *w = calloc((size_t)np, sizeof *w);
  double *dsc = calloc((size_t)np, sizeof *dsc), *cx = calloc((size_t)np * (size_t)np, sizeof *cx);
  if (!A || !w || !dsc || !cx) goto done;
  for (int a = 0; a < np; a++)
    for (int b = 0; b <= a; b++) {
      double s = 0;
      const double *ja = jac + (size_t)a * (size_t)m, *jb = jac + (size_t)b * (size_t)m;
      for (long i = 0; i < m; i++) s += ja[i] * jb[i];
      A[a * np + b] = A[b * np + a] = s;
    }
  for (int a = 0; a < np; a++) dsc[a] = A[a * np + a] > 0 ? 1.0 / sqrt(A[a * np + a]) : 0;
  for (int a = 0; a < np; a++)
    for (int b = 0; b < np; b++) A[a * np + b] *= dsc[a] * dsc[b];
  if (LAPACKE_dsyev(LAPACK_ROW_MAJOR, 'V', 'U', np, A, np, w) != 0) goto done;
  double wmax = 0;
  for (int a = 0; a < np; a++) wmax = fmax(wmax, w[a]);
  /* pseudo-inverse of the scaled normal matrix: cx = V diag(1/w) V^T */
  for (int e = 0; e < np; e++) {
    if (!(w[e] > 1e-10 * wmax) || !(wmax > 0)) continue;
    rank++;
    for (int a = 0; a < np; a++)
      for (int b = 0; b < np; b++) cx[a * np + b] += A[a * np + e] * A[b * np + e] / w[e];
  }
  for (int a = 0; a < np; a++) {
    double x = dt_fit_to_internal(&par[a], theta[a]);
    double g = dt_fit_dtheta_dx(&par[a], x);
    double v = cx[a * np + a] * dsc[a] * dsc[a] * s2;
    se[a] = (dsc[a] > 0 && v > 0) ? fabs(g) * sqrt(v) : NAN;
    at_bound[a] = 0;
    if (par[a].tr == DT_TR_LOGISTIC || par[a].tr == DT_TR_LOGLOGISTIC) {
      double s = logistic(x);
      at_bound[a] = s < 1e-4 || s > 1 - 1e-4;
    }
  }
  for (int a = 0; a < np; a++)
    for (int b = 0; b < np; b++) {
      double caa = cx[a * np + a], cbb = cx[b * np + b];
      corr[a * np + b] = (caa > 0 && cbb > 0) ? cx[a * np + b] / sqrt(caa * cbb) : (a == b ? 1 : NAN);
    }
  if (rank < np)
    for (int a = 0; a < np; a++) {
      /* a direction without curvature: parameters in it are not identifiable */
      double in_null = 0;
      for (int e = 0; e < np; e++)
        if (!(w[e] > 1e-10 * wmax)) in_null += A[a * np + e] * A[a * np + e];
      if (in_null > 0.1) se[a] = NAN;
    }
done:
  free(A);
  free(w);
  free(dsc);
  free(cx);
  return rank;
}

/* ================================================================ fitting */

typedef struct {
  const dtDoc *doc;
  const dtRecording *rec;
  int np;
  const dtFitParam *par;
  const dtFitOptions *o;
  long i0, i1, m;
  double **yh;    /* np + 1 prediction buffers */
  double **rv;    /* np residual buffers */
  double *theta;  /* (np+1) * np */
  dtSimJob *jobs; /* np + 1 */
  double best_chi2;
  double *best_x, *best_yhat;
  double *last_x, *last_f; /* the last evaluation (lmder starts by evaluating the start again) */
  int have_last;
  /* the Jacobian at the start, simulated in one batch with the function
   * there (lmder asks for it next) */
  int batch_start;
  int have_jac0;
  double *jac0, *jac0_x;
  long nsim;
  int first_failed;
  dtError err;
} LmCtx;

static void set_job(LmCtx *L, int k, const double *x) {
  double *th = L->theta + (size_t)k * (size_t)L->np;
  for (int a = 0; a < L->np; a++) th[a] = dt_fit_to_physical(&L->par[a], x[a]);
  dtSimJob *j = &L->jobs[k];
  memset(j, 0, sizeof *j);
  j->doc = L->doc;
  j->np = L->np;
  j->par = L->par;
  j->theta = th;
  j->rec = L->rec;
  j->nrows = L->i1;
  j->rtol = L->o->rtol;
  j->atol = L->o->atol;
  j->yhat = L->yh[k];
}

static int lm_fcn(void *p, int m, int n, const double *x, double *fvec, double *fjac, int ldfjac, int iflag) {
  LmCtx *L = p;
  if (iflag == 0) return 0;
  if (iflag == 1) {
    if (L->have_last && memcmp(x, L->last_x, (size_t)n * sizeof *x) == 0) {
      memcpy(fvec, L->last_f, (size_t)m * sizeof *fvec);
      return 0;
    }
    set_job(L, 0, x);
    int nb = 1;
    double hs = L->o->fd_step > 0 ? L->o->fd_step : 1e-3;
    if (L->batch_start && L->jac0 && L->jac0_x) {
      /* the forward-difference columns at the start go with the function */
      double *xs = malloc((size_t)n * sizeof *xs);
      if (xs) {
        for (int a = 0; a < n; a++) {
          memcpy(xs, x, (size_t)n * sizeof *xs);
          xs[a] += hs;
          set_job(L, a + 1, xs);
        }
        nb = n + 1;
        free(xs);
      }
    }
    L->batch_start = 0;
    int nth = L->o->pool ? 1 : (L->o->nthreads > 0 ? L->o->nthreads : 2);
    dt_sim_pool_run(L->o->pool, L->jobs, nb, nb > 1 ? nth : 1);
    L->nsim += nb;
    if (nb > 1 && !L->jobs[0].rc) {
      int ok = 1;
      for (int a = 0; a < n; a++) ok &= L->jobs[a + 1].rc == 0;
      if (ok) {
        double *f0 = malloc((size_t)m * sizeof *f0);
        if (f0) {
          dt_fit_chi2(L->rec, L->yh[0], L->i0, L->i1, f0, NULL);
          for (int a = 0; a < n; a++) {
            double *col = L->jac0 + (size_t)a * (size_t)m;
            dt_fit_chi2(L->rec, L->yh[a + 1], L->i0, L->i1, L->rv[a], NULL);
            for (int i = 0; i < m; i++) col[i] = (L->rv[a][i] - f0[i]) / hs;
          }
          memcpy(L->jac0_x, x, (size_t)n * sizeof *x);
          L->have_jac0 = 1;
          free(f0);
        }
      }
    }
    if (L->jobs[0].rc) {
      if (!isfinite(L->best_chi2)) {
        L->err = L->jobs[0].err;
        L->first_failed = 1;
        return -1;
      }
      /* a trial point where the model fails: a large residual makes LM step back */
      double v = sqrt(100.0 * L->best_chi2 / (double)m) + 1.0;
      for (int i = 0; i < m; i++) fvec[i] = v;
      return 0;
    }
    double chi2 = dt_fit_chi2(L->rec, L->yh[0], L->i0, L->i1, fvec, NULL);
    if (L->last_x && L->last_f) {
      memcpy(L->last_x, x, (size_t)n * sizeof *x);
      memcpy(L->last_f, fvec, (size_t)m * sizeof *fvec);
      L->have_last = 1;
    }
    if (chi2 < L->best_chi2 || !isfinite(L->best_chi2)) {
      L->best_chi2 = chi2;
      memcpy(L->best_x, x, (size_t)n * sizeof *x);
      memcpy(L->best_yhat, L->yh[0], (size_t)L->i1 * (size_t)L->rec->nch * sizeof *L->best_yhat);
    }
    return 0;
  }
  /* Jacobian: forward differences, columns in parallel */
  if (L->have_jac0 && memcmp(x, L->jac0_x, (size_t)n * sizeof *x) == 0) {
    for (int a = 0; a < n; a++)
      memcpy(fjac + (size_t)a * (size_t)ldfjac, L->jac0 + (size_t)a * (size_t)m, (size_t)m * sizeof *fjac);
    L->have_jac0 = 0;
    return 0;
  }
  L->have_jac0 = 0;
  double h = L->o->fd_step > 0 ? L->o->fd_step : 1e-3;
  double *xs = malloc((size_t)n * sizeof *xs);
  if (!xs) return -1;
  for (int a = 0; a < n; a++) {
    memcpy(xs, x, (size_t)n * sizeof *xs);
    xs[a] += h;
    set_job(L, a + 1, xs);
  }
  int nth = L->o->pool          ? 1
            : L->o->threads_now ? L->o->threads_now(L->o->threads_ctx)
                                : (L->o->nthreads > 0 ? L->o->nthreads : 2);
  dt_sim_pool_run(L->o->pool, L->jobs + 1, n, nth);
  L->nsim += n;
  for (int a = 0; a < n; a++) {
    double *col = fjac + (size_t)a * (size_t)ldfjac;
    if (L->jobs[a + 1].rc) {
      /* try the other side */
      memcpy(xs, x, (size_t)n * sizeof *xs);
      xs[a] -= h;
      set_job(L, a + 1, xs);
      dt_sim_pool_run(L->o->pool, L->jobs + a + 1, 1, 1);
      L->nsim++;
      if (L->jobs[a + 1].rc) {
        for (int i = 0; i < m; i++) col[i] = 0;
        continue;
      }
      dt_fit_chi2(L->rec, L->yh[a + 1], L->i0, L->i1, L->rv[a], NULL);
      for (int i = 0; i < m; i++) col[i] = (fvec[i] - L->rv[a][i]) / h;
      continue;
    }
    dt_fit_chi2(L->rec, L->yh[a + 1], L->i0, L->i1, L->rv[a], NULL);
    for (int i = 0; i < m; i++) col[i] = (L->rv[a][i] - fvec[i]) / h;
  }
  free(xs);
  return 0;
}

void dt_fit_result_free(dtFitResult *r) {
  if (!r) return;
  free(r->theta);
  free(r->se);
  free(r->corr);
  free(r->at_bound);
  free(r->nrmse_start);
  free(r->nrmse);
  free(r->yhat);
  memset(r, 0, sizeof *r);
}

/* Central-difference Jacobian in x at x (columns in parallel). */
static int central_jacobian(LmCtx *L, const double *x, double *jac) {
  int n = L->np;
  double h = L->o->fd_step > 0 ? L->o->fd_step : 1e-3;
  dtSimJob *jobs = calloc((size_t)(2 * n), sizeof *jobs);
  double **yh = calloc((size_t)(2 * n), sizeof *yh);
  double *th = calloc((size_t)(2 * n) * (size_t)n, sizeof *th);
  double *xs = malloc((size_t)n * sizeof *xs);
  double *r1 = malloc((size_t)L->m * sizeof *r1), *r2 = malloc((size_t)L->m * sizeof *r2);
  int rc = 0;
  if (!jobs || !yh || !th || !xs || !r1 || !r2) {
    rc = DT_ERR_MEMORY;
    goto done;
  }
  for (int k = 0; k < 2 * n; k++) {
    yh[k] = malloc((size_t)L->i1 * (size_t)L->rec->nch * sizeof **yh);
    if (!yh[k]) {
      rc = DT_ERR_MEMORY;
      goto done;
    }
    memcpy(xs, x, (size_t)n * sizeof *xs);
    xs[k / 2] += (k % 2) ? -h : h;
    for (int a = 0; a < n; a++) th[(size_t)k * (size_t)n + (size_t)a] = dt_fit_to_physical(&L->par[a], xs[a]);
    jobs[k] = (dtSimJob){.doc = L->doc,
                         .np = n,
                         .par = L->par,
                         .theta = th + (size_t)k * (size_t)n,
                         .rec = L->rec,
                         .nrows = L->i1,
                         .rtol = L->o->rtol,
                         .atol = L->o->atol,
                         .yhat = yh[k]};
  }
  dt_sim_pool_run(L->o->pool, jobs, 2 * n, L->o->nthreads > 0 ? L->o->nthreads : 2);
  L->nsim += 2 * n;
  for (int a = 0; a < n; a++) {
    double *col = jac + (size_t)a * (size_t)L->m;
    if (jobs[2 * a].rc || jobs[2 * a + 1].rc) {
      for (long i = 0; i < L->m; i++) col[i] = 0;
      continue;
    }
    dt_fit_chi2(L->rec, yh[2 * a], L->i0, L->i1, r1, NULL);
    dt_fit_chi2(L->rec, yh[2 * a + 1], L->i0, L->i1, r2, NULL);
    for (long i = 0; i < L->m; i++) col[i] = (r1[i] - r2[i]) / (2 * h);
  }
done:
  if (yh)
    for (int k = 0; k < 2 * n; k++) free(yh[k]);
  free(yh);
  free(jobs);
  free(th);
  free(xs);
  free(r1);
  free(r2);
  return rc;
}

int dt_fit_run(const dtDoc *doc, const dtRecording *rec, int np, const dtFitParam *par,
               const dtFitOptions *opt, dtFitResult *res, dtError *err) {
  double t0 = now_s();
  dtFitOptions o = opt ? *opt : (dtFitOptions){0};
  memset(res, 0, sizeof *res);
  long i0 = o.i0 > 0 ? o.i0 : 0, i1 = o.i1 > 0 && o.i1 <= rec->n ? o.i1 : rec->n;
  if (i1 - i0 < 2)
    return dt_error_set(err, DT_ERR_INPUT, rec->path, 0, 0, NULL, "the fit window has %ld rows", i1 - i0);
  long m = dt_fit_nres(rec, i1 - i0);
  int noff = dt_fit_noffset(rec);
  if (m <= np + noff)
    return dt_error_set(err, DT_ERR_INPUT, rec->path, 0, 0, NULL,
                        "recording too short to fit: %ld residuals for %d parameters", m, np + noff);
  if (m > INT_MAX / 2)
    return dt_error_set(err, DT_ERR_INPUT, rec->path, 0, 0, NULL, "recording too long to fit");
  const int nch = rec->nch;
  LmCtx L = {.doc = doc,
             .rec = rec,
             .np = np,
             .par = par,
             .o = &o,
             .i0 = i0,
             .i1 = i1,
             .m = m,
             .best_chi2 = HUGE_VAL};
  dt_error_clear(&L.err);
  res->np = np;
  res->theta = calloc((size_t)np + 1, sizeof *res->theta);
  res->se = calloc((size_t)np + 1, sizeof *res->se);
  res->corr = calloc((size_t)np * (size_t)np + 1, sizeof *res->corr);
  res->at_bound = calloc((size_t)np + 1, sizeof *res->at_bound);
  res->nrmse_start = calloc((size_t)nch, sizeof *res->nrmse_start);
  res->nrmse = calloc((size_t)nch, sizeof *res->nrmse);
  res->yhat = calloc((size_t)i1 * (size_t)nch, sizeof *res->yhat);
  L.yh = calloc((size_t)np + 1, sizeof *L.yh);
  L.rv = calloc((size_t)np + 1, sizeof *L.rv);
  L.theta = calloc((size_t)(np + 1) * (size_t)(np + 1), sizeof *L.theta);
  L.jobs = calloc((size_t)np + 1, sizeof *L.jobs);
  L.best_x = calloc((size_t)np + 1, sizeof *L.best_x);
  L.last_x = calloc((size_t)np + 1, sizeof *L.last_x);
  L.last_f = malloc((size_t)m * sizeof *L.last_f);
  L.best_yhat = res->yhat;
  if (np > 0) {
    L.jac0 = malloc((size_t)m * (size_t)np * sizeof *L.jac0);
    L.jac0_x = calloc((size_t)np, sizeof *L.jac0_x);
    L.batch_start = 1; /* optional: without the buffers the start is evaluated alone */
  }
  double *x = calloc((size_t)np + 1, sizeof *x), *fvec = malloc((size_t)m * sizeof *fvec);
  double *fjac = malloc((size_t)m * (size_t)(np > 0 ? np : 1) * sizeof *fjac);
  double *diag = calloc((size_t)np + 1, sizeof *diag), *qtf = calloc((size_t)np + 1, sizeof *qtf);
  double *wa1 = calloc((size_t)np + 1, sizeof *wa1), *wa2 = calloc((size_t)np + 1, sizeof *wa2);
  double *wa3 = calloc((size_t)np + 1, sizeof *wa3), *wa4 = malloc((size_t)m * sizeof *wa4);
  int *ipvt = calloc((size_t)np + 1, sizeof *ipvt);
  int rc = 0;
  if (!res->theta || !res->se || !res->corr || !res->at_bound || !res->nrmse_start || !res->nrmse ||
      !res->yhat || !L.yh || !L.rv || !L.theta || !L.jobs || !L.best_x || !x || !fvec || !fjac || !diag ||
      !qtf || !wa1 || !wa2 || !wa3 || !wa4 || !ipvt) {
    rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
    goto done;
  }
  for (int k = 0; k <= np; k++) {
    L.yh[k] = malloc((size_t)i1 * (size_t)nch * sizeof **L.yh);
    L.rv[k] = malloc((size_t)m * sizeof **L.rv);
    if (!L.yh[k] || !L.rv[k]) {
      rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
      goto done;
    }
  }
  for (int a = 0; a < np; a++) {
    x[a] = dt_fit_to_internal(&par[a], par[a].start);
    diag[a] = 1.0;
  }
  /* start */
  if (lm_fcn(&L, (int)m, np, x, fvec, NULL, (int)m, 1) < 0) {
    if (err) *err = L.err;
    rc = L.err.code ? L.err.code : DT_ERR_SOLVER;
    goto done;
  }
  res->chi2_start = L.best_chi2;
  dt_fit_nrmse(rec, L.yh[0], i0, i1, res->nrmse_start);
  res->nobs = m;
  res->loglik_start = dt_fit_loglik(rec, i0, i1, res->chi2_start);
  res->aic_start = 2.0 * noff - 2 * res->loglik_start;
  res->bic_start = noff * log((double)m) - 2 * res->loglik_start;
  if (np > 0) {
    int nfev = 0, njev = 0;
    int maxfev = o.max_fev > 0 ? o.max_fev : 60;
    double ftol = o.ftol > 0 ? o.ftol : 1e-6, xtol = o.xtol > 0 ? o.xtol : 1e-6;
    res->info = lmder(lm_fcn, &L, (int)m, np, x, fvec, fjac, (int)m, ftol, xtol, 0.0, maxfev, diag, 2, 1.0, 0,
                      &nfev, &njev, ipvt, qtf, wa1, wa2, wa3, wa4);
    res->nfev = nfev + 1;
    res->njev = njev;
    if (res->info == 0) {
      rc = dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "improper input to the minimiser");
      goto done;
    }
    memcpy(x, L.best_x, (size_t)np * sizeof *x);
  }
  res->chi2 = L.best_chi2;
  for (int a = 0; a < np; a++) res->theta[a] = dt_fit_to_physical(&par[a], x[a]);
  dt_fit_nrmse(rec, res->yhat, i0, i1, res->nrmse);
  res->k = np + noff;
  res->loglik = dt_fit_loglik(rec, i0, i1, res->chi2);
  res->aic = 2.0 * res->k - 2 * res->loglik;
  res->bic = res->k * log((double)m) - 2 * res->loglik;
  res->s2 = m > res->k ? res->chi2 / (double)(m - res->k) : NAN;
  for (int a = 0; a < np; a++) res->se[a] = NAN;
  for (int a = 0; a < np * np; a++) res->corr[a] = NAN;
  if (np > 0 && o.covariance) {
    if (central_jacobian(&L, x, fjac) == 0)
      res->rank = dt_fit_covariance(np, par, res->theta, fjac, m, res->s2, res->se, res->corr, res->at_bound);
  }
done:
  if (L.yh)
    for (int k = 0; k <= np; k++) free(L.yh[k]);
  if (L.rv)
    for (int k = 0; k <= np; k++) free(L.rv[k]);
  free(L.yh);
  free(L.rv);
  free(L.theta);
  free(L.jobs);
  free(L.best_x);
  free(L.last_x);
  free(L.last_f);
  free(L.jac0);
  free(L.jac0_x);
  free(x);
  free(fvec);
  free(fjac);
  free(diag);
  free(qtf);
  free(wa1);
  free(wa2);
  free(wa3);
  free(wa4);
  free(ipvt);
  res->nsim = L.nsim;
  res->wall = now_s() - t0;
  if (rc) {
    long ns = res->nsim;
    double w = res->wall;
    dt_fit_result_free(res);
    res->nsim = ns;
    res->wall = w;
  }
  return rc;
}

/* ================================================================ determination */

long dt_fit_determination(const dtDoc *doc, const dtRecording *rec, int np, const dtFitParam *par,
                          const double *theta, int nprobe, long i0, long i1, double rel, double dangle,
                          double chi2_ref, dtSimPool *pool, int nthreads, double *dchi2) {
  if (nprobe > np) nprobe = np;
  for (int k = 0; k < 2 * nprobe; k++) dchi2[k] = NAN;
  if (nprobe <= 0 || i1 <= i0 || i1 > rec->n) return 0;
  const size_t nr = (size_t)i1 * (size_t)rec->nch;
  dtSimJob *jobs = calloc((size_t)(2 * nprobe), sizeof *jobs);
  double *th = malloc((size_t)(2 * nprobe) * (size_t)np * sizeof *th);
  double *y = malloc((size_t)(2 * nprobe) * nr * sizeof *y);
  int *slot = malloc((size_t)(2 * nprobe) * sizeof *slot);
  long nsim = 0;
  if (!jobs || !th || !y || !slot) goto done;
  int nj = 0;
  for (int a = 0; a < nprobe; a++)
    for (int side = 0; side < 2; side++) {
      double s = side ? 1.0 : -1.0, v;
      if (par[a].tr == DT_TR_ANGLE)
        v = theta[a] + s * dangle;
      else
        v = theta[a] * (1.0 + s * rel);
      if (par[a].tr == DT_TR_LOGISTIC || par[a].tr == DT_TR_LOGLOGISTIC)
        v = fmin(fmax(v, par[a].lo), par[a].hi);
      if (par[a].tr == DT_TR_LOG || par[a].tr == DT_TR_LOGLOGISTIC) {
        if (!(v > 0)) continue;
      }
      if (!(fabs(v - theta[a]) > 1e-12 * fmax(fabs(theta[a]), 1e-300))) continue; /* pinned at a bound */
      double *t = th + (size_t)nj * (size_t)np;
      memcpy(t, theta, (size_t)np * sizeof *t);
      t[a] = v;
      jobs[nj] = (dtSimJob){
          .doc = doc, .np = np, .par = par, .theta = t, .rec = rec, .nrows = i1, .yhat = y + (size_t)nj * nr};
      slot[nj++] = 2 * a + side;
    }
  dt_sim_pool_run(pool, jobs, nj, nthreads);
  nsim = nj;
  for (int k = 0; k < nj; k++)
    if (!jobs[k].rc) dchi2[slot[k]] = dt_fit_chi2(rec, jobs[k].yhat, i0, i1, NULL, NULL) - chi2_ref;
done:
  free(jobs);
  free(th);
  free(y);
  free(slot);
  return nsim;
}
