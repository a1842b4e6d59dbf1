#!/usr/bin/env bash
# Compares a quickstart's outputs with the committed digests: every file the
# sweep writes, byte for byte, less what the clock decides (wall times, the
# manifest's timestamps and host). A refactor must leave them unchanged; a
# change of the physics or the classifier changes them on purpose, and then
# `bash tests/quickstart/check.sh OUT --update` rewrites the digests, to be
# committed with that change.
#   usage: tests/quickstart/check.sh OUT [--update]
set -euo pipefail
out=${1:?usage: check.sh OUT [--update]}
here=$(cd "$(dirname "$0")" && pwd)
digests="$here/digests.txt"

digest() {
  local f=$1
  case "$f" in
    manifest.json) return ;;
    summary.csv)
      # Drop the wall_s column, found by name.
      awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == "wall_s") w = i }
               { out = ""; for (i = 1; i <= NF; i++) if (i != w) out = out (out == "" && i == 1 ? "" : ",") $i; print out }' \
        "$out/$f" | sha256sum | cut -d' ' -f1 ;;
    */status.json) grep -v '"wall_s"' "$out/$f" | sha256sum | cut -d' ' -f1 ;;
    *) sha256sum < "$out/$f" | cut -d' ' -f1 ;;
  esac
}

now=$(cd "$out" && find . -type f -printf '%P\n' | LC_ALL=C sort | while read -r f; do
  d=$(digest "$f")
  [ -n "$d" ] && echo "$d  $f"
done)

if [ "${2:-}" = "--update" ]; then
  echo "$now" > "$digests"
  echo "wrote $digests ($(wc -l < "$digests") files)"
  exit 0
fi
if ! diff <(echo "$now") "$digests"; then
  echo "the quickstart's outputs differ from tests/quickstart/digests.txt (lines < are this build's)" >&2
  exit 1
fi
echo "quickstart outputs identical to the committed digests ($(wc -l < "$digests") files)"
