#!/usr/bin/env bash
# dtsim study: -j 1 and -j 2 give byte-identical files; a study killed with
# kill -9 half-way and resumed equals an uninterrupted one, and so does one
# stopped by SIGINT (exit 130); failed samples are rows with their error;
# bad input is file:line:column with exit 2; the progress bar shows on a
# terminal only; plots.  (MPI against threads: tests/mpi_study.sh, .ci/test.)
source "$(dirname "$0")/lib_cli.sh"
gb="$src/examples/gearbox.yaml"

cat >s.yaml <<'YAML'
samples: 10
seed: 11
sampling: latin_hypercube
set: {simulation.t_end: 0.15}
parameters:
  input_shaft.k: {dist: normal, mean: 1.5e4, sd: 750}
  m1.k: {dist: uniform, lo: 1.8e8, hi: 2.2e8}
spacing_errors:
  sp1: {pattern: uniform, tol: 4.0e-5}
metrics:
  peak: {signal: shaft_torque, stat: abs_max, window: [0.05, 0.15], below: 150}
YAML

"$dtsim" study "$gb" s.yaml -j 1 -o j1.csv --json j1.json >j1.txt 2>j1.err
st1=$?
"$dtsim" study "$gb" s.yaml -j 2 -o j2.csv --json j2.json --plot plots >j2.txt 2>j2.err
st2=$?
p=""
[ $st1 -eq 0 ] && [ $st2 -eq 0 ] || p="$p exit $st1/$st2"
[ "$(rows j1.csv)" -eq 11 ] || p="$p rows $(rows j1.csv)" # the '# dtsim study' line, the header, 10 rows
cmp -s j1.csv j2.csv || p="$p results differ"
cmp -s j1.json j2.json || p="$p summaries differ"
cmp -s j1.txt j2.txt || p="$p tables differ"
head -2 j1.csv | tail -1 | grep -q "^sample,status,error,input_shaft.k,m1.k,sp1.spacing_errors.values.0," || p="$p header"
[ "$(cut -d, -f1 j1.csv | tail -n +3 | tr '\n' ' ')" = "0 1 2 3 4 5 6 7 8 9 " ] || p="$p not sorted"
for f in hist_peak_nominal_.png scatter_peak_nominal___m1_k.png scatter_peak_nominal___sp1_spacing_errors.png \
  tornado_peak_nominal_.png; do
  is_png "plots/$f" || p="$p no plots/$f"
done
grep -q "ETA" j1.err && p="$p progress bar without a terminal"
report "study: -j 1 and -j 2 give the same files; plots" "$p"

# every sample stores its 24 spacing errors, the smallest 0 (relative to the first tooth)
p=$($py - j1.csv <<'PY'
import csv, sys
rows = list(csv.reader(open(sys.argv[1])))[1:]
h, out = rows[0], []
cols = [i for i, c in enumerate(h) if c.startswith('sp1.spacing_errors.values.')]
if len(cols) != 24: out.append('%d tooth columns' % len(cols))
pats = set()
for r in rows[1:]:
    b = [float(r[i]) for i in cols]
    if min(b) != 0 or max(b) > 8e-5: out.append('pattern range %g..%g' % (min(b), max(b)))
    pats.add(tuple(b))
if len(pats) != 10: out.append('patterns not redrawn')
print(' '.join(out), end='')
PY
)
report "study: a spacing-error pattern per sample, stored with it" "$p"

# kill -9 half-way, then --resume: equal to the uninterrupted run
"$dtsim" study "$gb" s.yaml -j 1 -o k.csv >/dev/null 2>&1 &
pid=$!
for _ in $(seq 600); do
  [ -f k.csv ] && [ "$(rows k.csv)" -ge 5 ] && break
  sleep 0.1
done
kill -9 $pid 2>/dev/null
wait $pid 2>/dev/null
n=$(rows k.csv)
"$dtsim" study "$gb" s.yaml -j 2 -o k.csv --resume >k.txt 2>k.err
st=$?
p=""
[ "$n" -ge 5 ] && [ "$n" -lt 11 ] || p="$p killed with $n lines"
[ $st -eq 0 ] || p="$p resume exit $st: $(cat k.err)"
cmp -s k.csv j1.csv || p="$p resumed file differs"
cmp -s k.txt j1.txt || p="$p summary differs"
# only the missing samples ran
grep -q "10 samples (0 failed; $((n - 1)) from the file, $((11 - n)) run)" k.err || p="$p reran: $(cat k.err)"
# any sample alone: the same row
"$dtsim" study "$gb" s.yaml --sample 6 >one.csv 2>/dev/null || p="$p --sample failed"
[ "$(tail -1 one.csv)" = "$(grep '^6,' j1.csv)" ] || p="$p --sample 6 row differs"
report "study: kill -9 half-way and --resume equals an uninterrupted run ($((n - 1)) of 10 kept)" "$p"

# SIGINT: the running sample finishes, exit 130, --resume runs the rest
"$dtsim" study "$gb" s.yaml -j 1 -o i.csv >/dev/null 2>i.err &
pid=$!
for _ in $(seq 600); do
  [ -f i.csv ] && [ "$(rows i.csv)" -ge 3 ] && break
  sleep 0.1
done
kill -INT $pid
wait $pid
st=$?
p=""
[ $st -eq 130 ] || p="$p exit $st (want 130)"
grep -q "interrupted: .* --resume runs the rest" i.err || p="$p message: $(cat i.err)"
"$dtsim" study "$gb" s.yaml -o i.csv --resume >/dev/null 2>&1 || p="$p resume failed"
cmp -s i.csv j1.csv || p="$p resumed file differs"
report "study: SIGINT exits 130, --resume completes the same file" "$p"

