/* dtsim: writers of the operating point and modes (analysis/dt_modes_write.h):
 * the tables and JSON of `dtsim modes`, and the mode-shape plot.  Moved from
 * cli/cmd_modes.c; the bytes written are unchanged.  What an element shows
 * as its contact comes from its type's `contact` field, never its name. */
#include <cjson/cJSON.h>
#include <math.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../elements/dt_element.h"
#include "../core/dt_file_write.h"
#include "dt_plot_modes.h"
#include "dt_modes_write.h"
#include "dt_plot.h"

/* 0, or DT_ERR_IO when out has seen a write error. */
static int written(FILE *out, dtError *err) {
  fflush(out); /* a full device shows only when the buffer is written */
  return ferror(out) ? dt_error_set(err, DT_ERR_IO, NULL, 0, 0, NULL, "cannot write the table: %s", strerror(errno ? errno : EIO)) : 0;
}

static const char *kind_name(int k) {
  return k == DT_OP_STATIC ? "static" : k == DT_OP_STEADY ? "steady" : "accelerating";
}

static cJSON *num_or_null(double x) { return isfinite(x) ? cJSON_CreateNumber(x) : cJSON_CreateNull(); }

static cJSON *op_json(const dtModel *m, const dtOpPoint *op) {
  cJSON *o = cJSON_CreateObject();
  cJSON *comps = cJSON_AddArrayToObject(o, "components");
  for (int c = 0; c < op->ncomp; c++) {
    cJSON *jc = cJSON_CreateObject();
    cJSON_AddStringToObject(jc, "kind", kind_name(op->comp_kind[c]));
    cJSON_AddStringToObject(jc, "reference", m->inertia[op->comp_ref[c]].name);
    cJSON_AddNumberToObject(jc, "speed", op->comp_speed[c]);
    cJSON_AddNumberToObject(jc, "accel", op->comp_accel[c]);
    cJSON *mem = cJSON_AddArrayToObject(jc, "inertias");
    for (int i = 0; i < m->ninertia; i++)
      if (op->comp_of[i] == c) cJSON_AddItemToArray(mem, cJSON_CreateString(m->inertia[i].name));
    cJSON_AddItemToArray(comps, jc);
  }
  cJSON *els = cJSON_AddObjectToObject(o, "elements");
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    cJSON *je = cJSON_CreateObject();
    cJSON_AddStringToObject(je, "type", el->type->name);
    cJSON_AddNumberToObject(je, "torque", op->torque[e]);
    cJSON_AddNumberToObject(je, "rel", op->rel[e]);
    if (!el->rigid && el->type->contact == DT_CONTACT_TEETH)
      cJSON_AddItemToObject(je, "teeth_in_contact", num_or_null(op->contact[e]));
    else if (!el->rigid && el->type->contact == DT_CONTACT_FLANK)
      cJSON_AddStringToObject(je, "contact", op->contact[e] > 0 ? "contact" : "separated");
    if (el->rigid)
      cJSON_AddStringToObject(je, "state", "rigid");
    else if (el->stickslip)
      cJSON_AddStringToObject(je, "state", op->locked[e] ? "locked" : "slipping");
    cJSON_AddItemToObject(els, el->name, je);
  }
  cJSON_AddNumberToObject(o, "iterations", op->iterations);
  cJSON_AddNumberToObject(o, "residual", op->residual);
  return o;
}

static cJSON *modes_json(const dtModel *m, const dtModes *md) {
  cJSON *a = cJSON_CreateArray();
  for (int k = 0; k < md->nmodes; k++) {
    cJSON *jm = cJSON_CreateObject();
    /* elastic modes numbered from 1 (as compare and campbell); rigid-body: null */
    if (md->number[k] > 0)
      cJSON_AddNumberToObject(jm, "mode", md->number[k]);
    else
      cJSON_AddNullToObject(jm, "mode");
    cJSON_AddNumberToObject(jm, "position", k + 1);
    cJSON_AddNumberToObject(jm, "freq_hz", md->freq_hz[k]);
    cJSON_AddBoolToObject(jm, "rigid", md->rigid[k]);
    cJSON_AddItemToObject(jm, "damped_freq_hz", num_or_null(md->dfreq_hz[k]));
    cJSON_AddItemToObject(jm, "zeta", num_or_null(md->zeta[k]));
    if (k < md->nshape) {
      int g = md->govern[k];
      if (g >= 0)
        cJSON_AddStringToObject(jm, "governing_element", m->elem[g].name);
      else
        cJSON_AddNullToObject(jm, "governing_element");
      cJSON *es = cJSON_AddObjectToObject(jm, "energy_share");
      for (int e = 0; e < md->nelem; e++)
        if (md->energy[(size_t)k * md->nelem + e] > 0)
          cJSON_AddNumberToObject(es, m->elem[e].name, md->energy[(size_t)k * md->nelem + e]);
      cJSON *sh = cJSON_AddObjectToObject(jm, "shape");
      for (int i = 0; i < md->ninertia; i++)
        cJSON_AddNumberToObject(sh, m->inertia[i].name, md->shape[(size_t)k * md->ninertia + i]);
    }
    cJSON_AddItemToArray(a, jm);
  }
  return a;
}

