#!/usr/bin/env bash
# dtsim CLI: `dtsim fit` end to end on a small model driven by a table load
# (recording made by `dtsim run` with changed parameters + deterministic
# pseudo-noise, starting after the run-up), the fitted YAML running with
# `dtsim run` from another directory; bad recordings (unknown columns,
# non-monotonic time, NaN, too short) -> exit 2 with a message; a model that
# fails to simulate -> exit 3.  Then `dtsim diagnose` on a synthetic spline
# clearance case and a noise-only case (JSON contract).
#
# usage: bash tests/cli_fit.sh DTSIM SOURCE_ROOT
. "$(dirname "${BASH_SOURCE[0]}")/lib_cli.sh"

# Gaussian pseudo-noise (Box-Muller on awk's seeded rand): column i gets s_i.
noise() { # seed s2 s3 [s4] < in > out
  awk -F, -v OFS=, -v seed="$1" -v s2="$2" -v s3="$3" -v s4="${4:-0}" '
    BEGIN { srand(seed) }
    NR == 1 { print; next }
    { for (i = 2; i <= NF; i++) {
        s = (i == 2 ? s2 : (i == 3 ? s3 : s4))
        u1 = rand(); if (u1 < 1e-12) u1 = 1e-12; u2 = rand()
        $i = sprintf("%.10g", $i + s * sqrt(-2 * log(u1)) * cos(6.283185307179586 * u2)) }
      print }'
}

# A JSON value by a python expression on j (prints it; fails if absent).
jget() { python3 -c "import json,sys; j=json.load(open('$1')); print($2)" 2>/dev/null; }

# --- the model: two inertias, motor torque from a table (an input column) ----
mkdir -p data
awk 'BEGIN { print "time,motor_torque"
  for (i = 0; i <= 2000; i++) { t = i * 5e-4
    printf "%.6f,%.6f\n", t, 10 + 5 * cos(2 * 3.141592653589793 * 25 * t) + 2 * cos(2 * 3.141592653589793 * 110 * t + 0.5) } }' \
  >data/input.csv
cat >data/small.yaml <<'EOF'
# the rig's two-inertia model
model: small
inertias:
  motor: {J: 0.02}
  load:  {J: 0.1}
elements:
  sh:   {type: shaft, from: motor, to: load, k: 1.0e4, c: 3.0}  # the coupling
  drag:
    type: damper   # bearings and windage
    from: load
    to: ground
    c: 0.2
loads:
  - {on: motor, torque: {table: input.csv, column: motor_torque}}
sensors:
  motor_speed: {quantity: speed, of: motor}
  sh_torque:   {quantity: torque, of: sh}
simulation: {t_end: 1.0, dt_out: 1.0e-3, rtol: 1.0e-8, atol: 1.0e-10}
initial: {speed: 20.0}
EOF
"$dtsim" run data/small.yaml --set sh.k=1.3e4 --set drag.c=0.5 -o truth.csv 2>/dev/null
# recording from t = 0.2 s (after the run-up), with the input column kept
noise 7 0.01 0.05 <truth.csv | awk -F, 'NR == 1 || $1 >= 0.2' >rec_noinput.csv
awk -F, -v OFS=, 'NR == FNR { if (FNR > 1) u[$1 + 0] = $2; next }
  FNR == 1 { print $0, "motor_torque"; next } { print $0, (($1 + 0) in u ? u[$1 + 0] : 0) }' \
  data/input.csv rec_noinput.csv >rec.csv

# --- 1. fit k and c; fitted model runs from another directory -----------------
{
  p=""
  mkdir -p out
  "$dtsim" fit data/small.yaml --data rec.csv --free sh.k,drag.c -o out/fitted.yaml --json fit.json \
    >fit.out 2>fit.err
  rc=$?
  [ "$rc" -eq 0 ] || p+=" exit status $rc: $(head -c 300 fit.err);"
  if [ -f fit.json ]; then
    k=$(jget fit.json "j['parameters'][0]['estimate']")
    c=$(jget fit.json "j['parameters'][1]['estimate']")
    sek=$(jget fit.json "j['parameters'][0]['se']")
    awk -v k="$k" -v c="$c" -v s="$sek" 'BEGIN { exit !(k > 1.3e4 * 0.98 && k < 1.3e4 * 1.02 &&
      c > 0.49 && c < 0.51 && s > 0 && s < 0.05 * k) }' || p+=" estimates k=$k (se $sek), c=$c;"
    for key in noise_rms nrmse loglik aic bic correlation; do
      jget fit.json "j['$key']" >/dev/null || p+=" JSON has no '$key';"
    done
  else
    p+=" no fit.json;"
  fi
  grep -q "log-likelihood" fit.out || p+=" report has no log-likelihood;"
  # the fitted model is the user's file with the estimates in place: comments and layout kept
  for line in "# the rig's two-inertia model" "    type: damper   # bearings and windage"; do
    grep -qxF "$line" out/fitted.yaml || p+=" fitted model lacks the line '$line';"
  done
  kf=$(sed -n 's/^  sh:   {type: shaft, from: motor, to: load, k: \([^,]*\), c: 3.0}  # the coupling$/\1/p' out/fitted.yaml)
  cf=$(sed -n 's/^    c: \(.*\)$/\1/p' out/fitted.yaml)
  awk -v a="$kf" -v b="$k" -v x="$cf" -v y="$c" 'BEGIN { exit !(a != "" && x != "" &&
    (a - b) ^ 2 <= (1e-12 * b) ^ 2 && (x - y) ^ 2 <= (1e-12 * y) ^ 2) }' ||
    p+=" fitted model's sh line / drag.c are '$kf' / '$cf', not the estimates $k / $c in place;"
  grep -q "std.error" fit.out || p+=" report has no standard errors;"
  # its table stays in data/, outside out/: allowed with --data-path (issue 14 item 5)
  (cd out && "$dtsim" run fitted.yaml --data-path ../data -o run.csv 2>run.err) || p+=" fitted model does not run: $(head -c 300 out/run.err);"
  [ -s out/run.csv ] || p+=" no output of the fitted model;"
  report fit_small "$p"
}

