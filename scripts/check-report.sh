#!/usr/bin/env bash
# Opens OUT_DIR/index.html (as written by `nfoc reproduce`) in headless Chromium and fails, with
# one line per broken image, if any <img> did not load (naturalWidth 0 once the page's load event
# has fired) or if the page has no image at all. Installs Debian's chromium when it is missing.
#
# How: a copy of the page beside it (so that its relative image paths resolve the same way) with
# a small script appended that, on load, writes the image count and each broken image's src into
# the DOM; Chromium's --dump-dom prints that DOM and the lines are read back from it. The report
# itself has no script; only this copy does, and it is removed on exit.
set -euo pipefail
usage() { echo "usage: $0 OUT_DIR" >&2; exit 2; }
[ $# -eq 1 ] || usage
root="$(cd "$(dirname "$0")/.." && pwd)"
out_dir="$(cd "$1" 2>/dev/null && pwd)" || { echo "check-report: no directory '$1'" >&2; exit 2; }
page="$out_dir/index.html"
[ -f "$page" ] || { echo "check-report: no $page" >&2; exit 1; }

if ! command -v chromium >/dev/null 2>&1; then
  bash "$root/scripts/install-deps.sh" chromium
fi

probe="$out_dir/.check-report.$$.html"
profile="$(mktemp -d)"
log="$(mktemp)"
trap 'rm -rf "$probe" "$profile" "$log"' EXIT
cp "$page" "$probe"
cat >>"$probe" <<'EOF'
<script>
window.addEventListener('load', function () {
  var imgs = document.images, lines = [], broken = 0;
  for (var i = 0; i < imgs.length; i++) {
    if (!imgs[i].complete || imgs[i].naturalWidth === 0) {
      ++broken;
      lines.push('NFOC-CHECK-BROKEN ' + encodeURI(imgs[i].getAttribute('src') || '(no src)'));
    }
  }
  lines.unshift('NFOC-CHECK-DONE images=' + imgs.length + ' broken=' + broken);
  var pre = document.createElement('pre');
  pre.textContent = '\n' + lines.join('\n') + '\n';
  document.body.appendChild(pre);
});
</script>
EOF

# As root Chromium refuses to start without --no-sandbox. The virtual time budget lets the page
# load and fire its load event before the DOM is dumped; timeout keeps a hung browser from
# hanging CI.
set +e
dom="$(timeout 120 chromium --headless --no-sandbox --disable-gpu --disable-dev-shm-usage \
  --no-first-run --disable-extensions --user-data-dir="$profile" --virtual-time-budget=10000 \
  --dump-dom "file://$probe" 2>"$log")"
status=$?
set -e
summary="$(printf '%s\n' "$dom" | grep -m1 '^NFOC-CHECK-DONE ' || true)"
if [ -z "$summary" ]; then
  echo "check-report: chromium gave no result for $page (exit $status):" >&2
  tail -n 20 "$log" >&2
  exit 1
fi
images="$(sed -E 's/.*images=([0-9]+).*/\1/' <<<"$summary")"
broken="$(sed -E 's/.*broken=([0-9]+).*/\1/' <<<"$summary")"
fail=0
while IFS= read -r line; do
  src="${line#NFOC-CHECK-BROKEN }"
  echo "check-report: broken image: ${src//&amp;/\&} (in $page)" >&2
done < <(printf '%s\n' "$dom" | grep '^NFOC-CHECK-BROKEN ' || true)
[ "$broken" -eq 0 ] || fail=1
if [ "$images" -eq 0 ]; then
  echo "check-report: $page has no images" >&2
  fail=1
fi
if [ "$fail" -ne 0 ]; then
  exit 1
fi
echo "check-report: $images images, all loaded ($page)"
