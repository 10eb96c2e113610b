/* dtsim: the CLI subcommands.  Each takes the arguments after "dtsim"
 * (argv[0] is the subcommand name) and returns the process exit status;
 * each declares its options in a table (dtArgSpec, cli/args.h) from which
 * its --help and the overview of `dtsim --help` are printed. */
#ifndef DT_COMMANDS_H
#define DT_COMMANDS_H

#include <stdio.h>

#include "../core/dt_error.h"
#include "../core/dt_model.h"
#include "args.h"

int dt_cmd_g(int argc, char **argv);
int dt_cmd_run(int argc, char **argv);
int dt_cmd_fit(int argc, char **argv);
int dt_cmd_diagnose(int argc, char **argv);
int dt_cmd_modes(int argc, char **argv);
int dt_cmd_compare(int argc, char **argv);
int dt_cmd_sweep(int argc, char **argv);
int dt_cmd_campbell(int argc, char **argv);

/* The option tables (const: no state). */
extern const dtArgSpec dt_g_spec, dt_run_spec, dt_fit_spec, dt_diagnose_spec, dt_modes_spec, dt_compare_spec,
    dt_sweep_spec, dt_campbell_spec;

/* Shared helpers (cli/common.c) */
/* Print err as "file:line:column: message" on stderr; return its exit status. */
int dt_cli_report(const dtError *err);
/* Message for an option naming an inertia m does not have (`name`): the
 * closest name, a hint when it names an element, the list.  Returns 2. */
int dt_cli_no_inertia(const char *cmd, const char *opt, const dtModel *m, const char *name);

/* Directories that table files may come from besides the model file's own
 * tree: every `--data-path DIR` (repeatable), then DTSIM_DATA_PATH
 * (colon-separated).  No allocation: nothing to free. */
#define DT_CLI_MAX_DATA 64
typedef struct dtCliDataPath {
  const char *dir[DT_CLI_MAX_DATA]; /* n entries, into argv or env */
  int n;
  char env[8192]; /* copy of DTSIM_DATA_PATH, split at ':' */
} dtCliDataPath;
/* Fill p with the nitems values of --data-path, then the DTSIM_DATA_PATH
 * entries (empty ones skipped).  0, or 2 with a message (too many, or
 * DTSIM_DATA_PATH too long). */
int dt_cli_data_paths(dtCliDataPath *p, const char *cmd, const char *const *items, int nitems);
/* The --data-path row of every command that loads a model. */
#define DT_CLI_DATA_PATH_OPT                                                                  \
  {"data-path", 0, DT_ARG_LIST, "DIR", NULL,                                                  \
   "also allow table files from DIR and below (DTSIM_DATA_PATH, colon-separated, adds more); " \
   "by default tables must be inside the model file's directory tree"}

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
