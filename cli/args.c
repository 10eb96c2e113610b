/* dtsim CLI: the table-driven argument parser (cli/args.h) on getopt_long,
 * and the synopsis and --help printers that read the same table. */
#include "args.h"

#include <getopt.h>
#include <limits.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "../core/dt_error.h"

#define WIDTH   100 /* columns of the usage and help text */
#define HELPCOL 30  /* column where an option's help starts */

/* ---- printing ---- */

/* Writes words, wrapping at WIDTH and continuing at column ind. */
typedef struct Wrap {
  FILE *f;
  int col, ind;
} Wrap;

static void wrap_word(Wrap *w, const char *s, size_t n) {
  if (w->col > w->ind && w->col + 1 + (int)n > WIDTH) {
    fprintf(w->f, "\n%*s", w->ind, "");
    w->col = w->ind;
  } else if (w->col > w->ind) {
    fputc(' ', w->f);
    w->col++;
  }
  fwrite(s, 1, n, w->f);
  w->col += (int)n;
}

/* Text split at blanks; a "\n" in it starts a new line at the indent. */
static void wrap_text(Wrap *w, const char *s) {
  while (*s) {
    if (*s == '\n') {
      fprintf(w->f, "\n%*s", w->ind, "");
      w->col = w->ind;
      s++;
      continue;
    }
    if (*s == ' ') {
      s++;
      continue;
    }
    size_t n = strcspn(s, " \n");
    wrap_word(w, s, n);
    s += n;
  }
}

/* The synopsis token of option o: "[-o OUT.csv]", "--data REC.csv",
 * "[--set PATH=VALUE]...".  inner: without the brackets. */
static void opt_token(const dtArgOpt *o, int inner, char *buf, size_t n) {
  char core[200];
  if (o->shrt)
    snprintf(core, sizeof core, "-%c%s%s", o->shrt, o->meta ? " " : "", o->meta ? o->meta : "");
  else
    snprintf(core, sizeof core, "--%s%s%s", o->name, o->meta ? " " : "", o->meta ? o->meta : "");
  if (inner || o->required)
    snprintf(buf, n, "%s", core);
  else
    snprintf(buf, n, "[%s]%s", core, o->kind == DT_ARG_LIST ? "..." : "");
}

static void synopsis(const dtArgSpec *s, Wrap *w) {
  char tok[600];
  if (s->pos) wrap_word(w, s->pos, strlen(s->pos));
  for (int i = 0; i < s->nopt; i++) {
    const dtArgOpt *o = &s->opts[i];
    if (i + 1 < s->nopt && s->opts[i + 1].alt && !o->alt) {
      /* a group of options that exclude each other: "[A | B | C]" */
      size_t len = (size_t)snprintf(tok, sizeof tok, "[");
      int k = i;
      do {
        char t[200];
        opt_token(&s->opts[k], 1, t, sizeof t);
        len += (size_t)snprintf(tok + len, sizeof tok - len, "%s%s", k == i ? "" : " | ", t);
        k++;
      } while (k < s->nopt && s->opts[k].alt && len < sizeof tok);
      i = k - 1;
      snprintf(tok + len, sizeof tok - len, "]");
    } else {
      opt_token(o, 0, tok, sizeof tok);
    }
    /* a token is wrapped as a whole: blanks inside it do not break */
    wrap_word(w, tok, strlen(tok));
  }
}

void dt_args_usage(const dtArgSpec *s, FILE *f) {
  Wrap w = {f, 0, 0};
  w.col = w.ind = fprintf(f, "usage: dtsim %s ", s->cmd);
  synopsis(s, &w);
  fputc('\n', f);
}

void dt_args_overview(const dtArgSpec *s, FILE *f) {
  Wrap w = {f, 0, 0};
  w.col = w.ind = fprintf(f, "  %s ", s->cmd);
  synopsis(s, &w);
  fprintf(f, "\n      %s\n", s->summary);
}

