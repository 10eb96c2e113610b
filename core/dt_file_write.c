/* dtsim: output files written whole or not at all (core/dt_file_write.h). */
#include "dt_file_write.h"

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* path with every symlink of its last component followed (a dangling
 * link: the file it names), relative links taken from the link's
 * directory.  malloc'ed, NULL with errno on failure (ELOOP after 40). */
char *dt_file_resolve(const char *path) {
  char *cur = strdup(path);
  int e = ENOMEM;
  for (int hop = 0; cur; hop++) {
    struct stat sb;
    if (lstat(cur, &sb) != 0 || !S_ISLNK(sb.st_mode)) return cur; /* missing: a new file */
    if (hop == 40) {
      e = ELOOP;
      break;
    }
    char link[PATH_MAX];
    ssize_t n = readlink(cur, link, sizeof link - 1);
    if (n < 0) {
      e = errno;
      break;
    }
    link[n] = '\0';
    const char *slash = strrchr(cur, '/');
    size_t dl = link[0] == '/' || !slash ? 0 : (size_t)(slash - cur) + 1;
    char *next = malloc(dl + (size_t)n + 1);
    if (!next) break;
    memcpy(next, cur, dl);
    memcpy(next + dl, link, (size_t)n + 1);
    free(cur);
    cur = next;
  }
  free(cur);
  errno = e;
  return NULL;
}

/* A new temporary file from template (ending XXXXXX) with the mode a
 * created file gets (0666 less the umask), open as a stream. */
FILE *dt_file_temp(char *tmpl) {
  int fd = mkstemp(tmpl);
  if (fd < 0) return NULL;
  mode_t um = umask(0);
  umask(um);
  FILE *f = fchmod(fd, 0666 & ~um) == 0 ? fdopen(fd, "w") : NULL;
  if (!f) {
    int e = errno;
    close(fd);
    unlink(tmpl);
    errno = e;
  }
  return f;
}

int dt_file_kind(const char *target, int *kind) {
  struct stat sb;
  if (stat(target, &sb) != 0) {
    if (errno != ENOENT) return errno;
    *kind = DT_FILE_REGULAR; /* a new file; its directory is checked by creating the temp */
    return 0;
  }
  if (S_ISDIR(sb.st_mode)) return EISDIR;
  *kind = S_ISREG(sb.st_mode) ? DT_FILE_REGULAR : DT_FILE_SPECIAL;
  return 0;
}

static int io_error(dtError *err, const char *path, int e) {
  return dt_error_set(err, DT_ERR_IO, NULL, 0, 0, NULL, "cannot write '%s': %s", path, strerror(e ? e : EIO));
}

int dt_file_write(const char *path, int (*fn)(FILE *f, const void *ctx), const void *ctx, dtError *err) {
  errno = 0;
  char *target = dt_file_resolve(path);
  if (!target) return io_error(err, path, errno);
  int kind, e = dt_file_kind(target, &kind);
  if (e) {
    free(target);
    return io_error(err, path, e);
  }
  FILE *f = NULL;
  char *tmp = NULL;
  if (kind == DT_FILE_SPECIAL) {
    /* a device or FIFO: written in place, never created, truncated or renamed */
    int fd = open(target, O_WRONLY | O_NOCTTY);
    f = fd >= 0 ? fdopen(fd, "w") : NULL;
    if (!f && fd >= 0) close(fd);
  } else if ((tmp = malloc(strlen(target) + 16))) {
    snprintf(tmp, strlen(target) + 16, "%s.tmpXXXXXX", target);
    f = dt_file_temp(tmp);
  }
  if (!f) {
    e = tmp || kind == DT_FILE_SPECIAL ? errno : ENOMEM;
    free(tmp);
    free(target);
    return io_error(err, path, e);
  }
  errno = 0;
  int bad = fn(f, ctx) != 0 || ferror(f);
  e = errno;
  if (fflush(f) && !bad) bad = 1, e = errno;
  if (fclose(f) && !bad) bad = 1, e = errno;
  if (tmp && !bad && rename(tmp, target)) bad = 1, e = errno;
  if (tmp && bad) remove(tmp);
  free(tmp);
  free(target);
  return bad ? io_error(err, path, e) : 0;
}

static int put_text(FILE *f, const void *text) { return fputs(text, f) < 0; }

int dt_file_write_text(const char *path, const char *text, dtError *err) {
  return dt_file_write(path, put_text, text, err);
}

static int put_line(FILE *f, const void *ctx) { return put_text(f, ctx) || fputc('\n', f) == EOF; }

int dt_file_write_line(const char *path, const char *text, dtError *err) {
  return dt_file_write(path, put_line, text, err);
}

int dt_file_check(const char *path, dtError *err) {
  errno = 0;
  char *target = dt_file_resolve(path);
  if (!target) return io_error(err, path, errno);
  int kind, e = dt_file_kind(target, &kind);
  if (!e && kind == DT_FILE_REGULAR) {
    /* the temporary file goes beside the target: its directory must take it */
    char *slash = strrchr(target, '/');
    if (slash) slash[slash == target] = '\0';
    if (access(slash ? target : ".", W_OK | X_OK) != 0) e = errno;
  } else if (!e && access(target, W_OK) != 0) {
    e = errno;
  }
  free(target);
  return e ? io_error(err, path, e) : 0;
}
