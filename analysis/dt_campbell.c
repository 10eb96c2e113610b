/* dtsim: Campbell diagram (see dt_campbell.h): modes at the operating point,
 * user and mesh orders, interference points, table, JSON and plot. */
#include "dt_campbell.h"

#include <cjson/cJSON.h>
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "../elements/dt_element.h"
#include "dt_linear.h"
#include "dt_plot_xy.h"

static int add_note(dtCampbell *c, const char *fmt, const char *a, const char *b) {
  char (*nn)[300] = realloc(c->note, (size_t)(c->nnote + 1) * sizeof *nn);
  if (!nn) return DT_ERR_MEMORY;
  c->note = nn;
  snprintf(c->note[c->nnote++], sizeof c->note[0], fmt, a, b);
  return 0;
}

static int cmp_point(const void *a, const void *b) {
  const dtCampbellPoint *p = a, *q = b;
  if (p->rpm != q->rpm) return p->rpm < q->rpm ? -1 : 1;
  return p->order != q->order ? p->order - q->order : p->mode - q->mode;
}

int dt_campbell_points(dtCampbell *c, dtError *err) {
  free(c->pt);
  c->pt = NULL;
  c->npoint = 0;
  size_t cap = (size_t)(c->norder ? c->norder : 1) * (size_t)(c->nmode ? c->nmode : 1);
  c->pt = malloc(cap * sizeof *c->pt);
  if (!c->pt) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  for (int q = 0; q < c->norder; q++) {
    if (!(c->ord[q].order > 0)) continue;
    for (int k = 0; k < c->nmode; k++) {
      double f = c->mode[k].freq_hz;
      if (!(f > 0)) continue;
      double rpm = 60.0 * f / c->ord[q].order;
      if (rpm < c->rpm0 || rpm > c->rpm1) continue;
      c->pt[c->npoint++] = (dtCampbellPoint){.rpm = rpm, .freq_hz = f, .order = q, .mode = k};
    }
  }
  qsort(c->pt, (size_t)c->npoint, sizeof *c->pt, cmp_point);
  return 0;
}

/* User orders, then every gear mesh's order (and 2x) referred to the shaft. */
static int build_orders(const dtModel *m, const dtCampbellOptions *o, int shaft, dtCampbell *c,
                        dtError *err) {
  int nmesh = 0;
  for (int e = 0; e < m->nelem; e++)
    if (o->mesh_orders && m->elem[e].type->excite_order) nmesh++;
  c->ord = calloc((size_t)(o->norders + 2 * nmesh + 1), sizeof *c->ord);
  double *ratio = calloc((size_t)m->ninertia, sizeof *ratio);
  if (!c->ord || !ratio) {
    free(ratio);
    return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  }
  for (int k = 0; k < o->norders; k++) {
    dtCampbellOrder *q = &c->ord[c->norder++];
    q->order = o->orders[k];
    q->elem = -1;
    snprintf(q->label, sizeof q->label, "%.6g", o->orders[k]);
  }
  int rc = 0;
  if (nmesh) rc = dt_speed_ratios(m, shaft, ratio, err);
  for (int e = 0; !rc && nmesh && e < m->nelem; e++) {
    const dtElem *el = &m->elem[e];
    if (!el->type->excite_order) continue;
    double z = el->type->excite_order(el);
    if (!(z > 0)) continue;
    int from = el->node[0];
    double r = from >= 0 ? fabs(ratio[from]) : 0.0;
    if (!(r > 0)) {
      rc = add_note(c, "%s: its 'from' inertia does not turn with shaft '%s' in steady "
                    "rotation: no mesh order", el->name, m->inertia[shaft].name);
      continue;
    }
    for (int h = 1; h <= 2; h++) {
      dtCampbellOrder *q = &c->ord[c->norder++];
      q->order = h * z * r;
      q->elem = e;
      q->harmonic = h;
      if (h == 1) snprintf(q->label, sizeof q->label, "%s mesh", el->name);
      else snprintf(q->label, sizeof q->label, "%s mesh x2", el->name);
    }
  }
  free(ratio);
  if (rc == DT_ERR_MEMORY) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  return rc;
}

