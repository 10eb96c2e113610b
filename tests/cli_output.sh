#!/usr/bin/env bash
# dtsim CLI: nothing lost, nothing clobbered, bounded work.
#  - `run` streams rows (memory does not grow with them); SIGINT / SIGTERM
#    keep OUT.incomplete.csv (first line `# INCOMPLETE`) and exit 130 / 143,
#    on stdout the mark comes last; no temporary file is ever left;
#  - an unwritable -o is found before simulating (exit 4 at once);
#  - outputs onto symlinks write the target, onto devices and FIFOs write in
#    place (never replaced), write errors (also on stdout) are exit 4;
#  - what cannot finish is refused or ended within seconds with a message
#    (max_step 5e-324, initial speed 1e308, k_tooth 1e308), a solver failure
#    never prints nan, --max-wall / simulation.max_wall_s end like a failure;
#  - the output size is bounded before simulating (--max-output), a warning
#    above 1 GB, a progress line on a terminal only (--quiet silences it).
#
# usage: bash tests/cli_output.sh DTSIM SOURCE_ROOT
. "$(dirname "${BASH_SOURCE[0]}")/lib_cli.sh"
gear=$src/examples/gearbox.yaml
failmodel=$src/tests/cli/solver_fail.yaml
header="time,motor_speed,load_speed,shaft_torque,sp1_contact"

# J theta'' = -k theta: a cheap model whose rows cost little to compute
cat >osc.yaml <<'EOF'
inertias: {a: {J: 0.25}}
elements: {s: {type: shaft, from: a, to: ground, k: 100.0}}
sensors: {w: {quantity: speed, of: a}, T: {quantity: torque, of: s}}
simulation: {t_end: 1.0, dt_out: 1.0e-5}
initial: {speed: 3.0}
EOF

# every data row NF fields (no row cut in half)
whole_rows() { awk -F, -v nf="$2" '!/^#/ && NF != nf { bad = 1 } END { exit bad }' "$1"; }
# peak resident memory [kB] of `dtsim ARGS...` (stdout discarded)
peak_kb() {
  "$py" -c 'import resource, subprocess, sys
subprocess.run(sys.argv[1:], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)' "$dtsim" "$@"
}
# start `dtsim run LONG -o OUT` in the background, wait until it streams;
# SIGINT set back to its default first (a script's background job inherits
# it ignored, and dtsim keeps an ignored SIGINT ignored)
start_long() { # OUT (or - for stdout) ERRFILE
  local dfl='import os, signal, sys; signal.signal(signal.SIGINT, signal.SIG_DFL); os.execv(sys.argv[1], sys.argv[1:])'
  if [ "$1" = - ]; then
    "$py" -c "$dfl" "$dtsim" run "$gear" --set simulation.t_end=100 >long_stdout.csv 2>"$2" &
  else
    "$py" -c "$dfl" "$dtsim" run "$gear" --set simulation.t_end=100 -o "$1" 2>"$2" &
  fi
  bg=$!
  for _ in $(seq 100); do
    if [ "$1" = - ]; then [ -s long_stdout.csv ] && break; else [ -n "$(leftovers "$1.tmp*")" ] && break; fi
    sleep 0.1
  done
  sleep 0.5
}

# --- 1. rows streamed: memory does not grow with the rows --------------------
{
  p=""
  small=$(peak_kb run osc.yaml --set simulation.t_end=0.1 -o small.csv)
  big=$(peak_kb run osc.yaml --set simulation.t_end=10 -o big.csv)
  [ "$(rows big.csv)" -eq 1000001 ] || p+=" big.csv has $(rows big.csv) rows (expected 1000001);"
  # holding 1e6 rows x 3 columns would take 24 MB more
  [ "$big" -lt $((small + 6000)) ] || p+=" peak memory ${big} kB for 1e6 rows vs ${small} kB for 1e4;"
  whole_rows big.csv 3 || p+=" a row of big.csv is not 3 fields wide;"
  report stream_memory_bounded "$p"
}

