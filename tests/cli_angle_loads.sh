#!/usr/bin/env bash
# dtsim CLI: loads that follow a shaft's angle on the EV drive unit
# (tests/models/ev_drive.yaml with a slot ripple of order 24 on the rotor and
# a measured combustion torque against the rotor's angle): `run` accepts
# them, `modes` says how they enter, `campbell` draws their order lines
# (the table's strongest harmonics: orders 2, 4, 6 of a 720-degree cycle).
#
# usage: bash tests/cli_angle_loads.sh DTSIM SOURCE_ROOT
. "$(dirname "${BASH_SOURCE[0]}")/lib_cli.sh"
sed "s|  - {on: rotor, torque: 150.0}|  - {on: rotor, torque: {mean: 150.0, harmonics: [{order: 24, amp: 3, phase: 0, of: rotor}]}}\n  - {on: counter, torque: {table: combustion_torque.csv, column: torque, of: rotor, angle_column: crank_deg, angle_unit: deg}}|" \
  "$src/tests/models/ev_drive.yaml" >evo.yaml
cp "$src/tests/models/combustion_torque.csv" .  # a table must sit in the model's tree (or --data-path)

# --- 1. run and modes ---------------------------------------------------------------------------
{
  p=""
  "$dtsim" run evo.yaml --set simulation.t_end=0.01 -o evo.csv >run.out 2>run.err || p+=" run: exit $?: $(head -c 200 run.err);"
  [ "$(rows evo.csv)" -eq 101 ] || p+=" $(rows evo.csv) rows;"
  "$dtsim" modes evo.yaml --json m.json >m.out 2>m.err || p+=" modes: exit $?;"
  grep -q "^note: load terms of a shaft's angle (order 24 of rotor on rotor, table of rotor's angle on counter) enter at their mean over a revolution and add no stiffness" m.out ||
    p+=" no note: $(grep note m.out);"
  "$py" - m.json <<'PY' || p+=" JSON check failed;"
import json, sys
j = json.load(open(sys.argv[1]))
assert j["notes"][0].startswith("load terms of a shaft's angle"), j.get("notes")
PY
  report angle_loads_run_modes "$p"
}

# --- 2. campbell: the order lines ---------------------------------------------------------------
{
  p=""
  "$dtsim" campbell evo.yaml --orders 1 --rpm 100:12000 --json c.json >c.out 2>c.err || p+=" exit $?;"
  grep -q "load 1: order 24 of rotor = order 24$" c.out || p+=" no order-24 line;"
  "$py" - c.json <<'PY' || p+=" JSON check failed;"
import json, sys
j = json.load(open(sys.argv[1]))
lo = [o for o in j["orders"] if o["source"] == "load"]
assert [o["label"] for o in lo] == ["load 1: order 24 of rotor", "load 2: table order 2 of rotor",
                                    "load 2: table order 4 of rotor", "load 2: table order 6 of rotor"], lo
assert [round(o["order"], 9) for o in lo] == [24, 2, 4, 6], [o["order"] for o in lo]
f = {m["mode"]: m["freq_hz"] for m in j["modes"]}
hit = [q for q in j["interference"] if q["label"] == "load 1: order 24 of rotor"]
assert hit and all(abs(q["rpm"] - 60 * f[q["mode"]] / 24) < 1e-9 * q["rpm"] for q in hit), hit
PY
  report angle_loads_campbell "$p"
}

echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
