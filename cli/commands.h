/* dtsim: the CLI subcommands.  Each takes the arguments after "dtsim"
 * (argv[0] is the subcommand name) and returns the process exit status. */
#ifndef DT_COMMANDS_H
#define DT_COMMANDS_H

#include <stdio.h>

int dt_cmd_g(int argc, char **argv);
int dt_cmd_run(int argc, char **argv);
int dt_cmd_fit(int argc, char **argv);
int dt_cmd_diagnose(int argc, char **argv);
int dt_cmd_modes(int argc, char **argv);
int dt_cmd_compare(int argc, char **argv);
int dt_cmd_sweep(int argc, char **argv);
int dt_cmd_campbell(int argc, char **argv);

/* Shared helpers (cli/common.c) */
#include "../core/dt_error.h"
/* Print err as "file:line:column: message" on stderr; return its exit status. */
int dt_cli_report(const dtError *err);
/* Parse a double option value; 0 ok, 2 bad (message printed). */
int dt_cli_double(const char *cmd, const char *opt, const char *s, double *out);
/* 1 (message and usage printed) when argv[i] is one of the options in
 * valued (NULL-terminated) and no value follows it; else 0. */
int dt_cli_missing_value(const char *cmd, const char *usage, const char *const *valued, int argc, char **argv,
                         int i);
/* Write text to path as dt_out_write_text does, without a message.  0 or -1. */
int dt_cli_write_text(const char *path, const char *text);

/* Directories that table files may come from besides the model file's own
 * tree: every `--data-path DIR` (repeatable), then DTSIM_DATA_PATH
 * (colon-separated).  No allocation: nothing to free. */
#define DT_CLI_MAX_DATA 64
typedef struct dtCliDataPath {
  const char *dir[DT_CLI_MAX_DATA]; /* n entries, into argv or env */
  int n;
  int env_done;
  char env[8192]; /* copy of DTSIM_DATA_PATH, split at ':' */
} dtCliDataPath;
/* 1 if argv[*i] is `--data-path DIR` or `--data-path=DIR` (then *i moves past
 * it and *status is 0, or 2 with a message on a missing value or too many),
 * else 0. */
int dt_cli_data_path_opt(dtCliDataPath *p, const char *cmd, int argc, char **argv, int *i, int *status);
/* Add the DTSIM_DATA_PATH entries (once; empty entries skipped).  0, or 2
 * with a message. */
int dt_cli_data_path_env(dtCliDataPath *p, const char *cmd);

/* Output files (cli/output.c): every -o / --json / CSV output goes through
 * these.  A regular file or a new name is written to a temporary file beside
 * it and renamed by dt_out_commit (never half a file); a symlink is resolved
 * and its target written that way; a device, FIFO or other special file is
 * written directly, never replaced.  Each failure prints
 * "dtsim CMD: cannot write 'PATH': reason" (CMD NULL: silent) and is exit
 * status 4.  SIGINT / SIGTERM are held while a temporary file exists. */
typedef struct dtOut dtOut;
/* Can path be written (its directory takes a new file; not a directory)?
 * For the check before long work.  0 or 4. */
int dt_out_check(const char *cmd, const char *path);
/* Open path (NULL: standard output) for writing through dt_out_file.  NULL
 * (message printed) when it cannot be written: the temporary file is made
 * here, so an unwritable path is found at once. */
dtOut *dt_out_open(const char *cmd, const char *path);
/* For a library function that writes by path: write to dt_out_path(o), then
 * dt_out_commit moves it into place (a special file: copies it in). */
dtOut *dt_out_open_staged(const char *cmd, const char *path);
FILE *dt_out_file(const dtOut *o);
const char *dt_out_path(const dtOut *o);
/* 1 for standard output and special files: what is written is seen at once
 * (no rename, no separate .incomplete file). */
int dt_out_direct(const dtOut *o);
/* Let SIGINT / SIGTERM through again (a caller with its own handlers). */
void dt_out_release_signals(dtOut *o);
/* Finish: flush and close (checked), rename or copy into place.  Frees o.
 * 0 or 4 (message printed). */
int dt_out_commit(dtOut *o);
/* Give up: close, remove the temporary file.  Frees o. */
void dt_out_discard(dtOut *o);
/* Keep what was written although it is not complete: a file as
 * NAME.incomplete.EXT beside its target, "# BANNER" first, then what was
 * written (*kept: its name, caller frees); standard output or a special file
 * gets "# BANNER" as its last line (*kept NULL).  The temporary file is
 * removed.  Frees o.  0 or 4. */
int dt_out_keep_incomplete(dtOut *o, const char *banner, char **kept);
/* Write the whole of text to path (dt_out_open, then commit).  0 or 4. */
int dt_out_write_text(const char *cmd, const char *path, const char *text);
/* End of the process: flush and close standard output, checked.  Returns
 * status, or 4 ("dtsim CMD: cannot write to standard output: reason") when
 * it was 0 and writing failed. */
int dt_cli_close_stdout(const char *cmd, int status);

#endif
