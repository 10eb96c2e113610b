#!/usr/bin/env bash
# dtsim CLI: `dtsim compare` on examples/gearbox.yaml (table, verdicts, JSON
# keys, plots), a sampled spline (exact skipped), and bad input: unknown or
# empty --splines, a model without splines, a steady window after t_end,
# unknown options, an unwritable --json (exit 4, no partial file).
#
# usage: bash tests/cli_compare.sh DTSIM SOURCE_ROOT
. "$(dirname "${BASH_SOURCE[0]}")/lib_cli.sh"
model=$src/examples/gearbox.yaml


# expect NAME STATUS PATTERN ARGS...: exit status and a message on stderr
expect() {
  local name=$1 want=$2 pat=$3 p=""
  shift 3
  "$dtsim" compare "$@" >"$name.out" 2>"$name.err"
  local rc=$?
  [ "$rc" -eq "$want" ] || p+=" exit status $rc (expected $want);"
  grep -qF -- "$pat" "$name.err" || p+=" stderr lacks '$pat': $(head -c 300 "$name.err");"
  report "$name" "$p"
}

cat >nospline.yaml <<'EOF'
inertias:
  a: {J: 0.01}
  b: {J: 0.02}
elements:
  s: {type: shaft, from: a, to: b, k: 1.0e4}
loads:
  - {on: a, torque: 1.0}
simulation: {t_end: 0.1, dt_out: 1.0e-3}
EOF

cat >sample.yaml <<'EOF'
inertias:
  a: {J: 0.01}
  b: {J: 0.02}
  c: {J: 0.05}
elements:
  sh: {type: shaft, from: a, to: b, k: 1.0e4, c: 0.1}
  drag: {type: damper, from: c, to: ground, c: 0.2}
  sp: {type: spline, from: b, to: c, teeth: 12, k_tooth: 1.0e5, c: 0.5, backlash: 1.0e-4,
       G: approximate, spacing_errors: {sample: [0.0, 3.0e-5, 6.0e-5, 1.0e-4]}}
loads:
  - {on: a, torque: {mean: 2.0, harmonics: [{freq: 30.0, amp: 1.0, phase: 0.0}]}}
sensors:
  tq: {quantity: torque, of: sh}
simulation: {t_end: 0.2, dt_out: 5.0e-4}
EOF

# --- 1. the example model: table, verdicts, JSON, plots -------------------------------
{
  p=""
  "$dtsim" compare "$model" --t-end 0.4 --json cmp.json --plot plots >cmp.out 2>cmp.err
  rc=$?
  [ "$rc" -eq 0 ] || p+=" exit status $rc: $(head -c 300 cmp.err);"
  grep -q "^spline sp1: 24 teeth" cmp.out || p+=" no spline header;"
  grep -q "^mode 1 \[Hz\]" cmp.out || p+=" no mode rows;"
  grep -q "^shaft_torque peak \[N.m\]" cmp.out || p+=" no sensor rows;"
  grep -q "^sp1 partial contact \[%\]" cmp.out || p+=" no contact rows;"
  grep -q "steady state t >= 0.2 s" cmp.out || p+=" steady window not t_end/2;"
  for a in rigid linear approximate; do
    grep -Eq "^verdict: sp1: $a .*\(against exact.*\): ($a is adequate here|model it compliant|model its clearance|use G: exact)" cmp.out ||
      p+=" no verdict line for $a;"
  done
  if [ -f cmp.json ]; then
    $py - cmp.json <<'EOF' >json.err 2>&1 || p+=" JSON: $(head -c 400 json.err);"
import json, sys
j = json.load(open(sys.argv[1]))
for k in ("model", "t_end", "steady_from", "rule", "sensors", "splines"):
    assert k in j, "missing key " + k
assert abs(j["steady_from"] - 0.2) < 1e-12
assert set(j["rule"]) == {"shift_pct", "torque_pct", "band_hz"}, j["rule"]
assert [s["name"] for s in j["sensors"]] == ["motor_speed", "load_speed", "shaft_torque", "sp1_contact"]
s = j["splines"][0]
for k in ("name", "teeth", "G_in_file", "reference", "variants", "verdicts", "summary"):
    assert k in s, "missing spline key " + k
assert s["name"] == "sp1" and s["teeth"] == 24 and s["reference"] == "exact"
assert [v["G"] for v in s["variants"]] == ["rigid", "linear", "approximate", "exact"]
for v in s["variants"]:
    assert v["status"] == "ok", v
    for k in ("modes", "sensors", "spline", "simulation"):
        assert k in v, "missing variant key " + k
    sp = v["spline"]
    for k in ("torque", "teeth_min", "teeth_max", "partial_share", "separation_share", "full_share"):
        assert k in sp, "missing spline stat " + k
    assert abs(sp["partial_share"] + sp["separation_share"] + sp["full_share"] - 1) < 1e-12
    for k in ("rms", "peak", "p2p", "mean", "min", "max"):
        assert k in v["sensors"]["shaft_torque"], "missing sensor stat " + k
    assert len(v["modes"]["freq_hz"]) == len(v["modes"]["govern"])
rig = s["variants"][0]
assert rig["spline"]["teeth_min"] == 24 and rig["spline"]["full_share"] == 1
assert len(rig["modes"]["freq_hz"]) == len(s["variants"][3]["modes"]["freq_hz"]) - 1
assert [d["G"] for d in s["verdicts"]] == ["rigid", "linear", "approximate"]
for d in s["verdicts"]:
    for k in ("against", "mode", "shift_pct", "torque", "torque_pct", "compliant", "text"):
        assert k in d, "missing verdict key " + k
EOF
  else
    p+=" no cmp.json;"
  fi
  for f in sp1_time_shaft_torque.png sp1_spectrum_shaft_torque.png sp1_time_sp1.torque.png; do
    [ -s "plots/$f" ] || p+=" no plots/$f;"
  done
  [ -z "$(leftovers 'cmp.json.tmp*')" ] || p+=" temp files left;"
  report compare_gearbox "$p"
}

