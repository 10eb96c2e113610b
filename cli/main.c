/* dtsim: command-line front end, a thin layer over libdtsim.  The overview
 * below is printed from the commands' option tables (cli/args.h). */
#include <stdio.h>
#include <string.h>

#include "commands.h"
#include "dtsim/version.h"

typedef struct Command {
  const dtArgSpec *spec;
  int (*run)(int argc, char **argv);
} Command;

static const Command commands[] = {
    {&dt_run_spec, dt_cmd_run},           {&dt_fit_spec, dt_cmd_fit},
    {&dt_diagnose_spec, dt_cmd_diagnose}, {&dt_modes_spec, dt_cmd_modes},
    {&dt_compare_spec, dt_cmd_compare},   {&dt_sweep_spec, dt_cmd_sweep},
    {&dt_campbell_spec, dt_cmd_campbell}, {&dt_check_spec, dt_cmd_check},
    {&dt_study_spec, dt_cmd_study},       {&dt_g_spec, dt_cmd_g},
};
#define NCMD ((int)(sizeof commands / sizeof commands[0]))

static void usage(FILE *f) {
  fputs("usage: dtsim COMMAND [ARGS]\n", f);
  for (int i = 0; i < NCMD; i++) dt_args_overview(commands[i].spec, f);
  fputs(
      "  --version | --help\n"
      "'dtsim COMMAND --help' (or 'dtsim help COMMAND') describes every option of COMMAND.\n"
      "exit status: 0 ok, 1 a check failed (check), 2 invalid input, 3 solver failure, 4 cannot write output\n",
      f);
}

static const Command *find(const char *name) {
  for (int i = 0; i < NCMD; i++)
    if (strcmp(name, commands[i].spec->cmd) == 0) return &commands[i];
  return NULL;
}

static int dispatch(int argc, char **argv) {
  if (argc < 2) {
    usage(stderr);
    return 2;
  }
  const char *a = argv[1];
  if (strcmp(a, "help") == 0 && argc == 3) {
    const Command *c = find(argv[2]);
    if (c)
      dt_args_help(c->spec, stdout);
    else
      fprintf(stderr, "dtsim: unknown command '%s'\n", argv[2]);
    return c ? 0 : 2;
  }
  if (strcmp(a, "--help") == 0 || strcmp(a, "-h") == 0 || strcmp(a, "help") == 0) {
    usage(stdout);
    return 0;
  }
  if (strcmp(a, "--version") == 0) {
    printf("dtsim %s\n", DTSIM_VERSION);
    return 0;
  }
  const Command *c = find(a);
  if (c) return c->run(argc - 1, argv + 1);
  fprintf(stderr, "dtsim: unknown command '%s'\n", a);
  usage(stderr);
  return 2;
}

/* Results go to standard output: a write error there (a full disk) is exit
 * status 4, also when it shows only at the final flush. */
int main(int argc, char **argv) {
  int status = dispatch(argc, argv);
  return dt_cli_close_stdout(argc > 1 && argv[1][0] != '-' ? argv[1] : NULL, status);
}
