/* dtsim check: the model's design checks (or a checks file's) on every load
 * case they name, as a table, JSON and JUnit XML for CI servers. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../analysis/dt_check.h"
#include "commands.h"

enum { O_CHECKS, O_JUNIT, O_JSON, O_JOBS, O_SET, O_DATAPATH, O_N };

static const dtArgOpt check_opts[O_N] = {
    [O_CHECKS] = {"checks", 0, DT_ARG_STRING, "FILE", NULL,
                  "read the load_cases: and checks: sections from FILE instead of the model file"},
    [O_JUNIT] = {"junit", 0, DT_ARG_STRING, "OUT.xml", NULL,
                 "JUnit XML report: one testcase per check and load case, value, limit and margin in the "
                 "failure message, the time of each"},
    [O_JSON] = {"json", 0, DT_ARG_STRING, "OUT.json", NULL, "every result as JSON"},
    [O_JOBS] = {"jobs", 'j', DT_ARG_INT, "N", NULL,
                "simulate up to N load cases at once (default 1); results do not depend on it", .lo = 1,
                .hi = 64},
    [O_SET] = {"set", 0, DT_ARG_LIST, "PATH=VALUE", NULL,
               "override a model parameter in every load case (as for run)"},
    [O_DATAPATH] = DT_CLI_DATA_PATH_OPT,
};

const dtArgSpec dt_check_spec = {
    "check",
    "MODEL.yaml",
    "design checks (signal limits, contact, rattle, modal margin, fatigue, assumptions): pass or fail",
    "Evaluates every check of the model's checks: section (or of --checks FILE) on every load case it names; "
    "each load case and variant is simulated once, whatever the number of checks that read it. Prints one "
    "line per check and load case: value, limit, margin and verdict. Exit status 0 when every check passes, "
    "1 when one fails, 2 on invalid input (a check naming an unknown signal or element is reported at its "
    "file:line:column before anything is simulated), 3 when a simulation or analysis a check needs fails "
    "(that check is reported as an error, the others still run), 4 when an output cannot be written.",
    check_opts,
    O_N};

/* A library writer onto a staged output, then committed.  0 or the exit status. */
static int write_out(const char *path, int (*fn)(const dtChecks *, const char *, dtError *),
                     const dtChecks *c) {
  dtError err;
  dt_error_clear(&err);
  dtOut *o = dt_out_open_staged("check", path);
  if (!o) return 4;
  if (fn(c, dt_out_path(o), &err)) {
    dt_out_discard(o);
    return dt_cli_report(&err);
  }
  return dt_out_commit(o);
}

int dt_cmd_check(int argc, char **argv) {
  dtArgs a;
  dtChecks c;
  memset(&c, 0, sizeof c);
  int status = dt_args_parse(&dt_check_spec, argc, argv, &a);
  if (status) goto done;
  const char *junit = a.v[O_JUNIT].str, *json = a.v[O_JSON].str;
  if ((junit && dt_out_check("check", junit)) || (json && dt_out_check("check", json))) {
    status = 4;
    goto done;
  }
  dtError err;
  dt_error_clear(&err);
  dtCliDataPath dp;
  if ((status = dt_cli_data_paths(&dp, "check", a.v[O_DATAPATH].items, a.v[O_DATAPATH].nitems))) goto done;
  if (dt_checks_load_paths(a.pos, a.v[O_CHECKS].str, a.v[O_SET].items, a.v[O_SET].nitems, dp.dir, dp.n, &c,
                           &err) ||
      dt_checks_run(&c, a.v[O_JOBS].set ? a.v[O_JOBS].i : 1, &err)) {
    status = dt_cli_report(&err);
    goto done;
  }
  dt_checks_print(&c, stdout);
  fflush(stdout);
  int pass, fail, error;
  dt_checks_count(&c, &pass, &fail, &error);
  if (junit && (status = write_out(junit, dt_checks_write_junit, &c))) goto done;
  if (json && (status = write_out(json, dt_checks_write_json, &c))) goto done;
  status = error ? 3 : fail ? 1 : 0;
done:
  dt_checks_free(&c);
  dt_args_free(&a);
  return status == DT_ARGS_HELP ? 0 : status;
}
