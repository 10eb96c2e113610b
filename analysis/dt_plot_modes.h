/* dtsim: plots of modes (PLplot through dt_plot_xy): the mode shapes against
 * the inertias' names, and the natural frequencies against the load scale
 * with the modes followed from load to load by the MAC of their shapes (a
 * line per physical mode, broken where a contact change makes its frequency
 * step, never joining two different modes). */
#ifndef DT_PLOT_MODES_H
#define DT_PLOT_MODES_H

#include "../core/dt_model.h"
#include "dt_linear.h"

/* png_path: the elastic modes with shapes (at most 8, distinct colours) at
 * every inertia, named on the x axis (numbered beyond 40 inertias), legend
 * beside the frame; a note names the modes left out (rigid-body modes, those
 * beyond 8 or without a shape).  0, or an error (DT_ERR_INPUT: no elastic
 * mode with a shape). */
int dt_plot_mode_shapes(const char *png_path, const dtModel *m, const dtModes *md, dtError *err);

/* Modes followed across a load sweep. */
typedef struct dtModeTrack {
  int np, cap;     /* load points so far, and the most there will be */
  int ntrack;      /* tracks (physical modes) */
  int nin, nel;    /* inertias, elements */
  double *scale;   /* cap: load scale of each point */
  double *freq;    /* ntrack x cap: frequency [Hz] of each track at each point (NAN: absent) */
  int *brk;        /* ntrack x cap: 1 if the track's line breaks before this point (its
                    frequency steps where a contact changes) */
  int *number;     /* per track: its mode number (modes' numbering) where it first appears */
  int *govern;     /* per track: the element governing it at the last point it was seen (-1 none) */
  double *shape;   /* ntrack x nin: its shape at the last point it was seen */
  double *contact; /* nel: the contact state at the previous point */
} dtModeTrack;

/* Empty tracks for at most cap points.  0 or DT_ERR_MEMORY. */
int dt_mode_track_init(dtModeTrack *t, const dtModel *m, int cap, dtError *err);
/* Add a load point: each elastic mode with a shape joins the track whose
 * last shape it matches best (MAC > 0.5, the best pairs first), else opens
 * a new one.  When any element's contact or lock state changed since the
 * previous point, a mode joins only a track of its own governing element
 * with MAC > 0.8, and the tracks whose frequency moved by more than 0.5 %
 * break there (the frequency steps).
 * 0 or DT_ERR_MEMORY (DT_ERR_INPUT: more points than cap). */
int dt_mode_track_add(dtModeTrack *t, const dtOpPoint *op, const dtModes *md, double scale, dtError *err);
/* png_path: every track against the load scale (at most 16, the lowest),
 * markers at the points, lines broken at the breaks.  0 or an error. */
int dt_mode_track_plot(const dtModeTrack *t, const dtModel *m, const char *png_path, dtError *err);
void dt_mode_track_free(dtModeTrack *t);

#endif
