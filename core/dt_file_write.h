/* dtsim: output files written whole or not at all, for the writers of the
 * analyses and the CLI (cli/output.c).  A regular file (or a new name) is
 * written to a temporary file beside it and renamed once complete, so it is
 * never left half written.  A symlink is resolved first: its target is
 * written that way, in the target's directory, and the link stays.  A
 * device, FIFO or other special file is written directly and never
 * replaced.  Every write, the flush and the close are checked. */
#ifndef DT_FILE_WRITE_H
#define DT_FILE_WRITE_H

#include <stdio.h>

#include "dt_error.h"

enum { DT_FILE_REGULAR = 1, DT_FILE_SPECIAL };

/* Write path with fn(f, ctx), which writes the contents to f and returns 0
 * (non-zero: failed).  Returns 0, or DT_ERR_IO with "cannot write 'PATH':
 * <reason>" (a temporary file removed, path untouched) or DT_ERR_MEMORY. */
int dt_file_write(const char *path, int (*fn)(FILE *f, const void *ctx), const void *ctx, dtError *err);

/* Write the string text (not modified, not freed) to path as dt_file_write. */
int dt_file_write_text(const char *path, const char *text, dtError *err);

/* The same with a newline after text (JSON documents). */
int dt_file_write_line(const char *path, const char *text, dtError *err);

/* Check that path can be written (its directory takes a new file; a special
 * file is writable) before a long computation.  0, or DT_ERR_IO with
 * "cannot write 'PATH': <reason>". */
int dt_file_check(const char *path, dtError *err);

/* path with every symlink of its last component followed (a dangling link:
 * the file it names; relative links from the link's directory).  Caller
 * frees; NULL with errno on failure (ELOOP after 40 links). */
char *dt_file_resolve(const char *path);
/* What target is: DT_FILE_REGULAR (or absent), DT_FILE_SPECIAL.  0 or an
 * errno (a directory: EISDIR). */
int dt_file_kind(const char *target, int *kind);
/* A new temporary file from tmpl (ending XXXXXX, replaced) with the mode a
 * created file gets (0666 less the umask), open for writing; NULL with errno. */
FILE *dt_file_temp(char *tmpl);

#endif
