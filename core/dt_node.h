/* dtsim: a parsed YAML document as a small tree, every node keeping the
 * file, line and column it came from (for file:line:column errors), so that
 * element parsers, `--set` overrides and the YAML writer share one form. */
#ifndef DT_NODE_H
#define DT_NODE_H

#include <stddef.h>
#include "dt_error.h"

/* Bounds against hostile model files (see README "Security and limits"). */
#define DT_MAX_MODEL_BYTES (256L << 20) /* a model file larger than this is refused */
#define DT_MAX_DEPTH       400          /* nesting levels of maps and sequences */
/* Copying aliases may make the tree at most DT_ALIAS_RATIO times the file's
 * size plus DT_ALIAS_SLACK bytes, counting each scalar's text and
 * DT_NODE_COST per node.  A file without aliases never comes near it (its
 * scalars are its own text, and a node takes about a byte of YAML or more),
 * while a "billion laughs" or one big scalar aliased many times is refused
 * after copying a few megabytes. */
#define DT_ALIAS_RATIO 16
#define DT_ALIAS_SLACK (1L << 20)
#define DT_NODE_COST   8

typedef enum { DT_NODE_SCALAR = 1, DT_NODE_MAP, DT_NODE_SEQ } dtNodeKind;

typedef struct dtNode {
  dtNodeKind kind;
  char *str;        /* scalar text (owned); NULL for map/seq */
  int quoted;       /* scalar was quoted ('..' or "..") in the source */
  int line, column; /* 1-based position of the node's start */
  const char *file; /* file name (points into the owning dtDoc) */
  size_t n;         /* number of items (map: pairs) */
  size_t cap;
  struct dtNode **keys;  /* map only: key scalars, n of them */
  struct dtNode **items; /* map: values; seq: items */
  struct dtIndex *index; /* map only: key -> position, once a map has many keys (owned) */
  struct dtNode *meta;   /* map only: its `x-...` pairs (user metadata) as a map, or NULL */
  /* Where the node stands in the document's source text, so that a document
   * written back keeps the user's comments and layout (dt_doc_write): */
  long src0, src1;    /* byte span of its text [src0, src1); -1: not from the source */
  unsigned long h0;   /* scalar: hash of its text as loaded (an edit in place shows as a change) */
  unsigned char flow; /* map / sequence written in flow style ({...}, [...]) */
  unsigned char repl; /* replaced after loading: written whole over its span */
  long *cut;          /* map: source spans of pairs removed after loading (ncut pairs of offsets) */
  int ncut;
} dtNode;

/* Keys starting with "x-" are user metadata, ignored anywhere in a model:
 * they are kept in the map's meta map (written back by dt_doc_write), so
 * loops over keys/items never see them; dt_node_get and dt_node_map_set with
 * such a key use meta. */
int dt_node_is_meta_key(const char *key);

typedef struct dtDoc {
  char *src; /* the source text as read (owned; NULL for a document built in memory) */
  size_t srclen;
  int aliases; /* the source used aliases (copies share its text): written back plainly */
  char *file;  /* path as given (owned) */
  char *dir;   /* directory of file, for relative paths (owned) */
  dtNode *root;
  char **data_path; /* directories besides dir's tree that table files may come from
                       (absolute, symlinks resolved; owned) */
  size_t ndata;
} dtDoc;

/* Parse a YAML file into a tree.  Returns NULL and fills err on failure
 * (file missing, YAML syntax error with line:column, more than one document,
 * anchors/aliases are resolved to copies).  Caller frees with dt_doc_free. */
dtDoc *dt_doc_load(const char *path, dtError *err);
/* Same from a string; name is used in messages and dir for relative paths. */
dtDoc *dt_doc_load_string(const char *text, const char *name, const char *dir, dtError *err);
void dt_doc_free(dtDoc *d);
/* Allow table files from directory dir (and below) besides the model file's
 * own directory tree (`--data-path DIR`, DTSIM_DATA_PATH).  dir must exist and
 * be a directory; it is stored with symlinks resolved.  0, or DT_ERR_INPUT
 * ("data path 'x': No such file or directory") / DT_ERR_MEMORY. */
int dt_doc_add_data_path(dtDoc *d, const char *dir, dtError *err);

