/* dtsim: string index by open addressing (see dt_hash.h). */
#include "dt_hash.h"

#include <stdlib.h>
#include <string.h>
#include <sys/random.h>

/* SipHash-1-3 (Aumasson and Bernstein; the variant Python and Rust use for
 * their dictionaries): one compression round, three finalisation rounds. */
#define ROTL(x, b) (uint64_t)(((x) << (b)) | ((x) >> (64 - (b))))
#define SIPROUND       \
  do {                 \
    v0 += v1;          \
    v1 = ROTL(v1, 13); \
    v1 ^= v0;          \
    v0 = ROTL(v0, 32); \
    v2 += v3;          \
    v3 = ROTL(v3, 16); \
    v3 ^= v2;          \
    v0 += v3;          \
    v3 = ROTL(v3, 21); \
    v3 ^= v0;          \
    v2 += v1;          \
    v1 = ROTL(v1, 17); \
    v1 ^= v2;          \
    v2 = ROTL(v2, 32); \
  } while (0)

static uint64_t load_le(const unsigned char *p, size_t n) {
  uint64_t m = 0;
  for (size_t i = 0; i < n; i++) m |= (uint64_t)p[i] << (8 * i);
  return m;
}

static uint64_t siphash13(const char *s, uint64_t k0, uint64_t k1) {
  const unsigned char *in = (const unsigned char *)s;
  size_t len = strlen(s);
  uint64_t v0 = 0x736f6d6570736575ULL ^ k0, v1 = 0x646f72616e646f6dULL ^ k1;
  uint64_t v2 = 0x6c7967656e657261ULL ^ k0, v3 = 0x7465646279746573ULL ^ k1;
  size_t full = len - len % 8;
  for (size_t i = 0; i < full; i += 8) {
    uint64_t m = load_le(in + i, 8);
    v3 ^= m;
    SIPROUND;
    v0 ^= m;
  }
  uint64_t b = ((uint64_t)len << 56) | load_le(in + full, len % 8);
  v3 ^= b;
  SIPROUND;
  v0 ^= b;
  v2 ^= 0xff;
  SIPROUND;
  SIPROUND;
  SIPROUND;
  return v0 ^ v1 ^ v2 ^ v3;
}

void dt_index_init(dtIndex *x) { memset(x, 0, sizeof *x); }

void dt_index_free(dtIndex *x) {
  free(x->slot);
  dt_index_init(x);
}

int dt_index_ready(const dtIndex *x) { return x && x->slot != NULL; }

/* A fresh key per table; without getrandom the table's address still
 * varies between runs (ASLR), which is all the key has to do. */
static void draw_key(dtIndex *x) {
  uint64_t k[2];
  if (getrandom(k, sizeof k, GRND_NONBLOCK) != (ssize_t)sizeof k) {
    k[0] = (uint64_t)(uintptr_t)x * 0x9e3779b97f4a7c15ULL;
    k[1] = (uint64_t)(uintptr_t)&k ^ 0xd1b54a32d192ed03ULL;
  }
  x->k0 = k[0];
  x->k1 = k[1];
}

static void put(dtIndexSlot *slot, size_t cap, size_t pos, uint64_t h) {
  size_t i = (size_t)h & (cap - 1);
  while (slot[i].pos1) i = (i + 1) & (cap - 1);
  slot[i].pos1 = pos + 1;
  slot[i].h = h;
}

/* Move to a table of newcap slots. 0 or -1 (x unchanged). */
static int resize(dtIndex *x, size_t newcap) {
  dtIndexSlot *s = calloc(newcap, sizeof *s);
  if (!s) return -1;
  for (size_t i = 0; i < x->cap; i++)
    if (x->slot[i].pos1) put(s, newcap, x->slot[i].pos1 - 1, x->slot[i].h);
  free(x->slot);
  x->slot = s;
  x->cap = newcap;
  return 0;
}

int dt_index_build(dtIndex *x, size_t n, const void *ctx, dtKeyOf key) {
  dt_index_free(x);
  size_t cap = 16;
  while (cap < 2 * n + 2) cap *= 2;
  draw_key(x);
  if (resize(x, cap)) {
    dt_index_free(x);
    return -1;
  }
  for (size_t i = 0; i < n; i++) put(x->slot, x->cap, i, siphash13(key(ctx, i), x->k0, x->k1));
  x->n = n;
  return 0;
}

int dt_index_add(dtIndex *x, size_t pos, const void *ctx, dtKeyOf key) {
  if (!x->slot) return dt_index_build(x, pos + 1, ctx, key);
  if (2 * (x->n + 1) > x->cap && resize(x, 2 * x->cap)) {
    dt_index_free(x);
    return -1;
  }
  put(x->slot, x->cap, pos, siphash13(key(ctx, pos), x->k0, x->k1));
  x->n++;
  return 0;
}

long dt_index_find(const dtIndex *x, const char *s, const void *ctx, dtKeyOf key) {
  if (!x || !x->slot || !s) return -1;
  uint64_t h = siphash13(s, x->k0, x->k1);
  for (size_t i = (size_t)h & (x->cap - 1); x->slot[i].pos1; i = (i + 1) & (x->cap - 1)) {
    size_t pos = x->slot[i].pos1 - 1;
    if (x->slot[i].h == h && strcmp(key(ctx, pos), s) == 0) return (long)pos;
  }
  return -1;
}
