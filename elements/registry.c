/* dtsim: the one table of element types. Adding an element type is one file
 * under elements/, one line here and one test. */
#include <stdio.h>
#include <string.h>

#include "dt_element.h"

extern const dtElemType dt_shaft_type;
extern const dtElemType dt_damper_type;
extern const dtElemType dt_spline_type;
extern const dtElemType dt_gear_mesh_type;
extern const dtElemType dt_friction_type;
extern const dtElemType dt_clutch_type;
extern const dtElemType dt_brake_type;
extern const dtElemType dt_one_way_clutch_type;
extern const dtElemType dt_ideal_gear_type;
extern const dtElemType dt_clearance_type;
extern const dtElemType dt_lossy_gear_type;
extern const dtElemType dt_planet_mesh_type;
extern const dtElemType dt_planetary_type;
extern const dtElemType dt_limited_slip_type;
extern const dtElemType dt_differential_type;

static const dtElemType *const types[] = {
    &dt_shaft_type,      &dt_damper_type,    &dt_spline_type,     &dt_gear_mesh_type,
    &dt_friction_type,   &dt_clutch_type,    &dt_brake_type,      &dt_one_way_clutch_type,
    &dt_ideal_gear_type, &dt_clearance_type, &dt_lossy_gear_type, &dt_planet_mesh_type,
    &dt_planetary_type,  &dt_limited_slip_type, &dt_differential_type,
};

const dtElemType *dt_elem_type(const char *name) {
  for (size_t i = 0; i < sizeof types / sizeof types[0]; i++)
    if (strcmp(types[i]->name, name) == 0) return types[i];
  return NULL;
}

int dt_elem_type_count(void) { return (int)(sizeof types / sizeof types[0]); }

const dtElemType *dt_elem_type_at(int i) { return i >= 0 && i < dt_elem_type_count() ? types[i] : NULL; }

int dt_elem_type_list(int (*filter)(const dtElemType *t), const char **list, int cap, const char *sep,
                      char *buf, size_t n) {
  int k = 0;
  if (buf && n) buf[0] = '\0';
  for (int i = 0; i < dt_elem_type_count(); i++) {
    if (filter && !filter(types[i])) continue;
    if (list && k < cap - 1) list[k] = types[i]->name;
    if (buf && n) {
      size_t len = strlen(buf);
      snprintf(buf + len, n - len, "%s%s", k ? sep : "", types[i]->name);
    }
    k++;
  }
  if (list && cap > 0) list[k < cap - 1 ? k : cap - 1] = NULL;
  return k;
}
