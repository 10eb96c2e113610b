#!/usr/bin/env bash
# dtsim sweep benchmark: the 200-point stepped-sine sweep of examples/gearbox.yaml
# (excitation on the motor, 20..400 Hz, default amplitude and tolerances), with
# --threads 1 and --threads 2, and the continuation sweep (--up-down, in order).
# Prints the wall time of each, the thread speed-up and the points that did not
# converge; the CSVs must agree (independent points do not depend on threads).
#
# usage: bash bench/sweep_bench.sh BUILD_DIR [POINTS]
set -u
if [ $# -lt 1 ]; then
  echo "usage: $0 BUILD_DIR [POINTS]" >&2
  exit 2
fi
dtsim=$1/dtsim
points=${2:-200}
src=$(cd "$(dirname "$0")/.." && pwd)
model=$src/examples/gearbox.yaml
work=$(mktemp -d "${TMPDIR:-/tmp}/dtsim_sweep_bench.XXXXXX") || exit 1
trap 'rm -rf "$work"' EXIT

run() { # name, args...
  local name=$1
  shift
  /usr/bin/time -f "%e %U %S" -o "$work/$name.time" \
    "$dtsim" sweep "$model" --excite motor --freq 20:400 --points "$points" "$@" \
    -o "$work/$name.csv" >"$work/$name.txt" 2>"$work/$name.err" || {
    echo "$name: dtsim failed: $(head -c 400 "$work/$name.err")" >&2
    exit 1
  }
  local nc periods steps
  nc=$(awk -F, 'NR > 1 && $3 == 0' "$work/$name.csv" | wc -l)
  periods=$(awk -F, 'NR > 1 { s += $4 } END { printf "%.1f", s / (NR - 1) }' "$work/$name.csv")
  steps=$(sed -n 's/.* \([0-9]*\) steps$/\1/p' "$work/$name.txt" | head -n 1)
  read -r wall usr sys <"$work/$name.time"
  awk -v n="$name" -v w="$wall" -v c="$(echo "$usr + $sys" | bc -l)" -v nc="$nc" -v p="$periods" -v s="$steps" \
    'BEGIN { printf "%-10s wall %7.2f s   cpu %7.2f s   steps %9s   mean periods/point %5s   not converged %s\n", n, w, c, s, p, nc }'
}

echo "dtsim sweep benchmark: $model, excite motor, 20:400 Hz, $points points ($(nproc) cores; load before: $(cut -d' ' -f1-3 /proc/loadavg))"
run threads1 --threads 1
run threads2 --threads 2
run updown --up-down
t1=$(cut -d' ' -f1 "$work/threads1.time")
t2=$(cut -d' ' -f1 "$work/threads2.time")
awk -v a="$t1" -v b="$t2" 'BEGIN { printf "speed-up of 2 threads: %.2fx (saves %.0f %% of the 1-thread wall time)\n", a / b, 100 * (1 - b / a) }'
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg) (other jobs on the 2 cores lower the speed-up)"
if cmp -s "$work/threads1.csv" "$work/threads2.csv"; then
  echo "threads 1 and 2: identical CSV"
else
  echo "threads 1 and 2: CSVs DIFFER" >&2
  exit 1
fi
