/* dtsim g: tabulate the spline-joint displacement function G(x) of Kahraman
 * (2001), exact (eq. 9b) and approximate (eq. 10/13), as CSV on stdout, and
 * optionally plot both (Figure 6 of the paper with the defaults).
 * Exit status: 0 ok, 2 bad arguments, 4 cannot write the output. */
#include "args.h"
#include "commands.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "analysis/dt_plot.h"
#include "elements/spline_g.h"

#define G_MAX_ROWS 10000000L

/* Report a bad argument on stderr; returns exit status 2. */
__attribute__((format(printf, 1, 2))) static int bad(const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  fprintf(stderr, "dtsim g: ");
  vfprintf(stderr, fmt, ap);
  fprintf(stderr, " (see dtsim g --help)\n");
  va_end(ap);
  return 2;
}

/* Comma-separated numbers; returns the count, or -1 on a malformed list. */
static int parse_list(const char *s, double **out) {
  int cap = 16, n = 0;
  double *v = malloc(sizeof *v * (size_t)cap);
  const char *p = s;
  if (!v) return -1;
  for (;;) {
    char *end;
    errno = 0;
    double d = strtod(p, &end);
    if (end == p || errno == ERANGE || !isfinite(d)) {
      free(v);
      return -1;
    }
    while (*end == ' ') end++;
    if (n == cap) {
      double *nv = (cap > 1000000) ? NULL : realloc(v, sizeof *v * (size_t)(cap *= 2));
      if (!nv) {
        free(v);
        return -1;
      }
      v = nv;
    }
    v[n++] = d;
    if (*end == '\0') break;
    if (*end != ',') {
      free(v);
      return -1;
    }
    p = end + 1;
  }
  *out = v;
  return n;
}

enum { O_TEETH, O_ALPHA, O_VALUES, O_FROM, O_TO, O_STEP, O_PLOT, O_N };

static const dtArgOpt g_opts[O_N] = {
    [O_TEETH] = {"teeth", 0, DT_ARG_INT, "N", NULL, "number of teeth n (default 5)", .lo = 1, .hi = 100000},
    [O_ALPHA] =
        {"alpha", 0, DT_ARG_NUMBER, "A", NULL,
         "linear spacing-error pattern alpha_i = (i-1)*A, in units of the smallest clearance (default 0.5)",
         .lo_rule = DT_ARG_GE},
    [O_VALUES] = {"values", 0, DT_ARG_STRING, "a1,a2,...", NULL,
                  "the n alphas of every tooth instead of --alpha (one per tooth)", .alt = 1},
    [O_FROM] = {"from", 0, DT_ARG_NUMBER, "X0", NULL,
                "first x = relative angle / smallest clearance (default -4)"},
    [O_TO] = {"to", 0, DT_ARG_NUMBER, "X1", NULL, "last x (default 4); more than --from"},
    [O_STEP] = {"step", 0, DT_ARG_NUMBER, "DX", NULL, "x step (default 0.01); at most 1e7 points",
                .lo_rule = DT_ARG_GT},
    [O_PLOT] = {"plot", 0, DT_ARG_STRING, "FILE.png", NULL,
                "also draw both curves with PLplot into FILE.png"},
};

const dtArgSpec dt_g_spec = {
    "g",
    NULL,
    "print x,G_exact,G_approx of the spline displacement function (CSV on standard output)",
    "Kahraman (2001), eq. 9b exact and eq. 13 approximate (eq. 10 with --values). The defaults draw the "
    "paper's Figure 6: --teeth 5 --alpha 0.5 --from -4 --to 4 --step 0.01.",
    g_opts,
    O_N};

