/* dtsim: time signals (loads, clutch engagement). Forms as in the MSL
 * Blocks.Sources: sine = offset + (t < t0 ? 0 : amp*sin(2 pi f (t-t0) + phase)),
 * step = offset + (t < t0 ? 0 : height), ramp = offset, then linear to
 * offset + height over duration; harmonics are cosines (the core schema). */
#include "dt_signal.h"

#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dt_csv.h"

static int add_term(dtSignal *s, dtSignalTerm t, dtError *err) {
  dtSignalTerm *nt = realloc(s->terms, (size_t)(s->n + 1) * sizeof *nt);
  if (!nt) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  s->terms = nt;
  t.of = -1; /* angle terms: resolved later (dt_signal_resolve) */
  s->terms[s->n++] = t;
  return 0;
}

/* The keys of each form with their units (NULL: the signal's own unit),
 * indexed by dtSignalKind; a term's a[i] holds key i. */
static const char *const form_keys[][7] = {
    [DT_SIG_HARMONIC] = {"freq", "amp", "phase", NULL},
    [DT_SIG_STEP] = {"t0", "height", "offset", NULL},
    [DT_SIG_SINE] = {"amp", "freq", "phase", "offset", "t0", NULL},
    [DT_SIG_RAMP] = {"height", "duration", "t0", "offset", NULL},
    [DT_SIG_PULSE] = {"amp", "width", "period", "offset", "t0", "count", NULL},
    [DT_SIG_ORDER] = {"order", "amp", "phase", NULL},
    [DT_SIG_ANGLE_TABLE] = {NULL},
};
static const char *const form_units[][6] = {
    [DT_SIG_HARMONIC] = {"Hz", NULL, "rad"},           [DT_SIG_STEP] = {"s", NULL, NULL},
    [DT_SIG_SINE] = {NULL, "Hz", "rad", NULL, "s"},    [DT_SIG_RAMP] = {NULL, "s", "s", NULL},
    [DT_SIG_PULSE] = {NULL, "1", "s", NULL, "s", "1"},
    [DT_SIG_ORDER] = {"1", NULL, "rad"},
};

/* dst = prefix "." part (or part alone), truncated to the term's path size. */
static void join_path(char *dst, size_t n, const char *prefix, const char *part) {
  snprintf(dst, n, "%s%s%s", prefix, prefix[0] && part[0] ? "." : "", part);
}

void dt_signal_free(dtSignal *s) {
  if (!s) return;
  for (int i = 0; i < s->n; i++) {
    free(s->terms[i].tt);
    free(s->terms[i].yy);
    free(s->terms[i].of_name);
  }
  free(s->terms);
  s->terms = NULL;
  s->n = 0;
}

int dt_signal_const(dtSignal *s, double v) {
  memset(s, 0, sizeof *s);
  dtSignalTerm t = {.kind = DT_SIG_CONST};
  t.a[0] = v;
  return add_term(s, t, NULL);
}

int dt_signal_copy(dtSignal *dst, const dtSignal *src) {
  memset(dst, 0, sizeof *dst);
  if (src->n == 0) return 0;
  dst->terms = calloc((size_t)src->n, sizeof *dst->terms);
  if (!dst->terms) return DT_ERR_MEMORY;
  dst->n = src->n;
  for (int i = 0; i < src->n; i++) {
    dst->terms[i] = src->terms[i];
    dst->terms[i].tt = dst->terms[i].yy = NULL;
    dst->terms[i].of_name = NULL;
    if (src->terms[i].of_name && !(dst->terms[i].of_name = strdup(src->terms[i].of_name))) {
      dt_signal_free(dst);
      return DT_ERR_MEMORY;
    }
    if (src->terms[i].kind == DT_SIG_TABLE || src->terms[i].kind == DT_SIG_ANGLE_TABLE) {
      size_t nb = (size_t)src->terms[i].nt * sizeof(double);
      dst->terms[i].tt = malloc(nb);
      dst->terms[i].yy = malloc(nb);
      if (!dst->terms[i].tt || !dst->terms[i].yy) {
        dt_signal_free(dst);
        return DT_ERR_MEMORY;
      }
      memcpy(dst->terms[i].tt, src->terms[i].tt, nb);
      memcpy(dst->terms[i].yy, src->terms[i].yy, nb);
    }
  }
  return 0;
}

