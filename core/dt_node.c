/* dtsim: YAML documents as dtNode trees (see dt_node.h).
 *
 * Loading uses libyaml's document API (yaml_parser_load), which already
 * resolves aliases to shared nodes; converting that graph into our tree
 * copies each use, so an alias becomes a deep copy.  Every node keeps the
 * 1-based line/column of its start so later checks can say file:line:column.
 * Writing goes through libyaml's emitter so quoting is always valid YAML. */
#include "dt_node.h"

#include <ctype.h>
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <yaml.h>

/* Bounds against hostile input: deep nesting would overflow the recursive
 * conversion, and nested aliases can expand exponentially ("billion laughs"). */
#define DT_MAX_DEPTH 400
#define DT_MAX_NODES 1000000
#define DT_MAX_PATH  64

/* ------------------------------------------------------------------ nodes */

static dtNode *node_alloc(dtNodeKind kind, const char *file, int line, int column) {
  dtNode *n = calloc(1, sizeof *n);
  if (!n) return NULL;
  n->kind = kind;
  n->file = file;
  n->line = line;
  n->column = column;
  return n;
}

dtNode *dt_node_new_scalar(const char *s, const char *file, int line, int column) {
  dtNode *n = node_alloc(DT_NODE_SCALAR, file, line, column);
  if (!n) return NULL;
  n->str = strdup(s ? s : "");
  if (!n->str) {
    free(n);
    return NULL;
  }
  return n;
}

dtNode *dt_node_new_map(const char *file, int line, int column) {
  return node_alloc(DT_NODE_MAP, file, line, column);
}

dtNode *dt_node_new_seq(const char *file, int line, int column) {
  return node_alloc(DT_NODE_SEQ, file, line, column);
}

void dt_node_free(dtNode *n) {
  if (!n) return;
  for (size_t i = 0; i < n->n; i++) {
    if (n->keys) dt_node_free(n->keys[i]);
    dt_node_free(n->items[i]);
  }
  free(n->keys);
  free(n->items);
  free(n->str);
  free(n);
}

/* Make room for one more item (and key, for maps). */
static int node_grow(dtNode *n) {
  if (n->n < n->cap) return 0;
  size_t cap = n->cap ? 2 * n->cap : 4;
  dtNode **items = realloc(n->items, cap * sizeof *items);
  if (!items) return DT_ERR_MEMORY;
  n->items = items;
  if (n->kind == DT_NODE_MAP) {
    dtNode **keys = realloc(n->keys, cap * sizeof *keys);
    if (!keys) return DT_ERR_MEMORY;
    n->keys = keys;
  }
  n->cap = cap;
  return 0;
}

static int map_append(dtNode *map, dtNode *key, dtNode *value) {
  if (node_grow(map)) return DT_ERR_MEMORY;
  map->keys[map->n] = key;
  map->items[map->n] = value;
  map->n++;
  return 0;
}

dtNode *dt_node_copy(const dtNode *n) {
  if (!n) return NULL;
  dtNode *c = n->kind == DT_NODE_SCALAR ? dt_node_new_scalar(n->str, n->file, n->line, n->column)
                                        : node_alloc(n->kind, n->file, n->line, n->column);
  if (!c) return NULL;
  c->quoted = n->quoted;
  for (size_t i = 0; i < n->n; i++) {
    dtNode *k = n->kind == DT_NODE_MAP ? dt_node_copy(n->keys[i]) : NULL;
    dtNode *v = dt_node_copy(n->items[i]);
    int bad = !v || (n->kind == DT_NODE_MAP && !k);
    if (!bad && node_grow(c) == 0) {
      if (c->keys) c->keys[c->n] = k;
      c->items[c->n++] = v;
      continue;
    }
    dt_node_free(k);
    dt_node_free(v);
    dt_node_free(c);
    return NULL;
  }
  return c;
}

static long map_index(const dtNode *map, const char *key) {
  if (!map || map->kind != DT_NODE_MAP || !key) return -1;
  for (size_t i = 0; i < map->n; i++)
    if (map->keys[i]->str && strcmp(map->keys[i]->str, key) == 0) return (long)i;
  return -1;
}

dtNode *dt_node_get(const dtNode *map, const char *key) {
  long i = map_index(map, key);
  return i < 0 ? NULL : map->items[i];
}

