#!/usr/bin/env bash
# dtsim CLI on the EV drive unit of issue 11 (tests/models/ev_drive.yaml):
# `modes` finds one component in steady rotation (the tyre dampers join the
# vehicle to the drive), `sweep --excite rotor` starts from that operating
# point instead of refusing with "no drag to ground".
#
# usage: bash tests/cli_ev_drive.sh DTSIM SOURCE_ROOT
. "$(dirname "${BASH_SOURCE[0]}")/lib_cli.sh"
ev=$src/tests/models/ev_drive.yaml

# --- 1. modes: one steady component --------------------------------------------------------
{
  p=""
  "$dtsim" modes "$ev" --json ev.json >ev.out 2>ev.err || p+=" exit status $?;"
  grep -Eq "component 1 \(rotor \.\.\.\): steady rotation, rotor at 456\.939 rad/s" ev.out ||
    p+=" no steady rotor line: $(grep component ev.out | head -c 300);"
  grep -q "component 2" ev.out && p+=" a second component;"
  grep -q "uniform acceleration" ev.out && p+=" uniform acceleration reported;"
  "$py" - ev.json <<'PY' || p+=" JSON check failed;"
import json, sys
j = json.load(open(sys.argv[1]))
c = j["operating_point"]["components"]
assert len(c) == 1 and c[0]["kind"] == "steady", c
assert sorted(c[0]["inertias"]) == sorted(["rotor", "in_shaft", "counter", "ring", "diff", "wheel_l",
                                           "wheel_r", "vehicle"]), c
el = j["operating_point"]["elements"]
assert abs(el["disconnect"]["torque"] - el["m2"]["torque"]) <= 1e-9 * el["m2"]["torque"], el
PY
  report ev_modes_one_component "$p"
}

# --- 2. sweep --excite rotor starts from the operating point --------------------------------
{
  p=""
  "$dtsim" sweep "$ev" --excite rotor --freq 40:60 --points 2 --max-periods 6 >sw.out 2>sw.err
  rc=$?
  [ "$rc" -eq 0 ] || p+=" exit status $rc: $(head -c 300 sw.err);"
  grep -q "no drag" sw.err && p+=" refused with 'no drag';"
  grep -q "start: operating point" sw.out || p+=" not started from the operating point;"
  report ev_sweep_from_operating_point "$p"
}

echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
