/* dtsim: the fitted parameters: their transforms to unbounded internal
 * variables (log, logistic, log-logistic, angle, linear) and back, chosen
 * from the bounds or from the model file's key (see dt_fit.h). */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "dt_fit.h"

/* ================================================================ parameters */

static const char *last_key(const char *path) {
  const char *dot = strrchr(path, '.');
  return dot ? dot + 1 : path;
}

int dt_fit_param_init(dtFitParam *p, const char *path, double start, const double *lo, const double *hi,
                      dtError *err) {
  memset(p, 0, sizeof *p);
  if (strlen(path) >= sizeof p->path)
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "parameter path too long: '%s'", path);
  snprintf(p->path, sizeof p->path, "%s", path);
  snprintf(p->key, sizeof p->key, "%s", last_key(path));
  p->start = start;
  const char *k = p->key;
  if (!isfinite(start))
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "parameter '%s': start value is not finite",
                        path);
  if (lo && hi) {
    if (!(*lo < *hi))
      return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL,
                          "parameter '%s': bounds need lo < hi, got %g:%g", path, *lo, *hi);
    p->lo = *lo;
    p->hi = *hi;
    p->tr = (*lo > 0 && *hi / *lo > 100) ? DT_TR_LOGLOGISTIC : DT_TR_LOGISTIC;
    if (!(start > *lo && start < *hi)) {
      /* start strictly inside: pull it in */
      double mid = p->tr == DT_TR_LOGLOGISTIC ? sqrt(*lo * *hi) : 0.5 * (*lo + *hi);
      if (start <= *lo)
        p->start = p->tr == DT_TR_LOGLOGISTIC ? *lo * pow(*hi / *lo, 0.05) : *lo + 0.05 * (*hi - *lo);
      else if (start >= *hi)
        p->start = p->tr == DT_TR_LOGLOGISTIC ? *hi / pow(*hi / *lo, 0.05) : *hi - 0.05 * (*hi - *lo);
      else
        p->start = mid;
    }
    return 0;
  }
  if (strcmp(k, "phase") == 0) {
    p->tr = DT_TR_ANGLE;
    p->ref = start;
    return 0;
  }
  if (strcmp(k, "amplitude") == 0 || strcmp(k, "alpha") == 0) {
    p->tr = DT_TR_LOGISTIC;
    p->lo = 0;
    p->hi = strcmp(k, "alpha") == 0 ? 5.0 : 0.95;
    if (!(start > p->lo && start < p->hi)) p->start = start <= p->lo ? 0.02 * p->hi : 0.98 * p->hi;
    return 0;
  }
  static const char *const pos[] = {"J",   "k",      "c",    "k_tooth", "backlash", "torque", "freq",
                                    "amp", "r_from", "r_to", "b",       "fn_max",   NULL};
  for (int i = 0; pos[i]; i++)
    if (strcmp(k, pos[i]) == 0) {
      if (!(start > 0))
        return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL,
                            "parameter '%s' is fitted on a log scale and needs a start value > 0 "
                            "(it is %g; set one with --set %s=VALUE or give --bounds)",
                            path, start, path);
      p->tr = DT_TR_LOG;
      p->ref = start;
      return 0;
    }
  p->tr = DT_TR_LINEAR;
  p->ref = start;
  p->scale = fabs(start) > 0 ? fabs(start) : 1.0;
  return 0;
}

static double logistic(double x) { return 1.0 / (1.0 + exp(-x)); }

double dt_fit_to_internal(const dtFitParam *p, double th) {
  switch (p->tr) {
    case DT_TR_LOG: return log(th / p->ref);
    case DT_TR_LOGISTIC: {
      double s = (th - p->lo) / (p->hi - p->lo);
      s = fmin(fmax(s, 1e-12), 1 - 1e-12);
      return log(s / (1 - s));
    }
    case DT_TR_LOGLOGISTIC: {
      double s = (log(th) - log(p->lo)) / (log(p->hi) - log(p->lo));
      s = fmin(fmax(s, 1e-12), 1 - 1e-12);
      return log(s / (1 - s));
    }
    case DT_TR_ANGLE: return th - p->ref;
    default: return (th - p->ref) / p->scale;
  }
}

double dt_fit_to_physical(const dtFitParam *p, double x) {
  switch (p->tr) {
    case DT_TR_LOG: return p->ref * exp(fmin(fmax(x, -700), 700));
    case DT_TR_LOGISTIC: return fmin(fmax(p->lo + (p->hi - p->lo) * logistic(x), p->lo), p->hi);
    case DT_TR_LOGLOGISTIC:
      return fmin(fmax(exp(log(p->lo) + (log(p->hi) - log(p->lo)) * logistic(x)), p->lo), p->hi);
    case DT_TR_ANGLE: return p->ref + x;
    default: return p->ref + p->scale * x;
  }
}

double dt_fit_dtheta_dx(const dtFitParam *p, double x) {
  switch (p->tr) {
    case DT_TR_LOG: return dt_fit_to_physical(p, x);
    case DT_TR_LOGISTIC: {
      double s = logistic(x);
      return (p->hi - p->lo) * s * (1 - s);
    }
    case DT_TR_LOGLOGISTIC: {
      double s = logistic(x), L = log(p->hi) - log(p->lo);
      return dt_fit_to_physical(p, x) * L * s * (1 - s);
    }
    case DT_TR_ANGLE: return 1;
    default: return p->scale;
  }
}

double dt_fit_report_value(const dtFitParam *p, double th) {
  if (p->tr == DT_TR_ANGLE) {
    double w = fmod(th, 2 * M_PI);
    if (w > M_PI) w -= 2 * M_PI;
    if (w <= -M_PI) w += 2 * M_PI;
    return w;
  }
  return th;
}
