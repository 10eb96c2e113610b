/* dtsim: output files written whole or not at all, for the writers of the
 * analyses (dt_modes_write.c, dt_sweep_write.c, dt_fit_write.c): the
 * contents go to a temporary file PATH.tmpPID beside PATH, which is renamed
 * to PATH once complete, so PATH is never left half written. */
#ifndef DT_FILE_WRITE_H
#define DT_FILE_WRITE_H

#include <stdio.h>

#include "../core/dt_error.h"

/* Write path with fn(f, ctx), which writes the contents to f and returns 0
 * (non-zero: failed).  Returns 0, or DT_ERR_IO with "cannot write 'PATH':
 * <reason>" (the temporary file removed, path untouched) or DT_ERR_MEMORY. */
int dt_file_write(const char *path, int (*fn)(FILE *f, const void *ctx), const void *ctx, dtError *err);

/* Write the string text (not modified, not freed) to path as dt_file_write. */
int dt_file_write_text(const char *path, const char *text, dtError *err);

/* Check that path can be written (create and remove its temporary file)
 * before a long computation.  0, or DT_ERR_IO with "cannot write 'PATH':
 * <reason>". */
int dt_file_check(const char *path, dtError *err);

#endif
