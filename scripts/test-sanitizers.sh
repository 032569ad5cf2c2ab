#!/usr/bin/env bash
# The whole test suite again under AddressSanitizer (with LeakSanitizer) and
# UndefinedBehaviorSanitizer, in the sanitized clang tree that scripts/fuzz.sh's targets share
# (scripts/sanitizer-build.sh); any report aborts its test and fails the run.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/sanitizer-build.sh
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  ctest --test-dir build-asan --output-on-failure -j"$(nproc)"
