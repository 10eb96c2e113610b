/* dtsim: deep copies of a compiled model (dt_model_clone, dt_param.h): one
 * per thread, each changed through parameter handles while the others
 * simulate.  Every pointer of dtModel is copied here; a field added to
 * dtModel without a line below is shared by the copy and freed twice, which
 * the clone tests under ASan catch. */
#include <stdlib.h>
#include <string.h>

#include "../elements/dt_element.h"
#include "dt_param.h"

/* n elements of size sz from src into *dst (at least one, as the structure
 * builder allocates); 0 or -1. */
static int dup_array(void *dst, const void *src, size_t n, size_t sz) {
  void **d = dst;
  *d = NULL;
  if (!src) return n ? -1 : 0; /* n items without an array: not a model */
  *d = malloc((n ? n : 1) * sz);
  if (!*d) return -1;
  if (n) memcpy(*d, src, n * sz);
  return 0;
}

static int dup_str(char **dst, const char *src) {
  *dst = NULL;
  if (!src) return 0;
  *dst = strdup(src);
  return *dst ? 0 : -1;
}

static int copy_elements(dtModel *c, const dtModel *m) {
  if (!m->elem) return 0;
  c->elem = calloc((size_t)(m->nelem ? m->nelem : 1), sizeof *c->elem);
  if (!c->elem) return -1;
  c->elem_cap = m->nelem ? m->nelem : 1;
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *s = &m->elem[e];
    dtElem *d = &c->elem[e];
    *d = *s;
    d->name = NULL;
    d->p = NULL;
    if (dup_str(&d->name, s->name)) return -1;
    if (!s->p) continue;
    if (s->type->copy) {
      if (s->type->copy(s, &d->p)) return -1;
    } else {
      if (!s->type->psize || !(d->p = malloc(s->type->psize))) return -1;
      memcpy(d->p, s->p, s->type->psize);
    }
  }
  return 0;
}

/* Inertias, sensors and loads; each count is set once its array exists, so
 * that dt_model_free of a half-made copy frees what is there. */
static int copy_named(dtModel *c, const dtModel *m) {
  if (dup_array(&c->inertia, m->inertia, (size_t)m->ninertia, sizeof *m->inertia)) return -1;
  for (int i = 0; i < m->ninertia; i++) c->inertia[i].name = NULL;
  c->ninertia = m->ninertia;
  for (int i = 0; i < m->ninertia; i++)
    if (dup_str(&c->inertia[i].name, m->inertia[i].name)) return -1;
  if (dup_array(&c->sensor, m->sensor, (size_t)m->nsensor, sizeof *m->sensor)) return -1;
  for (int s = 0; s < m->nsensor; s++) c->sensor[s].name = NULL;
  c->nsensor = m->nsensor;
  for (int s = 0; s < m->nsensor; s++)
    if (dup_str(&c->sensor[s].name, m->sensor[s].name)) return -1;
  if (m->load) {
    c->load = calloc((size_t)(m->nload ? m->nload : 1), sizeof *c->load);
    if (!c->load) return -1;
    c->nload = m->nload;
    for (int l = 0; l < m->nload; l++) {
      c->load[l].inertia = m->load[l].inertia;
      if (dt_signal_copy(&c->load[l].torque, &m->load[l].torque)) return -1;
    }
  }
  return 0;
}

/* The structure's integer arrays and the mass matrix. */
static int copy_structure(dtModel *c, const dtModel *m) {
  size_t E = (size_t)m->nelem, N = (size_t)m->ninertia, B = (size_t)m->nbody, S = (size_t)m->nstate;
  size_t ncomp = (size_t)m->ncomp, nbk = (size_t)m->nmblk;
  int bad = dup_array(&c->body, m->body, B, sizeof *m->body);
  bad |= dup_array(&c->ms_off, m->ms_off, E + 1, sizeof(int));
  bad |= dup_array(&c->root_off, m->root_off, E + 1, sizeof(int));
  bad |= dup_array(&c->ss_elem, m->ss_elem, E + 1, sizeof(int));
  bad |= dup_array(&c->rowptr, m->rowptr, S + 1, sizeof(int));
  bad |= dup_array(&c->colind, m->colind, (size_t)m->nnz, sizeof(int));
  bad |= dup_array(&c->eslot, m->eslot, 8 * E + 1, sizeof(int));
  bad |= dup_array(&c->diag, m->diag, S, sizeof(int));
  bad |= dup_array(&c->ss_comp, m->ss_comp, B, sizeof(int));
  bad |= dup_array(&c->bcomp, m->bcomp, B, sizeof(int));
  bad |= dup_array(&c->pc_ptr, m->pc_ptr, ncomp + 1, sizeof(int));
  bad |= dup_array(&c->pc_in, m->pc_in, m->pc_ptr ? (size_t)m->pc_ptr[ncomp] : 0, sizeof(int));
  bad |= dup_array(&c->mblk, m->mblk, B, sizeof(int));
  bad |= dup_array(&c->mb_ptr, m->mb_ptr, nbk + 1, sizeof(int));
  bad |= dup_array(&c->mb_mem, m->mb_mem, B, sizeof(int));
  bad |= dup_array(&c->mb_off, m->mb_off, nbk + 1, sizeof(int));
  bad |= dup_array(&c->mb_M, m->mb_M, m->mb_off ? (size_t)m->mb_off[nbk] + 1 : 0, sizeof(double));
  bad |= dup_array(&c->inc_ptr, m->inc_ptr, N + 1, sizeof(int));
  bad |= dup_array(&c->inc_elem, m->inc_elem, m->inc_ptr ? (size_t)m->inc_ptr[N] : 0, sizeof(int));
  bad |= dup_array(&c->rootel, m->rootel, (size_t)m->nrootel, sizeof(int));
  return bad ? -1 : 0;
}

dtModel *dt_model_clone(const dtModel *m, dtError *err) {
  dtModel *c = malloc(sizeof *c);
  if (!c) goto oom;
  *c = *m;
  /* nothing of m's memory is kept: every pointer is replaced below */
  c->name = c->file = NULL;
  c->inertia = NULL;
  c->elem = NULL;
  c->body = NULL;
  c->load = NULL;
  c->sensor = NULL;
  c->ms_off = c->root_off = c->ss_elem = c->rowptr = c->colind = c->eslot = c->diag = NULL;
  c->ss_comp = c->bcomp = c->pc_ptr = c->pc_in = c->mblk = c->mb_ptr = c->mb_mem = c->mb_off = NULL;
  c->mb_M = NULL;
  c->inc_ptr = c->inc_elem = c->rootel = NULL;
  dt_index_init(&c->iname); /* the name indexes are rebuilt for the copy's own arrays */
  dt_index_init(&c->ename);
  c->ninertia = c->nsensor = c->nload = c->nelem = 0; /* set as the arrays exist (dt_model_free) */
  if (dup_str(&c->name, m->name) || dup_str(&c->file, m->file)) goto oom;
  if (copy_named(c, m) || copy_structure(c, m)) goto oom;
  int bad = copy_elements(c, m);
  c->nelem = c->elem ? m->nelem : 0; /* elements not reached are zeroed (no type, no p) */
  if (bad) goto oom;
  dt_model_index_names(c);
  return c;
oom:
  dt_model_free(c);
  dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory copying the model");
  return NULL;
}
