#!/usr/bin/env bash
# dtsim CLI: one mode numbering in `modes`, `campbell` and `compare`:
# elastic modes numbered from 1, rigid-body modes listed apart (JSON: "mode"
# null, "position" the place in the full list); campbell's --max-zeta.
#
# usage: bash tests/cli_mode_numbers.sh DTSIM SOURCE_ROOT
. "$(dirname "${BASH_SOURCE[0]}")/lib_cli.sh"
gearbox=$src/examples/gearbox.yaml
ev=$src/tests/models/ev_drive.yaml

cat >two.yaml <<'EOF2'
inertias:
  a: {J: 0.01}
  b: {J: 0.02}
  c: {J: 0.05}
elements:
  sh: {type: shaft, from: a, to: b, k: 1.0e4, c: 0.1}
  drag: {type: damper, from: c, to: ground, c: 0.2}
  sp: {type: spline, from: b, to: c, teeth: 12, k_tooth: 1.0e5, c: 0.5, backlash: 1.0e-4,
       G: linear}
loads:
  - {on: a, torque: {mean: 2.0, harmonics: [{freq: 30.0, amp: 1.0, phase: 0.0}]}}
sensors:
  tq: {quantity: torque, of: sh}
simulation: {t_end: 0.1, dt_out: 5.0e-4}
EOF2

# --- 1. modes: elastic modes from 1, the rigid-body mode apart ------------------------------
{
  p=""
  "$dtsim" modes "$gearbox" --json g.json >g.out 2>g.err || p+=" exit status $?;"
  grep -q "1 rigid-body mode at 0 Hz (listed apart; elastic modes are numbered from 1)" g.out ||
    p+=" no rigid-body line;"
  grep -Eq "^ +1 +74\.46" g.out || p+=" mode 1 is not the 74.47 Hz mode: $(grep -E '^ +1 ' g.out);"
  grep -Eq "^ +4 +7938\.5" g.out || p+=" mode 4 is not the 7939 Hz mode;"
  "$dtsim" campbell "$gearbox" --orders 1,2 --rpm 500:6000 --json c.json >c.out 2>c.err || p+=" campbell failed;"
  "$py" - g.json c.json <<'PY' || p+=" JSON check failed;"
import json, sys
g, c = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
m = g["modes"]
assert m[0]["rigid"] and m[0]["mode"] is None and m[0]["position"] == 1, m[0]
el = [x for x in m if not x["rigid"]]
assert [x["mode"] for x in el] == [1, 2, 3, 4], [x["mode"] for x in el]
assert [x["position"] for x in el] == [2, 3, 4, 5]
byn = {x["mode"]: x["freq_hz"] for x in el}
for q in c["modes"]:
    assert abs(q["freq_hz"] - byn[q["mode"]]) <= 1e-9 * q["freq_hz"], (q, byn)
for q in c["interference"]:
    assert abs(q["freq_hz"] - byn[q["mode"]]) <= 1e-9 * q["freq_hz"], q
PY
  report modes_campbell_same_numbers "$p"
}

# --- 2. compare: its mode k is modes' mode k of the same variant ------------------------------
{
  p=""
  "$dtsim" compare two.yaml --splines rigid,linear --json cmp.json >cmp.out 2>cmp.err || p+=" compare: exit $?;"
  "$dtsim" modes two.yaml --json lin.json >/dev/null 2>&1 || p+=" modes linear failed;"
  "$dtsim" modes two.yaml --set sp.G=rigid --json rig.json >/dev/null 2>&1 || p+=" modes rigid failed;"
  "$py" - cmp.json lin.json rig.json <<'PY' || p+=" JSON check failed;"
import json, sys
c, lin, rig = (json.load(open(a)) for a in sys.argv[1:4])
def by_number(j):
    return {x["mode"]: x["freq_hz"] for x in j["modes"] if not x["rigid"]}
want = {"linear": by_number(lin), "rigid": by_number(rig)}
sp = c["splines"][0]
for v in sp["variants"]:
    f = v["modes"]["freq_hz"]
    for k, fk in enumerate(f, 1):
        assert abs(fk - want[v["G"]][k]) <= 1e-9 * fk, (v["G"], k, fk, want[v["G"]])
for d in sp["verdicts"]:
    if d["mode"] is not None:
        assert abs(d["ref_freq_hz"] - want[d["against"]][d["mode"]]) <= 1e-9 * d["ref_freq_hz"], d
PY
  report compare_same_numbers "$p"
}

# --- 3. campbell --max-zeta: damped and overdamped modes get no interference, with a note -----
{
  p=""
  "$dtsim" campbell "$ev" --orders 1,24 --rpm 100:12000 --json ev.json >ev.out 2>ev.err || p+=" exit $?;"
  grep -q "note: mode 2 (20.39 Hz, hs_r) is overdamped (zeta 3.97): no interference points" ev.out ||
    p+=" no overdamped note;"
  grep -q "crossings below the speed range's start (100 rpm) left out" ev.out || p+=" no note on crossings below 100 rpm;"
  "$dtsim" campbell "$ev" --orders 1,24 --rpm 100:12000 --max-zeta 0.02 --json ev2.json >ev2.out 2>&1 ||
    p+=" --max-zeta 0.02: exit $?;"
  grep -q "mode 1 (15.92 Hz, hs_l) has zeta 0.0538 >= 0.02 (--max-zeta): no interference points" ev2.out ||
    p+=" no --max-zeta note;"
  "$py" - ev.json ev2.json <<'PY' || p+=" JSON check failed;"
import json, sys
a, b = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
assert a["max_zeta"] == 0.3 and b["max_zeta"] == 0.02
over = [m["mode"] for m in a["modes"] if not m["interference"]]
assert over == [2], over
assert all(q["mode"] != 2 for q in a["interference"]) and a["interference"]
left = [m["mode"] for m in b["modes"] if not m["interference"]]
assert left == [1, 2, 4], left
assert all(q["mode"] in (3, 5) for q in b["interference"]), b["interference"]
assert all(q["rpm"] >= 100 for q in a["interference"])
PY
  "$dtsim" campbell "$ev" --orders 1 --rpm 100:12000 --max-zeta 0 >bad.out 2>bad.err
  rc=$?
  [ "$rc" -eq 2 ] || p+=" --max-zeta 0: exit $rc (expected 2);"
  grep -qF -- "--max-zeta must be > 0, got '0'" bad.err || p+=" --max-zeta 0: message $(head -c 200 bad.err);"
  "$dtsim" campbell "$ev" --orders 1 --rpm 100:12000 --max-zeta abc >bad.out 2>bad.err
  [ $? -eq 2 ] || p+=" --max-zeta abc: not exit 2;"
  report campbell_max_zeta "$p"
}

echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
