/* dtsim: rainflow counting (ASTM E1049-85, 5.4.4) and Miner's rule. */
#include "dt_rainflow.h"

#include <math.h>
#include <stdlib.h>

long dt_reversals(const double *x, long n, long stride, double *out) {
  long k = 0;
  for (long i = 0; i < n; i++) {
    double v = x[i * stride];
    if (k > 0 && v == out[k - 1]) continue; /* a plateau is one point */
    /* the previous point is not a reversal when the slope keeps its sign */
    if (k >= 2 && (out[k - 1] - out[k - 2]) * (v - out[k - 1]) > 0) {
      out[k - 1] = v;
      continue;
    }
    out[k++] = v;
  }
  return k;
}

static int push(dtRfCycle **c, long *n, long *cap, double a, double b, double count) {
  if (*n == *cap) {
    long nc = *cap ? 2 * *cap : 64;
    dtRfCycle *p = realloc(*c, (size_t)nc * sizeof *p);
    if (!p) return -1;
    *c = p;
    *cap = nc;
  }
  (*c)[(*n)++] = (dtRfCycle){fabs(a - b), 0.5 * (a + b), count};
  return 0;
}

int dt_rainflow(const double *x, long n, long stride, dtRfCycle **cyc, long *ncyc, dtError *err) {
  *cyc = NULL;
  *ncyc = 0;
  for (long i = 0; i < n; i++)
    if (!isfinite(x[i * stride]))
      return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "rainflow: sample %ld is not finite", i);
  double *r = malloc((size_t)(n > 0 ? n : 1) * sizeof *r);
  /* the stack of reversals not yet discarded; s: index of the starting point S */
  double *st = malloc((size_t)(n > 0 ? n : 1) * sizeof *st);
  long cap = 0, top = 0, s = 0;
  int rc = 0;
  if (!r || !st) goto oom;
  long nr = dt_reversals(x, n, stride, r);
  for (long i = 0; i < nr; i++) {
    st[top++] = r[i]; /* step 1: the next reversal */
    /* steps 2-5: X the most recent range, Y the one before it */
    while (top - s >= 3) {
      double X = fabs(st[top - 1] - st[top - 2]), Y = fabs(st[top - 2] - st[top - 3]);
      if (X < Y) break;
      if (top - 3 == s) {
        /* Y holds the starting point: a half cycle; S moves to Y's second point */
        if (push(cyc, ncyc, &cap, st[s], st[s + 1], 0.5)) goto oom;
        s++;
      } else {
        /* a full cycle: Y's peak and valley are discarded */
        if (push(cyc, ncyc, &cap, st[top - 3], st[top - 2], 1.0)) goto oom;
        st[top - 3] = st[top - 1];
        top -= 2;
      }
    }
  }
  /* step 6: every range not counted is a half cycle */
  for (long i = s; i + 1 < top; i++)
    if (push(cyc, ncyc, &cap, st[i], st[i + 1], 0.5)) goto oom;
  goto done;
oom:
  rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  free(*cyc);
  *cyc = NULL;
  *ncyc = 0;
done:
  free(r);
  free(st);
  return rc;
}

double dt_miner_damage(const dtRfCycle *cyc, long ncyc, double m, double N_ref, double S_ref, int amplitude) {
  double d = 0;
  for (long i = 0; i < ncyc; i++) {
    double S = amplitude ? 0.5 * cyc[i].range : cyc[i].range;
    if (S > 0) d += cyc[i].count * pow(S / S_ref, m) / N_ref;
  }
  return d;
}
