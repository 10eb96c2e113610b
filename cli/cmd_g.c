/* dtsim g: tabulate the spline-joint displacement function G(x) of Kahraman
 * (2001), exact (eq. 9b) and approximate (eq. 10/13), as CSV on stdout, and
 * optionally plot both (Figure 6 of the paper with the defaults).
 *
 *   dtsim g [--teeth N] [--alpha A] [--values a1,a2,...] [--from X0] [--to X1]
 *           [--step DX] [--plot FILE.png]
 *
 * Exit status: 0 ok, 2 bad arguments, 4 cannot write the output. */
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

static void usage(FILE *out) {
  fprintf(out,
          "usage: dtsim g [--teeth N] [--alpha A] [--values a1,a2,...] [--from X0]\n"
          "               [--to X1] [--step DX] [--plot FILE.png]\n"
          "Prints x,G_exact,G_approx (CSV) of the spline-joint displacement function\n"
          "(Kahraman 2001, eq. 9b exact and eq. 13 approximate).  x is the relative\n"
          "angle over the smallest clearance a; --alpha gives the linear spacing-error\n"
          "pattern alpha_i = (i-1)*A, --values the n alphas of every tooth instead.\n"
          "Defaults: --teeth 5 --alpha 0.5 --from -4 --to 4 --step 0.01 (Figure 6).\n");
}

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

/* Whole string must be a finite number. */
static int parse_double(const char *s, double *v) {
  char *end;
  errno = 0;
  *v = strtod(s, &end);
  return end != s && *end == '\0' && errno != ERANGE && isfinite(*v);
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

int dt_cmd_g(int argc, char **argv) {
  double alpha = 0.5, from = -4.0, to = 4.0, step = 0.01, teeth_d = 5.0;
  const char *values = NULL, *plot = NULL;
  for (int i = 1; i < argc; i++) {
    const char *opt = argv[i], *val = NULL;
    if (!strcmp(opt, "--help") || !strcmp(opt, "-h")) {
      usage(stdout);
      return 0;
    }
    if (strncmp(opt, "--", 2) != 0) return bad("unexpected argument '%s'", opt);
    const char *eq = strchr(opt, '=');
    char name[32];
    size_t len = eq ? (size_t)(eq - opt) : strlen(opt);
    if (len >= sizeof name) return bad("unknown option '%s'", opt);
    memcpy(name, opt, len);
    name[len] = '\0';
    int known = !strcmp(name, "--teeth") || !strcmp(name, "--alpha") || !strcmp(name, "--from") ||
                !strcmp(name, "--to") || !strcmp(name, "--step") || !strcmp(name, "--values") ||
                !strcmp(name, "--plot");
    if (!known) return bad("unknown option '%s'", opt);
    if (eq)
      val = eq + 1;
    else if (i + 1 < argc)
      val = argv[++i];
    else
      return bad("option %s needs a value", name);
    if (!strcmp(name, "--values")) {
      values = val;
      continue;
    }
    if (!strcmp(name, "--plot")) {
      if (!val[0]) return bad("option %s needs a file name", name);
      plot = val;
      continue;
    }
    double d;
    if (!parse_double(val, &d)) return bad("%s expects a number, got '%s'", name, val);
    if (!strcmp(name, "--teeth"))
      teeth_d = d;
    else if (!strcmp(name, "--alpha"))
      alpha = d;
    else if (!strcmp(name, "--from"))
      from = d;
    else if (!strcmp(name, "--to"))
      to = d;
    else
      step = d;
  }
  if (teeth_d != floor(teeth_d) || teeth_d < 1 || teeth_d > 100000)
    return bad("--teeth %g is out of range (expected a whole number 1..100000)", teeth_d);
  int n = (int)teeth_d;
  if (!(step > 0)) return bad("--step must be > 0 (got %g)", step);
  if (!(from < to)) return bad("--from (%g) must be less than --to (%g)", from, to);
  if (alpha < 0) return bad("--alpha must be >= 0 (got %g)", alpha);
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
  int rc = dt_spline_g_init(&ge, n, DT_G_EXACT, se, alpha, vals, m, &err);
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