int dt_op_print(const dtModel *m, const dtOpPoint *op, double scale, FILE *out, dtError *err) {
  fprintf(out, "operating point (mean loads x %g): %d iterations, torque residual %.3g N.m\n", scale,
          op->iterations, op->residual);
  for (int c = 0; c < op->ncomp; c++) {
    const char *ref = m->inertia[op->comp_ref[c]].name;
    if (op->comp_kind[c] == DT_OP_STATIC)
      fprintf(out, "  component %d (%s ...): static equilibrium\n", c + 1, ref);
    else if (op->comp_kind[c] == DT_OP_STEADY && op->comp_speed[c] == 0.0)
      fprintf(out, "  component %d (%s ...): at rest (no mean drive against its drag)\n", c + 1, ref);
    else if (op->comp_kind[c] == DT_OP_STEADY)
      fprintf(out, "  component %d (%s ...): steady rotation, %s at %.6g rad/s (%.6g rpm)\n", c + 1, ref, ref,
              op->comp_speed[c], op->comp_speed[c] * 30 / M_PI);
    else if (op->comp_accel[c] == 0.0)
      fprintf(out, "  component %d (%s ...): free, no net load\n", c + 1, ref);
    else
      fprintf(out,
              "  component %d (%s ...): uniform acceleration, %s at %.6g rad/s^2 (no drag balances "
              "the drive)\n",
              c + 1, ref, ref, op->comp_accel[c]);
  }
  fprintf(out, "  %-16s %-15s %14s %14s  %s\n", "element", "type", "torque [N.m]", "rel [rad|m]", "contact");
  for (int e = 0; e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    char ct[64] = "";
    if (el->rigid)
      snprintf(ct, sizeof ct, "rigid");
    else if (el->type->contact == DT_CONTACT_TEETH)
      snprintf(ct, sizeof ct, "%g teeth", op->contact[e]);
    else if (el->type->contact == DT_CONTACT_FLANK)
      snprintf(ct, sizeof ct, "%s", op->contact[e] > 0 ? "in contact" : "separated");
    else if (el->stickslip)
      snprintf(ct, sizeof ct, "%s", op->locked[e] ? "locked" : "slipping");
    fprintf(out, "  %-16s %-15s %14.6g %14.6g  %s\n", el->name, el->type->name, op->torque[e], op->rel[e],
            ct);
  }
  return written(out, err);
}

int dt_modes_print(const dtModel *m, const dtModes *md, int limit, FILE *out, dtError *err) {
  fprintf(out, "modes: %d coordinates, %s; damping: %s\n", md->n, md->method, md->damped_method);
  if (md->nrigid)
    fprintf(out, "  %d rigid-body mode%s at 0 Hz (listed apart; elastic modes are numbered from 1)\n",
            md->nrigid, md->nrigid == 1 ? "" : "s");
  fprintf(out, "  %4s %14s %14s %10s  %s\n", "mode", "f [Hz]", "f_d [Hz]", "zeta",
          "governed by (energy share)");
  for (int k = 0; k < md->nmodes && k < limit; k++) {
    if (md->rigid[k]) continue;
    char gov[160] = "", fd[32], z[32];
    if (k < md->nshape && md->govern[k] >= 0)
      snprintf(gov, sizeof gov, "%s (%.0f %%)", m->elem[md->govern[k]].name,
               100 * md->energy[(size_t)k * md->nelem + md->govern[k]]);
    fprintf(out, "  %4d %14.6g %14s %10s  %s\n", md->number[k], md->freq_hz[k],
            dt_modes_fd_text(md, k, fd, sizeof fd), dt_zeta_text(md->zeta[k], z, sizeof z), gov);
  }
  if (md->nmodes > limit) fprintf(out, "  ... %d more modes (see --json)\n", md->nmodes - limit);
  if (md->note[0]) fprintf(out, "note: %s\n", md->note);
  return written(out, err);
}

int dt_modes_plot_shapes(const char *dir, const dtModel *m, const dtModes *md, dtError *err) {
  char path[4096];
  snprintf(path, sizeof path, "%s/mode_shapes.png", dir);
  return dt_plot_mode_shapes(path, m, md, err);
}

int dt_modes_write_json(const char *path, const char *model, const dtModel *m, const dtOpPoint *op,
                        const dtModes *md, double scale, dtError *err) {
  cJSON *root = cJSON_CreateObject();
  cJSON_AddStringToObject(root, "model", model);
  cJSON_AddNumberToObject(root, "load_scale", scale);
  cJSON_AddItemToObject(root, "operating_point", op_json(m, op));
  cJSON_AddStringToObject(root, "method", md->method);
  cJSON_AddStringToObject(root, "damped_method", md->damped_method);
  cJSON_AddItemToObject(root, "modes", modes_json(m, md));
  if (md->note[0]) cJSON_AddItemToArray(cJSON_AddArrayToObject(root, "notes"), cJSON_CreateString(md->note));
  char *text = cJSON_Print(root);
  cJSON_Delete(root);
  int rc = text ? dt_file_write_text(path, text, err)
                : dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory for '%s'", path);
  free(text);
  return rc;
}
