/* dtsim: running a study: samples on threads, each row appended and flushed
 * to the results file as it finishes, --resume from what a stopped or
 * killed run left, the file rewritten sorted by sample at the end. */
#include "dt_study.h"

#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "../core/dt_file_write.h"

static int oom(dtError *err) { return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory"); }

static double now_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* ---------------------------------------------------------------- lines */

typedef struct {
  char *s;
  size_t n, cap;
} Buf;

static int put(Buf *b, const char *t) {
  size_t l = strlen(t);
  if (b->n + l + 1 > b->cap) {
    size_t nc = (b->cap ? 2 * b->cap : 256) + l;
    char *p = realloc(b->s, nc);
    if (!p) return -1;
    b->s = p;
    b->cap = nc;
  }
  memcpy(b->s + b->n, t, l + 1);
  b->n += l;
  return 0;
}

static int put_num(Buf *b, double v) {
  char t[40] = "";
  if (isfinite(v)) snprintf(t, sizeof t, "%.17g", v);
  return put(b, ",") || put(b, t);
}

/* A CSV field in quotes, quotes doubled, line breaks as blanks. */
static int put_quoted(Buf *b, const char *t) {
  if (put(b, ",\"")) return -1;
  for (; *t; t++) {
    char ch = *t;
    if (ch == '\n' || ch == '\r') ch = ' ';
    char c[3] = {ch, 0, 0};
    if (*t == '"') c[1] = '"';
    if (put(b, c)) return -1;
  }
  return put(b, "\"");
}

char *dt_study_sample(const dtStudy *s, long i, double *wall_s) {
  double t0 = now_s();
  const dtChecks *c = &s->ck;
  double *theta = malloc(((size_t)s->nin + 1) * sizeof *theta);
  dtCkResult *res = calloc((size_t)c->nres + 1, sizeof *res);
  Buf b = {0};
  char head[64];
  char *out = NULL;
  if (!theta || !res) goto done;
  dt_study_inputs(s, i, theta);
  dtError err;
  dt_error_clear(&err);
  int rc = dt_checks_run_sample(c, s->nin, (const char *const *)s->in_path, theta, res, &err);
  const char *why = rc ? err.msg : NULL;
  for (int r = 0; r < c->nres && !why; r++)
    if (res[r].status == DT_CK_ERROR) why = res[r].msg;
  snprintf(head, sizeof head, "%ld,%s", i, why ? "failed" : "ok");
  int bad = put(&b, head) || put_quoted(&b, why ? why : "");
  for (int k = 0; k < s->nin && !bad; k++) bad = put_num(&b, theta[k]);
  for (int r = 0; r < c->nres && !bad; r++)
    bad = put_num(&b, res[r].status == DT_CK_ERROR ? NAN : res[r].value);
  for (int r = 0; r < c->nres && !bad; r++) {
    if (c->ck[c->res[r].check].sense == DT_CK_NOLIMIT) continue;
    int st = res[r].status;
    bad = put_num(&b, st == DT_CK_PASS ? 1 : st == DT_CK_FAIL ? 0 : NAN);
  }
  if (!bad) {
    out = b.s;
    b.s = NULL;
  }
done:
  free(b.s);
  free(theta);
  free(res);
  if (wall_s) *wall_s = now_s() - t0;
  return out;
}

/* Split a results line: sample, status, error, then s->ncol numbers into v.
 * Returns the sample index, or -1 when the line is not a row of s. */
static long parse_line(const dtStudy *s, const char *line, double *v, int *status) {
  char *end;
  long i = strtol(line, &end, 10);
  if (end == line || *end != ',' || i < 0 || i >= s->nrow) return -1;
  const char *p = end + 1;
  if (!strncmp(p, "ok,", 3))
    *status = 0, p += 3;
  else if (!strncmp(p, "failed,", 7))
    *status = 1, p += 7;
  else
    return -1;
  if (*p != '"') return -1;
  for (p++; *p; p++) /* the quoted error */
    if (*p == '"') {
      if (p[1] == '"')
        p++;
      else
        break;
    }
  if (*p != '"') return -1;
  p++;
  for (int k = 0; k < s->ncol; k++) {
    if (*p != ',') return -1;
    p++;
    if (*p == ',' || *p == '\0') {
      v[k] = NAN;
      continue;
    }
    v[k] = strtod(p, &end);
    if (end == p) return -1;
    p = end;
  }
  return *p == '\0' ? i : -1;
}

/* ---------------------------------------------------------------- file */

static int rows_init(const dtStudy *s, dtStudyRows *r, dtError *err) {
  memset(r, 0, sizeof *r);
  r->n = s->nrow;
  r->line = calloc((size_t)r->n, sizeof *r->line);
  r->v = malloc((size_t)r->n * (size_t)(s->ncol ? s->ncol : 1) * sizeof *r->v);
  r->status = malloc((size_t)r->n * sizeof *r->status);
  if (!r->line || !r->v || !r->status) return oom(err);
  for (long i = 0; i < r->n; i++) r->status[i] = -1;
  for (long i = 0; i < r->n * s->ncol; i++) r->v[i] = NAN;
  return 0;
}

void dt_study_rows_free(dtStudyRows *r) {
  if (!r) return;
  for (long i = 0; r->line && i < r->n; i++) free(r->line[i]);
  free(r->line);
  free(r->v);
  free(r->status);
  memset(r, 0, sizeof *r);
}

static int keep(const dtStudy *s, dtStudyRows *rows, char *line) {
  int st;
  double *v = malloc((size_t)(s->ncol ? s->ncol : 1) * sizeof *v);
  long i = v ? parse_line(s, line, v, &st) : -1;
  if (i < 0 || rows->line[i]) {
    free(v);
    return -1;
  }
  memcpy(rows->v + (size_t)i * (size_t)s->ncol, v, (size_t)s->ncol * sizeof *v);
  free(v);
  rows->line[i] = line;
  rows->status[i] = st;
  rows->ndone++;
  rows->nfailed += st == 1;
  return 0;
}

static char *col_line(const dtStudy *s) {
  Buf b = {0};
  int bad = put(&b, "sample,status,error");
  for (int k = 0; k < s->ncol && !bad; k++) bad = put(&b, ",") || put(&b, s->col[k]);
  if (bad) {
    free(b.s);
    return NULL;
  }
  return b.s;
}

/* The rows a previous run of the same study left in f; the torn last line
 * of a killed run is cut off (*good: the length of the complete lines). */
static int read_rows(const dtStudy *s, FILE *f, const char *path, dtStudyRows *rows, long *good,
                     dtError *err) {
  char *line = NULL, *cols = col_line(s);
  size_t cap = 0;
  ssize_t n;
  long off = 0, ln = 0;
  int rc = cols ? 0 : oom(err);
  *good = 0;
  while (!rc && (n = getline(&line, &cap, f)) > 0) {
    ln++;
    if (line[n - 1] != '\n') break; /* torn: written when the run was killed */
    line[n - 1] = '\0';
    const char *want = ln == 1 ? s->header : ln == 2 ? cols : NULL;
    if (want && strcmp(line, want) != 0)
      rc = dt_error_set(err, DT_ERR_INPUT, path, (int)ln, 1, NULL,
                        "--resume: this results file is not of this study (expected '%.300s')", want);
    else if (!want) {
      char *copy = strdup(line);
      if (!copy)
        rc = oom(err);
      else if (keep(s, rows, copy)) {
        free(copy);
        rc = dt_error_set(err, DT_ERR_INPUT, path, (int)ln, 1, NULL,
                          "--resume: line %ld is not a row of this study (or repeats a sample)", ln);
      }
    }
    off += (long)n;
  }
  if (!rc && ln < 2 && off > 0)
    rc = dt_error_set(err, DT_ERR_INPUT, path, 1, 1, NULL, "--resume: no header line");
  *good = off;
  rows->nkept = rows->ndone;
  free(line);
  free(cols);
  return rc;
}

FILE *dt_study_open(const dtStudy *s, const char *path, int resume, dtStudyRows *rows, dtError *err) {
  if (rows_init(s, rows, err)) return NULL;
  FILE *f = resume ? fopen(path, "r+") : NULL;
  if (f) {
    long good;
    if (read_rows(s, f, path, rows, &good, err)) {
      fclose(f);
      return NULL;
    }
    if (good == 0) { /* an empty file: start it */
      fclose(f);
      f = NULL;
    } else if (fflush(f) || ftruncate(fileno(f), good) || fseek(f, 0, SEEK_END)) {
      dt_error_set(err, DT_ERR_IO, path, 0, 0, NULL, "cannot write '%s': %s", path, strerror(errno));
      fclose(f);
      return NULL;
    }
    if (f) return f;
  } else if (resume && errno != ENOENT) {
    dt_error_set(err, DT_ERR_IO, path, 0, 0, NULL, "cannot read '%s': %s", path, strerror(errno));
    return NULL;
  }
  char *cols = col_line(s);
  if (!cols) {
    oom(err);
    return NULL;
  }
  f = fopen(path, "w");
  if (!f || fprintf(f, "%s\n%s\n", s->header, cols) < 0 || fflush(f)) {
    dt_error_set(err, DT_ERR_IO, path, 0, 0, NULL, "cannot write '%s': %s", path, strerror(errno));
    if (f) fclose(f);
    f = NULL;
  }
  free(cols);
  return f;
}

int dt_study_record(const dtStudy *s, FILE *f, dtStudyRows *rows, long i, char *line, dtError *err) {
  /* a row that reached the file survives a kill -9 of the process */
  if (fputs(line, f) < 0 || fputc('\n', f) == EOF || fflush(f))
    return dt_error_set(err, DT_ERR_IO, NULL, 0, 0, NULL, "cannot append sample %ld to the results: %s", i,
                        strerror(errno));
  if (keep(s, rows, line)) {
    free(line);
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "sample %ld: malformed row", i);
  }
  return 0;
}

