#!/usr/bin/env bash
# dtsim CLI: `dtsim run` on examples/gearbox.yaml (output table, --stats,
# --set, stdout output, solver failure -> exit 3 and OUT.incomplete.csv,
# unwritable output -> exit 4), `dtsim g` and examples/figure6.sh.
#
# usage: bash tests/cli_run.sh DTSIM SOURCE_ROOT
. "$(dirname "${BASH_SOURCE[0]}")/lib_cli.sh"
model=$src/examples/gearbox.yaml
failmodel=$src/tests/cli/solver_fail.yaml
header="time,motor_speed,load_speed,shaft_torque,sp1_contact"

# Every data field of a CSV a finite decimal number and every row NF wide.
all_finite() {
  awk -F, -v nf="$2" 'NR > 1 {
      if (NF != nf) { bad = 1; exit }
      for (i = 1; i <= NF; i++)
        if ($i !~ /^[-+]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][-+]?[0-9]+)?$/) { bad = 1; exit }
    } END { exit bad }' "$1"
}

# Times of the data rows are k*dt exactly (to 1e-9 relative), k = 0, 1, ...
times_ok() {
  awk -F, -v dt="$2" 'NR > 1 { t = (NR - 2) * dt; d = $1 - t; if (d < 0) d = -d
      if (d > 1e-9 * (1 + t)) { bad = 1; exit } } END { exit bad }' "$1"
}

# Files matching a glob in the working directory (for leftover temp files).
leftovers() { (shopt -s nullglob; set -- $1; echo "$*"); }

# --- 1. the example model ------------------------------------------------------
{
  p=""
  "$dtsim" run "$model" -o out.csv 2>run.err
  rc=$?
  [ "$rc" -eq 0 ] || p+=" exit status $rc (expected 0): $(head -c 300 run.err);"
  if [ -f out.csv ]; then
    [ "$(head -n 1 out.csv)" = "$header" ] || p+=" header is '$(head -n 1 out.csv)';"
    [ "$(rows out.csv)" -eq 10001 ] || p+=" $(rows out.csv) rows (expected 10001);"
    times_ok out.csv 2e-4 || p+=" times are not k*2e-4;"
    [ "$(tail -n 1 out.csv | cut -d, -f1)" = "2" ] || p+=" last time is not 2;"
    all_finite out.csv 5 || p+=" a field is not a finite number or a row is not 5 wide;"
  else
    p+=" no out.csv;"
  fi
  [ -z "$(leftovers 'out.csv.tmp*')" ] || p+=" temp files left: $(leftovers 'out.csv.tmp*');"
  report run_gearbox "$p"
}

# --- 2. --stats --------------------------------------------------------------------
{
  p=""
  "$dtsim" run "$model" -o stats.csv --stats 2>stats.err
  rc=$?
  [ "$rc" -eq 0 ] || p+=" exit status $rc;"
  for k in steps rhs_evals jac_evals events; do
    grep -Eq "^$k: [1-9][0-9]*$" stats.err || p+=" no '$k: N' (N > 0) on stderr;"
  done
  grep -Eq '^wall_time_s: [0-9]+(\.[0-9]+)?$' stats.err || p+=" no 'wall_time_s: X' on stderr;"
  cmp -s stats.csv out.csv || p+=" the table differs from the run without --stats;"
  report run_stats "$p"
}

# --- 3. --set: rigid spline and a softer mesh ------------------------------------
{
  p=""
  "$dtsim" run "$model" --set sp1.G=rigid --set m1.k=1.5e8 -o rigid.csv 2>rigid.err
  rc=$?
  [ "$rc" -eq 0 ] || p+=" exit status $rc: $(head -c 300 rigid.err);"
  if [ -f rigid.csv ]; then
    [ "$(head -n 1 rigid.csv)" = "$header" ] || p+=" header is '$(head -n 1 rigid.csv)';"
    [ "$(rows rigid.csv)" -eq 10001 ] || p+=" $(rows rigid.csv) rows (expected 10001);"
    all_finite rigid.csv 5 || p+=" a field is not a finite number;"
    n24=$(awk -F, 'NR > 1 && $5 != 24' rigid.csv | wc -l)
    [ "$n24" -eq 0 ] || p+=" $n24 rows with sp1_contact != 24;"
    # the exact run has partial contact; the results differ
    nlt=$(awk -F, 'NR > 1 && $5 < 24' out.csv | wc -l)
    [ "$nlt" -gt 0 ] || p+=" the exact run has sp1_contact 24 throughout;"
    ndiff=$(paste -d, <(cut -d, -f2 out.csv) <(cut -d, -f2 rigid.csv) |
            awk -F, 'NR > 1 { d = $1 - $2; if (d < 0) d = -d; if (d > 1e-3) n++ } END { print n + 0 }')
    [ "$ndiff" -gt 0 ] || p+=" motor_speed is the same as in the exact run;"
  else
    p+=" no rigid.csv;"
  fi
  report run_set_rigid "$p"
}

