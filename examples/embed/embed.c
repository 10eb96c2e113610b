/* examples/embed: libdtsim from a C program.
 *
 * Solves the spin-up of one inertia J driven by a constant torque T against
 * a viscous drag c to ground (embed.yaml):
 *
 *     J dw/dt = T - c w,   w(0) = 0   =>   w(t) = (T/c) (1 - exp(-c t / J))
 *
 * It loads the model, sets the parameter motor.J = 0.03 kg.m2 through a
 * parameter handle (models/dt_param.h), simulates to
 * t_end = 1 s with CVODE + KLU, reads the sensor motor_speed at every output
 * time and prints its last value beside the closed form (T = 1.2 N.m,
 * c = 0.06 N.m.s/rad: w(1 s) = 20 (1 - e^-2) = 17.2933 rad/s).
 *
 *   embed [MODEL.yaml]      (default: embed.yaml in the working directory)
 *
 * Build: `make` (pkg-config) or `cmake -S . -B build` (find_package(dtsim)),
 * against an installed libdtsim.  Exit status 0, or 1 with the library's
 * message ("file:line:column: ...") on standard error. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include <dtsim/dtsim.h>

int main(int argc, char **argv) {
  const char *path = argc > 1 ? argv[1] : "embed.yaml";
  dtError err;
  dtParam J;
  dtSimOptions opt = {0}; /* zero: the model's own settings */
  dtResult res = {0};
  dtData *d = NULL;
  int status = 1;
  dt_error_clear(&err);
  dtModel *m = dt_model_load(path, NULL, 0, &err);
  /* a parameter handle: found once, set in SI, checked as the loader checks
   * the file (a wrong path gets a "did you mean"); no YAML, no recompile */
  if (!m || dt_param_find(m, "motor.J", &J, &err) || dt_param_set(m, &J, 0.03, &err)) goto fail;
  d = dt_data_new(m, &err); /* after the change: a dtData belongs to the model as it was */
  if (!d || dt_simulate(m, d, &opt, &res, &err)) goto fail;
  /* rows: time, then one column per sensor in the order of the model file */
  int col = -1;
  for (int s = 0; s < m->nsensor; s++)
    if (strcmp(m->sensor[s].name, "motor_speed") == 0) col = 1 + s;
  if (col < 0 || res.nrow < 1) {
    dt_error_set(&err, DT_ERR_INPUT, path, 0, 0, NULL, "no motor_speed sensor output");
    goto fail;
  }
  const double *last = res.v + (size_t)(res.nrow - 1) * (size_t)res.ncol;
  double j = dt_param_get(m, &J), t = last[0];
  double exact = 1.2 / 0.06 * (1 - exp(-0.06 * t / j));
  printf("libdtsim %s (headers %s)\n", dt_version(), DTSIM_VERSION);
  printf("motor.J = %.6g kg.m2: %ld rows, motor_speed(%.6g s) = %.10g rad/s, closed form %.10g rad/s\n", j,
         res.nrow, t, last[col], exact);
  status = 0;
fail:
  if (status) {
    char buf[2048];
    fprintf(stderr, "embed: %s\n", dt_error_format(&err, buf, sizeof buf));
  }
  dt_result_free(&res);
  dt_data_free(d);
  dt_model_free(m);
  return status;
}
