/* dtsim CLI: one table-driven argument parser (getopt_long) for every
 * subcommand.  A command declares its options in a const table of dtArgOpt;
 * the parser reads argv against it, checks the values (numbers with units
 * through dt_units_parse, integer ranges, lower bounds, required options,
 * the positional model file) and prints the synopsis, `--help` and the
 * usage errors from the same table, so that they cannot drift apart. */
#ifndef DT_CLI_ARGS_H
#define DT_CLI_ARGS_H

#include <stdio.h>

#include "../core/dt_units.h"

typedef enum {
  DT_ARG_FLAG,   /* no value; counted */
  DT_ARG_STRING, /* a value, the last one given wins */
  DT_ARG_NUMBER, /* a finite number; with `unit` also "10 ms", "1500 rpm" (to that SI unit) */
  DT_ARG_INT,    /* a whole number (written as any number: 1e3), within lo..hi */
  DT_ARG_LIST    /* repeatable: every value kept in order (split at commas with `split`) */
} dtArgKind;

/* Lower bound of a NUMBER or INT. */
enum { DT_ARG_ANY = 0, DT_ARG_GT, DT_ARG_GE };

typedef struct dtArgOpt {
  const char *name; /* long form without "--" ("t-end") */
  char shrt;        /* short form ('o') or 0 */
  dtArgKind kind;
  const char *meta; /* value placeholder in the synopsis ("OUT.csv"); NULL for a flag */
  const char *unit; /* NUMBER: SI unit the value is converted to (UDUNITS-2), NULL: plain number;
                       other kinds: the unit shown in the help (e.g. "Hz" of a range) */
  const char *help; /* one sentence or more; wrapped by the printer */
  int required;     /* 1: must be given (a LIST: with at least one item) */
  int alt;          /* 1: excludes the previous option; the synopsis shows "[A | B]" */
  int split;        /* LIST: split each value at commas, blanks trimmed, empty items dropped */
  int lo_rule;      /* DT_ARG_ANY, DT_ARG_GT (> lo) or DT_ARG_GE (>= lo) */
  double lo, hi;    /* INT: hi > 0 gives the range lo..hi; NUMBER: lo with lo_rule */
} dtArgOpt;

typedef struct dtArgSpec {
  const char *cmd;      /* "run" */
  const char *pos;      /* the positional argument ("MODEL.yaml"), NULL: none; two names with a blank
                           between them ("MODEL.yaml STUDY.yaml") ask for two (dtArgs.pos, .pos2) */
  const char *summary;  /* one line for `dtsim --help` */
  const char *about;    /* paragraph(s) after the synopsis in `--help` (may be NULL) */
  const dtArgOpt *opts; /* the table */
  int nopt;
} dtArgSpec;

typedef struct dtArgVal {
  int set;            /* times given */
  const char *str;    /* last value as given (every kind but FLAG and LIST) */
  double num;         /* NUMBER: value in its SI unit; INT: the whole number */
  int i;              /* INT: the value, capped at INT_MAX */
  const char **items; /* LIST: all values, NULL-terminated (never NULL after a parse) */
  int nitems;
} dtArgVal;

typedef struct dtArgs {
  const dtArgSpec *spec;
  dtArgVal *v;     /* one per table row, indexed like spec->opts */
  const char *pos;  /* the positional argument, NULL when absent */
  const char *pos2; /* the second one, when spec->pos names two */
  char **owned;    /* split copies of LIST values */
  int nowned, cap; /* of owned */
  dtUnits *units;  /* created on the first number with a unit */
} dtArgs;

/* dt_args_parse returned after printing `--help` on stdout: exit status 0. */
#define DT_ARGS_HELP (-1)

/* Parse argv (argv[0]: the subcommand name; GNU getopt_long permutes the
 * rest, so the model file may come anywhere; "--" ends the options) against
 * spec into a.  Returns 0, DT_ARGS_HELP, 2 after a usage error (message, and
 * for unknown options, missing values and arguments the synopsis, on
 * stderr) or 5 when out of memory.  Caller frees a with dt_args_free, also
 * after an error. */
int dt_args_parse(const dtArgSpec *spec, int argc, char **argv, dtArgs *a);
/* Free what a parse allocated (a zeroed dtArgs too). */
void dt_args_free(dtArgs *a);

/* Split the STRING value of option `opt` at ':' into n numbers, each plain
 * or with a unit converted to the option's `unit` (so "--freq 20:400" and
 * "--window '0.1 s:250 ms'").  0, or -1 when malformed (the command says why). */
int dt_args_range(dtArgs *a, int opt, int n, double *out);

/* The usage line(s) "usage: dtsim CMD ..." of spec, wrapped at 100 columns. */
void dt_args_usage(const dtArgSpec *spec, FILE *f);
/* The whole `--help` text: synopsis, about, one line per option (the
 * table's help, its unit, required / repeatable), the exit statuses. */
void dt_args_help(const dtArgSpec *spec, FILE *f);
/* "  CMD SYNOPSIS\n      SUMMARY\n": the command's entry in `dtsim --help`. */
void dt_args_overview(const dtArgSpec *spec, FILE *f);

#endif
