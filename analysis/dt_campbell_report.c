/* dtsim: the reports of a Campbell analysis (see dt_campbell.h): the table,
 * the JSON file and the plot. */
#include <cjson/cJSON.h>
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "../core/dt_file_write.h"
#include "dt_campbell.h"
#include "dt_linear.h"
#include "dt_plot_xy.h"

static double grid_rpm(const dtCampbell *c, int i) {
  return c->rpm0 + (c->rpm1 - c->rpm0) * i / (c->points - 1);
}

void dt_campbell_print(const dtCampbell *c, FILE *f) {
  fprintf(f, "dtsim campbell: shaft %s, %g to %g rpm, operating point at %g x the mean loads\n", c->shaft,
          c->rpm0, c->rpm1, c->load_scale);
  if (c->fgrid)
    fprintf(f,
            "load law: mean loads x %g x (rpm / %g)^%g; natural frequencies at %g rpm (they move "
            "with the load; %s):\n",
            c->load_scale, c->rpm_ref, c->load_exp, fmin(fmax(c->rpm_ref, c->rpm0), c->rpm1),
            c->method[0] ? c->method : "dt_modes");
  else
    fprintf(f,
            "natural frequencies at the operating point (constant with speed for the linearised "
            "model; %s):\n",
            c->method[0] ? c->method : "dt_modes");
  fprintf(f, "%6s %14s %10s  %s\n", "mode", "f [Hz]", "zeta", "governed by");
  for (int k = 0; k < c->nmode; k++) {
    char z[32];
    fprintf(f, "%6d %14.6g %10s  %s%s\n", c->mode[k].index, c->mode[k].freq_hz,
            dt_zeta_text(c->mode[k].zeta, z, sizeof z), c->mode[k].govern_name,
            c->mode[k].left_out == DT_CAMPBELL_OVERDAMPED ? " (overdamped: no interference)"
            : c->mode[k].left_out                         ? " (damped above --max-zeta: no interference)"
                                                          : "");
  }
  if (c->nmode == 0) fprintf(f, "  (no elastic mode: the model has no elastic coupling)\n");
  fprintf(f, "excitation orders (per revolution of %s):", c->shaft);
  for (int q = 0; q < c->norder; q++) fprintf(f, "%s %s", q ? "," : "", c->ord[q].label);
  fputc('\n', f);
  for (int q = 0; q < c->norder; q++)
    if (c->ord[q].elem >= 0 || c->ord[q].load >= 0)
      fprintf(f, "  %s = order %.6g\n", c->ord[q].label, c->ord[q].order);
  for (int k = 0; k < c->nnote; k++) fprintf(f, "note: %s\n", c->note[k]);
  fprintf(f, "\ninterference points (%d; modes with zeta < %g):\n", c->npoint, c->max_zeta);
  fprintf(f, "%12s %12s %-18s %6s %14s  %s\n", "rpm", "order", "label", "mode", "f [Hz]", "governed by");
  for (int p = 0; p < c->npoint; p++) {
    const dtCampbellPoint *pt = &c->pt[p];
    fprintf(f, "%12.6g %12.6g %-18s %6d %14.6g  %s\n", pt->rpm, c->ord[pt->order].order,
            c->ord[pt->order].label, c->mode[pt->mode].index, pt->freq_hz, c->mode[pt->mode].govern_name);
  }
  if (!c->npoint) fprintf(f, "  none in %g..%g rpm\n", c->rpm0, c->rpm1);
}

static void add_num(cJSON *o, const char *k, double v) {
  if (isfinite(v))
    cJSON_AddNumberToObject(o, k, v);
  else
    cJSON_AddNullToObject(o, k);
}