# --- 4. --set simulation.t_end, --t-end ------------------------------------------
{
  p=""
  "$dtsim" run "$model" --set simulation.t_end=0.1 -o short.csv 2>short.err
  rc=$?
  [ "$rc" -eq 0 ] || p+=" exit status $rc;"
  [ -f short.csv ] && [ "$(rows short.csv)" -eq 501 ] || p+=" not 501 rows;"
  [ -f short.csv ] && [ "$(tail -n 1 short.csv | cut -d, -f1)" = "0.1" ] || p+=" last time is not 0.1;"
  report run_set_t_end "$p"
}
{
  p=""
  "$dtsim" run "$model" --t-end 0.1 -o short2.csv 2>/dev/null
  rc=$?
  [ "$rc" -eq 0 ] || p+=" exit status $rc;"
  [ -f short2.csv ] && [ "$(rows short2.csv)" -eq 501 ] || p+=" not 501 rows;"
  report run_opt_t_end "$p"
}

# --- 5. output on stdout without -o -------------------------------------------------
{
  p=""
  mkdir stdout_dir
  (cd stdout_dir && "$dtsim" run "$model" --set simulation.t_end=0.1 >../stdout.csv 2>../stdout.err)
  rc=$?
  [ "$rc" -eq 0 ] || p+=" exit status $rc;"
  cmp -s stdout.csv short.csv || p+=" stdout differs from the -o file;"
  [ -z "$(ls -A stdout_dir)" ] || p+=" files written: $(ls -A stdout_dir);"
  [ ! -s stdout.err ] || p+=" stderr not empty: $(head -c 200 stdout.err);"
  report run_stdout "$p"
}

# --- 6. relative model path: the table is found next to the model -----------------
{
  p=""
  (cd "$src" && "$dtsim" run examples/gearbox.yaml --set simulation.t_end=0.1 -o "$work/rel.csv" 2>"$work/rel.err")
  rc=$?
  [ "$rc" -eq 0 ] || p+=" exit status $rc: $(head -c 300 rel.err);"
  cmp -s rel.csv short.csv || p+=" differs from the run with an absolute path;"
  report run_relative_path "$p"
}

# --- 7. solver failure -> exit 3, OUT.incomplete.csv ---------------------------------
{
  p=""
  "$dtsim" run "$failmodel" -o fail.csv 2>fail.err
  rc=$?
  [ "$rc" -eq 3 ] || p+=" exit status $rc (expected 3);"
  grep -qF "t = 0.05" fail.err || p+=" stderr does not give the time t = 0.05;"
  grep -qF "'s1'" fail.err || p+=" stderr does not name an element;"
  grep -qF "fail.incomplete.csv" fail.err || p+=" stderr does not name fail.incomplete.csv;"
  [ ! -e fail.csv ] || p+=" fail.csv exists;"
  if [ -f fail.incomplete.csv ]; then
    case "$(head -n 1 fail.incomplete.csv)" in
      "# INCOMPLETE"*) ;;
      *) p+=" first line is '$(head -n 1 fail.incomplete.csv)';" ;;
    esac
    [ "$(sed -n 2p fail.incomplete.csv)" = "time,wa,tq" ] || p+=" no header on line 2;"
    n=$(($(wc -l <fail.incomplete.csv) - 2))
    [ "$n" -eq 51 ] || p+=" $n rows (expected 51: t = 0 .. 0.05);"
  else
    p+=" no fail.incomplete.csv;"
  fi
  [ -z "$(leftovers 'fail*.tmp*')" ] || p+=" temp files left: $(leftovers 'fail*.tmp*');"
  report solver_failure "$p"
}
{
  # the message is well formed: its parentheses balance
  p=""
  msg=$(grep -F "solver failure" fail.err | head -n 1)
  opens=$(tr -cd '(' <<<"$msg" | wc -c)
  closes=$(tr -cd ')' <<<"$msg" | wc -c)
  [ -n "$msg" ] || p+=" no 'solver failure' line;"
  [ "$opens" -eq "$closes" ] || p+=" unbalanced parentheses ($opens '(' vs $closes ')'): $msg;"
  report solver_failure_message "$p"
}
{
  # without -o the rows are streamed to stdout as computed: the banner comes
  # last (the same lines as fail.incomplete.csv, its first line at the end)
  p=""
  "$dtsim" run "$failmodel" >fail_stdout.csv 2>/dev/null
  rc=$?
  [ "$rc" -eq 3 ] || p+=" exit status $rc (expected 3);"
  case "$(tail -n 1 fail_stdout.csv)" in
    "# INCOMPLETE"*) ;;
    *) p+=" last line is '$(tail -n 1 fail_stdout.csv)';" ;;
  esac
  cmp -s fail_stdout.csv <(tail -n +2 fail.incomplete.csv; head -n 1 fail.incomplete.csv) ||
    p+=" differs from fail.incomplete.csv with its banner last;"
  report solver_failure_stdout "$p"
}
{
  # too much accuracy requested: CVODE gives up at once (only the t = 0 row)
  p=""
  "$dtsim" run "$model" --set simulation.rtol=1e-18 --set simulation.atol=1e-300 -o acc.csv 2>acc.err
  rc=$?
  [ "$rc" -eq 3 ] || p+=" exit status $rc (expected 3);"
  grep -qF "CV_TOO_MUCH_ACC" acc.err || p+=" no CV_TOO_MUCH_ACC on stderr;"
  [ ! -e acc.csv ] || p+=" acc.csv exists;"
  [ -f acc.incomplete.csv ] && [ "$(wc -l <acc.incomplete.csv)" -eq 3 ] ||
    p+=" acc.incomplete.csv missing or not banner + header + 1 row;"
  report solver_too_much_accuracy "$p"
}

