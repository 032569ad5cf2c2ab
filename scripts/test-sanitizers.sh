#!/usr/bin/env bash
# The whole test suite again under AddressSanitizer (with LeakSanitizer) and
# UndefinedBehaviorSanitizer; any report aborts its test and fails the run.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
# Without MPI: Open MPI's own allocations at exit would be LeakSanitizer reports.
# -g1: line tables only, all a sanitizer report's stack trace needs, for less compile time than -g.
# Without the Python module: the ASan runtime cannot be loaded late, by python dlopening it.
cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -g1 -DNDEBUG" -DNFOC_BUILD_BENCHMARKS=OFF -DNFOC_BUILD_PYTHON=OFF -DNFOC_WITH_MPI=OFF -DNFOC_LEAN_START=OFF \
  -DCMAKE_CXX_FLAGS="-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all" \
  -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" >/dev/null
cmake --build build-asan -j"$(nproc)"
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  ctest --test-dir build-asan --output-on-failure -j"$(nproc)"
