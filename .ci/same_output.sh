#!/usr/bin/env bash
# Behaviour check for refactors: `dtsim run` on every model file of the
# repository (examples, tests, bench; bad inputs too) with two binaries must
# give byte-identical standard output, standard error and exit status.
#   bash .ci/same_output.sh OLD_DTSIM NEW_DTSIM
set -uo pipefail
old=$(readlink -f "$1"); new=$(readlink -f "$2")
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
n=0; bad=0
while IFS= read -r f; do
  d=$(dirname "$f"); b=$(basename "$f")
  for which in old new; do
    bin=${!which}
    (cd "$d" && timeout 300 "$bin" run "$b" >"$tmp/$which.out" 2>"$tmp/$which.err"; echo $? >"$tmp/$which.rc")
    sed -i "s#$bin#DTSIM#g" "$tmp/$which.err"
  done
  n=$((n + 1))
  for k in out err rc; do
    if ! cmp -s "$tmp/old.$k" "$tmp/new.$k"; then
      echo "DIFFERS ($k): $f"; bad=$((bad + 1)); break
    fi
  done
done < <(git ls-files '*.yaml')
echo "$n model files, $bad with different output"
[ "$bad" -eq 0 ]
