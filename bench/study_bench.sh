#!/usr/bin/env bash
# dtsim study benchmark on the example gearbox (examples/gearbox.yaml, 2 s at
# rtol 1e-7): the overhead per sample against the simulation itself and
# samples per second for -j 1 / -j 2 (bench/study_bench.c), then the CLI on
# 1 and 2 MPI ranks.  Not a test.  The machine's load is printed with the
# figures: on a shared 2-core machine wall times move with it.
#   usage: bash bench/study_bench.sh BUILD_DIR [SAMPLES] [REPEATS]
set -euo pipefail
build=${1:-build}
n=${2:-8}
reps=${3:-2}
root="$(cd "$(dirname "$0")/.." && pwd)"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cat >"$work/study.yaml" <<YAML
samples: $n
seed: 1
sampling: latin_hypercube
parameters:
  input_shaft.k: {dist: normal, mean: 1.5e4, sd: 750}
  out_shaft.k: {dist: normal, mean: 4.0e4, sd: 2.0e3}
spacing_errors:
  sp1: {pattern: random, sigma: 5.0e-5}
metrics:
  peak: {signal: shaft_torque, stat: abs_max, window: [1.0, 2.0], below: 160}
YAML
# the same study on 0.15 s of the gearbox: a sample's fixed costs weigh more
sed -e 's/^seed: 1$/seed: 1\nset: {simulation.t_end: 0.15}/' -e 's/window: \[1.0, 2.0\]/window: [0.05, 0.15]/' \
  "$work/study.yaml" >"$work/short.yaml"
echo "load before: $(cut -d' ' -f1-3 /proc/loadavg), $(nproc) cores"
echo "== examples/gearbox.yaml as it is (2 s)"
"$build/study_bench" "$root/examples/gearbox.yaml" "$work/study.yaml" "$reps"
echo "== the first 0.15 s"
"$build/study_bench" "$root/examples/gearbox.yaml" "$work/short.yaml" "$reps"
if command -v mpirun >/dev/null && ldd "$build/dtsim" | grep libmpi >/dev/null; then
  for np in 1 2; do
    t0=$(date +%s.%N)
    mpirun -n $np --oversubscribe --allow-run-as-root "$build/dtsim" study "$root/examples/gearbox.yaml" \
      "$work/study.yaml" -o "$work/r$np.csv" -q >/dev/null 2>&1
    t1=$(date +%s.%N)
    echo "mpirun -n $np: $(echo "$n / ($t1 - $t0)" | bc -l | cut -c1-6) samples/s (wall $(echo "$t1 - $t0" | bc -l | cut -c1-6) s, incl. MPI start-up)"
  done
  cmp -s "$work/r1.csv" "$work/r2.csv" && echo "1 and 2 ranks: identical results files"
fi
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"