# --- 2. a sampled spline cannot be exact -------------------------------------------------
{
  p=""
  "$dtsim" compare sample.yaml --splines rigid,approximate,exact --quiet >sample.out 2>sample.err
  rc=$?
  [ "$rc" -eq 0 ] || p+=" exit status $rc: $(head -c 300 sample.err);"
  grep -q "^exact skipped: .*sample" sample.out || p+=" exact not skipped with a reason;"
  grep -q "reference: approximate" sample.out || p+=" reference is not approximate;"
  grep -q "^verdict: sp: rigid .*(against approximate" sample.out || p+=" no rigid verdict;"
  report compare_sample_skips_exact "$p"
}

# --- 3. bad input ---------------------------------------------------------------------------
expect bad_splines 2 "unknown assumption 'rigdi'" "$model" --splines rigdi,exact
expect empty_splines 2 "--splines" "$model" --splines ""
expect no_spline 2 "no spline joint" nospline.yaml
expect steady_after_end 2 "steady window starts at 0.5 s" "$model" --t-end 0.5 --steady-from 0.5
expect unknown_option 2 "unknown option '--bogus'" "$model" --bogus
expect missing_model 2 "missing MODEL.yaml"
expect bad_set 2 "sp1" "$model" --set sp1.kk=3
expect negative_tol 2 "--shift-tol must be > 0" "$model" --shift-tol -1

# --- 4. unwritable --json: exit 4, no partial file -------------------------------------
{
  p=""
  "$dtsim" compare "$model" --t-end 0.05 --splines rigid,exact --quiet \
    --json "$work/no_such_dir/out.json" >nowrite.out 2>nowrite.err
  rc=$?
  [ "$rc" -eq 4 ] || p+=" exit status $rc (expected 4);"
  grep -qF "no_such_dir/out.json" nowrite.err || p+=" stderr does not name the file;"
  [ ! -e "$work/no_such_dir" ] || p+=" something was written;"
  report compare_unwritable_json "$p"
}

# --- 5. a simulation that fails: exit 3, the report still written -----------------------
cat >fail.yaml <<'EOF2'
inertias:
  a: {J: 1.0e-10}
  b: {J: 1.0}
  c: {J: 1.0}
elements:
  s1: {type: shaft, from: a, to: b, k: 100.0, c: 0.1}
  sp: {type: spline, from: b, to: c, teeth: 4, k_tooth: 100.0, backlash: 1.0e-3}
loads:
  - {on: a, torque: {step: {t0: 0.05, height: 1.0e300}}}
simulation: {t_end: 0.1, dt_out: 0.001}
EOF2
{
  p=""
  "$dtsim" compare fail.yaml --splines rigid,exact --quiet --json fail.json >fail.out 2>fail.err
  rc=$?
  [ "$rc" -eq 3 ] || p+=" exit status $rc (expected 3);"
  grep -q "simulations failed" fail.err || p+=" stderr does not say that simulations failed;"
  grep -q "^exact failed: .*solver failure at t = 0.05" fail.out || p+=" the table lacks the failure;"
  $py -c 'import json; j=json.load(open("fail.json")); assert [v["status"] for v in j["splines"][0]["variants"]] == ["failed", "failed"]' \
    2>>fail.err || p+=" fail.json: statuses wrong;"
  report compare_solver_failure "$p"
}

# --- 6. --plot onto a regular file: exit 4 ----------------------------------------------
{
  p=""
  : >not_a_dir
  "$dtsim" compare sample.yaml --splines approximate --quiet --plot not_a_dir >pl.out 2>pl.err
  rc=$?
  [ "$rc" -eq 4 ] || p+=" exit status $rc (expected 4);"
  grep -qF "not a directory" pl.err || p+=" stderr: $(head -c 200 pl.err);"
  report compare_plot_not_dir "$p"
}

echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
