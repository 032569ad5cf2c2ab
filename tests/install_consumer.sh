#!/usr/bin/env bash
# nfoc as a package, from an existing build (nothing of the library is rebuilt):
#  1. `cmake --install BUILD --prefix` a scratch prefix;
#  2. configure, build and run examples/ against it (find_package(nfoc CONFIG REQUIRED), nfoc::nfoc)
#     and check what each example prints;
#  3. compile and run tests/pkgconfig_consumer.cpp with `pkg-config --cflags --libs nfoc` only.
# The compiler, flags and launcher are BUILD's (from its CMakeCache.txt).
# Usage: install_consumer.sh BUILD_DIR SOURCE_DIR
set -euo pipefail
build=$(cd "$1" && pwd)
src=$(cd "$2" && pwd)
cache() { sed -n "s/^$1:[A-Z]*=//p" "$build/CMakeCache.txt"; }
cxx=$(cache CMAKE_CXX_COMPILER)
cxxflags=$(cache CMAKE_CXX_FLAGS)
ldflags=$(cache CMAKE_EXE_LINKER_FLAGS)
launcher=$(cache CMAKE_CXX_COMPILER_LAUNCHER)
type=$(cache CMAKE_BUILD_TYPE)
# Under scripts/test-sanitizers.sh: skipped (CTest's SKIP_RETURN_CODE). That suite already runs
# the library's code under ASan/UBSan; this test is about the package, and the examples would
# add a sanitized build of their own to a CI run already near its time budget.
case " $cxxflags " in *-fsanitize=*) echo "a sanitizer build: skipped"; exit 77 ;; esac
# A fixed path inside BUILD, emptied first, so a compiler cache sees the same command lines.
work="$build/install-check"
rm -rf "$work"
mkdir -p "$work"
prefix="$work/prefix"
fails=0
fail() { echo "FAILED: $*"; fails=$((fails + 1)); }

cmake --install "$build" --prefix "$prefix" >"$work/install.log"
for f in include/nfoc/version.hpp include/nfoc/riccati/care.hpp; do
  [ -f "$prefix/$f" ] || fail "not installed: $f"
done
config=$(find "$prefix" -name nfocConfig.cmake)
[ -n "$config" ] && [ -f "$(dirname "$config")/nfocConfigVersion.cmake" ] ||
  fail "nfocConfig.cmake or nfocConfigVersion.cmake not installed"

# The command line, when this build has it, runs from the prefix (with its MPI module beside it).
if [ -f "$build/nfoc" ]; then
  "$prefix/bin/nfoc" gains --json >"$work/gains.json" 2>&1 || fail "installed nfoc gains failed"
  grep -q '"K"' "$work/gains.json" || fail "installed nfoc gains printed no gain"
fi

# 2. The examples, as a user's project. Only this prefix is searched for nfoc.
cmake -S "$src/examples" -B "$work/examples" -DCMAKE_PREFIX_PATH="$prefix" \
  -DCMAKE_BUILD_TYPE="${type:-Release}" -DCMAKE_CXX_COMPILER="$cxx" \
  -DCMAKE_CXX_FLAGS="$cxxflags" -DCMAKE_EXE_LINKER_FLAGS="$ldflags" \
  ${launcher:+-DCMAKE_CXX_COMPILER_LAUNCHER="$launcher"} >"$work/configure.log"
