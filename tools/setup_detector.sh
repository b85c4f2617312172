#!/usr/bin/env bash
# The detector's dev venv (.venv-mediapipe): pinned real MediaPipe 0.10.21 and the TFLite schema reader,
# for tools/convert_blazepose.py (rebuilds core/detect/data/blazepose.npz) and tools/mediapipe_reference.py
# (rebuilds tests/core/data/blazepose_reference.json). Not part of the test suite or CI.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
PYTHON="${PYTHON:-python3.11}"
DIR="$ROOT/.venv-mediapipe"
STAMP="$(sha256sum "$ROOT/tools/requirements-detector.txt" | cut -c1-16)"
if [ ! -f "$DIR/.photo-pose-stamp" ] || [ "$(cat "$DIR/.photo-pose-stamp")" != "$STAMP" ]; then
  echo "setting up $DIR ..."
  rm -rf "$DIR"
  "$PYTHON" -m venv "$DIR"
  "$DIR/bin/python" -m pip install --quiet --disable-pip-version-check -r "$ROOT/tools/requirements-detector.txt"
  echo "$STAMP" > "$DIR/.photo-pose-stamp"
fi