/* Read the fields of a sub-map ({step: {...}} etc.) into t->a: the keys of
 * t->kind, in the signal's unit un where form_units says NULL; defaults
 * dflt[i]; required when req[i]. */
static int read_fields(const dtNode *n, const char *form, dtSignalTerm *t, const char *un, const double *dflt,
                       const int *req, dtUnits *u, const char *elem, dtError *err) {
  const char *const *keys = form_keys[t->kind];
  if (n->kind != DT_NODE_MAP)
    return dt_node_error(n, err, elem, "'%s' must be a map of its parameters", form);
  char what[96];
  snprintf(what, sizeof what, "signal '%s'", form);
  int rc = dt_node_check_keys(n, keys, what, elem, err);
  if (rc) return rc;
  for (int i = 0; keys[i]; i++) {
    const dtNode *v = dt_node_get(n, keys[i]);
    t->a[i] = dflt[i];
    if (!v) {
      if (req[i]) return dt_node_error(n, err, elem, "signal '%s': missing required key '%s'", form, keys[i]);
      continue;
    }
    char w[64];
    snprintf(w, sizeof w, "%s.%s", form, keys[i]);
    const char *unit = form_units[t->kind][i] ? form_units[t->kind][i] : un;
    if ((rc = dt_units_value(u, v, unit, &t->a[i], w, elem, err))) return rc;
  }
  return 0;
}

/* 1 if the absolute, resolved path p lies in directory d's tree. */
static int inside(const char *p, const char *d) {
  size_t n = strlen(d);
  if (n == 1 && d[0] == '/') return 1;
  return strncmp(p, d, n) == 0 && (p[n] == '/' || p[n] == '\0');
}

/* realpath of p; for a file that does not exist, that of its deepest
 * existing directory with the rest appended, so that the rule also applies
 * to missing files (a message must not tell whether /etc/x exists).  A rest
 * with ".." resolves to "/.." (outside everything).  NULL: out of memory. */
static char *resolve(const char *p) {
  char *real = realpath(p, NULL);
  if (real || errno == ENOMEM) return real;
  char *head = strdup(p);
  if (!head) return NULL;
  char *rest = NULL;
  while (!real) {
    char *slash = strrchr(head, '/');
    if (slash == head) slash = NULL; /* "/x": the root */
    if (slash) *slash = '\0';
    rest = (char *)p + (slash ? (size_t)(slash - head) : 0);
    real = realpath(slash ? head : (*p == '/' ? "/" : "."), NULL);
    if (!real && (!slash || errno == ENOMEM)) break;
  }
  free(head);
  if (!real) return errno == ENOMEM ? NULL : strdup("/..");
  if (*rest == '/') rest++;
  int up = strstr(rest, "..") != NULL;
  size_t n = strlen(real) + strlen(rest) + 2;
  char *out = malloc(n);
  if (out) snprintf(out, n, "%s/%s", up ? "/.." : real, up ? "" : rest);
  free(real);
  return out;
}

/* The table file's path (joined to the model's directory) into path, after
 * checking where it resolves to: a model file from a pull request must not
 * read /etc/passwd or another user's data.  A file that does not resolve is
 * left to dt_table_read to report (it cannot open it either). */
static int table_path(const dtFiles *fs, const dtNode *f, const char *fname, char *path, size_t size,
                      const char *elem, dtError *err) {
  char q[DT_QUOTE_BUF];
  const char *dir = fs && fs->dir && *fs->dir ? fs->dir : NULL;
  if (!fname[0]) return dt_node_error(f, err, elem, "'table' needs a file name");
  int n =
      fname[0] == '/' || !dir ? snprintf(path, size, "%s", fname) : snprintf(path, size, "%s/%s", dir, fname);
  if (n < 0 || (size_t)n >= size)
    return dt_node_error(f, err, elem, "table file name %s is too long",
                         dt_quote(fname, strlen(fname), q, sizeof q));
  char *real = resolve(path);
  if (!real) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, elem, "out of memory");
  char *home = realpath(dir ? dir : ".", NULL);
  int ok = home && inside(real, home);
  for (size_t i = 0; !ok && fs && i < fs->ndata; i++) ok = inside(real, fs->data[i]);
  free(real);
  free(home);
  if (ok) return 0;
  return dt_node_error(f, err, elem,
                       "table file %s is outside the model file's directory and every data path: a table "
                       "must be inside the model's directory tree (after symlinks) or a directory given with "
                       "--data-path DIR or DTSIM_DATA_PATH",
                       dt_quote(fname, strlen(fname), q, sizeof q));
}

