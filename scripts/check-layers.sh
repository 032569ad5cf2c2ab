#!/usr/bin/env bash
# The library's layers, from the bottom: a file may include headers of its own layer or below,
# never above. Folders are the layers (README, "Layers"); a folder missing here fails the check,
# so a new one has to be placed.
#   0 error.hpp units.hpp   1 riccati   2 model   3 control   4 sim
#   5 analysis experiments io (generic sweeps and files)     6 twr (the two-wheel robot)
#   7 ev3 (the brick's runtime)
# Usage: scripts/check-layers.sh [repo root]; prints each violation, exits 1 if there is one.
set -euo pipefail
cd "${1:-$(dirname "$0")/..}"
rank() {
  case "$1" in
    error.hpp | units.hpp | error.cpp) echo 0 ;;
    riccati) echo 1 ;; model) echo 2 ;; control) echo 3 ;; sim) echo 4 ;;
    analysis | experiments | io) echo 5 ;;
    twr) echo 6 ;; ev3) echo 7 ;;
    *) echo "" ;;
  esac
}
status=0
checked=0
while IFS= read -r file; do
  rel=${file#include/nfoc/}
  rel=${rel#src/}
  own=${rel%%/*}
  own_rank=$(rank "$own")
  if [ -z "$own_rank" ]; then
    echo "$file: folder '$own' has no layer in scripts/check-layers.sh"
    status=1
    continue
  fi
  # Library headers by their path under nfoc/, private ones by a path relative to src/<layer>/.
  while IFS= read -r inc; do
    case "$inc" in
      nfoc/*) target=${inc#nfoc/} ;;
      ../*) target=${inc#../} ;;
      *) continue ;;  # a header beside the file: the same layer
    esac
    dir=${target%%/*}
    target_rank=$(rank "$dir")
    [ -n "$target_rank" ] || continue  # nfoc/version.hpp and other generated headers
    if [ "$target_rank" -gt "$own_rank" ]; then
      echo "$file (layer $own_rank, $own) includes $inc (layer $target_rank, $dir)"
      status=1
    fi
  done < <(sed -n 's/^[[:space:]]*#[[:space:]]*include[[:space:]]*"\([^"]*\)".*/\1/p' "$file")
  checked=$((checked + 1))
done < <(find include/nfoc src -type f \( -name '*.hpp' -o -name '*.cpp' -o -name '*.h' \) | sort)
if [ "$status" -eq 0 ]; then
  echo "layers: $checked files, no include from a layer above"
fi
exit "$status"
