#!/bin/bash
# dtsim benchmarks: bench/run_bench.sh BUILD_DIR [--quick] [--keep] [--no-spread] [--tight] [--timeout S] [--budget S]
# BUILD_DIR holds ./dtsim and ./ref_cvode_klu (the CMake build directory).
# Prints a markdown summary to stdout (progress on stderr); models are
# generated into a temporary directory.  Total runtime is kept under ~10 min
# (per-run timeout and an overall budget, see bench/run_bench.py).
# Needs Debian's /usr/bin/python3 (numpy, scipy); the pyenv python3 on PATH
# has no numpy.
set -euo pipefail
if [ $# -lt 1 ] || [ "$1" = "-h" ] || [ "$1" = "--help" ]; then
  echo "usage: $0 BUILD_DIR [--quick] [--keep] [--no-spread] [--tight] [--timeout S] [--budget S]" >&2
  exit 2
fi
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
build="$1"; shift
if [ ! -d "$build" ]; then
  echo "run_bench.sh: build directory '$build' does not exist" >&2
  exit 2
fi
py=/usr/bin/python3
if ! "$py" -c 'import numpy, scipy' 2>/dev/null; then
  echo "run_bench.sh: $py lacks numpy/scipy" >&2
  exit 2
fi
# one thread per process: the machine has 2 cores and we time single runs
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
exec "$py" "$here/run_bench.py" "$build" "$@"
