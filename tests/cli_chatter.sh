#!/usr/bin/env bash
# Chattering (switches in a vanishing interval) is detected and reported as a
# solver failure: exit 3, the time and the element named, rows so far kept.
# usage: bash tests/cli_chatter.sh DTSIM SOURCE_ROOT
set -u
dtsim=$1; src=$2
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
cd "$work" || exit 1
pass=0; fail=0
check() { if [ "$1" = 0 ]; then echo "PASS $2"; pass=$((pass+1)); else echo "FAIL $2"; fail=$((fail+1)); fi; }
start=$(date +%s)
timeout 60 "$dtsim" run "$src/tests/cli/chatter.yaml" -o out.csv 2> err.txt
rc=$?
elapsed=$(( $(date +%s) - start ))
[ "$rc" = 3 ]; check $? "exit status 3 (got $rc)"
grep -q "chattering" err.txt; check $? "message says chattering: $(head -1 err.txt)"
grep -q "t = 0.1" err.txt; check $? "message gives the time (t = 0.1)"
grep -q "'c1'" err.txt; check $? "message names the element c1"
[ ! -e out.csv ] && [ -s out.incomplete.csv ]; check $? "no out.csv; out.incomplete.csv kept"
head -1 out.incomplete.csv 2>/dev/null | grep -q "^# INCOMPLETE"; check $? "incomplete file says so on its first line"
[ "$(grep -c '^0\.' out.incomplete.csv)" -ge 10 ]; check $? "rows up to t = 0.1 kept"
[ "$elapsed" -lt 20 ]; check $? "does not hang (${elapsed} s)"
echo "$pass passed, $fail failed"
[ "$fail" = 0 ]
