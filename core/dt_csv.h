/* dtsim: numeric CSV tables (recordings, table loads) with a header row. */
#ifndef DT_CSV_H
#define DT_CSV_H

#include "dt_error.h"

typedef struct dtTable {
  int ncol, nrow;
  char **names; /* ncol column names (owned) */
  double *data; /* nrow*ncol, row major (owned) */
} dtTable;

/* Read a CSV file with one header row of names and numeric rows. Lines
 * starting with '#' are comments. Errors (missing file, ragged row, a value
 * that is not a number, NaN) name file:line:column. Free with dt_table_free. */
dtTable *dt_table_read(const char *path, dtError *err);
void dt_table_free(dtTable *t);
/* Column index by name, -1 if absent. */
int dt_table_col(const dtTable *t, const char *name);

#endif