int dt_campbell(const dtModel *m, const dtCampbellOptions *o, dtCampbell *c, dtError *err) {
  memset(c, 0, sizeof *c);
  if (!o) return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "campbell: no options");
  if (!(isfinite(o->rpm0) && isfinite(o->rpm1) && o->rpm0 >= 0 && o->rpm1 > o->rpm0))
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL,
                        "campbell: the speed range must be 0 <= rpm0 < rpm1, got %g:%g", o->rpm0,
                        o->rpm1);
  for (int k = 0; k < o->norders; k++)
    if (!(isfinite(o->orders[k]) && o->orders[k] > 0))
      return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL,
                          "campbell: order %d is %g; orders must be > 0", k + 1, o->orders[k]);
  if (o->points < 0 || o->points > 100000)
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL,
                        "campbell: points must be between 2 and 100000, got %d", o->points);
  double ls = o->load_scale != 0 ? o->load_scale : 1.0;
  if (!isfinite(ls))
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL, "campbell: load scale must be finite");
  int shaft = o->shaft >= 0 ? o->shaft : m->init_at;
  if (shaft < 0 || shaft >= m->ninertia) shaft = 0;
  snprintf(c->shaft, sizeof c->shaft, "%s", m->inertia[shaft].name);
  c->rpm0 = o->rpm0;
  c->rpm1 = o->rpm1;
  c->load_scale = ls;
  c->points = o->points >= 2 ? o->points : 61;
  int rc = build_orders(m, o, shaft, c, err);
  if (rc) return rc;
  if (c->norder == 0)
    return dt_error_set(err, DT_ERR_INPUT, NULL, 0, 0, NULL,
                        "campbell: no excitation orders (give orders; the model has no gear mesh "
                        "with teeth_from%s)", o->mesh_orders ? "" : ", and mesh orders are off");

  dtOpOptions oo = {.load_scale = ls, .speed = NAN};
  dtOpPoint op;
  dtModes md;
  memset(&op, 0, sizeof op);
  memset(&md, 0, sizeof md);
  dtModesOptions mo = {0};
  rc = dt_operating_point(m, &oo, &op, err);
  if (!rc) rc = dt_modes(m, &op, &mo, &md, err);
  if (!rc) {
    snprintf(c->method, sizeof c->method, "%s", md.method);
    c->mode = calloc((size_t)(md.nmodes ? md.nmodes : 1), sizeof *c->mode);
    if (!c->mode) rc = dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
    for (int k = 0; !rc && k < md.nmodes; k++) {
      if (md.rigid[k]) continue;
      dtCampbellMode *q = &c->mode[c->nmode++];
      q->index = c->nmode;
      q->freq_hz = md.freq_hz[k];
      q->zeta = md.zeta ? md.zeta[k] : NAN;
      q->govern = (k < md.nshape && md.govern) ? md.govern[k] : -1;
      snprintf(q->govern_name, sizeof q->govern_name, "%s",
               q->govern >= 0 && q->govern < m->nelem ? m->elem[q->govern].name : "-");
    }
  }
  dt_modes_free(&md);
  dt_op_free(&op);
  if (!rc) rc = dt_campbell_points(c, err);
  return rc;
}

void dt_campbell_free(dtCampbell *c) {
  if (!c) return;
  free(c->ord);
  free(c->mode);
  free(c->pt);
  free(c->note);
  memset(c, 0, sizeof *c);
}

/* ------------------------------------------------------------ reports */

