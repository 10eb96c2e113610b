/* dtsim: operations on a compiled dtModel (core/dt_model.h holds the layout). */
#ifndef DT_MODEL_API_H
#define DT_MODEL_API_H

#include "../core/dt_model.h"

/* Free a model (NULL ok). */
void dt_model_free(dtModel *m);

/* Index by name (-1 if absent). */
int dt_model_inertia(const dtModel *m, const char *name);
int dt_model_elem(const dtModel *m, const char *name);

/* SI unit of sensor s's values: "rad/s", "rad", "rad/s2", "N.m", the
 * element type's unit of relative motion ("rad" or "m", and its rate), "teeth"
 * for the engaged teeth of a spline, "-" for a contact flag or a mode. */
const char *dt_sensor_unit(const dtModel *m, int s);

#endif
