#!/usr/bin/env bash
# `dtsim run` output pipeline: peak memory and wall time against the number of
# rows, for one or two binaries (e.g. a build before the rows were streamed
# and one after).  Rows of a cheap model (one inertia on a shaft: the cost is
# the output, not the solver), then examples/gearbox.yaml as shipped.
#   bash bench/stream_bench.sh DTSIM [DTSIM_OTHER] [REPEATS]
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
bins=("$(readlink -f "$1")")
[ $# -ge 2 ] && [ -n "$2" ] && bins+=("$(readlink -f "$2")")
reps=${3:-3}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cat >"$tmp/osc.yaml" <<'EOF'
inertias: {a: {J: 0.25}}
elements: {s: {type: shaft, from: a, to: ground, k: 100.0}}
sensors: {w: {quantity: speed, of: a}, T: {quantity: torque, of: s}, th: {quantity: angle, of: a}}
simulation: {t_end: 1.0, dt_out: 1.0e-5}
initial: {speed: 3.0}
EOF
# best of REPEATS wall times [s] of one run
measure() {
  python3 - "$reps" "$@" <<'EOF'
import subprocess, sys, time
reps, cmd = int(sys.argv[1]), sys.argv[2:]
best = 1e99
for _ in range(reps):
    t0 = time.perf_counter()
    subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    best = min(best, time.perf_counter() - t0)
print(f"{best:.3f}")
EOF
}
# peak resident memory [MB] of one run: GNU time (package `time`) when
# present, else getrusage of a Python parent (which counts the forked
# interpreter too: a floor of some 10 MB)
peak() {
  if [ -x /usr/bin/time ]; then
    /usr/bin/time -f "%M" -o "$tmp/rss" "$@" >/dev/null 2>&1 || true
    awk '{ printf "%.1f\n", $1 / 1024 }' "$tmp/rss"
  else
    python3 -c 'import resource, subprocess, sys
subprocess.run(sys.argv[1:], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
print(f"{resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024:.1f}")' "$@"
  fi
}
printf "%-10s %-28s %10s %10s %10s\n" rows case binary wall_s peak_MB
for t_end in 1 10 30; do
  rows=$((t_end * 100000 + 1))
  for b in "${bins[@]}"; do
    args=(run "$tmp/osc.yaml" --set "simulation.t_end=$t_end" -o "$tmp/out.csv")
    printf "%-10s %-28s %10s %10s %10s\n" "$rows" "oscillator, 4 columns" "$(basename "$(dirname "$b")")/$(basename "$b")" \
      "$(measure "$b" "${args[@]}")" "$(peak "$b" "${args[@]}")"
  done
done
for b in "${bins[@]}"; do
  args=(run "$root/examples/gearbox.yaml" -o "$tmp/out.csv")
  printf "%-10s %-28s %10s %10s %10s\n" 10001 "gearbox, 5 columns" "$(basename "$(dirname "$b")")/$(basename "$b")" \
    "$(measure "$b" "${args[@]}")" "$(peak "$b" "${args[@]}")"
done