void dt_campbell_print(const dtCampbell *c, FILE *f) {
  fprintf(f, "dtsim campbell: shaft %s, %g to %g rpm, operating point at %g x the mean loads\n",
          c->shaft, c->rpm0, c->rpm1, c->load_scale);
  fprintf(f, "natural frequencies at the operating point (constant with speed for the linearised "
          "model; %s):\n", c->method[0] ? c->method : "dt_modes");
  fprintf(f, "%6s %14s %10s  %s\n", "mode", "f [Hz]", "zeta", "governed by");
  for (int k = 0; k < c->nmode; k++)
    fprintf(f, "%6d %14.6g %10.4g  %s\n", c->mode[k].index, c->mode[k].freq_hz, c->mode[k].zeta,
            c->mode[k].govern_name);
  if (c->nmode == 0) fprintf(f, "  (no elastic mode: the model has no elastic coupling)\n");
  fprintf(f, "excitation orders (per revolution of %s):", c->shaft);
  for (int q = 0; q < c->norder; q++) fprintf(f, "%s %s", q ? "," : "", c->ord[q].label);
  fputc('\n', f);
  for (int q = 0; q < c->norder; q++)
    if (c->ord[q].elem >= 0)
      fprintf(f, "  %s = order %.6g\n", c->ord[q].label, c->ord[q].order);
  for (int k = 0; k < c->nnote; k++) fprintf(f, "note: %s\n", c->note[k]);
  fprintf(f, "\ninterference points (%d):\n", c->npoint);
  fprintf(f, "%12s %12s %-18s %6s %14s  %s\n", "rpm", "order", "label", "mode", "f [Hz]", "governed by");
  for (int p = 0; p < c->npoint; p++) {
    const dtCampbellPoint *pt = &c->pt[p];
    fprintf(f, "%12.6g %12.6g %-18s %6d %14.6g  %s\n", pt->rpm, c->ord[pt->order].order,
            c->ord[pt->order].label, c->mode[pt->mode].index, pt->freq_hz,
            c->mode[pt->mode].govern_name);
  }
  if (!c->npoint) fprintf(f, "  none in %g..%g rpm\n", c->rpm0, c->rpm1);
}

static void add_num(cJSON *o, const char *k, double v) {
  if (isfinite(v)) cJSON_AddNumberToObject(o, k, v);
  else cJSON_AddNullToObject(o, k);
}

