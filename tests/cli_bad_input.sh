#!/usr/bin/env bash
# dtsim CLI: invalid input is rejected with exit status 2, a message
# "file:line:column: ..." on stderr that names the offending token, the
# element and what is expected, and no output (or temporary) file left behind.
#
# usage: bash tests/cli_bad_input.sh DTSIM SOURCE_ROOT
# Fixtures: tests/bad/*.yaml (each opens with a comment saying what is wrong),
# tests/cli/rpm.yaml (a correct model, for --set and unit checks).
. "$(dirname "${BASH_SOURCE[0]}")/lib_cli.sh"
bad=$src/tests/bad
good=$src/tests/cli/rpm.yaml

# Run dtsim in a fresh empty directory $work/NAME; sets rc, err (stderr text)
# and left (files left in the directory).
run_in() {
  local name=$1
  shift
  local dir=$work/$name
  mkdir -p "$dir"
  (cd "$dir" && "$dtsim" "$@" >"$work/$name.stdout" 2>"$work/$name.stderr")
  rc=$?
  err=$(cat "$work/$name.stderr")
  left=$(ls -A "$dir")
}

# lib_cli.sh's report, plus the stderr of a failed case
report() { # name, problems ("" = pass)
  if [ -z "$2" ]; then
    echo "PASS $1"
    pass=$((pass + 1))
  else
    echo "FAIL $1:$2"
    echo "     stderr: $(head -c 600 "$work/$1.stderr" | tr '\n' '|')"
    fail=$((fail + 1))
  fi
}

