#!/usr/bin/env bash
# Copy the real-UI test's best screenshots into docs/, cropped to the 3D view and the sidebar and
# kept small.  Run after ./tools/test.sh tests/real_blender/test_real_blender.py (which leaves them in
# out/screenshots/<binary>/).  Uses ImageMagick: a real `convert` here, else the one in the
# cached Debian root (tools/blender_root.sh).
#   tools/docs_screenshots.sh [trixie|sid]     (default trixie)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
FROM="$ROOT/out/screenshots/${1:-trixie}"
CACHE="${PHOTOPOSE_ROOT_CACHE:-/var/cache/photo-pose}"
# source name -> docs name, crop (WxH+X+Y of the 1280x800 screen)
SHOTS=(
  "1-placing-joints.png 1-placing-joints.png 1280x800+0+0"
  "4-create-rig.png 2-posed-rig.png 1280x800+0+0"
  "7-flip-near-end.png 3-flip-near-end.png 732x640+300+80"
  "8-drag-scale.png 4-drag-scale.png 732x640+300+80"
  "10-flip-key.png 10-side-view-inset.png 1030x660+0+56"
  "series-2-baked.png 7-series-baked.png 732x640+300+80"
  "series-3-progress.png 8-series-progress.png 1050x370+0+430"
  "detect-joints.png 9-detect-joints.png 1280x800+0+0"
)
if convert -version 2>/dev/null | grep -q ImageMagick; then
  run() { convert "$@"; }
  src() { echo "$1"; }
  dst() { echo "$1"; }
else
  IMROOT="$CACHE/trixie-root"
  chroot "$IMROOT" sh -c "command -v convert" >/dev/null 2>&1 \
    || { echo "no ImageMagick here nor in $IMROOT (tools/blender_root.sh makes it)" >&2; exit 1; }
  TMP="$(mktemp -d "$IMROOT/tmp/docs-shots.XXXXXX")"
  trap 'rm -rf "$TMP"' EXIT
  run() { chroot "$IMROOT" convert "$@"; }
  src() { cp "$1" "$TMP/"; echo "/tmp/$(basename "$TMP")/$(basename "$1")"; }
  dst() { echo "/tmp/$(basename "$TMP")/out-$(basename "$1")"; }
fi
for entry in "${SHOTS[@]}"; do
  read -r name target crop <<< "$entry"
  [ -f "$FROM/$name" ] || { echo "missing $FROM/$name: run the real-Blender tests first" >&2; exit 1; }
  in="$(src "$FROM/$name")"; out="$(dst "$ROOT/docs/$target")"
  run "$in" -crop "$crop" +repage -strip "$out"
  if [ "$out" != "$ROOT/docs/$target" ]; then cp "$TMP/out-$target" "$ROOT/docs/$target"; fi
  echo "docs/$target $(stat -c %s "$ROOT/docs/$target") bytes"
done
