#!/usr/bin/env bash
# Fuzzing (issue 5 item 2): the libFuzzer targets in fuzz/ built with clang under AddressSanitizer
# and UndefinedBehaviorSanitizer into build-fuzz, each run for a bounded time from its committed
# seed corpus. Any crash, hang (an input slower than FUZZ_TIMEOUT), leak, sanitizer report or
# violated contract (fuzz/check.hpp) fails the run and leaves the input in build-fuzz/artifacts/.
#   FUZZ_SECONDS  time per target, default 60
#   FUZZ_TIMEOUT  seconds one input may take, default 10
#   FUZZ_TARGETS  which targets, default all three
set -euo pipefail
cd "$(dirname "$0")/.."
# clang, and libFuzzer with the sanitizer runtimes (libclang-rt-14-dev), are needed here only.
scripts/install-deps.sh clang libclang-rt-14-dev

seconds=${FUZZ_SECONDS:-60}
timeout=${FUZZ_TIMEOUT:-10}
targets=(${FUZZ_TARGETS:-fuzz_config fuzz_care_json fuzz_care_solver})

# Line tables only: enough for a report's stack trace, for less compile time than -g.
# -O1 without NDEBUG: Eigen's bounds and size assertions stay on, so an out-of-range access the
# sanitizers cannot see (inside a live allocation) still aborts.
cmake -S fuzz -B build-fuzz -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -gline-tables-only" -DNFOC_WITH_MPI=OFF -DNFOC_LEAN_START=OFF \
  -DCMAKE_CXX_FLAGS="-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer" \
  -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" >/dev/null
cmake --build build-fuzz -j"$(nproc)"

mkdir -p build-fuzz/artifacts
status=0
for t in "${targets[@]}"; do
  # New inputs go to a scratch corpus: the committed seeds stay as they are.
  scratch=$(mktemp -d)
  echo "== $t: ${seconds} s, at most ${timeout} s per input"
  if ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
    "build-fuzz/$t" -max_total_time="$seconds" -timeout="$timeout" -rss_limit_mb=2048 \
      -print_final_stats=1 -artifact_prefix="build-fuzz/artifacts/$t-" "$scratch" "fuzz/corpus/$t" \
      >"build-fuzz/$t.log" 2>&1; then
    grep -E '^stat::(number_of_executed_units|average_exec_per_sec|new_units_added)' "build-fuzz/$t.log"
  else
    echo "$t FAILED (log: build-fuzz/$t.log):"
    grep -E -A12 '^==[0-9]+==|runtime error|contract violated|^SUMMARY' "build-fuzz/$t.log" | head -40
    status=1
  fi
  rm -rf "$scratch"
done
exit $status
