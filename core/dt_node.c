/* dtsim: the dtNode tree and its API (see dt_node.h): nodes, maps with a
 * hash index once they grow, user metadata (`x-...` keys) kept apart, path
 * access for overrides, documents, checks and scalar readers for parsers.
 * Reading and writing YAML text is in dt_yaml.c. */
#include "dt_node.h"

#include <ctype.h>
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "dt_hash.h"

#define DT_MAX_PATH 64
/* A map gets a hash index from this many keys on; smaller ones are scanned. */
#define DT_INDEX_MIN 12

/* ------------------------------------------------------------------ nodes */

static dtNode *node_alloc(dtNodeKind kind, const char *file, int line, int column) {
  dtNode *n = calloc(1, sizeof *n);
  if (!n) return NULL;
  n->kind = kind;
  n->file = file;
  n->line = line;
  n->column = column;
  n->src0 = n->src1 = -1; /* not from the source until the loader says */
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

static void index_drop(dtNode *map) {
  if (!map->index) return;
  dt_index_free(map->index);
  free(map->index);
  map->index = NULL;
}

void dt_node_free(dtNode *n) {
  if (!n) return;
  for (size_t i = 0; i < n->n; i++) {
    if (n->keys) dt_node_free(n->keys[i]);
    dt_node_free(n->items[i]);
  }
  index_drop(n);
  dt_node_free(n->meta);
  free(n->cut);
  free(n->keys);
  free(n->items);
  free(n->str);
  free(n);
}

int dt_node_is_meta_key(const char *key) { return key && key[0] == 'x' && key[1] == '-'; }

static const char *key_of(const void *map, size_t i) { return ((const dtNode *)map)->keys[i]->str; }

/* (Re)build the index of a map large enough to have one.  Out of memory
 * only costs speed: without an index the map is scanned. */
static void index_refresh(dtNode *map) {
  if (map->n < DT_INDEX_MIN) {
    index_drop(map);
    return;
  }
  if (!map->index) {
    if (!(map->index = malloc(sizeof *map->index))) return;
    dt_index_init(map->index);
  }
  if (dt_index_build(map->index, map->n, map, key_of)) index_drop(map);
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

/* Append a pair (the key must not be there yet).  On failure the caller
 * still owns key and value. */
static int map_append(dtNode *map, dtNode *key, dtNode *value) {
  if (node_grow(map)) return DT_ERR_MEMORY;
  map->keys[map->n] = key;
  map->items[map->n] = value;
  map->n++;
  if (map->index) {
    if (dt_index_add(map->index, map->n - 1, map, key_of)) index_drop(map);
  } else if (map->n == DT_INDEX_MIN) {
    index_refresh(map);
  }
  return 0;
}

/* Append to the metadata map of map (created when first needed). */
static int meta_append(dtNode *map, dtNode *key, dtNode *value) {
  if (!map->meta && !(map->meta = node_alloc(DT_NODE_MAP, map->file, key->line, key->column)))
    return DT_ERR_MEMORY;
  return map_append(map->meta, key, value);
}

static dtNode *map_copy(const dtNode *n, dtNode *c) {
  for (size_t i = 0; i < n->n; i++) {
    dtNode *k = dt_node_copy(n->keys[i]), *v = dt_node_copy(n->items[i]);
    if (k && v && map_append(c, k, v) == 0) continue;
    dt_node_free(k);
    dt_node_free(v);
    return NULL;
  }
  if (n->meta && !(c->meta = dt_node_copy(n->meta))) return NULL;
  return c;
}

dtNode *dt_node_copy(const dtNode *n) {
  if (!n) return NULL;
  dtNode *c = n->kind == DT_NODE_SCALAR ? dt_node_new_scalar(n->str, n->file, n->line, n->column)
                                        : node_alloc(n->kind, n->file, n->line, n->column);
  if (!c) return NULL;
  c->quoted = n->quoted;
  c->src0 = n->src0, c->src1 = n->src1, c->h0 = n->h0, c->flow = n->flow, c->repl = n->repl;
  if (n->ncut) {
    if (!(c->cut = malloc(2 * (size_t)n->ncut * sizeof *c->cut))) {
      dt_node_free(c);
      return NULL;
    }
    memcpy(c->cut, n->cut, 2 * (size_t)n->ncut * sizeof *c->cut);
    c->ncut = n->ncut;
  }
  if (n->kind == DT_NODE_MAP) {
    if (map_copy(n, c)) return c;
    dt_node_free(c);
    return NULL;
  }
  for (size_t i = 0; i < n->n; i++) {
    dtNode *v = dt_node_copy(n->items[i]);
    if (v && dt_node_seq_append(c, v) == 0) continue;
    dt_node_free(v);
    dt_node_free(c);
    return NULL;
  }
  return c;
}

static long map_index(const dtNode *map, const char *key) {
  if (!map || map->kind != DT_NODE_MAP || !key) return -1;
  if (map->index) return dt_index_find(map->index, key, map, key_of);
  for (size_t i = 0; i < map->n; i++)
    if (map->keys[i]->str && strcmp(map->keys[i]->str, key) == 0) return (long)i;
  return -1;
}

/* The map a key lives in: metadata keys in meta (which may be NULL). */
static const dtNode *home(const dtNode *map, const char *key) {
  if (map && map->kind == DT_NODE_MAP && dt_node_is_meta_key(key)) return map->meta;
  return map;
}

dtNode *dt_node_get(const dtNode *map, const char *key) {
  const dtNode *h = home(map, key);
  long i = map_index(h, key);
  return i < 0 ? NULL : h->items[i];
}

/* On failure the caller still owns value (so a failed call never frees it). */
int dt_node_map_set(dtNode *map, const char *key, dtNode *value) {
  if (!map || map->kind != DT_NODE_MAP || !key || !value) return DT_ERR_INPUT;
  dtNode *h = (dtNode *)home(map, key);
  long i = map_index(h, key);
  if (i >= 0) {
    dtNode *old = h->items[i];
    if (old != value) {
      /* a new node in the old one's place is written over the old text */
      if (value->src0 < 0 && old->src0 >= 0) {
        value->src0 = old->src0, value->src1 = old->src1;
        value->repl = 1;
      }
      dt_node_free(old);
    }
    h->items[i] = value;
    return 0;
  }
  dtNode *k = dt_node_new_scalar(key, map->file, value->line, value->column);
  int rc = !k                         ? DT_ERR_MEMORY
           : dt_node_is_meta_key(key) ? meta_append(map, k, value)
                                      : map_append(map, k, value);
  if (rc) {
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
  dtNode *h = (dtNode *)home(map, key);
  long i = map_index(h, key);
  if (i < 0) return 0;
  /* the source text of the pair goes too: a block map's lines are cut; a
   * flow map is written anew */
  if (h->keys[i]->src0 >= 0 && !h->flow) {
    long *c = realloc(h->cut, 2 * ((size_t)h->ncut + 1) * sizeof *c);
    if (!c) return DT_ERR_MEMORY;
    h->cut = c;
    c[2 * h->ncut] = h->keys[i]->src0;
    c[2 * h->ncut + 1] = h->items[i]->src1;
    h->ncut++;
  } else if (h->src0 >= 0) {
    h->repl = 1;
  }
  dt_node_free(h->keys[i]);
  dt_node_free(h->items[i]);
  size_t rest = h->n - (size_t)i - 1;
  memmove(h->keys + i, h->keys + i + 1, rest * sizeof *h->keys);
  memmove(h->items + i, h->items + i + 1, rest * sizeof *h->items);
  h->n--;
  /* positions after i moved: the index must be rebuilt (removal is rare) */
  if (h->index) index_refresh(h);
  return 1;
}

/* Used by the YAML loader (dt_yaml.c): append a converted pair, metadata
 * keys to meta; a duplicate key is refused there before this is called. */
int dt_node_map_append_pair(dtNode *map, dtNode *key, dtNode *value) {
  return dt_node_is_meta_key(key->str) ? meta_append(map, key, value) : map_append(map, key, value);
}

/* The pair of map with this key (metadata keys looked up in meta), or NULL. */
const dtNode *dt_node_find_key(const dtNode *map, const char *key) {
  const dtNode *h = home(map, key);
  long i = map_index(h, key);
  return i < 0 ? NULL : h->keys[i];
}

/* ------------------------------------------------------------------ docs */

void dt_doc_free(dtDoc *d) {
  if (!d) return;
  dt_node_free(d->root);
  free(d->src);
  for (size_t i = 0; i < d->ndata; i++) free(d->data_path[i]);
  free(d->data_path);
  free(d->file);
  free(d->dir);
  free(d);
}

int dt_doc_add_data_path(dtDoc *d, const char *dir, dtError *err) {
  if (!d || !dir || !*dir)
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "data path: expected a directory name");
  char *real = realpath(dir, NULL);
  struct stat sb;
  if (!real || stat(real, &sb) != 0 || !S_ISDIR(sb.st_mode)) {
    int e = real ? ENOTDIR : errno;
    free(real);
    if (e == ENOMEM) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "data path '%.200s': %s", dir, strerror(e));
  }
  char **l = realloc(d->data_path, (d->ndata + 1) * sizeof *l);
  if (!l) {
    free(real);
    return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  }
  d->data_path = l;
  d->data_path[d->ndata++] = real;
  return 0;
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
  c->aliases = d->aliases;
  if (d->src && (c->src = malloc(d->srclen + 1))) {
    memcpy(c->src, d->src, d->srclen + 1);
    c->srclen = d->srclen;
  }
  c->root = d->root ? dt_node_copy(d->root) : NULL;
  int bad = !c->file || !c->dir || (d->root && !c->root) || (d->src && !c->src);
  if (!bad && d->ndata) {
    c->data_path = calloc(d->ndata, sizeof *c->data_path);
    bad = !c->data_path;
    for (size_t i = 0; !bad && i < d->ndata; i++) {
      bad = !(c->data_path[i] = strdup(d->data_path[i]));
      c->ndata += !bad;
    }
  }
  if (bad) {
    dt_doc_free(c);
    return NULL;
  }
  return c;
}

int dt_doc_set_number(dtDoc *d, const char *path, double v, int create, dtError *err) {
  /* the shortest text that reads back as v */
  char buf[64];
  for (int prec = 15; prec <= 17; prec++) {
    snprintf(buf, sizeof buf, "%.*g", prec, v);
    if (strtod(buf, NULL) == v) break;
  }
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
  if (!ok)
    return dt_node_error(n, err, elem, "%s must be a number, got %s", w, dt_node_show_got(n, gb, sizeof gb));
  if (out) *out = v;
  return 0;
}