static int parse_table(dtSignal *s, const dtNode *map, const dtFiles *fs, const char *elem, dtError *err) {
  const dtNode *f = dt_node_get(map, "table"), *c = dt_node_get(map, "column");
  const dtNode *ac = dt_node_get(map, "angle_column");
  const char *fname, *cname, *xname = "time"; /* the abscissa: time, or the angle of `of` */
  int rc;
  if (ac && (rc = dt_node_string(ac, &xname, "'angle_column'", elem, err))) return rc;
  if (!ac && dt_node_get(map, "of")) xname = "angle";
  if ((rc = dt_node_string(f, &fname, "'table'", elem, err))) return rc;
  if (!c) return dt_node_error(map, err, elem, "a 'table' signal needs 'column: NAME'");
  if ((rc = dt_node_string(c, &cname, "'column'", elem, err))) return rc;
  char path[PATH_MAX];
  if ((rc = table_path(fs, f, fname, path, sizeof path, elem, err))) return rc;
  dtError terr;
  dt_error_clear(&terr);
  dtTable *t = dt_table_read(path, &terr);
  if (!t) {
    char buf[1400];
    dt_error_format(&terr, buf, sizeof buf);
    if (terr.code == DT_ERR_MEMORY) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, elem, "%s", buf);
    return dt_node_error(f, err, elem, "table file: %s", buf);
  }
  int it = dt_table_col(t, xname), ic = dt_table_col(t, cname);
  if (it < 0 || ic < 0) {
    char cols[400] = "";
    /* names are printable (dt_table_read checks); each shown cut at DT_QUOTE_MAX */
    for (int k = 0, len = 0; k < t->ncol && len < (int)sizeof cols - 80; k++)
      len +=
          snprintf(cols + len, sizeof cols - (size_t)len, "%s%.*s", k ? ", " : "", DT_QUOTE_MAX, t->names[k]);
    dt_node_error(it < 0 ? (ac ? ac : f) : c, err, elem, "table '%s' has no %s column '%s' (it has: %s)",
                  path, it < 0 ? (dt_node_get(map, "of") ? "angle" : "time") : "data", it < 0 ? xname : cname,
                  cols);
    dt_table_free(t);
    return DT_ERR_INPUT;
  }
  if (t->nrow < 1) {
    dt_node_error(f, err, elem, "table '%s' has a header but no data rows", path);
    dt_table_free(t);
    return DT_ERR_INPUT;
  }
  dtSignalTerm term = {.kind = DT_SIG_TABLE, .nt = t->nrow};
  term.tt = malloc((size_t)t->nrow * sizeof(double));
  term.yy = malloc((size_t)t->nrow * sizeof(double));
  if (!term.tt || !term.yy) {
    free(term.tt);
    free(term.yy);
    dt_table_free(t);
    return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, elem, "out of memory");
  }
  for (int r = 0; r < t->nrow; r++) {
    term.tt[r] = t->data[(size_t)r * (size_t)t->ncol + (size_t)it];
    term.yy[r] = t->data[(size_t)r * (size_t)t->ncol + (size_t)ic];
    if (r > 0 && term.tt[r] < term.tt[r - 1]) {
      dt_node_error(f, err, elem, "table '%s': %s is not increasing at data row %d (%g after %g)", path,
                    xname, r + 1, term.tt[r], term.tt[r - 1]);
      free(term.tt);
      free(term.yy);
      dt_table_free(t);
      return DT_ERR_INPUT;
    }
  }
  dt_table_free(t);
  if ((rc = add_term(s, term, err))) {
    free(term.tt);
    free(term.yy);
  }
  return rc;
}

/* The `of: INERTIA` of an angle term (name kept until the model resolves it);
 * only a torque may follow a shaft's angle. */
