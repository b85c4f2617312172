#!/usr/bin/env bash
# README command 1: set up a fresh machine (pinned venvs, bpy 5.0.1) and run the main job:
# the bundled photo series (samples/walk, OpenPose BODY_25) -> a keyed rig with the batch command,
# measured against the sample's ground truth.  Writes out/demo/: walk.blend, walk.bvh,
# overlay_*.png and novel_view.png.  Never reads ../shared.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
PHOTOPOSE_BPY_VERSIONS="5.0.1" source "$ROOT/tools/setup.sh"
cd "$ROOT"
rm -rf out/demo
mkdir -p out/demo/zip
.venv/bin/python "$PHOTOPOSE_BLENDER_EXT" build --source-dir "$ROOT" --output-dir out/demo/zip >/dev/null
.venv-bpy-5.0.1/bin/python tools/demo_series.py out/demo/zip/photo_pose-*.zip --out out/demo "$@" 2>&1 \
  | grep -v -e '^EGL Error' -e '^Fra:' -e '^STATUS ' -e '^Info: ' -e '^ *Time: ' -e '^Saved: '
