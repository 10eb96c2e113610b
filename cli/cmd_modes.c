/* dtsim modes: being built (placeholder until its implementation lands). */
#include <stdio.h>

#include "commands.h"

int dt_cmd_modes(int argc, char **argv) {
  (void)argc;
  (void)argv;
  fprintf(stderr, "dtsim modes: not built yet\n");
  return 2;
}
