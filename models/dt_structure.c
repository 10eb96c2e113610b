/* dtsim: rigid bodies, state/root layout and the Jacobian pattern.
 *
 * Rigid elements (spline G: rigid, ideal and lossy gears) are constraints
 * theta_from = ratio*theta_to: connected inertias form one body with
 * theta_i = s_i q_body, J_body = sum J_i s_i².  An ideal gear with a support
 * inertia eliminates one more body coordinate; the inertias of that body then
 * depend on several coordinates (theta_i = sum_k ts_k q_{tb_k}) and the mass
 * matrix S^T diag(J) S gets small dense blocks (mass_matrix).
 * State: y = (q_0, w_0, q_1, w_1, ...) per body.  Pattern rows:
 *   q_b row: (q_b, w_b);  w_b row: q and w of every body an element couples to b.
 * Bodies that stick-slip elements can lock together, bodies of one mass
 * block and bodies joined by a supported gear share one row pattern (the
 * union), so the solver can combine their rows (stuck clusters, M^-1 of a
 * block, lossy-gear torques). */
#include "dt_structure.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../elements/dt_element.h"
#include "dt_model_api.h"

static int oom(dtError *err) { return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory"); }

/* Phase 1: inertias joined by two-node rigid elements (rigid splines, ideal
 * and lossy gears without a support) form primary bodies, theta_i = s_i q_P. */
static int primary_bodies(dtModel *m, int *nprim, dtError *err) {
  int N = m->ninertia, rc = 0;
  int *adjp = calloc((size_t)N + 1, sizeof *adjp), *adj = NULL, *queue = malloc((size_t)N * sizeof *queue);
  int *seen = calloc((size_t)N, sizeof *seen), *used = NULL;
  if (!adjp || !queue || !seen) {
    rc = oom(err);
    goto done;
  }
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    if (!el->rigid || el->tri) continue; /* a three-node constraint: phase 2 */
    if (el->node[0] < 0 || el->node[1] < 0) {
      rc = dt_error_set(err, DT_ERR_INPUT, m->file, el->line, el->column, el->name,
                        "element '%s': a rigid connection to ground is not supported (it would "
                        "remove the inertia); use a stiff compliant element",
                        el->name);
      goto done;
    }
    if (el->support >= 0) continue; /* three-node: phase 2 */
    adjp[el->node[0] + 1]++;
    adjp[el->node[1] + 1]++;
  }
  for (int i = 0; i < N; i++) adjp[i + 1] += adjp[i];
  adj = malloc((size_t)(adjp[N] ? adjp[N] : 1) * sizeof *adj);
  int *fill = calloc((size_t)N, sizeof *fill);
  if (!adj || !fill) {
    free(fill);
    rc = oom(err);
    goto done;
  }
  for (int e = 0; e < m->nelem; e++) {
    if (!m->elem[e].rigid || m->elem[e].support >= 0 || m->elem[e].tri) continue;
    for (int k = 0; k < 2; k++) {
      int i = m->elem[e].node[k];
      adj[adjp[i] + fill[i]++] = e;
    }
  }
  free(fill);
  used = calloc((size_t)m->nelem + 1, sizeof *used);
  if (!used) {
    rc = oom(err);
    goto done;
  }
  int nb = 0;
  for (int i0 = 0; i0 < N; i0++) {
    if (seen[i0]) continue;
    int b = nb++, qh = 0, qt = 0;
    m->body[b].lead = i0;
    m->inertia[i0].body = b;
    m->inertia[i0].s = 1.0;
    seen[i0] = 1;
    queue[qt++] = i0;
    while (qh < qt) {
      int i = queue[qh++];
      for (int k = adjp[i]; k < adjp[i + 1]; k++) {
        int e = adj[k];
        if (used[e]) continue;
        used[e] = 1;
        const dtElem *el = &m->elem[e];
        int other = el->node[0] == i ? el->node[1] : el->node[0];
        /* theta_from = ratio * theta_to */
        double s = el->node[0] == i ? m->inertia[i].s / el->ratio : m->inertia[i].s * el->ratio;
        if (seen[other]) {
          rc = dt_error_set(err, DT_ERR_INPUT, m->file, el->line, el->column, el->name,
                            "element '%s': rigid elements form a closed loop (the torques in it "
                            "are indeterminate); make one of them compliant",
                            el->name);
          goto done;
        }
        seen[other] = 1;
        m->inertia[other].body = b;
        m->inertia[other].s = s;
        queue[qt++] = other;
      }
    }
  }
  *nprim = nb;
done:
  free(adjp);
  free(adj);
  free(queue);
  free(seen);
  free(used);
  return rc;
}

/* A linear expression over coordinates z (at most DT_MAXTERM terms). */
typedef struct {
  int n;
  int z[DT_MAXTERM];
  double c[DT_MAXTERM];
} Expr;

/* Combination buffer for one constraint (3 expressions, and one more while
 * substituting). */
typedef struct {
  int n;
  int z[4 * DT_MAXTERM];
  double c[4 * DT_MAXTERM];
} Comb;

