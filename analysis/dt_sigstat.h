/* dtsim: statistics of a sampled signal over a time window (checks, study
 * metrics) and of samples (percentiles, rank correlation). */
#ifndef DT_SIGSTAT_H
#define DT_SIGSTAT_H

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