typedef struct {
  const dtStudy *s;
  const dtStudyRows *rows;
} SortedCtx;

static int write_sorted(FILE *f, const void *ctx) {
  const SortedCtx *c = ctx;
  char *cols = col_line(c->s);
  if (!cols) return -1;
  int bad = fprintf(f, "%s\n%s\n", c->s->header, cols) < 0;
  free(cols);
  for (long i = 0; i < c->rows->n && !bad; i++)
    if (c->rows->line[i]) bad = fputs(c->rows->line[i], f) < 0 || fputc('\n', f) == EOF;
  return bad;
}

int dt_study_finish(const dtStudy *s, FILE *f, const char *path, dtStudyRows *rows, dtError *err) {
  if (f && fclose(f))
    return dt_error_set(err, DT_ERR_IO, path, 0, 0, NULL, "cannot write '%s': %s", path, strerror(errno));
  /* a device or FIFO got the rows as they came: nothing to rewrite */
  char *target = dt_file_resolve(path);
  int kind = DT_FILE_REGULAR;
  if (target) dt_file_kind(target, &kind);
  free(target);
  if (kind == DT_FILE_SPECIAL) return 0;
  SortedCtx ctx = {s, rows};
  return dt_file_write(path, write_sorted, &ctx, err);
}

/* ---------------------------------------------------------------- threads */

