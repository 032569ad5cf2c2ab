#!/usr/bin/env bash
# The one sanitized build, build-asan: clang with AddressSanitizer (and LeakSanitizer),
# UndefinedBehaviorSanitizer and libFuzzer's coverage (fuzzer-no-link), so that the test suite
# under the sanitizers (scripts/test-sanitizers.sh) and the fuzz targets (scripts/fuzz.sh) share
# one compile of the library. Arguments are the targets to build (default: all).
#
# Without NDEBUG: Eigen's bounds and size assertions stay on, so an out-of-range access the
# sanitizers cannot see (inside a live allocation) still aborts. -O2, not -O1: Eigen leans on
# inlining, and the suite is the stage's larger cost (BENCHMARKS.md section 7).
# -gline-tables-only is all a report's stack trace needs. Without MPI: Open MPI's own
# allocations at exit would be LeakSanitizer reports. Without the Python module: the ASan
# runtime cannot be loaded late, by python dlopening it.
set -euo pipefail
cd "$(dirname "$0")/.."
# clang, and libFuzzer with the sanitizer runtimes (libclang-rt-14-dev), are needed here only.
scripts/install-deps.sh clang libclang-rt-14-dev
cmake -S . -B build-asan -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -gline-tables-only" \
  -DNFOC_BUILD_BENCHMARKS=OFF -DNFOC_BUILD_PYTHON=OFF -DNFOC_WITH_MPI=OFF -DNFOC_LEAN_START=OFF \
  -DNFOC_BUILD_FUZZERS=ON \
  -DCMAKE_CXX_FLAGS="-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer" \
  -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" >/dev/null
if [ $# -gt 0 ]; then
  cmake --build build-asan -j"$(nproc)" --target "$@"
else
  cmake --build build-asan -j"$(nproc)"
fi