/* On failure the caller still owns value (so a failed call never frees it). */
int dt_node_map_set(dtNode *map, const char *key, dtNode *value) {
  if (!map || map->kind != DT_NODE_MAP || !key || !value) return DT_ERR_INPUT;
  long i = map_index(map, key);
  if (i >= 0) {
    if (map->items[i] != value) dt_node_free(map->items[i]);
    map->items[i] = value;
    return 0;
  }
  dtNode *k = dt_node_new_scalar(key, map->file, value->line, value->column);
  if (!k || map_append(map, k, value)) {
    dt_node_free(k);
    return DT_ERR_MEMORY;
  }
  return 0;
}

int dt_node_seq_append(dtNode *seq, dtNode *item) {
  if (!seq || seq->kind != DT_NODE_SEQ || !item) return DT_ERR_INPUT;
  if (node_grow(seq)) return DT_ERR_MEMORY;
  seq->items[seq->n++] = item;
  return 0;
}

int dt_node_map_remove(dtNode *map, const char *key) {
  long i = map_index(map, key);
  if (i < 0) return 0;
  dt_node_free(map->keys[i]);
  dt_node_free(map->items[i]);
  size_t rest = map->n - (size_t)i - 1;
  memmove(map->keys + i, map->keys + i + 1, rest * sizeof *map->keys);
  memmove(map->items + i, map->items + i + 1, rest * sizeof *map->items);
  map->n--;
  return 1;
}

/* ---------------------------------------------------------------- loading */

typedef struct {
  yaml_document_t *doc;
  const char *file;    /* the dtDoc's file string */
  unsigned char *busy; /* per libyaml node: conversion in progress (cycle) */
  size_t count;        /* dtNodes created, bounded by DT_MAX_NODES */
  dtError *err;
} Loader;

/* Fill the loader's error and return NULL (keeps the converters short). */
static dtNode *load_err(Loader *L, int code, int line, int col, const char *fmt, ...)
    __attribute__((format(printf, 5, 6)));
static dtNode *load_err(Loader *L, int code, int line, int col, const char *fmt, ...) {
  char msg[sizeof L->err->msg];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(msg, sizeof msg, fmt, ap);
  va_end(ap);
  dt_error_set(L->err, code, L->file, line, col, NULL, "%s", msg);
  return NULL;
}

static dtNode *convert(Loader *L, int index, int depth);

static dtNode *convert_map(Loader *L, yaml_node_t *y, dtNode *m, int depth) {
  for (yaml_node_pair_t *p = y->data.mapping.pairs.start; p < y->data.mapping.pairs.top; p++) {
    yaml_node_t *yk = yaml_document_get_node(L->doc, p->key);
    if (yk && yk->type != YAML_SCALAR_NODE)
      return load_err(L, DT_ERR_INPUT, (int)yk->start_mark.line + 1, (int)yk->start_mark.column + 1,
                      "map keys must be scalars");
    dtNode *k = convert(L, p->key, depth + 1);
    if (!k) return NULL;
    long first = map_index(m, k->str);
    if (first >= 0) {
      load_err(L, DT_ERR_INPUT, k->line, k->column, "duplicate key '%s' (first at line %d)", k->str,
               m->keys[first]->line);
      dt_node_free(k);
      return NULL;
    }
    dtNode *v = convert(L, p->value, depth + 1);
    if (!v || map_append(m, k, v)) {
      if (v) load_err(L, DT_ERR_MEMORY, 0, 0, "out of memory");
      dt_node_free(k);
      dt_node_free(v);
      return NULL;
    }
  }
  return m;
}

