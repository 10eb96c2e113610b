#!/usr/bin/env bash
# dtsim CLI: `dtsim sweep` on a drive whose mesh stiffness varies with its
# angle (every point converges, the output says by which criterion), the
# speed-synchronous excitation --order and its bad values.
#
# usage: bash tests/cli_sweep_param.sh DTSIM SOURCE_ROOT
. "$(dirname "${BASH_SOURCE[0]}")/lib_cli.sh"

cat >par.yaml <<'EOF2'
model: parametric_mesh
inertias: {motor: {J: 0.01}, pinion: {J: 0.002}, gear: {J: 0.02}}
elements:
  shaft: {type: shaft, from: motor, to: pinion, k: 2.0e4, c: 2.0}
  mesh:  {type: gear_mesh, from: pinion, to: gear, r_from: 0.02, r_to: 0.06, k: 2.0e7, c: 400.0,
          teeth_from: 15, stiffness_variation: {amplitude: 0.2, phase: 0.0}}
  drag:  {type: damper, from: gear, to: ground, c: 0.05}
loads: [{on: motor, torque: 10.0}]
sensors:
  motor_speed:  {quantity: speed, of: motor}
  shaft_torque: {quantity: torque, of: shaft}
simulation: {t_end: 1.0, dt_out: 1.0e-4}
EOF2

# --- 1. stiffness variation: all points converge, by the statistics --------------------------
{
  p=""
  "$dtsim" sweep par.yaml --excite motor --freq 20:200 --points 4 --max-periods 100 -o par.csv --json par.json \
    >par.out 2>par.err
  rc=$?
  [ "$rc" -eq 0 ] || p+=" exit status $rc: $(head -c 300 par.err);"
  grep -q "not periodic within the tolerance" par.err && p+=" points not converged;"
  grep -q "^# note: parametric excitation: mesh at 4297.18 Hz" par.out || p+=" no parametric note;"
  grep -q "^# convergence: 0 points periodic at the forcing period, 0 over the common period with the parametric excitation, 4 by the statistics" par.out ||
    p+=" no convergence line: $(grep convergence par.out);"
  [ "$(awk -F, 'NR > 1 && $3 == 1' par.csv | wc -l)" -eq 4 ] || p+=" CSV: not 4 converged rows;"
  "$py" - par.json <<'PY' || p+=" JSON check failed;"
import json, sys
j = json.load(open(sys.argv[1]))
assert j["not_converged"] == 0
assert [p["criterion"] for p in j["points"]] == ["statistics"] * 4
assert abs(j["parametric_hz"][0] - 15 * 1800 / (2 * 3.141592653589793)) < 1e-6
assert j["order"] is None and all(p["load_scale"] == 1 for p in j["points"])
PY
  report sweep_parametric_statistics "$p"
}

# --- 2. --order: speeds and load scales per point; bad values ---------------------------------
{
  p=""
  "$dtsim" sweep par.yaml --excite motor --freq 100:200 --points 2 --order 2 --set mesh.stiffness_variation.amplitude=0 \
    --json ord.json >ord.out 2>ord.err || p+=" exit status $?: $(head -c 300 ord.err);"
  grep -q "^# order 2 of 'motor': each point at the speed 2 pi f / 2" ord.out || p+=" no order line;"
  "$py" - ord.json <<'PY' || p+=" JSON check failed;"
import json, math, sys
j = json.load(open(sys.argv[1]))
assert j["order"] == 2
for q in j["points"]:
    assert abs(q["speed"] - math.pi * q["freq_hz"]) < 1e-9 * q["speed"], q
    assert abs(q["load_scale"] - q["speed"] / 1800) < 1e-9 * q["load_scale"], q
    assert q["converged"] and q["criterion"] == "periodic"
PY
  check2() { # message, args...
    local want=$1
    shift
    "$dtsim" sweep par.yaml --excite motor --freq 100:200 --points 2 "$@" >bad.out 2>bad.err
    local rc=$?
    [ "$rc" -eq 2 ] || p+=" '$*': exit status $rc (expected 2);"
    grep -qF -- "$want" bad.err || p+=" '$*': stderr lacks '$want': $(head -c 200 bad.err);"
  }
  check2 "--order must be > 0, got '0'" --order 0
  check2 "--order must be > 0, got '-3'" --order -3
  check2 "--order expects a number" --order x
  check2 "not with --up-down" --order 2 --up-down
  check2 "not with start: initial" --order 2 --start initial
  report sweep_order "$p"
}

echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
