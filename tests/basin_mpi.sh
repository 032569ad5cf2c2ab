#!/usr/bin/env bash
# `mpirun -n 2 nfoc basin` must give the single-process map byte for byte.
# Usage: basin_mpi.sh NFOC MPIEXEC
set -euo pipefail
nfoc=$1 mpiexec=$2
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
# MPI is dlopened under mpirun only: linked into nfoc it slowed every start by milliseconds.
if ldd "$nfoc" | grep -E 'lib(mpi|open-pal|open-rte)'; then echo "nfoc links MPI directly"; exit 1; fi
args=(basin --controller nfoc --pitch-range -100:100:9 --pitch-rate-range -400:400:5 --duration 3)
"$nfoc" "${args[@]}" --out "$dir/one" >/dev/null
# Root in CI containers; --oversubscribe: a 1-core machine may still run 2 ranks.
OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 \
  "$mpiexec" --oversubscribe -n 2 "$nfoc" "${args[@]}" --json --out "$dir/two" >"$dir/two.json"
grep -q '"processes": 2' "$dir/two.json" || { echo "not 2 processes:"; cat "$dir/two.json"; exit 1; }
cmp "$dir/one/basin.csv" "$dir/two/basin.csv"
echo "2-rank map identical to the 1-process map ($(wc -l <"$dir/one/basin.csv") lines)"
