/* dtsim: numbers with units ("1500 rpm", "0.2 mrad", "4e5 N.m/rad"),
 * converted with UDUNITS-2 to SI and checked against the expected dimension. */
#ifndef DT_UNITS_H
#define DT_UNITS_H

#include "dt_node.h"

typedef struct dtUnits dtUnits; /* opaque; owns a ut_system, loaded lazily */

/* Create a units context (cheap: the UDUNITS-2 database is read on first use
 * of a string with a unit).  Caller frees with dt_units_free. */
dtUnits *dt_units_new(void);
void dt_units_free(dtUnits *u);

/* Read a number at node n.  A plain number is taken as SI.  A string
 * "<number> <unit>" is converted to si_unit (a UDUNITS-2 expression, e.g.
 * "N.m/rad", "kg.m2", "rad/s", "s", "rad", "m", "N/m", "N.m.s/rad", "N.m",
 * "Hz"); a unit of the wrong dimension gives "... has unit 'mm', which is not
 * convertible to 'rad/s' (expected <what>)".  u may be NULL only if no unit
 * strings are expected.  Returns 0 or DT_ERR_INPUT with err filled. */
int dt_units_value(dtUnits *u, const dtNode *n, const char *si_unit, double *out, const char *what,
                   const char *elem, dtError *err);

/* Same on a bare string (for CLI --set values, --bounds): file/line unknown. */
int dt_units_parse(dtUnits *u, const char *text, const char *si_unit, double *out, dtError *err);

#endif
