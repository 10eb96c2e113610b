/* dtsim: Campbell diagram.  Natural frequencies of the model linearised at
 * its operating point (dt_modes; for a linear model they do not depend on
 * the speed) against excitation orders of a reference shaft: an order q
 * excites q events per revolution, at f = q * rpm / 60 [Hz].  Orders are the
 * user's plus, for every gear mesh with teeth, the mesh order
 * teeth_from * (w_from / w_shaft) (from dt_speed_ratios) and its second
 * harmonic, and for every load that follows a shaft's angle its order (a
 * harmonic {order, of}) or the strongest harmonics of its table of torque
 * against angle, referred to the shaft.  An interference point is where an order's line crosses a mode:
 * rpm = 60 f_mode / q inside the speed range, with the element that governs
 * the mode (largest strain-energy share).  With a load law (the mean loads
 * scale with (rpm / rpm_ref)^p) the operating point and the modes are
 * computed at every grid speed, modes are followed from speed to speed by
 * the MAC of their shapes and the mode lines bend (spline and mesh contact
 * depend on load); crossings are then located on the grid and refined by
 * bisection with fresh operating points; a mode that jumps over an order
 * line is not a crossing. */
#ifndef DT_CAMPBELL_H
#define DT_CAMPBELL_H

#include <stdio.h>

#include "../core/dt_model.h"

typedef struct dtCampbellOptions {
  const double *orders; /* user orders (events per revolution of the shaft), each > 0 */
  int norders;
  double rpm0, rpm1; /* speed range of the shaft [rpm], 0 <= rpm0 < rpm1 */
  int shaft;         /* reference inertia; < 0: the model's `initial` inertia */
  int mesh_orders;   /* 1: add every mesh order and its 2x harmonic */
  int points;        /* speeds of the rpm grid in the JSON order lines; 0: 61 */
  double load_scale; /* operating point under the mean loads times this; 0: 1 */
  double load_exp;   /* load law: the mean loads scale with (rpm / rpm_ref)^load_exp (e.g. 2
                              for a fan or propeller); 0: the same load at every speed */
  double rpm_ref;    /* speed where the load is load_scale x the model's; 0: rpm1 */
  double max_zeta;   /* interference only for modes with damping ratio zeta < max_zeta
                              (overdamped modes never); 0: 0.3 */
} dtCampbellOptions;

typedef struct dtCampbellOrder {
  double order;    /* events per revolution of the shaft */
  char label[160]; /* "2" or "m1 mesh", "m1 mesh x2" */
  int elem;        /* mesh element, -1 for a user order */
  int harmonic;    /* 1 or 2 for a mesh order, 0 for a user order */
  int load;        /* a load's order (a term that follows a shaft's angle): its load, else -1 */
  int color;       /* plot colour (dt_plot_xy palette index): user, mesh and load orders from
                      three families distinct from the modes' */
} dtCampbellOrder;

typedef struct dtCampbellMode {
  int index;      /* 1-based among the elastic modes */
  double freq_hz; /* undamped natural frequency [Hz] */
  double zeta;    /* damping ratio (NAN if unknown) */
  int govern;     /* governing element (-1 unknown) */
  char govern_name[128];
  int left_out; /* DT_CAMPBELL_DAMPED (zeta >= max_zeta) or DT_CAMPBELL_OVERDAMPED: no
                     interference points; 0: judged (also when its damping is unknown) */
  int color;    /* plot colour: one per mode (8 distinct) */
} dtCampbellMode;

enum { DT_CAMPBELL_DAMPED = 1, DT_CAMPBELL_OVERDAMPED = 2 };

typedef struct dtCampbellPoint {
  double rpm;      /* shaft speed of the crossing [rpm] */
  double freq_hz;  /* = the mode's frequency */
  int order, mode; /* indices into ord / mode */
} dtCampbellPoint;

typedef struct dtCampbell {
  char shaft[128]; /* reference inertia */
  double rpm0, rpm1, load_scale;
  int points;
  int norder;
  dtCampbellOrder *ord;
  int nmode;
  dtCampbellMode *mode;
  int npoint;
  dtCampbellPoint *pt;      /* ascending rpm */
  char method[96];          /* eigen-solver used (dt_modes) */
  double load_exp, rpm_ref; /* load law (load_exp 0: none) */
  double max_zeta;          /* damping above which a mode has no interference points */
  int nbelow;               /* crossings below rpm0 left out (constant modes) */
  double *fgrid;            /* with a load law: nmode x points, frequency of each elastic mode at
                              each grid speed (NAN where the mode does not exist); else NULL */
  int nnote;
  char (*note)[300]; /* e.g. a mesh not tied to the shaft */
} dtCampbell;

/* Campbell analysis of m.  0, DT_ERR_INPUT (bad options: range, orders,
 * shaft) or the error of the operating point / modes.  Free with
 * dt_campbell_free (also after an error). */
int dt_campbell(const dtModel *m, const dtCampbellOptions *o, dtCampbell *c, dtError *err);
void dt_campbell_free(dtCampbell *c);

/* The interference points of c's modes and orders in [rpm0, rpm1] (replaces
 * c->pt), for the modes not left out (left_out: too damped to resonate);
 * nbelow counts the crossings below rpm0.  0 or DT_ERR_MEMORY.  dt_campbell
 * calls it; exposed for tests. */
int dt_campbell_points(dtCampbell *c, dtError *err);

/* Table of modes, orders and interference points. */
void dt_campbell_print(const dtCampbell *c, FILE *f);
/* JSON report through a temporary file and a rename.  0 or DT_ERR_IO. */
int dt_campbell_write_json(const dtCampbell *c, const char *path, dtError *err);
/* DIR/campbell.png (DIR created if missing): frequency [Hz] against speed
 * [rpm], modes as horizontal lines, orders as rays, interference markers.
 * 0 or DT_ERR_IO. */
int dt_campbell_plot(const dtCampbell *c, const char *dir, dtError *err);

#endif