# --- 8. cannot write -> exit 4 --------------------------------------------------------
{
  p=""
  "$dtsim" run "$model" --set simulation.t_end=0.01 -o "$work/no_such_dir/out.csv" 2>nowrite.err
  rc=$?
  [ "$rc" -eq 4 ] || p+=" exit status $rc (expected 4);"
  grep -qF "no_such_dir/out.csv" nowrite.err || p+=" stderr does not name the file;"
  report run_cannot_write "$p"
}

# --- 9. dtsim g -------------------------------------------------------------------------
{
  p=""
  "$dtsim" g --teeth 5 --alpha 0.5 --from -4 --to 4 --step 0.01 >g.csv 2>g.err
  rc=$?
  [ "$rc" -eq 0 ] || p+=" exit status $rc;"
  [ "$(head -n 1 g.csv)" = "x,G_exact,G_approx" ] || p+=" header is '$(head -n 1 g.csv)';"
  [ "$(rows g.csv)" -eq 801 ] || p+=" $(rows g.csv) rows (expected 801);"
  all_finite g.csv 3 || p+=" a field is not a finite number;"
  ge() { awk -F, -v x="$1" 'NR > 1 && $1 + 0 == x + 0 { print $2 }' g.csv; }
  for xv in "2 1.5" "3 5" "-2 -1.5" "-3 -5" "0.5 0" "4 10"; do
    set -- $xv
    v=$(ge "$1")
    awk -v v="$v" -v e="$2" 'BEGIN { d = v - e; exit !(v != "" && d < 1e-9 && d > -1e-9) }' ||
      p+=" G_exact($1) = '$v' (expected $2);"
  done
  report g_table "$p"
}
{
  p=""
  for args in "--teeth 0" "--teeth 2.5" "--teeth abc" "--step 0" "--from 1 --to 0" \
              "--alpha -1" "--bogus 1" "--teeth" "stray" "--teeth 5 --values 1,2"; do
    # shellcheck disable=SC2086
    "$dtsim" g $args >gbad.out 2>gbad.err
    rc=$?
    [ "$rc" -eq 2 ] || p+=" '$args': exit status $rc (expected 2);"
    [ -s gbad.err ] || p+=" '$args': no message on stderr;"
    [ ! -s gbad.out ] || p+=" '$args': output on stdout;"
  done
  report g_bad_args "$p"
}

# --- 10. examples/figure6.sh -----------------------------------------------------------------
{
  p=""
  bash "$src/examples/figure6.sh" "$dtsim" "$work/fig6" >fig6.out 2>fig6.err
  rc=$?
  [ "$rc" -eq 0 ] || p+=" exit status $rc: $(head -c 300 fig6.err);"
  [ -s fig6/figure6.csv ] || p+=" no figure6.csv;"
  [ -s fig6/figure6.png ] || p+=" no figure6.png;"
  cmp -s fig6/figure6.csv g.csv || p+=" figure6.csv differs from the dtsim g table;"
  report figure6_sh "$p"
}

echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
