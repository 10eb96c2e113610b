# Shared part of the CLI test scripts tests/cli_*.sh (sourced, not run):
# checks the arguments (DTSIM SOURCE_ROOT), sets dtsim, src, py (Debian's
# python3 with numpy when present), makes and enters a work directory that is
# removed at exit, and defines the helpers below.
set -u
if [ $# -ne 2 ]; then
  echo "usage: $0 DTSIM SOURCE_ROOT" >&2
  exit 2
fi
# absolute paths: the scripts run in their work directory
dtsim=$(cd "$(dirname "$1")" && pwd)/$(basename "$1")
src=$(cd "$2" && pwd)
py=/usr/bin/python3
[ -x "$py" ] || py=python3
pass=0
fail=0
work=$(mktemp -d "${TMPDIR:-/tmp}/dtsim_$(basename "$0" .sh).XXXXXX") || exit 1
trap 'rm -rf "$work"' EXIT
cd "$work" || exit 1

# report NAME PROBLEMS: PASS when PROBLEMS is empty, else FAIL with them
report() {
  if [ -z "$2" ]; then
    echo "PASS $1"
    pass=$((pass + 1))
  else
    echo "FAIL $1:$2"
    fail=$((fail + 1))
  fi
}
# number of data rows (lines after the header) of a CSV file
rows() { echo $(($(wc -l <"$1") - 1)); }
# the files matching a glob, if any (leftover temporary or partial files)
leftovers() { (shopt -s nullglob; set -- $1; echo "$*"); }
# a non-empty PNG file
is_png() { [ -s "$1" ] && [ "$(head -c 4 "$1" | tail -c 3)" = "PNG" ]; }