static void comb_add(Comb *q, const Expr *x, double f) {
  for (int k = 0; k < x->n; k++) {
    int j = 0;
    while (j < q->n && q->z[j] != x->z[k]) j++;
    if (j == q->n) {
      q->z[q->n] = x->z[k];
      q->c[q->n++] = 0.0;
    }
    q->c[j] += f * x->c[k];
  }
}

/* Substitute coordinate q->z[best] (from the constraint q = 0) into every
 * expression that uses it. */
static int substitute(const dtModel *m, const dtElem *el, Expr *ex, int nprim, const Comb *cq, int best,
                      dtError *err) {
  int n = cq->n;
  int zj = cq->z[best];
  double aj = cq->c[best];
  for (int p = 0; p < nprim; p++) {
    int kj = -1;
    for (int k = 0; k < ex[p].n; k++)
      if (ex[p].z[k] == zj) kj = k;
    if (kj < 0) continue;
    double cj = ex[p].c[kj];
    Comb y = {0};
    for (int k = 0; k < ex[p].n; k++)
      if (k != kj) {
        y.z[y.n] = ex[p].z[k];
        y.c[y.n++] = ex[p].c[k];
      }
    for (int k = 0; k < n; k++) {
      if (k == best) continue;
      int j = 0;
      while (j < y.n && y.z[j] != cq->z[k]) j++;
      if (j == y.n) {
        y.z[y.n] = cq->z[k];
        y.c[y.n++] = 0.0;
      }
      y.c[j] += -cj * cq->c[k] / aj;
    }
    int yn = 0;
    for (int k = 0; k < y.n; k++)
      if (y.c[k] != 0.0) {
        y.z[yn] = y.z[k];
        y.c[yn++] = y.c[k];
      }
    if (yn > DT_MAXTERM) {
      return dt_error_set(err, DT_ERR_INPUT, m->file, el->line, el->column, el->name,
                          "element '%s': supported gears chained so that an inertia's angle "
                          "depends on more than %d coordinates (not supported)",
                          el->name, DT_MAXTERM);
    }
    ex[p].n = yn;
    for (int k = 0; k < yn; k++) {
      ex[p].z[k] = y.z[k];
      ex[p].c[k] = y.c[k];
    }
  }
  return 0;
}

/* A three-node constraint c_f theta_f + c_t theta_t + c_s theta_s = 0 (a
 * planetary's Willis equation, a differential; a node on ground drops out):
 * one coordinate is eliminated, preferably a massless body's (which cannot
 * be a coordinate), then one without friction elements, then `to`'s. */
static int tri_constraint(const dtModel *m, const dtElem *el, Expr *ex, int *elim, const int *ssat, int nprim,
                          dtError *err) {
  const int nd[3] = {el->node[0], el->node[1], el->support};
  Comb q = {0};
  for (int k = 0; k < 3; k++)
    if (nd[k] >= 0) comb_add(&q, &ex[m->inertia[nd[k]].body], el->cc[k] * m->inertia[nd[k]].s);
  double amax = 0;
  for (int k = 0; k < q.n; k++) amax = fmax(amax, fabs(q.c[k]));
  int n = 0;
  for (int k = 0; k < q.n; k++)
    if (fabs(q.c[k]) > 1e-13 * amax) {
      q.z[n] = q.z[k];
      q.c[n++] = q.c[k];
    }
  q.n = n;
  if (n < 2)
    return dt_error_set(err, DT_ERR_INPUT, m->file, el->line, el->column, el->name,
                        "element '%s' (%s): its constraint closes a loop of rigid elements that leaves no "
                        "motion (or is redundant); make one element compliant",
                        el->name, el->type->name);
  int best = 0, bscore = -1; /* n >= 2: the first coordinate scores above -1 */
  for (int k = 0; k < n; k++) {
    int z = q.z[k], score = 0;
    double J = 0;
    for (int i = 0; i < m->ninertia; i++)
      if (m->inertia[i].body == z) J += m->inertia[i].J;
    if (!(J > 0)) score += 16;
    if (!ssat[z]) score += 8;
    for (int j = 0; j < 3; j++)
      if (nd[j] >= 0 && z == m->inertia[nd[j]].body) score += j == 1 ? 4 : j == 0 ? 2 : 1;
    if (score > bscore) {
      bscore = score;
      best = k;
    }
  }
  int rc = substitute(m, el, ex, nprim, &q, best, err);
  if (!rc) elim[q.z[best]] = 1;
  return rc;
}

/* Phase 2: each ideal gear with a support inertia is the linear constraint
 * s_f q_f - ratio s_t q_t + (ratio - 1) s_s q_s = 0 over the primary bodies'
 * coordinates.  One coordinate is eliminated per gear (preferably that of the
 * `to` body, never one whose inertias carry friction elements when avoidable),
 * and substituted into every expression that used it. */
