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

#include "dt_file_write.h"
#include "dt_hash.h"
#include "dt_node.h"
#include "dt_yaml_internal.h"
/* ---------------------------------------------------------------- loading */

/* The tree is built straight from libyaml's events (no intermediate
 * yaml_document_t: half the allocations).  An alias is a deep copy of its
 * anchored node, paid for in bytes (its cost, known when the node closed)
 * before it is copied. */

typedef struct {
  dtNode *node;  /* open map or sequence */
  dtNode *key;   /* map: the key waiting for its value */
  char *anchor;  /* its anchor (owned) or NULL */
  size_t bytes0; /* Builder.bytes when it opened */
  int height;    /* levels of nesting inside it so far */
  int line, col;
} Frame;

typedef struct {
  char *name;   /* owned */
  dtNode *node; /* in the tree (not owned) */
  size_t cost;  /* bytes a copy adds (scalar text + DT_NODE_COST per node) */
  int height;
} Anchor;

typedef struct {
  const char *file;
  dtError *err;
  size_t bytes, limit, input; /* copied so far, the bound, the file's size */
  Frame st[DT_MAX_DEPTH + 2];
  int depth;
  Anchor *an;
  size_t nan, can;
  dtIndex ax; /* anchor name -> position in an */
  dtNode *root;
  const char *text; /* the source, for the nodes' byte spans */
  size_t len;
  size_t *lines; /* byte offset of each line's start (nlines of them; NULL: spans not kept) */
  size_t nlines;
  size_t cline, ccol, coff; /* the last mark placed: its line, column and offset (marks come in order) */
  int aliases;              /* an alias was expanded */
} Builder;

/* Byte offset of a libyaml mark (its line and column count characters).
 * The walk along the line starts at the previous mark when it is on the
 * same line and not after this one, so a long line costs linear time. */
static long offset_of(Builder *B, const yaml_mark_t *m) {
  if (!B->lines || m->line >= B->nlines) return -1;
  size_t o = B->lines[m->line], c = 0;
  if (B->cline == m->line && B->ccol <= m->column && B->coff >= o) c = B->ccol, o = B->coff;
  for (; c < m->column && o < B->len && B->text[o] != '\n'; c++) {
    unsigned char b = (unsigned char)B->text[o];
    o += b < 0x80 ? 1 : b >= 0xF0 ? 4 : b >= 0xE0 ? 3 : 2; /* one UTF-8 character */
  }
  if (o > B->len) o = B->len;
  B->cline = m->line, B->ccol = c, B->coff = o;
  return (long)o;
}

