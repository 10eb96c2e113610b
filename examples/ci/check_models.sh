#!/usr/bin/env bash
# Check every model of models/ with `dtsim check`: one JUnit report per model
# in reports/ (the CI server collects reports/*.xml), the table on stdout.
# Exit status: 0 when every check of every model passes, otherwise the worst
# status dtsim gave (1 a check failed, 2 invalid input, 3 a solver failure).
#   usage: check_models.sh [DTSIM] [MODELS_DIR] [REPORTS_DIR]
set -u
dtsim=${1:-dtsim}
models=${2:-models}
reports=${3:-reports}
mkdir -p "$reports"
worst=0
for m in "$models"/*.yaml; do
  name=$(basename "$m" .yaml)
  echo "== $m"
  "$dtsim" check "$m" -j 2 --junit "$reports/$name.xml" --json "$reports/$name.json"
  st=$?
  echo "== $m: exit $st"
  # 2 and 3 outrank 1: an invalid model or a failed simulation is worse than a failed check
  if [ "$st" -gt "$worst" ] || { [ "$st" -ne 0 ] && [ "$worst" -eq 1 ]; }; then worst=$st; fi
done
exit "$worst"