# --- 2. bad recordings: exit 2, a message, nothing written ---------------------
bad_case() { # name, csv file, expected message part
  local p=""
  rm -f bad.yaml
  "$dtsim" fit data/small.yaml --data "$2" --free sh.k -o bad.yaml >/dev/null 2>bad.err
  local rc=$?
  [ "$rc" -eq 2 ] || p+=" exit status $rc (expected 2);"
  grep -qi -- "$3" bad.err || p+=" message '$(head -c 200 bad.err)' lacks '$3';"
  [ ! -e bad.yaml ] || p+=" a fitted model was written;"
  report "$1" "$p"
}
sed '1s/.*/time,foo,bar,baz/' rec.csv >bad_columns.csv
bad_case bad_unknown_columns bad_columns.csv "no column of the recording matches"
awk -F, -v OFS=, 'NR == 50 { $1 = 0.1 } { print }' rec.csv >bad_time.csv
bad_case bad_nonmonotonic_time bad_time.csv "not strictly increasing"
awk -F, -v OFS=, 'NR == 60 { $2 = "nan" } { print }' rec.csv >bad_nan.csv
bad_case bad_nan bad_nan.csv "nan"
head -n 6 rec.csv >bad_short.csv
bad_case bad_too_short bad_short.csv "too short"
{
  p=""
  "$dtsim" fit data/small.yaml --data rec.csv --free sh.kk >/dev/null 2>badp.err
  rc=$?
  [ "$rc" -eq 2 ] || p+=" exit status $rc (expected 2);"
  grep -q "did you mean" badp.err || p+=" no did-you-mean: $(head -c 200 badp.err);"
  report bad_free_path "$p"
}

# --- 3. a model that fails to simulate: exit 3 --------------------------------
{
  p=""
  cat >fails.yaml <<'EOF'
inertias:
  a: {J: 1.0e-10}
  b: {J: 1.0}
elements:
  s1: {type: shaft, from: a, to: b, k: 100.0, c: 0.1}
loads:
  - {on: a, torque: {step: {t0: 0.05, height: 1.0e300}}}
sensors:
  wa: {quantity: speed, of: a}
simulation: {t_end: 0.1, dt_out: 0.001}
EOF
  awk 'BEGIN { print "time,wa"; for (i = 0; i <= 100; i++) printf "%.3f,%.6f\n", i * 0.001, 0.001 * (i % 7) }' >fails.csv
  "$dtsim" fit fails.yaml --data fails.csv --free s1.k -o fails.fitted.yaml >/dev/null 2>fails.err
  rc=$?
  [ "$rc" -eq 3 ] || p+=" exit status $rc (expected 3): $(head -c 200 fails.err);"
  grep -q "solver failure" fails.err || p+=" message: $(head -c 200 fails.err);"
  [ ! -e fails.fitted.yaml ] || p+=" a fitted model was written;"
  report fit_solver_failure "$p"
}

# --- 4. dtsim diagnose: a concealed spline clearance, and noise only ----------
cat >data/tiny.yaml <<'EOF'
model: tiny
inertias:
  motor: {J: 0.02}
  hub:   {J: 0.005}
  load:  {J: 0.1}
elements:
  sh:   {type: shaft, from: motor, to: hub, k: 2.0e3, c: 0.5}
  sp:   {type: spline, from: hub, to: load, teeth: 12, k_tooth: 2.0e3, c: 0.2, G: linear}
  drag: {type: damper, from: load, to: ground, c: 0.5}
loads:
  - {on: motor, torque: {mean: 10.0, harmonics: [{freq: 7.0, amp: 12.0, phase: 0.0}]}}
sensors:
  motor_speed: {quantity: speed, of: motor}
  load_speed:  {quantity: speed, of: load}
  sh_torque:   {quantity: torque, of: sh}
simulation: {t_end: 2.0, dt_out: 1.0e-3, rtol: 1.0e-7, atol: 1.0e-9}
initial: {speed: 20.0}
EOF
sed 's/G: linear}/G: exact, backlash: 1.0e-3, spacing_errors: {pattern: linear, alpha: 0.2}}/' \
  data/tiny.yaml >tiny_truth.yaml