static dtNode *convert(Loader *L, int index, int depth) {
  yaml_node_t *y = yaml_document_get_node(L->doc, index);
  if (!y) return load_err(L, DT_ERR_INPUT, 0, 0, "YAML syntax error: bad node");
  int line = (int)y->start_mark.line + 1, col = (int)y->start_mark.column + 1;
  if (depth > DT_MAX_DEPTH)
    return load_err(L, DT_ERR_INPUT, line, col, "nesting deeper than %d levels", DT_MAX_DEPTH);
  if (L->busy[index - 1])
    return load_err(L, DT_ERR_INPUT, line, col,
                    "alias refers to a node that contains it (recursive structure)");
  if (++L->count > DT_MAX_NODES)
    return load_err(L, DT_ERR_INPUT, line, col, "more than %d nodes after expanding aliases", DT_MAX_NODES);
  dtNode *n = NULL;
  if (y->type == YAML_SCALAR_NODE) {
    n = node_alloc(DT_NODE_SCALAR, L->file, line, col);
    if (n && (n->str = malloc(y->data.scalar.length + 1)) != NULL) {
      memcpy(n->str, y->data.scalar.value, y->data.scalar.length);
      n->str[y->data.scalar.length] = '\0';
      n->quoted = y->data.scalar.style == YAML_SINGLE_QUOTED_SCALAR_STYLE ||
                  y->data.scalar.style == YAML_DOUBLE_QUOTED_SCALAR_STYLE;
      return n;
    }
    free(n);
    return load_err(L, DT_ERR_MEMORY, 0, 0, "out of memory");
  }
  n = node_alloc(y->type == YAML_MAPPING_NODE ? DT_NODE_MAP : DT_NODE_SEQ, L->file, line, col);
  if (!n) return load_err(L, DT_ERR_MEMORY, 0, 0, "out of memory");
  L->busy[index - 1] = 1;
  dtNode *ok = n;
  if (y->type == YAML_MAPPING_NODE) {
    ok = convert_map(L, y, n, depth);
  } else {
    for (yaml_node_item_t *it = y->data.sequence.items.start; it < y->data.sequence.items.top; it++) {
      dtNode *v = convert(L, *it, depth + 1);
      if (v && dt_node_seq_append(n, v) == 0) continue;
      if (v) load_err(L, DT_ERR_MEMORY, 0, 0, "out of memory");
      dt_node_free(v);
      ok = NULL;
      break;
    }
  }
  L->busy[index - 1] = 0;
  if (!ok) dt_node_free(n);
  return ok;
}

static void parse_error(yaml_parser_t *p, const char *text, size_t len, const char *file, dtError *err) {
  if (p->error == YAML_MEMORY_ERROR) {
    dt_error_set(err, DT_ERR_MEMORY, file, 0, 0, NULL, "out of memory while reading YAML");
    return;
  }
  int line = (int)p->problem_mark.line + 1, col = (int)p->problem_mark.column + 1;
  if (p->error == YAML_READER_ERROR) { /* reader errors carry a byte offset only */
    line = col = 1;
    for (size_t i = 0; i < p->problem_offset && i < len; i++) {
      line += text[i] == '\n';
      col = text[i] == '\n' ? 1 : col + 1;
    }
  }
  const char *problem = p->problem ? p->problem : "unknown problem";
  if (p->context)
    dt_error_set(err, DT_ERR_INPUT, file, line, col, NULL, "YAML syntax error: %s (%s)", problem, p->context);
  else
    dt_error_set(err, DT_ERR_INPUT, file, line, col, NULL, "YAML syntax error: %s", problem);
}

static dtDoc *load_text(const char *text, size_t len, const char *name, const char *dir, dtError *err) {
  yaml_parser_t p;
  yaml_document_t doc;
  dtDoc *d = calloc(1, sizeof *d);
  if (d) {
    d->file = strdup(name ? name : "<string>");
    d->dir = strdup(dir ? dir : ".");
  }
  if (!d || !d->file || !d->dir || !yaml_parser_initialize(&p)) {
    dt_doc_free(d);
    dt_error_set(err, DT_ERR_MEMORY, name, 0, 0, NULL, "out of memory");
    return NULL;
  }
  yaml_parser_set_input_string(&p, (const unsigned char *)text, len);
  if (!yaml_parser_load(&p, &doc)) {
    parse_error(&p, text, len, d->file, err);
    goto fail_parser;
  }
  yaml_node_t *root = yaml_document_get_root_node(&doc);
  /* No document at all, or only "---": nothing to simulate. */
  if (!root || (root->type == YAML_SCALAR_NODE && root->data.scalar.length == 0 &&
                root->data.scalar.style == YAML_PLAIN_SCALAR_STYLE)) {
    dt_error_set(err, DT_ERR_INPUT, d->file, 0, 0, NULL, "empty model file");
    goto fail_doc;
  }
  Loader L = {&doc, d->file, NULL, 0, err};
  L.busy = calloc((size_t)(doc.nodes.top - doc.nodes.start), 1);
  d->root = L.busy ? convert(&L, 1, 0) : load_err(&L, DT_ERR_MEMORY, 0, 0, "out of memory");
  free(L.busy);
  yaml_document_delete(&doc);
  if (!d->root) goto fail_parser;
  /* A model is one document; a second one is most likely a mistake. */
  if (!yaml_parser_load(&p, &doc)) {
    parse_error(&p, text, len, d->file, err);
    goto fail_parser;
  }
  if (yaml_document_get_root_node(&doc)) {
    dt_error_set(err, DT_ERR_INPUT, d->file, (int)doc.start_mark.line + 1, (int)doc.start_mark.column + 1,
                 NULL, "more than one YAML document in the file (a model is one document)");
    goto fail_doc;
  }
  yaml_document_delete(&doc);
  yaml_parser_delete(&p);
  return d;
fail_doc:
  yaml_document_delete(&doc);
fail_parser:
  yaml_parser_delete(&p);
  dt_doc_free(d);
  return NULL;
}

