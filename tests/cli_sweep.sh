#!/usr/bin/env bash
# dtsim CLI: `dtsim sweep` (stepped-sine forced response).  The eq. (9a)
# spline oscillator swept up and down (CSV header and rows, JSON, PNG plots,
# terminal table with the hysteresis band), threads 1 = threads 2, --set,
# invalid input -> exit 2 with a message and nothing written, solver failure
# -> exit 3, unwritable output -> exit 4 and no partial file.
#
# usage: bash tests/cli_sweep.sh DTSIM SOURCE_ROOT
. "$(dirname "${BASH_SOURCE[0]}")/lib_cli.sh"
gearbox=$src/examples/gearbox.yaml


# The eq. (9a) oscillator of tests/test_sweep.c: x'' + 2 zeta x' + G(x) = 10 + 0.6 cos
cat >osc.yaml <<'EOF'
model: spline_oscillator_9a
inertias:
  m: {J: 0.01, angle: 4.0e-3}
elements:
  sp: {type: spline, from: m, to: ground, teeth: 5, k_tooth: 1000.0, backlash: 1.0e-3,
       c: 0.316227766016838, spacing_errors: {pattern: linear, alpha: 0.5}, G: exact}
loads:
  - {on: m, torque: 10.0}
sensors:
  x: {quantity: relative_angle, of: sp}
  w: {quantity: speed, of: m}
  teeth: {quantity: teeth_in_contact, of: sp}
simulation: {t_end: 1.0, dt_out: 1.0e-3, rtol: 1.0e-9, atol: 1.0e-12}
EOF
header="freq_hz,branch,converged,periods,x_mean,x_amp1,x_amp2,x_amp3,x_phase1,x_p2p,w_mean,w_amp1,w_amp2,w_amp3,w_phase1,w_p2p,teeth_mean,teeth_amp1,teeth_amp2,teeth_amp3,teeth_phase1,teeth_p2p"

# --- 1. up and down sweep: CSV, JSON, plots, table ------------------------------
{
  p=""
  "$dtsim" sweep osc.yaml --excite m --freq 100:110 --points 11 --amp 0.6 --up-down \
    -o osc.csv --json osc.json --plot plots >osc.out 2>osc.err
  rc=$?
  [ "$rc" -eq 0 ] || p+=" exit status $rc: $(head -c 300 osc.err);"
  if [ -f osc.csv ]; then
    [ "$(head -n 1 osc.csv)" = "$header" ] || p+=" header is '$(head -n 1 osc.csv)';"
    [ "$(rows osc.csv)" -eq 22 ] || p+=" $(rows osc.csv) rows (expected 22);"
    [ "$(awk -F, 'NR > 1 && $2 == "up"' osc.csv | wc -l)" -eq 11 ] || p+=" not 11 up rows;"
    [ "$(sed -n 2p osc.csv | cut -d, -f1-2)" = "100,up" ] || p+=" first row is not 100,up;"
    [ "$(tail -n 1 osc.csv | cut -d, -f1-2)" = "100,down" ] || p+=" last row is not 100,down;"
    # inside the band (103..107 Hz) the down branch is far above the up branch
    up=$(awk -F, '$1 == 105 && $2 == "up" { print $6 }' osc.csv)
    dn=$(awk -F, '$1 == 105 && $2 == "down" { print $6 }' osc.csv)
    awk -v u="$up" -v d="$dn" 'BEGIN { exit !(d > 2 * u && u > 0) }' ||
      p+=" at 105 Hz x_amp1 down $dn is not > 2 x up $up;"
  else
    p+=" no osc.csv;"
  fi
  grep -q "up and down branches differ" osc.out || p+=" the table does not report the hysteresis band;"
  grep -q "^ *105 *up *yes" osc.out || p+=" no table row for 105 Hz up;"
  if [ -f osc.json ]; then
    python3 - osc.json <<'EOF' || p+=" JSON check failed;"
import json, sys
j = json.load(open(sys.argv[1]))
assert j["excite"] == "m" and j["amp"] == 0.6 and j["up_down"] is True, j
assert len(j["points"]) == 22 and j["points"][0]["branch"] == "up"
pt = j["points"][0]["sensors"]["x"]
assert len(pt["amp"]) == 3 and len(pt["phase"]) == 3 and pt["p2p"] > 0
x = [s for s in j["sensors"] if s["name"] == "x"][0]
assert x["hysteresis"] is not None and 102 < x["hysteresis"]["f_lo"] < x["hysteresis"]["f_hi"] < 108, x
EOF
  else
    p+=" no osc.json;"
  fi
  for s in x w teeth; do is_png "plots/sweep_$s.png" || p+=" no plots/sweep_$s.png;"; done
  [ -z "$(leftovers '*.tmp*')" ] || p+=" temp files left: $(leftovers '*.tmp*');"
  report sweep_up_down "$p"
}

