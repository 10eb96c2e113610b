/* dtsim benchmark: a minimal hand-written CVODE (BDF, Newton) + SUNLinSol_KLU
 * reference integrating the shaft-only benchmark chain, to measure the
 * overhead of dtsim's generic model machinery against the bare solver.
 *
 * Chain (same parameters as `gen_chain.py N --shaft-only`):
 *   N inertias n1..nN, J = 2e-3 kg m^2;
 *   link i (n_i -> n_{i+1}): shaft k = 1e5 N m/rad, c = 1 N m s/rad,
 *     phi = theta_i - theta_{i+1}, T = k phi + c dphi/dt, +T on n_{i+1}, -T on n_i;
 *   load on n1: 100 + 50 cos(2 pi 50 t) N m;
 *   drag damper nN -> ground, c = 2: -c w_N on n_N;
 *   from rest; t_end 0.2 s; rtol 1e-6, atol 1e-9; output every dt_out = 1e-4 s.
 * State interleaved y = (theta_1, w_1, ..., theta_N, w_N), as in dtsim.
 * Analytic CSR Jacobian; every diagonal entry is in the pattern (explicit
 * zeros for the theta rows) so that CVODE's I - gamma J needs no reallocation.
 *
 * Usage: ref_cvode_klu N [OUT.csv]
 *   prints N=.. steps=.. wall_s=.. ns_per_step_per_inertia=.. final_w1=.. final_wN=..
 *   (followed by rhs_evals=.. jac_evals=.. lin_setups=.. nonlin_iters=..);
 *   OUT.csv, if given, receives time,n1_speed,nN_speed at every dt_out.
 * wall_s covers the solver set-up and the integration (including the
 * interpolated output of the whole y at every dt_out), not process start-up. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <math.h>
#include <time.h>

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sunmatrix/sunmatrix_sparse.h>
#include <sunlinsol/sunlinsol_klu.h>

#define J_IN   2.0e-3
#define K_SH   1.0e5
#define C_SH   1.0
#define C_DRAG 2.0
#define T_MEAN 100.0
#define T_AMP  50.0
#define T_FREQ 50.0
#define T_END  0.2
#define DT_OUT 1.0e-4
#define RTOL   1.0e-6
#define ATOL   1.0e-9

typedef struct {
  sunindextype n; /* inertias */
} Chain;

static double now_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int rhs(sunrealtype t, N_Vector yv, N_Vector ydotv, void *user) {
  const Chain *ch = (const Chain *)user;
  const sunindextype n = ch->n;
  const sunrealtype *y = N_VGetArrayPointer(yv);
  sunrealtype *yd = N_VGetArrayPointer(ydotv);
  const double inv_j = 1.0 / J_IN;
  const double pi = 3.14159265358979323846;
  for (sunindextype i = 0; i < n; i++) {
    yd[2 * i] = y[2 * i + 1];
    yd[2 * i + 1] = 0.0;
  }
  yd[1] += T_MEAN + T_AMP * cos(2.0 * pi * T_FREQ * t);
  for (sunindextype i = 0; i + 1 < n; i++) {
    double phi = y[2 * i] - y[2 * i + 2];
    double dphi = y[2 * i + 1] - y[2 * i + 3];
    double tq = K_SH * phi + C_SH * dphi;
    yd[2 * i + 1] -= tq;
    yd[2 * i + 3] += tq;
  }
  yd[2 * n - 1] -= C_DRAG * y[2 * n - 1];
  for (sunindextype i = 0; i < n; i++) yd[2 * i + 1] *= inv_j;
  return 0;
}

/* Number of nonzeros of the pattern. Row 2i (theta_i): (2i, 2i) explicit zero
 * and (2i, 2i+1) = 1.  Row 2i+1 (w_i): theta/w of neighbours i-1, i, i+1. */
static sunindextype jac_nnz(sunindextype n) { return n == 1 ? 4 : 8 * n - 4; }