"$dtsim" run tiny_truth.yaml -o tiny_truth.csv 2>/dev/null
"$dtsim" run data/tiny.yaml -o tiny_nom.csv 2>/dev/null
# noise at about 1 % of each channel's fluctuation, from t = 0.3 s
noise 11 0.014 0.016 0.075 <tiny_truth.csv | awk -F, 'NR == 1 || $1 >= 0.3' >tiny_rec.csv
noise 12 0.014 0.016 0.075 <tiny_nom.csv | awk -F, 'NR == 1 || $1 >= 0.3' >tiny_noise.csv
{
  p=""
  mkdir -p diag
  "$dtsim" diagnose data/tiny.yaml --data tiny_rec.csv --json diag/d.json --report diag/report \
    >diag.out 2>diag.err
  rc=$?
  [ "$rc" -eq 0 ] || p+=" exit status $rc: $(tail -c 300 diag.err);"
  if [ -f diag/d.json ]; then
    v=$(jget diag/d.json "j['verdict']['effect'] + '@' + str(j['verdict']['element'])")
    [ "$v" = "spline_clearance@sp" ] || p+=" verdict $v;"
    for key in data noise_rms fit_before hypotheses verdict augmented_model; do
      jget diag/d.json "j['$key']" >/dev/null || p+=" JSON has no '$key';"
    done
    ok=$(jget diag/d.json "all(k in j['hypotheses'][0] for k in ('element','effect','params','nrmse_after','bic_gain','validated'))")
    [ "$ok" = "True" ] || p+=" hypothesis entry incomplete;"
    ok=$(jget diag/d.json "abs(j['hypotheses'][0]['params']['backlash'] / 1e-3 - 1) < 0.1 and j['hypotheses'][0]['validated']")
    [ "$ok" = "True" ] || p+=" backlash $(jget diag/d.json "j['hypotheses'][0]['params']");"
    aug=$(jget diag/d.json "j['augmented_model']")
    [ "$aug" = "diag/tiny.diagnosed.yaml" ] || p+=" augmented model at '$aug';"
    if [ -f "$aug" ]; then
      "$dtsim" run "$aug" -o aug.csv 2>aug.err || p+=" augmented model does not run: $(head -c 200 aug.err);"
    else
      p+=" no augmented model;"
    fi
  else
    p+=" no JSON;"
  fi
  n=$(ls diag/report/*.png 2>/dev/null | wc -l)
  [ "$n" -ge 5 ] || p+=" $n report plots;"
  grep -q "verdict: spline_clearance" diag.out || p+=" summary lacks the verdict;"
  report diagnose_clearance "$p"
}
{
  p=""
  "$dtsim" diagnose data/tiny.yaml --data tiny_noise.csv --json none.json >/dev/null 2>none.err
  rc=$?
  [ "$rc" -eq 0 ] || p+=" exit status $rc;"
  v=$(jget none.json "j['verdict']['effect'] + '@' + str(j['verdict']['element'])")
  [ "$v" = "none@None" ] || p+=" verdict $v;"
  report diagnose_noise_only "$p"
}
{
  p=""
  "$dtsim" diagnose data/tiny.yaml --data bad_columns.csv --json bad.json >/dev/null 2>dbad.err
  rc=$?
  [ "$rc" -eq 2 ] || p+=" exit status $rc (expected 2);"
  [ ! -e bad.json ] || p+=" a JSON was written for bad data;"
  "$dtsim" diagnose fails.yaml --data fails.csv --json bad.json >/dev/null 2>dbad.err
  rc=$?
  [ "$rc" -eq 3 ] || p+=" solver failure: exit status $rc (expected 3);"
  [ ! -e bad.json ] || p+=" a JSON was written for a failing model;"
  report diagnose_bad_input "$p"
}

# the same bad recordings given to diagnose: exit 2, the message, no JSON, no
# augmented model
diag_bad_case() { # name, csv file, expected message part
  local p=""
  rm -rf dbad && mkdir dbad
  "$dtsim" diagnose data/small.yaml --data "$2" --json dbad/d.json >/dev/null 2>dbad/err
  local rc=$?
  [ "$rc" -eq 2 ] || p+=" exit status $rc (expected 2);"
  grep -qi -- "$3" dbad/err || p+=" message '$(head -c 200 dbad/err)' lacks '$3';"
  grep -q -- "$2" dbad/err || p+=" message does not name the file $2;"
  [ ! -e dbad/d.json ] || p+=" a JSON was written;"
  [ -z "$(ls dbad | grep -v '^err$')" ] && [ ! -e data/small.diagnosed.yaml ] || p+=" an output was written;"
  report "$1" "$p"
}
diag_bad_case diagnose_bad_columns bad_columns.csv "no column of the recording matches"
diag_bad_case diagnose_nonmonotonic_time bad_time.csv "not strictly increasing"
diag_bad_case diagnose_nan bad_nan.csv "nan"
diag_bad_case diagnose_too_short bad_short.csv "too short"

echo "cli_fit: $pass passed, $fail failed"
[ "$fail" -eq 0 ]