# --- 2. threads 1 and 2 give the same table; --set changes it ------------------------
{
  p=""
  "$dtsim" sweep osc.yaml --excite m --freq 90:120 --points 6 --threads 1 -o t1.csv >/dev/null 2>t1.err
  rc1=$?
  "$dtsim" sweep osc.yaml --excite m --freq 90:120 --points 6 --threads 2 -o t2.csv >/dev/null 2>t2.err
  rc2=$?
  [ "$rc1" -eq 0 ] && [ "$rc2" -eq 0 ] || p+=" exit status $rc1 / $rc2;"
  cmp -s t1.csv t2.csv || p+=" threads 1 and 2 differ;"
  [ "$(awk -F, 'NR > 1 && $2 != "single"' t1.csv | wc -l)" -eq 0 ] || p+=" branch is not 'single';"
  "$dtsim" sweep osc.yaml --excite m --freq 90:120 --points 6 --set m.J=0.012 -o t3.csv >/dev/null 2>&1
  cmp -s t1.csv t3.csv && p+=" --set m.J changed nothing;"
  "$dtsim" sweep osc.yaml --excite m --freq 90:160 --points 3 --log -o log.csv >/dev/null 2>&1 ||
    p+=" --log failed;"
  f2=$(sed -n 3p log.csv | cut -d, -f1)
  awk -v f="$f2" 'BEGIN { d = f - 120; exit !(d < 1e-6 && d > -1e-6) }' || p+=" --log middle frequency $f2 (expected 120);"
  report sweep_threads_set "$p"
}

# --- 3. invalid input: exit 2, a message, nothing written ---------------------------------
{
  p=""
  check2() { # expected message fragment, args...
    local want=$1
    shift
    rm -f bad.csv
    "$dtsim" sweep "$@" -o bad.csv >bad.out 2>bad.err
    local rc=$?
    [ "$rc" -eq 2 ] || p+=" '$*': exit status $rc (expected 2);"
    grep -qF -- "$want" bad.err || p+=" '$*': stderr lacks '$want': $(head -c 200 bad.err);"
    [ ! -e bad.csv ] || p+=" '$*': bad.csv written;"
  }
  check2 "did you mean 'motor'" "$gearbox" --excite mtor --freq 20:400 --points 5
  check2 "is an element" "$gearbox" --excite sp1 --freq 20:400 --points 5
  check2 "0 < F0 < F1" "$gearbox" --excite motor --freq 400:20 --points 5
  check2 "0 < F0 < F1" "$gearbox" --excite motor --freq 0:20 --points 5
  check2 "F0:F1" "$gearbox" --excite motor --freq 20-400 --points 5
  check2 "--points must be an integer 2.." "$gearbox" --excite motor --freq 20:400 --points 1
  check2 "--points must be an integer" "$gearbox" --excite motor --freq 20:400 --points 2.5
  check2 "--amp must be > 0" "$gearbox" --excite motor --freq 20:400 --points 5 --amp 0
  check2 "--amp must be > 0" "$gearbox" --excite motor --freq 20:400 --points 5 --amp -3
  check2 "harmonics must be 1..31" "$gearbox" --excite motor --freq 20:400 --points 5 --harmonics 40
  check2 "missing --excite" "$gearbox" --freq 20:400 --points 5
  check2 "missing --points" "$gearbox" --excite motor --freq 20:400
  check2 "unknown option '--bogus'" "$gearbox" --excite motor --freq 20:400 --points 5 --bogus
  check2 "--start must be" "$gearbox" --excite motor --freq 20:400 --points 5 --start nowhere
  check2 "no_such.yaml" no_such.yaml --excite motor --freq 20:400 --points 5
  cat >accel.yaml <<'EOF'
inertias:
  a: {J: 0.01}
  b: {J: 0.02}
elements:
  s: {type: shaft, from: a, to: b, k: 1.0e4, c: 0.1}
loads:
  - {on: a, torque: 1.0}
sensors:
  wa: {quantity: speed, of: a}
simulation: {t_end: 1.0, dt_out: 1.0e-3}
EOF
  check2 "no periodic steady state" accel.yaml --excite a --freq 5:20 --points 3
  report sweep_bad_input "$p"
}

# --- 4. solver failure: exit 3 --------------------------------------------------------------
{
  p=""
  "$dtsim" sweep "$gearbox" --excite motor --freq 20:40 --points 2 --rtol 1e-18 --atol 1e-300 \
    -o fail.csv >fail.out 2>fail.err
  rc=$?
  [ "$rc" -eq 3 ] || p+=" exit status $rc (expected 3);"
  grep -qF "sweep at 20 Hz" fail.err || p+=" stderr does not give the frequency: $(head -c 200 fail.err);"
  grep -qF "CV_TOO_MUCH_ACC" fail.err || p+=" stderr does not give the solver's reason;"
  [ ! -e fail.csv ] || p+=" fail.csv written;"
  report sweep_solver_failure "$p"
}

# --- 5. unwritable outputs: exit 4 before the sweep, no partial files -------------------------
{
  p=""
  "$dtsim" sweep osc.yaml --excite m --freq 90:120 --points 3 -o "$work/no_such_dir/out.csv" \
    >nw.out 2>nw.err
  rc=$?
  [ "$rc" -eq 4 ] || p+=" -o: exit status $rc (expected 4);"
  grep -qF "no_such_dir/out.csv" nw.err || p+=" -o: stderr does not name the file;"
  [ ! -s nw.out ] || p+=" -o: the sweep ran anyway;"
  "$dtsim" sweep osc.yaml --excite m --freq 90:120 --points 3 --json "$work/no_such_dir/o.json" \
    -o ok.csv >/dev/null 2>nw2.err
  rc=$?
  [ "$rc" -eq 4 ] || p+=" --json: exit status $rc (expected 4);"
  [ ! -e ok.csv ] || p+=" --json unwritable but ok.csv written;"
  touch plotfile
  "$dtsim" sweep osc.yaml --excite m --freq 90:120 --points 3 --plot plotfile/sub >/dev/null 2>nw3.err
  rc=$?
  [ "$rc" -eq 4 ] || p+=" --plot: exit status $rc (expected 4);"
  [ -z "$(leftovers "$work/*.tmp*")" ] || p+=" temp files left;"
  report sweep_cannot_write "$p"
}

echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
