/* Tests for table files from hostile model files (core/dt_csv.c,
 * core/dt_signal.c; issue 14 items 4, 5, 9 and issue 11 item 7): only regular
 * files, read without blocking, bounded lines, binary data and empty header
 * names refused with their position, file content quoted at most 40
 * characters, and table paths confined to the model's directory tree or a
 * data path. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <errno.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "core/dt_csv.h"
#include "core/dt_node.h"
#include "models/dt_loader.h"
#include "models/dt_model_api.h"

#define ROOT "test_tables_dir" /* under the test's working directory */

static void write_bytes(const char *path, const char *text, size_t n) {
  FILE *f = fopen(path, "wb");
  assert_non_null(f);
  assert_int_equal(fwrite(text, 1, n, f), n);
  assert_int_equal(fclose(f), 0);
}

static void write_text(const char *path, const char *text) { write_bytes(path, text, strlen(text)); }

static int setup(void **state) {
  (void)state;
  assert_int_equal(system("rm -rf " ROOT " && mkdir -p " ROOT "/model/sub " ROOT "/other " ROOT "/dir.csv"),
                   0);
  write_text(ROOT "/model/in.csv", "time,tq\n0,1\n1,3\n");
  write_text(ROOT "/model/sub/in.csv", "time,tq\n0,2\n1,2\n");
  write_text(ROOT "/other/in.csv", "time,tq\n0,5\n1,5\n");
  return 0;
}

/* Read a table that must fail; the formatted message. */
static const char *table_fail(const char *path, int code) {
  static char buf[1200];
  dtError err;
  dt_error_clear(&err);
  assert_null(dt_table_read(path, &err));
  assert_int_equal(err.code, code);
  return dt_error_format(&err, buf, sizeof buf);
}

/* Issue 14 item 4 / issue 11 item 7: a directory is "Is a directory", not
 * "empty table"; a FIFO with no writer and /dev/zero are refused at once
 * (main blocked forever on the FIFO and took 2.1 GB on /dev/zero). */
static void test_not_regular_files(void **state) {
  (void)state;
  assert_string_equal(table_fail(ROOT "/dir.csv", DT_ERR_INPUT),
                      ROOT "/dir.csv: cannot open table file: Is a directory");
  unlink(ROOT "/fifo.csv");
  assert_int_equal(mkfifo(ROOT "/fifo.csv", 0600), 0);
  assert_string_equal(table_fail(ROOT "/fifo.csv", DT_ERR_INPUT),
                      ROOT "/fifo.csv: cannot open table file: a FIFO, not a regular file");
  assert_string_equal(table_fail("/dev/zero", DT_ERR_INPUT),
                      "/dev/zero: cannot open table file: a character device, not a regular file");
  assert_string_equal(table_fail(ROOT "/none.csv", DT_ERR_INPUT),
                      ROOT "/none.csv: cannot open table file: No such file or directory");
}

/* Lines are bounded (DT_TABLE_MAX_LINE = 1 MiB): a longer line is refused
 * without reading the rest; one just under the bound is read. */
static void test_line_bound(void **state) {
  (void)state;
  size_t n = (size_t)DT_TABLE_MAX_LINE + 10;
  char *big = malloc(n + 1);
  assert_non_null(big);
  memset(big, '1', n);
  memcpy(big, "time,x\n0,", 9);
  big[n] = '\0';
  write_text(ROOT "/long.csv", big);
  assert_string_equal(table_fail(ROOT "/long.csv", DT_ERR_INPUT),
                      ROOT "/long.csv:2:1: line longer than 1048576 bytes: not a table (lines are bounded)");
  /* exactly 1 MiB in one line: fine (a number with a million digits) */
  memset(big, '1', n);
  memcpy(big, "time,x\n0,0.", 11);
  big[7 + DT_TABLE_MAX_LINE] = '\n';
  big[8 + DT_TABLE_MAX_LINE] = '\0';
  big[7 + DT_TABLE_MAX_LINE - 1] = '5';
  write_text(ROOT "/wide.csv", big);
  dtError err;
  dt_error_clear(&err);
  dtTable *t = dt_table_read(ROOT "/wide.csv", &err);
  assert_non_null(t);
  assert_int_equal(t->nrow, 1);
  dt_table_free(t);
  free(big);
}

/* A binary file is refused at its first NUL byte and its bytes never reach
 * the message raw; non-printable bytes in a header name are escaped. */