# --resume on the results of another study
sed 's/seed: 11/seed: 12/' s.yaml >s12.yaml
"$dtsim" study "$gb" s12.yaml -o j1.csv --resume >/dev/null 2>e.txt
st=$?
grep -q "not of this study" e.txt && [ $st -eq 2 ] && cmp -s j1.csv k.csv &&
  report "study: --resume refuses another study's file, leaves it" "" || report "study: --resume of another study" " exit $st: $(cat e.txt)"

# failed samples: rows with their error, the study goes on
cat >f.yaml <<'YAML'
samples: 8
parameters:
  motor.J: {dist: list, values: [0.01, -0.01]}
metrics:
  w: {signal: motor_speed, stat: max}
YAML
"$dtsim" study "$src/examples/embed/embed.yaml" f.yaml -o f.csv --json f.json >/dev/null 2>f.err
st=$?
p=""
[ $st -eq 0 ] || p="$p exit $st"
nf=$(grep -c ",failed,\"" f.csv)
no=$(grep -c ",ok,\"\"," f.csv)
[ "$nf" -gt 0 ] && [ $((nf + no)) -eq 8 ] || p="$p $nf failed + $no ok"
grep -q "'J' must be > 0" f.csv || p="$p no error text"
$py -c "import json,sys; d=json.load(open('f.json')); sys.exit(0 if d['failed']==$nf and d['ok']==$no else 1)" || p="$p JSON counts"
report "study: failed samples are recorded with their error" "$p"
# a failed sample re-run alone: its row (the same error), exit 3; an ok one exits 0
i=$(grep -m1 ",failed,\"" f.csv | cut -d, -f1)
j=$(grep -m1 ",ok,\"\"," f.csv | cut -d, -f1)
"$dtsim" study "$src/examples/embed/embed.yaml" f.yaml --sample "$i" >one.csv 2>/dev/null
st=$?
"$dtsim" study "$src/examples/embed/embed.yaml" f.yaml --sample "$j" >/dev/null 2>&1
st2=$?
[ $st -eq 3 ] && [ $st2 -eq 0 ] && [ "$(tail -1 one.csv)" = "$(grep "^$i," f.csv)" ] &&
  report "study: --sample of a failed sample prints its row and exits 3" "" ||
  report "study: --sample of a failed sample" " exit $st/$st2: $(tail -1 one.csv)"

# bad input: file:line:column, exit 2, nothing written
cat >b.yaml <<'YAML'
samples: 4
parameters:
  motor.JJ: {dist: uniform, lo: 0.01, hi: 0.02}
metrics:
  w: {signal: motor_speed, stat: max}
YAML
"$dtsim" study "$src/examples/embed/embed.yaml" b.yaml -o b.csv >/dev/null 2>e.txt
st=$?
p=""
[ $st -eq 2 ] || p="$p exit $st"
grep -q "^b.yaml:3:3: parameter 'motor.JJ'" e.txt || p="$p message: $(cat e.txt)"
[ -e b.csv ] && p="$p wrote b.csv"
report "study: unknown parameter path is file:line:column, exit 2" "$p"
"$dtsim" study "$src/examples/embed/embed.yaml" >/dev/null 2>e.txt
[ $? -eq 2 ] && grep -q "missing MODEL.yaml STUDY.yaml" e.txt && report "study: one argument is a usage error" "" ||
  report "study: one argument" " $(cat e.txt)"

# outputs that cannot be written: exit 4 before any sample runs, no results file
p=""
touch plotfile
for o in "-o /nonexistent/dir/r.csv" "--json /nonexistent/dir/r.json" "--plot /nonexistent/dir/plots" "--plot plotfile"; do
  rm -f u.csv
  # shellcheck disable=SC2086
  "$dtsim" study "$src/examples/embed/embed.yaml" f.yaml -o u.csv $o >u.txt 2>e.txt
  st=$?
  o2=${o#* }
  o2=${o2%/dir/*}
  [ $st -eq 4 ] || p="$p $o: exit $st"
  grep -q "^dtsim study: cannot .*'$o2" e.txt || p="$p $o: message $(cat e.txt)"
  [ -s u.txt ] && p="$p $o: stdout not empty"
  case "$o" in -o*) ;; *) [ -e u.csv ] && p="$p $o: ran the study" ;; esac
done
report "study: an unwritable -o, --json or --plot exits 4 before any sample runs" "$p"
"$dtsim" study "$gb" s.yaml --sample 10 >/dev/null 2>e.txt
st=$?
[ $st -eq 2 ] && grep -q "^dtsim study: --sample 10: the study has samples 0 to 9" e.txt &&
  report "study: --sample past the last sample, exit 2" "" || report "study: --sample past the end" " exit $st: $(cat e.txt)"

# the progress bar: on a terminal (stderr a pty) with rate and ETA
$py - "$dtsim" "$src/examples/embed/embed.yaml" f.yaml <<'PY' >pty.txt 2>&1
import os, pty, subprocess, sys
m, s = pty.openpty()
p = subprocess.run([sys.argv[1], 'study', sys.argv[2], sys.argv[3], '-o', 'pty.csv'], stdout=subprocess.DEVNULL, stderr=s)
os.close(s)
out = b''
while True:
    try:
        d = os.read(m, 4096)
    except OSError:
        break
    if not d: break
    out += d
sys.stdout.write(out.decode(errors='replace'))
sys.exit(p.returncode)
PY
grep -q "samples/s  ETA" pty.txt && grep -q "8/8" pty.txt && report "study: progress bar with rate and ETA on a terminal" "" ||
  report "study: progress bar on a terminal" " $(head -c 300 pty.txt)"

echo "$pass passed, $fail failed"
[ $fail -eq 0 ]