# --- 2. SIGINT / SIGTERM keep the rows, exit 130 / 143, no temporary file -------
for sig in INT TERM; do
  p=""
  start_long "sig$sig.csv" "sig$sig.err"
  kill -s "$sig" "$bg"
  wait "$bg"
  rc=$?
  want=$([ "$sig" = INT ] && echo 130 || echo 143)
  [ "$rc" -eq "$want" ] || p+=" exit status $rc (expected $want);"
  inc=sig$sig.incomplete.csv
  if [ -f "$inc" ]; then
    first=$(head -n 1 "$inc")
    case "$first" in
      "# INCOMPLETE: interrupted by SIG$sig at t = "*" s") ;;
      *) p+=" first line is '$first';" ;;
    esac
    [ "$(sed -n 2p "$inc")" = "$header" ] || p+=" line 2 is not the header;"
    n=$(($(wc -l <"$inc") - 2))
    [ "$n" -gt 100 ] || p+=" only $n rows kept;"
    whole_rows "$inc" 5 || p+=" a row is not 5 fields wide;"
    # the banner's time is that of the last row kept
    tl=$(tail -n 1 "$inc" | cut -d, -f1)
    [ "$first" = "# INCOMPLETE: interrupted by SIG$sig at t = $tl s" ] || p+=" banner time is not the last row's ($tl);"
    grep -qF "dtsim run: interrupted by SIG$sig at t = $tl s: the $n rows computed so far are in '$inc'" "sig$sig.err" ||
      p+=" stderr: $(head -c 300 "sig$sig.err");"
  else
    p+=" no $inc;"
  fi
  [ ! -e "sig$sig.csv" ] || p+=" sig$sig.csv exists;"
  [ -z "$(leftovers "sig$sig*.tmp*")" ] || p+=" temporary files left: $(leftovers "sig$sig*.tmp*");"
  report "signal_$sig" "$p"
done
{
  # on stdout the rows are already out: the mark comes last
  p=""
  start_long - sigout.err
  kill -s INT "$bg"
  wait "$bg"
  rc=$?
  [ "$rc" -eq 130 ] || p+=" exit status $rc (expected 130);"
  [ "$(head -n 1 long_stdout.csv)" = "$header" ] || p+=" first line is not the header;"
  case "$(tail -n 1 long_stdout.csv)" in
    "# INCOMPLETE: interrupted by SIGINT at t = "*) ;;
    *) p+=" last line is '$(tail -n 1 long_stdout.csv)';" ;;
  esac
  whole_rows long_stdout.csv 5 || p+=" a row is not 5 fields wide;"
  grep -qF "dtsim run: interrupted by SIGINT at t = " sigout.err || p+=" no message on stderr;"
  report signal_stdout "$p"
}

# --- 3. an unwritable output is found before simulating --------------------------
{
  p=""
  "$dtsim" run "$gear" --set simulation.t_end=100 --stats -o "$work/no_such_dir/x.csv" 2>nodir.err
  rc=$?
  [ "$rc" -eq 4 ] || p+=" exit status $rc (expected 4);"
  [ "$(cat nodir.err)" = "dtsim run: cannot write '$work/no_such_dir/x.csv': No such file or directory" ] ||
    p+=" stderr: $(head -c 300 nodir.err);"
  mkdir adir
  "$dtsim" run osc.yaml -o adir 2>isdir.err
  rc=$?
  [ "$rc" -eq 4 ] || p+=" directory: exit status $rc (expected 4);"
  [ "$(cat isdir.err)" = "dtsim run: cannot write 'adir': Is a directory" ] || p+=" stderr: $(cat isdir.err);"
  report unwritable_before_simulating "$p"
}

# --- 4. symlinks: the target is written, the link stays ------------------------------
{
  p=""
  "$dtsim" run osc.yaml -o ref.csv 2>/dev/null
  mkdir -p tdir
  echo old >tdir/target.csv
  ln -s tdir/target.csv link.csv
  ln -s tdir/new.csv dangling.csv
  "$dtsim" run osc.yaml -o link.csv 2>/dev/null || p+=" link: exit status $?;"
  "$dtsim" run osc.yaml -o dangling.csv 2>/dev/null || p+=" dangling link: exit status $?;"
  [ -L link.csv ] && [ -L dangling.csv ] || p+=" a link was replaced;"
  cmp -s tdir/target.csv ref.csv || p+=" the link's target does not hold the table;"
  cmp -s tdir/new.csv ref.csv || p+=" the dangling link's target was not created;"
  ln -s tdir/modes.json modes_link.json
  "$dtsim" modes "$gear" --json modes_link.json >/dev/null 2>&1 || p+=" modes --json: exit status $?;"
  [ -L modes_link.json ] && head -c 1 tdir/modes.json | grep -q '{' || p+=" modes --json did not write the target;"
  ln -s tdir/campbell.json campbell_link.json
  "$dtsim" campbell "$gear" --orders 1 --rpm 1000:2000 --json campbell_link.json >/dev/null 2>&1 ||
    p+=" campbell --json: exit status $?;"
  [ -L campbell_link.json ] && grep -q '"rpm_range"' tdir/campbell.json || p+=" campbell --json did not write the target;"
  # plots (PLplot draws into a temporary file) and compare's JSON the same way
  mkdir -p pdir
  ln -s ../tdir/shapes.png pdir/mode_shapes.png
  "$dtsim" modes "$gear" --plot pdir >/dev/null 2>&1 || p+=" modes --plot: exit status $?;"
  [ -L pdir/mode_shapes.png ] && [ "$(head -c 4 tdir/shapes.png | tail -c 3)" = "PNG" ] ||
    p+=" modes --plot did not write the link's target;"
  ln -s tdir/compare.json compare_link.json
  "$dtsim" compare "$gear" --splines rigid --t-end 0.05 --json compare_link.json >/dev/null 2>&1
  [ -L compare_link.json ] && grep -q '"splines"' tdir/compare.json || p+=" compare --json did not write the target;"
  [ -z "$(leftovers 'tdir/*.tmp*')$(leftovers '*.tmp*')$(leftovers 'pdir/*.tmp*')" ] || p+=" temporary files left;"
  report symlink_target_written "$p"
}

