#!/usr/bin/env bash
# dtsim CLI on hostile model files (issue 14 items 1, 4, 5, 9; issue 11
# items 7, 9): every case ends at once with its exit status and a message
# that quotes no file content beyond the offending field.
#   - table paths confined to the model's directory tree, --data-path DIR
#     (every command that loads a model) or DTSIM_DATA_PATH;
#   - tables that are directories, FIFOs, devices or binary files refused;
#   - an alias bomb refused within seconds; x-... keys ignored;
#   - `dtsim g --step 1e-300` refused with a short message.
# usage: bash tests/cli_hostile.sh DTSIM SOURCE_ROOT
. "$(dirname "${BASH_SOURCE[0]}")/lib_cli.sh"

# run NAME ARGS...: dtsim with a time limit; sets rc, out, err
run() {
  local name=$1
  shift
  timeout 60 "$dtsim" "$@" >"$work/$name.out" 2>"$work/$name.err"
  rc=$?
  out=$(cat "$work/$name.out")
  err=$(cat "$work/$name.err")
}
# expect NAME STATUS KEYWORD...: exit status and fixed strings in stderr
expect() {
  local name=$1 want=$2 p=""
  shift 2
  [ "$rc" -eq "$want" ] || p+=" exit status $rc (expected $want);"
  local k
  for k in "$@"; do grep -qF -- "$k" <<<"$err" || p+=" no \"$k\" in: $(head -c 300 <<<"$err");"; done
  report "$name" "$p"
}

# a model in m/ whose load reads TABLE (column tq)
model() {
  mkdir -p m
  cat >"m/$1" <<EOF
inertias: {a: {J: 1.0}, b: {J: 1.0}}
elements: {s: {type: shaft, from: a, to: b, k: 1.0e4, c: 1.0}, d: {type: damper, from: b, to: ground, c: 1.0}}
loads:
  - {on: a, torque: {table: '$2', column: tq}}
sensors: {wb: {quantity: speed, of: b}, ts: {quantity: torque, of: s}}
simulation: {t_end: 0.01, dt_out: 0.001}
EOF
}
rule="is outside the model file's directory and every data path: a table must be inside the model's directory tree (after symlinks) or a directory given with --data-path DIR or DTSIM_DATA_PATH"

# --- confinement: /etc/passwd is refused by the rule, no passwd line echoed
model passwd.yaml /etc/passwd
run passwd run m/passwd.yaml
expect passwd 2 "m/passwd.yaml:4:29: table file '/etc/passwd' $rule"
if grep -q "root:\|daemon:" "$work/passwd.err"; then report passwd_no_content " passwd content in the message"; else
  report passwd_no_content ""; fi

# a table in d/, outside m/: refused, then allowed by --data-path or DTSIM_DATA_PATH
mkdir -p d
printf 'time,tq\n0,10\n1,10\n' >d/in.csv
model outside.yaml ../d/in.csv
run outside run m/outside.yaml
expect outside 2 "table file '../d/in.csv' $rule"
run data_path run m/outside.yaml --data-path d
expect data_path 0
[ "$(wc -l <"$work/data_path.out")" -eq 12 ] || report data_path_rows " $(wc -l <"$work/data_path.out") lines"
run data_path_eq run m/outside.yaml --data-path=d
expect data_path_eq 0
DTSIM_DATA_PATH=":/nonexistent-not-needed-$$:" run env_bad run m/outside.yaml
expect env_bad 2 "data path '/nonexistent-not-needed-$$': No such file or directory"
DTSIM_DATA_PATH="::$work/d:" run env_ok run m/outside.yaml
expect env_ok 0
run data_path_missing run m/outside.yaml --data-path
expect data_path_missing 2 "dtsim run: --data-path needs a value (DIR)"
run data_path_nodir run m/outside.yaml --data-path d/in.csv
expect data_path_nodir 2 "data path 'd/in.csv': Not a directory"
# a symlink inside m/ that points outside is judged by its target
ln -s ../d/in.csv m/link.csv
model link.yaml link.csv
run link run m/link.yaml
expect link 2 "table file 'link.csv' $rule"

# every command that loads a model takes --data-path
printf 'time,wb\n' >rec.csv
for i in $(seq 0 100); do printf '%s,0\n' "$(awk -v i="$i" 'BEGIN{print i*1e-4}')" >>rec.csv; done
cmds=("modes" "compare" "sweep --excite a --freq 1:2 --points 2" "campbell --orders 1 --rpm 100:200"
      "fit --data rec.csv --free s.k" "diagnose --data rec.csv")
for c in "${cmds[@]}"; do
  name=${c%% *}
  # shellcheck disable=SC2086
  run "${name}_confined" $c m/outside.yaml
  expect "${name}_confined" 2 "$rule"
  # shellcheck disable=SC2086
  run "${name}_data_path" $c m/outside.yaml --data-path d
  if grep -qF "is outside" "$work/${name}_data_path.err"; then
    report "${name}_data_path" " still refused: $(head -c 200 "$work/${name}_data_path.err")"
  else
    report "${name}_data_path" ""
  fi
