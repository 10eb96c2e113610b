#!/usr/bin/env bash
# dtsim CLI: nothing is printed as "nan" to users: an overdamped mode's
# damped frequency reads "overdamped" in `modes` (JSON keeps null), unknown
# damping ratios read "-" in `campbell`, and the diagnose table of the
# residual around reversals reads "-" for an element that never reverses its
# torque (a preloaded shaft).
#
# usage: bash tests/cli_no_nan.sh DTSIM SOURCE_ROOT
. "$(dirname "${BASH_SOURCE[0]}")/lib_cli.sh"
ev=$src/tests/models/ev_drive.yaml

# --- 1. modes: the overdamped tyre mode -------------------------------------------------------
{
  p=""
  "$dtsim" modes "$ev" --json ev.json >ev.out 2>ev.err || p+=" exit $?;"
  grep -qi "nan" ev.out && p+=" 'nan' printed: $(grep -i nan ev.out | head -c 200);"
  grep -Eq "^ +2 +20\.3888 +overdamped +3\.969" ev.out || p+=" mode 2 does not read overdamped;"
  "$py" - ev.json <<'PY' || p+=" JSON check failed;"
import json, sys
m = [x for x in json.load(open(sys.argv[1]))["modes"] if x["mode"] == 2][0]
assert m["damped_freq_hz"] is None and abs(m["zeta"] - 3.969) < 1e-3, m
PY
  report modes_overdamped "$p"
}

# --- 2. campbell: the same mode, no nan ---------------------------------------------------
{
  p=""
  "$dtsim" campbell "$ev" --orders 1 --rpm 100:6000 >c.out 2>c.err || p+=" exit $?;"
  grep -qi "nan" c.out && p+=" 'nan' printed;"
  grep -q "hs_r (overdamped: no interference)" c.out || p+=" overdamped mode not marked;"
  report campbell_no_nan "$p"
}

# --- 3. diagnose: an element without torque reversals -----------------------------------------
cat >pre.yaml <<'EOF2'
model: preloaded
inertias:
  motor: {J: 0.02}
  hub:   {J: 0.005}
  load:  {J: 0.1}
elements:
  sh:   {type: shaft, from: motor, to: hub, k: 2.0e3, c: 0.5}
  sp:   {type: spline, from: hub, to: load, teeth: 12, k_tooth: 2.0e3, c: 0.2, G: linear}
  drag: {type: damper, from: load, to: ground, c: 0.5}
loads:
  - {on: motor, torque: {mean: 10.0, harmonics: [{freq: 7.0, amp: 3.0, phase: 0.0}]}}
sensors:
  motor_speed: {quantity: speed, of: motor}
  load_speed:  {quantity: speed, of: load}
  sh_torque:   {quantity: torque, of: sh}
simulation: {t_end: 2.0, dt_out: 1.0e-3, rtol: 1.0e-7, atol: 1.0e-9}
initial: {speed: 20.0}
EOF2
{
  p=""
  sed 's/k: 2.0e3, c: 0.5}/k: 1.6e3, c: 0.5}/' pre.yaml >truth.yaml
  "$dtsim" run truth.yaml -o truth.csv 2>/dev/null || p+=" run failed;"
  awk -F, -v OFS=, 'NR == 1 { print; next } { s = (NR * 7919) % 1000 / 1000 - 0.5;
    $2 += 0.01 * s; $3 += 0.01 * s; $4 += 0.02 * s; print }' truth.csv >rec.csv
  "$dtsim" diagnose pre.yaml --data rec.csv >d.out 2>d.err || p+=" diagnose: exit $?;"
  grep -q "torque reversals     0:      -   speed reversals" d.out || p+=" no '-' for the missing reversals: $(grep reversals d.out | head -c 300);"
  grep -qi "nan" d.out && p+=" 'nan' printed: $(grep -i nan d.out | head -c 200);"
  report diagnose_state_table_no_nan "$p"
}

echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
