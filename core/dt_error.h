/* dtsim: errors returned as values, with the file:line:column they point at.
 *
 * Library code never prints or exits; it fills a dtError and returns a
 * failure code.  The CLI decides what to print and which exit status to use. */
#ifndef DT_ERROR_H
#define DT_ERROR_H

#include <stdarg.h>

enum {
  DT_OK = 0,
  DT_ERR_INPUT = 2,  /* malformed or invalid model / data: exit status 2 */
  DT_ERR_SOLVER = 3, /* solver failure: exit status 3 */
  DT_ERR_IO = 4,     /* cannot write an output file */
  DT_ERR_MEMORY = 5,
  DT_ERR_STOPPED = 6 /* the caller stopped a run (a row sink or progress callback said so) */
};

typedef struct dtError {
  int code;          /* one of DT_ERR_*; DT_OK when no error */
  char file[512];    /* file the error points at ("" if none) */
  int line, column;  /* 1-based; 0 when unknown */
  char element[128]; /* element or inertia name ("" if none) */
  char msg[1024];    /* what is wrong and what is expected */
} dtError;

/* Reset to "no error". */
void dt_error_clear(dtError *err);

/* Fill err (if not NULL) and return code.  line/column 1-based, 0 = unknown. */
int dt_error_set(dtError *err, int code, const char *file, int line, int column, const char *element,
                 const char *fmt, ...) __attribute__((format(printf, 7, 8)));

/* Format as "file:line:column: msg" (parts that are unknown are left out)
 * into buf of size n.  Returns buf. */
char *dt_error_format(const dtError *err, char *buf, int n);

#endif