dtDoc *dt_doc_load_string(const char *text, const char *name, const char *dir, dtError *err) {
  if (!text) text = "";
  return load_text(text, strlen(text), name, dir, err);
}

dtDoc *dt_doc_load(const char *path, dtError *err) {
  if (!path) {
    dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "no model file given");
    return NULL;
  }
  FILE *f = fopen(path, "rb");
  if (!f) {
    dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "cannot open model file '%s': %s", path,
                 strerror(errno));
    return NULL;
  }
  size_t len = 0, cap = 4096;
  char *text = malloc(cap);
  while (text) {
    size_t got = fread(text + len, 1, cap - len - 1, f);
    len += got;
    if (got == 0) break;
    if (len + 1 == cap) { /* full: double (keeping room for the '\0') */
      char *t = realloc(text, 2 * cap);
      if (!t) free(text);
      text = t;
      cap *= 2;
    }
  }
  int read_errno = ferror(f) ? errno : 0;
  fclose(f);
  if (!text) {
    dt_error_set(err, DT_ERR_MEMORY, path, 0, 0, NULL, "out of memory reading '%s'", path);
    return NULL;
  }
  if (read_errno) {
    free(text);
    dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "cannot read model file '%s': %s", path,
                 strerror(read_errno));
    return NULL;
  }
  text[len] = '\0';
  /* Relative paths inside the model (data files) are relative to its dir. */
  char *dir = strdup(path);
  char *slash = dir ? strrchr(dir, '/') : NULL;
  if (slash) *(slash == dir ? slash + 1 : slash) = '\0';
  dtDoc *d = load_text(text, len, path, slash ? dir : ".", err);
  free(dir);
  free(text);
  return d;
}

void dt_doc_free(dtDoc *d) {
  if (!d) return;
  dt_node_free(d->root);
  free(d->file);
  free(d->dir);
  free(d);
}

/* ------------------------------------------------------------------ paths */

typedef struct {
  char *buf;
  char *comp[DT_MAX_PATH];
  int nc;
} Path;

static int path_split(const char *path, Path *p, dtError *err) {
  p->nc = 0;
  p->buf = strdup(path ? path : "");
  if (!p->buf) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  for (char *s = p->buf;;) {
    char *dot = strchr(s, '.');
    if (dot) *dot = '\0';
    if (!*s || p->nc == DT_MAX_PATH) {
      free(p->buf);
      p->buf = NULL;
      return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "invalid parameter path '%s'",
                          path ? path : "");
    }
    p->comp[p->nc++] = s;
    if (!dot) break;
    s = dot + 1;
  }
  return 0;
}

static dtNode *child(const dtNode *cur, const char *comp) {
  if (cur->kind == DT_NODE_MAP) return dt_node_get(cur, comp);
  if (cur->kind != DT_NODE_SEQ || !isdigit((unsigned char)comp[0])) return NULL;
  char *end;
  errno = 0;
  unsigned long i = strtoul(comp, &end, 10);
  return (*end || errno || i >= cur->n) ? NULL : cur->items[i];
}

/* Append the keys of map (if it is one) to a growing list. */
static int add_keys(const char ***list, size_t *n, const dtNode *map) {
  if (!map || map->kind != DT_NODE_MAP) return 0;
  const char **l = realloc(*list, (*n + map->n + 1) * sizeof *l);
  if (!l) return DT_ERR_MEMORY;
  for (size_t i = 0; i < map->n; i++) l[(*n)++] = map->keys[i]->str;
  l[*n] = NULL;
  *list = l;
  return 0;
}