static int parse_of(dtSignalTerm *t, const dtNode *of, const char *un, const char *elem, dtError *err) {
  const char *name;
  int rc;
  if (strcmp(un, "N.m") != 0)
    return dt_node_error(of, err, elem,
                         "'of' (a torque that follows a shaft's angle) is allowed only in a load's torque");
  if ((rc = dt_node_string(of, &name, "'of' (an inertia name)", elem, err))) return rc;
  if (!(t->of_name = strdup(name)))
    return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, elem, "out of memory");
  t->line = of->line;
  t->column = of->column;
  return 0;
}

/* One harmonic {freq, amp, phase} of time or {order, amp, phase, of} of an angle. */
static int parse_harmonic(dtSignal *s, const dtNode *h, dtUnits *u, const char *un, const char *elem,
                          const char *path, dtError *err) {
  static const char *const hk[] = {"freq", "order", "amp", "phase", "of", NULL};
  int rc;
  if (h->kind != DT_NODE_MAP)
    return dt_node_error(h, err, elem, "'harmonics' must be a map of its parameters");
  if ((rc = dt_node_check_keys(h, hk, "signal 'harmonics'", elem, err))) return rc;
  const dtNode *fr = dt_node_get(h, "freq"), *od = dt_node_get(h, "order"), *of = dt_node_get(h, "of");
  const dtNode *am = dt_node_get(h, "amp"), *ph = dt_node_get(h, "phase");
  if (fr && (od || of))
    return dt_node_error(od ? od : of, err, elem,
                         "signal 'harmonics': give 'freq' (a harmonic of time) or 'order' and 'of' (of a "
                         "shaft's angle), not both");
  if (!od && of)
    return dt_node_error(of, err, elem, "signal 'harmonics': 'of' needs 'order' (events per revolution)");
  if (!fr && !od)
    return dt_node_error(h, err, elem,
                         "signal 'harmonics': missing required key 'freq' (or 'order' with 'of')");
  if (od && !of)
    return dt_node_error(
        od, err, elem, "signal 'harmonics': 'order' needs 'of: INERTIA' (the shaft whose angle it follows)");
  if (!am) return dt_node_error(h, err, elem, "signal 'harmonics': missing required key 'amp'");
  dtSignalTerm t = {.kind = fr ? DT_SIG_HARMONIC : DT_SIG_ORDER};
  snprintf(t.path, sizeof t.path, "%s", path);
  if ((rc = dt_units_value(u, fr ? fr : od, fr ? "Hz" : "1", &t.a[0],
                           fr ? "harmonics.freq" : "harmonics.order", elem, err)) ||
      (rc = dt_units_value(u, am, un, &t.a[1], "harmonics.amp", elem, err)) ||
      (ph && (rc = dt_units_value(u, ph, "rad", &t.a[2], "harmonics.phase", elem, err))))
    return rc;
  if (od && !(isfinite(t.a[0]) && t.a[0] > 0))
    return dt_node_error(od, err, elem, "signal 'harmonics': 'order' must be > 0, got %g", t.a[0]);
  if (of && (rc = parse_of(&t, of, un, elem, err))) return rc;
  if ((rc = add_term(s, t, err))) free(t.of_name);
  return rc;
}

/* The last term (a table just read) as a table of an angle: `of`, the
 * angle unit, a span > 0 (one cycle). */
static int angle_table(dtSignal *s, const dtNode *n, dtUnits *u, const char *un, const char *elem,
                       dtError *err) {
  dtSignalTerm *t = &s->terms[s->n - 1];
  const dtNode *au = dt_node_get(n, "angle_unit");
  double f = 1.0;
  int rc;
  if ((rc = parse_of(t, dt_node_get(n, "of"), un, elem, err))) return rc;
  if (au) {
    const char *us;
    char expr[96];
    if ((rc = dt_node_string(au, &us, "'angle_unit'", elem, err))) return rc;
    /* the usual short names UDUNITS-2 does not know */
    snprintf(expr, sizeof expr, "1 %.80s",
             strcmp(us, "deg") == 0   ? "degree"
             : strcmp(us, "rev") == 0 ? "revolution"
                                      : us);
    dtError e2;
    dt_error_clear(&e2);
    if (dt_units_parse(u, expr, "rad", &f, &e2) || !(f > 0))
      return dt_node_error(
          au, err, elem,
          "'angle_unit' must be a unit of angle (rad, deg or degree, rev or revolution), got '%s'", us);
  }
  for (int k = 0; k < t->nt; k++) t->tt[k] *= f;
  t->kind = DT_SIG_ANGLE_TABLE;
  if (t->nt < 2 || !(t->tt[t->nt - 1] > t->tt[0]))
    return dt_node_error(dt_node_get(n, "table"), err, elem,
                         "a table of an angle needs at least two rows over a span > 0 (one cycle), got %d",
                         t->nt);
  return 0;
}