static int jac(sunrealtype t, N_Vector y, N_Vector fy, SUNMatrix A, void *user, N_Vector t1, N_Vector t2,
               N_Vector t3) {
  (void)t;
  (void)y;
  (void)fy;
  (void)t1;
  (void)t2;
  (void)t3;
  const Chain *ch = (const Chain *)user;
  const sunindextype n = ch->n;
  sunindextype *rp = SUNSparseMatrix_IndexPointers(A);
  sunindextype *ci = SUNSparseMatrix_IndexValues(A);
  sunrealtype *v = SUNSparseMatrix_Data(A);
  if (SUNSparseMatrix_NNZ(A) < jac_nnz(n)) return -1;
  const double kj = K_SH / J_IN, cj = C_SH / J_IN;
  sunindextype p = 0;
  for (sunindextype i = 0; i < n; i++) {
    /* theta_i row */
    rp[2 * i] = p;
    ci[p] = 2 * i;
    v[p++] = 0.0;
    ci[p] = 2 * i + 1;
    v[p++] = 1.0;
    /* w_i row */
    rp[2 * i + 1] = p;
    int left = i > 0, right = i + 1 < n;
    double kd = (double)(left + right) * kj;
    double cd = (double)(left + right) * cj + (right ? 0.0 : C_DRAG / J_IN);
    if (left) {
      ci[p] = 2 * i - 2;
      v[p++] = kj;
      ci[p] = 2 * i - 1;
      v[p++] = cj;
    }
    ci[p] = 2 * i;
    v[p++] = -kd;
    ci[p] = 2 * i + 1;
    v[p++] = -cd;
    if (right) {
      ci[p] = 2 * i + 2;
      v[p++] = kj;
      ci[p] = 2 * i + 3;
      v[p++] = cj;
    }
  }
  rp[2 * n] = p;
  return 0;
}

static int check_flag(int flag, const char *what) {
  if (flag < 0) {
    fprintf(stderr, "ref_cvode_klu: %s failed with flag %d\n", what, flag);
    return 1;
  }
  return 0;
}