/* "no parameter 'a.bb.c' (did you mean 'a.b.c'?)" for a failure at comp[at]. */
static int path_error(const Path *p, int at, const char *const *cands, dtError *err) {
  char full[512] = "", sugg[512] = "";
  const char *best = dt_did_you_mean(p->comp[at], cands);
  size_t fl = 0, sl = 0;
  for (int i = 0; i < p->nc; i++) {
    const char *sep = i ? "." : "";
    fl += (size_t)snprintf(full + fl, fl < sizeof full ? sizeof full - fl : 0, "%s%s", sep, p->comp[i]);
    sl += (size_t)snprintf(sugg + sl, sl < sizeof sugg ? sizeof sugg - sl : 0, "%s%s", sep,
                           (i == at && best) ? best : p->comp[i]);
    if (fl >= sizeof full || sl >= sizeof sugg) break;
  }
  if (best)
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "no parameter '%s' (did you mean '%s'?)", full,
                        sugg);
  return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "no parameter '%s'", full);
}

/* Walk the path.  On failure *at is the failing component and *parent the
 * node it was looked up in (for dt_doc_set_path's create). */
static dtNode *walk(dtDoc *d, const Path *p, int *at, dtNode **parent, dtError *err) {
  dtNode *root = d ? d->root : NULL;
  *at = 0;
  *parent = root;
  if (!root || root->kind != DT_NODE_MAP) {
    path_error(p, 0, NULL, err);
    return NULL;
  }
  /* First component: root key, else an element, else an inertia. */
  dtNode *els = dt_node_get(root, "elements"), *ins = dt_node_get(root, "inertias");
  dtNode *cur = dt_node_get(root, p->comp[0]);
  if (!cur && els && els->kind == DT_NODE_MAP) cur = dt_node_get(els, p->comp[0]);
  if (!cur && ins && ins->kind == DT_NODE_MAP) cur = dt_node_get(ins, p->comp[0]);
  if (!cur) {
    const char **cands = NULL;
    size_t nc = 0;
    if (add_keys(&cands, &nc, root) || add_keys(&cands, &nc, els) || add_keys(&cands, &nc, ins)) {
      free(cands);
      dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
      return NULL;
    }
    path_error(p, 0, cands, err);
    free(cands);
    return NULL;
  }
  for (int i = 1; i < p->nc; i++) {
    dtNode *next = child(cur, p->comp[i]);
    if (!next) {
      *at = i;
      *parent = cur;
      const char **cands = NULL;
      size_t nc = 0;
      if (add_keys(&cands, &nc, cur)) {
        dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
        return NULL;
      }
      path_error(p, i, cands, err);
      free(cands);
      return NULL;
    }
    cur = next;
  }
  return cur;
}

dtNode *dt_doc_find_path(dtDoc *d, const char *path, dtError *err) {
  Path p;
  if (path_split(path, &p, err)) return NULL;
  int at;
  dtNode *parent;
  dtNode *n = walk(d, &p, &at, &parent, err);
  free(p.buf);
  return n;
}

int dt_doc_set_path(dtDoc *d, const char *path, const char *value, int create, dtError *err) {
  if (!value) return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "no value for '%s'", path);
  Path p;
  int rc = path_split(path, &p, err);
  if (rc) return rc;
  int at;
  dtNode *parent;
  dtError werr;
  dt_error_clear(&werr);
  dtNode *n = walk(d, &p, &at, &parent, &werr);
  if (n && n->kind != DT_NODE_SCALAR) {
    rc = dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "parameter '%s' is a %s, not a value", path,
                      n->kind == DT_NODE_MAP ? "map" : "sequence");
  } else if (n) {
    /* Replace the text only: line/column still point at the source. */
    char *s = strdup(value);
    if (!s) {
      rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
    } else {
      free(n->str);
      n->str = s;
    }
  } else if (create && werr.code == DT_ERR_INPUT && at == p.nc - 1 && parent && parent->kind == DT_NODE_MAP) {
    dtNode *v = dt_node_new_scalar(value, parent->file, parent->line, parent->column);
    if (!v || dt_node_map_set(parent, p.comp[at], v)) {
      dt_node_free(v);
      rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
    }
  } else {
    if (err) *err = werr;
    rc = werr.code;
  }
  free(p.buf);
  return rc;
}

/* ---------------------------------------------------------------- writing */

typedef struct {
  char *buf;
  size_t len, cap;
} OutBuf;

static int out_write(void *data, unsigned char *bytes, size_t size) {
  OutBuf *o = data;
  if (o->len + size + 1 > o->cap) {
    size_t cap = o->cap ? o->cap : 1024;
    while (cap < o->len + size + 1) cap *= 2;
    char *b = realloc(o->buf, cap);
    if (!b) return 0;
    o->buf = b;
    o->cap = cap;
  }
  memcpy(o->buf + o->len, bytes, size);
  o->len += size;
  o->buf[o->len] = '\0';
  return 1;
}

