#!/usr/bin/env bash
# Installs, from Debian's packages, whatever the build needs and this machine lacks, plus any
# packages named as arguments (scripts/fuzz.sh adds clang's).
set -euo pipefail
gcc_major=$(gcc -dumpversion 2>/dev/null || true)
gcc_major=${gcc_major%%.*}
gcc_major=${gcc_major:-12}  # Debian 12's, where g++ is still to be installed
pkgs=(g++ cmake make pkg-config
      libeigen3-dev liblapack-dev libblas-dev libslicot-dev
      libcli11-dev libtomlplusplus-dev nlohmann-json3-dev libfmt-dev libboost-dev
      libmpfr-dev libgmp-dev libmpfi-dev
      googletest libgtest-dev libbenchmark-dev gnuplot-nox
      libopenmpi-dev openmpi-bin  # optional for the build, needed for the 2-rank basin test
      # IPOPT for `nfoc bound`'s NLPs; SCOTCH, zlib, bzip2, xz for its MUMPS's static archives
      coinor-libipopt-dev libscotch-dev zlib1g-dev libbz2-dev liblzma-dev
      # libgfortran.a, for the lean start's static LAPACK (CMakeLists.txt, NFOC_LEAN_START)
      "libgfortran-${gcc_major}-dev"
      # the Python module (python/) and its tests, example and benchmark
      python3-dev pybind11-dev python3-pybind11 python3-numpy python3-scipy python3-pytest
      python3-matplotlib
      # the EV3 cross build (scripts/build-ev3.sh): armel compiler, its libgfortran.a, qemu-arm
      g++-arm-linux-gnueabi libgfortran-12-dev-armel-cross qemu-user
      "$@")
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "installing: ${missing[*]}"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