# --- 5. devices and FIFOs: written in place, never replaced ----------------------------
if [ "$(id -u)" -eq 0 ] && mknod full c 1 7 2>/dev/null && mknod null c 1 3 2>/dev/null; then
  p=""
  "$dtsim" run osc.yaml -o null 2>null.err
  rc=$?
  [ "$rc" -eq 0 ] || p+=" null: exit status $rc: $(cat null.err);"
  [ -c null ] || p+=" the null device was replaced;"
  for cmd in "run osc.yaml -o full" "modes $gear --json full" "campbell $gear --orders 1 --rpm 1000:2000 --json full" \
             "sweep $gear --excite load --freq 10:20 --points 2 -o full" \
             "compare $gear --splines rigid --t-end 0.05 --json full"; do
    # shellcheck disable=SC2086
    "$dtsim" $cmd >/dev/null 2>full.err
    rc=$?
    [ "$rc" -eq 4 ] || p+=" '$cmd': exit status $rc (expected 4);"
    [ -c full ] || p+=" '$cmd' replaced the device node;"
  done
  grep -qF "cannot write 'full': No space left on device" full.err || p+=" sweep: $(cat full.err);"
  "$dtsim" run osc.yaml -o full 2>full.err
  [ "$(cat full.err)" = "dtsim run: cannot write 'full': No space left on device" ] || p+=" run: $(cat full.err);"
  mkfifo fifo
  cat fifo >fifo_got.csv &
  reader=$!
  "$dtsim" run osc.yaml -o fifo 2>/dev/null || p+=" fifo: exit status $?;"
  wait "$reader"
  [ -p fifo ] || p+=" the FIFO was replaced;"
  cmp -s fifo_got.csv ref.csv || p+=" the reader did not get the table;"
  [ -z "$(leftovers '*.tmp*')" ] || p+=" temporary files left: $(leftovers '*.tmp*');"
  report special_files_in_place "$p"
else
  echo "SKIP special_files_in_place (needs root for mknod)"
fi

# --- 6. write errors on standard output are exit 4 --------------------------------------
{
  p=""
  for args in "run $gear" "run osc.yaml --set simulation.t_end=0.001" "modes $gear" "g" "--version"; do
    # shellcheck disable=SC2086
    "$dtsim" $args >/dev/full 2>full_out.err
    rc=$?
    [ "$rc" -eq 4 ] || p+=" '$args': exit status $rc (expected 4);"
    grep -qF "cannot write to standard output: No space left on device" full_out.err ||
      grep -qF "error writing the table to stdout" full_out.err ||
      grep -qF "cannot write the table: No space left on device" full_out.err || p+=" '$args': $(head -c 200 full_out.err);"
  done
  report stdout_write_errors "$p"
}

