#!/usr/bin/env bash
# Create the pinned development venvs (idempotent). Sourced by demo.sh and test.sh.
#   .venv               numpy, pytest, hypothesis, matplotlib (requirements-dev.txt)
#   .venv-bpy-4.2.0     Blender 4.2.0 LTS as a Python module (the oldest supported; classic actions)
#   .venv-bpy-4.5.15    Blender 4.5 LTS (slotted actions with the legacy action.fcurves proxy)
#   .venv-bpy-5.0.1     Blender 5.0.1 as a Python module (the newest; also Blender's extension tool)
# PHOTOPOSE_BPY_VERSIONS="5.0.1" limits the bpy venvs (the demo needs only the newest).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
PYTHON="${PYTHON:-python3}"
BPY_VERSION="5.0.1"

need_python() {
  "$PYTHON" - <<'PY' || { echo "Photo Pose needs Python 3.11 (the Python of Blender 4.2-5.0 and of the bpy wheels)"; exit 1; }
import sys
raise SystemExit(0 if sys.version_info[:2] == (3, 11) else 1)
PY
}

make_venv() {  # make_venv DIR STAMP pip-args...
  local dir="$1" stamp="$2"; shift 2
  if [ -f "$dir/.photo-pose-stamp" ] && [ "$(cat "$dir/.photo-pose-stamp")" = "$stamp" ]; then
    return 0
  fi
  echo "setting up $dir ..."
  rm -rf "$dir"
  "$PYTHON" -m venv "$dir"
  "$dir/bin/python" -m pip install --quiet --disable-pip-version-check "$@"
  echo "$stamp" > "$dir/.photo-pose-stamp"
}

need_python
DEV_STAMP="$(cat "$ROOT/requirements-dev.txt" | sha256sum | cut -c1-16)"
make_venv "$ROOT/.venv" "$DEV_STAMP" -r "$ROOT/requirements-dev.txt"
if [ "${PHOTOPOSE_WITH_BPY:-1}" = "1" ]; then
  # Blender as a Python module: the oldest supported (4.2 LTS), 4.5 LTS and the newest wheel for Python 3.11.
  # numpy 1.26.4 is what real Blender 4.2-5.0 ship (bpy 4.2.0 would otherwise pull numpy 2).
  PYTHONS=""
  for version in ${PHOTOPOSE_BPY_VERSIONS:-4.2.0 4.5.15 5.0.1}; do
    make_venv "$ROOT/.venv-bpy-$version" "bpy==$version numpy==1.26.4" "bpy==$version" "numpy==1.26.4"
    PYTHONS="${PYTHONS:+$PYTHONS:}$ROOT/.venv-bpy-$version/bin/python"
  done
  export PHOTOPOSE_BPY_PYTHONS="$PYTHONS"
  export PHOTOPOSE_BLENDER_EXT="$ROOT/.venv-bpy-5.0.1/lib/python3.11/site-packages/bpy/5.0/scripts/addons_core/bl_pkg/cli/blender_ext.py"
fi
