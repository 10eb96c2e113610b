#!/usr/bin/env bash
# Refactor check for the writers of modes, sweep and fit (moved from cli/ to
# analysis/dt_*_write.c): both binaries run the same commands on the
# repository's models and must give byte-identical standard output, standard
# error, exit status and JSON / CSV / YAML files.  Wall-clock times (JSON
# "wall_s", "... s wall", "... in X s") are masked, nothing else.
#   bash tests/same_writers.sh OLD_DTSIM NEW_DTSIM
set -uo pipefail
if [ $# -ne 2 ]; then
  echo "usage: $0 OLD_DTSIM NEW_DTSIM" >&2
  exit 2
fi
old=$(readlink -f "$1"); new=$(readlink -f "$2")
root="$(cd "$(dirname "$0")/.." && pwd)"
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
n=0; bad=0

mask() { sed -E -e 's/"wall_s":[[:space:]]*[-0-9.e+]+/"wall_s": X/' -e 's/[0-9.]+ s wall/X s wall/' \
  -e 's/simulations in [0-9.]+ s/simulations in X s/' -e "s#$old#DTSIM#g; s#$new#DTSIM#g" "$1"; }

# same NAME ARGS...: run `dtsim ARGS` with both binaries in fresh directories
# (relative outputs land there) and compare everything they wrote.
same() {
  local name=$1
  shift
  for which in old new; do
    local bin=${!which} d=$tmp/$which/$name
    mkdir -p "$d"
    (cd "$d" && timeout 600 "$bin" "$@" >stdout 2>stderr; echo $? >rc)
  done
  n=$((n + 1))
  local f diff=""
  for f in $(cd "$tmp/old/$name" && ls -A) $(cd "$tmp/new/$name" && ls -A); do
    [ -f "$tmp/old/$name/$f" ] && [ -f "$tmp/new/$name/$f" ] || { diff+=" $f (only in one)"; continue; }
    case $f in *.png) continue ;; esac
    cmp -s <(mask "$tmp/old/$name/$f") <(mask "$tmp/new/$name/$f") || diff+=" $f"
  done
  if [ -n "$diff" ]; then
    echo "DIFFERS ($name):$(echo $diff | tr ' ' '\n' | sort -u | tr '\n' ' ')"
    bad=$((bad + 1))
  else
    echo "same: $name ($(cat "$tmp/new/$name/rc"))"
  fi
}

ex=$root/examples
# modes (and the load sweep) on every example model: every element type and contact kind
for f in "$ex"/gearbox.yaml "$ex"/msl/*.yaml "$root"/tests/cli/*.yaml; do
  b=$(basename "$f" .yaml)
  same "modes_$b" modes "$f" --json modes.json
done
same modes_load_sweep modes "$ex/gearbox.yaml" --load-sweep 0:3:0.25 --json sweep.json
same modes_scale modes "$ex/gearbox.yaml" --load-scale 0.5 --shapes 2 --solver banded --json m.json

# sweep: independent points and the up-down continuation, CSV and JSON
same sweep_gearbox sweep "$ex/gearbox.yaml" --excite motor --freq 20:400 --points 6 -o s.csv --json s.json
same sweep_updown sweep "$ex/gearbox.yaml" --excite motor --freq 60:90 --points 4 --up-down --harmonics 2 \
  -o s.csv --json s.json
same sweep_bad_csv sweep "$ex/gearbox.yaml" --excite motor --freq 20:40 --points 2 -o /nonexistent/s.csv

# fit: the small table-driven model of tests/cli_fit.sh, a recording made with other parameters
mkdir -p "$tmp/data"
awk 'BEGIN { print "time,motor_torque"
  for (i = 0; i <= 2000; i++) { t = i * 5e-4
    printf "%.6f,%.6f\n", t, 10 + 5 * cos(2 * 3.141592653589793 * 25 * t) } }' >"$tmp/data/input.csv"
cat >"$tmp/data/small.yaml" <<'YAML'
model: small
inertias:
  motor: {J: 0.02}
  load:  {J: 0.1}
elements:
  sh:   {type: shaft, from: motor, to: load, k: 1.0e4, c: 3.0}
  drag: {type: damper, from: load, to: ground, c: 0.2}
loads:
  - {on: motor, torque: {table: input.csv, column: motor_torque}}
sensors:
  motor_speed: {quantity: speed, of: motor}
  sh_torque:   {quantity: torque, of: sh}
simulation: {t_end: 1.0, dt_out: 1.0e-3, rtol: 1.0e-8, atol: 1.0e-10}
initial: {speed: 20.0}
YAML
"$new" run "$tmp/data/small.yaml" --set sh.k=1.3e4 --set drag.c=0.5 2>/dev/null |
  awk -F, -v OFS=, 'BEGIN { srand(3) } NR == 1 { print; next } NR % 2 == 0 {
    $2 += 0.01 * (rand() - 0.5); $3 += 0.05 * (rand() - 0.5); print }' >"$tmp/data/rec.csv"
same fit_small fit "$tmp/data/small.yaml" --data "$tmp/data/rec.csv" --free sh.k,drag.c --json fit.json \
  -o fitted.yaml
same fit_bounds fit "$tmp/data/small.yaml" --data "$tmp/data/rec.csv" --free sh.k --bounds sh.k=5e3:5e4 \
  --window 0.2:0.9 --json fit.json --quiet

echo "$n commands, $bad with different output"
[ "$bad" -eq 0 ]
