/* dtsim: rigid bodies, state/root layout and the Jacobian pattern.
 *
 * Rigid elements (spline G: rigid) are constraints theta_from = ratio*theta_to:
 * connected inertias form one body with theta_i = s_i q_body, J_body = sum J_i s_i².
 * State: y = (q_0, w_0, q_1, w_1, ...) per body.  Pattern rows:
 *   q_b row: (q_b, w_b);  w_b row: q and w of every body an element couples to b.
 * Bodies that stick-slip elements can lock together share one row pattern
 * (the union), so the solver can combine their rows when they stick. */
#include "dt_structure.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "../elements/dt_element.h"

static int oom(dtError *err) {
  return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
}

static int build_bodies(dtModel *m, dtError *err) {
  int N = m->ninertia, rc = 0;
  int *adjp = calloc((size_t)N + 1, sizeof *adjp), *adj = NULL, *queue = malloc((size_t)N * sizeof *queue);
  int *seen = calloc((size_t)N, sizeof *seen);
  if (!adjp || !queue || !seen) { rc = oom(err); goto done; }
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    if (!el->rigid) continue;
    if (el->node[0] < 0 || el->node[1] < 0) {
      rc = dt_error_set(err, DT_ERR_INPUT, m->file, el->line, el->column, el->name,
                        "element '%s': a rigid connection to ground is not supported (it would "
                        "remove the inertia); use a stiff compliant element", el->name);
      goto done;
    }
    adjp[el->node[0] + 1]++;
    adjp[el->node[1] + 1]++;
  }
  for (int i = 0; i < N; i++) adjp[i + 1] += adjp[i];
  adj = malloc((size_t)(adjp[N] ? adjp[N] : 1) * sizeof *adj);
  int *fill = calloc((size_t)N, sizeof *fill);
  if (!adj || !fill) { free(fill); rc = oom(err); goto done; }
  for (int e = 0; e < m->nelem; e++) {
    if (!m->elem[e].rigid) continue;
    for (int k = 0; k < 2; k++) {
      int i = m->elem[e].node[k];
      adj[adjp[i] + fill[i]++] = e;
    }
  }
  free(fill);
  m->body = calloc((size_t)N, sizeof *m->body);
  if (!m->body) { rc = oom(err); goto done; }
  int *used = calloc((size_t)m->nelem + 1, sizeof *used);
  if (!used) { rc = oom(err); goto done; }
  m->nbody = 0;
  for (int i0 = 0; i0 < N; i0++) {
    if (seen[i0]) continue;
    int b = m->nbody++, qh = 0, qt = 0;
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
          free(used);
          rc = dt_error_set(err, DT_ERR_INPUT, m->file, el->line, el->column, el->name,
                            "element '%s': rigid elements form a closed loop (the torques in it "
                            "are indeterminate); make one of them compliant", el->name);
          goto done;
        }
        seen[other] = 1;
        m->inertia[other].body = b;
        m->inertia[other].s = s;
        queue[qt++] = other;
      }
    }
  }
  free(used);
  for (int i = 0; i < N; i++) {
    dtBody *bd = &m->body[m->inertia[i].body];
    bd->J += m->inertia[i].J * m->inertia[i].s * m->inertia[i].s;
  }
done:
  free(adjp);
  free(adj);
  free(queue);
  free(seen);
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
    if (el->rigid) continue;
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
    if (!m->elem[e].rigid && (m->elem[e].nroots > 0 || m->elem[e].stickslip)) m->rootel[m->nrootel++] = e;
  /* incidence lists per inertia (for link torques) */
  int N = m->ninertia;
  m->inc_ptr = calloc((size_t)N + 1, sizeof *m->inc_ptr);
  m->inc_elem = malloc((size_t)(2 * m->nelem + 1) * sizeof *m->inc_elem);
  int *fill = calloc((size_t)N, sizeof *fill);
  if (!m->inc_ptr || !m->inc_elem || !fill) { free(fill); return oom(err); }
  for (int e = 0; e < m->nelem; e++)
    for (int k = 0; k < 2; k++)
      if (m->elem[e].node[k] >= 0) m->inc_ptr[m->elem[e].node[k] + 1]++;
  for (int i = 0; i < N; i++) m->inc_ptr[i + 1] += m->inc_ptr[i];
  for (int e = 0; e < m->nelem; e++)
    for (int k = 0; k < 2; k++) {
      int i = m->elem[e].node[k];
      if (i >= 0) m->inc_elem[m->inc_ptr[i] + fill[i]++] = e;
    }
  free(fill);
  return 0;
}

