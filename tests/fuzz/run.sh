#!/usr/bin/env bash
# Run every libFuzzer harness for a bounded time (issue 14 "Keep it found").
#   bash tests/fuzz/run.sh BUILD_FUZZ_DIR [SECONDS_PER_HARNESS]   (default 45)
# Each harness starts from its seed corpus (tests/fuzz/corpus/NAME, copied:
# the repository is not written) with its dictionary, in an empty working
# directory, under ASan/UBSan with the LSan suppressions of tests/lsan.supp.
# Exit status 1 on any finding (crash, sanitizer report, leak, timeout or
# out-of-memory); the input that caused it is kept in BUILD_FUZZ_DIR/findings
# and should become a regression test.
set -uo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
build="$(cd "$1" && pwd)"
secs=${2:-45}
mkdir -p "$build/findings"
export ASAN_OPTIONS=detect_leaks=1:allocator_may_return_null=1
export LSAN_OPTIONS=suppressions="$root/tests/lsan.supp"
export UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1
bad=0
for h in loader:model:model sets:sets:model table:table:table recording:recording:table; do
  IFS=: read -r name corpus dict <<<"$h"
  work=$(mktemp -d)
  cp -r "$here/corpus/$corpus" "$work/corpus"
  mkdir "$work/run"
  (cd "$work/run" && "$build/tests/fuzz/fuzz_$name" -max_total_time="$secs" -timeout=10 -rss_limit_mb=2048 \
     -max_len=65536 -dict="$here/$dict.dict" -artifact_prefix="$build/findings/${name}-" \
     -print_final_stats=1 "$work/corpus" >"$work/log" 2>&1)
  rc=$?
  runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$work/log" | grep -o '[0-9]*$')
  cov=$(grep -o 'cov: [0-9]*' "$work/log" | tail -1)
  edges=$(grep -o 'cov: [0-9]*' "$work/log" | tail -1 | grep -o '[0-9]*$')
  if [ "$rc" -eq 0 ] && [ "${edges:-0}" -lt 50 ]; then
    # a harness that reaches a handful of edges runs uninstrumented library code
    echo "FAIL fuzz_$name: only ${edges:-0} edges covered (is the library built with -fsanitize=fuzzer-no-link?)"
    bad=1
  elif [ "$rc" -ne 0 ]; then
    echo "FAIL fuzz_$name: exit $rc"
    grep -m 20 -E "ERROR|SUMMARY|Test unit written|#0 |#1 |#2 " "$work/log"
    bad=1
  else
    echo "PASS fuzz_$name: ${runs:-?} inputs in ${secs} s, ${cov:-cov: ?} edges"
  fi
  rm -rf "$work"
done
exit $bad
