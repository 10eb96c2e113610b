/* dtsim: torques of the rigid and locked elements at the operating point
 * from the same balance as the other elements' (see dt_lin_internal.h):
 * the links are cut leaf by leaf. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "dt_lin_internal.h"

/* Is e a link at the operating point (rigid, or locked by L)? */
static int is_link(const dtLin *L, const dtElem *el, int e) { return el->rigid || L->locked[e]; }

/* The nodes of link e (up to 3, -1: ground or none). */
static void link_nodes(const dtElem *el, int nd[3]) {
  nd[0] = el->node[0];
  nd[1] = el->node[1];
  nd[2] = el->rigid ? el->support : -1;
}

/* Torque of a link on node k (0 from, 1 to, 2 support) per unit T. */
static double link_coef(const dtElem *el, int k) {
  double r = el->rigid ? el->ratio : 1.0;
  return k == 1 ? 1.0 : k == 0 ? -1.0 / r : 1.0 / r - 1.0;
}

/* Inertia u's unresolved link and the node slot u holds in it (-1: none). */
static int open_link(const dtModel *m, const dtLin *L, const int *done, int u, int *slot) {
  for (int q = m->inc_ptr[u]; q < m->inc_ptr[u + 1]; q++) {
    int e = m->inc_elem[q], nd[3];
    const dtElem *el = &m->elem[e];
    if (done[e] || !is_link(L, el, e)) continue;
    link_nodes(el, nd);
    for (int k = 0; k < 3; k++)
      if (nd[k] == u) {
        *slot = k;
        return e;
      }
  }
  return -1;
}

/* Resolve link e from the balance of its node in slot k, and pass its
 * torque to its other nodes (queueing those left with one open link). */
static void resolve(const dtModel *m, int e, int k, double *res, double *T, int *cnt, int *queue, int *nq) {
  const dtElem *el = &m->elem[e];
  int nd[3];
  link_nodes(el, nd);
  T[e] = -res[nd[k]] / link_coef(el, k) + 0.0; /* (no -0) */
  for (int j = 0; j < 3; j++) {
    int v = nd[j];
    if (v < 0 || (j > 0 && v == nd[0]) || (j > 1 && v == nd[1])) continue;
    if (j != k) res[v] += link_coef(el, j) * T[e];
    if (--cnt[v] == 1) queue[(*nq)++] = v;
  }
  res[nd[k]] = 0.0;
}

int dt_lin_link_torques(const dtModel *m, const dtLin *L, double *res, double *T) {
  int N = m->ninertia, E = m->nelem, nq = 0, head = 0;
  int *cnt = calloc((size_t)N + 1, sizeof *cnt), *done = calloc((size_t)E + 1, sizeof *done);
  int *queue = malloc(((size_t)N * 3 + (size_t)E + 1) * sizeof *queue);
  if (!cnt || !done || !queue) {
    free(cnt);
    free(done);
    free(queue);
    return -1;
  }
  int open = 0;
  for (int e = 0; e < E; e++) {
    const dtElem *el = &m->elem[e];
    if (!is_link(L, el, e)) continue;
    int nd[3];
    link_nodes(el, nd);
    for (int k = 0; k < 3; k++)
      if (nd[k] >= 0 && (k == 0 || nd[k] != nd[0]) && (k < 2 || nd[k] != nd[1])) cnt[nd[k]]++;
    T[e] = 0.0;
    open++;
  }
  for (int i = 0; i < N; i++)
    if (cnt[i] == 1) queue[nq++] = i;
  while (open > 0) {
    while (head < nq) {
      int u = queue[head++], k = -1;
      if (cnt[u] != 1) continue;
      int e = open_link(m, L, done, u, &k);
      if (e < 0) continue;
      done[e] = 1;
      open--;
      resolve(m, e, k, res, T, cnt, queue, &nq);
    }
    if (open == 0) break;
    /* a loop of links: the last open locked element carries 0 */
    int cut = -1;
    for (int e = E - 1; e >= 0 && cut < 0; e--)
      if (!done[e] && is_link(L, &m->elem[e], e) && !m->elem[e].rigid) cut = e;
    for (int e = E - 1; e >= 0 && cut < 0; e--)
      if (!done[e] && is_link(L, &m->elem[e], e)) cut = e;
    done[cut] = 1;
    open--;
    int nd[3];
    link_nodes(&m->elem[cut], nd);
    for (int j = 0; j < 3; j++) {
      int v = nd[j];
      if (v < 0 || (j > 0 && v == nd[0]) || (j > 1 && v == nd[1])) continue;
      if (--cnt[v] == 1) queue[nq++] = v;
    }
  }
  free(cnt);
  free(done);
  free(queue);
  return 0;
}