static int emit_node(yaml_emitter_t *e, const dtNode *n) {
  yaml_event_t ev;
  if (n->kind == DT_NODE_SCALAR) {
    /* Quoted stays quoted (the emitter upgrades to "..." if '..' cannot hold
     * the text); multi-line text reads best as a literal block. */
    yaml_scalar_style_t st = n->quoted              ? YAML_SINGLE_QUOTED_SCALAR_STYLE
                             : strchr(n->str, '\n') ? YAML_LITERAL_SCALAR_STYLE
                                                    : YAML_PLAIN_SCALAR_STYLE;
    return yaml_scalar_event_initialize(&ev, NULL, NULL, (yaml_char_t *)n->str, (int)strlen(n->str), 1, 1,
                                        st) &&
           yaml_emitter_emit(e, &ev);
  }
  int ok = n->kind == DT_NODE_MAP
               ? yaml_mapping_start_event_initialize(&ev, NULL, NULL, 1, YAML_BLOCK_MAPPING_STYLE)
               : yaml_sequence_start_event_initialize(&ev, NULL, NULL, 1, YAML_BLOCK_SEQUENCE_STYLE);
  if (!ok || !yaml_emitter_emit(e, &ev)) return 0;
  for (size_t i = 0; i < n->n; i++) {
    if (n->kind == DT_NODE_MAP && !emit_node(e, n->keys[i])) return 0;
    if (!emit_node(e, n->items[i])) return 0;
  }
  ok = n->kind == DT_NODE_MAP ? yaml_mapping_end_event_initialize(&ev)
                              : yaml_sequence_end_event_initialize(&ev);
  return ok && yaml_emitter_emit(e, &ev);
}

/* Emit the document into a malloc'd string; on failure NULL and *problem. */
static char *emit_doc(const dtDoc *d, const char **problem) {
  yaml_emitter_t e;
  OutBuf o = {NULL, 0, 0};
  *problem = "out of memory";
  if (!yaml_emitter_initialize(&e)) return NULL;
  yaml_emitter_set_output(&e, out_write, &o);
  yaml_emitter_set_unicode(&e, 1);
  yaml_emitter_set_indent(&e, 2);
  yaml_emitter_set_width(&e, -1); /* never fold long lines */
  yaml_event_t ev;
  dtNode empty = {.kind = DT_NODE_MAP};
  const dtNode *root = d && d->root ? d->root : &empty;
  int ok = yaml_stream_start_event_initialize(&ev, YAML_UTF8_ENCODING) && yaml_emitter_emit(&e, &ev) &&
           yaml_document_start_event_initialize(&ev, NULL, NULL, NULL, 1) && yaml_emitter_emit(&e, &ev) &&
           emit_node(&e, root) && yaml_document_end_event_initialize(&ev, 1) && yaml_emitter_emit(&e, &ev) &&
           yaml_stream_end_event_initialize(&ev) && yaml_emitter_emit(&e, &ev) && yaml_emitter_flush(&e);
  if (!ok) {
    if (e.problem)
      *problem = e.problem;
    else if (e.error == YAML_NO_ERROR)
      *problem = "invalid text (not UTF-8?)";
    free(o.buf);
    o.buf = NULL;
  } else if (!o.buf) {
    o.buf = strdup("");
  }
  yaml_emitter_delete(&e);
  return o.buf;
}

char *dt_doc_write_string(const dtDoc *d) {
  const char *problem;
  return emit_doc(d, &problem);
}

int dt_doc_write(const dtDoc *d, const char *path, dtError *err) {
  /* Emit to memory first so a failure never leaves a half-written file. */
  const char *problem;
  char *s = emit_doc(d, &problem);
  if (!s) return dt_error_set(err, DT_ERR_IO, path, 0, 0, NULL, "cannot write YAML: %s", problem);
  FILE *f = fopen(path, "w");
  size_t len = strlen(s);
  int ok = f && fwrite(s, 1, len, f) == len;
  int e = errno;
  if (f && fclose(f) != 0 && ok) {
    ok = 0;
    e = errno;
  }
  free(s);
  if (ok) return 0;
  return dt_error_set(err, DT_ERR_IO, NULL, 0, 0, NULL, "cannot write '%s': %s", path, strerror(e));
}