# check_bad NAME DTSIM_ARG... -- LOCATION KEYWORD...
#   run `dtsim DTSIM_ARG... -o out.csv`; expect exit 2, stderr containing
#   LOCATION (e.g. "/.../x.yaml:6:40: "; "" for none) and every KEYWORD (fixed
#   strings), and an empty working directory afterwards.
check_bad() {
  local name=$1
  shift
  local args=()
  while [ $# -gt 0 ] && [ "$1" != "--" ]; do args+=("$1"); shift; done
  shift # "--"
  local loc=$1
  shift
  local problems=""
  run_in "$name" "${args[@]}" -o out.csv
  [ "$rc" -eq 2 ] || problems+=" exit status $rc (expected 2);"
  if [ -n "$loc" ] && ! grep -qF -- "$loc" <<<"$err"; then problems+=" no location '$loc';"; fi
  local k
  for k in "$@"; do
    grep -qF -- "$k" <<<"$err" || problems+=" no \"$k\" in the message;"
  done
  [ -z "$left" ] || problems+=" left files behind: $(echo $left);"
  report "$name" "$problems"
}

L() { echo "$bad/$1:$2: "; }       # its expected "file:line:column: "

# --- YAML syntax -------------------------------------------------------------
check_bad yaml_syntax run "$bad/yaml_syntax.yaml" -- "$(L yaml_syntax.yaml 5:13)" \
  "YAML syntax error" "'}'"

# --- unknown names, with "did you mean" -------------------------------------
check_bad unknown_key run "$bad/unknown_key.yaml" -- "$(L unknown_key.yaml 11:5)" \
  "unknown key 'k_toth'" "'sp1'" "did you mean 'k_tooth'?" "expected one of"
check_bad unknown_section run "$bad/unknown_section.yaml" -- "$(L unknown_section.yaml 7:1)" \
  "unknown key 'sensor'" "the model file" "did you mean 'sensors'?"
check_bad unknown_inertia run "$bad/unknown_inertia.yaml" -- "$(L unknown_inertia.yaml 6:27)" \
  "'s1'" "unknown inertia 'motr'" "did you mean 'motor'?"
check_bad unknown_type run "$bad/unknown_type.yaml" -- "$(L unknown_type.yaml 6:14)" \
  "'s1'" "unknown type 'shaf'" "did you mean 'shaft'?" "expected one of"

# --- wrong types ---------------------------------------------------------------
check_bad type_map_for_number run "$bad/type_map_for_number.yaml" -- \
  "$(L type_map_for_number.yaml 6:40)" "'s1'" "'k'" "must be a number" "got a map"
check_bad type_string_not_number run "$bad/type_string_not_number.yaml" -- \
  "$(L type_string_not_number.yaml 4:10)" "'b'" "'J'" "must be a number" "'heavy'"

# --- duplicates ----------------------------------------------------------------
check_bad dup_name_inertia run "$bad/dup_name_inertia.yaml" -- "$(L dup_name_inertia.yaml 6:3)" \
  "duplicate name 'b'" "inertia"
check_bad dup_key run "$bad/dup_key.yaml" -- "$(L dup_key.yaml 6:55)" \
  "duplicate key 'k'" "first at line 6"
check_bad dup_inertia run "$bad/dup_inertia.yaml" -- "$(L dup_inertia.yaml 5:3)" \
  "duplicate key 'a'" "first at line 3"

# --- values out of range ---------------------------------------------------------
check_bad j_zero run "$bad/j_zero.yaml" -- "$(L j_zero.yaml 4:10)" \
  "inertia 'b'" "'J' must be > 0"
check_bad j_negative run "$bad/j_negative.yaml" -- "$(L j_negative.yaml 3:10)" \
  "inertia 'a'" "'J' must be > 0" "-1.5"
check_bad k_negative run "$bad/k_negative.yaml" -- "$(L k_negative.yaml 6:40)" \
  "element 's1'" "'k' must be >= 0" "-100"
check_bad c_negative run "$bad/c_negative.yaml" -- "$(L c_negative.yaml 7:46)" \
  "element 'd1'" "'c' must be >= 0" "-0.5"
check_bad teeth_zero run "$bad/teeth_zero.yaml" -- "$(L teeth_zero.yaml 6:46)" \
  "'sp1'" "'teeth'" "integer >= 1" "got 0"
check_bad teeth_huge run "$bad/teeth_huge.yaml" -- "$(L teeth_huge.yaml 6:46)" \
  "'sp1'" "'teeth'" "<= 100000" "100001"

# --- missing required keys -------------------------------------------------------
check_bad missing_k_tooth run "$bad/missing_k_tooth.yaml" -- "$(L missing_k_tooth.yaml 6:8)" \
  "element 'sp1'" "missing required key 'k_tooth'"
check_bad missing_t_end run "$bad/missing_t_end.yaml" -- "$(L missing_t_end.yaml 7:13)" \
  "'simulation'" "missing required key 't_end'"

# --- units -----------------------------------------------------------------------
check_bad unit_dimension run "$bad/unit_dimension.yaml" -- "$(L unit_dimension.yaml 6:40)" \
  "'s1'" "'k'" "'mm'" "not convertible" "N.m/rad"

# a correct conversion: initial speed "1500 rpm" = 157.0796327 rad/s in row 0
{
  problems=""
  run_in unit_rpm_ok run "$good" -o out.csv
  [ "$rc" -eq 0 ] || problems+=" exit status $rc (expected 0);"
  if [ -f "$work/unit_rpm_ok/out.csv" ]; then
    v=$(awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == "motor_speed") c = i }
                 NR == 2 { print $c }' "$work/unit_rpm_ok/out.csv")
    awk -v v="$v" 'BEGIN { d = v - 157.07963267948966; exit !(v != "" && d < 1e-6 && d > -1e-6) }' ||
      problems+=" row 0 motor_speed is '$v' (expected 157.0796327);"
  else
    problems+=" no out.csv;"
  fi
  [ "$left" = "out.csv" ] || problems+=" files left: $(echo $left) (expected out.csv only);"
  report unit_rpm_ok "$problems"
}

# --- data tables -------------------------------------------------------------------
check_bad table_missing run "$bad/table_missing.yaml" -- "$(L table_missing.yaml 8:29)" \
  "no_such_table.csv" "cannot open"
check_bad table_nonnumeric run "$bad/table_nonnumeric.yaml" -- "$(L table_nonnumeric.yaml 8:29)" \
  "table_nonnumeric.csv:4:5:" "column 'load_torque'" "finite number" "'abc'"
check_bad table_short_row run "$bad/table_short_row.yaml" -- "$(L table_short_row.yaml 8:29)" \
  "table_short_row.csv:5:1:" "1 values" "2 columns"
check_bad table_no_column run "$bad/table_no_column.yaml" -- "$(L table_no_column.yaml 8:51)" \
  "table_ok.csv" "column 'brake_torque'"

# --- spline G model --------------------------------------------------------------
check_bad exact_with_sample run "$bad/exact_with_sample.yaml" -- "$(L exact_with_sample.yaml 16:15)" \
  "'sp1'" "exact G" "sample" "approximate"