static int supported_gears(dtModel *m, int nprim, dtError *err) {
  int N = m->ninertia, rc = 0;
  /* zeroed: every inertia's body is < nprim, so all entries read are set below */
  Expr *ex = calloc((size_t)(nprim ? nprim : 1), sizeof *ex);
  int *elim = calloc((size_t)nprim + 1, sizeof *elim), *ssat = calloc((size_t)nprim + 1, sizeof *ssat);
  int *zmap = calloc((size_t)(nprim ? nprim : 1), sizeof *zmap);
  dtBody *nbody = NULL;
  if (!ex || !elim || !ssat || !zmap) {
    rc = oom(err);
    goto done;
  }
  for (int p = 0; p < nprim; p++) {
    ex[p].n = 1;
    ex[p].z[0] = p;
    ex[p].c[0] = 1.0;
  }
  for (int e = 0; e < m->nelem; e++)
    if (m->elem[e].stickslip)
      for (int k = 0; k < 2; k++)
        if (m->elem[e].node[k] >= 0) ssat[m->inertia[m->elem[e].node[k]].body] = 1;
  int any = 0;
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    if (!el->rigid || (el->support < 0 && !el->tri)) continue;
    any = 1;
    if (el->tri) {
      if ((rc = tri_constraint(m, el, ex, elim, ssat, nprim, err))) goto done;
      continue;
    }
    const dtInertia *f = &m->inertia[el->node[0]], *t = &m->inertia[el->node[1]],
                    *sp = &m->inertia[el->support];
    double r = el->ratio;
    Comb q = {0};
    comb_add(&q, &ex[f->body], f->s);
    comb_add(&q, &ex[t->body], -r * t->s);
    comb_add(&q, &ex[sp->body], (r - 1.0) * sp->s);
    double amax = 0;
    for (int k = 0; k < q.n; k++) amax = fmax(amax, fabs(q.c[k]));
    int n = 0;
    for (int k = 0; k < q.n; k++)
      if (fabs(q.c[k]) > 1e-13 * amax) {
        q.z[n] = q.z[k];
        q.c[n++] = q.c[k];
      }
    q.n = n;
    if (n < 2) {
      rc = dt_error_set(err, DT_ERR_INPUT, m->file, el->line, el->column, el->name,
                        "element '%s': the supported gear closes a loop of rigid elements that "
                        "leaves no motion (or is redundant); make one element compliant",
                        el->name);
      goto done;
    }
    /* pivot: the coordinate whose own body becomes dependent */
    int best = 0, bscore = -1; /* n >= 2: the first coordinate scores above -1 */
    for (int k = 0; k < n; k++) {
      int z = q.z[k], score = 0;
      if (!ssat[z]) score += 8;
      if (z == t->body)
        score += 4;
      else if (z == f->body)
        score += 2;
      else if (z == sp->body)
        score += 1;
      if (score > bscore) {
        bscore = score;
        best = k;
      }
    }
    if ((rc = substitute(m, el, ex, nprim, &q, best, err))) goto done;
    elim[q.z[best]] = 1;
  }
  /* final coordinates: the primary bodies whose coordinate remains */
  int nb = 0;
  for (int p = 0; p < nprim; p++) zmap[p] = elim[p] ? -1 : nb++;
  if (any) {
    nbody = calloc((size_t)(nb ? nb : 1), sizeof *nbody);
    if (!nbody) {
      rc = oom(err);
      goto done;
    }
    for (int p = 0; p < nprim; p++)
      if (zmap[p] >= 0) nbody[zmap[p]].lead = m->body[p].lead;
    free(m->body);
    m->body = nbody;
    nbody = NULL;
  }
  m->nbody = nb;
  for (int i = 0; i < N; i++) {
    dtInertia *in = &m->inertia[i];
    const Expr *x = &ex[in->body];
    double s = in->s;
    in->nt = x->n;
    for (int k = 0; k < x->n; k++) {
      in->tb[k] = zmap[x->z[k]];
      in->ts[k] = s * x->c[k];
    }
    in->body = in->tb[0];
    in->s = in->ts[0];
    if (in->nt > 1) m->has_multi = 1;
  }
done:
  free(ex);
  free(elim);
  free(ssat);
  free(zmap);
  free(nbody);
  return rc;
}

static int find_root(int *par, int i) {
  while (par[i] != i) i = par[i] = par[par[i]];
  return i;
}

static void unite(int *par, int a, int b) {
  int ra = find_root(par, a), rb = find_root(par, b);
  if (ra != rb) par[ra] = rb;
}

static int zero_mass_error(const dtModel *m, int b, dtError *err) {
  int i = m->body[b].lead;
  for (int k = 0; k < m->ninertia; k++)
    if (m->inertia[k].body == b && m->inertia[k].J == 0.0) {
      i = k;
      break;
    }
  const dtInertia *in = &m->inertia[i];
  return dt_error_set(err, DT_ERR_INPUT, m->file, in->jline ? in->jline : in->line,
                      in->jline ? in->jcolumn : in->column, in->name,
                      "inertia '%s': 'J' must be > 0 kg.m2, got %g (J = 0 is allowed only for a "
                      "massless node whose motion other inertias fix, e.g. the output of a "
                      "supported ideal_gear)",
                      in->name, in->J);
}

