#!/usr/bin/env bash
# scripts/check-report.sh against pages made to pass and to fail: one that loads, one with a
# missing image, one with an image that is not one, one with no image. Exit 77 (CTest: skipped)
# when Chromium is not installed: the check would install it, which a test must not do.
set -euo pipefail
check="${1:-$(dirname "$0")/../scripts/check-report.sh}"
command -v chromium >/dev/null 2>&1 || { echo "chromium not installed: skipped"; exit 77; }
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
# A valid 1x1 PNG.
png() { mkdir -p "$(dirname "$1")"; printf '%s' 'iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAQAAAC1HAwCAAAAC0lEQVR42mNkYAAAAAYAAjCB0C8AAAAASUVORK5CYII=' | base64 -d >"$1"; }
page() {  # page DIR IMG...: an index.html showing each IMG
  mkdir -p "$1"
  { echo "<!doctype html><html><head><meta charset='utf-8'><title>t</title></head><body>"
    for src in "${@:2}"; do echo "<figure id='f'><img src='$src' alt='x'></figure>"; done
    echo "</body></html>"; } >"$1/index.html"
}
fails=0
expect() {  # expect PASS|FAIL NAME DIR [a line stderr must contain]
  local want=$1 name=$2 dir=$3 line=${4:-} rc=0
  "$check" "$dir" >"$work/$name.out" 2>"$work/$name.err" || rc=$?
  if { [ "$want" = PASS ] && [ $rc -ne 0 ]; } || { [ "$want" = FAIL ] && [ $rc -eq 0 ]; } ||
     { [ -n "$line" ] && ! grep -qF -- "$line" "$work/$name.err"; }; then
    echo "FAILED: $name: expected $want${line:+ with \"$line\"}, got exit $rc:"
    cat "$work/$name.out" "$work/$name.err"
    fails=$((fails + 1))
  else
    echo "ok: $name (exit $rc)"
  fi
}

png "$work/good/a.png"; png "$work/good/b.png"
page "$work/good" a.png b.png
expect PASS good "$work/good"

png "$work/missing/a.png"
page "$work/missing" a.png gone.png
expect FAIL missing "$work/missing" "broken image: gone.png"
[ "$(grep -c 'broken image' "$work/missing.err")" -eq 1 ] ||
  { echo "FAILED: missing: not exactly one line per broken image"; fails=$((fails + 1)); }

png "$work/corrupt/a.png"; echo "not a PNG" >"$work/corrupt/bad.png"
page "$work/corrupt" a.png bad.png
expect FAIL corrupt "$work/corrupt" "broken image: bad.png"

page "$work/empty"
expect FAIL empty "$work/empty" "has no images"

mkdir -p "$work/nopage"
expect FAIL nopage "$work/nopage" "no $work/nopage/index.html"

[ $fails -eq 0 ]
