/* dtsim: numeric CSV reader (header row of names, numeric rows). */
#include "dt_csv.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static char *trim(char *s) {
  while (*s == ' ' || *s == '\t' || *s == '"') s++;
  size_t n = strlen(s);
  while (n > 0 &&
         (s[n - 1] == ' ' || s[n - 1] == '\t' || s[n - 1] == '\r' || s[n - 1] == '\n' || s[n - 1] == '"'))
    s[--n] = '\0';
  return s;
}

void dt_table_free(dtTable *t) {
  if (!t) return;
  for (int i = 0; i < t->ncol; i++) free(t->names[i]);
  free(t->names);
  free(t->data);
  free(t);
}

int dt_table_col(const dtTable *t, const char *name) {
  for (int i = 0; i < t->ncol; i++)
    if (strcmp(t->names[i], name) == 0) return i;
  return -1;
}

/* Read one line of any length; returns NULL at EOF. Caller frees. */
static char *read_line(FILE *f) {
  size_t cap = 256, n = 0;
  char *buf = malloc(cap);
  if (!buf) return NULL;
  int ch;
  while ((ch = fgetc(f)) != EOF) {
    if (n + 2 > cap) {
      char *nb = realloc(buf, cap *= 2);
      if (!nb) {
        free(buf);
        return NULL;
      }
      buf = nb;
    }
    if (ch == '\n') break;
    buf[n++] = (char)ch;
  }
  if (ch == EOF && n == 0) {
    free(buf);
    return NULL;
  }
  buf[n] = '\0';
  return buf;
}

dtTable *dt_table_read(const char *path, dtError *err) {
  FILE *f = fopen(path, "r");
  if (!f) {
    dt_error_set(err, DT_ERR_INPUT, path, 0, 0, NULL, "cannot open table file: %s", strerror(errno));
    return NULL;
  }
  dtTable *t = calloc(1, sizeof *t);
  char *line = NULL;
  int lineno = 0, rowcap = 0;
  if (!t) goto oom;
  /* header: first non-comment, non-empty line */
  while ((line = read_line(f)) != NULL) {
    lineno++;
    char *s = trim(line);
    if (*s && *s != '#') break;
    free(line);
    line = NULL;
  }
  if (!line) {
    dt_error_set(err, DT_ERR_INPUT, path, lineno ? lineno : 1, 1, NULL,
                 "empty table: expected a header row of column names");
    goto fail;
  }
  {
    char *s = trim(line), *save = NULL;
    for (char *tok = strtok_r(s, ",", &save); tok; tok = strtok_r(NULL, ",", &save)) {
      char **nn = realloc(t->names, (size_t)(t->ncol + 1) * sizeof *nn);
      if (!nn) goto oom;
      t->names = nn;
      t->names[t->ncol] = strdup(trim(tok));
      if (!t->names[t->ncol]) goto oom;
      t->ncol++;
    }
    free(line);
    line = NULL;
  }
  while ((line = read_line(f)) != NULL) {
    lineno++;
    char *s = trim(line);
    if (!*s || *s == '#') {
      free(line);
      line = NULL;
      continue;
    }
    if (t->nrow == rowcap) {
      rowcap = rowcap ? 2 * rowcap : 1024;
      double *nd = realloc(t->data, (size_t)rowcap * (size_t)t->ncol * sizeof *nd);
      if (!nd) goto oom;
      t->data = nd;
    }
    int col = 0;
    char *p = s;
    while (1) {
      char *comma = strchr(p, ',');
      if (comma) *comma = '\0';
      char *tok = trim(p);
      if (col >= t->ncol) {
        dt_error_set(err, DT_ERR_INPUT, path, lineno, (int)(p - s) + 1, NULL,
                     "row has more than the %d columns of the header", t->ncol);
        goto fail;
      }
      char *end = NULL;
      errno = 0;
      double v = strtod(tok, &end);
      if (!*tok || *end || !isfinite(v)) {
        dt_error_set(err, DT_ERR_INPUT, path, lineno, (int)(p - s) + 1, NULL,
                     "column '%s': expected a finite number, got '%s'", t->names[col], tok);
        goto fail;
      }
      t->data[(size_t)t->nrow * (size_t)t->ncol + (size_t)col] = v;
      col++;
      if (!comma) break;
      p = comma + 1;
    }
    if (col != t->ncol) {
      dt_error_set(err, DT_ERR_INPUT, path, lineno, 1, NULL, "row has %d values, the header has %d columns",
                   col, t->ncol);
      goto fail;
    }
    t->nrow++;
    free(line);
    line = NULL;
  }
  fclose(f);
  return t;
oom:
  dt_error_set(err, DT_ERR_MEMORY, path, 0, 0, NULL, "out of memory reading table");
fail:
  free(line);
  fclose(f);
  dt_table_free(t);
  return NULL;
}
