#!/usr/bin/env bash
# dtsim check: exit statuses 0 / 1 / 2 / 3 / 4, the JUnit XML validated with
# a real XML parser (xmllint, libxml2) against the schema's required
# structure (tests/check/junit.xsd) and read back with Python's XML parser,
# the JSON report, a bad check reported at file:line:column before anything
# simulates, -j not changing results.
source "$(dirname "$0")/lib_cli.sh"
ci="$src/examples/ci/models"
xsd="$src/tests/check/junit.xsd"

# the shipped models: one passes, one has a failing check
"$dtsim" check "$ci/gearbox.yaml" -j 2 --junit ok.xml --json ok.json >ok.txt 2>ok.err
st=$?
p=""
[ $st -eq 0 ] || p="$p exit $st (want 0)"
grep -q "11 checks: 11 passed, 0 failed, 0 errors" ok.txt || p="$p summary line"
xmllint --noout --schema "$xsd" ok.xml 2>xsd.err || p="$p schema: $(cat xsd.err)"
report "check: examples/ci/models/gearbox.yaml passes, JUnit valid" "$p"

"$dtsim" check "$ci/gearbox_resonance.yaml" -j 2 --junit bad.xml --json bad.json >bad.txt 2>bad.err
st=$?
p=""
[ $st -eq 1 ] || p="$p exit $st (want 1)"
grep -q "^FAIL no_resonance \[nominal\]" bad.txt || p="$p no FAIL line"
xmllint --noout --schema "$xsd" bad.xml 2>xsd.err || p="$p schema: $(cat xsd.err)"
p="$p$($py - bad.xml ok.xml <<'PY'
import sys, xml.etree.ElementTree as ET
out = []
for path, nfail in ((sys.argv[1], 1), (sys.argv[2], 0)):
    root = ET.parse(path).getroot()
    if root.tag != 'testsuites': out.append('root ' + root.tag)
    suites = root.findall('testsuite')
    if len(suites) != 1: out.append('suites %d' % len(suites)); continue
    s = suites[0]
    cases = s.findall('testcase')
    if int(s.get('tests')) != len(cases): out.append('tests attribute')
    fails = [c for c in cases if c.find('failure') is not None]
    if len(fails) != nfail or int(s.get('failures')) != nfail: out.append('%s: %d failures' % (path, len(fails)))
    for c in cases:
        if not c.get('name') or not c.get('classname') or float(c.get('time')) < 0: out.append('testcase attributes')
    for c in fails:
        m = c.find('failure').get('message')
        if c.get('name') != 'no_resonance [nominal]': out.append('failed case ' + c.get('name'))
        for w in ('mode margin = 0', 'limit >= 0.1', 'margin -100 %', 'order 20', '1405 rpm'):
            if w not in m: out.append('message lacks ' + w)
print(' '.join(out), end='')
PY
)"
p="$p$($py - bad.json <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
s = d['summary']
out = []
if (s['checks'], s['pass'], s['fail'], s['error']) != (4, 3, 1, 0): out.append('summary %s' % s)
r = [x for x in d['results'] if x['check'] == 'no_resonance'][0]
if r['status'] != 'fail' or r['value'] != 0 or r['limit'] != 0.1 or r['sense'] != 'above': out.append('result %s' % r)
print(' '.join(out), end='')
PY
)"
report "check: one failing check exits 1; JUnit failure with value, limit, margin; JSON" "$p"

# -j does not change the results
"$dtsim" check "$ci/gearbox_resonance.yaml" -j 1 >j1.txt 2>/dev/null
cmp -s j1.txt bad.txt && report "check: -j 1 and -j 2 print the same table" "" || report "check: -j 1 = -j 2" " differ"

# a check naming an unknown signal: file:line:column, before simulating
# (t_end 300 s would take minutes), nothing written
cat >c_bad.yaml <<'YAML'
checks:
  peak:
    signal: shaft_torqe
    below: 100
YAML
start=$(date +%s)
timeout 60 "$dtsim" check "$src/examples/gearbox.yaml" --checks c_bad.yaml --set simulation.t_end=300 --junit j.xml >o.txt 2>e.txt
st=$?
p=""
[ $st -eq 2 ] || p="$p exit $st (want 2)"
grep -q "^c_bad.yaml:3:13: check 'peak': unknown signal 'shaft_torqe' (did you mean 'shaft_torque'?)" e.txt || p="$p message: $(cat e.txt)"
[ $(($(date +%s) - start)) -lt 20 ] || p="$p took too long (simulated?)"
[ -e j.xml ] && p="$p wrote j.xml"
[ -s o.txt ] && p="$p stdout not empty"
report "check: unknown signal is file:line:column, exit 2, before any simulation" "$p"

cat >c_elem.yaml <<'YAML'
checks:
  rattle: {mesh: sp1, max_separation_fraction: 0.1}
YAML
"$dtsim" check "$src/examples/gearbox.yaml" --checks c_elem.yaml >/dev/null 2>e.txt
st=$?
grep -q "^c_elem.yaml:2:18: check 'rattle': 'sp1' is a spline, not a gear mesh" e.txt && [ $st -eq 2 ] &&
  report "check: element of the wrong kind, exit 2" "" || report "check: element of the wrong kind" " exit $st: $(cat e.txt)"

"$dtsim" check "$src/examples/gearbox.yaml" >/dev/null 2>e.txt
st=$?
grep -q "no 'checks:' section" e.txt && [ $st -eq 2 ] && report "check: a model without checks, exit 2" "" ||
  report "check: a model without checks" " exit $st: $(cat e.txt)"

# a solver failure: that check is an error (exit 3), the other case still runs
cat >c_fail.yaml <<'YAML'
load_cases:
  calm: {loads.0.torque.step.height: 1.0}
checks:
  tq: {signal: tq, stat: abs_max, below: 1000, load_case: [nominal, calm]}
YAML
"$dtsim" check "$src/tests/cli/solver_fail.yaml" --checks c_fail.yaml --junit f.xml >f.txt 2>/dev/null
st=$?
p=""
[ $st -eq 3 ] || p="$p exit $st (want 3)"
grep -Eq "^tq +nominal .* ERROR$" f.txt || p="$p no ERROR row"
grep -Eq "^tq +calm .* pass$" f.txt || p="$p calm did not pass"
grep -q "^ERROR tq \[nominal\]: simulation of load case 'nominal' failed" f.txt || p="$p no error message"
xmllint --noout --schema "$xsd" f.xml 2>/dev/null || p="$p schema"
[ "$(xmllint --xpath 'count(//testcase/error)' f.xml 2>/dev/null)" = "1" ] || p="$p no <error>"
report "check: solver failure exits 3, the other load case runs" "$p"

# an output that cannot be written: exit 4 before simulating
"$dtsim" check "$ci/gearbox.yaml" --junit /nonexistent/dir/r.xml >o.txt 2>e.txt
st=$?
[ $st -eq 4 ] && [ ! -s o.txt ] && grep -q "cannot write" e.txt && report "check: unwritable --junit exits 4 first" "" ||
  report "check: unwritable --junit" " exit $st"

echo "$pass passed, $fail failed"
[ $fail -eq 0 ]
