/* dtsim: YAML text <-> dtNode trees (see dt_node.h).
 *
 * Loading uses libyaml's document API (yaml_parser_load), which already
 * resolves aliases to shared nodes; converting that graph into our tree
 * copies each use, so an alias becomes a deep copy, and the copying is
 * bounded by the file's own size (DT_ALIAS_RATIO).  Every node keeps the
 * 1-based line/column of its start so later checks can say file:line:column.
 * Writing goes through libyaml's emitter so quoting is always valid YAML. */
#include <errno.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <yaml.h>

#include "dt_node.h"
/* ---------------------------------------------------------------- loading */

typedef struct {
  yaml_document_t *doc;
  const char *file;    /* the dtDoc's file string */
  unsigned char *busy; /* per libyaml node: conversion in progress (cycle) */
  size_t bytes;        /* scalar text + DT_NODE_COST per node copied so far */
  size_t limit;        /* bound on bytes: DT_ALIAS_RATIO x the file + DT_ALIAS_SLACK */
  size_t input;        /* the file's size [bytes] */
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
    const dtNode *first = dt_node_find_key(m, k->str);
    if (first) {
      load_err(L, DT_ERR_INPUT, k->line, k->column, "duplicate key '%s' (first at line %d)", k->str,
               first->line);
      dt_node_free(k);
      return NULL;
    }
    dtNode *v = convert(L, p->value, depth + 1);
    if (!v || dt_node_map_append_pair(m, k, v)) {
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
  /* Bound the copy by bytes, not nodes: one big scalar aliased many times
   * is few nodes but gigabytes. */
  L->bytes += DT_NODE_COST + (y->type == YAML_SCALAR_NODE ? y->data.scalar.length : 0);
  if (L->bytes > L->limit)
    return load_err(L, DT_ERR_INPUT, line, col,
                    "aliases expand the document beyond %d times the file's size (%zu bytes from a "
                    "%zu-byte file): refused as an alias bomb; write repeated parts out or use fewer aliases",
                    DT_ALIAS_RATIO, L->limit, L->input);
  dtNode *n = NULL;
  if (y->type == YAML_SCALAR_NODE) {
    n = dt_node_new_scalar("", L->file, line, col);
    char *s = n ? malloc(y->data.scalar.length + 1) : NULL;
    if (s) {
      memcpy(s, y->data.scalar.value, y->data.scalar.length);
      s[y->data.scalar.length] = '\0';
      free(n->str);
      n->str = s;
      n->quoted = y->data.scalar.style == YAML_SINGLE_QUOTED_SCALAR_STYLE ||
                  y->data.scalar.style == YAML_DOUBLE_QUOTED_SCALAR_STYLE;
      return n;
    }
    dt_node_free(n);
    return load_err(L, DT_ERR_MEMORY, 0, 0, "out of memory");
  }
  n = y->type == YAML_MAPPING_NODE ? dt_node_new_map(L->file, line, col) : dt_node_new_seq(L->file, line, col);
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
  Loader L = {&doc, d->file, NULL, 0, (size_t)DT_ALIAS_RATIO * len + (size_t)DT_ALIAS_SLACK, len, err};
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
  /* Bounded: a model path may name /dev/zero or a pipe that never ends. */
  while (text && len <= (size_t)DT_MAX_MODEL_BYTES) {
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
  if (text && len > (size_t)DT_MAX_MODEL_BYTES) {
    free(text);
    dt_error_set(err, DT_ERR_INPUT, path, 0, 0, NULL, "model file is larger than %ld MiB: refused",
                 DT_MAX_MODEL_BYTES >> 20);
    return NULL;
  }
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
  if (!dir) {
    free(text);
    dt_error_set(err, DT_ERR_MEMORY, path, 0, 0, NULL, "out of memory reading '%s'", path);
    return NULL;
  }
  char *slash = strrchr(dir, '/');
  if (slash) *(slash == dir ? slash + 1 : slash) = '\0';
  dtDoc *d = load_text(text, len, path, slash ? dir : ".", err);
  free(dir);
  free(text);
  return d;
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
  /* user metadata (x-... keys) is kept, after the map's other keys */
  for (size_t i = 0; n->kind == DT_NODE_MAP && n->meta && i < n->meta->n; i++)
    if (!emit_node(e, n->meta->keys[i]) || !emit_node(e, n->meta->items[i])) return 0;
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

