#!/usr/bin/env bash
# dtsim CLI: `dtsim campbell` on examples/gearbox.yaml (table, JSON keys,
# interference rpm = 60 f / order, mesh order referred to another shaft, the
# plot) and bad input: unknown shaft, bad rpm range, empty / bad orders, no
# orders at all, unwritable --json (exit 4, no partial file).
#
# usage: bash tests/cli_campbell.sh DTSIM SOURCE_ROOT
. "$(dirname "${BASH_SOURCE[0]}")/lib_cli.sh"
model=$src/examples/gearbox.yaml


# expect NAME STATUS PATTERN ARGS...: exit status, a message on stderr, nothing on stdout
expect() {
  local name=$1 want=$2 pat=$3 p=""
  shift 3
  "$dtsim" campbell "$@" >"$name.out" 2>"$name.err"
  local rc=$?
  [ "$rc" -eq "$want" ] || p+=" exit status $rc (expected $want);"
  grep -qF -- "$pat" "$name.err" || p+=" stderr lacks '$pat': $(head -c 300 "$name.err");"
  [ ! -s "$name.out" ] || p+=" output on stdout;"
  report "$name" "$p"
}

# --- 1. the example model --------------------------------------------------------------
{
  p=""
  "$dtsim" campbell "$model" --orders 1,2 --rpm 500:6000 --json c.json --plot cp >c.out 2>c.err
  rc=$?
  [ "$rc" -eq 0 ] || p+=" exit status $rc: $(head -c 300 c.err);"
  grep -q "^dtsim campbell: shaft motor, 500 to 6000 rpm" c.out || p+=" no header;"
  grep -q "m1 mesh = order 20$" c.out || p+=" mesh order is not 20 (teeth_from 20, pinion at motor speed);"
  grep -q "^interference points" c.out || p+=" no interference table;"
  [ -s cp/campbell.png ] || p+=" no cp/campbell.png;"
  if [ -f c.json ]; then
    $py - c.json <<'EOF' >json.err 2>&1 || p+=" JSON: $(head -c 400 json.err);"
import json, sys
j = json.load(open(sys.argv[1]))
for k in ("shaft", "rpm_range", "load_scale", "method", "modes", "rpm", "orders", "interference", "notes"):
    assert k in j, "missing key " + k
assert j["shaft"] == "motor" and j["rpm_range"] == [500, 6000]
assert len(j["rpm"]) == 61
labels = [o["label"] for o in j["orders"]]
assert labels == ["1", "2", "m1 mesh", "m1 mesh x2"], labels
assert [o["source"] for o in j["orders"]] == ["user", "user", "mesh", "mesh"]
assert abs(j["orders"][2]["order"] - 20) < 1e-9 and abs(j["orders"][3]["order"] - 40) < 1e-9
for o in j["orders"]:
    assert len(o["freq_hz"]) == 61
    assert abs(o["freq_hz"][-1] - o["order"] * 6000 / 60) < 1e-9 * o["order"] * 100
for m in j["modes"]:
    for k in ("mode", "freq_hz", "zeta", "govern"):
        assert k in m, "missing mode key " + k
assert len(j["interference"]) > 0
freq = {m["mode"]: m["freq_hz"] for m in j["modes"]}
for q in j["interference"]:
    for k in ("rpm", "order", "label", "mode", "freq_hz", "govern"):
        assert k in q, "missing point key " + k
    assert abs(q["rpm"] - 60 * freq[q["mode"]] / q["order"]) < 1e-9 * q["rpm"]
    assert 500 <= q["rpm"] <= 6000
EOF
  else
    p+=" no c.json;"
  fi
  [ -z "$(leftovers 'c.json.tmp*')" ] || p+=" temp files left;"
  report campbell_gearbox "$p"
}