/* Deep copy of a node (file pointer kept as is). Caller frees with dt_node_free. */
dtNode *dt_node_copy(const dtNode *n);
void dt_node_free(dtNode *n);
/* New nodes (file may be NULL). */
dtNode *dt_node_new_scalar(const char *s, const char *file, int line, int column);
dtNode *dt_node_new_map(const char *file, int line, int column);
dtNode *dt_node_new_seq(const char *file, int line, int column);
/* Map: set key to value (value owned by map afterwards; replaces an old one). */
int dt_node_map_set(dtNode *map, const char *key, dtNode *value);
/* Sequence: append item (owned afterwards). */
int dt_node_seq_append(dtNode *seq, dtNode *item);
/* Map lookup (NULL if absent or n is not a map). */
dtNode *dt_node_get(const dtNode *map, const char *key);
/* Remove a key from a map (frees its value). Returns 1 if removed. */
int dt_node_map_remove(dtNode *map, const char *key);
/* Append key -> value to map (metadata keys to its meta map); the key must
 * not be there yet (the YAML loader checks for duplicates first).  Both are
 * owned by map afterwards; on failure (DT_ERR_MEMORY) the caller keeps them. */
int dt_node_map_append_pair(dtNode *map, dtNode *key, dtNode *value);
/* The key node of map's pair with this key (metadata in meta), or NULL. */
const dtNode *dt_node_find_key(const dtNode *map, const char *key);

/* Path access for overrides: "sp1.G", "sp1.spacing_errors.alpha", "motor.J",
 * "simulation.t_end".  A first component that names an element or inertia is
 * looked up under elements: / inertias:; otherwise under the root.  Returns the
 * node (NULL + err if the path does not exist; with did-you-mean). */
dtNode *dt_doc_find_path(dtDoc *d, const char *path, dtError *err);
/* Set the scalar at path to value (creating the last key in an existing map
 * when create is nonzero).  Errors name the path. */
int dt_doc_set_path(dtDoc *d, const char *path, const char *value, int create, dtError *err);

/* Deep copy of a document, data paths included (NULL on out of memory). */
dtDoc *dt_doc_clone(const dtDoc *d);
/* Set the scalar at path to the number v (%.17g, unquoted); create: as in
 * dt_doc_set_path. */
int dt_doc_set_number(dtDoc *d, const char *path, double v, int create, dtError *err);
/* Write the tree as YAML.  A document read from a file keeps its text:
 * comments, layout and quoting stay as the user wrote them, values changed
 * since are written in place, pairs and items added after loading are
 * appended to their map or list (in the map's style), removed pairs are
 * cut out; a document without its source (or with aliases) is written in
 * block style, maps in their order. Returns 0 or err. */
int dt_doc_write(const dtDoc *d, const char *path, dtError *err);
/* Write into a malloc'd string (caller frees). */
char *dt_doc_write_string(const dtDoc *d);

/* ---- helpers for parsers: checks with file:line:column messages ---- */

/* Check that every key of map is in allowed (NULL-terminated); an unknown key
 * gives "unknown key 'kk' in <what> (did you mean 'k'?); expected one of ...".
 * what is e.g. "element 'sp1' (spline)".  Returns 0 or DT_ERR_INPUT. */
int dt_node_check_keys(const dtNode *map, const char *const *allowed, const char *what, const char *elem,
                       dtError *err);
/* Closest string in list (NULL-terminated) by edit distance, or NULL if none
 * is close (distance > max(2, len/3)). */
const char *dt_did_you_mean(const char *s, const char *const *list);
/* Edit distance (Levenshtein). */
int dt_edit_distance(const char *a, const char *b);

/* Fill err pointing at node n. */
int dt_node_error(const dtNode *n, dtError *err, const char *elem, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

/* Length of the plain decimal number ([+-]d[.d][e[+-]d]) at the start of s;
 * 0 if none (stricter than strtod: no nan, inf or hex). */
size_t dt_number_prefix(const char *s);
/* For messages: a bare key ("k") quoted, a phrase ("element 'sp1' k") as
 * given (buf of size holds the quoted form); and what a wrong node holds
 * ("a map", "an empty value", "'text'"). */
const char *dt_node_show_what(const char *what, char *buf, size_t size);
const char *dt_node_show_got(const dtNode *n, char *buf, size_t size);
/* A scalar as a string (must be a scalar). */
int dt_node_string(const dtNode *n, const char **out, const char *what, const char *elem, dtError *err);
/* A scalar as an integer within [lo, hi]. */
int dt_node_int(const dtNode *n, long *out, long lo, long hi, const char *what, const char *elem,
                dtError *err);
/* A scalar as a plain number (no unit) */
int dt_node_number(const dtNode *n, double *out, const char *what, const char *elem, dtError *err);

#endif
