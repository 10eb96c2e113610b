/* dtsim: writing a document back into its own source text, so that a
 * fitted or augmented model keeps the user's comments, order, layout and
 * quoting.  The loader gave every node the byte span of its text
 * (dtNode.src0/src1); the changes made since are found by walking the tree:
 *  - a scalar whose text differs from the one loaded (its hash, h0) is
 *    written over its span (quoted when it was or must be);
 *  - a node put in place of another (dt_node_map_set) is written whole, in
 *    flow style, over the old one's span (repl);
 *  - pairs (items) without a span were added: appended to their block map
 *    as new lines at its indentation, after the line of its last item, or
 *    inside the braces of a flow map;
 *  - pairs removed from a block map (dtNode.cut) take their lines with them.
 * The edits never overlap (each is below a node that is not itself
 * rewritten); they are applied from the end of the text to its start.  What
 * cannot be placed gives NULL and the caller writes the tree plainly. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dt_yaml_internal.h"

typedef struct {
  long a, b;  /* replace src[a, b) */
  char *text; /* with this (owned) */
} Edit;

typedef struct {
  const char *src;
  long len;
  Edit *e;
  size_t n, cap;
  int bad; /* something could not be placed, or out of memory */
} Patch;

typedef struct {
  char *s;
  size_t n, cap;
  int bad;
} Str;

static void put(Str *o, const char *t, size_t k) {
  if (o->bad) return;
  if (o->n + k + 1 > o->cap) {
    size_t cap = o->cap ? 2 * o->cap : 64;
    while (cap < o->n + k + 1) cap *= 2;
    char *s = realloc(o->s, cap);
    if (!s) {
      o->bad = 1;
      return;
    }
    o->s = s;
    o->cap = cap;
  }
  memcpy(o->s + o->n, t, k);
  o->n += k;
  o->s[o->n] = '\0';
}

static void puts_(Str *o, const char *t) { put(o, t, strlen(t)); }

/* A scalar that reads back as itself unquoted, also inside a flow collection. */
static int plain_ok(const char *s) {
  size_t k = strlen(s);
  if (k == 0 || s[0] == ' ' || s[k - 1] == ' ' || s[k - 1] == ':') return 0;
  if (strchr("?:,[]{}#&*!|>'\"%@`", s[0])) return 0;
  if (s[0] == '-' && (k == 1 || s[1] == ' ')) return 0;
  for (size_t i = 0; i < k; i++) {
    unsigned char c = (unsigned char)s[i];
    if (c < 0x20 || c == 0x7f || strchr(",[]{}", c)) return 0;
    if (c == ':' && s[i + 1] == ' ') return 0;
    if (c == '#' && i > 0 && s[i - 1] == ' ') return 0;
  }
  return 1;
}

static void scalar_text(Str *o, const dtNode *n) {
  if (!n->quoted && plain_ok(n->str)) {
    puts_(o, n->str);
    return;
  }
  put(o, "\"", 1);
  for (const char *p = n->str; *p; p++) {
    unsigned char c = (unsigned char)*p;
    char b[8];
    if (c == '"' || c == '\\') {
      b[0] = '\\', b[1] = (char)c;
      put(o, b, 2);
    } else if (c < 0x20 || c == 0x7f) {
      snprintf(b, sizeof b, "\\x%02x", c);
      puts_(o, b);
    } else {
      put(o, p, 1);
    }
  }
  put(o, "\"", 1);
}

/* A node in flow style on one line ({k: v, ...}, [a, ...], scalar). */
static void flow_text(Str *o, const dtNode *n) {
  if (n->kind == DT_NODE_SCALAR) {
    scalar_text(o, n);
    return;
  }
  int map = n->kind == DT_NODE_MAP;
  put(o, map ? "{" : "[", 1);
  size_t k = 0;
  for (int part = 0; part < (map ? 2 : 1); part++) {
    const dtNode *m = part ? n->meta : n;
    for (size_t i = 0; m && i < m->n; i++, k++) {
      if (k) put(o, ", ", 2);
      if (map) {
        scalar_text(o, m->keys[i]);
        put(o, ": ", 2);
      }
      flow_text(o, m->items[i]);
    }
  }
  put(o, map ? "}" : "]", 1);
}

static void edit(Patch *P, long a, long b, Str *t) {
  if (t->bad || a < 0 || b < a || b > P->len) P->bad = 1;
  if (!P->bad && P->n == P->cap) {
    size_t cap = P->cap ? 2 * P->cap : 16;
    Edit *e = realloc(P->e, cap * sizeof *e);
    if (!e)
      P->bad = 1;
    else
      P->e = e, P->cap = cap;
  }
  if (P->bad) {
    free(t->s);
    return;
  }
  P->e[P->n++] = (Edit){a, b, t->s ? t->s : calloc(1, 1)};
  if (!P->e[P->n - 1].text) P->bad = 1;
}

