#!/usr/bin/env bash
# dtsim CLI on the gearbox examples of issue 15:
# examples/wind_turbine.yaml (rotor, main shaft, a compliant planetary stage
# with backlash and mesh stiffness variation, two parallel stages, a spline at
# the generator coupling): run, modes (the stage's torques from the Willis
# ratios, planet modes in pairs), campbell (the planetary mesh order
# z_r (w_r - w_c) / w_rotor = 99), sweep, compare;
# examples/vehicle_split_mu.yaml (an open and a limited-slip differential
# pulling away on split mu): run (the open one splits the torque equally, the
# limited-slip one by its locking torque, and pulls away faster), modes, fit
# of the limited-slip differential's preload and bias ratio (--free paths).
#
# usage: bash tests/cli_gearboxes.sh DTSIM SOURCE_ROOT
. "$(dirname "${BASH_SOURCE[0]}")/lib_cli.sh"
wt=$src/examples/wind_turbine.yaml
veh=$src/examples/vehicle_split_mu.yaml

# --- 1. wind turbine: run ------------------------------------------------------------------
{
  p=""
  "$dtsim" run "$wt" -o wt.csv 2>wt.err || p+=" exit status $?: $(head -c 300 wt.err);"
  [ -f wt.csv ] && [ "$(rows wt.csv)" -eq 1001 ] || p+=" rows: $(rows wt.csv 2>/dev/null) (expected 1001);"
  "$py" - wt.csv <<'PY' || p+=" values check failed;"
import csv, math, sys
rows = list(csv.DictReader(open(sys.argv[1])))
last = rows[-1]
for r in rows:
    for k, v in r.items():
        assert math.isfinite(float(v)), (k, v)
# the generator turns at 78.2 x the rotor on average over the last period of the
# first mode (2.26 Hz: the drive winds up under the load from the start)
tail = [r for r in rows if float(r["time"]) >= 1 - 0.442]
ratio = sum(float(r["generator_speed"]) for r in tail) / sum(float(r["rotor_speed"]) for r in tail)
assert abs(ratio / (120 / 21 * 100 / 28 * 92 / 24) - 1) < 0.002, ratio
# the ring takes z_r / (z_s + z_r) of the carrier torque (the main shaft's), at the end within 2 %
assert abs(float(last["ring_torque"]) / float(last["main_shaft_torque"]) / (99 / 120) - 1) < 0.02
# the sun meshes carry the load (F ~ T_sun / (3 r_sun), T_sun = 21/120 T_carrier)
F = float(last["main_shaft_torque"]) * 21 / 120 / (3 * 0.21)
assert abs(-float(last["sun_mesh_force"]) / F - 1) < 0.05, (last["sun_mesh_force"], F)
PY
  report wind_turbine_run "$p"
}

# --- 2. wind turbine: modes, operating point ------------------------------------------------
{
  p=""
  "$dtsim" modes "$wt" --json wt_modes.json >wt_modes.out 2>wt_modes.err || p+=" exit status $?;"
  grep -q "steady rotation" wt_modes.out || p+=" no steady rotation;"
  "$py" - wt_modes.json <<'PY' || p+=" JSON check failed;"
import json, sys
j = json.load(open(sys.argv[1]))
el = j["operating_point"]["elements"]
T = el["main_shaft"]["torque"]
assert abs(T - 1.25e6) <= 1e-9 * 1.25e6, T
# the stage's torque on its ring (ground): the reaction z_r / (z_s + z_r) T_carrier
assert abs(el["pg1"]["torque"] - 99 / 120 * T) <= 1e-9 * T, el["pg1"]
# every sun mesh carries a third of the sun's torque, T_sun = 21/120 T, at the planet's radius r_sun 39/21
for i in (1, 2, 3):
    Tp = el["pg1.sun.%d" % i]["torque"]
    assert abs(Tp - 21 / 120 * T / 3 * 39 / 21) <= 1e-9 * T, (i, Tp)
    assert el["pg1.sun.%d" % i]["contact"] == "contact" and el["pg1.ring.%d" % i]["contact"] == "contact"
assert abs(el["sun_shaft"]["torque"] - 21 / 120 * T) <= 1e-9 * T
f = [m["freq_hz"] for m in j["modes"] if not m["rigid"]]
pairs = [k for k in range(len(f) - 1) if abs(f[k + 1] - f[k]) <= 1e-8 * f[k]]
assert len(pairs) == 1, f  # the planet mode pair (N - 1 = 2 of one frequency)
PY
  report wind_turbine_modes "$p"
}

# --- 3. wind turbine: campbell mesh orders ----------------------------------------------------
{
  p=""
  "$dtsim" campbell "$wt" --rpm 5:20 --shaft rotor --json wt_c.json >wt_c.out 2>wt_c.err || p+=" exit status $?;"
  grep -q "pg1 mesh = order 99$" wt_c.out || p+=" no 'pg1 mesh = order 99': $(grep order wt_c.out | head -c 300);"
  grep -q "pg1 mesh x2 = order 198$" wt_c.out || p+=" no 'pg1 mesh x2 = order 198';"
  "$py" - wt_c.json <<'PY' || p+=" JSON check failed;"
import json, sys
j = json.load(open(sys.argv[1]))
o = {x["label"]: x["order"] for x in j["orders"]}
assert o["pg1 mesh"] == 99 and o["pg1 mesh x2"] == 198, o
assert abs(o["m2 mesh"] - 100 * 120 / 21) < 1e-9, o
assert abs(o["m3 mesh"] - 92 * 120 / 21 * 100 / 28) < 1e-9, o
PY
  report wind_turbine_campbell "$p"
}

