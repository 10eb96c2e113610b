/* dtsim: dtModel lifetime and lookups. */
#include "dt_model_api.h"

#include <stdlib.h>
#include <string.h>

#include "../elements/dt_element.h"

void dt_model_free(dtModel *m) {
  if (!m) return;
  for (int i = 0; i < m->ninertia; i++) free(m->inertia[i].name);
  for (int e = 0; e < m->nelem; e++) {
    free(m->elem[e].name);
    if (m->elem[e].p && m->elem[e].type && m->elem[e].type->free) m->elem[e].type->free(m->elem[e].p);
  }
  for (int l = 0; l < m->nload; l++) dt_signal_free(&m->load[l].torque);
  for (int s = 0; s < m->nsensor; s++) free(m->sensor[s].name);
  free(m->inertia);
  free(m->elem);
  free(m->body);
  free(m->load);
  free(m->sensor);
  free(m->ms_off);
  free(m->root_off);
  free(m->ss_elem);
  free(m->rowptr);
  free(m->colind);
  free(m->eslot);
  free(m->diag);
  free(m->ss_comp);
  free(m->bcomp);
  free(m->pc_ptr);
  free(m->pc_in);
  free(m->mblk);
  free(m->mb_ptr);
  free(m->mb_mem);
  free(m->mb_off);
  free(m->mb_M);
  free(m->inc_ptr);
  free(m->inc_elem);
  free(m->rootel);
  free(m->name);
  free(m->file);
  dt_index_free(&m->iname);
  dt_index_free(&m->ename);
  free(m);
}

static const char *inertia_name(const void *m, size_t i) { return ((const dtModel *)m)->inertia[i].name; }
static const char *elem_name(const void *m, size_t i) { return ((const dtModel *)m)->elem[i].name; }

void dt_model_index_names(dtModel *m) {
  dt_index_build(&m->iname, (size_t)m->ninertia, m, inertia_name);
  dt_index_build(&m->ename, (size_t)m->nelem, m, elem_name);
}

void dt_model_index_last_inertia(dtModel *m) {
  if (m->ninertia > 0 && m->iname.n + 1 == (size_t)m->ninertia)
    dt_index_add(&m->iname, (size_t)m->ninertia - 1, m, inertia_name);
}

void dt_model_index_last_elem(dtModel *m) {
  if (m->nelem > 0 && m->ename.n + 1 == (size_t)m->nelem)
    dt_index_add(&m->ename, (size_t)m->nelem - 1, m, elem_name);
}

/* The index covers the first n names while the loader is still adding. */
int dt_model_inertia(const dtModel *m, const char *name) {
  if (dt_index_ready(&m->iname) && m->iname.n == (size_t)m->ninertia)
    return (int)dt_index_find(&m->iname, name, m, inertia_name);
  for (int i = 0; i < m->ninertia; i++)
    if (strcmp(m->inertia[i].name, name) == 0) return i;
  return -1;
}

int dt_model_elem(const dtModel *m, const char *name) {
  if (dt_index_ready(&m->ename) && m->ename.n == (size_t)m->nelem)
    return (int)dt_index_find(&m->ename, name, m, elem_name);
  for (int e = 0; e < m->nelem; e++)
    if (strcmp(m->elem[e].name, name) == 0) return e;
  return -1;
}

const char *dt_sensor_unit(const dtModel *m, int s) {
  const dtSensor *se = &m->sensor[s];
  const dtElemType *t =
      se->q >= DT_Q_TORQUE && se->index >= 0 && se->index < m->nelem ? m->elem[se->index].type : NULL;
  switch (se->q) {
    case DT_Q_SPEED: return "rad/s";
    case DT_Q_ANGLE: return "rad";
    case DT_Q_ACCEL: return "rad/s2";
    case DT_Q_TORQUE: return "N.m";
    case DT_Q_RELANGLE: return t && t->rel_unit ? t->rel_unit : "rad";
    case DT_Q_RELSPEED: return t && t->rel_rate_unit ? t->rel_rate_unit : "rad/s";
    case DT_Q_CONTACT: return t && t->contact == DT_CONTACT_TEETH ? "teeth" : "-";
    case DT_Q_FORCE: return "N";
    default: return "-";
  }
}