# --- 7. what cannot finish: refused or ended within seconds, with a message --------------
{
  p=""
  timeout 60 "$dtsim" run "$gear" --set simulation.max_step=5.0e-324 --set simulation.t_end=0.1 -o ms.csv 2>ms.err
  rc=$?
  [ "$rc" -eq 2 ] || p+=" max_step: exit status $rc (expected 2);"
  grep -qF "'simulation': t_end/max_step = inf steps is beyond the solver's cap of 100000000 steps: 'max_step' must be 0 (none) or >= 1e-09 s" ms.err ||
    p+=" max_step: $(cat ms.err);"
  timeout 60 "$dtsim" run "$gear" --set initial.speed=1e308 -o sp.csv 2>sp.err
  rc=$?
  [ "$rc" -eq 2 ] || p+=" speed: exit status $rc (expected 2);"
  grep -qF "initial state: inertia 'motor' at 1e+308 rad/s cannot be simulated: the angle it reaches by t_end (|speed| x t_end) overflows the range of doubles (1.8e308); give a smaller initial speed" sp.err ||
    p+=" speed: $(cat sp.err);"
  [ -z "$(leftovers 'ms.csv*')$(leftovers 'sp.csv*')" ] || p+=" files written: $(leftovers 'ms.csv*') $(leftovers 'sp.csv*');"
  timeout 60 "$dtsim" run "$gear" --set sp1.k_tooth=1e308 -o kt.csv 2>kt.err
  rc=$?
  [ "$rc" -eq 3 ] || p+=" k_tooth: exit status $rc (expected 3);"
  grep -qF "(Jacobian not finite): element 'sp1' (spline): its torque slope (1e+308) over the inertias it connects overflows the range of doubles" kt.err ||
    p+=" k_tooth: $(cat kt.err);"
  [ -f kt.incomplete.csv ] || p+=" k_tooth: no kt.incomplete.csv;"
  timeout 60 "$dtsim" run "$gear" --set sp1.k_tooth=1e50 -o st.csv 2>st.err
  rc=$?
  [ "$rc" -eq 3 ] || p+=" stall: exit status $rc (expected 3);"
  grep -qF "solver stalled at t = 0.000484" st.err && grep -qF "the stiffest element is 'sp1' (spline)" st.err ||
    p+=" stall: $(cat st.err);"
  report cannot_finish "$p"
}
{
  p=""
  "$dtsim" run "$failmodel" -o f.csv 2>f.err
  grep -qiw nan f.err && p+=" nan in the message: $(cat f.err);"
  grep -qF "was changing fastest (|dT/dt| is not finite: the speed of inertia 'a' overflows)" f.err ||
    p+=" $(head -n 1 f.err);"
  grep -qiw nan f.incomplete.csv && p+=" nan in f.incomplete.csv;"
  report failure_message_without_nan "$p"
}

# --- 8. wall-clock limit: ends like a solver failure, rows kept -------------------------------
{
  p=""
  for how in "--max-wall 0.5" "--set simulation.max_wall_s=0.5"; do
    # shellcheck disable=SC2086
    timeout 60 "$dtsim" run "$gear" --set simulation.t_end=100 $how -o wall.csv 2>wall.err
    rc=$?
    [ "$rc" -eq 3 ] || p+=" '$how': exit status $rc (expected 3);"
    grep -qF "wall-clock limit of 0.5 s reached at t = " wall.err || p+=" '$how': $(head -c 300 wall.err);"
    case "$(head -n 1 wall.incomplete.csv 2>/dev/null)" in
      "# INCOMPLETE: wall-clock limit reached at t = "*) ;;
      *) p+=" '$how': first line '$(head -n 1 wall.incomplete.csv 2>/dev/null)';" ;;
    esac
    [ "$(($(wc -l <wall.incomplete.csv) - 2))" -gt 10 ] || p+=" '$how': rows not kept;"
    [ ! -e wall.csv ] || p+=" wall.csv exists;"
    rm -f wall.incomplete.csv
  done
  for v in abc 0 -1; do
    "$dtsim" run osc.yaml --max-wall "$v" -o mw.csv 2>mw.err
    rc=$?
    [ "$rc" -eq 2 ] || p+=" --max-wall $v: exit status $rc (expected 2);"
  done
  [ "$(cat mw.err)" = "dtsim run: --max-wall must be > 0, got '-1'" ] || p+=" --max-wall -1: $(cat mw.err);"
  "$dtsim" run osc.yaml --max-wall 2>mw.err
  head -n 1 mw.err | grep -qF "dtsim run: --max-wall needs a value" || p+=" no value: $(cat mw.err);"
  "$dtsim" run osc.yaml --set simulation.max_wall_s=-1 -o mw.csv 2>mw.err
  grep -qF "'simulation': 'max_wall_s' must be >= 0, got -1" mw.err || p+=" max_wall_s -1: $(cat mw.err);"
  report wall_clock_limit "$p"
}