int dt_model_mass_values(dtModel *m, dtError *err) {
  int B = m->nbody, N = m->ninertia, nbk = m->nmblk;
  for (int b = 0; b < B; b++) m->body[b].J = 0.0;
  for (int i = 0; i < N; i++) {
    const dtInertia *in = &m->inertia[i];
    for (int k = 0; k < in->nt; k++) m->body[in->tb[k]].J += in->J * in->ts[k] * in->ts[k];
  }
  memset(m->mb_M, 0, (size_t)(m->mb_off[nbk] + 1) * sizeof *m->mb_M);
  for (int i = 0; i < N; i++) {
    const dtInertia *in = &m->inertia[i];
    if (in->J == 0.0 || m->mblk[in->tb[0]] < 0) continue;
    int k = m->mblk[in->tb[0]], p0 = m->mb_ptr[k], n = m->mb_ptr[k + 1] - p0;
    double *M = m->mb_M + m->mb_off[k];
    for (int a = 0; a < in->nt; a++)
      for (int c = 0; c < in->nt; c++) {
        int ia = 0, ic = 0;
        while (m->mb_mem[p0 + ia] != in->tb[a]) ia++;
        while (m->mb_mem[p0 + ic] != in->tb[c]) ic++;
        M[ia * n + ic] += in->J * in->ts[a] * in->ts[c];
      }
  }
  /* every body must have inertia; each block must be positive definite
   * (Cholesky on a copy) */
  for (int b = 0; b < B; b++)
    if (!(m->body[b].J > 0)) { return zero_mass_error(m, b, err); }
  for (int k = 0; k < nbk; k++) {
    int p0 = m->mb_ptr[k], n = m->mb_ptr[k + 1] - p0;
    double *L = malloc((size_t)n * (size_t)n * sizeof *L);
    if (!L) { return oom(err); }
    memcpy(L, m->mb_M + m->mb_off[k], (size_t)n * (size_t)n * sizeof *L);
    for (int j = 0; j < n; j++) {
      double dsum = L[j * n + j];
      for (int q = 0; q < j; q++) dsum -= L[j * n + q] * L[j * n + q];
      if (!(dsum > 1e-12 * m->body[m->mb_mem[p0 + j]].J)) {
        free(L);
        return zero_mass_error(m, m->mb_mem[p0 + j], err);
      }
      L[j * n + j] = sqrt(dsum);
      for (int i = j + 1; i < n; i++) {
        double v = L[i * n + j];
        for (int q = 0; q < j; q++) v -= L[i * n + q] * L[j * n + q];
        L[i * n + j] = v / L[j * n + j];
      }
    }
    free(L);
  }
  return 0;
}

/* Generalised mass matrix M = S^T diag(J) S: the diagonal in body[].J, and
 * dense blocks where an inertia with J > 0 depends on several coordinates. */
static int mass_matrix(dtModel *m, dtError *err) {
  int B = m->nbody, N = m->ninertia, rc = 0;
  m->mblk = malloc((size_t)(B ? B : 1) * sizeof *m->mblk);
  int *par = malloc((size_t)(B ? B : 1) * sizeof *par), *cnt = calloc((size_t)B + 1, sizeof *cnt);
  if (!m->mblk || !par || !cnt) {
    free(par);
    free(cnt);
    return oom(err);
  }
  for (int b = 0; b < B; b++) par[b] = b;
  for (int i = 0; i < N; i++) {
    const dtInertia *in = &m->inertia[i];
    if (in->nt > 1 && in->J > 0)
      for (int k = 1; k < in->nt; k++) unite(par, in->tb[0], in->tb[k]);
  }
  for (int b = 0; b < B; b++) cnt[find_root(par, b)]++;
  m->nmblk = 0;
  int *id = malloc((size_t)(B ? B : 1) * sizeof *id);
  if (!id) {
    free(par);
    free(cnt);
    return oom(err);
  }
  for (int b = 0; b < B; b++) id[b] = -1;
  for (int b = 0; b < B; b++) {
    int r = find_root(par, b);
    if (cnt[r] < 2) {
      m->mblk[b] = -1;
      continue;
    }
    if (id[r] < 0) id[r] = m->nmblk++;
    m->mblk[b] = id[r];
  }
  int nbk = m->nmblk;
  m->mb_ptr = calloc((size_t)nbk + 1, sizeof *m->mb_ptr);
  m->mb_mem = malloc((size_t)(B ? B : 1) * sizeof *m->mb_mem);
  m->mb_off = calloc((size_t)nbk + 1, sizeof *m->mb_off);
  if (!m->mb_ptr || !m->mb_mem || !m->mb_off) {
    rc = oom(err);
    goto done;
  }
  for (int b = 0; b < B; b++)
    if (m->mblk[b] >= 0) m->mb_ptr[m->mblk[b] + 1]++;
  for (int k = 0; k < nbk; k++) m->mb_ptr[k + 1] += m->mb_ptr[k];
  {
    int *f = calloc((size_t)nbk + 1, sizeof *f);
    if (!f) {
      rc = oom(err);
      goto done;
    }
    for (int b = 0; b < B; b++)
      if (m->mblk[b] >= 0) m->mb_mem[m->mb_ptr[m->mblk[b]] + f[m->mblk[b]]++] = b;
    free(f);
  }
  size_t tot = 0;
  for (int k = 0; k < nbk; k++) {
    int n = m->mb_ptr[k + 1] - m->mb_ptr[k];
    m->mb_off[k] = (int)tot;
    tot += (size_t)n * (size_t)n;
  }
  m->mb_off[nbk] = (int)tot;
  m->mb_M = calloc(tot + 1, sizeof *m->mb_M);
  if (!m->mb_M) {
    rc = oom(err);
    goto done;
  }
  rc = dt_model_mass_values(m, err);
done:
  free(par);
  free(cnt);
  free(id);
  return rc;
}