void dt_args_help(const dtArgSpec *s, FILE *f) {
  int units = 0;
  dt_args_usage(s, f);
  if (s->summary) fprintf(f, "%s\n", s->summary);
  if (s->about) {
    Wrap w = {f, 2, 2};
    fputs("  ", f);
    wrap_text(&w, s->about);
    fputc('\n', f);
  }
  fputs("options:\n", f);
  for (int i = 0; i <= s->nopt; i++) {
    static const dtArgOpt help = {
        .name = "help", .shrt = 'h', .help = "print this help on standard output and exit 0"};
    const dtArgOpt *o = i < s->nopt ? &s->opts[i] : &help;
    char left[200];
    int n = snprintf(left, sizeof left, "  %s%c%s--%s%s%s", o->shrt ? "-" : " ", o->shrt ? o->shrt : ' ',
                     o->shrt ? ", " : "  ", o->name, o->meta ? " " : "", o->meta ? o->meta : "");
    if (o->unit && (size_t)n < sizeof left) {
      n += snprintf(left + n, sizeof left - (size_t)n, " [%s]", o->unit);
      units |= o->kind == DT_ARG_NUMBER || o->kind == DT_ARG_STRING;
    }
    fputs(left, f);
    Wrap w = {f, n, HELPCOL};
    if (n + 2 > HELPCOL) {
      fprintf(f, "\n%*s", HELPCOL, "");
      w.col = HELPCOL;
    } else {
      fprintf(f, "%*s", HELPCOL - n, "");
      w.col = HELPCOL;
    }
    wrap_text(&w, o->help ? o->help : "");
    if (o->required) wrap_text(&w, "(required)");
    if (o->kind == DT_ARG_LIST) wrap_text(&w, "(repeatable)");
    fputc('\n', f);
  }
  if (units)
    fputs(
        "[unit]: the value is in that SI unit, or a number with any unit of the same dimension\n"
        "(UDUNITS-2), e.g. --t-end \"10 ms\", --speed \"1500 rpm\", --freq \"20 Hz:0.4 kHz\".\n",
        f);
  /* check and study have exit statuses of their own (1 a check failed; 130 interrupted) */
  const char *exits =
      !strcmp(s->cmd, "check")
          ? "0 every check passed, 1 a check failed, 2 invalid input, 3 solver failure, 4 cannot write "
            "output"
      : !strcmp(s->cmd, "study")
          ? "0 ok, 2 invalid input, 3 the --sample failed, 4 cannot write output, 130 interrupted"
          : "0 ok, 2 invalid input, 3 solver failure, 4 cannot write output";
  fprintf(f, "exit status: %s\n", exits);
}

/* ---- parsing ---- */

static int usage_error(const dtArgSpec *s, const char *fmt, const char *a, const char *b) {
  fprintf(stderr, "dtsim %s: ", s->cmd);
  fprintf(stderr, fmt, a, b);
  fputc('\n', stderr);
  dt_args_usage(s, stderr);
  fprintf(stderr, "run 'dtsim %s --help' for the options\n", s->cmd);
  return 2;
}

/* Whole string a finite number (the syntax the commands always took). */
static int plain_number(const char *s, double *x) {
  char *end = NULL;
  *x = strtod(s, &end);
  return *s && !*end && isfinite(*x);
}

static int number(dtArgs *a, const dtArgOpt *o, const char *s, double *x) {
  if (plain_number(s, x)) return 0;
  if (!o->unit || o->kind != DT_ARG_NUMBER) {
    fprintf(stderr, "dtsim %s: option --%s expects a number, got '%s'\n", a->spec->cmd, o->name, s);
    return 2;
  }
  dtError err;
  dt_error_clear(&err);
  if (!a->units && !(a->units = dt_units_new())) return 5;
  if (dt_units_parse(a->units, s, o->unit, x, &err) == 0) return 0;
  fprintf(stderr, "dtsim %s: option --%s expects a number [%s] or one with a unit, got '%s' (%s)\n",
          a->spec->cmd, o->name, o->unit, s, err.msg);
  return 2;
}

static int check_bounds(const dtArgs *a, const dtArgOpt *o, const char *s, double x) {
  const char *cmd = a->spec->cmd;
  if (o->kind == DT_ARG_INT) {
    int whole = x == floor(x);
    if (o->hi > 0 && (!whole || x < o->lo || x > o->hi)) {
      fprintf(stderr, "dtsim %s: --%s must be an integer %.0f..%.0f, got '%s'\n", cmd, o->name, o->lo, o->hi,
              s);
      return 2;
    }
    if (!whole) {
      fprintf(stderr, "dtsim %s: --%s must be an integer, got '%s'\n", cmd, o->name, s);
      return 2;
    }
  }
  if ((o->lo_rule == DT_ARG_GT && !(x > o->lo)) || (o->lo_rule == DT_ARG_GE && !(x >= o->lo))) {
    fprintf(stderr, "dtsim %s: --%s must be %s %g, got '%s'\n", cmd, o->name,
            o->lo_rule == DT_ARG_GT ? ">" : ">=", o->lo, s);
    return 2;
  }
  return 0;
}