int main(int argc, char **argv) {
  if (argc < 2 || argc > 3) {
    fprintf(stderr, "usage: %s N [OUT.csv]\n", argv[0]);
    return 2;
  }
  char *end = NULL;
  long nl = strtol(argv[1], &end, 10);
  if (end == argv[1] || *end != '\0' || nl < 1 || nl > 100000000L) {
    fprintf(stderr, "ref_cvode_klu: N must be a positive integer, got '%s'\n", argv[1]);
    return 2;
  }
  Chain ch = {(sunindextype)nl};
  const sunindextype n = ch.n, neq = 2 * n;
  const long nout = lround(T_END / DT_OUT);

  FILE *csv = NULL;
  if (argc == 3) {
    csv = fopen(argv[2], "w");
    if (!csv) {
      fprintf(stderr, "ref_cvode_klu: cannot open '%s' for writing\n", argv[2]);
      return 1;
    }
    fprintf(csv, "time,n1_speed,n%ld_speed\n", nl);
  }

  int rc = 1;
  SUNContext ctx = NULL;
  N_Vector y = NULL, yout = NULL;
  SUNMatrix A = NULL;
  SUNLinearSolver LS = NULL;
  void *mem = NULL;
  long nst = 0, nfe = 0, nje = 0, nsetups = 0, nni = 0;
  double wall = 0.0, w1 = 0.0, wn = 0.0;

  if (SUNContext_Create(NULL, &ctx) != 0) {
    fprintf(stderr, "ref_cvode_klu: SUNContext_Create failed\n");
    goto done;
  }
  double t0 = now_s();
  y = N_VNew_Serial(neq, ctx);
  yout = N_VNew_Serial(neq, ctx);
  if (!y || !yout) {
    fprintf(stderr, "ref_cvode_klu: out of memory\n");
    goto done;
  }
  N_VConst(0.0, y);
  N_VConst(0.0, yout);

  mem = CVodeCreate(CV_BDF, ctx);
  if (!mem) {
    fprintf(stderr, "ref_cvode_klu: CVodeCreate failed\n");
    goto done;
  }
  if (check_flag(CVodeInit(mem, rhs, 0.0, y), "CVodeInit")) goto done;
  if (check_flag(CVodeSetUserData(mem, &ch), "CVodeSetUserData")) goto done;
  if (check_flag(CVodeSStolerances(mem, RTOL, ATOL), "CVodeSStolerances")) goto done;
  if (check_flag(CVodeSetMaxNumSteps(mem, 100000000L), "CVodeSetMaxNumSteps")) goto done;
  if (check_flag(CVodeSetStopTime(mem, T_END), "CVodeSetStopTime")) goto done;

  A = SUNSparseMatrix(neq, neq, jac_nnz(n), CSR_MAT, ctx);
  if (!A) {
    fprintf(stderr, "ref_cvode_klu: SUNSparseMatrix failed\n");
    goto done;
  }
  LS = SUNLinSol_KLU(y, A, ctx);
  if (!LS) {
    fprintf(stderr, "ref_cvode_klu: SUNLinSol_KLU failed\n");
    goto done;
  }
  if (check_flag(CVodeSetLinearSolver(mem, LS, A), "CVodeSetLinearSolver")) goto done;
  if (check_flag(CVodeSetJacFn(mem, jac), "CVodeSetJacFn")) goto done;

  /* One step at a time; interpolate the whole y at each output time passed. */
  {
    sunrealtype t = 0.0;
    long k = 0; /* next output index: time k*DT_OUT */
    const sunrealtype *yo = N_VGetArrayPointer(yout);
    if (csv) fprintf(csv, "%.10g,%.10g,%.10g\n", 0.0, 0.0, 0.0);
    k = 1;
    while (k <= nout) {
      int flag = CVode(mem, T_END, y, &t, CV_ONE_STEP);
      if (check_flag(flag, "CVode")) goto done;
      while (k <= nout) {
        double tk = (k == nout) ? T_END : (double)k * DT_OUT;
        if (tk > t * (1.0 + 1e-14) && flag != CV_TSTOP_RETURN) break;
        if (tk > t) tk = t;
        if (check_flag(CVodeGetDky(mem, tk, 0, yout), "CVodeGetDky")) goto done;
        if (csv) fprintf(csv, "%.10g,%.10g,%.10g\n", tk, yo[1], yo[2 * n - 1]);
        k++;
      }
      if (flag == CV_TSTOP_RETURN) break;
    }
    const sunrealtype *ya = N_VGetArrayPointer(y);
    w1 = ya[1];
    wn = ya[2 * n - 1];
  }
  wall = now_s() - t0;

  CVodeGetNumSteps(mem, &nst);
  CVodeGetNumRhsEvals(mem, &nfe);
  CVodeGetNumJacEvals(mem, &nje);
  CVodeGetNumLinSolvSetups(mem, &nsetups);
  CVodeGetNumNonlinSolvIters(mem, &nni);

  printf(
      "N=%ld steps=%ld wall_s=%.6f ns_per_step_per_inertia=%.3f final_w1=%.10g "
      "final_wN=%.10g rhs_evals=%ld jac_evals=%ld lin_setups=%ld nonlin_iters=%ld\n",
      nl, nst, wall, nst > 0 ? 1e9 * wall / ((double)nst * (double)nl) : 0.0, w1, wn, nfe, nje, nsetups, nni);
  rc = 0;

done:
  if (csv && fclose(csv) != 0) {
    fprintf(stderr, "ref_cvode_klu: error writing '%s'\n", argv[2]);
    rc = 1;
  }
  CVodeFree(&mem);
  SUNLinSolFree(LS);
  SUNMatDestroy(A);
  N_VDestroy(y);
  N_VDestroy(yout);
  SUNContext_Free(&ctx);
  return rc;
}