static int parse_one(dtSignal *s, const dtNode *n, dtUnits *u, const char *un, const dtFiles *files,
                     const char *what, const char *elem, const char *prefix, dtError *err) {
  int rc;
  if (n->kind == DT_NODE_SCALAR) {
    dtSignalTerm t = {.kind = DT_SIG_CONST};
    join_path(t.path, sizeof t.path, prefix, "");
    if ((rc = dt_units_value(u, n, un, &t.a[0], what, elem, err))) return rc;
    return add_term(s, t, err);
  }
  if (n->kind == DT_NODE_SEQ) {
    for (size_t i = 0; i < n->n; i++) {
      char idx[24], sub[48];
      snprintf(idx, sizeof idx, "%zu", i);
      join_path(sub, sizeof sub, prefix, idx);
      if ((rc = parse_one(s, n->items[i], u, un, files, what, elem, sub, err))) return rc;
    }
    return 0;
  }
  /* a torque may follow a shaft's angle; other signals (engagement) may not */
  static const char *const keys[] = {"mean",  "harmonics", "step", "sine",         "ramp",       "pulse",
                                     "table", "column",    "of",   "angle_column", "angle_unit", NULL};
  static const char *const time_keys[] = {"mean",  "harmonics", "step",   "sine", "ramp",
                                          "pulse", "table",     "column", NULL};
  char w[128];
  snprintf(w, sizeof w, "%s", what);
  if ((rc = dt_node_check_keys(n, strcmp(un, "N.m") == 0 ? keys : time_keys, w, elem, err))) return rc;
  if (n->n == 0) return dt_node_error(n, err, elem, "%s: empty signal map", what);
  const dtNode *v;
  if ((v = dt_node_get(n, "mean"))) {
    dtSignalTerm t = {.kind = DT_SIG_CONST};
    join_path(t.path, sizeof t.path, prefix, "mean");
    if ((rc = dt_units_value(u, v, un, &t.a[0], "mean", elem, err))) return rc;
    if ((rc = add_term(s, t, err))) return rc;
  }
  if ((v = dt_node_get(n, "harmonics"))) {
    if (v->kind != DT_NODE_SEQ)
      return dt_node_error(v, err, elem,
                           "'harmonics' must be a list of {freq, amp, phase} or {order, amp, phase, of}");
    for (size_t i = 0; i < v->n; i++) {
      char part[40], path[48];
      snprintf(part, sizeof part, "harmonics.%zu", i);
      join_path(path, sizeof path, prefix, part);
      if ((rc = parse_harmonic(s, v->items[i], u, un, elem, path, err))) return rc;
    }
  }
  if ((v = dt_node_get(n, "step"))) {
    static const double d[] = {0, 0, 0};
    static const int r[] = {0, 1, 0};
    dtSignalTerm t = {.kind = DT_SIG_STEP};
    join_path(t.path, sizeof t.path, prefix, "step");
    if ((rc = read_fields(v, "step", &t, un, d, r, u, elem, err))) return rc;
    if ((rc = add_term(s, t, err))) return rc;
  }
  if ((v = dt_node_get(n, "sine"))) {
    static const double d[] = {0, 0, 0, 0, 0};
    static const int r[] = {1, 1, 0, 0, 0};
    dtSignalTerm t = {.kind = DT_SIG_SINE};
    join_path(t.path, sizeof t.path, prefix, "sine");
    if ((rc = read_fields(v, "sine", &t, un, d, r, u, elem, err))) return rc;
    if ((rc = add_term(s, t, err))) return rc;
  }
  if ((v = dt_node_get(n, "ramp"))) {
    static const double d[] = {0, 0, 0, 0};
    static const int r[] = {1, 1, 0, 0};
    dtSignalTerm t = {.kind = DT_SIG_RAMP};
    join_path(t.path, sizeof t.path, prefix, "ramp");
    if ((rc = read_fields(v, "ramp", &t, un, d, r, u, elem, err))) return rc;
    dtError e2;
    if (dt_signal_param_check(&t, 1, t.a[1], &e2)) return dt_node_error(v, err, elem, "%s", e2.msg);
    if ((rc = add_term(s, t, err))) return rc;
  }
  if ((v = dt_node_get(n, "pulse"))) {
    static const double d[] = {0, 50, 0, 0, 0, -1};
    static const int r[] = {1, 0, 1, 0, 0, 0};
    dtSignalTerm t = {.kind = DT_SIG_PULSE};
    join_path(t.path, sizeof t.path, prefix, "pulse");
    if ((rc = read_fields(v, "pulse", &t, un, d, r, u, elem, err))) return rc;
    dtError e2;
    static const int order[] = {2, 1}; /* the period first, as the messages always did */
    for (int k = 0; k < 2; k++)
      if (dt_signal_param_check(&t, order[k], t.a[order[k]], &e2))
        return dt_node_error(v, err, elem, "%s", e2.msg);
    if ((rc = add_term(s, t, err))) return rc;
  }
  if (dt_node_get(n, "table")) {
    if ((rc = parse_table(s, n, files, elem, err))) return rc;
    if (dt_node_get(n, "of") && (rc = angle_table(s, n, u, un, elem, err))) return rc;
  } else if ((v = dt_node_get(n, "column"))) {
    return dt_node_error(v, err, elem, "'column' needs 'table: FILE'");
  }
  if (!dt_node_get(n, "table") && (v = dt_node_get(n, "of")))
    return dt_node_error(v, err, elem,
                         "'of' here needs 'table: FILE' (a table of torque against the angle); a "
                         "harmonic of an angle goes in 'harmonics' as {order, amp, phase, of}");
  if (!dt_node_get(n, "of") && ((v = dt_node_get(n, "angle_column")) || (v = dt_node_get(n, "angle_unit"))))
    return dt_node_error(v, err, elem, "'%s' needs 'of: INERTIA' (the shaft whose angle the table follows)",
                         v == dt_node_get(n, "angle_column") ? "angle_column" : "angle_unit");
  return 0;
}

