/* dtsim CLI: the one place output files are written (-o, --json, CSV).
 *
 * A regular file (or a new name) is written to a temporary file beside it
 * and renamed when complete, so a reader never sees half a file and a failed
 * run never leaves one.  A symlink is resolved first: its target is written
 * that way, in the target's directory, and the link stays.  A device, FIFO
 * or other special file is written directly and never replaced (as root,
 * `-o /dev/null` must not delete /dev/null).  Every write, the flush and the
 * close are checked; a failure is exit status 4 with the reason.
 *
 * While a temporary file exists SIGINT and SIGTERM are held (blocked), so
 * that one arriving then cannot leave it behind: they take effect once it is
 * renamed or removed.  `dtsim run` installs its own handlers instead and
 * releases them (dt_out_release_signals). */
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "../core/dt_file_write.h"
#include "commands.h"

enum { OUT_STDOUT, OUT_FILE, OUT_SPECIAL };

struct dtOut {
  const char *cmd; /* subcommand, for messages */
  char *name;      /* as the user gave it */
  char *target;    /* after symlinks */
  char *tmp;       /* temporary file: beside the target, or a special target's stage */
  FILE *f;         /* what is written: tmp, the special file, or stdout */
  int kind;        /* OUT_* */
  int staged;      /* a library function writes by path (dt_out_path) */
  int held;        /* SIGINT / SIGTERM blocked while tmp exists; old mask in mask */
  sigset_t mask;
};

static void say(const char *cmd, const char *name, int e) {
  if (cmd) fprintf(stderr, "dtsim %s: cannot write '%s': %s\n", cmd, name, strerror(e ? e : EIO));
}

static void hold_signals(dtOut *o) {
  sigset_t s;
  sigemptyset(&s);
  sigaddset(&s, SIGINT);
  sigaddset(&s, SIGTERM);
  o->held = sigprocmask(SIG_BLOCK, &s, &o->mask) == 0;
}

void dt_out_release_signals(dtOut *o) {
  if (o && o->held) sigprocmask(SIG_SETMASK, &o->mask, NULL);
  if (o) o->held = 0;
}

static void out_free(dtOut *o) {
  dt_out_release_signals(o);
  free(o->name);
  free(o->target);
  free(o->tmp);
  free(o);
}

/* Classify the target (core/dt_file_write.h); 0 or an errno (a directory: EISDIR). */
static int classify(dtOut *o) {
  int kind, e = dt_file_kind(o->target, &kind);
  if (!e) o->kind = kind == DT_FILE_SPECIAL ? OUT_SPECIAL : OUT_FILE;
  return e;
}

/* Open the stream (or the stage of a staged output): the temporary file
 * beside a regular target, the special file itself.  0 or an errno. */
static int open_stream(dtOut *o) {
  if (o->kind == OUT_FILE || o->staged) {
    const char *base = o->kind == OUT_FILE ? o->target : NULL;
    const char *dir = getenv("TMPDIR");
    size_t n = (base ? strlen(base) : strlen(dir && *dir ? dir : "/tmp")) + 32;
    o->tmp = malloc(n);
    if (!o->tmp) return ENOMEM;
    if (base)
      snprintf(o->tmp, n, "%s.tmpXXXXXX", base);
    else
      snprintf(o->tmp, n, "%s/dtsim-stage-XXXXXX", dir && *dir ? dir : "/tmp");
    hold_signals(o);
    o->f = dt_file_temp(o->tmp);
    if (!o->f) {
      int e = errno;
      free(o->tmp);
      o->tmp = NULL;
      dt_out_release_signals(o);
      return e;
    }
    if (o->staged) { /* the library writes the path */
      fclose(o->f);
      o->f = NULL;
    }
    return 0;
  }
  /* a device or FIFO: written in place, never created, truncated or renamed */
  int fd = open(o->target, O_WRONLY | O_NOCTTY);
  if (fd < 0) return errno;
  o->f = fdopen(fd, "w");
  if (!o->f) {
    int e = errno;
    close(fd);
    return e;
  }
  return 0;
}

