#!/usr/bin/env bash
# dtsim CLI: what a record determines.  `dtsim fit --profile` on a free
# inertia driven by a harmonic torque (the speed depends on amp/J only): both
# parameters not determined (open profile intervals, JSON nulls), the
# combination amp / J found with an interval that holds the truth; on a
# two-inertia model with white noise: closed profile intervals that hold the
# truth, no scaling of the standard errors; on the EMPS real data
# (../shared/reference/realdata/EMPS, the speed differentiated from the
# measured position; skipped without it): the residual is model error, the
# standard errors are scaled (chi2/(N-k) and autocorrelation) to more than
# 100 x the white-noise ones.  Then `dtsim diagnose --report`: the verdict's
# determination in the JSON (profile intervals), a profile plot per
# parameter, and the augmented model's comment.
#
# usage: bash tests/cli_profile.sh DTSIM SOURCE_ROOT
. "$(dirname "${BASH_SOURCE[0]}")/lib_cli.sh"

jget() { "$py" -c "import json,sys; j=json.load(open('$1')); print($2)" 2>/dev/null; }
# statements on j that print their own answer
jpy() { "$py" -c "import json,sys; j=json.load(open('$1'))
$2" 2>&1; }
noise() { # seed s2 s3 s4 < in > out: Gaussian pseudo-noise on columns 2..4
  awk -F, -v OFS=, -v seed="$1" -v s2="$2" -v s3="${3:-0}" -v s4="${4:-0}" '
    BEGIN { srand(seed) }
    NR == 1 { print; next }
    { for (i = 2; i <= NF; i++) {
        s = (i == 2 ? s2 : (i == 3 ? s3 : s4))
        u1 = rand(); if (u1 < 1e-12) u1 = 1e-12; u2 = rand()
        $i = sprintf("%.12g", $i + s * sqrt(-2 * log(u1)) * cos(6.283185307179586 * u2)) }
      print }'
}

# --- 1. only amp/J is in the record -------------------------------------------
cat >ratio.yaml <<'EOF'
inertias: {a: {J: 0.1}}
elements: {}
loads:
  - {on: a, torque: {mean: 0.0, harmonics: [{freq: 4.0, amp: 5.0, phase: 0.0}]}}
sensors: {wa: {quantity: speed, of: a}}
simulation: {t_end: 1.0, dt_out: 2.0e-3, rtol: 1.0e-10, atol: 1.0e-12}
initial: {speed: 10.0}
EOF
"$dtsim" run ratio.yaml -o ratio_truth.csv 2>/dev/null
noise 5 0.05 <ratio_truth.csv >ratio_rec.csv
{
  p=""
  "$dtsim" fit ratio.yaml --data ratio_rec.csv --free loads.0.torque.harmonics.0.amp,a.J --set a.J=0.08 \
    --profile --json ratio.json -o ratio_fit.yaml >ratio.out 2>ratio.err
  rc=$?
  [ "$rc" -eq 0 ] || p+=" exit status $rc: $(head -c 300 ratio.err);"
  for k in 0 1; do
    d=$(jget ratio.json "j['parameters'][$k]['determination']['determined']")
    [ "$d" = "False" ] || p+=" parameter $k determined: $d;"
    iv=$(jget ratio.json "j['parameters'][$k]['determination']['interval']")
    [ "$iv" = "[None, None]" ] || p+=" parameter $k interval $iv (open on both sides expected);"
  done
  ok=$(jpy ratio.json "c = j['combinations'][0]; print(c['expr'], c['unit']); print(c['interval'][0] < 50 < c['interval'][1] and abs(c['value'] / 50 - 1) < 0.01 and c['confirmed_by_profile'])")
  [ "$(echo "$ok" | tail -1)" = "True" ] || p+=" combination: $ok;"
  [ "$(echo "$ok" | head -1)" = "loads.0.torque.harmonics.0.amp / a.J N.m/kg.m2" ] || p+=" named '$(echo "$ok" | head -1)';"
  grep -q "a.J = .*: not determined (any value from" ratio.out || p+=" text lacks 'not determined';"
  grep -q "determined combination: loads.0.torque.harmonics.0.amp / a.J = " ratio.out || p+=" text lacks the combination;"
  report fit_profile_ratio_only "$p"
}

# --- 2. a determined fit: closed intervals around the truth ------------------
cat >small.yaml <<'EOF'
inertias: {motor: {J: 0.02}, load: {J: 0.1}}
elements:
  sh:   {type: shaft, from: motor, to: load, k: 1.0e4, c: 3.0}
  drag: {type: damper, from: load, to: ground, c: 0.2}
loads:
  - {on: motor, torque: {mean: 10.0, harmonics: [{freq: 25.0, amp: 5.0, phase: 0.0}, {freq: 110.0, amp: 2.0, phase: 0.5}]}}
sensors:
  motor_speed: {quantity: speed, of: motor}
  sh_torque:   {quantity: torque, of: sh}
simulation: {t_end: 1.0, dt_out: 1.0e-3, rtol: 1.0e-9, atol: 1.0e-11}
initial: {speed: 20.0}
EOF
"$dtsim" run small.yaml --set sh.k=1.3e4 --set drag.c=0.5 -o small_truth.csv 2>/dev/null
noise 7 0.01 0.05 <small_truth.csv | awk -F, 'NR == 1 || $1 >= 0.2' >small_rec.csv
{
  p=""
  "$dtsim" fit small.yaml --data small_rec.csv --free sh.k,drag.c --profile --json small.json \
    -o small_fit.yaml >small.out 2>small.err
  rc=$?
  [ "$rc" -eq 0 ] || p+=" exit status $rc: $(head -c 300 small.err);"
  ok=$(jget small.json "all(q['determination']['determined'] and q['determination']['method'] == 'profile' and q['determination']['interval'][0] < t < q['determination']['interval'][1] for q, t in zip(j['parameters'], (1.3e4, 0.5)))")
  [ "$ok" = "True" ] || p+=" intervals $(jget small.json "[q['determination']['interval'] for q in j['parameters']]");"
  s=$(jget small.json "j['uncertainty']['scaled_by_chi2_per_dof']")
  [ "$s" = "False" ] || p+=" white noise scaled by chi2/(N-k): $s;"
  [ "$(jget small.json "len(j['combinations'])")" = "0" ] || p+=" combinations for determined parameters;"
  grep -q "sh.k = .*: 95 % \[" small.out || p+=" text lacks the interval;"
  report fit_profile_determined "$p"
}

# --- 3. real data with model error: EMPS --------------------------------------
emps="$src/../shared/reference/realdata/EMPS/DATA_EMPS.csv"
if [ -f "$emps" ]; then
  # speed by central differences of the measured position, force = gtau * vir
  awk -F, 'NR > 1 { t[n] = $1; q[n] = $2; f[n] = 35.15065188248547 * $4; n++ }
    END { print "time,vm,force"
      for (i = 0; i < n; i++) {
        a = i > 0 ? i - 1 : i; b = i < n - 1 ? i + 1 : i
        printf "%.10g,%.10g,%.10g\n", t[i], (q[b] - q[a]) / (t[b] - t[a]), f[i] } }' "$emps" | \
    awk -F, 'NR == 1 || $1 <= 8.0' >emps.csv
  cat >emps.yaml <<'EOF'
model: emps
inertias: {cart: {J: 95.1089}}
elements:
  viscous: {type: damper, from: cart, to: ground, c: 203.5034}
  coulomb: {type: friction, from: cart, to: ground, torque: 20.3935}
loads:
  - {on: cart, torque: {table: emps.csv, column: force}}
  - {on: cart, torque: 3.1648}
sensors: {vm: {quantity: speed, of: cart}}
simulation: {t_end: 8.0, dt_out: 1.0e-3, rtol: 1.0e-8, atol: 1.0e-10}
initial: {speed: 0.0}
EOF
  p=""
  "$dtsim" fit emps.yaml --data emps.csv --free coulomb.torque,viscous.c,loads.1.torque --json emps.json \
    -o emps_fit.yaml >emps.out 2>emps.err
  rc=$?
  [ "$rc" -eq 0 ] || p+=" exit status $rc: $(head -c 300 emps.err);"
  ok=$(jpy emps.json "u = j['uncertainty']; print(u['chi2_per_dof']); print(u['scaled_by_chi2_per_dof'] and u['chi2_per_dof'] > 1e4 and all(q['se'] > 100 * q['se_white'] and q['uncertainty_method'] == 'chi2/(N-k) and autocorrelation' for q in j['parameters']))")
  [ "$(echo "$ok" | tail -1)" = "True" ] || p+=" honest errors: $ok $(jget emps.json "[(q['se'], q['se_white'], q['uncertainty_method']) for q in j['parameters']]");"
  fc=$(jget emps.json "j['parameters'][0]['estimate']")
  awk -v f="$fc" 'BEGIN { exit !(f > 15 && f < 30) }' || p+=" Coulomb friction $fc N;"
  grep -q "standard errors: chi2/(N-k) = .* is above what the noise estimate allows" emps.out ||
    p+=" text lacks the scaling;"
  report fit_emps_model_error "$p"
else
  echo "SKIP fit_emps_model_error (no $emps)"
fi

# --- 4. diagnose: the verdict's profiles, plots and the augmented model's comment
cat >tiny.yaml <<'EOF'
model: tiny
inertias: {motor: {J: 0.02}, hub: {J: 0.005}, load: {J: 0.1}}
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
sed 's/G: linear}/G: exact, backlash: 1.0e-3, spacing_errors: {pattern: linear, alpha: 0.2}}/; s/rtol: 1.0e-7/rtol: 1.0e-9/' \
  tiny.yaml >tiny_truth.yaml
"$dtsim" run tiny_truth.yaml -o tiny_truth.csv 2>/dev/null
noise 11 0.014 0.016 0.075 <tiny_truth.csv | awk -F, 'NR == 1 || $1 >= 0.3' >tiny_rec.csv
{
  p=""
  mkdir -p diag
  "$dtsim" diagnose tiny.yaml --data tiny_rec.csv --json diag/d.json --report diag/report >diag.out 2>diag.err
  rc=$?
  [ "$rc" -eq 0 ] || p+=" exit status $rc: $(tail -c 300 diag.err);"
  for k in backlash alpha; do
    t=$([ $k = backlash ] && echo 1e-3 || echo 0.2)
    ok=$(jpy diag/d.json "d = j['hypotheses'][0]['determination']['$k']; print(d['interval']); print(d['method'] == 'profile' and d['determined'] and d['interval'][0] < $t < d['interval'][1] and 'dchi2_down' in d and 'dchi2_up' in d)")
    [ "$(echo "$ok" | tail -1)" = "True" ] || p+=" $k: $ok;"
    is_png diag/report/profile_$k.png || p+=" no profile_$k.png;"
  done
  for key in combinations refit; do
    jget diag/d.json "j['hypotheses'][0]['$key']" >/dev/null || p+=" no '$key';"
  done
  grep -q "determined by the record (95 % profile-likelihood intervals):" diag.out || p+=" summary does not lead with it;"
  grep -q "^# determined by the record" diag/tiny.diagnosed.yaml || p+=" augmented model without its comment;"
  "$dtsim" run diag/tiny.diagnosed.yaml -o aug.csv 2>aug.err || p+=" augmented model does not run: $(head -c 200 aug.err);"
  report diagnose_profiles "$p"
}

echo "cli_profile: $pass passed, $fail failed"
[ "$fail" -eq 0 ]
