/* dtsim: the spline-joint displacement function G of Kahraman (2001),
 * "A spline joint formulation for drive train torsional dynamic models",
 * J. Sound Vib. 241(2), 345-361: eq. (9b) exact, eq. (10)/(13) approximate.
 *
 * x = phi/a is the relative angle in units of the smallest clearance a.
 * alpha_i = beta_i/a >= 0 (min alpha = 0) are the loaded-flank extra clearances
 * and alpha'_i = max_j alpha_j - alpha_i the back-flank ones (eq. 4-7).
 *   exact:  G(x) = sum_i [max(0, x-1-alpha_i) - max(0, -x-1-alpha'_i)]
 * evaluated in O(log n) from sorted kinks and prefix sums.
 *   approximate: G(x) = n * int_0^{x-1} H(s) ds for x >= 1 (odd counterpart
 * with H' for x <= -1), H a continuous fraction-of-teeth-in-contact profile:
 *   - pattern linear, alpha_i = (i-1)*alpha: H(s) = (s/alpha + 1/2)/n (eq. 11),
 *     G as eq. (13);
 *   - tooth values: H piecewise linear through the Hazen plotting positions
 *     (alpha_(k), (k-1/2)/n) of the sorted values (reduces to eq. 11 for the
 *     linear pattern), H = 1 beyond the largest;
 *   - an inspected sample of m < n teeth: H = a continuous distribution function
 *     fitted to the sample (piecewise linear through Hazen positions
 *     (k-1/2)/m, extended by half a step to 0 and 1 at the ends); the n teeth are
 *     taken to follow it.
 * The slope dG/dx is the number of teeth in contact (non-integer for approximate).
 */
#ifndef DT_SPLINE_G_H
#define DT_SPLINE_G_H

#include "../core/dt_error.h"

typedef enum { DT_G_EXACT = 0, DT_G_APPROX = 1, DT_G_LINEAR = 2, DT_G_RIGID = 3 } dtGKind;

typedef struct dtSplineG {
  int n;        /* number of teeth */
  dtGKind kind; /* exact | approximate | linear | rigid */
  /* exact: nk distinct kinks on each side, sorted ascending in distance from
   * the backlash edge: positive side x = 1 + ap[j]; negative x = -(1 + an[j]);
   * cp[j] = number of teeth engaged once past kink j (cumulative count), sp[j]
   * = sum of alpha of those teeth (prefix sums) */
  int nkp, nkn;
  double *ap, *sp;
  int *cp;
  double *an, *sn;
  int *cn;
  /* approximate: piecewise-linear H on each side (nh points s_j, h_j);
   * ip[j] = n*int_0^{s_j} H (prefix integrals) */
  int nhp, nhn;
  double *sp_s, *sp_h, *sp_i;
  double *sn_s, *sn_h, *sn_i;
  double span_p, span_n; /* full contact beyond x = 1+span_p and x = -(1+span_n) */
  double sum_p, sum_n;   /* offsets: G = n(x-1) - sum_p beyond full contact */
} dtSplineG;

/* Spacing-error input kinds. */
typedef enum { DT_SE_NONE = 0, DT_SE_LINEAR, DT_SE_VALUES, DT_SE_SAMPLE } dtSpacingKind;

/* Build G.  n teeth; kind; spacing errors: se = NONE (all alpha 0), LINEAR
 * (alpha = step, alpha_i = (i-1)*step), VALUES (vals: n alphas, any order,
 * shifted so min = 0), SAMPLE (vals: m alphas of inspected teeth; requires
 * kind APPROX, else an error that says exact needs all n teeth).
 * Values are dimensionless (units of a).  Returns 0, or DT_ERR_INPUT with a
 * message in err (no file position).  Free with dt_spline_g_free. */
int dt_spline_g_init(dtSplineG *g, int n, dtGKind kind, dtSpacingKind se, double step, const double *vals,
                     int m, dtError *err);
void dt_spline_g_free(dtSplineG *g);

/* G(x) and dG/dx (if dgdx not NULL).  linear: n*x; rigid: n*x too (the
 * solver eliminates rigid joints before it would call this). O(log n). */
double dt_spline_g_eval(const dtSplineG *g, double x, double *dgdx);

/* Reference O(n) evaluation of the exact sum (tests). alpha: n values. */
double dt_spline_g_exact_sum(int n, const double *alpha, double x);

/* Nearest kinks of G (points where dG/dx jumps) strictly below and strictly
 * above x: *lo, *hi (-/+HUGE_VAL if none). If x sits on a kink (within
 * 1e-12*(1+|x|)), dir > 0 places it as the lower end of the bracket, dir < 0 as
 * the upper end. For approximate G the kinks are +-1 and +-(1+span). O(log n). */
void dt_spline_g_bracket(const dtSplineG *g, double x, double dir, double *lo, double *hi);

#endif
