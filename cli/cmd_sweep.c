/* dtsim sweep: being built (placeholder until its implementation lands). */
#include <stdio.h>

#include "commands.h"

int dt_cmd_sweep(int argc, char **argv) {
  (void)argc;
  (void)argv;
  fprintf(stderr, "dtsim sweep: not built yet\n");
  return 2;
}