int dt_campbell_write_json(const dtCampbell *c, const char *path, dtError *err) {
  cJSON *j = cJSON_CreateObject();
  if (!j) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  cJSON_AddStringToObject(j, "shaft", c->shaft);
  cJSON *r = cJSON_AddArrayToObject(j, "rpm_range");
  cJSON_AddItemToArray(r, cJSON_CreateNumber(c->rpm0));
  cJSON_AddItemToArray(r, cJSON_CreateNumber(c->rpm1));
  add_num(j, "load_scale", c->load_scale);
  cJSON_AddStringToObject(j, "method", c->method);
  cJSON *ma = cJSON_AddArrayToObject(j, "modes");
  for (int k = 0; k < c->nmode; k++) {
    cJSON *o = cJSON_CreateObject();
    cJSON_AddNumberToObject(o, "mode", c->mode[k].index);
    add_num(o, "freq_hz", c->mode[k].freq_hz);
    add_num(o, "zeta", c->mode[k].zeta);
    if (c->mode[k].govern >= 0) cJSON_AddStringToObject(o, "govern", c->mode[k].govern_name);
    else cJSON_AddNullToObject(o, "govern");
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
    cJSON_AddStringToObject(o, "source", c->ord[q].elem >= 0 ? "mesh" : "user");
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
    if (c->mode[pt->mode].govern >= 0) cJSON_AddStringToObject(o, "govern", c->mode[pt->mode].govern_name);
    else cJSON_AddNullToObject(o, "govern");
    cJSON_AddItemToArray(pa, o);
  }
  cJSON *na = cJSON_AddArrayToObject(j, "notes");
  for (int k = 0; k < c->nnote; k++) cJSON_AddItemToArray(na, cJSON_CreateString(c->note[k]));
  char *txt = cJSON_Print(j);
  cJSON_Delete(j);
  if (!txt) return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  size_t n = strlen(path) + 32;
  char *tmp = malloc(n);
  int bad = !tmp;
  if (tmp) {
    snprintf(tmp, n, "%s.tmp%ld", path, (long)getpid());
    FILE *f = fopen(tmp, "w");
    bad = !f || fputs(txt, f) < 0 || fputc('\n', f) == EOF;
    if (f && fclose(f)) bad = 1;
    if (!bad && rename(tmp, path)) bad = 1;
    if (bad) remove(tmp);
  }
  free(tmp);
  free(txt);
  return bad ? dt_error_set(err, DT_ERR_IO, path, 0, 0, NULL, "cannot write '%s'", path) : 0;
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
  }
  for (int q = 0; q < c->norder; q++) fray = fmax(fray, c->ord[q].order * c->rpm1 / 60.0);
  if (!(ftop > 0)) ftop = fray;
  if (!(ftop > 0)) ftop = 1.0;
  ftop *= 1.15;
  int ns = c->nmode + c->norder + 1;
  dtPlotSeries *s = calloc((size_t)ns, sizeof *s);
  double *buf = malloc((size_t)(4 * (c->nmode + c->norder) + 2 * c->npoint + 2) * sizeof *buf);
  char (*lab)[200] = calloc((size_t)ns, sizeof *lab);
  if (!s || !buf || !lab) {
    free(s); free(buf); free(lab);
    return dt_error_set(err, DT_ERR_MEMORY, NULL, 0, 0, NULL, "out of memory");
  }
  int n = 0;
  double *b = buf;
  for (int k = 0; k < c->nmode; k++) {
    if (c->mode[k].freq_hz > ftop) continue;
    b[0] = c->rpm0; b[1] = c->rpm1; b[2] = b[3] = c->mode[k].freq_hz;
    snprintf(lab[n], sizeof lab[0], "mode %d %.4g Hz (%s)", c->mode[k].index, c->mode[k].freq_hz,
             c->mode[k].govern_name);
    s[n] = (dtPlotSeries){.n = 2, .x = b, .y = b + 2, .label = lab[n], .style = DT_PLOT_DASHED,
                          .color = 7};
    n++;
    b += 4;
  }
  for (int q = 0; q < c->norder; q++) {
    b[0] = c->rpm0; b[1] = c->rpm1;
    b[2] = c->ord[q].order * c->rpm0 / 60.0;
    b[3] = c->ord[q].order * c->rpm1 / 60.0;
    if (c->ord[q].elem >= 0)
      snprintf(lab[n], sizeof lab[0], "%s (order %.4g)", c->ord[q].label, c->ord[q].order);
    else
      snprintf(lab[n], sizeof lab[0], "order %s", c->ord[q].label);
    s[n] = (dtPlotSeries){.n = 2, .x = b, .y = b + 2, .label = lab[n], .style = DT_PLOT_LINE,
                          .color = q % 7};
    n++;
    b += 4;
  }
  if (c->npoint) {
    for (int p = 0; p < c->npoint; p++) {
      b[p] = c->pt[p].rpm;
      b[c->npoint + p] = c->pt[p].freq_hz;
    }
    s[n] = (dtPlotSeries){.n = c->npoint, .x = b, .y = b + c->npoint, .label = "interference",
                          .style = DT_PLOT_MARKS, .color = 6};
    n++;
  }
  char path[2048], title[400];
  snprintf(path, sizeof path, "%s/campbell.png", dir);
  snprintf(title, sizeof title, "Campbell diagram, orders of shaft %s", c->shaft);
  char xl[200];
  snprintf(xl, sizeof xl, "speed of %s [rpm]", c->shaft);
  dtPlotFrame fr = {.title = title, .xlabel = xl, .ylabel = "frequency [Hz]", .fixed_x = 1,
                    .xmin = c->rpm0, .xmax = c->rpm1, .fixed_y = 1, .ymin = 0.0, .ymax = ftop,
                    .legend_outside = 1};
  int rc = dt_plot_xy(path, &fr, n, s, err);
  free(s);
  free(buf);
  free(lab);
  return rc;
}
