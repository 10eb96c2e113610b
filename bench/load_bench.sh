#!/usr/bin/env bash
# Loading scales linearly (issue 10 item 6): shaft chains from
# bench/gen_chain.py --shaft-only with N = 1e3, 1e4, 3e4, 1e5 inertias.
# load+compile = `dtsim run` with t_end = dt_out = 1e-6 s (read, parse,
# validate, build the structure, two output rows, free); against it the same
# model simulated for 0.01 s (100 rows).  Then the same inside one process
# (bench/load_time: dt_model_load against dt_simulate of 0.01 s), without the
# ~50 ms of process start-up and dynamic linking.  Each the best of REPS runs
# (the machine is shared).  Goal: load+compile below 10 % of the 0.01 s
# simulation at every N.
#   usage: bash bench/load_bench.sh BUILD_DIR [REPS]     (default 3)
set -eu
build=${1:-build}
reps=${2:-3}
dtsim=$(cd "$build" && pwd)/dtsim
here=$(cd "$(dirname "$0")" && pwd)
py=/usr/bin/python3
[ -x "$py" ] || py=python3
work=$(mktemp -d "${TMPDIR:-/tmp}/dtsim_load_bench.XXXXXX")
trap 'rm -rf "$work"' EXIT

# best wall time [s] of REPS runs of dtsim run MODEL ARGS...
best() {
  local b="" t0 t1 t
  for _ in $(seq "$reps"); do
    t0=$(date +%s.%N)
    "$dtsim" run "$@" >/dev/null
    t1=$(date +%s.%N)
    t=$(echo "$t1 - $t0" | bc -l)
    if [ -z "$b" ] || [ "$(echo "$t < $b" | bc -l)" -eq 1 ]; then b=$t; fi
  done
  echo "$b"
}

printf '| N | file MB | run 1e-6 s | run 0.01 s | ratio | load+compile s | us / inertia | simulate 0.01 s | ratio |\n'
printf '|---|---|---|---|---|---|---|---|---|\n'
for N in 1000 10000 30000 100000; do
  "$py" "$here/gen_chain.py" "$N" "$work/c$N.yaml" --shaft-only >/dev/null
  mb=$(echo "$(stat -c %s "$work/c$N.yaml") / 1048576" | bc -l)
  load=$(best "$work/c$N.yaml" --set simulation.t_end=1e-6 --set simulation.dt_out=1e-6)
  sim=$(best "$work/c$N.yaml" --set simulation.t_end=0.01)
  # in one process: without process start-up and dynamic linking (bench/load_time.c)
  read -r _ lc _ _ _ _ _ s01 < <("$(dirname "$dtsim")/load_time" "$work/c$N.yaml" "$reps")
  printf '| %d | %.2f | %.3f | %.2f | %.1f %% | %.3f | %.1f | %.3f | %.1f %% |\n' "$N" "$mb" "$load" "$sim" \
    "$(echo "100 * $load / $sim" | bc -l)" "$lc" "$(echo "$lc * 1000000 / $N" | bc -l)" "$s01" \
    "$(echo "100 * $lc / $s01" | bc -l)"
done
