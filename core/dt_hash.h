/* dtsim: a string index over an array the caller owns (open addressing,
 * linear probing), so that name and key look-ups cost O(1) and loading a
 * model scales linearly with its size.
 *
 * Why not a library: GLib's GHashTable allocates with g_malloc, which aborts
 * when memory runs out (the library must return an error instead), and
 * POSIX hsearch_r tables can neither grow nor delete.  The hash is SipHash-1-3
 * keyed per table from getrandom(2), so that a hostile model file cannot
 * choose names that collide and turn look-ups quadratic again.  The seed
 * changes only where names sit in the table, never a result. */
#ifndef DT_HASH_H
#define DT_HASH_H

#include <stddef.h>
#include <stdint.h>

/* Key of position i of the caller's array (ctx), a NUL-terminated string. */
typedef const char *(*dtKeyOf)(const void *ctx, size_t i);

typedef struct dtIndexSlot {
  size_t pos1; /* position + 1; 0 = empty */
  uint64_t h;  /* hash of the key (for growing without rehashing) */
} dtIndexSlot;

typedef struct dtIndex {
  dtIndexSlot *slot; /* cap slots (owned); NULL: no table (callers scan) */
  size_t cap;        /* power of two; at most half full */
  size_t n;          /* positions indexed */
  uint64_t k0, k1;   /* SipHash key of this table */
} dtIndex;

/* An empty index (no allocation). */
void dt_index_init(dtIndex *x);
/* Free the table (x stays valid and empty). */
void dt_index_free(dtIndex *x);
/* Index positions 0..n-1 of ctx (replacing what x held).  0, or -1 when out
 * of memory (x is then empty: callers fall back to scanning). */
int dt_index_build(dtIndex *x, size_t n, const void *ctx, dtKeyOf key);
/* Add position pos (its key must not be indexed yet).  0, or -1 when out of
 * memory (x is then freed and empty). */
int dt_index_add(dtIndex *x, size_t pos, const void *ctx, dtKeyOf key);
/* Position whose key equals s, or -1 (also when x has no table). */
long dt_index_find(const dtIndex *x, const char *s, const void *ctx, dtKeyOf key);
/* 1 if x holds a table (look-ups through it are valid), else 0. */
int dt_index_ready(const dtIndex *x);

#endif