static dtOut *out_new(const char *cmd, const char *path, int staged) {
  dtOut *o = calloc(1, sizeof *o);
  if (!o) {
    say(cmd, path ? path : "stdout", ENOMEM);
    return NULL;
  }
  o->cmd = cmd;
  o->staged = staged;
  if (!path) {
    o->kind = OUT_STDOUT;
    o->f = stdout;
    o->name = strdup("stdout");
    if (o->name) return o;
    free(o);
    say(cmd, "stdout", ENOMEM);
    return NULL;
  }
  o->name = strdup(path);
  errno = ENOMEM;
  o->target = o->name ? dt_file_resolve(path) : NULL;
  int e = o->target ? classify(o) : errno;
  if (e) {
    say(cmd, path, e);
    out_free(o);
    return NULL;
  }
  return o;
}

dtOut *dt_out_open(const char *cmd, const char *path) {
  dtOut *o = out_new(cmd, path, 0);
  int e = o && o->kind != OUT_STDOUT ? open_stream(o) : 0;
  if (e) {
    say(cmd, path, e);
    out_free(o);
    return NULL;
  }
  return o;
}

dtOut *dt_out_open_staged(const char *cmd, const char *path) {
  dtOut *o = out_new(cmd, path, 1);
  int e = o ? open_stream(o) : 0;
  if (e) {
    say(cmd, path, e);
    out_free(o);
    return NULL;
  }
  return o;
}

int dt_out_check(const char *cmd, const char *path) {
  dtOut *o = out_new(cmd, path, 0);
  if (!o) return 4;
  int e = 0;
  if (o->kind == OUT_FILE) {
    /* the temporary file goes beside the target: its directory must take it */
    char *dir = strdup(o->target);
    char *slash = dir ? strrchr(dir, '/') : NULL;
    if (slash) slash[slash == dir] = '\0';
    if (!dir)
      e = ENOMEM;
    else if (access(slash ? dir : ".", W_OK | X_OK) != 0)
      e = errno;
    free(dir);
  } else if (o->kind == OUT_SPECIAL && access(o->target, W_OK) != 0) {
    e = errno;
  }
  if (e) say(cmd, path, e);
  out_free(o);
  return e ? 4 : 0;
}

FILE *dt_out_file(const dtOut *o) { return o->f; }
const char *dt_out_path(const dtOut *o) { return o->tmp ? o->tmp : o->target; }
int dt_out_direct(const dtOut *o) { return o->kind != OUT_FILE; }

/* Copy file descriptor in to out from its start.  0 or an errno. */
static int copy_fd(int in, int out) {
  char buf[1 << 16];
  for (;;) {
    ssize_t n = read(in, buf, sizeof buf);
    if (n == 0) return 0;
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return errno;
    for (ssize_t w = 0; w < n;) {
      ssize_t k = write(out, buf + w, (size_t)(n - w));
      if (k < 0 && errno == EINTR) continue;
      if (k < 0) return errno;
      w += k;
    }
  }
}

/* Close the stream, checked (stdout: flushed; main closes it). 0 or errno. */
static int close_stream(dtOut *o) {
  if (!o->f) return 0;
  errno = 0;
  int bad = fflush(o->f) != 0 || ferror(o->f);
  int e = bad ? (errno ? errno : EIO) : 0;
  if (o->f != stdout && fclose(o->f) != 0 && !e) e = errno ? errno : EIO;
  o->f = NULL;
  return e;
}

/* A staged special target: the stage copied into it, in place. */
static int copy_stage(dtOut *o) {
  int in = open(o->tmp, O_RDONLY), out = in >= 0 ? open(o->target, O_WRONLY | O_NOCTTY) : -1;
  int e = in < 0 || out < 0 ? errno : copy_fd(in, out);
  if (out >= 0 && close(out) != 0 && !e) e = errno;
  if (in >= 0) close(in);
  return e;
}