struct dtStudyExec {
  const dtStudy *s;
  const dtStudyRunOptions *o;
  dtStudyRows *rows;
  const char *path;
  FILE *f;
  pthread_mutex_t lock;
  long next;
  int stop, rc;
  dtError err;
  double t0;
};

dtStudyExec *dt_study_exec_new(const dtStudy *s, const char *path, const dtStudyRunOptions *o,
                               dtStudyRows *rows, dtError *err) {
  dtStudyExec *x = calloc(1, sizeof *x);
  if (!x) {
    oom(err);
    return NULL;
  }
  *x = (dtStudyExec){.s = s, .o = o, .rows = rows, .path = path, .t0 = now_s()};
  dt_error_clear(&x->err);
  if (!(x->f = dt_study_open(s, path, o->resume, rows, err))) {
    free(x);
    return NULL;
  }
  pthread_mutex_init(&x->lock, NULL);
  return x;
}

long dt_study_exec_next(dtStudyExec *x) {
  pthread_mutex_lock(&x->lock);
  if (!x->stop && x->o->cancel && x->o->cancel(x->o->cancel_ctx)) x->stop = x->rows->stopped = 1;
  while (!x->stop && x->next < x->s->nrow && x->rows->line[x->next]) x->next++;
  long i = x->stop || x->next >= x->s->nrow ? -1 : x->next++;
  pthread_mutex_unlock(&x->lock);
  return i;
}

void dt_study_exec_done(dtStudyExec *x, long i, char *line, double wall_s) {
  pthread_mutex_lock(&x->lock);
  x->rows->sim_s += wall_s;
  if (!line) {
    if (!x->rc) x->rc = oom(&x->err);
    x->stop = 1;
  } else if (x->rc) {
    free(line);
  } else if (dt_study_record(x->s, x->f, x->rows, i, line, &x->err)) {
    x->rc = x->err.code;
    x->stop = 1;
  }
  if (x->o->progress) x->o->progress(x->o->progress_ctx, x->rows->ndone, x->s->nrow, now_s() - x->t0);
  pthread_mutex_unlock(&x->lock);
}

void *dt_study_exec_work(void *arg) {
  dtStudyExec *x = arg;
  long i;
  /* each row goes to dt_study_exec_done, which records (keeps) or frees it */
  while ((i = dt_study_exec_next(x)) >= 0) { // NOLINT(clang-analyzer-unix.Malloc)
    double w;
    char *line = dt_study_sample(x->s, i, &w);
    dt_study_exec_done(x, i, line, w);
  }
  return NULL;
}

int dt_study_exec_finish(dtStudyExec *x, dtError *err) {
  int rc = x->rc;
  dtStudyRows *rows = x->rows;
  rows->wall_s = now_s() - x->t0;
  rows->stopped = rows->stopped && rows->ndone < x->s->nrow;
  if (rc) {
    fclose(x->f);
    *err = x->err;
  } else if (rows->stopped) {
    if (fclose(x->f)) rc = dt_error_set(err, DT_ERR_IO, x->path, 0, 0, NULL, "cannot write '%s'", x->path);
  } else {
    rc = dt_study_finish(x->s, x->f, x->path, rows, err);
  }
  pthread_mutex_destroy(&x->lock);
  free(x);
  return rc;
}

int dt_study_run(const dtStudy *s, const char *path, const dtStudyRunOptions *o, dtStudyRows *rows,
                 dtError *err) {
  dtStudyExec *x = dt_study_exec_new(s, path, o, rows, err);
  if (!x) return err->code ? err->code : DT_ERR_IO;
  int nt = o->nthreads < 1 ? 1 : o->nthreads > 64 ? 64 : o->nthreads;
  pthread_t th[64];
  int started = 0;
  for (int i = 1; i < nt; i++)
    if (pthread_create(&th[started], NULL, dt_study_exec_work, x) == 0) started++;
  dt_study_exec_work(x); /* the calling thread works too */
  for (int i = 0; i < started; i++) pthread_join(th[i], NULL);
  return dt_study_exec_finish(x, err);
}