const char *dt_signal_slot_key(const dtSignalTerm *t, int slot) {
  if (t->kind == DT_SIG_CONST) return slot == 0 ? "" : NULL;
  if (t->kind == DT_SIG_TABLE || t->kind == DT_SIG_ANGLE_TABLE || slot < 0 || slot >= 7) return NULL;
  return form_keys[t->kind][slot];
}

int dt_signal_param_check(const dtSignalTerm *t, int slot, double v, dtError *err) {
  if (!isfinite(v))
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "must be a finite number, got %g", v);
  if (t->kind == DT_SIG_ORDER && slot == 0 && !(v > 0))
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "signal 'harmonics': 'order' must be > 0, got %g", v);
  if (t->kind == DT_SIG_RAMP && slot == 1 && v < 0)
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "ramp: 'duration' must be >= 0");
  if (t->kind == DT_SIG_PULSE && slot == 2 && v <= 0)
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "pulse: 'period' must be > 0");
  if (t->kind == DT_SIG_PULSE && slot == 1 && (v <= 0 || v > 100))
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "pulse: 'width' is a percentage in (0, 100]");
  return 0;
}

int dt_signal_param(const dtSignal *s, const char *path, const char *value_unit, int *term, int *slot,
                    const char **unit, dtError *err) {
  char have[600] = "";
  for (int i = 0; i < s->n; i++) {
    const dtSignalTerm *t = &s->terms[i];
    size_t lp = strlen(t->path);
    if (t->kind == DT_SIG_CONST) {
      if (strcmp(path, t->path) == 0) {
        *term = i, *slot = 0, *unit = value_unit;
        return 0;
      }
      if (strlen(have) < sizeof have - 60)
        snprintf(have + strlen(have), sizeof have - strlen(have), "%s'%s'", have[0] ? ", " : "",
                 t->path[0] ? t->path : "(the number itself)");
      continue;
    }
    if (t->kind == DT_SIG_TABLE || t->kind == DT_SIG_ANGLE_TABLE) continue;
    const char *const *keys = form_keys[t->kind];
    int under = strncmp(path, t->path, lp) == 0 && (lp == 0 || path[lp] == '.');
    for (int k = 0; keys[k]; k++) {
      if (under && strcmp(path + lp + (lp ? 1 : 0), keys[k]) == 0) {
        *term = i, *slot = k;
        *unit = form_units[t->kind][k] ? form_units[t->kind][k] : value_unit;
        return 0;
      }
      if (strlen(have) < sizeof have - 60)
        snprintf(have + strlen(have), sizeof have - strlen(have), "%s'%s%s%s'", have[0] ? ", " : "", t->path,
                 lp ? "." : "", keys[k]);
    }
  }
  return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "the signal has no parameter '%s'%s%s%s", path,
                      have[0] ? " (it has: " : "", have, have[0] ? ")" : "");
}

