/* dtsim campbell: being built (placeholder until its implementation lands). */
#include <stdio.h>

#include "commands.h"

int dt_cmd_campbell(int argc, char **argv) {
  (void)argc;
  (void)argv;
  fprintf(stderr, "dtsim campbell: not built yet\n");
  return 2;
}