static void test_binary(void **state) {
  (void)state;
  write_bytes(ROOT "/bin.csv",
              "\x7f"
              "ELF\x02\x01\x01\0\0\0",
              10);
  assert_string_equal(table_fail(ROOT "/bin.csv", DT_ERR_INPUT),
                      ROOT "/bin.csv:1:8: binary data (a NUL byte): not a text table");
  write_text(ROOT "/esc.csv", "time,\x1b[31mred\n0,1\n");
  assert_string_equal(table_fail(ROOT "/esc.csv", DT_ERR_INPUT),
                      ROOT "/esc.csv:1:6: header column 2: name '\\x1b[31mred' is not printable text");
  write_text(ROOT "/utf8.csv", "time,Drehmoment_\xc3\xa4\n0,1\n");
  dtError err;
  dt_error_clear(&err);
  dtTable *t = dt_table_read(ROOT "/utf8.csv", &err);
  assert_non_null(t);
  assert_string_equal(t->names[1], "Drehmoment_\xc3\xa4");
  dt_table_free(t);
}

/* Issue 14 item 9: `time,,x` is an error naming column 2 (strtok_r
 * collapsed it into two columns); a long field is quoted cut at 40. */
static void test_header_and_quotes(void **state) {
  (void)state;
  write_text(ROOT "/empty_name.csv", "time,,x\n0,1,2\n");
  assert_string_equal(
      table_fail(ROOT "/empty_name.csv", DT_ERR_INPUT),
      ROOT "/empty_name.csv:1:6: header column 2 has no name (expected a name between the commas)");
  write_text(ROOT "/trail.csv", "time,x,\n0,1,2\n");
  assert_string_equal(table_fail(ROOT "/trail.csv", DT_ERR_INPUT), ROOT
                      "/trail.csv:1:8: header column 3 has no name (expected a name between the commas)");
  write_text(ROOT "/passwd.csv",
             "root:x:0:0:root:/root:/bin/bash\ndaemon:x:1:1:daemon:/usr/sbin:/usr/sbin/nologin\n");
  assert_string_equal(table_fail(ROOT "/passwd.csv", DT_ERR_INPUT), ROOT
                      "/passwd.csv:2:1: column 'root:x:0:0:root:/root:/bin/bash': expected a finite "
                      "number, got 'daemon:x:1:1:daemon:/usr/sbin:/usr/sbin/'...");
  char q[DT_QUOTE_BUF];
  assert_string_equal(dt_quote("a\tb\xff", 4, q, sizeof q), "'a\\x09b\\xff'");
  assert_string_equal(dt_quote("", 0, q, sizeof q), "''");
  char long_[200];
  memset(long_, 0x01, sizeof long_);
  assert_int_equal(strlen(dt_quote(long_, sizeof long_, q, sizeof q)), 2 + 4 * 40 + 3);
}

/* A model whose one load reads table file `table` (relative to ROOT/model). */
static dtModel *load_with_table(const char *table, const char *data, dtError *err) {
  char yaml[600];
  snprintf(yaml, sizeof yaml,
           "inertias: {a: {J: 1.0}}\n"
           "elements: {d: {type: damper, from: a, to: ground, c: 1.0}}\n"
           "loads:\n  - {on: a, torque: {table: '%s', column: tq}}\n"
           "simulation: {t_end: 0.1, dt_out: 0.1}\n",
           table);
  dt_error_clear(err);
  dtDoc *d = dt_doc_load_string(yaml, "m.yaml", ROOT "/model", err);
  assert_non_null(d);
  if (data) assert_int_equal(dt_doc_add_data_path(d, data, err), 0);
  dtDoc *c = dt_doc_clone(d); /* the data paths travel with the copy */
  assert_non_null(c);
  assert_int_equal(c->ndata, d->ndata);
  dtModel *m = dt_model_compile(c, err);
  dt_doc_free(c);
  dt_doc_free(d);
  return m;
}

static const char RULE[] =
    " is outside the model file's directory and every data path: a table must be inside the model's "
    "directory tree (after symlinks) or a directory given with --data-path DIR or DTSIM_DATA_PATH";

/* Issue 14 item 5: tables only from the model's tree or a data path, after
 * symlinks; the message names the rule and quotes only the field (main
 * printed lines of /etc/passwd). */
