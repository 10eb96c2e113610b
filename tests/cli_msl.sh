#!/usr/bin/env bash
# dtsim against the Modelica Standard Library: each example of
# Modelica.Mechanics.Rotational.Examples that dtsim can express has a model
# file examples/msl/NAME.yaml (written from the reference's examples.yaml) and
# a column map tests/msl/NAME.map (dtsim column -> MSL signal, sign factor).
# The script runs the model, maps the columns (tests/msl/map_columns.py) and
# checks every signal that MSL's own regression compares
# (comparisonSignals_in_MSL_repo/v4.1.0/NAME.comparisonSignals.txt) with the
# reference's tube_check.py at tolerance 2e-3; tests/msl/tube_margin.py gives
# the largest deviation relative to the tube (<= 1 inside it).
#
# usage: bash tests/cli_msl.sh DTSIM SOURCE_ROOT
# Reference data: SOURCE_ROOT/../shared/reference/msl/ (MSL_REF overrides);
# without it the script exits with 77, which ctest reports as skipped.
# Prints one line per example, a summary of the parse-error checks of the
# element types (tests/msl/bad/*.yaml), then "N passed, M failed" (examples).
# Examples in the known-failing list below are expected failures (reported,
# not fatal); the exit status is non-zero if any other example or any
# parse-error check fails.
. "$(dirname "${BASH_SOURCE[0]}")/lib_cli.sh"
ref=${MSL_REF:-$src/../shared/reference/msl}
sigdir=$ref/comparisonSignals_in_MSL_repo/v4.1.0
tol=2e-3
helpers=$src/tests/msl

examples="First FirstGrounded CoupledClutches Friction Backlash OneWayClutch
          OneWayClutchDisengaged SimpleGearShift ElasticBearing LossyGearDemo1
          LossyGearDemo2 LossyGearDemo3"

# Known failures: NAME -> reason (a missing feature).  Keep empty when all pass;
# an example that passes must never be added here.
declare -A known_fail=()

# Examples of the reference set that have no dtsim model (missing features).
# Keep empty when every example is modelled.
declare -A not_modelled=()

if [ ! -f "$ref/tube_check.py" ] || [ ! -d "$sigdir" ]; then
  # the reference lives outside the repository (../shared): without it the
  # comparison cannot run; ctest reports the test as skipped (not passed)
  echo "SKIPPED: MSL reference data not found at $ref (expected tube_check.py and $sigdir);" \
       "set MSL_REF to its directory" >&2
  exit 77
fi

xfail=0
unexpected=0

# statval NAME FILE: the value of "NAME: value" in a --stats output
statval() { sed -n "s/^$1: //p" "$2" | head -n 1; }

for name in $examples; do
  model=$src/examples/msl/$name.yaml
  map=$helpers/$name.map
  sigs=$sigdir/$name.comparisonSignals.txt
  out=$work/$name.csv
  msl=$work/$name.msl.csv
  why=""
  if ! "$dtsim" run "$model" -o "$out" --stats >"$work/$name.stdout" 2>"$work/$name.stats"; then
    why="dtsim run failed: $(grep -v '^\(steps\|rhs_evals\|jac_evals\|events\|reinits\|wall_time_s\):' "$work/$name.stats" | head -n 2 | tr '\n' ' ')"
  elif ! "$py" "$helpers/map_columns.py" "$out" "$map" "$msl" 2>"$work/$name.maperr"; then
    why="column map failed: $(head -n 2 "$work/$name.maperr" | tr '\n' ' ')"
  elif ! "$py" "$ref/tube_check.py" "$ref/$name.csv" "$msl" --signals "$sigs" --tol "$tol" \
         >"$work/$name.tube" 2>&1; then
    why="outside the tube: $(grep -v ': pass' "$work/$name.tube" | grep -v '^RESULT' | head -n 3 | tr '\n' ';')"
  fi
  nsig=$(grep -cv '^time$' "$sigs")
  margin="-"
  if [ -f "$msl" ]; then
    margin=$("$py" "$helpers/tube_margin.py" "$ref/tube_check.py" "$ref/$name.csv" "$msl" \
             --signals "$sigs" --tol "$tol" 2>/dev/null | sed -n 's/^max_rel_dev \([^ ]*\) \(.*\)$/\1 (\2)/p')
    [ -n "$margin" ] || margin="-"
  fi
  stats="steps $(statval steps "$work/$name.stats"), events $(statval events "$work/$name.stats"), wall $(statval wall_time_s "$work/$name.stats") s"
  if [ -z "$why" ]; then
    pass=$((pass + 1))
    note=""
    [ -n "${known_fail[$name]:-}" ] && note="  (XPASS: remove it from the known-failing list)"
    printf 'PASS  %-24s %2d signals, max deviation/tube %s; %s%s\n' "$name" "$nsig" "$margin" "$stats" "$note"
  else
    fail=$((fail + 1))
    if [ -n "${known_fail[$name]:-}" ]; then
      xfail=$((xfail + 1))
      printf 'XFAIL %-24s %2d signals, max deviation/tube %s; expected: %s\n' "$name" "$nsig" "$margin" "${known_fail[$name]}"
    else
      unexpected=$((unexpected + 1))
      printf 'FAIL  %-24s %2d signals, max deviation/tube %s; %s\n' "$name" "$nsig" "$margin" "$why"
      [ -f "$work/$name.tube" ] && sed 's/^/      /' "$work/$name.tube"
    fi
  fi
done

for name in "${!not_modelled[@]}"; do
  printf 'SKIP  %-24s not modelled: %s\n' "$name" "${not_modelled[$name]}"
done

# Parse errors of the new element types: tests/msl/bad/*.yaml, each opening
# with "# expect: TEXT".  dtsim must exit 2, write nothing, and print
# "FILE:LINE:COLUMN: ..." containing TEXT.
bad_pass=0
bad_fail=0
for f in "$helpers"/bad/*.yaml; do
  b=$(basename "$f" .yaml)
  expect=$(sed -n '1s/^# expect: //p' "$f")
  rm -f "$work/bad.csv"
  "$dtsim" run "$f" -o "$work/bad.csv" >/dev/null 2>"$work/bad.err"
  rc=$?
  msg=$(head -n 1 "$work/bad.err")
  problem=""
  [ "$rc" -eq 2 ] || problem="exit status $rc, expected 2;"
  [ -e "$work/bad.csv" ] && problem="$problem output written;"
  case "$msg" in
    "$f":[0-9]*:[0-9]*:\ *) ;;
    *) problem="$problem no file:line:column;" ;;
  esac
  printf '%s' "$msg" | grep -qF -- "$expect" || problem="$problem message lacks '$expect';"
  if [ -z "$problem" ]; then
    bad_pass=$((bad_pass + 1))
  else
    bad_fail=$((bad_fail + 1))
    unexpected=$((unexpected + 1))
    echo "FAIL  bad/$b: $problem got: $msg"
  fi
done
echo "bad input: $bad_pass passed, $bad_fail failed"

[ "$xfail" -gt 0 ] && echo "($xfail of the failures expected: known-failing list)"
echo "$pass passed, $fail failed"
[ "$unexpected" -eq 0 ]