cmake_version=$(sed -n 's/^-- nfoc \([0-9.]*\) in .*/\1/p' "$work/configure.log")
found_in=$(sed -n 's/^-- nfoc [0-9.]* in //p' "$work/configure.log")
case "$found_in" in "$prefix"/*) ;; *) fail "find_package(nfoc) found '$found_in', not $prefix" ;; esac
cmake --build "$work/examples" -j2 >"$work/build.log" || { cat "$work/build.log"; exit 1; }

run() {  # run NAME: the example's output in $work/NAME.out; a non-zero exit is a failure
  local rc=0
  "$work/examples/$1" >"$work/$1.out" 2>&1 || rc=$?
  sed "s/^/  $1: /" "$work/$1.out"
  [ $rc -eq 0 ] || fail "$1 exited $rc"
}
# Checks on numbers go through awk; each prints nothing when it holds.
check() {  # check FILE DESCRIPTION AWK-PROGRAM (which exits 0 when the check holds)
  awk "$3" "$work/$1.out" || fail "$1: $2"
}

run cart_pendulum
grep -q '^from 60 deg: stabilised,' "$work/cart_pendulum.out" || fail "pendulum not stabilised from 60 deg"
# The force the cart sees is phi(s), which never exceeds the limit; a larger peak would mean the
# reported physical input is not the saturated one.
check cart_pendulum "peak force above the 30 N limit" \
  '/^from 60 deg/ { ok = ($8 + 0 <= 30.0) } END { exit !ok }'
# 7 angles x 5 rates (the example's grid). The 0-deg, 0-deg/s cell is the equilibrium itself, so at least one is
# stable; the grid reaches 75 deg with 200 deg/s towards the fall, which NFOC under the limit
# cannot all recover, so not every cell is: the map has a boundary inside the grid.
check cart_pendulum "basin count not in [1, 35) of 35" \
  '/^basin:/ { ok = ($2 >= 1 && $2 < $4 && $4 == 35) } END { exit !ok }'

run care_from_arrays
grep -q '^status: success$' "$work/care_from_arrays.out" || fail "CARE not solved"
# A backward-stable solve leaves a residual of a few eps (2.2e-16) relative to the size of the
# equation's terms; 1e-12 leaves three orders of magnitude for this well-conditioned 2 x 2. The
# terms are O(10-100) here, so the absolute Frobenius norm gets 1e-10.
check care_from_arrays "relative residual not below 1e-12, or absolute not below 1e-10" \
  '/^residual:/ { gsub(/,/, ""); ok = ($3 >= 0 && $3 < 1e-12 && $NF < 1e-10) } END { exit !ok }'
check care_from_arrays "closed loop not stable" \
  '/^closed-loop eigenvalues:/ { ok = ($3 + 0 < 0 && $4 + 0 < 0) } END { exit !ok }'

run twr_from_cpp
# The paper's ranges from rest: NFOC 87.2 deg, LOC 65.7 deg; 70 deg is inside one, outside the other.
grep -q '^nfoc: stable ' "$work/twr_from_cpp.out" || fail "robot not stable under NFOC from 70 deg"
grep -q '^loc: unstable ' "$work/twr_from_cpp.out" || fail "robot stable under LOC from 70 deg"

# 3. pkg-config alone.
pcdir=$(dirname "$(find "$prefix" -name nfoc.pc)")
export PKG_CONFIG_PATH="$pcdir"
pc_version=$(pkg-config --modversion nfoc)
# shellcheck disable=SC2046,SC2086
${launcher//;/ } "$cxx" -std=c++20 $cxxflags $(pkg-config --cflags nfoc) "$src/tests/pkgconfig_consumer.cpp" \
  -o "$work/pkgconfig_consumer" $ldflags $(pkg-config --libs nfoc)
"$work/pkgconfig_consumer" >"$work/pkgconfig_consumer.out" 2>&1 || fail "pkgconfig_consumer failed"
sed "s/^/  pkgconfig_consumer: /" "$work/pkgconfig_consumer.out"
header_version=$(sed -n 's/^version //p' "$work/pkgconfig_consumer.out")
# X = [sqrt 3, 1; 1, sqrt 3]: SB02OD is backward stable, so 1e-12 is loose for this 2 x 2.
check pkgconfig_consumer "X differs from the closed form by 1e-12 or more" \
  '/^status success/ { gsub(/,/, ""); ok = (($4 - sqrt(3)) ^ 2 < 1e-24 && ($6 - 1) ^ 2 < 1e-24) }
   END { exit !ok }'
[ -n "$cmake_version" ] && [ "$cmake_version" = "$pc_version" ] && [ "$pc_version" = "$header_version" ] ||
  fail "versions differ: CMake package '$cmake_version', nfoc.pc '$pc_version', nfoc/version.hpp '$header_version'"
echo "nfoc $pc_version: CMake package, pkg-config and headers agree"

if [ $fails -gt 0 ]; then
  echo "$fails check(s) failed; the install and builds are in $work"
  exit 1
fi
rm -rf "$work"
echo "install_consumer: all checks passed"