static void test_confinement(void **state) {
  (void)state;
  dtError err;
  char want[600], buf[1200];
  dtModel *m = load_with_table("in.csv", NULL, &err);
  assert_non_null(m);
  dt_model_free(m);
  assert_non_null(m = load_with_table("sub/in.csv", NULL, &err));
  dt_model_free(m);
  const char *outside[] = {"/etc/passwd", "../other/in.csv", "sub/../../other/in.csv", "link.csv", NULL};
  unlink(ROOT "/model/link.csv");
  assert_int_equal(symlink("../other/in.csv", ROOT "/model/link.csv"), 0);
  for (int i = 0; outside[i]; i++) {
    assert_null(load_with_table(outside[i], NULL, &err));
    assert_int_equal(err.code, DT_ERR_INPUT);
    snprintf(want, sizeof want, "m.yaml:4:29: table file '%s'%s", outside[i], RULE);
    assert_string_equal(dt_error_format(&err, buf, sizeof buf), want);
    assert_null(strstr(err.msg, "root:"));
  }
  /* a data path allows its tree, symlinks resolved on both sides */
  assert_non_null(m = load_with_table("../other/in.csv", ROOT "/other", &err));
  assert_true(m->load[0].torque.terms[0].yy[0] == 5.0);
  dt_model_free(m);
  assert_non_null(m = load_with_table("link.csv", ROOT "/model/../other", &err));
  dt_model_free(m);
  /* a long name is quoted cut at 40 characters */
  assert_null(load_with_table("/etc/aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa", NULL, &err));
  assert_non_null(strstr(err.msg, "table file '/etc/aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa'... is outside"));
  /* a data path must be a directory */
  dtDoc *d = dt_doc_load_string("a: 1\n", "m.yaml", ".", &err);
  assert_int_equal(dt_doc_add_data_path(d, ROOT "/nope", &err), DT_ERR_INPUT);
  assert_string_equal(err.msg, "data path '" ROOT "/nope': No such file or directory");
  assert_int_equal(dt_doc_add_data_path(d, ROOT "/model/in.csv", &err), DT_ERR_INPUT);
  assert_string_equal(err.msg, "data path '" ROOT "/model/in.csv': Not a directory");
  dt_doc_free(d);
  /* dt_model_load_paths: the same through the file API */
  write_text(ROOT "/model/m.yaml",
             "inertias: {a: {J: 1.0}}\nloads:\n  - {on: a, torque: {table: ../other/in.csv, column: tq}}\n"
             "simulation: {t_end: 0.1, dt_out: 0.1}\n");
  assert_null(dt_model_load(ROOT "/model/m.yaml", NULL, 0, &err));
  assert_non_null(strstr(err.msg, RULE));
  const char *dp[] = {ROOT "/model", ROOT "/other"};
  assert_non_null(m = dt_model_load_paths(ROOT "/model/m.yaml", NULL, 0, dp, 2, &err));
  dt_model_free(m);
}

/* Issue 11 item 7: a directory or binary file as table file in a model says
 * so at the table's position, never "empty table" or raw bytes. */
static void test_model_table_kinds(void **state) {
  (void)state;
  dtError err;
  char buf[1200];
  assert_int_equal(system("rm -rf " ROOT "/model/d.csv && mkdir " ROOT "/model/d.csv"), 0);
  assert_null(load_with_table("d.csv", NULL, &err));
  assert_string_equal(dt_error_format(&err, buf, sizeof buf),
                      "m.yaml:4:29: table file: " ROOT
                      "/model/d.csv: cannot open table file: Is a directory");
  write_bytes(ROOT "/model/b.csv", "\x89PNG\r\n\x1a\n\0\0", 10);
  assert_null(load_with_table("b.csv", NULL, &err));
  assert_string_equal(dt_error_format(&err, buf, sizeof buf),
                      "m.yaml:4:29: table file: " ROOT
                      "/model/b.csv:1:1: header column 1: name '\\x89PNG' is not "
                      "printable text");
  write_bytes(ROOT "/model/z.csv", "time,tq\n0,\0\0", 12);
  assert_null(load_with_table("z.csv", NULL, &err));
  assert_string_equal(dt_error_format(&err, buf, sizeof buf),
                      "m.yaml:4:29: table file: " ROOT
                      "/model/z.csv:2:3: binary data (a NUL byte): not a text table");
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_not_regular_files),
      cmocka_unit_test(test_line_bound),
      cmocka_unit_test(test_binary),
      cmocka_unit_test(test_header_and_quotes),
      cmocka_unit_test(test_confinement),
      cmocka_unit_test(test_model_table_kinds),
  };
  return cmocka_run_group_tests(tests, setup, NULL);
}
