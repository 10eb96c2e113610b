/* dtsim: fatigue of a load history.  Rainflow counting per ASTM E1049-85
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

#endif
