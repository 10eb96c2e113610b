/* dtsim: errors as values (see dt_error.h).  Nothing here prints or exits. */
#include "dt_error.h"

#include <stdio.h>
#include <string.h>

/* Copy at most size-1 bytes and always terminate (strncpy does not). */
static void copy_str(char *dst, size_t size, const char *src) {
  size_t len = src ? strlen(src) : 0;
  if (len >= size) len = size - 1;
  if (len) memcpy(dst, src, len);
  dst[len] = '\0';
}

void dt_error_clear(dtError *err) {
  if (!err) return;
  memset(err, 0, sizeof *err);
  err->code = DT_OK;
}

int dt_error_set(dtError *err, int code, const char *file, int line, int column, const char *element,
                 const char *fmt, ...) {
  if (!err) return code;
  /* Format first: the arguments may point into err itself (e.g. err->msg
   * when a caller adds context to an earlier error). */
  char msg[sizeof err->msg];
  msg[0] = '\0';
  if (fmt) {
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
  }
  char fbuf[sizeof err->file], ebuf[sizeof err->element];
  copy_str(fbuf, sizeof fbuf, file);
  copy_str(ebuf, sizeof ebuf, element);
  err->code = code;
  memcpy(err->file, fbuf, sizeof fbuf);
  memcpy(err->element, ebuf, sizeof ebuf);
  err->line = line > 0 ? line : 0;
  err->column = column > 0 ? column : 0;
  memcpy(err->msg, msg, sizeof msg);
  return code;
}

char *dt_error_format(const dtError *err, char *buf, int n) {
  if (!buf || n <= 0) return buf;
  buf[0] = '\0';
  if (!err) return buf;
  /* Build "file:line:column: " from the parts that are known. */
  char where[sizeof err->file + 48];
  size_t w = 0;
  where[0] = '\0';
  if (err->file[0]) w += (size_t)snprintf(where + w, sizeof where - w, "%s", err->file);
  if (err->line > 0) {
    w += (size_t)snprintf(where + w, sizeof where - w, "%s%d", w ? ":" : "", err->line);
    if (err->column > 0) w += (size_t)snprintf(where + w, sizeof where - w, ":%d", err->column);
  }
  if (w)
    snprintf(buf, (size_t)n, "%s: %s", where, err->msg);
  else
    snprintf(buf, (size_t)n, "%s", err->msg);
  return buf;
}
