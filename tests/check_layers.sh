#!/usr/bin/env bash
# scripts/check-layers.sh on the library itself, and on a scratch copy of two of its files where
# a core header is made to include the robot's: the check must pass the first and fail the second.
set -euo pipefail
check=$1
src=$2
bash "$check" "$src"
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
mkdir -p "$scratch/include/nfoc/model" "$scratch/include/nfoc/twr" "$scratch/src"
cp "$src/include/nfoc/model/plant.hpp" "$scratch/include/nfoc/model/"
cp "$src/include/nfoc/twr/parameters.hpp" "$scratch/include/nfoc/twr/"
bash "$check" "$scratch" >/dev/null || { echo "the scratch copy should pass before the change"; exit 1; }
echo '#include "nfoc/twr/parameters.hpp"' >>"$scratch/include/nfoc/model/plant.hpp"
if out=$(bash "$check" "$scratch"); then
  echo "a core header including the robot's passed the check"
  exit 1
fi
grep -q "model/plant.hpp (layer 2, model) includes nfoc/twr/parameters.hpp" <<<"$out" ||
  { echo "unexpected report: $out"; exit 1; }
echo "layer check: passes the library, catches an upward include"