static int own(dtArgs *a, char *p) {
  if (!p) return 5;
  if (a->nowned == a->cap) {
    int cap = a->cap ? 2 * a->cap : 8;
    char **no = realloc(a->owned, (size_t)cap * sizeof *no);
    if (!no) {
      free(p);
      return 5;
    }
    a->owned = no;
    a->cap = cap;
  }
  a->owned[a->nowned++] = p;
  return 0;
}

static int add_item(dtArgVal *v, const char *s) {
  const char **ni = realloc(v->items, (size_t)(v->nitems + 2) * sizeof *ni);
  if (!ni) return 5;
  v->items = ni;
  v->items[v->nitems++] = s;
  v->items[v->nitems] = NULL;
  return 0;
}

static int add_list(dtArgs *a, const dtArgOpt *o, dtArgVal *v, const char *s) {
  if (!o->split) return add_item(v, s);
  char *buf = strdup(s);
  int rc = own(a, buf);
  char *save = NULL;
  for (char *t = rc ? NULL : strtok_r(buf, ",", &save); t && !rc; t = strtok_r(NULL, ",", &save)) {
    while (*t == ' ') t++;
    size_t n = strlen(t);
    while (n && t[n - 1] == ' ') t[--n] = '\0';
    if (n) rc = add_item(v, t);
  }
  return rc;
}

/* Store the value of table row k. 0, 2 (message printed) or 5. */
static int store(dtArgs *a, int k, const char *s) {
  const dtArgOpt *o = &a->spec->opts[k];
  dtArgVal *v = &a->v[k];
  int rc = 0;
  v->set++;
  v->str = s;
  if (!s) return 0; /* a flag (no value); the others get one from getopt */
  if (o->kind == DT_ARG_LIST) return add_list(a, o, v, s);
  if (o->kind != DT_ARG_NUMBER && o->kind != DT_ARG_INT) return 0;
  double x;
  if ((rc = number(a, o, s, &x)) || (rc = check_bounds(a, o, s, x))) return rc;
  v->num = x;
  v->i = x >= (double)INT_MAX ? INT_MAX : x <= (double)INT_MIN ? INT_MIN : (int)x;
  return 0;
}

/* getopt_long's tables for spec: options (val = row + 256, help 'h') and
 * the short options string ("-:": every argument that is not an option is
 * returned in order as 1, whatever POSIXLY_CORRECT says; a missing value
 * returns ':'). */
static int make_tables(const dtArgSpec *s, struct option **lo, char **so) {
  *lo = calloc((size_t)s->nopt + 2, sizeof **lo);
  *so = malloc((size_t)s->nopt * 2 + 5);
  if (!*lo || !*so) return 5;
  char *p = *so;
  *p++ = '-';
  *p++ = ':';
  for (int k = 0; k < s->nopt; k++) {
    const dtArgOpt *o = &s->opts[k];
    (*lo)[k] =
        (struct option){o->name, o->kind == DT_ARG_FLAG ? no_argument : required_argument, NULL, k + 256};
    if (o->shrt) {
      *p++ = o->shrt;
      if (o->kind != DT_ARG_FLAG) *p++ = ':';
    }
  }
  (*lo)[s->nopt] = (struct option){"help", no_argument, NULL, 'h'};
  *p++ = 'h';
  *p = '\0';
  return 0;
}

/* Row of the option getopt returned (c: a val or a short character); -1 none. */
static int row_of(const dtArgSpec *s, int c) {
  if (c >= 256 && c < 256 + s->nopt) return c - 256;
  for (int k = 0; c > 0 && c < 256 && k < s->nopt; k++)
    if (s->opts[k].shrt == c) return k;
  return -1;
}

/* getopt_long takes unique prefixes ("--rt" for --rtol); dtsim does not, so
 * that adding an option never changes what an old command line means. */
static int abbreviated(const struct option *lo, const char *el) {
  size_t n = strlen(lo->name);
  return strncmp(el, "--", 2) != 0 || strncmp(el + 2, lo->name, n) != 0 || (el[2 + n] && el[2 + n] != '=');
}

/* "--name[=value]" is not an option of s (unknown, ambiguous or abbreviated). */
static int unknown_long(const dtArgSpec *s, const char *el) {
  char name[128];
  snprintf(name, sizeof name, "%.*s", (int)strcspn(el, "="), el);
  return usage_error(s, "unknown option '%s'%s", name, "");
}

/* A command-line argument that is not an option: the model file. */
static int positional(const dtArgSpec *s, dtArgs *a, const char *arg) {
  if (!s->pos) return usage_error(s, "unexpected argument '%s'%s", arg, "");
  if (a->pos && strchr(s->pos, ' ') && !a->pos2) {
    a->pos2 = arg; /* a command with two (dtsim study MODEL STUDY) */
    return 0;
  }
  if (a->pos) return usage_error(s, "unexpected argument '%s' (only one %s)", arg, s->pos);
  a->pos = arg;
  return 0;
}

