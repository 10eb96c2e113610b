/* dtsim: statistics of load histories for checks and studies: a signal's
 * statistics over a time window, quantiles and rank correlation of samples,
 * and fatigue.  Rainflow counting per ASTM E1049-85
 * (section 5.4.4: ranges counted from the three most recent reversals, a
 * range that holds the starting point a half cycle, what is left at the end
 * half cycles) and Miner's linear damage rule on a Basquin S-N line
 * N(S) = N_ref (S_ref / S)^m.  No mean-stress correction. */
#ifndef DT_RAINFLOW_H
#define DT_RAINFLOW_H

#include "../core/dt_error.h"

typedef struct dtRfCycle {
  double range; /* |peak - valley| (signal units) */
  double mean;  /* (peak + valley) / 2 */
  double count; /* 1 (full cycle) or 0.5 (half cycle) */
} dtRfCycle;

/* The reversals (peaks and valleys) of x[0], x[stride], ... (n samples): the
 * first and last sample, and every sample where the slope changes sign
 * (plateaus collapsed).  out holds n values at most; returns how many. */
long dt_reversals(const double *x, long n, long stride, double *out);

/* Rainflow count of the n samples x[i*stride] into *cyc (malloc'd, caller
 * frees; *ncyc entries in the order counted).  0, or DT_ERR_MEMORY /
 * DT_ERR_INPUT (a non-finite sample) with err filled. */
int dt_rainflow(const double *x, long n, long stride, dtRfCycle **cyc, long *ncyc, dtError *err);

/* Miner's damage sum D = sum count_i / N(S_i), S_i the cycle's range (or its
 * amplitude range / 2 when amplitude is 1), N(S) = N_ref (S_ref / S)^m. */
double dt_miner_damage(const dtRfCycle *cyc, long ncyc, double m, double N_ref, double S_ref, int amplitude);

/* The statistics a check or a study metric names (`stat:`). */
typedef enum {
  DT_STAT_ABS_MAX = 0, /* max |x| */
  DT_STAT_MAX,
  DT_STAT_MIN,
  DT_STAT_RMS,
  DT_STAT_P2P, /* max - min */
  DT_STAT_MEAN,
  DT_NSTAT
} dtStat;

/* "abs_max" ... "mean"; lookup (-1 if none). */
const char *dt_stat_name(int stat);
int dt_stat_parse(const char *s);

/* Rows [*i0, *i1) of a row-major table v (nrow rows of ncol values, time in
 * column 0) whose time lies in [t0, t1].  Returns the number of rows. */
long dt_window_rows(const double *v, long nrow, int ncol, double t0, double t1, long *i0, long *i1);

/* stat of column col over rows [i0, i1) of v (ncol values a row).  NAN when
 * the window is empty. */
double dt_stat_rows(const double *v, int ncol, int col, long i0, long i1, int stat);

/* The q-quantile (0..1) of n values, linear interpolation between order
 * statistics (GSL's definition).  x is sorted in place; NAN when n = 0. */
double dt_quantile(double *x, long n, double q);

/* Spearman rank correlation of x and y (n pairs; ties get their mean rank).
 * NAN when n < 3 or a side is constant. */
double dt_spearman(const double *x, const double *y, long n);

#endif
