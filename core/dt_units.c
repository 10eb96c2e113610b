/* dtsim: "<number> <unit>" values converted to SI with UDUNITS-2.
 *
 * The unit database is read on first need only, so models written in plain
 * SI numbers never pay for (or depend on) the XML database.  Radians are
 * dimensionless in UDUNITS-2, so "rpm" (rotation/minute, rotation = 2 pi rad)
 * converts to "rad/s" with factor 2 pi / 60, and "mrad" to "rad" with 1e-3
 * (and, equally, "Hz" to "rad/s" with factor 1: give frequencies in "Hz").
 */
#include "dt_units.h"

#include <ctype.h>
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <udunits2.h>

struct dtUnits {
  ut_system *sys; /* NULL until the first value with a unit */
};

dtUnits *dt_units_new(void) {
  /* UDUNITS prints to stderr by default; library code must stay silent.
   * The handler is process-wide state of UDUNITS itself. */
  ut_set_error_message_handler(ut_ignore);
  return calloc(1, sizeof(dtUnits));
}

void dt_units_free(dtUnits *u) {
  if (!u) return;
  ut_free_system(u->sys);
  free(u);
}

static ut_unit *parse_unit(ut_system *sys, const char *text) {
  ut_unit *unit = ut_parse(sys, text, UT_ASCII);
  if (!unit) unit = ut_parse(sys, text, UT_UTF8); /* e.g. "N·m", "m²" */
  return unit;
}

/* ---- numbers with units ---- */

/* Shared by dt_units_value and dt_units_parse.  what is shown as given;
 * file/line/column say where the text came from (0 = unknown). */
static int convert(dtUnits *u, const char *text, const char *si_unit, double *out, const char *what,
                   const char *file, int line, int col, const char *elem, dtError *err) {
  const char *s = text;
  while (isspace((unsigned char)*s)) s++;
  size_t nlen = dt_number_prefix(s);
  char nb[128];
  const char *us = s + nlen;
  while (isspace((unsigned char)*us)) us++;
  /* A unit starts like a name ("2.5.3" or "1 2" is not a number with a unit). */
  if (nlen == 0 || nlen >= sizeof nb || isdigit((unsigned char)*us) || (*us && strchr(".+-", *us)))
    return dt_error_set(err, DT_ERR_INPUT, file, line, col, elem, "%s must be a number, got '%s'", what,
                        text);
  memcpy(nb, s, nlen); /* strtod on the prefix only: it would also read hex */
  nb[nlen] = '\0';
  double v = strtod(nb, NULL);
  /* Trim the unit: ut_parse fails on surrounding blanks. */
  size_t ulen = strlen(us);
  while (ulen && isspace((unsigned char)us[ulen - 1])) ulen--;
  if (ulen == 0) { /* a plain number is SI already */
    if (!isfinite(v))
      return dt_error_set(err, DT_ERR_INPUT, file, line, col, elem,
                          "%s must be a number, got '%s' (out of range)", what, text);
    if (out) *out = v;
    return 0;
  }
  if (!u)
    return dt_error_set(err, DT_ERR_INPUT, file, line, col, elem, "%s: units are not allowed here, got '%s'",
                        what, text);
  if (!u->sys) {
    u->sys = ut_read_xml(NULL);
    if (!u->sys)
      return dt_error_set(err, DT_ERR_INPUT, file, line, col, elem,
                          "%s: cannot load the UDUNITS-2 unit database (status %d)", what,
                          (int)ut_get_status());
  }
  char *ustr = malloc(ulen + 1);
  if (!ustr) return dt_error_set(err, DT_ERR_MEMORY, file, line, col, elem, "out of memory");
  memcpy(ustr, us, ulen);
  ustr[ulen] = '\0';
  int rc = 0;
  ut_unit *from = parse_unit(u->sys, ustr);
  ut_unit *to = from ? parse_unit(u->sys, si_unit ? si_unit : "") : NULL;
  cv_converter *cv = NULL;
  if (!from) {
    rc = dt_error_set(err, DT_ERR_INPUT, file, line, col, elem, "%s: unknown unit '%s' in '%s'", what, ustr,
                      text);
  } else if (!to) { /* a bug in the caller, not in the model */
    rc = dt_error_set(err, DT_ERR_INPUT, file, line, col, elem, "%s: internal error: bad SI unit '%s'", what,
                      si_unit ? si_unit : "");
  } else if (!ut_are_convertible(from, to)) {
    rc = dt_error_set(err, DT_ERR_INPUT, file, line, col, elem,
                      "%s has unit '%s', which is not convertible to '%s'", what, ustr, si_unit);
  } else if (!(cv = ut_get_converter(from, to))) {
    rc = dt_error_set(err, DT_ERR_INPUT, file, line, col, elem, "%s: cannot convert '%s' to '%s'", what, ustr,
                      si_unit);
  } else {
    double r = cv_convert_double(cv, v);
    if (!isfinite(r))
      rc = dt_error_set(err, DT_ERR_INPUT, file, line, col, elem, "%s: '%s' is out of range", what, text);
    else if (out)
      *out = r;
  }
  cv_free(cv);
  ut_free(to);
  ut_free(from);
  free(ustr);
  return rc;
}

int dt_units_value(dtUnits *u, const dtNode *n, const char *si_unit, double *out, const char *what,
                   const char *elem, dtError *err) {
  char wb[300];
  const char *w = dt_node_show_what(what, wb, sizeof wb);
  if (!n) return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, elem, "missing %s", w);
  if (n->kind != DT_NODE_SCALAR || !n->str[0]) {
    char gb[210];
    return dt_node_error(n, err, elem, "%s must be a number, got %s", w, dt_node_show_got(n, gb, sizeof gb));
  }
  return convert(u, n->str, si_unit, out, w, n->file, n->line, n->column, elem, err);
}

int dt_units_parse(dtUnits *u, const char *text, const char *si_unit, double *out, dtError *err) {
  if (!text || !*text)
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "value must be a number, got ''");
  return convert(u, text, si_unit, out, "value", NULL, 0, 0, NULL, err);
}