# --- 2. orders of another shaft: the gear turns 3x slower, its mesh order is 60 ------------
{
  p=""
  "$dtsim" campbell "$model" --shaft gear --rpm 100:2000 --points 5 --json g.json >g.out 2>g.err
  rc=$?
  [ "$rc" -eq 0 ] || p+=" exit status $rc: $(head -c 300 g.err);"
  grep -q "m1 mesh = order 60$" g.out || p+=" mesh order is not 60 for shaft gear;"
  $py -c 'import json,sys; j=json.load(open("g.json")); assert len(j["rpm"]) == 5; assert [o["label"] for o in j["orders"]] == ["m1 mesh", "m1 mesh x2"]' \
    2>>g.err || p+=" g.json: orders or rpm grid wrong;"
  report campbell_shaft_gear "$p"
}

# --- 3. bad input ---------------------------------------------------------------------------
expect unknown_shaft 2 "did you mean 'motor'" "$model" --orders 1 --rpm 500:6000 --shaft motr
expect rpm_reversed 2 "--rpm expects R0:R1 with 0 <= R0 < R1, got '6000:500'" "$model" --orders 1 --rpm 6000:500
expect rpm_single 2 "--rpm expects R0:R1" "$model" --orders 1 --rpm 500
expect rpm_negative 2 "--rpm expects R0:R1" "$model" --orders 1 --rpm -5:100
expect rpm_missing 2 "missing --rpm" "$model" --orders 1
expect orders_empty 2 "--orders is empty" "$model" --orders "" --rpm 500:6000
expect orders_bad 2 "--orders expects comma-separated numbers > 0" "$model" --orders 1,,2 --rpm 500:6000
expect orders_zero 2 "--orders expects comma-separated numbers > 0" "$model" --orders 0,1 --rpm 500:6000
expect no_orders 2 "no excitation orders" "$model" --rpm 500:6000 --mesh-orders no
expect mesh_orders_bad 2 "--mesh-orders expects yes or no" "$model" --orders 1 --rpm 1:2 --mesh-orders maybe
expect points_bad 2 "--points must be an integer 2..100000" "$model" --orders 1 --rpm 1:2 --points 1
expect unknown_option 2 "unknown option '--bogus'" "$model" --bogus
expect load_law_bad 2 "--load-law expects a number" "$model" --orders 1 --rpm 500:6000 --load-law x
expect rpm_ref_zero 2 "--rpm-ref must be > 0" "$model" --orders 1 --rpm 500:6000 --load-law 2 --rpm-ref 0

# a load law: the spline takes more teeth at speed, its mode bends; every crossing on its order line
{
  p=""
  "$dtsim" campbell "$model" --orders 1,2 --rpm 500:15000 --load-law 2 --rpm-ref 12316 --json law.json \
    >out.txt 2>err.txt || p="$p exit $?"
  grep -q "load law: mean loads x 1 x (rpm / 12316)^2" out.txt || p="$p no load-law line"
  "$py" - law.json <<'PY' || p="$p JSON check failed"
import json, sys
j = json.load(open(sys.argv[1]))
assert j["load_law"] == {"exponent": 2, "rpm_ref": 12316}
top = j["modes"][-1]["freq_hz_by_rpm"]
assert len(top) == len(j["rpm"]) and top[-1] > top[0] * 1.2
for p in j["interference"]:
    assert abs(p["freq_hz"] - p["order"] * p["rpm"] / 60) < 1e-6 * p["freq_hz"]
PY
  report campbell_load_law "$p"
}
expect missing_model 2 "missing MODEL.yaml" --orders 1 --rpm 1:2

# --- 4. unwritable --json: exit 4, no partial file -------------------------------------
{
  p=""
  "$dtsim" campbell "$model" --orders 1 --rpm 500:6000 --json "$work/no_such_dir/c.json" \
    >nowrite.out 2>nowrite.err
  rc=$?
  [ "$rc" -eq 4 ] || p+=" exit status $rc (expected 4);"
  grep -qF "no_such_dir/c.json" nowrite.err || p+=" stderr does not name the file;"
  [ ! -e "$work/no_such_dir" ] || p+=" something was written;"
  report campbell_unwritable_json "$p"
}

echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
