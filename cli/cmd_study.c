/* placeholder */
#include "commands.h"
static const dtArgOpt study_opts[1] = {{"jobs", 'j', DT_ARG_INT, "N", NULL, "threads", .lo = 1}};
const dtArgSpec dt_study_spec = {"study", "MODEL.yaml", "tolerance studies", NULL, study_opts, 1};
int dt_cmd_study(int argc, char **argv) { (void)argc; (void)argv; return 2; }
