#!/usr/bin/env bash
# Renders the given steps of a series with its default transfer function and
# tiles them into one image (OpenImageIO's oiiotool, package openimageio-tools).
# Usage: scripts/contact_sheet.sh OUT.png INPUT STEP... [-- extra tvray render options]
set -euo pipefail
[ $# -ge 3 ] || { echo "usage: $0 OUT.png INPUT STEP... [-- render options]" >&2; exit 2; }
command -v oiiotool >/dev/null || { echo "$0: oiiotool not found (apt-get install openimageio-tools)" >&2; exit 1; }
out=$1 input=$2
shift 2
steps=()
while [ $# -gt 0 ] && [ "$1" != "--" ]; do steps+=("$1"); shift; done
[ "${1:-}" = "--" ] && shift
tvray=${TVRAY:-build/tvray}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
frames=()
for s in "${steps[@]}"; do
  "$tvray" render "$input" --time "$s:$s" --size 256x256 --out "$tmp/frame_####.png" --stats "$tmp/stats.jsonl" \
      --no-progress "$@" 2>/dev/null
  f=$(printf "%s/frame_%04d.png" "$tmp" "$s")
  [ -f "$f" ] || f="$tmp/frame.png"
  cp "$f" "$tmp/step_$s.png"  # left to right in the order given (no fonts for labels assumed)
  frames+=("$tmp/step_$s.png")
done
mkdir -p "$(dirname "$out")"
oiiotool "${frames[@]}" --mosaic "${#frames[@]}x1" -o "$out"
echo "contact sheet: $out (steps ${steps[*]})"
