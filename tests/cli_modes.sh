#!/usr/bin/env bash
# dtsim CLI: `dtsim modes` on examples/gearbox.yaml (operating point table,
# modes table, JSON keys, --load-sweep, plots) and its bad-input classes
# (message and exit status, no partial JSON file).
#
# usage: bash tests/cli_modes.sh DTSIM SOURCE_ROOT
. "$(dirname "${BASH_SOURCE[0]}")/lib_cli.sh"
model=$src/examples/gearbox.yaml

# expect_fail NAME STATUS MESSAGE-REGEX ARGS...
expect_fail() {
  local name=$1 want=$2 re=$3
  shift 3
  local p=""
  "$dtsim" "$@" >out.txt 2>err.txt
  local st=$?
  [ "$st" -eq "$want" ] || p="$p exit $st (want $want)"
  grep -Eq -- "$re" err.txt || p="$p message '$(head -c 300 err.txt)' lacks /$re/"
  report "$name" "$p"
}

# 1. the example gearbox: steady rotation, spline teeth, modes, governing elements
p=""
"$dtsim" modes "$model" --json m.json --plot plots >out.txt 2>err.txt || p="$p exit $?"
grep -q "steady rotation" out.txt || p="$p no steady rotation line"
grep -Eq "sp1 +spline +50 .* 2 teeth" out.txt || p="$p sp1 not 50 N.m on 2 teeth"
grep -q "rigid-body mode" out.txt || p="$p no rigid-body mode"
grep -q "dense dsygv" out.txt || p="$p no method"
[ -s plots/mode_shapes.png ] || p="$p no plots/mode_shapes.png"
"$py" - m.json <<'PY' || p="$p JSON check failed"
import json, sys
j = json.load(open(sys.argv[1]))
op = j["operating_point"]
assert op["components"][0]["kind"] == "steady", op["components"]
assert abs(op["elements"]["sp1"]["torque"] - 50) < 1e-6
assert op["elements"]["sp1"]["teeth_in_contact"] == 2
assert op["elements"]["m1"]["contact"] == "contact"
assert op["elements"]["brg"]["state"] == "slipping"
modes = j["modes"]
assert modes[0]["rigid"] is True and modes[0]["freq_hz"] == 0
el = [m for m in modes if not m["rigid"]]
assert len(el) == 4
assert all(el[i]["freq_hz"] < el[i + 1]["freq_hz"] for i in range(3))
for m in el:
    s = sum(m["energy_share"].values())
    assert abs(s - 1) < 1e-9, s
    assert m["governing_element"] in m["energy_share"]
    assert 0 < m["zeta"] < 1
    assert max(abs(v) for v in m["shape"].values()) == 1.0
# the spline governs the highest mode
assert el[-1]["governing_element"] == "sp1"
PY
report "modes gearbox: table, JSON, plot" "$p"

# 2. --set sp1.G=rigid: one mode fewer, the spline still reports its torque
p=""
"$dtsim" modes "$model" --set sp1.G=rigid --json r.json >out.txt 2>err.txt || p="$p exit $?"
"$py" - r.json <<'PY' || p="$p JSON check failed"
import json, sys
j = json.load(open(sys.argv[1]))
assert len(j["modes"]) == 4
assert j["operating_point"]["elements"]["sp1"]["state"] == "rigid"
assert abs(j["operating_point"]["elements"]["sp1"]["torque"] - 50) < 1e-6
PY
report "modes rigid spline" "$p"

# 3. --load-sweep: torque scales with the load, spline frequency rises with teeth in contact
p=""
"$dtsim" modes "$model" --load-sweep 0.5:2:0.5 --json s.json --plot sp >out.txt 2>err.txt || p="$p exit $?"
[ -s sp/load_sweep.png ] || p="$p no sp/load_sweep.png"
"$py" - s.json <<'PY' || p="$p JSON check failed"
import json, sys
j = json.load(open(sys.argv[1]))
pts = j["load_sweep"]
assert [p["load_scale"] for p in pts] == [0.5, 1.0, 1.5, 2.0]
for p in pts:
    assert abs(p["spline_torque"]["sp1"] - 50 * p["load_scale"]) < 1e-6
teeth = [p["teeth_in_contact"]["sp1"] for p in pts]
top = [max(p["freq_hz"]) for p in pts]
assert teeth == sorted(teeth) and teeth[-1] > teeth[0], teeth
assert top == sorted(top) and top[-1] > top[0] * 1.2, top
PY
report "modes --load-sweep" "$p"

# 4. bad input
expect_fail "no model" 2 "missing MODEL" modes
expect_fail "unknown option" 2 "unknown option '--bogus'" modes "$model" --bogus
expect_fail "bad load sweep" 2 "--load-sweep expects A:B:STEP" modes "$model" --load-sweep 2:1:0.1
expect_fail "zero step" 2 "--load-sweep expects A:B:STEP" modes "$model" --load-sweep 0:1:0
expect_fail "scale and sweep" 2 "exclude each other" modes "$model" --load-scale 2 --load-sweep 0:1:0.5
expect_fail "bad scale" 2 "expects a number" modes "$model" --load-scale abc
expect_fail "missing value" 2 "needs a value" modes "$model" --json
expect_fail "bad shapes" 2 "--shapes must be >= 1" modes "$model" --shapes 0
expect_fail "bad model" 2 "No such file|cannot open|cannot read" modes nonexistent.yaml
expect_fail "bad set" 2 "sp1" modes "$model" --set sp1.G=bogus
p=""
"$dtsim" modes "$model" --json /nonexistent_dir/x.json >out.txt 2>err.txt
st=$?
[ "$st" -eq 4 ] || p="$p exit $st (want 4)"
grep -q "cannot write" err.txt || p="$p no 'cannot write' message"
report "unwritable JSON" "$p"
p=""
mkdir -p ro && touch ro/x.json && chmod a-w ro
"$dtsim" modes "$model" --json ro/y.json >out.txt 2>err.txt
st=$?
chmod u+w ro
if [ "$(id -u)" -ne 0 ]; then
  [ "$st" -eq 4 ] || p="$p exit $st (want 4)"
  ls ro | grep -q tmp && p="$p partial file left"
fi
report "read-only directory, no partial file" "$p"

echo "cli_modes: $pass passed, $fail failed"
[ "$fail" -eq 0 ]