/* Checks on inertias whose angle depends on several coordinates. */
int dt_model_wrel_terms(const dtModel *m, const dtElem *el, int *tb, double *ts) {
  int n = 0;
  for (int j = 0; j < (el->lossy ? 1 : 2); j++) {
    if (el->node[j] < 0) continue;
    const dtInertia *in = &m->inertia[el->node[j]];
    for (int k = 0; k < in->nt; k++) {
      int q = 0;
      while (q < n && tb[q] != in->tb[k]) q++;
      if (q == n) {
        tb[n] = in->tb[k];
        ts[n++] = 0.0;
      }
      ts[q] += j ? -in->ts[k] : in->ts[k];
    }
  }
  double amax = 0;
  for (int q = 0; q < n; q++) amax = fmax(amax, fabs(ts[q]));
  int nn = 0;
  for (int q = 0; q < n; q++)
    if (fabs(ts[q]) > 1e-13 * amax) {
      tb[nn] = tb[q];
      ts[nn++] = ts[q];
    }
  return nn;
}

static int multi_checks(dtModel *m, dtError *err) {
  for (int i = 0; i < m->ninertia; i++) {
    const dtInertia *in = &m->inertia[i];
    if (in->nt > 1 && (in->has_speed0 || in->has_angle0))
      return dt_error_set(err, DT_ERR_INPUT, m->file, in->line, in->column, in->name,
                          "inertia '%s': its motion is fixed by a supported ideal_gear (it depends "
                          "on %d other coordinates), so it cannot have its own initial 'speed' or "
                          "'angle'; give them to the gear's other inertias",
                          in->name, in->nt);
  }
  m->peel = 0;
  for (int e = 0; e < m->nelem; e++) m->peel |= m->elem[e].tri || m->elem[e].gen;
  for (int e = 0; e < m->nelem; e++) {
    dtElem *el = &m->elem[e];
    el->multi = dt_elem_framed(el) && !el->stickslip;
    for (int k = 0; k < 2; k++)
      if (el->node[k] >= 0 && m->inertia[el->node[k]].nt > 1) {
        el->multi = 1;
        /* stuck, a friction element ties its coordinates: at most two of
         * them (a body held, or two bodies at a fixed ratio), in a model
         * whose link torques are peeled (three-node constraints) */
        int tb[2 * DT_MAXTERM];
        double ts[2 * DT_MAXTERM];
        if (el->stickslip && (el->lossy || !m->peel))
          return dt_error_set(err, DT_ERR_INPUT, m->file, el->line, el->column, el->name,
                              "element '%s' (%s): inertia '%s' moves with %d coordinates (it is fixed "
                              "by supported ideal_gears); friction, clutch and lossy-gear elements "
                              "on such an inertia are not supported",
                              el->name, el->type->name, m->inertia[el->node[k]].name,
                              m->inertia[el->node[k]].nt);
        if (el->stickslip && dt_model_wrel_terms(m, el, tb, ts) > 2)
          return dt_error_set(err, DT_ERR_INPUT, m->file, el->line, el->column, el->name,
                              "element '%s' (%s): inertia '%s' moves with %d coordinates; a friction or "
                              "clutch element whose relative speed moves more than two coordinates is "
                              "not supported",
                              el->name, el->type->name, m->inertia[el->node[k]].name,
                              m->inertia[el->node[k]].nt);
      }
    if (el->support >= 0 && el->lossy)
      return dt_error_set(err, DT_ERR_INPUT, m->file, el->line, el->column, el->name,
                          "element '%s': a lossy gear with a support inertia is not supported", el->name);
    if (dt_elem_framed(el) && el->stickslip)
      return dt_error_set(err, DT_ERR_INPUT, m->file, el->line, el->column, el->name,
                          "element '%s' (%s): a friction element with a support is not supported", el->name,
                          el->type->name);
  }
  return 0;
}

static int build_bodies(dtModel *m, dtError *err) {
  int N = m->ninertia, nprim = 0;
  m->body = calloc((size_t)N, sizeof *m->body);
  if (!m->body) return oom(err);
  for (int i = 0; i < N; i++) m->inertia[i].nt = 1;
  int rc = primary_bodies(m, &nprim, err);
  if (!rc) rc = supported_gears(m, nprim, err);
  if (!rc) rc = multi_checks(m, err);
  if (!rc) rc = mass_matrix(m, err);
  m->nlossy = 0;
  for (int e = 0; e < m->nelem; e++) m->nlossy += m->elem[e].lossy;
  return rc;
}