int dt_out_commit(dtOut *o) {
  if (!o) return 4;
  int e = close_stream(o);
  if (!e && o->tmp && o->kind == OUT_SPECIAL) e = copy_stage(o);
  if (!e && o->tmp && o->kind == OUT_FILE && rename(o->tmp, o->target) != 0) e = errno;
  if (o->tmp && (e || o->kind == OUT_SPECIAL)) unlink(o->tmp);
  if (e && o->cmd) {
    if (o->kind == OUT_STDOUT)
      fprintf(stderr, "dtsim %s: cannot write to standard output: %s\n", o->cmd, strerror(e));
    else
      say(o->cmd, o->name, e);
  }
  out_free(o);
  return e ? 4 : 0;
}

void dt_out_discard(dtOut *o) {
  if (!o) return;
  if (o->f && o->f != stdout) fclose(o->f);
  if (o->f == stdout) fflush(stdout);
  o->f = NULL;
  if (o->tmp) unlink(o->tmp);
  out_free(o);
}

/* NAME.incomplete.EXT beside NAME.EXT (NAME.incomplete without one). */
static char *incomplete_name(const char *path) {
  size_t n = strlen(path) + 32;
  char *s = malloc(n);
  if (!s) return NULL;
  const char *dot = strrchr(path, '.'), *slash = strrchr(path, '/');
  if (dot && (!slash || dot > slash))
    snprintf(s, n, "%.*s.incomplete%s", (int)(dot - path), path, dot);
  else
    snprintf(s, n, "%s.incomplete", path);
  return s;
}

int dt_out_keep_incomplete(dtOut *o, const char *banner, char **kept) {
  *kept = NULL;
  if (!o) return 4;
  if (o->kind != OUT_FILE) {
    /* written as it went: the mark comes last */
    if (o->f) fprintf(o->f, "# %s\n", banner);
    return dt_out_commit(o);
  }
  int e = close_stream(o);
  char *inc = e ? NULL : incomplete_name(o->target);
  size_t n = inc ? strlen(inc) + 16 : 0;
  char *tmp2 = inc ? malloc(n) : NULL;
  if (!e && !tmp2) e = ENOMEM;
  if (!e) {
    /* banner first, then what was written, into a temp renamed into place */
    snprintf(tmp2, n, "%s.tmpXXXXXX", inc);
    FILE *g = dt_file_temp(tmp2);
    int in = g ? open(o->tmp, O_RDONLY) : -1;
    if (!g || in < 0) e = errno;
    if (!e && (fprintf(g, "# %s\n", banner) < 0 || fflush(g) != 0)) e = errno ? errno : EIO;
    if (!e) e = copy_fd(in, fileno(g));
    if (g && fclose(g) != 0 && !e) e = errno;
    if (in >= 0) close(in);
    if (!e && rename(tmp2, inc) != 0) e = errno;
    if (g && e) unlink(tmp2);
  }
  unlink(o->tmp);
  if (e) {
    say(o->cmd, inc ? inc : o->name, e);
    free(inc);
  } else {
    *kept = inc;
  }
  free(tmp2);
  out_free(o);
  return e ? 4 : 0;
}

int dt_out_write_text(const char *cmd, const char *path, const char *text) {
  dtOut *o = dt_out_open(cmd, path);
  if (!o) return 4;
  fputs(text, dt_out_file(o)); /* a failure stays in the stream's error flag: commit reports it */
  return dt_out_commit(o);
}

int dt_cli_close_stdout(const char *cmd, int status) {
  errno = 0;
  int bad = fflush(stdout) != 0 || ferror(stdout);
  int e = bad ? (errno ? errno : EIO) : 0;
  if (fclose(stdout) != 0 && !bad) {
    bad = 1;
    e = errno ? errno : EIO;
  }
  if (bad && status == 0) {
    fprintf(stderr, "dtsim%s%s: cannot write to standard output: %s\n", cmd ? " " : "", cmd ? cmd : "",
            strerror(e));
    return 4;
  }
  return status;
}
