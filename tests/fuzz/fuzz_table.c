/* libFuzzer harness: a table file (CSV) through dt_table_read, as a model's
 * `table:` signal or a recording reads it.  The input is written to an
 * in-memory file (memfd, a regular file) and read by its /proc path. */
#define _GNU_SOURCE
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <sys/mman.h>
#include <unistd.h>

#include "core/dt_csv.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  int fd = memfd_create("fuzz.csv", 0);
  if (fd < 0) return 0;
  if (write(fd, data, size) == (ssize_t)size) {
    char path[64];
    snprintf(path, sizeof path, "/proc/self/fd/%d", fd);
    dtError err;
    dt_error_clear(&err);
    dtTable *t = dt_table_read(path, &err);
    if (t && t->ncol > 0) (void)dt_table_col(t, "time");
    dt_table_free(t);
  }
  close(fd);
  return 0;
}