static int layout(dtModel *m, dtError *err) {
  m->nstate = 2 * m->nbody;
  m->ms_off = calloc((size_t)m->nelem + 1, sizeof *m->ms_off);
  m->root_off = calloc((size_t)m->nelem + 1, sizeof *m->root_off);
  m->ss_elem = calloc((size_t)m->nelem + 1, sizeof *m->ss_elem);
  if (!m->ms_off || !m->root_off || !m->ss_elem) return oom(err);
  m->nms = m->nroots = m->nss = 0;
  for (int e = 0; e < m->nelem; e++) {
    dtElem *el = &m->elem[e];
    m->ms_off[e] = m->nms;
    m->root_off[e] = m->nroots;
    if (el->rigid && !el->stickslip) continue;
    m->nms += el->nms;
    m->nroots += el->nroots;
    if (el->stickslip) {
      m->ss_elem[m->nss++] = e;
      m->nroots += 2; /* slip speed or stuck-torque margin; engagement */
    }
  }
  m->rootel = malloc((size_t)(m->nelem + 1) * sizeof *m->rootel);
  if (!m->rootel) return oom(err);
  m->nrootel = 0;
  for (int e = 0; e < m->nelem; e++)
    if ((!m->elem[e].rigid && m->elem[e].nroots > 0) || m->elem[e].stickslip) m->rootel[m->nrootel++] = e;
  /* incidence lists per inertia (for link torques) */
  int N = m->ninertia;
  m->inc_ptr = calloc((size_t)N + 1, sizeof *m->inc_ptr);
  m->inc_elem = malloc((size_t)(3 * m->nelem + 1) * sizeof *m->inc_elem);
  int *fill = calloc((size_t)N, sizeof *fill);
  if (!m->inc_ptr || !m->inc_elem || !fill) {
    free(fill);
    return oom(err);
  }
  for (int e = 0; e < m->nelem; e++)
    for (int k = 0; k < 3; k++) {
      int i = k < 2 ? m->elem[e].node[k] : m->elem[e].support;
      if (i >= 0) m->inc_ptr[i + 1]++;
    }
  for (int i = 0; i < N; i++) m->inc_ptr[i + 1] += m->inc_ptr[i];
  for (int e = 0; e < m->nelem; e++)
    for (int k = 0; k < 3; k++) {
      int i = k < 2 ? m->elem[e].node[k] : m->elem[e].support;
      if (i >= 0) m->inc_elem[m->inc_ptr[i] + fill[i]++] = e;
    }
  free(fill);
  return 0;
}

static int cmp_int(const void *a, const void *b) {
  int x = *(const int *)a, y = *(const int *)b;
  return (x > y) - (x < y);
}

/* Bodies an element's nodes depend on (ground nodes: none); returns the count. */
static int elem_bodies(const dtModel *m, const dtElem *el, int nodes, int *out) {
  int n = 0;
  for (int k = 0; k < nodes; k++) {
    int i = k < 2 ? el->node[k] : el->support;
    if (i < 0) continue;
    const dtInertia *in = &m->inertia[i];
    for (int t = 0; t < in->nt; t++) {
      int j = 0;
      while (j < n && out[j] != in->tb[t]) j++;
      if (j == n) out[n++] = in->tb[t];
    }
  }
  return n;
}

/* Bodies of inertia i into out (the count). */
static int inertia_bodies(const dtModel *m, int i, int *out) {
  const dtInertia *in = &m->inertia[i];
  for (int t = 0; t < in->nt; t++) out[t] = in->tb[t];
  return in->nt;
}

/* Couplings of the loads that follow a shaft's angle: the rows of the
 * bodies of `on` get the columns of the bodies of `of`.  With nb NULL the
 * column counts are added to cnt, else the columns are appended to nb. */
static void load_couplings(const dtModel *m, int *cnt, const int *nbp, int *nb) {
  int ro[DT_MAXTERM], co[DT_MAXTERM];
  for (int l = 0; l < m->nload; l++) {
    const dtSignal *sg = &m->load[l].torque;
    for (int k = 0; k < sg->n; k++) {
      if (sg->terms[k].of < 0) continue;
      int nr = inertia_bodies(m, m->load[l].inertia, ro), nc = inertia_bodies(m, sg->terms[k].of, co);
      for (int a = 0; a < nr; a++)
        for (int b = 0; b < nc; b++) {
          if (!nb)
            cnt[ro[a]]++;
          else
            nb[nbp[ro[a]] + cnt[ro[a]]++] = co[b];
        }
    }
  }
}

static int find_inertia(const void *ctx, const char *name) { return dt_model_inertia(ctx, name); }

/* Resolve the `of` of every load term that follows a shaft's angle. */
static int resolve_loads(dtModel *m, dtError *err) {
  for (int l = 0; l < m->nload; l++) {
    const dtSignalTerm *bad;
    dt_signal_resolve(&m->load[l].torque, find_inertia, m, &bad);
    if (!bad) continue;
    const char **names = calloc((size_t)m->ninertia + 1, sizeof *names);
    if (!names) return oom(err);
    for (int i = 0; i < m->ninertia; i++) names[i] = m->inertia[i].name;
    const char *dym = dt_did_you_mean(bad->of_name, names);
    char hint[200] = "";
    if (dym) snprintf(hint, sizeof hint, " (did you mean '%s'?)", dym);
    free(names);
    return dt_error_set(err, DT_ERR_INPUT, m->file, bad->line, bad->column,
                        m->inertia[m->load[l].inertia].name, "load %d: 'of': unknown inertia '%s'%s", l + 1,
                        bad->of_name, hint);
  }
  return 0;
}

