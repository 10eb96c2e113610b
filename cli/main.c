/* dtsim: command-line front end, a thin layer over libdtsim. */
#include <stdio.h>
#include <string.h>

#include "commands.h"

static const char usage[] =
    "usage: dtsim COMMAND [ARGS]\n"
    "  run MODEL.yaml [-o OUT.csv] [--set PATH=VALUE]... [--stats] [--quiet]\n"
    "                 [--rtol X] [--atol X] [--t-end X] [--max-wall S] [--max-output SIZE] [--dense]\n"
    "      simulate; writes time,<sensor>,... at dt_out (stdout without -o)\n"
    "  fit MODEL.yaml --data REC.csv --free PATH[,PATH...] [--bounds PATH=LO:HI,...]\n"
    "                 [-o FITTED.yaml] [--json OUT.json] [--set PATH=VALUE]...\n"
    "      weighted least-squares fit of parameters to a recording; writes the fitted model\n"
    "  diagnose MODEL.yaml --data REC.csv [--validate REC2.csv] [--json OUT.json] [--report DIR]\n"
    "      locate the model/recording mismatch, fit and rank hypotheses, write the augmented model\n"
    "  modes MODEL.yaml [--load-scale S | --load-sweep A:B:STEP] [--json OUT] [--plot DIR]\n"
    "      operating point under the mean loads, natural frequencies, damping, mode shapes\n"
    "  compare MODEL.yaml [--splines rigid,linear,approximate,exact] [--json OUT] [--plot DIR]\n"
    "                 [--steady-from T] [--shift-tol PCT] [--torque-tol PCT] [--band HZ]\n"
    "      the same model with every spline under each assumption, side by side\n"
    "  sweep MODEL.yaml --excite INERTIA --freq F0:F1 --points N [--amp A] [--up-down] [--log]\n"
    "                 [--harmonics H] [--threads T] [--tol X] [-o OUT.csv] [--json OUT] [--plot DIR]\n"
    "      stepped-sine forced response at periodic steady state\n"
    "  campbell MODEL.yaml --orders 1,2,20 --rpm R0:R1 [--shaft INERTIA] [--load-scale S]\n"
    "                 [--mesh-orders yes|no] [--json OUT] [--plot DIR]\n"
    "      natural frequencies against excitation orders: interference points\n"
    "  g --teeth N --alpha A --from X0 --to X1 --step DX [--values a1,..] [--plot F.png]\n"
    "      print x,G_exact,G_approx of the spline displacement function\n"
    "  --version | --help\n"
    "exit status: 0 ok, 2 invalid input, 3 solver failure, 4 cannot write output\n";

static int dispatch(int argc, char **argv) {
  if (argc < 2 || strcmp(argv[1], "--help") == 0 || strcmp(argv[1], "-h") == 0 ||
      strcmp(argv[1], "help") == 0) {
    fputs(usage, argc < 2 ? stderr : stdout);
    return argc < 2 ? 2 : 0;
  }
  if (strcmp(argv[1], "--version") == 0) {
    puts("dtsim 0.1.0");
    return 0;
  }
  if (strcmp(argv[1], "run") == 0) return dt_cmd_run(argc - 1, argv + 1);
  if (strcmp(argv[1], "fit") == 0) return dt_cmd_fit(argc - 1, argv + 1);
  if (strcmp(argv[1], "diagnose") == 0) return dt_cmd_diagnose(argc - 1, argv + 1);
  if (strcmp(argv[1], "g") == 0) return dt_cmd_g(argc - 1, argv + 1);
  if (strcmp(argv[1], "modes") == 0) return dt_cmd_modes(argc - 1, argv + 1);
  if (strcmp(argv[1], "compare") == 0) return dt_cmd_compare(argc - 1, argv + 1);
  if (strcmp(argv[1], "sweep") == 0) return dt_cmd_sweep(argc - 1, argv + 1);
  if (strcmp(argv[1], "campbell") == 0) return dt_cmd_campbell(argc - 1, argv + 1);
  fprintf(stderr, "dtsim: unknown command '%s'\n%s", argv[1], usage);
  return 2;
}

/* Results go to standard output: a write error there (a full disk) is exit
 * status 4, also when it shows only at the final flush. */
int main(int argc, char **argv) {
  int status = dispatch(argc, argv);
  return dt_cli_close_stdout(argc > 1 && argv[1][0] != '-' ? argv[1] : NULL, status);
}