done

printf 'time,tq\n0,10\n1,10\n' >m/in.csv
model plain.yaml in.csv

# --- tables that are not regular text files (issue 14 item 4, issue 11 item 7)
mkdir -p m/dir.csv
model dir.yaml dir.csv
run dir run m/dir.yaml
expect dir 2 "m/dir.yaml:4:29: table file: m/dir.csv: cannot open table file: Is a directory"
mkfifo m/fifo.csv
model fifo.yaml fifo.csv
start=$(date +%s)
run fifo run m/fifo.yaml
expect fifo 2 "cannot open table file: a FIFO, not a regular file"
[ $(($(date +%s) - start)) -lt 10 ] || report fifo_fast " took $(($(date +%s) - start)) s"
ln -s /dev/zero m/zero.csv
model zero.yaml zero.csv
run zero run m/zero.yaml --data-path /dev
expect zero 2 "cannot open table file: a character device, not a regular file"
head -c 3000 /bin/sh >m/binary.csv
model binary.yaml binary.csv
run binary run m/binary.yaml
expect binary 2 "m/binary.yaml:4:29: table file: m/binary.csv:1:"
if LC_ALL=C grep -q '[^[:print:][:space:]]' "$work/binary.err"; then
  report binary_no_raw_bytes " raw bytes in the message"
else
  report binary_no_raw_bytes ""
fi
printf 'time,,tq\n0,1,2\n' >m/empty_name.csv
model empty_name.yaml empty_name.csv
run empty_name run m/empty_name.yaml
expect empty_name 2 "m/empty_name.csv:1:6: header column 2 has no name (expected a name between the commas)"

# recordings (fit/diagnose --data) go through the same reader: no blocking, no raw bytes
run rec_dir fit m/plain.yaml --data m/dir.csv --free s.k
expect rec_dir 2 "m/dir.csv: cannot open table file: Is a directory"
run rec_fifo diagnose m/plain.yaml --data m/fifo.csv
expect rec_fifo 2 "m/fifo.csv: cannot open table file: a FIFO, not a regular file"
printf '%s,wb\n0,1\n' "$(printf 'x%.0s' $(seq 100))" >rec_long.csv
run rec_long fit m/plain.yaml --data rec_long.csv --free s.k
expect rec_long 2 "rec_long.csv:1:1: recording has no 'time' column (columns: first is '$(printf 'x%.0s' $(seq 40))')"

# --- alias bomb: a 200 KB scalar aliased 100 x 100 (206 KB, 2 GB expanded)
"$py" - <<'EOF'
s = "a: &a '" + "x" * 200000 + "'\n"
s += "b: &b [" + ", ".join(["*a"] * 100) + "]\n"
s += "c: [" + ", ".join(["*b"] * 100) + "]\n"
open("bomb.yaml", "w").write(s)
EOF
start=$(date +%s)
run bomb run bomb.yaml
expect bomb 2 "bomb.yaml:2:" "aliases expand the document beyond 16 times the file's size" "refused as an alias bomb"
[ $(($(date +%s) - start)) -lt 10 ] || report bomb_fast " took $(($(date +%s) - start)) s"

# --- x- keys are user metadata (issue 11 item 9): same output as without them
sed -e '1i x-notes: {owner: test, list: [1, 2]}' \
    -e 's/c: 1.0}, d:/c: 1.0, x-notes: measured}, x-group: shafts, d:/' m/plain.yaml >m/meta.yaml
run plain run m/plain.yaml
run meta run m/meta.yaml
expect meta 0
if [ "$out" = "$(cat "$work/plain.out")" ] && [ -n "$out" ]; then report meta_same ""; else
  report meta_same " output differs from the model without x- keys"; fi

# --- a unit udunits2's lexer leaks on (suppressed in tests/lsan.supp): a clean exit 2
run unit_leak run "$src/tests/bad/unit_lexer_leak.yaml"
expect unit_leak 2 "unit_lexer_leak.yaml:3:19: inertia 'a': 'J': unknown unit 'count^5.0e(-5' in '1 count^5.0e(-5'"

# --- control characters from YAML escapes are escaped in messages, never sent raw
printf 'inertias: {a: {J: 1.0}}\nelements: {e: {type: "\\e[2J\\a", from: a, to: ground}}\nsimulation: {t_end: 0.1, dt_out: 0.1}\n' >esc.yaml
run esc run esc.yaml
expect esc 2 "esc.yaml:2:22: element 'e': unknown type '\\x1b[2J\\x07'"
if LC_ALL=C grep -q "$(printf '\033')" "$work/esc.err"; then report esc_raw " raw ESC in the message"; else report esc_raw ""; fi

# --- dtsim g --step 1e-300: refused with a short message (no 300-digit count)
run g_step g --step 1e-300
expect g_step 2 "dtsim g: 8e+300 points is too many (at most 10000000); use a larger --step"
[ "${#err}" -lt 200 ] || report g_step_short " message of ${#err} characters"

echo "cli_hostile: $pass passed, $fail failed"
[ "$fail" -eq 0 ]
