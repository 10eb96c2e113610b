#!/usr/bin/env bash
# Modes of the benchmark chain (bench/gen_chain.py): operating point (steady
# rotation, splines loaded) + all natural frequencies + the lowest 20 shapes,
# dense dsygv against banded dsbgvx (RCM ordering, inverse iteration for the
# shapes), N = 100 ... 10,000.  usage: bash bench/modes_bench.sh BUILD_DIR
set -eu
build=${1:-build}
dtsim=$(cd "$build" && pwd)/dtsim
here=$(cd "$(dirname "$0")" && pwd)
py=/usr/bin/python3
[ -x "$py" ] || py=python3
work=$(mktemp -d "${TMPDIR:-/tmp}/dtsim_modes_bench.XXXXXX")
trap 'rm -rf "$work"' EXIT
printf '%-7s %-7s %9s  %s\n' N solver wall_s "lowest elastic mode [Hz] / highest [Hz]"
for N in 100 1000 3000 10000; do
  "$py" "$here/gen_chain.py" "$N" "$work/c$N.yaml" >/dev/null
  for s in dense banded; do
    if [ "$s" = dense ] && [ "$N" -gt 1000 ]; then continue; fi
    t0=$(date +%s.%N)
    "$dtsim" modes "$work/c$N.yaml" --solver "$s" --shapes 20 --json "$work/m.json" >/dev/null
    t1=$(date +%s.%N)
    f=$("$py" -c "import json,sys; m=[x['freq_hz'] for x in json.load(open(sys.argv[1]))['modes'] if not x['rigid']]; print('%.6g / %.6g' % (m[0], m[-1]))" "$work/m.json")
    printf '%-7s %-7s %9.3f  %s\n' "$N" "$s" "$(echo "$t1 - $t0" | bc -l)" "$f"
  done
done