static int parse_loop(const dtArgSpec *s, int argc, char **argv, dtArgs *a, const struct option *lo,
                      const char *so) {
  optind = 0; /* glibc: full re-initialisation of getopt's own state */
  opterr = 0; /* messages are dtsim's */
  for (;;) {
    int li = -1;
    int c = getopt_long(argc, argv, so, lo, &li);
    if (c == -1) return 0;
    if (c == 1) {
      int rc = positional(s, a, optarg);
      if (rc) return rc;
      continue;
    }
    const char *el = argv[optind - 1];
    if (c == '?') {
      int k = row_of(s, optopt);
      if ((k >= 0 || optopt == 'h') && strncmp(el, "--", 2) == 0)
        return usage_error(s, "option '%s' takes no value%s", el, "");
      if (optopt > 0 && optopt < 256) {
        char sh[3] = {'-', (char)optopt, '\0'};
        return usage_error(s, "unknown option '%s'%s", sh, "");
      }
      return unknown_long(s, el);
    }
    if (c == ':') {
      int k = row_of(s, optopt);
      return usage_error(s, "%s needs a value (%s)", el, k >= 0 && s->opts[k].meta ? s->opts[k].meta : "");
    }
    if (li >= 0) {
      /* a separate value is argv[optind - 1]: the option is the one before */
      const char *oe = optarg && optarg == argv[optind - 1] && optind >= 2 ? argv[optind - 2] : el;
      if (abbreviated(&lo[li], oe)) return unknown_long(s, oe);
    }
    if (c == 'h') {
      dt_args_help(s, stdout);
      return DT_ARGS_HELP;
    }
    int k = row_of(s, c), rc;
    if (k < 0) return usage_error(s, "unknown option '%s'%s", el, "");
    if ((rc = store(a, k, optarg))) return rc;
  }
}

int dt_args_parse(const dtArgSpec *s, int argc, char **argv, dtArgs *a) {
  memset(a, 0, sizeof *a);
  a->spec = s;
  a->v = calloc((size_t)s->nopt + 1, sizeof *a->v);
  struct option *lo = NULL;
  char *so = NULL;
  int rc = a->v ? make_tables(s, &lo, &so) : 5;
  for (int k = 0; rc == 0 && k < s->nopt; k++)
    if (s->opts[k].kind == DT_ARG_LIST && !(a->v[k].items = calloc(1, sizeof *a->v[k].items))) rc = 5;
  if (rc == 0) rc = parse_loop(s, argc, argv, a, lo, so);
  free(lo);
  free(so);
  if (rc) return rc;
  /* what follows "--" is positional too */
  for (int i = optind; i < argc; i++)
    if ((rc = positional(s, a, argv[i]))) return rc;
  if (s->pos && (!a->pos || (strchr(s->pos, ' ') && !a->pos2)))
    return usage_error(s, "missing %s%s", s->pos, "");
  for (int k = 0; k < s->nopt; k++) {
    const dtArgOpt *o = &s->opts[k];
    if (o->required && (!a->v[k].set || (o->kind == DT_ARG_LIST && a->v[k].nitems == 0))) {
      char what[200];
      snprintf(what, sizeof what, "--%s %s", o->name, o->meta ? o->meta : "");
      return usage_error(s, "missing %s%s", what, "");
    }
  }
  return 0;
}

void dt_args_free(dtArgs *a) {
  if (!a) return;
  for (int k = 0; a->v && a->spec && k < a->spec->nopt; k++) free(a->v[k].items);
  for (int i = 0; i < a->nowned; i++) free(a->owned[i]);
  free(a->owned);
  free(a->v);
  dt_units_free(a->units);
  memset(a, 0, sizeof *a);
}

int dt_args_range(dtArgs *a, int k, int n, double *out) {
  const char *s = a->v[k].str;
  const dtArgOpt *o = &a->spec->opts[k];
  if (!s) return -1;
  for (int i = 0; i < n; i++) {
    size_t len = strcspn(s, ":");
    if ((i + 1 < n) != (s[len] == ':') || len == 0 || len >= 128) return -1;
    char part[128];
    memcpy(part, s, len);
    part[len] = '\0';
    if (!plain_number(part, &out[i])) {
      dtError err;
      if (!o->unit || (!a->units && !(a->units = dt_units_new()))) return -1;
      if (dt_units_parse(a->units, part, o->unit, &out[i], &err)) return -1;
    }
    s += len + (s[len] == ':');
  }
  return 0;
}
