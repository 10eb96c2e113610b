/* dtsim: numeric CSV reader (header row of names, numeric rows).
 *
 * A table path comes from a model file, which may be hostile: the file is
 * opened without blocking and must be a regular file, lines are bounded, a
 * NUL byte means binary data, and messages quote at most DT_QUOTE_MAX
 * characters of what was read. */
#include "dt_csv.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

const char *dt_quote(const char *s, size_t len, char *buf, size_t size) {
  static const char hex[] = "0123456789abcdef";
  size_t o = 0, shown = 0, i = 0;
  if (size < 8) {
    if (size) buf[0] = '\0';
    return buf;
  }
  buf[o++] = '\'';
  for (; i < len && shown < DT_QUOTE_MAX && o + 9 < size; i++, shown++) {
    unsigned char c = (unsigned char)s[i];
    if (c >= 0x20 && c < 0x7f) {
      buf[o++] = (char)c;
    } else {
      buf[o++] = '\\';
      buf[o++] = 'x';
      buf[o++] = hex[c >> 4];
      buf[o++] = hex[c & 15];
    }
  }
  buf[o++] = '\'';
  if (i < len) {
    memcpy(buf + o, "...", 3);
    o += 3;
  }
  buf[o] = '\0';
  return buf;
}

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

enum { LINE_OK = 1, LINE_EOF = 0, LINE_NOMEM = -1, LINE_LONG = -2, LINE_NUL = -3, LINE_IOERR = -4 };

/* Read one line (at most DT_TABLE_MAX_LINE bytes) into *out (caller frees);
 * a NUL byte stops it (binary data). *nul: its column. */
static int read_line(FILE *f, char **out, long *nul) {
  size_t cap = 256, n = 0;
  char *buf = malloc(cap);
  *out = NULL;
  if (!buf) return LINE_NOMEM;
  int ch;
  while ((ch = getc(f)) != EOF && ch != '\n') {
    int rc = ch == '\0' ? LINE_NUL : n >= (size_t)DT_TABLE_MAX_LINE ? LINE_LONG : 0;
    if (!rc && n + 2 > cap) {
      char *nb = realloc(buf, cap *= 2);
      if (!nb)
        rc = LINE_NOMEM;
      else
        buf = nb;
    }
    if (rc) {
      *nul = (long)n + 1;
      free(buf);
      return rc;
    }
    buf[n++] = (char)ch;
  }
  if (ch == EOF && ferror(f)) {
    free(buf);
    return LINE_IOERR;
  }
  if (ch == EOF && n == 0) {
    free(buf);
    return LINE_EOF;
  }
  buf[n] = '\0';
  *out = buf;
  return LINE_OK;
}

/* Open path for reading without ever blocking: a FIFO would wait for a
 * writer forever, /dev/zero never ends.  Only regular files are tables. */
static FILE *open_regular(const char *path, dtError *err) {
  int fd = open(path, O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    dt_error_set(err, DT_ERR_INPUT, path, 0, 0, NULL, "cannot open table file: %s", strerror(errno));
    return NULL;
  }
  struct stat sb;
  const char *kind = NULL;
  if (fstat(fd, &sb) != 0)
    kind = strerror(errno);
  else if (S_ISDIR(sb.st_mode))
    kind = strerror(EISDIR);
  else if (!S_ISREG(sb.st_mode))
    kind = S_ISFIFO(sb.st_mode)  ? "a FIFO, not a regular file"
           : S_ISCHR(sb.st_mode) ? "a character device, not a regular file"
           : S_ISBLK(sb.st_mode) ? "a block device, not a regular file"
                                 : "not a regular file";
  FILE *f = kind ? NULL : fdopen(fd, "r");
  if (!f) {
    int code = !kind && errno == ENOMEM ? DT_ERR_MEMORY : DT_ERR_INPUT;
    if (!kind) kind = strerror(errno);
    dt_error_set(err, code, path, 0, 0, NULL, "cannot open table file: %s", kind);
    close(fd);
  }
  return f;
}

/* Bytes of a valid UTF-8 character at s that is printable (no C0/C1
 * control, no DEL), or 0. */
static int printable_utf8(const unsigned char *s) {
  if (s[0] >= 0x20 && s[0] < 0x7f) return 1;
  int n = s[0] >= 0xc2 && s[0] <= 0xdf   ? 2
          : s[0] >= 0xe0 && s[0] <= 0xef ? 3
          : s[0] >= 0xf0 && s[0] <= 0xf4 ? 4
                                         : 0;
  for (int i = 1; i < n; i++)
    if ((s[i] & 0xc0) != 0x80) return 0;
  if (n == 2 && s[0] == 0xc2 && s[1] < 0xa0) return 0; /* C1 controls U+0080..U+009F */
  if (n == 3 && ((s[0] == 0xe0 && s[1] < 0xa0) || (s[0] == 0xed && s[1] > 0x9f))) return 0;
  if (n == 4 && ((s[0] == 0xf0 && s[1] < 0x90) || (s[0] == 0xf4 && s[1] > 0x8f))) return 0;
  return n;
}

/* Split the header line s (line lineno) into names; an empty name is an
 * error naming its column (strtok_r would silently drop it). */
