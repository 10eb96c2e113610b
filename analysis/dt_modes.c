/* dtsim: modes of the model linearised at an operating point (see
 * dt_linear.h): K, C, M from the element tangents, dense dsygv (massless
 * coordinates condensed) with the damped problem in state space (the banded
 * path is in dt_modes_band.c); shapes at the inertias and strain-energy
 * shares. */
#include <lapacke.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dt_lin_internal.h"
#include "dt_linear.h"

void dt_modes_free(dtModes *md) {
  if (!md) return;
  free(md->freq_hz);
  free(md->rigid);
  free(md->zeta);
  free(md->dfreq_hz);
  free(md->shape);
  free(md->energy);
  free(md->govern);
  free(md->K);
  free(md->C);
  free(md->M);
  free(md->T);
  free(md->number);
  memset(md, 0, sizeof *md);
}

const char *dt_modes_fd_text(const dtModes *md, int k, char *buf, size_t n) {
  if (k < 0 || k >= md->nmodes || md->rigid[k] || !isfinite(md->zeta[k]))
    snprintf(buf, n, "-");
  else if (md->zeta[k] >= 1 || !isfinite(md->dfreq_hz[k]))
    snprintf(buf, n, "overdamped");
  else
    snprintf(buf, n, "%.6g", md->dfreq_hz[k]);
  return buf;
}

const char *dt_zeta_text(double zeta, char *buf, size_t n) {
  if (isfinite(zeta))
    snprintf(buf, n, "%.4g", zeta);
  else
    snprintf(buf, n, "-");
  return buf;
}