# --- 4. wind turbine: sweep (meshes without stiffness variation) and compare --------------------
{
  p=""
  "$dtsim" sweep "$wt" --excite generator --freq 80:100 --points 2 --amp 500 \
    --set pg1.meshes.stiffness_variation_sun.amplitude=0 --set pg1.meshes.stiffness_variation_ring.amplitude=0 \
    --set m2.stiffness_variation.amplitude=0 --set m3.stiffness_variation.amplitude=0 >sw.out 2>sw.err ||
    p+=" sweep exit status $?: $(head -c 300 sw.err);"
  grep -q "start: operating point" sw.out || p+=" sweep not started from the operating point;"
  grep -q "not periodic" sw.err && p+=" sweep not periodic;"
  "$dtsim" compare "$wt" --t-end 0.3 >cmp.out 2>cmp.err || p+=" compare exit status $?: $(head -c 300 cmp.err);"
  grep -q "^verdict: coupling: rigid" cmp.out || p+=" no verdict for the coupling;"
  report wind_turbine_sweep_compare "$p"
}

# --- 5. vehicle on split mu: run --------------------------------------------------------------
{
  p=""
  "$dtsim" run "$veh" -o veh.csv 2>veh.err || p+=" exit status $?: $(head -c 300 veh.err);"
  "$py" - veh.csv <<'PY' || p+=" values check failed;"
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
last = {k: float(v) for k, v in rows[-1].items()}
# open: the ice wheel spins, both wheels get the same torque, what the ice takes (113.5 N.m)
assert last["open_ice_wheel"] > 5 * last["open_asphalt_wheel"], last
assert abs(last["open_ice_torque"] - last["open_asphalt_torque"]) < 0.01 * last["open_ice_torque"], last
assert abs(last["open_ice_torque"] / 113.5 - 1) < 0.06, last
# limited slip (preload 150 N.m, bias ratio 2.5): the asphalt wheel takes the ice
# wheel's torque plus the locking torque 150 + (1.5 / 3.5) (T_ice + T_asphalt)
TL, TR = last["lsd_ice_torque"], last["lsd_asphalt_torque"]
L = 150 + 1.5 / 3.5 * (TL + TR)
assert abs((TR - TL) / L - 1) < 0.01, (TL, TR, L)
assert last["lsd_clutch_mode"] != 0
# and the car pulls away faster
assert last["lsd_car_speed"] > 2 * last["open_car_speed"], last
PY
  report vehicle_run "$p"
}

# --- 6. vehicle: modes (tyres rolling at the operating point) ----------------------------------
{
  p=""
  "$dtsim" modes "$veh" --json veh_modes.json >veh_modes.out 2>veh_modes.err ||
    p+=" exit status $?: $(head -c 300 veh_modes.err);"
  "$py" - veh_modes.json <<'PY' || p+=" JSON check failed;"
import json, sys
j = json.load(open(sys.argv[1]))
c = j["operating_point"]["components"]
assert len(c) == 2 and all(x["kind"] == "steady" for x in c), c
el = j["operating_point"]["elements"]
# equal half-shaft torques in both, 3.2 x 3.7 x the engine's net torque over two
for s in ("open", "lsd"):
    TL, TR = el[s + "_axleL"]["torque"], el[s + "_axleR"]["torque"]
    Tc = el[s + "_clutch_shaft"]["torque"]
    assert abs(TL - TR) <= 1e-9 * TL and abs(TL - 3.2 * 3.7 * Tc / 2) <= 1e-9 * TL, (s, TL, TR, Tc)
f = [m["freq_hz"] for m in j["modes"] if not m["rigid"]]
# the open differential's outputs turn against each other: one more elastic mode
assert len(f) == 7, f
PY
  report vehicle_modes "$p"
}

# --- 7. vehicle: fit the limited-slip differential's preload and bias ratio ------------------
{
  p=""
  "$dtsim" run "$veh" --set lsd_diff.lsd.preload=120 --set lsd_diff.lsd.bias_ratio=3 -o truth.csv 2>t.err ||
    p+=" run exit status $?;"
  "$dtsim" fit "$veh" --data truth.csv --free lsd_diff.lsd.preload,lsd_diff.lsd.bias_ratio --json fit.json \
    -o fitted.yaml >fit.out 2>fit.err || p+=" fit exit status $?: $(head -c 300 fit.err);"
  "$py" - fit.json <<'PY' || p+=" JSON check failed;"
import json, sys
j = json.load(open(sys.argv[1]))
est = {q["path"]: q["estimate"] for q in j["parameters"]}
assert abs(est["lsd_diff.lsd.preload"] / 120 - 1) < 1e-3, est
assert abs(est["lsd_diff.lsd.bias_ratio"] / 3 - 1) < 1e-3, est
PY
  report vehicle_fit_lsd "$p"
}

echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
