/* dtsim: the checks' table, JSON report and JUnit XML (see dt_check.h). */
#include "dt_check.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include <cjson/cJSON.h>

#include "../core/dt_file_write.h"
#include "dt_rainflow.h"

static void fmt_num(double v, char *buf, size_t n) {
  if (isnan(v))
    snprintf(buf, n, "-");
  else
    snprintf(buf, n, "%.6g", v);
}

void dt_checks_print(const dtChecks *c, FILE *f) {
  int pass, fail, error;
  dt_checks_count(c, &pass, &fail, &error);
  fprintf(f, "%-24s %-12s %-30s %12s %14s %9s  %s\n", "check", "load case", "measures", "value", "limit",
          "margin", "verdict");
  for (int i = 0; i < c->nres; i++) {
    const dtCkResult *r = &c->res[i];
    const dtCheck *k = &c->ck[r->check];
    char lab[300], v[40], l[48], m[40];
    dt_check_label(k, lab, sizeof lab);
    fmt_num(r->value, v, sizeof v);
    if (k->sense == DT_CK_NOLIMIT)
      snprintf(l, sizeof l, "-");
    else
      snprintf(l, sizeof l, "%s %.6g", k->sense == DT_CK_BELOW ? "<=" : ">=", r->limit);
    if (isfinite(r->margin))
      snprintf(m, sizeof m, "%+.1f%%", 100 * r->margin);
    else
      snprintf(m, sizeof m, "-");
    fprintf(f, "%-24s %-12s %-30s %12s %14s %9s  %s\n", k->name, c->lc[r->lcase].name, lab, v, l, m,
            dt_check_status_name(r->status));
  }
  for (int i = 0; i < c->nres; i++) {
    const dtCkResult *r = &c->res[i];
    if (r->status == DT_CK_FAIL || r->status == DT_CK_ERROR)
      fprintf(f, "%s %s [%s]: %s\n", r->status == DT_CK_FAIL ? "FAIL" : "ERROR", c->ck[r->check].name,
              c->lc[r->lcase].name, r->msg);
  }
  fprintf(f, "%d checks: %d passed, %d failed, %d errors\n", c->nres, pass, fail, error);
}

/* ---------------------------------------------------------------- JSON */

static cJSON *num_or_null(double v) { return isfinite(v) ? cJSON_CreateNumber(v) : cJSON_CreateNull(); }

static int json_fn(FILE *f, const void *ctx) {
  const dtChecks *c = ctx;
  int pass, fail, error;
  dt_checks_count(c, &pass, &fail, &error);
  cJSON *root = cJSON_CreateObject(), *sum = cJSON_CreateObject(), *lcs = cJSON_CreateArray();
  cJSON *res = cJSON_CreateArray();
  cJSON_AddStringToObject(root, "model", c->model);
  cJSON_AddNumberToObject(sum, "checks", c->nres);
  cJSON_AddNumberToObject(sum, "pass", pass);
  cJSON_AddNumberToObject(sum, "fail", fail);
  cJSON_AddNumberToObject(sum, "error", error);
  cJSON_AddItemToObject(root, "summary", sum);
  for (int i = 0; i < c->nlc; i++) {
    cJSON *o = cJSON_CreateObject(), *s = cJSON_CreateArray();
    cJSON_AddStringToObject(o, "name", c->lc[i].name);
    for (int j = 0; j < c->lc[i].nsets; j++) cJSON_AddItemToArray(s, cJSON_CreateString(c->lc[i].sets[j]));
    cJSON_AddItemToObject(o, "sets", s);
    cJSON_AddItemToArray(lcs, o);
  }
  cJSON_AddItemToObject(root, "load_cases", lcs);
  for (int i = 0; i < c->nres; i++) {
    const dtCkResult *r = &c->res[i];
    const dtCheck *k = &c->ck[r->check];
    cJSON *o = cJSON_CreateObject();
    cJSON_AddStringToObject(o, "check", k->name);
    cJSON_AddStringToObject(o, "kind", dt_check_kind_name(k->kind));
    cJSON_AddStringToObject(o, "load_case", c->lc[r->lcase].name);
    cJSON_AddItemToObject(o, "value", num_or_null(r->value));
    cJSON_AddItemToObject(o, "limit", k->sense == DT_CK_NOLIMIT ? cJSON_CreateNull() : num_or_null(r->limit));
    cJSON_AddStringToObject(o, "sense",
                            k->sense == DT_CK_BELOW   ? "below"
                            : k->sense == DT_CK_ABOVE ? "above"
                                                      : "none");
    cJSON_AddItemToObject(o, "margin", num_or_null(r->margin));
    cJSON_AddStringToObject(o, "unit", k->unit ? k->unit : "1");
    cJSON_AddStringToObject(o, "status",
                            r->status == DT_CK_PASS    ? "pass"
                            : r->status == DT_CK_FAIL  ? "fail"
                            : r->status == DT_CK_ERROR ? "error"
                                                       : "info");
    cJSON_AddStringToObject(o, "message", r->msg);
    cJSON_AddNumberToObject(o, "time_s", r->time_s);
    cJSON_AddStringToObject(o, "file", k->file);
    cJSON_AddNumberToObject(o, "line", k->line);
    cJSON_AddItemToArray(res, o);
  }
  cJSON_AddItemToObject(root, "results", res);
  char *txt = cJSON_Print(root);
  cJSON_Delete(root);
  if (!txt) return -1;
  int rc = fputs(txt, f) < 0 || fputc('\n', f) == EOF;
  cJSON_free(txt);
  return rc;
}

