/* dtsim: the CLI subcommands.  Each takes the arguments after "dtsim"
 * (argv[0] is the subcommand name) and returns the process exit status;
 * each declares its options in a table (dtArgSpec, cli/args.h) from which
 * its --help and the overview of `dtsim --help` are printed. */
#ifndef DT_COMMANDS_H
#define DT_COMMANDS_H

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

#endif
