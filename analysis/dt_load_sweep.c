/* dtsim: the load sweep of `dtsim modes --load-sweep` (analysis/dt_modes_write.h):
 * operating point and modes at a range of mean-load scales, its table, JSON
 * and plot.  Moved from cli/cmd_modes.c; the bytes written are unchanged.
 * The elements shown are those whose type counts engaged teeth
 * (DT_CONTACT_TEETH in the element table: splines), never found by name. */
#include <cjson/cJSON.h>
#include <math.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../elements/dt_element.h"
#include "../core/dt_file_write.h"
#include "dt_modes_write.h"
#include "dt_plot.h"

static cJSON *num_or_null(double x) { return isfinite(x) ? cJSON_CreateNumber(x) : cJSON_CreateNull(); }

static int counts_teeth(const dtModel *m, int e) { return m->elem[e].type->contact == DT_CONTACT_TEETH; }

void dt_load_sweep_free(dtLoadSweep *ls) {
  if (!ls) return;
  free(ls->scale);
  free(ls->torque);
  free(ls->contact);
  free(ls->nmodes);
  free(ls->freq);
  free(ls->rigid);
  dt_mode_track_free(&ls->trk);
  memset(ls, 0, sizeof *ls);
}

static int alloc_sweep(dtLoadSweep *ls, int np, int nelem, int nmax, dtError *err) {
  ls->np = np;
  ls->nelem = nelem;
  ls->nmax = nmax;
  ls->scale = calloc((size_t)np, sizeof *ls->scale);
  ls->torque = calloc((size_t)np * (size_t)nelem + 1, sizeof *ls->torque);
  ls->contact = calloc((size_t)np * (size_t)nelem + 1, sizeof *ls->contact);
  ls->nmodes = calloc((size_t)np, sizeof *ls->nmodes);
  ls->freq = calloc((size_t)np * (size_t)nmax + 1, sizeof *ls->freq);
  ls->rigid = calloc((size_t)np * (size_t)nmax + 1, sizeof *ls->rigid);
  if (ls->scale && ls->torque && ls->contact && ls->nmodes && ls->freq && ls->rigid) return 0;
  return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory for a load sweep of %d points",
                      np);
}

/* Keep point k of the sweep and print its table row on out (if any). */
static void keep_point(const dtModel *m, const dtOpPoint *op, const dtModes *md, int k, FILE *out,
                       dtLoadSweep *ls) {
  int np = ls->np;
  if (out) fprintf(out, "  %8.4g", ls->scale[k]);
  for (int e = 0; e < m->nelem; e++) {
    ls->torque[(size_t)k * ls->nelem + e] = op->torque[e];
    ls->contact[(size_t)k * ls->nelem + e] = op->contact[e];
    if (out && counts_teeth(m, e)) fprintf(out, " %12.5g %6g", op->torque[e], op->contact[e]);
  }
  if (out) fprintf(out, " ");
  ls->nmodes[k] = md->nmodes < ls->nmax ? md->nmodes : ls->nmax;
  for (int q = 0; q < ls->nmax; q++) {
    ls->freq[(size_t)q * np + k] = q < md->nmodes ? md->freq_hz[q] : NAN;
    ls->rigid[(size_t)q * np + k] = q < md->nmodes && md->rigid[q];
    if (out && q < md->nmodes && !md->rigid[q] && q < 12) fprintf(out, " %.5g", md->freq_hz[q]);
  }
  if (out) fprintf(out, "\n");
}

int dt_load_sweep(const dtModel *m, double a, double b, double step, const dtOpOptions *oo,
                  const dtModesOptions *mo, FILE *out, dtLoadSweep *ls, dtError *err) {
  memset(ls, 0, sizeof *ls);
  int np = (int)floor((b - a) / step * (1 + 1e-12) + 1e-9) + 1;
  if (out) {
    fprintf(out, "load sweep: natural frequencies [Hz] of the non-rigid modes against the mean-load scale\n");
    fprintf(out, "  %8s", "scale");
    for (int e = 0; e < m->nelem; e++)
      if (counts_teeth(m, e)) fprintf(out, " %12s %6s", m->elem[e].name, "teeth");
    fprintf(out, "  frequencies [Hz]\n");
  }
  /* at most one mode per body (locks remove some) */
  int rc = alloc_sweep(ls, np, m->nelem, m->nbody, err);
  if (rc == 0) rc = dt_mode_track_init(&ls->trk, m, np, err);
  dtOpPoint op = {0};
  dtModes md = {0};
  for (int k = 0; k < np && rc == 0; k++) {
    dtOpOptions o = *oo;
    o.load_scale = ls->scale[k] = a + k * step;
    dt_op_free(&op);
    dt_modes_free(&md);
    rc = dt_operating_point(m, &o, &op, err);
    if (rc == 0) rc = dt_modes(m, &op, mo, &md, err);
    if (rc == 0) keep_point(m, &op, &md, k, out, ls);
    if (rc == 0) rc = dt_mode_track_add(&ls->trk, &op, &md, ls->scale[k], err);
  }
  dt_op_free(&op);
  dt_modes_free(&md);
  if (out) fflush(out);
  if (rc == 0 && out && ferror(out))
    rc = dt_error_set(err, DT_ERR_IO, NULL, 0, 0, NULL, "cannot write the table: %s", strerror(errno ? errno : EIO));
  return rc;
}

int dt_load_sweep_write_json(const char *path, const char *model, const dtModel *m, const dtLoadSweep *ls,
                             dtError *err) {
  cJSON *root = cJSON_CreateObject();
  cJSON_AddStringToObject(root, "model", model);
  cJSON *arr = cJSON_AddArrayToObject(root, "load_sweep");
  int np = ls->np;
  for (int k = 0; k < np; k++) {
    cJSON *pt = cJSON_CreateObject();
    cJSON_AddNumberToObject(pt, "load_scale", ls->scale[k]);
    cJSON *st = cJSON_AddObjectToObject(pt, "spline_torque"),
          *tc = cJSON_AddObjectToObject(pt, "teeth_in_contact");
    for (int e = 0; e < m->nelem; e++)
      if (counts_teeth(m, e)) {
        cJSON_AddNumberToObject(st, m->elem[e].name, ls->torque[(size_t)k * ls->nelem + e]);
        cJSON_AddItemToObject(tc, m->elem[e].name, num_or_null(ls->contact[(size_t)k * ls->nelem + e]));
      }
    cJSON *fa = cJSON_AddArrayToObject(pt, "freq_hz");
    for (int q = 0; q < ls->nmodes[k]; q++) {
      size_t i = (size_t)q * np + k;
      cJSON_AddItemToArray(fa, num_or_null(ls->rigid[i] ? 0.0 : ls->freq[i]));
    }
    cJSON_AddItemToArray(arr, pt);
  }
  char *text = cJSON_Print(root);
  cJSON_Delete(root);
  int rc = text ? dt_file_write_text(path, text, err)
                : dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory for '%s'", path);
  free(text);
  return rc;
}

int dt_load_sweep_plot(const char *dir, const dtModel *m, const dtLoadSweep *ls, dtError *err) {
  /* each line follows one mode by its shape and breaks where a contact
   * change makes its frequency step (dt_plot_modes.c) */
  if (ls->trk.ntrack <= 0) return 0;
  char path[4096];
  snprintf(path, sizeof path, "%s/load_sweep.png", dir);
  return dt_mode_track_plot(&ls->trk, m, path, err);
}
