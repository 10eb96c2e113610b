/* dtsim compare: being built (placeholder until its implementation lands). */
#include <stdio.h>

#include "commands.h"

int dt_cmd_compare(int argc, char **argv) {
  (void)argc;
  (void)argv;
  fprintf(stderr, "dtsim compare: not built yet\n");
  return 2;
}
