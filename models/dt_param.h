/* dtsim: parameters of a compiled model, changed through handles.
 *
 * A path names a number of the model file as `--set` does: "sp1.backlash",
 * "m1.stiffness_variation.amplitude", "sp1.spacing_errors.values.3",
 * "motor.J", "loads.0.torque.harmonics.1.amp", "c1.engage.step.t0",
 * "simulation.t_end", "initial.speed" (a first component that names an
 * element or an inertia is looked up under elements: / inertias:, which may
 * also be written out).  dt_param_find resolves it once; dt_param_set then
 * changes the value in place, checked by the same rules and in the same words
 * as the loader, and recomputes what derives from it (a spline's G, the mass
 * matrix), without YAML text and without compiling again.
 *
 * What sets the model's structure is not a parameter: element types, G,
 * teeth, gear ratios, a backlash that adds or removes contact events.  Change
 * those in the document (dt_doc_set_path) and compile again.
 *
 * Threads: a model is read-only while it simulates.  To simulate variants in
 * parallel, give each thread its own dt_model_clone and set parameters on the
 * clone; a dtData made before a change must be made anew (dt_data_new). */
#ifndef DT_PARAM_H
#define DT_PARAM_H

#include "dt_model_api.h"

/* Owner of a parameter. */
typedef enum {
  DT_PO_ELEM = 1, /* an element's own number (index: element) */
  DT_PO_INERTIA,  /* J, speed, angle of an inertia (index: inertia) */
  DT_PO_LOAD,     /* a number of a load's torque signal (index: load) */
  DT_PO_SIM,      /* simulation.* */
  DT_PO_INITIAL   /* initial.speed */
} dtParamOwner;

/* A resolved parameter (a small value: copy it freely).  Valid for the model
 * it was found on and for every clone of it. */
typedef struct dtParam {
  int owner;      /* dtParamOwner */
  int index;      /* element, inertia or load index (-1: none) */
  int field;      /* element: index into its type's params; inertia: 0 J, 1 speed, 2 angle;
                     simulation: 0 t_end, 1 dt_out, 2 rtol, 3 atol, 4 max_step; initial: 0 speed */
  int item;       /* an ARRAY parameter's element; else 0 */
  int term, slot; /* a signal's term and slot (-1: not a signal number) */
  char path[160]; /* the path as resolved (messages) */
} dtParam;

/* Resolve path on m.  0, or DT_ERR_INPUT with a message that says what the
 * path lacks ("did you mean"), or that a key sets the structure. */
int dt_param_find(const dtModel *m, const char *path, dtParam *h, dtError *err);
/* The current value (SI). */
double dt_param_get(const dtModel *m, const dtParam *h);
/* Set the value (SI) and recompute what derives from it.  On a value the
 * loader would refuse, or one that would change the structure, nothing changes
 * and err says why (file:line:column of the owner in the model file).
 * 0 or DT_ERR_INPUT. */
int dt_param_set(dtModel *m, const dtParam *h, double value, dtError *err);
/* Set from text with a unit, as `--set` reads it ("20 g.cm2", "0.2 mrad"). */
int dt_param_set_text(dtModel *m, const dtParam *h, const char *text, dtError *err);
/* SI unit of the parameter's value ("N.m/rad", "1" dimensionless, ...). */
const char *dt_param_unit(const dtModel *m, const dtParam *h);

/* Every parameter of m, in the order of the model file's sections (inertias,
 * elements, loads, simulation, initial): calls fn for each until it returns
 * nonzero (that value is returned); 0 when all were visited. */
int dt_param_each(const dtModel *m, int (*fn)(const dtParam *h, void *ctx), void *ctx);

/* A deep copy of m that shares nothing with it (NULL + err on out of memory).
 * Caller frees with dt_model_free. */
dtModel *dt_model_clone(const dtModel *m, dtError *err);

#endif