int dt_signal_parse(dtSignal *s, const dtNode *n, dtUnits *u, const char *si_unit, const dtFiles *files,
                    const char *what, const char *elem, dtError *err) {
  memset(s, 0, sizeof *s);
  int rc = parse_one(s, n, u, si_unit, files, what, elem, "", err);
  if (rc) dt_signal_free(s);
  return rc;
}

static double table_eval(const dtSignalTerm *t, double x) {
  if (x <= t->tt[0]) return t->yy[0];
  if (x >= t->tt[t->nt - 1]) return t->yy[t->nt - 1];
  int lo = 0, hi = t->nt - 1; /* tt[lo] <= x < tt[hi] */
  while (hi - lo > 1) {
    int mid = (lo + hi) / 2;
    if (t->tt[mid] <= x)
      lo = mid;
    else
      hi = mid;
  }
  double dt = t->tt[hi] - t->tt[lo];
  if (dt <= 0) return t->yy[hi];
  return t->yy[lo] + (t->yy[hi] - t->yy[lo]) * (x - t->tt[lo]) / dt;
}

static double term_eval(const dtSignalTerm *s, double t) {
  const double *a = s->a;
  switch (s->kind) {
    case DT_SIG_CONST: return a[0];
    case DT_SIG_HARMONIC: return a[1] * cos(2 * M_PI * a[0] * t + a[2]);
    case DT_SIG_STEP: return a[2] + (t < a[0] ? 0.0 : a[1]);
    case DT_SIG_SINE: return a[3] + (t < a[4] ? 0.0 : a[0] * sin(2 * M_PI * a[1] * (t - a[4]) + a[2]));
    case DT_SIG_RAMP:
      if (t < a[2]) return a[3];
      if (t >= a[2] + a[1]) return a[3] + a[0];
      return a[3] + a[0] * (t - a[2]) / a[1];
    case DT_SIG_PULSE: {
      if (t < a[4]) return a[3];
      double k = floor((t - a[4]) / a[2]);
      if (a[5] >= 0 && k >= a[5]) return a[3];
      double tin = t - a[4] - k * a[2];
      return a[3] + (tin < a[1] / 100.0 * a[2] ? a[0] : 0.0);
    }
    case DT_SIG_TABLE: return table_eval(s, t);
    case DT_SIG_ORDER:
    case DT_SIG_ANGLE_TABLE: return 0.0; /* of an angle: dt_signal_angle_term */
  }
  return 0.0;
}

