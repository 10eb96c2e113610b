/* dtsim: the one table of element types. Adding an element type is one file
 * under elements/, one line here and one test. */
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

static const dtElemType *const types[] = {
    &dt_shaft_type,      &dt_damper_type,    &dt_spline_type,     &dt_gear_mesh_type,
    &dt_friction_type,   &dt_clutch_type,    &dt_brake_type,      &dt_one_way_clutch_type,
    &dt_ideal_gear_type, &dt_clearance_type, &dt_lossy_gear_type,
};

static const char *const names[] = {"shaft",      "damper",    "spline",     "gear_mesh",
                                    "friction",   "clutch",    "brake",      "one_way_clutch",
                                    "ideal_gear", "clearance", "lossy_gear", NULL};

const dtElemType *dt_elem_type(const char *name) {
  for (size_t i = 0; i < sizeof types / sizeof types[0]; i++)
    if (strcmp(types[i]->name, name) == 0) return types[i];
  return NULL;
}

const char *const *dt_elem_type_names(void) { return names; }