static int find_root(int *par, int i) {
  while (par[i] != i) i = par[i] = par[par[i]];
  return i;
}

static int cmp_int(const void *a, const void *b) {
  int x = *(const int *)a, y = *(const int *)b;
  return (x > y) - (x < y);
}

static int pattern(dtModel *m, dtError *err) {
  int B = m->nbody, rc = 0;
  /* body neighbour lists (including itself) */
  int *cnt = calloc((size_t)B + 1, sizeof *cnt), *par = malloc((size_t)B * sizeof *par);
  int *nb = NULL, *nbp = NULL, *mark = NULL, *comp_rows = NULL;
  if (!cnt || !par) { rc = oom(err); goto done; }
  for (int b = 0; b < B; b++) { cnt[b] = 1; par[b] = b; }
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    if (el->rigid || el->node[0] < 0 || el->node[1] < 0) continue;
    int b0 = m->inertia[el->node[0]].body, b1 = m->inertia[el->node[1]].body;
    if (b0 == b1) continue;
    cnt[b0]++;
    cnt[b1]++;
    if (el->stickslip) {
      int r0 = find_root(par, b0), r1 = find_root(par, b1);
      if (r0 != r1) par[r0] = r1;
    }
  }
  nbp = calloc((size_t)B + 1, sizeof *nbp);
  if (!nbp) { rc = oom(err); goto done; }
  for (int b = 0; b < B; b++) nbp[b + 1] = nbp[b] + cnt[b];
  nb = malloc((size_t)nbp[B] * sizeof *nb);
  if (!nb) { rc = oom(err); goto done; }
  for (int b = 0; b < B; b++) { cnt[b] = 1; nb[nbp[b]] = b; }
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    if (el->rigid || el->node[0] < 0 || el->node[1] < 0) continue;
    int b0 = m->inertia[el->node[0]].body, b1 = m->inertia[el->node[1]].body;
    if (b0 == b1) continue;
    nb[nbp[b0] + cnt[b0]++] = b1;
    nb[nbp[b1] + cnt[b1]++] = b0;
  }
  /* stick-slip components with more than one body */
  m->ss_comp = malloc((size_t)(B ? B : 1) * sizeof *m->ss_comp);
  int *csize = calloc((size_t)B + 1, sizeof *csize);
  if (!m->ss_comp || !csize) { free(csize); rc = oom(err); goto done; }
  for (int b = 0; b < B; b++) csize[find_root(par, b)]++;
  for (int b = 0; b < B; b++) m->ss_comp[b] = csize[find_root(par, b)] > 1 ? find_root(par, b) : -1;
  free(csize);
  /* row column lists: the w-row of b gets the union over its component */
  mark = malloc((size_t)(B ? B : 1) * sizeof *mark);
  int *rowcols = NULL;
  size_t rcap = 0;
  m->rowptr = calloc((size_t)m->nstate + 1, sizeof *m->rowptr);
  if (!mark || !m->rowptr) { rc = oom(err); goto done; }
  for (int b = 0; b < B; b++) mark[b] = -1;
  /* members of each component, to form the union */
  int *cptr = calloc((size_t)B + 1, sizeof *cptr), *cmem = malloc((size_t)(B ? B : 1) * sizeof *cmem);
  if (!cptr || !cmem) { free(cptr); free(cmem); rc = oom(err); goto done; }
  for (int b = 0; b < B; b++) cptr[find_root(par, b) + 1]++;
  for (int b = 0; b < B; b++) cptr[b + 1] += cptr[b];
  {
    int *f = calloc((size_t)B + 1, sizeof *f);
    if (!f) { free(cptr); free(cmem); rc = oom(err); goto done; }
    for (int b = 0; b < B; b++) { int r = find_root(par, b); cmem[cptr[r] + f[r]++] = b; }
    free(f);
  }
  size_t nnz = 0;
  int *tmp = malloc((size_t)(B ? B : 1) * sizeof *tmp);
  if (!tmp) { free(cptr); free(cmem); rc = oom(err); goto done; }
  for (int b = 0; b < B; b++) {
    int r = find_root(par, b), nt = 0;
    /* q row */
    size_t need = nnz + 2;
    if (need > rcap) { rcap = 2 * need + 64; int *nr = realloc(rowcols, rcap * sizeof *nr); if (!nr) { rc = oom(err); break; } rowcols = nr; }
    rowcols[nnz++] = 2 * b;
    rowcols[nnz++] = 2 * b + 1;
    m->rowptr[2 * b + 1] = (int)nnz;
    /* w row */
    int lo = m->ss_comp[b] >= 0 ? cptr[r] : 0, hi = m->ss_comp[b] >= 0 ? cptr[r + 1] : 1;
    for (int k = lo; k < hi; k++) {
      int bb = m->ss_comp[b] >= 0 ? cmem[k] : b;
      for (int j = nbp[bb]; j < nbp[bb + 1]; j++)
        if (mark[nb[j]] != b) { mark[nb[j]] = b; tmp[nt++] = nb[j]; }
    }
    qsort(tmp, (size_t)nt, sizeof *tmp, cmp_int);
    need = nnz + 2 * (size_t)nt;
    if (need > rcap) { rcap = 2 * need + 64; int *nr = realloc(rowcols, rcap * sizeof *nr); if (!nr) { rc = oom(err); break; } rowcols = nr; }
    for (int j = 0; j < nt; j++) { rowcols[nnz++] = 2 * tmp[j]; rowcols[nnz++] = 2 * tmp[j] + 1; }
    m->rowptr[2 * b + 2] = (int)nnz;
  }
  free(tmp);
  free(cptr);
  free(cmem);
  if (rc) { free(rowcols); goto done; }
  m->nnz = (int)nnz;
  m->colind = rowcols;
  /* slots */
  m->diag = malloc((size_t)(m->nstate ? m->nstate : 1) * sizeof *m->diag);
  m->eslot = malloc((size_t)(8 * m->nelem + 1) * sizeof *m->eslot);
  if (!m->diag || !m->eslot) { rc = oom(err); goto done; }
  for (int r = 0; r < m->nstate; r++) {
    m->diag[r] = -1;
    for (int k = m->rowptr[r]; k < m->rowptr[r + 1]; k++)
      if (m->colind[k] == r) m->diag[r] = k;
  }
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    for (int s = 0; s < 8; s++) m->eslot[8 * e + s] = -1;
    if (el->rigid) continue;
    for (int r = 0; r < 2; r++) {
      if (el->node[r] < 0) continue;
      int row = 2 * m->inertia[el->node[r]].body + 1;
      for (int c = 0; c < 4; c++) {
        int nd = el->node[c % 2];
        if (nd < 0) continue;
        int col = 2 * m->inertia[nd].body + (c >= 2);
        for (int k = m->rowptr[row]; k < m->rowptr[row + 1]; k++)
          if (m->colind[k] == col) { m->eslot[8 * e + 4 * r + c] = k; break; }
      }
    }
  }
done:
  free(cnt);
  free(par);
  free(nb);
  free(nbp);
  free(mark);
  free(comp_rows);
  return rc;
}

int dt_model_build_structure(dtModel *m, dtError *err) {
  int rc = build_bodies(m, err);
  if (!rc) rc = layout(m, err);
  if (!rc) rc = pattern(m, err);
  return rc;
}
