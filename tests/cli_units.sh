#!/usr/bin/env bash
# dtsim CLI: number options that are times or physical values take units as
# --set does (UDUNITS-2, converted to the option's SI unit): the result is
# the same as with the SI number; a unit of the wrong dimension or an
# unknown unit exits 2 with the option, the value and the reason, and
# writes nothing.
#
# usage: bash tests/cli_units.sh DTSIM SOURCE_ROOT
. "$(dirname "${BASH_SOURCE[0]}")/lib_cli.sh"
model=$src/tests/cli/rpm.yaml
gearbox=$src/examples/gearbox.yaml

# bad NAME WANT... -- ARGS...: exit 2, every WANT on stderr, no out.csv / out.json left
bad() {
  local name=$1 p="" want=()
  shift
  while [ "$1" != "--" ]; do want+=("$1"); shift; done
  shift
  rm -f out.csv out.json
  "$dtsim" "$@" >"$name.out" 2>"$name.err"
  local rc=$?
  [ "$rc" -eq 2 ] || p+=" exit status $rc (expected 2);"
  local w
  for w in "${want[@]}"; do grep -qF -- "$w" "$name.err" || p+=" no \"$w\": $(head -c 300 "$name.err");"; done
  [ ! -e out.csv ] && [ ! -e out.json ] || p+=" an output was written;"
  report "$name" "$p"
}

# --- run --t-end: "10 ms" is 0.01 s ----------------------------------------------------
{
  p=""
  "$dtsim" run "$model" --t-end "4 ms" -o ms.csv 2>ms.err || p+=" exit status $? ($(cat ms.err));"
  "$dtsim" run "$model" --t-end 0.004 -o si.csv 2>/dev/null
  cmp -s ms.csv si.csv || p+=" --t-end '4 ms' differs from --t-end 0.004;"
  [ "$(tail -n 1 ms.csv | cut -d, -f1)" = "0.004" ] || p+=" last row at t = $(tail -n 1 ms.csv | cut -d, -f1);"
  [ "$(rows ms.csv)" -eq 5 ] || p+=" $(rows ms.csv) rows (expected 5: 0..4 ms at dt_out 1 ms);"
  report run_t_end_ms "$p"
}
bad run_t_end_length "--t-end" "'10 mm'" "not convertible to 's'" -- run "$model" --t-end "10 mm" -o out.csv
bad run_t_end_unknown "--t-end" "unknown unit 'blinks'" -- run "$model" --t-end "2 blinks" -o out.csv
bad run_t_end_word "option --t-end expects a number" -- run "$model" --t-end soon -o out.csv
bad run_rtol_unit "option --rtol expects a number, got '1e-6 s'" -- run "$model" --rtol "1e-6 s" -o out.csv

# --- modes --speed: "3000 rpm" is 100 pi rad/s --------------------------------------------
{
  p=""
  "$dtsim" modes "$model" --speed "3000 rpm" --json rpm.json >rpm.out 2>rpm.err || p+=" exit status $?;"
  "$dtsim" modes "$model" --speed 314.15926535897933 --json si.json >si.out 2>/dev/null
  cmp -s rpm.json si.json && cmp -s rpm.out si.out || p+=" --speed '3000 rpm' differs from 314.159... rad/s;"
  s=$($py -c "import json; print(json.load(open('rpm.json'))['operating_point']['components'][0]['speed'])")
  $py -c "import math, sys; sys.exit(abs($s - 100 * math.pi) > 1e-12)" || p+=" component speed $s (expected 100 pi);"
  report modes_speed_rpm "$p"
}
bad modes_speed_torque "--speed" "not convertible to 'rad/s'" -- modes "$model" --speed "3 N.m" --json out.json

# --- sweep --freq and --amp: "20 Hz:0.04 kHz", "5000 N.mm" -------------------------------
{
  p=""
  "$dtsim" sweep "$gearbox" --excite motor --freq "20 Hz:0.04 kHz" --points 2 --amp "5000 N.mm" -o u.csv \
    >u.out 2>u.err || p+=" exit status $?: $(head -c 200 u.err);"
  "$dtsim" sweep "$gearbox" --excite motor --freq 20:40 --points 2 --amp 5 -o si.csv >si.out 2>/dev/null
  cmp -s u.csv si.csv || p+=" CSV differs from --freq 20:40 --amp 5;"
  [ "$(cut -d, -f1 u.csv | tr '\n' ' ')" = "freq_hz 20 40 " ] || p+=" frequencies $(cut -d, -f1 u.csv | tr '\n' ' ');"
  grep -q '^# sweep of .*: 5 N.m cos' u.out || p+=" amplitude not 5 N.m: $(head -n 1 u.out);"
  report sweep_units "$p"
}
bad sweep_freq_length "--freq expects F0:F1" -- sweep "$gearbox" --excite motor --freq "1 m:2 m" --points 2 -o out.csv
bad sweep_amp_speed "--amp" "not convertible to 'N.m'" -- sweep "$gearbox" --excite motor --freq 20:40 --points 2 \
  --amp "3 rad/s" -o out.csv

# --- campbell --rpm and --rpm-ref, compare --band and --steady-from, diagnose --budget ----
{
  p=""
  "$dtsim" campbell "$gearbox" --orders 1,2 --rpm "0.5 krpm:6 krpm" --json u.json >u.out 2>u.err ||
    p+=" exit status $?: $(head -c 200 u.err);"
  "$dtsim" campbell "$gearbox" --orders 1,2 --rpm 500:6000 --json si.json >si.out 2>/dev/null
  cmp -s u.json si.json || p+=" --rpm '0.5 krpm:6 krpm' differs from 500:6000;"
  report campbell_rpm_units "$p"
}
bad campbell_rpm_ref_length "--rpm-ref" "not convertible to 'rpm'" -- campbell "$gearbox" --orders 1 --rpm 500:6000 \
  --load-law 2 --rpm-ref "3 m" --json out.json
bad compare_band_length "--band" "not convertible to 'Hz'" -- compare "$gearbox" --band "3 m" --json out.json
bad compare_steady_negative "--steady-from must be >= 0, got '-5 ms'" -- compare "$gearbox" --steady-from "-5 ms" \
  --json out.json
bad diagnose_budget_mass "--budget" "not convertible to 's'" -- diagnose "$model" --data x.csv --budget "2 kg" \
  --json out.json

echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
