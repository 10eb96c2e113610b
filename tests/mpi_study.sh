#!/usr/bin/env bash
# dtsim study under MPI: `mpirun -n 2 dtsim study` (rank 0 hands out the
# samples one at a time and writes the rows the other rank sends back) gives
# the same results file and summary, byte for byte, as the threaded run.
# Run by .ci/test (not by ctest: mpirun under the sanitizers is not ours to
# test).  Skips (77) when dtsim was built without MPI or mpirun is missing.
#   usage: bash tests/mpi_study.sh DTSIM SOURCE_ROOT
source "$(dirname "$0")/lib_cli.sh"
if ! command -v mpirun >/dev/null || ! ldd "$dtsim" | grep -q libmpi; then
  echo "SKIP mpi_study: dtsim without MPI or no mpirun"
  exit 77
fi
cat >s.yaml <<'YAML'
samples: 8
seed: 5
sampling: latin_hypercube
set: {simulation.t_end: 0.15}
parameters:
  input_shaft.k: {dist: normal, mean: 1.5e4, sd: 750}
  m1.k: {dist: uniform, lo: 1.8e8, hi: 2.2e8}
spacing_errors:
  sp1: {pattern: random, sigma: 4.0e-5}
metrics:
  peak: {signal: shaft_torque, stat: abs_max, window: [0.05, 0.15], below: 150}
YAML
gb="$src/examples/gearbox.yaml"
"$dtsim" study "$gb" s.yaml -j 2 -o threads.csv --json threads.json >threads.txt 2>threads.err
st=$?
mpi=(mpirun -n 2 --oversubscribe --allow-run-as-root)
"${mpi[@]}" "$dtsim" study "$gb" s.yaml -o ranks.csv --json ranks.json >ranks.txt 2>ranks.err
st2=$?
p=""
[ $st -eq 0 ] && [ $st2 -eq 0 ] || p="$p exit $st/$st2: $(tail -3 ranks.err)"
[ "$(rows ranks.csv)" -eq 9 ] || p="$p $(rows ranks.csv) lines"
cmp -s threads.csv ranks.csv || p="$p results differ"
cmp -s threads.json ranks.json || p="$p summaries differ"
cmp -s threads.txt ranks.txt || p="$p tables differ"
report "mpi_study: mpirun -n 2 gives the threaded run's files" "$p"
# resume under MPI: cut the file to 3 rows, the ranks run the rest
head -5 threads.csv >part.csv
"${mpi[@]}" "$dtsim" study "$gb" s.yaml -o part.csv --resume >/dev/null 2>part.err
cmp -s part.csv threads.csv && report "mpi_study: --resume on 2 ranks completes the same file" "" ||
  report "mpi_study: --resume on 2 ranks" " differs: $(tail -2 part.err)"
echo "$pass passed, $fail failed"
[ $fail -eq 0 ]