double dt_signal_angle_term(const dtSignalTerm *s, double theta, double *dv) {
  const double *a = s->a;
  double d = 0.0, v = 0.0;
  if (s->kind == DT_SIG_ORDER) {
    double x = a[0] * theta + a[2];
    v = a[1] * cos(x);
    d = -a[1] * a[0] * sin(x);
  } else if (s->kind == DT_SIG_ANGLE_TABLE) {
    /* periodic over the span: theta mapped into [tt[0], tt[nt-1]) */
    double t0 = s->tt[0], P = s->tt[s->nt - 1] - t0, x = theta - P * floor((theta - t0) / P);
    if (x < t0) x = t0;
    int lo = 0, hi = s->nt - 1; /* tt[lo] <= x < tt[hi] */
    while (hi - lo > 1) {
      int mid = (lo + hi) / 2;
      if (s->tt[mid] <= x)
        lo = mid;
      else
        hi = mid;
    }
    double dt = s->tt[hi] - s->tt[lo];
    d = dt > 0 ? (s->yy[hi] - s->yy[lo]) / dt : 0.0;
    v = s->yy[lo] + d * (x - s->tt[lo]);
  }
  if (dv) *dv = d;
  return v;
}

int dt_signal_angle_terms(const dtSignal *s) {
  int n = 0;
  for (int i = 0; i < s->n; i++)
    n += s->terms[i].kind == DT_SIG_ORDER || s->terms[i].kind == DT_SIG_ANGLE_TABLE;
  return n;
}

void dt_signal_resolve(dtSignal *s, int (*find)(const void *ctx, const char *name), const void *ctx,
                       const dtSignalTerm **bad) {
  *bad = NULL;
  for (int i = 0; i < s->n; i++) {
    dtSignalTerm *t = &s->terms[i];
    if (!t->of_name) continue;
    t->of = find(ctx, t->of_name);
    if (t->of < 0 && !*bad) *bad = t;
  }
}

double dt_signal_eval(const dtSignal *s, double t) {
  double v = 0.0;
  for (int i = 0; i < s->n; i++) v += term_eval(&s->terms[i], t);
  return v;
}

static double term_break(const dtSignalTerm *s, double t) {
  const double *a = s->a;
  double eps = 1e-14 * (1.0 + fabs(t));
  switch (s->kind) {
    case DT_SIG_STEP: return a[0] > t + eps ? a[0] : HUGE_VAL;
    case DT_SIG_SINE: return a[4] > t + eps ? a[4] : HUGE_VAL;
    case DT_SIG_RAMP:
      if (a[2] > t + eps) return a[2];
      if (a[2] + a[1] > t + eps) return a[2] + a[1];
      return HUGE_VAL;
    case DT_SIG_PULSE: {
      if (a[4] > t + eps) return a[4];
      double k = floor((t + eps - a[4]) / a[2]);
      if (a[5] >= 0 && k >= a[5]) return HUGE_VAL;
      double rise = a[4] + k * a[2], fall = rise + a[1] / 100.0 * a[2];
      if (fall > t + eps && a[1] < 100) return fall;
      if (a[5] >= 0 && k + 1 >= a[5]) return HUGE_VAL;
      return rise + a[2];
    }
    default: return HUGE_VAL;
  }
}

double dt_signal_next_break(const dtSignal *s, double t) {
  double b = HUGE_VAL;
  for (int i = 0; i < s->n; i++) {
    double x = term_break(&s->terms[i], t);
    if (x < b) b = x;
  }
  return b;
}

static double term_mean(const dtSignalTerm *s) {
  const double *a = s->a;
  switch (s->kind) {
    case DT_SIG_CONST: return a[0];
    case DT_SIG_HARMONIC: return 0.0;
    case DT_SIG_STEP: return a[2] + a[1];
    case DT_SIG_SINE: return a[3];
    case DT_SIG_RAMP: return a[3] + a[0];
    case DT_SIG_PULSE: return a[5] < 0 ? a[3] + a[0] * a[1] / 100.0 : a[3];
    case DT_SIG_ORDER: return 0.0;
    case DT_SIG_ANGLE_TABLE:
    case DT_SIG_TABLE: {
      if (s->nt < 1) return 0.0;
      double span = s->tt[s->nt - 1] - s->tt[0];
      if (s->nt == 1 || !(span > 0)) return s->yy[0];
      double I = 0.0;
      for (int k = 1; k < s->nt; k++) I += 0.5 * (s->yy[k] + s->yy[k - 1]) * (s->tt[k] - s->tt[k - 1]);
      return I / span;
    }
  }
  return 0.0;
}

double dt_signal_mean(const dtSignal *s) {
  double v = 0.0;
  for (int i = 0; i < s->n; i++) v += term_mean(&s->terms[i]);
  return v;
}