int dt_campbell_write_json(const dtCampbell *c, const char *path, dtError *err) {
  cJSON *j = cJSON_CreateObject();
  if (!j) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  cJSON_AddStringToObject(j, "shaft", c->shaft);
  cJSON *r = cJSON_AddArrayToObject(j, "rpm_range");
  cJSON_AddItemToArray(r, cJSON_CreateNumber(c->rpm0));
  cJSON_AddItemToArray(r, cJSON_CreateNumber(c->rpm1));
  add_num(j, "load_scale", c->load_scale);
  add_num(j, "max_zeta", c->max_zeta);
  if (c->fgrid) {
    cJSON *law = cJSON_AddObjectToObject(j, "load_law");
    add_num(law, "exponent", c->load_exp);
    add_num(law, "rpm_ref", c->rpm_ref);
  }
  cJSON_AddStringToObject(j, "method", c->method);
  cJSON *ma = cJSON_AddArrayToObject(j, "modes");
  for (int k = 0; k < c->nmode; k++) {
    cJSON *o = cJSON_CreateObject();
    cJSON_AddNumberToObject(o, "mode", c->mode[k].index);
    add_num(o, "freq_hz", c->mode[k].freq_hz);
    add_num(o, "zeta", c->mode[k].zeta);
    cJSON_AddBoolToObject(o, "interference", !c->mode[k].left_out);
    if (c->mode[k].govern >= 0)
      cJSON_AddStringToObject(o, "govern", c->mode[k].govern_name);
    else
      cJSON_AddNullToObject(o, "govern");
    if (c->fgrid) {
      cJSON *fa = cJSON_AddArrayToObject(o, "freq_hz_by_rpm");
      for (int i = 0; i < c->points; i++) {
        double v = c->fgrid[(size_t)k * c->points + i];
        cJSON_AddItemToArray(fa, isfinite(v) ? cJSON_CreateNumber(v) : cJSON_CreateNull());
      }
    }
    cJSON_AddItemToArray(ma, o);
  }
  cJSON *rpm = cJSON_AddArrayToObject(j, "rpm");
  for (int i = 0; i < c->points; i++)
    cJSON_AddItemToArray(rpm, cJSON_CreateNumber(c->rpm0 + (c->rpm1 - c->rpm0) * i / (c->points - 1)));
  cJSON *oa = cJSON_AddArrayToObject(j, "orders");
  for (int q = 0; q < c->norder; q++) {
    cJSON *o = cJSON_CreateObject();
    cJSON_AddStringToObject(o, "label", c->ord[q].label);
    add_num(o, "order", c->ord[q].order);
    cJSON_AddStringToObject(o, "source",
                            c->ord[q].elem >= 0   ? "mesh"
                            : c->ord[q].load >= 0 ? "load"
                                                  : "user");
    if (c->ord[q].elem >= 0) cJSON_AddNumberToObject(o, "harmonic", c->ord[q].harmonic);
    cJSON *fa = cJSON_AddArrayToObject(o, "freq_hz");
    for (int i = 0; i < c->points; i++)
      cJSON_AddItemToArray(fa, cJSON_CreateNumber(c->ord[q].order / 60.0 *
                                                  (c->rpm0 + (c->rpm1 - c->rpm0) * i / (c->points - 1))));
    cJSON_AddItemToArray(oa, o);
  }
  cJSON *pa = cJSON_AddArrayToObject(j, "interference");
  for (int p = 0; p < c->npoint; p++) {
    const dtCampbellPoint *pt = &c->pt[p];
    cJSON *o = cJSON_CreateObject();
    add_num(o, "rpm", pt->rpm);
    add_num(o, "order", c->ord[pt->order].order);
    cJSON_AddStringToObject(o, "label", c->ord[pt->order].label);
    cJSON_AddNumberToObject(o, "mode", c->mode[pt->mode].index);
    add_num(o, "freq_hz", pt->freq_hz);
    if (c->mode[pt->mode].govern >= 0)
      cJSON_AddStringToObject(o, "govern", c->mode[pt->mode].govern_name);
    else
      cJSON_AddNullToObject(o, "govern");
    cJSON_AddItemToArray(pa, o);
  }
  cJSON *na = cJSON_AddArrayToObject(j, "notes");
  for (int k = 0; k < c->nnote; k++) cJSON_AddItemToArray(na, cJSON_CreateString(c->note[k]));
  char *txt = cJSON_Print(j);
  cJSON_Delete(j);
  if (!txt) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  int rc = dt_file_write_line(path, txt, err);
  free(txt);
  return rc;
}