# --- 9. output size bounded before simulating (rows x columns) ----------------------------------
{
  p=""
  {
    echo "inertias: {a: {J: 1.0}}"
    echo "elements: {d: {type: damper, from: a, to: ground, c: 1.0}}"
    echo "sensors:"
    for i in $(seq 40); do echo "  s$i: {quantity: speed, of: a}"; done
    echo "simulation: {t_end: 1.0, dt_out: 2.0e-8}"
  } >wide.yaml
  "$dtsim" run wide.yaml -o wide.csv 2>wide.err
  rc=$?
  [ "$rc" -eq 2 ] || p+=" 40 columns: exit status $rc (expected 2);"
  [ "$(cat wide.err)" = "dtsim run: the output would be up to 40.9 GB (50000001 rows x 41 columns), more than the bound of 10 GB; write fewer rows (simulation.dt_out, t_end) or raise the bound with --max-output SIZE" ] ||
    p+=" 40 columns: $(cat wide.err);"
  "$dtsim" run "$gear" --set simulation.dt_out=1e-5 --max-output 2M -o b.csv 2>b.err
  rc=$?
  [ "$rc" -eq 2 ] || p+=" --max-output 2M: exit status $rc (expected 2);"
  grep -qF "the output would be up to 19.6 MB (200001 rows x 5 columns), more than the bound of 2 MB" b.err ||
    p+=" --max-output 2M: $(cat b.err);"
  # above 1 GB: a warning first (then the unwritable output ends it at once)
  "$dtsim" run "$gear" --set simulation.dt_out=1e-7 -o "$work/no_such_dir/x.csv" 2>warn.err
  rc=$?
  [ "$rc" -eq 4 ] || p+=" warning case: exit status $rc (expected 4);"
  [ "$(head -n 1 warn.err)" = "dtsim run: warning: the output will be up to 1.96 GB (20000001 rows x 5 columns)" ] ||
    p+=" warning: $(head -n 1 warn.err);"
  "$dtsim" run "$gear" --set simulation.dt_out=1e-7 --quiet -o "$work/no_such_dir/x.csv" 2>quiet.err
  grep -q warning quiet.err && p+=" --quiet still warns;"
  for v in abc 5X -1; do
    "$dtsim" run osc.yaml --max-output "$v" -o mo.csv 2>mo.err
    rc=$?
    [ "$rc" -eq 2 ] || p+=" --max-output $v: exit status $rc (expected 2);"
  done
  [ "$(cat mo.err)" = "dtsim run: --max-output expects a size in bytes (e.g. 5e9, 500M, 20G; 0: no bound), got '-1'" ] ||
    p+=" --max-output -1: $(cat mo.err);"
  "$dtsim" run osc.yaml --max-output 0 -o mo.csv 2>mo.err || p+=" --max-output 0: exit status $?;"
  [ -z "$(leftovers '*.tmp*')" ] || p+=" temporary files left;"
  report output_size_bound "$p"
}

# --- 10. progress line: on a terminal only, --quiet silences it ------------------------------------
{
  p=""
  # stderr on a pseudo-terminal (python's pty), stdout to a file
  on_tty() {
    "$py" - "$@" <<'EOF'
import os, pty, subprocess, sys
m, s = pty.openpty()
with open("tty.csv", "w") as out:
    proc = subprocess.Popen(sys.argv[1:], stdout=out, stderr=s)
os.close(s)
data = b""
while True:
    try:
        chunk = os.read(m, 4096)
    except OSError:
        break
    if not chunk:
        break
    data += chunk
proc.wait()
sys.stdout.write(data.decode(errors="replace"))
sys.exit(proc.returncode)
EOF
  }
  long=("$dtsim" run "$gear" --set simulation.t_end=100 --max-wall 2.5)
  on_tty "${long[@]}" >tty.err
  grep -qE $'\rdtsim run: t = [0-9.e+-]+ of 100 s \\([0-9.]+ %\\), [0-9.e+-]+ s simulated per s, ETA [0-9]' tty.err ||
    p+=" no progress line on a terminal: $(head -c 300 tty.err | tr '\r' '|');"
  on_tty "${long[@]}" --quiet >tty_quiet.err
  grep -q "ETA" tty_quiet.err && p+=" progress line with --quiet;"
  "${long[@]}" >/dev/null 2>notty.err
  grep -q "ETA" notty.err && p+=" progress line when stderr is not a terminal;"
  report progress_line_on_terminal "$p"
}

echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
