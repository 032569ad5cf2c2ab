#!/usr/bin/env bash
# Fuzzing (issue 5 item 2): the libFuzzer targets in fuzz/, built in the sanitized clang tree
# (AddressSanitizer, UndefinedBehaviorSanitizer) that scripts/test-sanitizers.sh's suite shares
# (scripts/sanitizer-build.sh: built there already, built here only if not), each run for a
# bounded time from its committed seed corpus. Any crash, hang (an input slower than
# FUZZ_TIMEOUT), leak, sanitizer report or violated contract (fuzz/check.hpp) fails the run and
# leaves the input in build-asan/fuzz-artifacts/.
#   FUZZ_SECONDS  time per target, default 60
#   FUZZ_TIMEOUT  seconds one input may take, default 10
#   FUZZ_TARGETS  which targets, default all three
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${FUZZ_SECONDS:-60}
timeout=${FUZZ_TIMEOUT:-10}
targets=(${FUZZ_TARGETS:-fuzz_config fuzz_care_json fuzz_care_solver})

scripts/sanitizer-build.sh "${targets[@]}"

mkdir -p build-asan/fuzz-artifacts
status=0
for t in "${targets[@]}"; do
  # New inputs go to a scratch corpus: the committed seeds stay as they are.
  scratch=$(mktemp -d)
  echo "== $t: ${seconds} s, at most ${timeout} s per input"
  if ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
    "build-asan/fuzz/$t" -max_total_time="$seconds" -timeout="$timeout" -rss_limit_mb=2048 \
      -print_final_stats=1 -artifact_prefix="build-asan/fuzz-artifacts/$t-" "$scratch" "fuzz/corpus/$t" \
      >"build-asan/fuzz/$t.log" 2>&1; then
    grep -E '^stat::(number_of_executed_units|average_exec_per_sec|new_units_added)' "build-asan/fuzz/$t.log"
  else
    echo "$t FAILED (log: build-asan/fuzz/$t.log):"
    grep -E -A12 '^==[0-9]+==|runtime error|contract violated|^SUMMARY' "build-asan/fuzz/$t.log" | head -40
    status=1
  fi
  rm -rf "$scratch"
done
exit $status