static int oom(dtError *err) { return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory"); }

/* Damped problem in state space: eigenvalues of [0 I; -M^-1 K, -M^-1 C]. */
static int damped_ss(int n, const double *K, const double *C, const double *M, double *wr, double *wi) {
  int N2 = 2 * n;
  double *A = calloc((size_t)N2 * N2, sizeof *A), *Mf = malloc((size_t)n * n * sizeof *Mf);
  double *X = malloc((size_t)n * 2 * n * sizeof *X);
  lapack_int *ipiv = malloc((size_t)n * sizeof *ipiv);
  if (!A || !Mf || !X || !ipiv) {
    free(A);
    free(Mf);
    free(X);
    free(ipiv);
    return -1;
  }
  memcpy(Mf, M, (size_t)n * n * sizeof *Mf);
  for (int i = 0; i < n; i++)
    for (int j = 0; j < n; j++) {
      X[i * 2 * n + j] = K[i * n + j];
      X[i * 2 * n + n + j] = C[i * n + j];
    }
  int info = LAPACKE_dgesv(LAPACK_ROW_MAJOR, n, 2 * n, Mf, n, ipiv, X, 2 * n);
  if (info == 0) {
    for (int i = 0; i < n; i++) A[(size_t)i * N2 + n + i] = 1.0;
    for (int i = 0; i < n; i++)
      for (int j = 0; j < 2 * n; j++) A[(size_t)(n + i) * N2 + j] = -X[i * 2 * n + j];
    info = LAPACKE_dgeev(LAPACK_ROW_MAJOR, 'N', 'N', N2, A, N2, wr, wi, NULL, 1, NULL, 1);
  }
  free(A);
  free(Mf);
  free(X);
  free(ipiv);
  return info == 0 ? 0 : -1;
}

/* ---- dense path ---- */

/* Dense reduced matrices of the dense path: K, C, M (n x n), the massless
 * coordinates condensed statically (x_z = -K_zz^-1 K_zm x_m) into Tg
 * (n x nm) and Kr, Mr, Cr = Tg' (K, M, C) Tg (nm x nm). */
typedef struct Dense {
  double *K, *C, *M, *Tg, *Kr, *Mr, *Cr, *Kw;
  int nm, nz;
} Dense;

static void dense_free(Dense *D) {
  free(D->K);
  free(D->C);
  free(D->M);
  free(D->Tg);
  free(D->Kr);
  free(D->Mr);
  free(D->Cr);
  free(D->Kw);
}

/* K, C, M from the triplets (symmetric parts: a mesh's tangent is symmetric
 * once averaged; guard round-off), copied into md with the inertia map T. */
static int dense_fill(dtModesWork *W, Dense *D) {
  int n = W->n, N = W->m->ninertia;
  dtModes *md = W->md;
  size_t nn = (size_t)n * n + 1;
  D->K = calloc(nn, sizeof *D->K);
  D->C = calloc(nn, sizeof *D->C);
  D->M = calloc(nn, sizeof *D->M);
  md->K = malloc(nn * sizeof *md->K);
  md->C = malloc(nn * sizeof *md->C);
  md->M = malloc(nn * sizeof *md->M);
  md->T = calloc((size_t)N * n + 1, sizeof *md->T);
  if (!D->K || !D->C || !D->M || !md->K || !md->C || !md->M || !md->T) return -1;
  for (int k = 0; k < W->tk.n; k++) D->K[(size_t)W->tk.r[k] * n + W->tk.c[k]] += W->tk.v[k];
  for (int k = 0; k < W->tc.n; k++) D->C[(size_t)W->tc.r[k] * n + W->tc.c[k]] += W->tc.v[k];
  for (int k = 0; k < W->tm.n; k++) D->M[(size_t)W->tm.r[k] * n + W->tm.c[k]] += W->tm.v[k];
  for (int i = 0; i < n; i++)
    for (int j = i + 1; j < n; j++) {
      double a = 0.5 * (D->K[i * n + j] + D->K[j * n + i]);
      D->K[i * n + j] = D->K[j * n + i] = a;
      double c = 0.5 * (D->C[i * n + j] + D->C[j * n + i]);
      D->C[i * n + j] = D->C[j * n + i] = c;
    }
  memcpy(md->K, D->K, (size_t)n * n * sizeof *D->K);
  memcpy(md->C, D->C, (size_t)n * n * sizeof *D->C);
  memcpy(md->M, D->M, (size_t)n * n * sizeof *D->M);
  for (int i = 0; i < N; i++)
    for (int k = 0; k < W->L.tn[i]; k++) md->T[(size_t)i * n + W->L.tj[i][k]] += W->L.tc[i][k];
  return 0;
}

/* Static condensation of the massless coordinates into Tg.  0, -1 (memory)
 * or 1 (singular: a massless inertia not held by stiffness). */
static int dense_condense(dtModesWork *W, Dense *D) {
  int n = W->n, rc = 0;
  int *keep = malloc(((size_t)n + 1) * sizeof *keep);
  if (!keep) return -1;
  double mmax = 0;
  for (int i = 0; i < n; i++)
    if (D->M[i * n + i] > mmax) mmax = D->M[i * n + i];
  int nm = 0, nz = 0;
  for (int i = 0; i < n; i++) {
    int zero = D->M[i * n + i] <= 1e-14 * mmax;
    keep[i] = zero ? -1 : nm++;
    nz += zero;
  }
  D->nm = nm;
  D->nz = nz;
  D->Tg = calloc((size_t)n * (nm ? nm : 1), sizeof *D->Tg); /* n x nm */
  /* zeroed: the loops below write every entry they read (by counting the
   * kept and eliminated coordinates), which the analyzer cannot follow */
  double *Kzz = calloc((size_t)nz * nz + 1, sizeof *Kzz), *Kzm = calloc((size_t)nz * nm + 1, sizeof *Kzm);
  int *zi = calloc((size_t)nz + 1, sizeof *zi);
  lapack_int *ip = malloc(((size_t)nz + 1) * sizeof *ip);
  if (!D->Tg || !Kzz || !Kzm || !zi || !ip) {
    rc = -1;
    goto out;
  }
  for (int i = 0; i < n; i++)
    if (keep[i] >= 0) D->Tg[(size_t)i * nm + keep[i]] = 1.0;
  if (nz) {
    int a = 0;
    for (int i = 0; i < n; i++)
      if (keep[i] < 0) zi[a++] = i;
    /* a == nz: the loops run over the zi written */
    for (int r = 0; r < a; r++) {
      for (int c2 = 0; c2 < a; c2++) Kzz[r * nz + c2] = D->K[(size_t)zi[r] * n + zi[c2]];
      for (int j = 0; j < n; j++)
        if (keep[j] >= 0) Kzm[(size_t)r * nm + keep[j]] = -D->K[(size_t)zi[r] * n + j];
    }
    int info = nm ? LAPACKE_dgesv(LAPACK_ROW_MAJOR, nz, nm, Kzz, nz, ip, Kzm, nm) : 0;
    if (info != 0) {
      rc = 1;
      goto out;
    }
    for (int r = 0; r < nz; r++)
      for (int j = 0; j < nm; j++) D->Tg[(size_t)zi[r] * nm + j] = Kzm[(size_t)r * nm + j];
  }
out:
  free(keep);
  free(Kzz);
  free(Kzm);
  free(zi);
  free(ip);
  return rc;
}

/* Kr, Mr, Cr = Tg' (K, M, C) Tg. */
static int dense_reduce(dtModesWork *W, Dense *D) {
  int n = W->n, nm = D->nm;
  D->Kr = calloc((size_t)nm * nm + 1, sizeof *D->Kr);
  D->Mr = calloc((size_t)nm * nm + 1, sizeof *D->Mr);
  D->Cr = calloc((size_t)nm * nm + 1, sizeof *D->Cr);
  double *tmp = calloc((size_t)n * (nm ? nm : 1), sizeof *tmp);
  if (!D->Kr || !D->Mr || !D->Cr || !tmp) {
    free(tmp);
    return -1;
  }
  const double *src[3] = {D->K, D->M, D->C};
  double *dst[3] = {D->Kr, D->Mr, D->Cr};
  for (int s = 0; s < 3; s++) {
    if (D->nz == 0) {
      memcpy(dst[s], src[s], (size_t)n * n * sizeof *dst[s]);
      continue;
    }
    for (int i = 0; i < n; i++)
      for (int j = 0; j < nm; j++) {
        double acc = 0;
        for (int k = 0; k < n; k++) acc += src[s][(size_t)i * n + k] * D->Tg[(size_t)k * nm + j];
        tmp[(size_t)i * nm + j] = acc;
      }
    for (int i = 0; i < nm; i++)
      for (int j = 0; j < nm; j++) {
        double acc = 0;
        for (int k = 0; k < n; k++) acc += D->Tg[(size_t)k * nm + i] * tmp[(size_t)k * nm + j];
        dst[s][(size_t)i * nm + j] = acc;
      }
  }
  free(tmp);
  return 0;
}

/* Damping of the dense modes: state-space pairs matched to the undamped
 * modes (up to damped_limit coordinates), the modal estimate where the state
 * space gave no pair (overdamped) or was not solved. */
static void dense_damping(dtModesWork *W, Dense *D) {
  dtModes *md = W->md;
  int nm = D->nm, done = 0;
  const double *lam = W->lam;
  if (nm <= W->damped_limit && nm > 0) {
    double *wr = calloc((size_t)2 * nm, sizeof *wr), *wi = calloc((size_t)2 * nm, sizeof *wi);
    int *used = calloc((size_t)2 * nm, sizeof *used);
    if (wr && wi && used && damped_ss(nm, D->Kr, D->Cr, D->Mr, wr, wi) == 0) {
      for (int k = 0; k < nm; k++) {
        md->zeta[k] = md->dfreq_hz[k] = NAN;
        if (md->rigid[k]) continue;
        double om = sqrt(lam[k]), bd = HUGE_VAL;
        int best = -1;
        for (int q = 0; q < 2 * nm; q++) {
          if (used[q] || wi[q] <= 0) continue;
          double dd = fabs(hypot(wr[q], wi[q]) - om);
          if (dd < bd) {
            bd = dd;
            best = q;
          }
        }
        if (best >= 0 && bd < 0.5 * om) {
          used[best] = 1;
          double mag = hypot(wr[best], wi[best]);
          md->zeta[k] = -wr[best] / mag;
          if (fabs(md->zeta[k]) < 1e-12) md->zeta[k] = 0.0; /* round-off of an undamped mode */
          md->dfreq_hz[k] = wi[best] / (2 * M_PI);
        }
      }
      done = 1;
      snprintf(md->damped_method, sizeof md->damped_method, "state-space dgeev");
    }
    free(wr);
    free(wi);
    free(used);
  }
  for (int k = 0; k < nm; k++) {
    if (md->rigid[k]) {
      md->zeta[k] = md->dfreq_hz[k] = NAN;
      continue;
    }
    if (done && isfinite(md->zeta[k])) continue;
    if (!done && k >= W->nshape) { /* O(n^2) each */
      md->zeta[k] = md->dfreq_hz[k] = NAN;
      continue;
    }
    double num = 0, den = 0;
    for (int i = 0; i < nm; i++)
      for (int j = 0; j < nm; j++) {
        num += D->Kw[(size_t)i * nm + k] * D->Cr[(size_t)i * nm + j] * D->Kw[(size_t)j * nm + k];
        den += D->Kw[(size_t)i * nm + k] * D->Mr[(size_t)i * nm + j] * D->Kw[(size_t)j * nm + k];
      }
    dt_modes_modal_estimate(md, k, lam[k], num, den);
  }
  if (!done)
    snprintf(md->damped_method, sizeof md->damped_method,
             "modal estimate phi'C phi / (2 w phi'M phi), lowest %d modes", W->nshape);
}

static int modes_dense(dtModesWork *W, dtError *err) {
  const dtModel *m = W->m;
  dtModes *md = W->md;
  Dense D;
  memset(&D, 0, sizeof D);
  int rc = dense_fill(W, &D);
  if (!rc) rc = dense_condense(W, &D);
  if (rc == 1) {
    rc = dt_error_set(err, DT_ERR_INPUT, m->file, 0, 0, NULL,
                      "modes: massless inertias (J = 0) must be held by stiffness (singular "
                      "condensation)");
    goto out;
  }
  if (!rc) rc = dense_reduce(W, &D);
  int nm = D.nm;
  double *Mw = rc ? NULL : malloc((size_t)nm * nm * sizeof *Mw + 1);
  D.Kw = rc ? NULL : malloc((size_t)nm * nm * sizeof *D.Kw + 1);
  if (rc || !Mw || !D.Kw) {
    free(Mw);
    rc = oom(err);
    goto out;
  }
  memcpy(D.Kw, D.Kr, (size_t)nm * nm * sizeof *D.Kw);
  memcpy(Mw, D.Mr, (size_t)nm * nm * sizeof *Mw);
  int info = nm ? LAPACKE_dsygv(LAPACK_ROW_MAJOR, 1, 'V', 'U', nm, D.Kw, nm, Mw, nm, W->lam) : 0;
  free(Mw);
  if (info != 0) {
    rc = dt_error_set(err, DT_ERR_SOLVER, m->file, 0, 0, NULL, "modes: LAPACKE_dsygv failed (info %d)", info);
    goto out;
  }
  md->nmodes = nm; /* massless coordinates carry no mode */
  if (W->nshape > nm) W->nshape = nm;
  for (int k = 0; k < W->nshape; k++)
    for (int i = 0; i < W->n; i++) {
      double acc = 0;
      if (D.nz == 0)
        acc = D.Kw[(size_t)i * nm + k];
      else
        for (int j = 0; j < nm; j++) acc += D.Tg[(size_t)i * nm + j] * D.Kw[(size_t)j * nm + k];
      W->phi[(size_t)k * W->n + i] = acc;
    }
  snprintf(md->method, sizeof md->method, "dense dsygv%s", D.nz ? " (massless coordinates condensed)" : "");
  dt_modes_mark_rigid(md, W->lam, nm);
  dense_damping(W, &D);
out:
  dense_free(&D);
  return rc;
}

/* ---- shapes and energies ---- */

/* Shapes at every inertia (max |.| = 1, largest > 0) and the strain-energy
 * share of every element (1/2 dtheta' K_e dtheta); the largest governs. */
static int modes_shapes(dtModesWork *W) {
  const dtModel *m = W->m;
  dtModes *md = W->md;
  int N = m->ninertia, E = m->nelem, nshape = W->nshape;
  md->nshape = nshape;
  md->shape = calloc((size_t)nshape * N + 1, sizeof *md->shape);
  md->energy = calloc((size_t)nshape * E + 1, sizeof *md->energy);
  md->govern = calloc((size_t)nshape + 1, sizeof *md->govern);
  if (!md->shape || !md->energy || !md->govern) return -1;
  for (int k = 0; k < nshape; k++) {
    double *th = md->shape + (size_t)k * N, big = 0;
    const double *f = W->phi + (size_t)k * W->n;
    int ib = -1;
    for (int i = 0; i < N; i++) {
      th[i] = dt_lin_val(&W->L, i, f);
      if (fabs(th[i]) > big) {
        big = fabs(th[i]);
        ib = i;
      }
    }
    if (ib >= 0 && big > 0) {
      double s = th[ib] > 0 ? 1.0 / big : -1.0 / big;
      for (int i = 0; i < N; i++) th[i] *= s;
    }
    double *en = md->energy + (size_t)k * E, tot = 0;
    for (int e = 0; e < E; e++) {
      const dtElem *el = &m->elem[e];
      double a[2];
      for (int j = 0; j < 2; j++) a[j] = el->node[j] >= 0 ? th[el->node[j]] : 0.0;
      if (dt_elem_framed(el))
        for (int j = 0; j < 2; j++) a[j] -= th[el->support];
      const double *x = W->v.Ke[e];
      double Ee = 0.5 * (a[0] * (x[0] * a[0] + x[1] * a[1]) + a[1] * (x[2] * a[0] + x[3] * a[1]));
      en[e] = Ee > 0 ? Ee : 0.0;
      tot += en[e];
    }
    md->govern[k] = -1;
    if (tot > 0 && !md->rigid[k]) {
      double best = -1;
      for (int e = 0; e < E; e++) {
        en[e] /= tot;
        if (en[e] > best) {
          best = en[e];
          md->govern[k] = e;
        }
      }
    } else {
      for (int e = 0; e < E; e++) en[e] = 0.0;
    }
  }
  return 0;
}

/* The note on loads that follow a shaft's angle. */
static void angle_note(const dtModel *m, dtModes *md) {
  md->note[0] = '\0';
  size_t o = 0;
  for (int l = 0; l < m->nload; l++) {
    const dtSignal *sg = &m->load[l].torque;
    for (int k = 0; k < sg->n; k++) {
      const dtSignalTerm *t = &sg->terms[k];
      if (t->of < 0 || o + 80 >= sizeof md->note) continue;
      if (o == 0) o += (size_t)snprintf(md->note, sizeof md->note, "load terms of a shaft's angle (");
      if (t->kind == DT_SIG_ORDER)
        o += (size_t)snprintf(md->note + o, sizeof md->note - o, "%sorder %g of %s on %s",
                              md->note[o - 1] == '(' ? "" : ", ", t->a[0], m->inertia[t->of].name,
                              m->inertia[m->load[l].inertia].name);
      else
        o += (size_t)snprintf(md->note + o, sizeof md->note - o, "%stable of %s's angle on %s",
                              md->note[o - 1] == '(' ? "" : ", ", m->inertia[t->of].name,
                              m->inertia[m->load[l].inertia].name);
    }
  }
  if (o)
    snprintf(md->note + o, sizeof md->note - o,
             ") enter at their mean over a revolution and add no stiffness (their slope averages out)");
}

/* Linear state of the operating point, element tangents, K, C, M. */
static int modes_setup(dtModesWork *W, const dtOpPoint *op, dtError *err) {
  const dtModel *m = W->m;
  int n = W->n;
  double *p = calloc((size_t)n + 1, sizeof *p), *pw = calloc((size_t)n + 1, sizeof *pw);
  int rc = 0;
  if (!p || !pw || dt_lin_ev_alloc(&W->v, m, &W->L)) {
    rc = oom(err);
    goto out;
  }
  for (int b = 0; b < m->nbody; b++) {
    int j = W->L.pc[b];
    if (j >= 0 && W->L.g[b] != 0.0) {
      p[j] = op->y[2 * (size_t)b] / W->L.g[b];
      pw[j] = op->y[2 * b + 1] / W->L.g[b];
    }
  }
  W->v.load_scale = 1.0;
  W->v.side = 1;
  dt_lin_ev_kin(&W->v, p, pw);
  if (dt_lin_ev_elems(&W->v)) {
    rc = dt_error_set(err, DT_ERR_SOLVER, m->file, 0, 0, NULL, "modes: an element failed to evaluate");
    goto out;
  }
  if (dt_lin_assemble(&W->v, W->v.Ke, 1.0, &W->tk) || dt_lin_assemble(&W->v, W->v.Ce, 1.0, &W->tc) ||
      dt_lin_assemble_mass(m, &W->L, &W->tm))
    rc = oom(err);
out:
  free(p);
  free(pw);
  return rc;
}

int dt_modes(const dtModel *m, const dtOpPoint *op, const dtModesOptions *o, dtModes *md, dtError *err) {
  memset(md, 0, sizeof *md);
  dtModesOptions opt = o ? *o : (dtModesOptions){0};
  dtModesWork W;
  memset(&W, 0, sizeof W);
  W.m = m;
  W.md = md;
  W.dense_limit = opt.dense_limit > 0 ? opt.dense_limit : opt.dense_limit < 0 ? 0 : 1000;
  W.damped_limit = opt.damped_limit > 0 ? opt.damped_limit : 500;
  int rc = dt_lin_build(m, &W.L, err, op->locked);
  if (rc) return rc;
  int n = W.n = W.L.n;
  if ((rc = modes_setup(&W, op, err))) goto done;
  md->n = n;
  md->ninertia = m->ninertia;
  md->nelem = m->nelem;
  md->nmodes = n;
  md->freq_hz = calloc((size_t)n + 1, sizeof *md->freq_hz);
  md->rigid = calloc((size_t)n + 1, sizeof *md->rigid);
  md->zeta = calloc((size_t)n + 1, sizeof *md->zeta);
  md->dfreq_hz = calloc((size_t)n + 1, sizeof *md->dfreq_hz);
  W.nshape = opt.max_shapes > 0 ? opt.max_shapes : (n <= 500 ? n : 20);
  if (W.nshape > n) W.nshape = n;
  W.lam = calloc((size_t)n + 1, sizeof *W.lam);
  W.phi = calloc((size_t)W.nshape * n + 1, sizeof *W.phi);
  if (!md->freq_hz || !md->rigid || !md->zeta || !md->dfreq_hz || !W.lam || !W.phi) {
    rc = oom(err);
    goto done;
  }
  rc = n <= W.dense_limit ? modes_dense(&W, err) : dt_modes_banded(&W, err);
  if (rc) goto done;
  for (int k = 0; k < md->nmodes; k++) md->freq_hz[k] = md->rigid[k] ? 0.0 : sqrt(W.lam[k]) / (2 * M_PI);
  /* one numbering: elastic modes from 1, rigid-body modes apart */
  md->number = calloc((size_t)md->nmodes + 1, sizeof *md->number);
  if (!md->number) {
    rc = oom(err);
    goto done;
  }
  for (int k = 0, q = 0; k < md->nmodes; k++) {
    md->number[k] = md->rigid[k] ? 0 : ++q;
    md->nrigid += md->rigid[k];
  }
  if (modes_shapes(&W)) rc = oom(err);
  angle_note(m, md);
done:
  if (rc) dt_modes_free(md);
  dt_trip_free(&W.tk);
  dt_trip_free(&W.tc);
  dt_trip_free(&W.tm);
  dt_lin_ev_free(&W.v);
  dt_lin_free(&W.L);
  free(W.lam);
  free(W.phi);
  return rc;
}
