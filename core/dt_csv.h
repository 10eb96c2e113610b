/* dtsim: numeric CSV tables (recordings, table loads) with a header row. */
#ifndef DT_CSV_H
#define DT_CSV_H

#include <stddef.h>

#include "dt_error.h"

/* Bounds on a table file (see README "Security and limits"). */
#define DT_TABLE_MAX_LINE (1L << 20)             /* bytes in one line */
#define DT_TABLE_MAX_ROWS 100000000L             /* data rows */
#define DT_QUOTE_MAX      40                     /* characters of file content quoted in a message */
#define DT_QUOTE_BUF      (4 * DT_QUOTE_MAX + 8) /* buffer that holds any dt_quote result */

typedef struct dtTable {
  int ncol, nrow;
  char **names; /* ncol column names (owned) */
  double *data; /* nrow*ncol, row major (owned) */
} dtTable;

/* Read a CSV file with one header row of names and numeric rows. Lines
 * starting with '#' are comments.  The file must be a regular file (a
 * directory, FIFO or device is refused at once, without reading from it),
 * text (no NUL byte), with lines of at most DT_TABLE_MAX_LINE bytes; every
 * header name non-empty (`time,,x` names column 2) and printable UTF-8.
 * Errors (missing file, ragged row, a value that is not a number, NaN) name
 * file:line:column and quote at most DT_QUOTE_MAX characters of the file;
 * out of memory is DT_ERR_MEMORY.  Free with dt_table_free. */
dtTable *dt_table_read(const char *path, dtError *err);
void dt_table_free(dtTable *t);
/* Column index by name, -1 if absent. */
int dt_table_col(const dtTable *t, const char *name);

/* For messages about file content: the first len bytes of s as '...' with
 * at most DT_QUOTE_MAX characters, bytes outside printable ASCII as \xHH,
 * "..." appended when cut.  Writes into buf (DT_QUOTE_BUF bytes hold any
 * result; a smaller one cuts it shorter); returns buf. */
const char *dt_quote(const char *s, size_t len, char *buf, size_t size);

#endif
