/* dtsim: the plate-clutch law shared by clutch, brake and one_way_clutch
 * (defined in clutch.c): fn(t) = fn_max*engage(t), mu(|w|) constant or
 * tabulated, cgeo, peak. */
#ifndef DT_CLUTCH_LAW_H
#define DT_CLUTCH_LAW_H

#include "dt_element.h"

typedef struct dtClutchLaw dtClutchLaw;

/* Its parameters (fn_max, cgeo, peak, mu, engage) and their access, shared
 * by the three element types that use the law. */
extern const dtParamDesc dt_clutch_law_params[];
extern const int dt_clutch_law_nparams;
double *dt_clutch_law_param_ptr(dtElem *e, const dtParamDesc *d, int i, char *why, size_t n);
dtSignal *dt_clutch_law_param_signal(dtElem *e, const dtParamDesc *d);
int dt_clutch_law_copy(const dtElem *src, void **dst);

/* Parse fn_max, mu | mu_table, peak, cgeo, engage of element map n. */
int dt_clutch_law_parse(dtClutchLaw **out, const dtNode *n, const dtParseCtx *c, int fn_required,
                        dtError *err);
void dt_clutch_law_free(void *pv);
double dt_clutch_law_fn(const dtClutchLaw *L, double t);              /* normal force [N] */
double dt_clutch_law_mu(const dtClutchLaw *L, double w, double *dmu); /* mu(|w|), slope */
double dt_clutch_law_cgeo(const dtClutchLaw *L);
double dt_clutch_law_peak(const dtClutchLaw *L);
double dt_clutch_law_fn_max(const dtClutchLaw *L);
double dt_clutch_law_next_break(const dtClutchLaw *L, double t); /* engage jumps */

#endif
