#!/usr/bin/env bash
# Static analysis of the library and the CLI (core elements models solver
# analysis cli); any finding fails.
#   bash .ci/static.sh [BUILD]     (BUILD: a build directory, default build)
#  - cppcheck (warning, portability; inline suppressions with their reasons)
#  - clang-tidy with .clang-tidy (bugprone-*, clang-analyzer-*, cert-*: see
#    the exclusions there), over every source file of those folders in
#    BUILD's compile_commands.json.  BUILD is configured with
#    CMAKE_EXPORT_COMPILE_COMMANDS=ON and built first (generated headers).
# Needs cppcheck, clang-tidy (run-clang-tidy); .ci/deps installs them.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
build="${1:-build}"
jobs=$(nproc 2>/dev/null || echo 2)
dirs=(core elements models solver analysis cli)
t0=$(date +%s)

echo "== cppcheck"
incs=()
for d in "${dirs[@]}"; do incs+=(-I "$d"); done
cppcheck --quiet --std=c11 --enable=warning,portability --inline-suppr --error-exitcode=1 \
  "${incs[@]}" "${dirs[@]}"
t1=$(date +%s)
echo "cppcheck: clean ($((t1 - t0)) s)"

echo "== clang-tidy"
cmake -S . -B "$build" -DCMAKE_EXPORT_COMPILE_COMMANDS=ON >/dev/null
cmake --build "$build" -j "$jobs" >/dev/null
out=$(mktemp)
trap 'rm -f "$out" "$out.raw"' EXIT
regex="^$root/($(IFS='|'; echo "${dirs[*]}"))/.*\\.c\$"
# findings do not change run-clang-tidy's status (WarningsAsErrors is empty):
# the output is judged; a failed clang-tidy (status) fails too
rc=0
run-clang-tidy -p "$build" -quiet -j "$jobs" "$regex" >"$out.raw" 2>&1 || rc=$?
t2=$(date +%s)
# run-clang-tidy (LLVM 14) always asks for colour: strip the escapes
sed 's/\x1b\[[0-9;]*m//g' "$out.raw" >"$out"
# diagnostics (file:line:col: warning|error:), clang-tidy's own errors
finding='^[^ ]+:[0-9]+:[0-9]+: (warning|error): |^error: |^Error while processing'
if grep -qE "$finding" "$out"; then
  grep -E "$finding" "$out" | sed "s#$root/##" | sort -u
  n=$(grep -E "$finding" "$out" | sort -u | wc -l)
  echo "clang-tidy: $n findings ($((t2 - t1)) s); the full output:"
  sed "s#$root/##" "$out"
  exit 1
fi
if [ "$rc" -ne 0 ]; then
  sed "s#$root/##" "$out"
  echo "clang-tidy: run-clang-tidy failed (status $rc)"
  exit 1
fi
nfiles=$(grep -oE "\"file\": \"$root/($(IFS='|'; echo "${dirs[*]}"))/[^\"]*\.c\"" "$build/compile_commands.json" |
  sort -u | wc -l)
echo "clang-tidy: clean, $nfiles files ($((t2 - t1)) s)"