static int pattern(dtModel *m, dtError *err) {
  int B = m->nbody, N = m->ninertia, rc = 0;
  int eb[3 * DT_MAXTERM];
  /* body neighbour lists (including itself; duplicates removed below) */
  int *cnt = calloc((size_t)B + 1, sizeof *cnt), *par = malloc((size_t)(B ? B : 1) * sizeof *par);
  int *nb = NULL, *nbp = NULL, *mark = NULL, *cptr = NULL, *cmem = NULL, *tmp = NULL, *rowcols = NULL;
  if (!cnt || !par) {
    rc = oom(err);
    goto done;
  }
  for (int b = 0; b < B; b++) {
    cnt[b] = 1;
    par[b] = b;
  }
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    if (el->rigid) {
      /* a supported gear: its bodies' rows share one column list (the link
       * torques through it combine their forces) */
      if (el->support >= 0) {
        int n = elem_bodies(m, el, 3, eb);
        for (int j = 1; j < n; j++) unite(par, eb[0], eb[j]);
      }
      continue;
    }
    int n = elem_bodies(m, el, dt_elem_framed(el) ? 3 : 2, eb);
    for (int j = 0; j < n; j++) cnt[eb[j]] += n - 1;
    if (el->stickslip)
      for (int j = 1; j < n; j++) unite(par, eb[0], eb[j]);
  }
  load_couplings(m, cnt, NULL, NULL);
  for (int b = 0; b < B; b++)
    if (m->mblk[b] >= 0) unite(par, b, m->mb_mem[m->mb_ptr[m->mblk[b]]]);
  nbp = calloc((size_t)B + 1, sizeof *nbp);
  if (!nbp) {
    rc = oom(err);
    goto done;
  }
  for (int b = 0; b < B; b++) nbp[b + 1] = nbp[b] + cnt[b];
  nb = malloc((size_t)(nbp[B] ? nbp[B] : 1) * sizeof *nb);
  if (!nb) {
    rc = oom(err);
    goto done;
  }
  for (int b = 0; b < B; b++) {
    cnt[b] = 1;
    nb[nbp[b]] = b;
  }
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    if (el->rigid) continue;
    int n = elem_bodies(m, el, dt_elem_framed(el) ? 3 : 2, eb);
    for (int j = 0; j < n; j++)
      for (int k = 0; k < n; k++)
        if (k != j) nb[nbp[eb[j]] + cnt[eb[j]]++] = eb[k];
  }
  load_couplings(m, cnt, nbp, nb);
  /* components with more than one body share one column list */
  m->ss_comp = malloc((size_t)(B ? B : 1) * sizeof *m->ss_comp);
  m->bcomp = malloc((size_t)(B ? B : 1) * sizeof *m->bcomp);
  int *csize = calloc((size_t)B + 1, sizeof *csize);
  if (!m->ss_comp || !m->bcomp || !csize) {
    free(csize);
    rc = oom(err);
    goto done;
  }
  for (int b = 0; b < B; b++) csize[find_root(par, b)]++;
  for (int b = 0; b < B; b++) m->ss_comp[b] = csize[find_root(par, b)] > 1 ? find_root(par, b) : -1;
  free(csize);
  /* component index per body, and the inertias of each component */
  {
    int *cid = malloc((size_t)(B ? B : 1) * sizeof *cid);
    if (!cid) {
      rc = oom(err);
      goto done;
    }
    for (int b = 0; b < B; b++) cid[b] = -1;
    m->ncomp = 0;
    for (int b = 0; b < B; b++) {
      int r = find_root(par, b);
      if (cid[r] < 0) cid[r] = m->ncomp++;
      m->bcomp[b] = cid[r];
    }
    free(cid);
    m->pc_ptr = calloc((size_t)m->ncomp + 1, sizeof *m->pc_ptr);
    int tot = 0;
    for (int i = 0; i < N; i++) tot += m->inertia[i].nt;
    m->pc_in = malloc((size_t)(tot ? tot : 1) * sizeof *m->pc_in);
    int *f = calloc((size_t)m->ncomp + 1, sizeof *f);
    if (!m->pc_ptr || !m->pc_in || !f) {
      free(f);
      rc = oom(err);
      goto done;
    }
    for (int pass = 0; pass < 2; pass++) {
      for (int i = 0; i < N; i++) {
        const dtInertia *in = &m->inertia[i];
        for (int t = 0; t < in->nt; t++) {
          int c = m->bcomp[in->tb[t]], dup = 0;
          for (int u = 0; u < t; u++) dup |= m->bcomp[in->tb[u]] == c;
          if (dup) continue;
          if (pass == 0)
            m->pc_ptr[c + 1]++;
          else
            m->pc_in[m->pc_ptr[c] + f[c]++] = i;
        }
      }
      if (pass == 0)
        for (int c = 0; c < m->ncomp; c++) m->pc_ptr[c + 1] += m->pc_ptr[c];
    }
    free(f);
  }
  /* row column lists: the w-row of b gets the union over its component */
  mark = malloc((size_t)(B ? B : 1) * sizeof *mark);
  size_t rcap = 0;
  m->rowptr = calloc((size_t)m->nstate + 1, sizeof *m->rowptr);
  if (!mark || !m->rowptr) {
    rc = oom(err);
    goto done;
  }
  for (int b = 0; b < B; b++) mark[b] = -1;
  cptr = calloc((size_t)B + 1, sizeof *cptr);
  cmem = malloc((size_t)(B ? B : 1) * sizeof *cmem);
  tmp = malloc((size_t)(B ? B : 1) * sizeof *tmp);
  if (!cptr || !cmem || !tmp) {
    rc = oom(err);
    goto done;
  }
  for (int b = 0; b < B; b++) cptr[find_root(par, b) + 1]++;
  for (int b = 0; b < B; b++) cptr[b + 1] += cptr[b];
  {
    int *f = calloc((size_t)B + 1, sizeof *f);
    if (!f) {
      rc = oom(err);
      goto done;
    }
    for (int b = 0; b < B; b++) {
      int r = find_root(par, b);
      cmem[cptr[r] + f[r]++] = b;
    }
    free(f);
  }
  size_t nnz = 0;
  for (int b = 0; b < B; b++) {
    int r = find_root(par, b), nt = 0;
    /* q row */
    size_t need = nnz + 2;
    if (need > rcap) {
      rcap = 2 * need + 64;
      int *nr = realloc(rowcols, rcap * sizeof *nr);
      if (!nr) {
        rc = oom(err);
        goto done;
      }
      rowcols = nr;
    }
    rowcols[nnz++] = 2 * b;
    rowcols[nnz++] = 2 * b + 1;
    m->rowptr[2 * b + 1] = (int)nnz;
    /* w row */
    int lo = m->ss_comp[b] >= 0 ? cptr[r] : 0, hi = m->ss_comp[b] >= 0 ? cptr[r + 1] : 1;
    for (int k = lo; k < hi; k++) {
      int bb = m->ss_comp[b] >= 0 ? cmem[k] : b;
      for (int j = nbp[bb]; j < nbp[bb + 1]; j++)
        if (mark[nb[j]] != b) {
          mark[nb[j]] = b;
          tmp[nt++] = nb[j];
        }
    }
    qsort(tmp, (size_t)nt, sizeof *tmp, cmp_int);
    need = nnz + 2 * (size_t)nt;
    if (need > rcap) {
      rcap = 2 * need + 64;
      int *nr = realloc(rowcols, rcap * sizeof *nr);
      if (!nr) {
        rc = oom(err);
        goto done;
      }
      rowcols = nr;
    }
    for (int j = 0; j < nt; j++) {
      rowcols[nnz++] = 2 * tmp[j];
      rowcols[nnz++] = 2 * tmp[j] + 1;
    }
    m->rowptr[2 * b + 2] = (int)nnz;
  }
  m->nnz = (int)nnz;
  m->colind = rowcols;
  rowcols = NULL;
  /* slots */
  m->diag = malloc((size_t)(m->nstate ? m->nstate : 1) * sizeof *m->diag);
  m->eslot = malloc((size_t)(8 * m->nelem + 1) * sizeof *m->eslot);
  if (!m->diag || !m->eslot) {
    rc = oom(err);
    goto done;
  }
  for (int r = 0; r < m->nstate; r++) {
    m->diag[r] = -1;
    for (int k = m->rowptr[r]; k < m->rowptr[r + 1]; k++)
      if (m->colind[k] == r) m->diag[r] = k;
  }
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    for (int s = 0; s < 8; s++) m->eslot[8 * e + s] = -1;
    if (el->rigid || el->multi) continue; /* multi: looked up at evaluation */
    for (int r = 0; r < 2; r++) {
      if (el->node[r] < 0) continue;
      int row = 2 * m->inertia[el->node[r]].body + 1;
      for (int c = 0; c < 4; c++) {
        int nd = el->node[c % 2];
        if (nd < 0) continue;
        int col = 2 * m->inertia[nd].body + (c >= 2);
        for (int k = m->rowptr[row]; k < m->rowptr[row + 1]; k++)
          if (m->colind[k] == col) {
            m->eslot[8 * e + 4 * r + c] = k;
            break;
          }
      }
    }
  }
done:
  free(cnt);
  free(par);
  free(nb);
  free(nbp);
  free(mark);
  free(cptr);
  free(cmem);
  free(tmp);
  free(rowcols);
  return rc;
}

int dt_model_build_structure(dtModel *m, dtError *err) {
  int rc = resolve_loads(m, err);
  if (!rc) rc = build_bodies(m, err);
  if (!rc) rc = layout(m, err);
  if (!rc) rc = pattern(m, err);
  return rc;
}