/* ---------------------------------------------------------------- helpers */

int dt_edit_distance(const char *a, const char *b) {
  if (!a) a = "";
  if (!b) b = "";
  size_t la = strlen(a), lb = strlen(b);
  size_t *row = malloc((lb + 1) * sizeof *row);
  if (!row) return INT_MAX;
  for (size_t j = 0; j <= lb; j++) row[j] = j;
  for (size_t i = 1; i <= la; i++) {
    size_t diag = row[0]; /* row[i-1][j-1] */
    row[0] = i;
    for (size_t j = 1; j <= lb; j++) {
      size_t up = row[j];
      size_t best = diag + (a[i - 1] != b[j - 1]);
      if (up + 1 < best) best = up + 1;
      if (row[j - 1] + 1 < best) best = row[j - 1] + 1;
      row[j] = best;
      diag = up;
    }
  }
  size_t d = row[lb];
  free(row);
  return d > INT_MAX ? INT_MAX : (int)d;
}

const char *dt_did_you_mean(const char *s, const char *const *list) {
  if (!s || !list) return NULL;
  int limit = (int)(strlen(s) / 3);
  if (limit < 2) limit = 2;
  const char *best = NULL;
  int bestd = INT_MAX;
  for (size_t i = 0; list[i]; i++) {
    int d = dt_edit_distance(s, list[i]);
    if (d < bestd) {
      bestd = d;
      best = list[i];
    }
  }
  return bestd <= limit ? best : NULL;
}

int dt_node_check_keys(const dtNode *map, const char *const *allowed, const char *what, const char *elem,
                       dtError *err) {
  if (!map) return 0;
  if (!what) what = "map";
  if (map->kind != DT_NODE_MAP) return dt_node_error(map, err, elem, "%s must be a map", what);
  for (size_t i = 0; i < map->n; i++) {
    const char *k = map->keys[i]->str;
    size_t j = 0;
    while (allowed && allowed[j] && strcmp(allowed[j], k) != 0) j++;
    if (allowed && allowed[j]) continue;
    char list[700] = "";
    size_t len = 0;
    for (j = 0; allowed && allowed[j] && len < sizeof list; j++)
      len += (size_t)snprintf(list + len, sizeof list - len, "%s%s", j ? ", " : "", allowed[j]);
    const char *best = dt_did_you_mean(k, allowed);
    char hint[200] = "";
    if (best) snprintf(hint, sizeof hint, " (did you mean '%s'?)", best);
    return dt_node_error(map->keys[i], err, elem, "unknown key '%s' in %s%s; expected one of: %s", k, what,
                         hint, list);
  }
  return 0;
}

int dt_node_error(const dtNode *n, dtError *err, const char *elem, const char *fmt, ...) {
  char msg[sizeof err->msg];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(msg, sizeof msg, fmt, ap);
  va_end(ap);
  return dt_error_set(err, DT_ERR_INPUT, n ? n->file : NULL, n ? n->line : 0, n ? n->column : 0, elem, "%s",
                      msg);
}

/* dt_node_string, dt_node_int and dt_node_number live in core/dt_units.c,
 * next to dt_units_value, with which they share the number syntax and the
 * wording of messages. */

/* ================================================================ copies */

dtDoc *dt_doc_clone(const dtDoc *d) {
  if (!d) return NULL;
  dtDoc *c = calloc(1, sizeof *c);
  if (!c) return NULL;
  c->file = strdup(d->file ? d->file : "<model>");
  c->dir = strdup(d->dir ? d->dir : ".");
  c->root = d->root ? dt_node_copy(d->root) : NULL;
  if (!c->file || !c->dir || (d->root && !c->root)) {
    dt_doc_free(c);
    return NULL;
  }
  return c;
}

int dt_doc_set_number(dtDoc *d, const char *path, double v, int create, dtError *err) {
  char buf[64];
  snprintf(buf, sizeof buf, "%.17g", v);
  int rc = dt_doc_set_path(d, path, buf, create, err);
  if (rc) return rc;
  dtNode *n = dt_doc_find_path(d, path, NULL);
  if (n) n->quoted = 0;
  return 0;
}

/* ================================================================ scalars */

/* Length of the longest plain decimal number ([+-]d[.d][e[+-]d]) at the
 * start of s; 0 if none.  Stricter than strtod: no nan, inf or hex. */