static int read_header(dtTable *t, char *s, const char *path, int lineno, dtError *err) {
  char q[DT_QUOTE_BUF];
  for (char *p = s;;) {
    char *comma = strchr(p, ',');
    if (comma) *comma = '\0';
    char *name = trim(p);
    int col = (int)(p - s) + 1;
    if (!*name)
      return dt_error_set(err, DT_ERR_INPUT, path, lineno, col, NULL,
                          "header column %d has no name (expected a name between the commas)", t->ncol + 1);
    for (const unsigned char *c = (const unsigned char *)name; *c;) {
      int k = printable_utf8(c);
      if (!k)
        return dt_error_set(err, DT_ERR_INPUT, path, lineno, col, NULL,
                            "header column %d: name %s is not printable text", t->ncol + 1,
                            dt_quote(name, strlen(name), q, sizeof q));
      c += k;
    }
    char **nn = realloc(t->names, (size_t)(t->ncol + 1) * sizeof *nn);
    if (!nn) return DT_ERR_MEMORY;
    t->names = nn;
    if (!(t->names[t->ncol] = strdup(name))) return DT_ERR_MEMORY;
    t->ncol++;
    if (!comma) return 0;
    p = comma + 1;
  }
}

/* Parse data line s (line lineno) as row t->nrow. */
static int read_row(dtTable *t, char *s, const char *path, int lineno, dtError *err) {
  char q[DT_QUOTE_BUF], qn[DT_QUOTE_BUF];
  int col = 0;
  for (char *p = s;;) {
    char *comma = strchr(p, ',');
    if (comma) *comma = '\0';
    char *tok = trim(p);
    if (col >= t->ncol)
      return dt_error_set(err, DT_ERR_INPUT, path, lineno, (int)(p - s) + 1, NULL,
                          "row has more than the %d columns of the header", t->ncol);
    char *end = NULL;
    errno = 0;
    double v = strtod(tok, &end);
    if (!*tok || *end || !isfinite(v))
      return dt_error_set(err, DT_ERR_INPUT, path, lineno, (int)(p - s) + 1, NULL,
                          "column %s: expected a finite number, got %s",
                          dt_quote(t->names[col], strlen(t->names[col]), qn, sizeof qn),
                          dt_quote(tok, strlen(tok), q, sizeof q));
    t->data[(size_t)t->nrow * (size_t)t->ncol + (size_t)col] = v;
    col++;
    if (!comma) break;
    p = comma + 1;
  }
  if (col != t->ncol)
    return dt_error_set(err, DT_ERR_INPUT, path, lineno, 1, NULL,
                        "row has %d values, the header has %d columns", col, t->ncol);
  return 0;
}

/* Why read_line stopped (rc < 0), as an error at line lineno. */
static int line_error(int rc, long at, const char *path, int lineno, dtError *err) {
  if (rc == LINE_NOMEM) return DT_ERR_MEMORY;
  if (rc == LINE_NUL)
    return dt_error_set(err, DT_ERR_INPUT, path, lineno, (int)at, NULL,
                        "binary data (a NUL byte): not a text table");
  if (rc == LINE_LONG)
    return dt_error_set(err, DT_ERR_INPUT, path, lineno, 1, NULL,
                        "line longer than %ld bytes: not a table (lines are bounded)", DT_TABLE_MAX_LINE);
  return dt_error_set(err, DT_ERR_INPUT, path, lineno, 0, NULL, "cannot read table file: %s",
                      strerror(errno));
}

dtTable *dt_table_read(const char *path, dtError *err) {
  FILE *f = open_regular(path, err);
  if (!f) return NULL;
  dtTable *t = calloc(1, sizeof *t);
  char *line = NULL;
  int lineno = 0, rc = t ? 0 : DT_ERR_MEMORY;
  long rowcap = 0, at = 0;
  /* header: first non-comment, non-empty line */
  int got = LINE_EOF;
  while (!rc && (got = read_line(f, &line, &at)) == LINE_OK) {
    lineno++;
    char *s = trim(line);
    if (*s && *s != '#') break;
    free(line);
    line = NULL;
  }
  if (!rc && got < 0) {
    rc = line_error(got, at, path, lineno + 1, err);
  } else if (!rc && !line) {
    rc = dt_error_set(err, DT_ERR_INPUT, path, lineno ? lineno : 1, 1, NULL,
                      "empty table: expected a header row of column names");
  } else if (!rc) {
    rc = read_header(t, trim(line), path, lineno, err);
  }
  free(line);
  line = NULL;
  while (!rc && (got = read_line(f, &line, &at)) == LINE_OK) {
    lineno++;
    char *s = trim(line);
    if (*s && *s != '#') {
      if (t->nrow == rowcap) {
        rowcap = rowcap ? 2 * rowcap : t->ncol > 64 ? 16 : 1024; /* wide rows: start small */
        double *nd = t->nrow >= DT_TABLE_MAX_ROWS
                         ? NULL
                         : realloc(t->data, (size_t)rowcap * (size_t)t->ncol * sizeof *nd);
        if (t->nrow >= DT_TABLE_MAX_ROWS)
          rc = dt_error_set(err, DT_ERR_INPUT, path, lineno, 1, NULL, "more than %ld data rows",
                            DT_TABLE_MAX_ROWS);
        else if (!nd)
          rc = DT_ERR_MEMORY;
        else
          t->data = nd;
      }
      if (!rc && !(rc = read_row(t, s, path, lineno, err))) t->nrow++;
    }
    free(line);
    line = NULL;
  }
  if (!rc && got < 0) rc = line_error(got, at, path, lineno + 1, err);
  fclose(f);
  if (!rc) return t;
  if (rc == DT_ERR_MEMORY) dt_error_set(err, DT_ERR_MEMORY, path, 0, 0, NULL, "out of memory reading table");
  dt_table_free(t);
  return NULL;
}