int dt_cmd_g(int argc, char **argv) {
  dtArgs args;
  int rc = dt_args_parse(&dt_g_spec, argc, argv, &args);
  const dtArgVal *v = args.v;
  double alpha = 0.5, from = -4.0, to = 4.0, step = 0.01;
  int n = 5;
  const char *values = NULL, *plot = NULL;
  if (rc == 0) {
    if (v[O_TEETH].set) n = v[O_TEETH].i;
    if (v[O_ALPHA].set) alpha = v[O_ALPHA].num;
    if (v[O_FROM].set) from = v[O_FROM].num;
    if (v[O_TO].set) to = v[O_TO].num;
    if (v[O_STEP].set) step = v[O_STEP].num;
    values = v[O_VALUES].str;
    plot = v[O_PLOT].str;
  }
  dt_args_free(&args);
  if (rc) return rc == DT_ARGS_HELP ? 0 : rc;
  if (plot && !plot[0]) return bad("option --plot needs a file name");
  if (!(from < to)) return bad("--from (%g) must be less than --to (%g)", from, to);
  double rows_d = floor((to - from) / step * (1.0 + 1e-12) + 1e-9) + 1.0;
  if (rows_d > (double)G_MAX_ROWS)
    return bad("%.3g points is too many (at most %ld); use a larger --step", rows_d, G_MAX_ROWS);
  long rows = (long)rows_d;

  double *vals = NULL;
  int m = 0;
  if (values) {
    m = parse_list(values, &vals);
    if (m < 0) return bad("--values expects comma-separated numbers, got '%s'", values);
    if (m != n) {
      free(vals);
      return bad("--values has %d numbers but --teeth is %d (one per tooth)", m, n);
    }
  }
  dtSpacingKind se = values ? DT_SE_VALUES : DT_SE_LINEAR;
  dtSplineG ge, ga;
  dtError err;
  dt_error_clear(&err);
  rc = dt_spline_g_init(&ge, n, DT_G_EXACT, se, alpha, vals, m, &err);
  if (rc == 0) {
    rc = dt_spline_g_init(&ga, n, DT_G_APPROX, se, alpha, vals, m, &err);
    if (rc) dt_spline_g_free(&ge);
  }
  free(vals);
  if (rc) {
    fprintf(stderr, "dtsim g: %s\n", err.msg);
    return rc;
  }

  double *xs = NULL, *gx = NULL, *gy = NULL;
  if (plot) {
    xs = malloc(sizeof *xs * (size_t)rows);
    gx = malloc(sizeof *gx * (size_t)rows);
    gy = malloc(sizeof *gy * (size_t)rows);
    if (!xs || !gx || !gy) {
      fprintf(stderr, "dtsim g: out of memory for %ld points\n", rows);
      rc = DT_ERR_MEMORY;
      goto done;
    }
  }
  printf("x,G_exact,G_approx\n");
  for (long i = 0; i < rows; i++) {
    /* x from the index (no accumulated round-off); snap round-off at 0 */
    double x = from + (double)i * step;
    if (x > to) x = to;
    if (fabs(x) < 1e-9 * step) x = 0.0;
    double e = dt_spline_g_eval(&ge, x, NULL), a = dt_spline_g_eval(&ga, x, NULL);
    printf("%.10g,%.10g,%.10g\n", x, e, a);
    if (plot) {
      xs[i] = x;
      gx[i] = e;
      gy[i] = a;
    }
  }
  if (fflush(stdout) != 0 || ferror(stdout)) {
    fprintf(stderr, "dtsim g: error writing the table to stdout\n");
    rc = DT_ERR_IO;
    goto done;
  }
  if (plot) {
    const int np[2] = {(int)rows, (int)rows};
    const double *px[2] = {xs, xs}, *py[2] = {gx, gy};
    const char *labels[2] = {"exact, eq. (9b)", values ? "approximate, eq. (10)" : "approximate, eq. (13)"};
    char title[128];
    snprintf(title, sizeof title, "Spline joint G(x): n = %d%s", n, values ? ", tooth values" : "");
    if (!values) {
      size_t l = strlen(title);
      snprintf(title + l, sizeof title - l, ", alpha = %g", alpha);
    }
    rc = dt_plot_lines(plot, title, "x = relative angle / smallest clearance", "G(x)", 2, np, px, py, labels,
                       &err);
    if (rc) fprintf(stderr, "dtsim g: %s\n", err.msg);
  }
done:
  free(xs);
  free(gx);
  free(gy);
  dt_spline_g_free(&ge);
  dt_spline_g_free(&ga);
  return rc;
}