size_t dt_number_prefix(const char *s) {
  const char *p = s;
  int nd = 0;
  if (*p == '+' || *p == '-') p++;
  while (isdigit((unsigned char)*p)) p++, nd++;
  if (*p == '.') p++;
  while (isdigit((unsigned char)*p)) p++, nd++;
  if (!nd) return 0;
  if (*p == 'e' || *p == 'E') {
    const char *q = p + 1;
    if (*q == '+' || *q == '-') q++;
    if (isdigit((unsigned char)*q)) {
      while (isdigit((unsigned char)*q)) q++;
      p = q;
    }
  }
  return (size_t)(p - s);
}

/* ---- reading scalars: dt_node_string / dt_node_int / dt_node_number ----
 * (plain numbers here and numbers with units in dt_units.c share one syntax,
 * dt_number_prefix, and one wording). */

/* A bare name ("k") is shown quoted; a phrase ("'k'", "element 'sp1' k")
 * is shown as given, so callers may pass either form. */
const char *dt_node_show_what(const char *what, char *buf, size_t size) {
  if (!what) return "value";
  if (strchr(what, '\'') || strchr(what, ' ')) return what;
  snprintf(buf, size, "'%s'", what);
  return buf;
}

/* What a wrong node holds, for "..., got <this>". */
const char *dt_node_show_got(const dtNode *n, char *buf, size_t size) {
  if (n->kind == DT_NODE_MAP) return "a map";
  if (n->kind == DT_NODE_SEQ) return "a sequence";
  if (!n->str[0]) return "an empty value";
  snprintf(buf, size, "'%.200s'", n->str);
  return buf;
}

int dt_node_string(const dtNode *n, const char **out, const char *what, const char *elem, dtError *err) {
  char wb[300], gb[210];
  const char *w = dt_node_show_what(what, wb, sizeof wb);
  if (!n) return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, elem, "missing %s", w);
  if (n->kind != DT_NODE_SCALAR)
    return dt_node_error(n, err, elem, "%s must be a string, got %s", w, dt_node_show_got(n, gb, sizeof gb));
  if (out) *out = n->str;
  return 0;
}

int dt_node_int(const dtNode *n, long *out, long lo, long hi, const char *what, const char *elem,
                dtError *err) {
  char wb[300], gb[210], range[100] = "an integer";
  const char *w = dt_node_show_what(what, wb, sizeof wb);
  if (lo != LONG_MIN && hi != LONG_MAX)
    snprintf(range, sizeof range, "an integer >= %ld and <= %ld", lo, hi);
  else if (lo != LONG_MIN)
    snprintf(range, sizeof range, "an integer >= %ld", lo);
  else if (hi != LONG_MAX)
    snprintf(range, sizeof range, "an integer <= %ld", hi);
  if (!n) return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, elem, "missing %s", w);
  if (n->kind != DT_NODE_SCALAR)
    return dt_node_error(n, err, elem, "%s must be %s, got %s", w, range, dt_node_show_got(n, gb, sizeof gb));
  /* strtol alone would accept leading blanks, "2.5" prefixes and hex. */
  const char *s = n->str;
  const char *p = (*s == '+' || *s == '-') ? s + 1 : s;
  int digits = isdigit((unsigned char)*p);
  for (; *p && digits; p++) digits = isdigit((unsigned char)*p);
  if (!digits)
    return dt_node_error(n, err, elem, "%s must be %s, got %s", w, range, dt_node_show_got(n, gb, sizeof gb));
  errno = 0;
  long v = strtol(s, NULL, 10);
  if (errno == ERANGE || v < lo || v > hi)
    return dt_node_error(n, err, elem, "%s must be %s, got %.200s", w, range, s);
  if (out) *out = v;
  return 0;
}

static int is_decimal(const char *s) {
  size_t n = dt_number_prefix(s);
  return n > 0 && s[n] == '\0';
}

int dt_node_number(const dtNode *n, double *out, const char *what, const char *elem, dtError *err) {
  char wb[300], gb[210];
  const char *w = dt_node_show_what(what, wb, sizeof wb);
  if (!n) return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, elem, "missing %s", w);
  double v = 0;
  int ok = n->kind == DT_NODE_SCALAR && is_decimal(n->str);
  if (ok) {
    v = strtod(n->str, NULL);
    ok = isfinite(v);
  }
  if (!ok) return dt_node_error(n, err, elem, "%s must be a number, got %s", w, dt_node_show_got(n, gb, sizeof gb));
  if (out) *out = v;
  return 0;
}