static int fail(Builder *B, int code, const yaml_mark_t *m, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
static int fail(Builder *B, int code, const yaml_mark_t *m, const char *fmt, ...) {
  char msg[sizeof B->err->msg];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(msg, sizeof msg, fmt, ap);
  va_end(ap);
  dt_error_set(B->err, code, B->file, m ? (int)m->line + 1 : 0, m ? (int)m->column + 1 : 0, NULL, "%s", msg);
  return code;
}

static int oom(Builder *B) { return fail(B, DT_ERR_MEMORY, NULL, "out of memory"); }

static const char *anchor_name(const void *an, size_t i) { return ((const Anchor *)an)[i].name; }

static long anchor_find(const Builder *B, const char *name) {
  if (dt_index_ready(&B->ax)) return dt_index_find(&B->ax, name, B->an, anchor_name);
  for (size_t i = 0; i < B->nan; i++)
    if (strcmp(B->an[i].name, name) == 0) return (long)i;
  return -1;
}

/* The open container anchored as name (an alias to it would recurse). */
static const Frame *open_anchor(const Builder *B, const char *name) {
  for (int i = B->depth - 1; i >= 0; i--)
    if (B->st[i].anchor && strcmp(B->st[i].anchor, name) == 0) return &B->st[i];
  return NULL;
}

/* libyaml's own loader refuses a second anchor of the same name: so do we. */
static int anchor_check(Builder *B, const yaml_char_t *name, const yaml_mark_t *m) {
  if (!name || (anchor_find(B, (const char *)name) < 0 && !open_anchor(B, (const char *)name))) return 0;
  return fail(B, DT_ERR_INPUT, m,
              "YAML syntax error: second occurrence (found duplicate anchor; first occurrence)");
}

/* Register a completed anchored node; name is taken over. */
static int anchor_add(Builder *B, char *name, dtNode *n, size_t cost, int height) {
  if (B->nan == B->can) {
    size_t cap = B->can ? 2 * B->can : 16;
    Anchor *a = realloc(B->an, cap * sizeof *a);
    if (!a) {
      free(name);
      return oom(B);
    }
    B->an = a; /* the index holds positions: still valid */
    B->can = cap;
  }
  B->an[B->nan++] = (Anchor){name, n, cost, height};
  if (dt_index_ready(&B->ax) ? dt_index_add(&B->ax, B->nan - 1, B->an, anchor_name)
                             : dt_index_build(&B->ax, B->nan, B->an, anchor_name))
    dt_index_free(&B->ax); /* only speed is lost */
  return 0;
}

/* Hang node n (nesting height) into the open container, or make it the
 * root.  n is owned by the tree afterwards, or freed on error. */
static int attach(Builder *B, dtNode *n, int height, const yaml_mark_t *m) {
  if (B->depth == 0) {
    B->root = n;
    return 0;
  }
  Frame *f = &B->st[B->depth - 1];
  if (height + 1 > f->height) f->height = height + 1;
  int rc = 0;
  if (f->node->kind == DT_NODE_SEQ) {
    if (dt_node_seq_append(f->node, n)) rc = oom(B);
  } else if (!f->key) {
    const dtNode *first = n->kind == DT_NODE_SCALAR ? dt_node_find_key(f->node, n->str) : NULL;
    if (n->kind != DT_NODE_SCALAR)
      rc = fail(B, DT_ERR_INPUT, m, "map keys must be scalars");
    else if (first)
      rc = fail(B, DT_ERR_INPUT, m, "duplicate key '%s' (first at line %d)", n->str, first->line);
    else
      f->key = n;
    if (!rc) return 0;
  } else if (dt_node_map_append_pair(f->node, f->key, n)) {
    rc = oom(B);
  } else {
    f->key = NULL;
  }
  if (rc) dt_node_free(n);
  return rc;
}

/* Count bytes against the bound (one big scalar aliased many times is few
 * nodes but gigabytes, so nodes alone are not counted). */
static int spend(Builder *B, size_t bytes, const yaml_mark_t *m) {
  B->bytes += bytes;
  if (B->bytes <= B->limit) return 0;
  return fail(B, DT_ERR_INPUT, m,
              "aliases expand the document beyond %d times the file's size (%zu bytes from a %zu-byte file): "
              "refused as an alias bomb; write repeated parts out or use fewer aliases",
              DT_ALIAS_RATIO, B->limit, B->input);
}

static int on_scalar(Builder *B, const yaml_event_t *ev) {
  const yaml_mark_t *m = &ev->start_mark;
  size_t len = ev->data.scalar.length;
  if (B->depth > DT_MAX_DEPTH) return fail(B, DT_ERR_INPUT, m, "nesting deeper than %d levels", DT_MAX_DEPTH);
  if (anchor_check(B, ev->data.scalar.anchor, m) || spend(B, DT_NODE_COST + len, m)) return B->err->code;
  /* libyaml ends the value with a NUL (text after an escaped \0 is cut off) */
  dtNode *n =
      dt_node_new_scalar((const char *)ev->data.scalar.value, B->file, (int)m->line + 1, (int)m->column + 1);
  char *an = n && ev->data.scalar.anchor ? strdup((const char *)ev->data.scalar.anchor) : NULL;
  if (!n || (ev->data.scalar.anchor && !an)) {
    dt_node_free(n);
    return oom(B);
  }
  n->quoted = ev->data.scalar.style == YAML_SINGLE_QUOTED_SCALAR_STYLE ||
              ev->data.scalar.style == YAML_DOUBLE_QUOTED_SCALAR_STYLE;
  n->src0 = offset_of(B, m);
  n->src1 = offset_of(B, &ev->end_mark);
  n->h0 = dt_yaml_text_hash(n->str);
  if (attach(B, n, 0, m)) {
    free(an);
    return B->err->code;
  }
  return an ? anchor_add(B, an, n, DT_NODE_COST + len, 0) : 0;
}

static int on_start(Builder *B, const yaml_event_t *ev) {
  const yaml_mark_t *m = &ev->start_mark;
  int map = ev->type == YAML_MAPPING_START_EVENT;
  const yaml_char_t *anchor = map ? ev->data.mapping_start.anchor : ev->data.sequence_start.anchor;
  if (B->depth > DT_MAX_DEPTH) return fail(B, DT_ERR_INPUT, m, "nesting deeper than %d levels", DT_MAX_DEPTH);
  if (B->depth > 0 && B->st[B->depth - 1].node->kind == DT_NODE_MAP && !B->st[B->depth - 1].key)
    return fail(B, DT_ERR_INPUT, m, "map keys must be scalars");
  if (anchor_check(B, anchor, m) || spend(B, DT_NODE_COST, m)) return B->err->code;
  int line = (int)m->line + 1, col = (int)m->column + 1;
  dtNode *n = map ? dt_node_new_map(B->file, line, col) : dt_node_new_seq(B->file, line, col);
  char *an = n && anchor ? strdup((const char *)anchor) : NULL;
  if (!n || (anchor && !an)) {
    dt_node_free(n);
    return oom(B);
  }
  n->src0 = offset_of(B, m);
  n->flow = map ? ev->data.mapping_start.style == YAML_FLOW_MAPPING_STYLE
                : ev->data.sequence_start.style == YAML_FLOW_SEQUENCE_STYLE;
  B->st[B->depth++] = (Frame){n, NULL, an, B->bytes - DT_NODE_COST, 0, line, col};
  return 0;
}

static int on_end(Builder *B, const yaml_event_t *ev) {
  Frame f = B->st[--B->depth];
  dt_node_free(f.key); /* none left by a well-formed event stream */
  /* a flow collection ends at its bracket; a block one with its last item
   * (its end event stands at the next token, past comments) */
  dtNode *fn = f.node;
  fn->src1 = fn->flow ? offset_of(B, &ev->end_mark) : fn->n ? fn->items[fn->n - 1]->src1 : fn->src0;
  if (attach(B, f.node, f.height, &ev->start_mark)) {
    free(f.anchor);
    return B->err->code;
  }
  return f.anchor ? anchor_add(B, f.anchor, f.node, B->bytes - f.bytes0, f.height) : 0;
}

static int on_alias(Builder *B, const yaml_event_t *ev) {
  const yaml_mark_t *m = &ev->start_mark;
  const char *name = (const char *)ev->data.alias.anchor;
  const Frame *open = open_anchor(B, name);
  if (open) {
    yaml_mark_t om = {0, (size_t)open->line - 1, (size_t)open->col - 1};
    return fail(B, DT_ERR_INPUT, &om, "alias refers to a node that contains it (recursive structure)");
  }
  long i = anchor_find(B, name);
  if (i < 0) return fail(B, DT_ERR_INPUT, m, "YAML syntax error: found undefined alias");
  const Anchor *a = &B->an[i];
  if (B->depth + a->height > DT_MAX_DEPTH)
    return fail(B, DT_ERR_INPUT, m, "nesting deeper than %d levels", DT_MAX_DEPTH);
  if (spend(B, a->cost, m)) return B->err->code;
  dtNode *c = dt_node_copy(a->node);
  if (!c) return oom(B);
  B->aliases = 1; /* the copy shares its anchor's text: no span-true write back */
  return attach(B, c, a->height, m);
}

static void builder_free(Builder *B) {
  for (int i = 0; i < B->depth; i++) {
    dt_node_free(B->st[i].node);
    dt_node_free(B->st[i].key);
    free(B->st[i].anchor);
  }
  for (size_t i = 0; i < B->nan; i++) free(B->an[i].name);
  free(B->an);
  free(B->lines);
  dt_index_free(&B->ax);
  dt_node_free(B->root);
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

/* Run the parser over text into B.root: 0, or the error code (err filled). */
static int build(yaml_parser_t *p, Builder *B, const char *text, size_t len) {
  int docs = 0, rc = 0;
  for (int done = 0; !rc && !done;) {
    yaml_event_t ev;
    if (!yaml_parser_parse(p, &ev)) {
      parse_error(p, text, len, B->file, B->err);
      return B->err->code;
    }
    switch (ev.type) {
      case YAML_DOCUMENT_START_EVENT:
        /* A model is one document; a second one is most likely a mistake. */
        if (docs)
          rc = fail(B, DT_ERR_INPUT, &ev.start_mark,
                    "more than one YAML document in the file (a model is one document)");
        break;
      case YAML_DOCUMENT_END_EVENT: docs++; break;
      case YAML_STREAM_END_EVENT: done = 1; break;
      case YAML_SCALAR_EVENT: rc = on_scalar(B, &ev); break;
      case YAML_SEQUENCE_START_EVENT:
      case YAML_MAPPING_START_EVENT: rc = on_start(B, &ev); break;
      case YAML_SEQUENCE_END_EVENT:
      case YAML_MAPPING_END_EVENT: rc = on_end(B, &ev); break;
      case YAML_ALIAS_EVENT: rc = on_alias(B, &ev); break;
      default: break;
    }
    yaml_event_delete(&ev);
  }
  /* No document at all, or only "---": nothing to simulate. */
  const dtNode *r = B->root;
  if (!rc && (!r || (r->kind == DT_NODE_SCALAR && !r->str[0] && !r->quoted)))
    rc = fail(B, DT_ERR_INPUT, NULL, "empty model file");
  return rc;
}

static dtDoc *load_text(const char *text, size_t len, const char *name, const char *dir, dtError *err) {
  yaml_parser_t p;
  dtDoc *d = calloc(1, sizeof *d);
  Builder *B = calloc(1, sizeof *B);
  if (d) {
    d->file = strdup(name ? name : "<string>");
    d->dir = strdup(dir ? dir : ".");
  }
  if (!d || !B || !d->file || !d->dir || !yaml_parser_initialize(&p)) {
    dt_doc_free(d);
    free(B);
    dt_error_set(err, DT_ERR_MEMORY, name, 0, 0, NULL, "out of memory");
    return NULL;
  }
  yaml_parser_set_input_string(&p, (const unsigned char *)text, len);
  dtError lerr; /* the builder's own: err may be NULL */
  dt_error_clear(&lerr);
  B->file = d->file;
  B->err = &lerr;
  B->input = len;
  B->limit = (size_t)DT_ALIAS_RATIO * len + (size_t)DT_ALIAS_SLACK;
  /* line starts, for the nodes' byte spans (without them the document is
   * written back plainly) */
  B->text = text;
  B->len = len;
  size_t nl = 1;
  for (size_t i = 0; i < len; i++) nl += text[i] == '\n';
  if ((B->lines = malloc(nl * sizeof *B->lines))) {
    B->lines[0] = 0;
    for (size_t i = 0, k = 1; i < len; i++)
      if (text[i] == '\n') B->lines[k++] = i + 1;
    B->nlines = nl;
  }
  if (build(&p, B, text, len) == 0) {
    d->root = B->root;
    B->root = NULL;
    d->aliases = B->aliases;
    if (B->lines && (d->src = malloc(len + 1))) {
      memcpy(d->src, text, len);
      d->src[len] = '\0';
      d->srclen = len;
    }
  }
  builder_free(B);
  free(B);
  yaml_parser_delete(&p);
  if (d->root) return d;
  if (err) *err = lerr;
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

/* Same content (kinds, texts, keys in order, metadata), positions aside. */
static int same_tree(const dtNode *a, const dtNode *b) {
  if (!a || !b) return a == b;
  if (a->kind != b->kind || a->n != b->n) return 0;
  if (a->kind == DT_NODE_SCALAR) return strcmp(a->str, b->str) == 0;
  for (size_t i = 0; i < a->n; i++) {
    if (a->kind == DT_NODE_MAP && strcmp(a->keys[i]->str, b->keys[i]->str) != 0) return 0;
    if (!same_tree(a->items[i], b->items[i])) return 0;
  }
  return a->kind != DT_NODE_MAP || same_tree(a->meta, b->meta);
}

/* The document in its own source text (dt_yaml_keep.c) when that reads
 * back as the same tree, else NULL (then the tree is written plainly). */
static char *keep_checked(const dtDoc *d) {
  char *kept = d ? dt_yaml_keep(d) : NULL;
  if (!kept) return NULL;
  dtError e;
  dtDoc *back = load_text(kept, strlen(kept), d->file, d->dir, &e);
  int ok = back && same_tree(back->root, d->root);
  dt_doc_free(back);
  if (ok) return kept;
  free(kept);
  return NULL;
}

char *dt_doc_write_string(const dtDoc *d) {
  const char *problem;
  char *kept = keep_checked(d);
  return kept ? kept : emit_doc(d, &problem);
}

int dt_doc_write(const dtDoc *d, const char *path, dtError *err) {
  /* Emit to memory first so a failure never leaves a half-written file. */
  const char *problem = "out of memory";
  char *s = keep_checked(d);
  if (!s) s = emit_doc(d, &problem);
  if (!s) return dt_error_set(err, DT_ERR_IO, path, 0, 0, NULL, "cannot write YAML: %s", problem);
  /* whole or not at all; a symlink's target or a special file written as such */
  int rc = dt_file_write_text(path, s, err);
  free(s);
  return rc;
}