int dt_campbell_plot(const dtCampbell *c, const char *dir, dtError *err) {
  struct stat sb;
  if (stat(dir, &sb) != 0 && mkdir(dir, 0777) != 0)
    return dt_error_set(err, DT_ERR_IO, dir, 0, 0, NULL, "cannot create directory '%s': %s", dir,
                        strerror(errno));
  if (stat(dir, &sb) == 0 && !S_ISDIR(sb.st_mode))
    return dt_error_set(err, DT_ERR_IO, dir, 0, 0, NULL, "'%s' is not a directory", dir);
  /* frequency axis: the modes that are crossed (at least the lowest three), else the rays */
  double ftop = 0.0, fray = 0.0;
  for (int k = 0; k < c->nmode; k++) {
    int hit = k < 3;
    for (int p = 0; p < c->npoint; p++) hit |= c->pt[p].mode == k;
    if (hit) ftop = fmax(ftop, c->mode[k].freq_hz);
    if (hit && c->fgrid)
      for (int i = 0; i < c->points; i++) ftop = fmax(ftop, c->fgrid[(size_t)k * c->points + i]);
  }
  for (int q = 0; q < c->norder; q++) fray = fmax(fray, c->ord[q].order * c->rpm1 / 60.0);
  if (!(ftop > 0)) ftop = fray;
  if (!(ftop > 0)) ftop = 1.0;
  ftop *= 1.15;
  int ns = c->nmode + c->norder + 1;
  dtPlotSeries *s = calloc((size_t)ns, sizeof *s);
  double *buf = malloc((size_t)(4 * (c->nmode + c->norder) + 2 * c->npoint + 2 +
                                (c->fgrid ? 2 * (size_t)c->nmode * c->points : 0)) *
                       sizeof *buf);
  char(*lab)[200] = calloc((size_t)ns, sizeof *lab);
  if (!s || !buf || !lab) {
    free(s);
    free(buf);
    free(lab);
    return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  }
  int n = 0;
  double *b = buf;
  for (int k = 0; k < c->nmode && c->fgrid; k++) {
    double lo = HUGE_VAL;
    for (int i = 0; i < c->points; i++) {
      b[i] = grid_rpm(c, i);
      b[c->points + i] = c->fgrid[(size_t)k * c->points + i];
      if (isfinite(b[c->points + i]) && b[c->points + i] < lo) lo = b[c->points + i];
    }
    if (!(lo <= ftop)) continue;
    snprintf(lab[n], sizeof lab[0], "mode %d (%s)", c->mode[k].index, c->mode[k].govern_name);
    s[n] = (dtPlotSeries){.n = c->points,
                          .x = b,
                          .y = b + c->points,
                          .label = lab[n],
                          .style = DT_PLOT_DASHED,
                          .color = c->mode[k].color};
    n++;
    b += 2 * c->points;
  }
  for (int k = 0; k < c->nmode && !c->fgrid; k++) {
    if (c->mode[k].freq_hz > ftop) continue;
    b[0] = c->rpm0;
    b[1] = c->rpm1;
    b[2] = b[3] = c->mode[k].freq_hz;
    snprintf(lab[n], sizeof lab[0], "mode %d %.4g Hz (%s)", c->mode[k].index, c->mode[k].freq_hz,
             c->mode[k].govern_name);
    s[n] = (dtPlotSeries){
        .n = 2, .x = b, .y = b + 2, .label = lab[n], .style = DT_PLOT_DASHED, .color = c->mode[k].color};
    n++;
    b += 4;
  }
  for (int q = 0; q < c->norder; q++) {
    b[0] = c->rpm0;
    b[1] = c->rpm1;
    b[2] = c->ord[q].order * c->rpm0 / 60.0;
    b[3] = c->ord[q].order * c->rpm1 / 60.0;
    if (c->ord[q].elem >= 0)
      snprintf(lab[n], sizeof lab[0], "%s (order %.4g)", c->ord[q].label, c->ord[q].order);
    else if (c->ord[q].load >= 0)
      snprintf(lab[n], sizeof lab[0], "%s", c->ord[q].label);
    else
      snprintf(lab[n], sizeof lab[0], "order %s", c->ord[q].label);
    s[n] = (dtPlotSeries){.n = 2,
                          .x = b,
                          .y = b + 2,
                          .label = lab[n],
                          .style = c->ord[q].harmonic == 2 ? DT_PLOT_DASHDOT : DT_PLOT_LINE,
                          .color = c->ord[q].color};
    n++;
    b += 4;
  }
  if (c->npoint) {
    for (int p = 0; p < c->npoint; p++) {
      b[p] = c->pt[p].rpm;
      b[c->npoint + p] = c->pt[p].freq_hz;
    }
    s[n] = (dtPlotSeries){.n = c->npoint,
                          .x = b,
                          .y = b + c->npoint,
                          .label = "interference",
                          .style = DT_PLOT_MARKS,
                          .color = 6};
    n++;
  }
  char path[2048], title[400];
  snprintf(path, sizeof path, "%s/campbell.png", dir);
  snprintf(title, sizeof title, "Campbell diagram, orders of shaft %s", c->shaft);
  char xl[200];
  snprintf(xl, sizeof xl, "speed of %s [rpm]", c->shaft);
  dtPlotFrame fr = {.title = title,
                    .xlabel = xl,
                    .ylabel = "frequency [Hz]",
                    .fixed_x = 1,
                    .xmin = c->rpm0,
                    .xmax = c->rpm1,
                    .fixed_y = 1,
                    .ymin = 0.0,
                    .ymax = ftop,
                    .legend_outside = 1};
  int rc = dt_plot_xy(path, &fr, n, s, err);
  free(s);
  free(buf);
  free(lab);
  return rc;
}