# --- planetary stages and differentials ----------------------------------------------
check_bad planetary_teeth_order run "$bad/planetary_teeth_order.yaml" -- "$(L planetary_teeth_order.yaml 7:81)" \
  "element 'pg' (planetary)" "'teeth_ring' (30) must be larger than 'teeth_sun' (40)"
check_bad planetary_two_ground run "$bad/planetary_two_ground.yaml" -- "$(L planetary_two_ground.yaml 7:7)" \
  "'pg'" "at most one of 'sun', 'ring' and 'carrier' may be ground"
check_bad planetary_no_carrier run "$bad/planetary_no_carrier.yaml" -- "$(L planetary_no_carrier.yaml 7:7)" \
  "'pg'" "missing required key 'carrier'"
check_bad planetary_ratio_and_teeth run "$bad/planetary_ratio_and_teeth.yaml" -- \
  "$(L planetary_ratio_and_teeth.yaml 7:61)" "'pg'" "either 'ratio' or 'teeth_sun' and 'teeth_ring', not both"
check_bad planetary_meshes_no_planet_J run "$bad/planetary_meshes_no_planet_J.yaml" -- \
  "$(L planetary_meshes_no_planet_J.yaml 7:7)" "'pg'" "'meshes' needs 'planet_J' > 0"
check_bad planetary_r_ring run "$bad/planetary_r_ring.yaml" -- "$(L planetary_r_ring.yaml 8:67)" \
  "'pg' (planetary) meshes" "'r_ring' must be r_sun teeth_ring / teeth_sun = 0.09 m" "got 0.1"
check_bad planetary_phases_count run "$bad/planetary_phases_count.yaml" -- \
  "$(L planetary_phases_count.yaml 7:112)" "'pg'" "'planet_phases' must be a list of 3 angles"
check_bad planet_mesh_kind run "$bad/planet_mesh_kind.yaml" -- "$(L planet_mesh_kind.yaml 7:62)" \
  "'pm1' (planet_mesh)" "'mesh' must be external" "or internal"
check_bad differential_ratio_zero run "$bad/differential_ratio_zero.yaml" -- \
  "$(L differential_ratio_zero.yaml 7:62)" "'d' (differential)" "'ratio' must be a finite non-zero number" "got 0"
check_bad differential_lsd_ground run "$bad/differential_lsd_ground.yaml" -- \
  "$(L differential_lsd_ground.yaml 7:6)" "'d' (differential)" "needs both outputs"
check_bad differential_bias_below_1 run "$bad/differential_bias_below_1.yaml" -- \
  "$(L differential_bias_below_1.yaml 7:86)" "'d' (differential) lsd" "'bias_ratio' must be >= 1" "got 0.5"
check_bad differential_lsd_key run "$bad/differential_lsd_key.yaml" -- "$(L differential_lsd_key.yaml 7:61)" \
  "unknown key 'prelaod'" "did you mean 'preload'?"

# --- --set -------------------------------------------------------------------------
check_bad set_unknown_element run "$good" --set s2.k=5 -- "" \
  "no parameter 's2.k'" "did you mean 's1.k'?"
check_bad set_unknown_section run "$good" --set simulaton.t_end=1 -- "" \
  "no parameter 'simulaton.t_end'" "did you mean 'simulation.t_end'?"
check_bad set_unknown_key run "$good" --set s1.kk=5 -- "" \
  "unknown key 'kk'" "'s1'" "did you mean 'k'?"
check_bad set_no_equals run "$good" --set s1.k -- "" \
  "s1.k" "PATH=VALUE"
check_bad set_not_a_value run "$good" --set s1=5 -- "" \
  "'s1'" "map, not a value"
# the value replaces the text of k (line 7, column 47 of rpm.yaml)
check_bad set_bad_number run "$good" --set s1.k=abc -- "$good:7:47: " \
  "'s1'" "'k'" "must be a number" "'abc'"
check_bad set_bad_unit run "$good" --set s1.k=3mm -- "$good:7:47: " \
  "'s1'" "'k'" "'mm'" "not convertible"

# --- the command line --------------------------------------------------------------
check_bad missing_model_file run no_such_model.yaml -- "" \
  "no_such_model.yaml" "cannot open model file"
check_bad unknown_option run "$good" --bogus -- "" \
  "unknown option '--bogus'"
check_bad no_model_argument run -- "" \
  "missing MODEL.yaml"
check_bad unknown_command frobnicate -- "" \
  "unknown command 'frobnicate'"

echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