/* Start of the line holding offset x; just past the end of that line. */
static long line_start(const Patch *P, long x) {
  while (x > 0 && P->src[x - 1] != '\n') x--;
  return x;
}
static long line_end(const Patch *P, long x) {
  while (x < P->len && P->src[x] != '\n') x++;
  return x < P->len ? x + 1 : x;
}

/* New pairs / items (no span) of a collection with a span. */
static void append_new(Patch *P, const dtNode *n) {
  int map = n->kind == DT_NODE_MAP;
  size_t nnew = 0;
  for (size_t i = 0; i < n->n; i++) nnew += (map ? n->keys[i] : n->items[i])->src0 < 0;
  if (!nnew) return;
  Str t = {0};
  if (n->flow) {
    /* inside the closing bracket: ", k: v" */
    int k = (int)(n->n - nnew);
    for (size_t i = 0; i < n->n; i++) {
      const dtNode *loc = map ? n->keys[i] : n->items[i];
      if (loc->src0 >= 0) continue;
      if (k++) put(&t, ", ", 2);
      if (map) {
        scalar_text(&t, n->keys[i]);
        put(&t, ": ", 2);
      }
      flow_text(&t, n->items[i]);
    }
    long at = n->src1 - 1;
    if (at < 0 || at >= P->len || P->src[at] != (map ? '}' : ']')) P->bad = 1;
    edit(P, at, at, &t);
    return;
  }
  /* block: new lines at the indentation of the first item, after the line
   * on which the last item ends */
  const dtNode *lead = NULL;
  for (size_t i = 0; i < n->n && !lead; i++)
    if ((map ? n->keys[i] : n->items[i])->src0 >= 0) lead = map ? n->keys[i] : n->items[i];
  if (!lead) {
    P->bad = 1;
    return;
  }
  int indent = lead->column - 1 - (map ? 0 : 2);
  if (indent < 0) indent = 0;
  long at = line_end(P, n->src1);
  if (at == P->len && P->len > 0 && P->src[P->len - 1] != '\n') put(&t, "\n", 1);
  for (size_t i = 0; i < n->n; i++) {
    const dtNode *loc = map ? n->keys[i] : n->items[i];
    if (loc->src0 >= 0) continue;
    for (int s = 0; s < indent; s++) put(&t, " ", 1);
    if (map) {
      scalar_text(&t, n->keys[i]);
      put(&t, ": ", 2);
    } else {
      put(&t, "- ", 2);
    }
    flow_text(&t, n->items[i]);
    put(&t, "\n", 1);
  }
  edit(P, at, at, &t);
}

static void walk(Patch *P, const dtNode *n) {
  if (P->bad) return;
  if (n->src0 < 0) { /* a new node where an old one was expected */
    P->bad = 1;
    return;
  }
  if (n->repl) {
    Str t = {0};
    flow_text(&t, n);
    edit(P, n->src0, n->src1, &t);
    return;
  }
  if (n->kind == DT_NODE_SCALAR) {
    if (dt_yaml_text_hash(n->str) == n->h0) return;
    Str t = {0};
    scalar_text(&t, n);
    edit(P, n->src0, n->src1, &t);
    return;
  }
  int map = n->kind == DT_NODE_MAP;
  for (int c = 0; c < n->ncut; c++) { /* removed pairs of a block map: their whole lines */
    Str t = {0};
    edit(P, line_start(P, n->cut[2 * c]), line_end(P, n->cut[2 * c + 1]), &t);
  }
  for (size_t i = 0; i < n->n; i++)
    if ((map ? n->keys[i] : n->items[i])->src0 >= 0) walk(P, n->items[i]);
  for (size_t i = 0; map && n->meta && i < n->meta->n; i++)
    if (n->meta->keys[i]->src0 >= 0) walk(P, n->meta->items[i]);
  append_new(P, n);
}

static int by_start(const void *x, const void *y) {
  const Edit *a = x, *b = y;
  return a->a < b->a ? -1 : a->a > b->a ? 1 : 0;
}

char *dt_yaml_keep(const dtDoc *d) {
  if (!d || !d->src || d->aliases || !d->root) return NULL;
  Patch P = {.src = d->src, .len = (long)d->srclen};
  walk(&P, d->root);
  char *out = NULL;
  if (!P.bad) {
    if (P.n > 1) qsort(P.e, P.n, sizeof *P.e, by_start); /* (no edits: P.e is NULL) */
    for (size_t i = 1; i < P.n; i++)
      if (P.e[i].a < P.e[i - 1].b) P.bad = 1; /* overlapping: not placed */
  }
  if (!P.bad) {
    Str o = {0};
    long at = 0;
    for (size_t i = 0; i < P.n; i++) {
      put(&o, P.src + at, (size_t)(P.e[i].a - at));
      puts_(&o, P.e[i].text);
      at = P.e[i].b;
    }
    put(&o, P.src + at, (size_t)(P.len - at));
    if (!o.s && !o.bad) o.s = calloc(1, 1);
    out = o.bad ? NULL : o.s;
    if (o.bad) free(o.s);
  }
  for (size_t i = 0; i < P.n; i++) free(P.e[i].text);
  free(P.e);
  return out;
}
