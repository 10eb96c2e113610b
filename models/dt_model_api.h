/* dtsim: operations on a compiled dtModel (core/dt_model.h holds the layout). */
#ifndef DT_MODEL_API_H
#define DT_MODEL_API_H

#include "../core/dt_model.h"

/* Free a model (NULL ok). */
void dt_model_free(dtModel *m);

/* Index by name (-1 if absent); O(1) once the names are indexed. */
int dt_model_inertia(const dtModel *m, const char *name);
int dt_model_elem(const dtModel *m, const char *name);
/* (Re)build the name indexes of m's inertias and elements (the loader does
 * it; so must whoever copies a dtModel).  Out of memory only leaves them
 * unbuilt: look-ups then scan. */
void dt_model_index_names(dtModel *m);
/* The loader appended an inertia (or an element): index its name at once,
 * so that duplicate checks while loading stay O(1). */
void dt_model_index_last_inertia(dtModel *m);
void dt_model_index_last_elem(dtModel *m);

/* SI unit of sensor s's values: "rad/s", "rad", "rad/s2", "N.m", the
 * element type's unit of relative motion ("rad" or "m", and its rate), "teeth"
 * for the engaged teeth of a spline, "-" for a contact flag or a mode. */
const char *dt_sensor_unit(const dtModel *m, int s);

#endif