int dt_checks_write_json(const dtChecks *c, const char *path, dtError *err) {
  return dt_file_write(path, json_fn, c, err);
}

/* ---------------------------------------------------------------- JUnit */

/* s with the five XML entities escaped and control characters dropped. */
static void xml_put(FILE *f, const char *s) {
  for (; *s; s++) {
    unsigned char ch = (unsigned char)*s;
    switch (ch) {
      case '<': fputs("&lt;", f); break;
      case '>': fputs("&gt;", f); break;
      case '&': fputs("&amp;", f); break;
      case '"': fputs("&quot;", f); break;
      case '\'': fputs("&apos;", f); break;
      default:
        if (ch >= 0x20 || ch == '\n' || ch == '\t') fputc(ch, f);
    }
  }
}

static const char *base_name(const char *path) {
  const char *s = strrchr(path, '/');
  return s ? s + 1 : path;
}

static int junit_fn(FILE *f, const void *ctx) {
  const dtChecks *c = ctx;
  int pass, fail, error;
  dt_checks_count(c, &pass, &fail, &error);
  double total = c->wall_s;
  char stamp[32], host[256] = "localhost";
  time_t now = time(NULL);
  struct tm tm;
  gmtime_r(&now, &tm);
  strftime(stamp, sizeof stamp, "%Y-%m-%dT%H:%M:%S", &tm);
  if (gethostname(host, sizeof host - 1) != 0 || !host[0]) snprintf(host, sizeof host, "localhost");
  host[sizeof host - 1] = '\0';
  char suite[600];
  snprintf(suite, sizeof suite, "%s", base_name(c->model));
  char *dot = strrchr(suite, '.');
  if (dot && dot != suite) *dot = '\0';
  fprintf(f, "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
  fprintf(f, "<testsuites name=\"dtsim check\" tests=\"%d\" failures=\"%d\" errors=\"%d\" time=\"%.3f\">\n",
          c->nres, fail, error, total);
  fprintf(f, "  <testsuite name=\"");
  xml_put(f, suite);
  fprintf(
      f,
      "\" package=\"dtsim\" id=\"0\" tests=\"%d\" failures=\"%d\" errors=\"%d\" skipped=\"0\" time=\"%.3f\" "
      "timestamp=\"%s\" hostname=\"",
      c->nres, fail, error, total, stamp);
  xml_put(f, host);
  fprintf(f, "\">\n    <properties>\n      <property name=\"model\" value=\"");
  xml_put(f, c->model);
  fprintf(f, "\"/>\n    </properties>\n");
  for (int i = 0; i < c->nres; i++) {
    const dtCkResult *r = &c->res[i];
    const dtCheck *k = &c->ck[r->check];
    fprintf(f, "    <testcase name=\"");
    xml_put(f, k->name);
    fprintf(f, " [");
    xml_put(f, c->lc[r->lcase].name);
    fprintf(f, "]\" classname=\"");
    xml_put(f, suite);
    fputc('.', f);
    xml_put(f, c->lc[r->lcase].name);
    fprintf(f, "\" time=\"%.3f\">\n", r->time_s);
    char lab[300], detail[600];
    dt_check_label(k, lab, sizeof lab);
    snprintf(detail, sizeof detail, "%s: value %.6g%s%s, limit %s %.6g, margin %.3g %%", lab, r->value,
             dt_check_unit_sep(k), dt_check_unit(k), k->sense == DT_CK_BELOW ? "<=" : ">=", r->limit,
             100 * r->margin);
    if (r->status == DT_CK_FAIL || r->status == DT_CK_ERROR) {
      const char *tag = r->status == DT_CK_FAIL ? "failure" : "error";
      fprintf(f, "      <%s message=\"", tag);
      xml_put(f, r->msg);
      fprintf(f, "\" type=\"%s\">", r->status == DT_CK_FAIL ? "CheckFailed" : "SimulationError");
      xml_put(f, k->file);
      fprintf(f, ":%d:%d: check '", k->line, k->column);
      xml_put(f, k->name);
      fprintf(f, "'\n");
      xml_put(f, detail);
      fprintf(f, "</%s>\n", tag);
    }
    fprintf(f, "      <system-out>");
    xml_put(f, detail);
    fprintf(f, "</system-out>\n    </testcase>\n");
  }
  fprintf(f, "    <system-out/>\n    <system-err/>\n  </testsuite>\n</testsuites>\n");
  return ferror(f) ? -1 : 0;
}

int dt_checks_write_junit(const dtChecks *c, const char *path, dtError *err) {
  return dt_file_write(path, junit_fn, c, err);
}
