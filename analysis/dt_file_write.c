/* dtsim: output files through a temporary file and a rename
 * (analysis/dt_file_write.h). */
#include "dt_file_write.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* PATH.tmpPID (malloc'd) or NULL. */
static char *tmp_name(const char *path) {
  size_t n = strlen(path) + 32;
  char *t = malloc(n);
  if (t) snprintf(t, n, "%s.tmp%ld", path, (long)getpid());
  return t;
}

static int io_error(dtError *err, const char *path, int e) {
  return dt_error_set(err, DT_ERR_IO, NULL, 0, 0, NULL, "cannot write '%s': %s", path, strerror(e ? e : EIO));
}

int dt_file_write(const char *path, int (*fn)(FILE *f, const void *ctx), const void *ctx, dtError *err) {
  char *t = tmp_name(path);
  if (!t) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  errno = 0;
  FILE *f = fopen(t, "w");
  if (!f) {
    int e = errno;
    free(t);
    return io_error(err, path, e);
  }
  int bad = fn(f, ctx) != 0 || ferror(f);
  int e = errno;
  if (fclose(f) && !bad) bad = 1, e = errno;
  if (!bad && rename(t, path)) bad = 1, e = errno;
  if (bad) remove(t);
  free(t);
  return bad ? io_error(err, path, e) : 0;
}

static int put_text(FILE *f, const void *text) { return fputs(text, f) < 0; }

int dt_file_write_text(const char *path, const char *text, dtError *err) {
  return dt_file_write(path, put_text, text, err);
}

int dt_file_check(const char *path, dtError *err) {
  char *t = tmp_name(path);
  if (!t) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  errno = 0;
  FILE *f = fopen(t, "w");
  int e = errno;
  if (f) {
    fclose(f);
    remove(t);
  }
  free(t);
  return f ? 0 : io_error(err, path, e);
}
