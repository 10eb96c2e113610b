/* dtsim: the CLI subcommands.  Each takes the arguments after "dtsim"
 * (argv[0] is the subcommand name) and returns the process exit status. */
#ifndef DT_COMMANDS_H
#define DT_COMMANDS_H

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
/* Write text to path through a temporary file and a rename (no partial file).
 * 0 or -1. */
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

#endif
