#!/usr/bin/env bash
# Instructions per NFOC gain update (callgrind), for comparing changes to the warm path on a
# machine whose timings are noisy. Usage: scripts/count-instructions.sh [5-1ms|5-0.1ms|6-48V]...
# (all three by default). Needs valgrind (apt-get install valgrind) and a build in build/.
set -euo pipefail
cd "$(dirname "$0")/.."
command -v valgrind >/dev/null || { echo "count-instructions: valgrind not found (apt-get install valgrind)" >&2; exit 2; }
exe=build/bench/update_instructions
[ -x "$exe" ] || { echo "count-instructions: $exe not built (scripts/build.sh)" >&2; exit 2; }
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
cases=("$@")
[ ${#cases[@]} -gt 0 ] || cases=(5-1ms 5-0.1ms 6-48V)
n=20000
total() {  # instructions in the counted region for $1 updates of case $2
  valgrind --tool=callgrind --callgrind-out-file="$out/cg" --toggle-collect='*CountedUpdates*' \
    "$exe" "$2" "$1" >"$out/log" 2>/dev/null
  callgrind_annotate "$out/cg" | awk '/PROGRAM TOTALS/ {gsub(",", "", $1); print $1}'
}
for c in "${cases[@]}"; do
  # The difference of two runs removes the warm-up updates, which both make.
  zero=$(total 0 "$c")
  full=$(total "$n" "$c")
  printf '%s: %s instructions per update (%s)\n' "$c" "$(( (full - zero) / n ))" "$(tail -1 "$out/log")"
done
