"""Driving characters inside real Blender builds (bpy 4.2 LTS, 4.5 LTS and 5.0): every layout onto
every rig family, characters of other sizes and proportions, presets, warnings, series.

Runs ``tests/blender/e2e_bonemap.py`` in each bpy venv of ``tools/setup.sh``.  Rigs: the extension's
generated humanoid, Rigify's human metarig and a rig Rigify generates from it headless, and
Mixamo-named armatures built in the test (0.5x, 1x and 3x human size, one with 0.6x legs).  Undo
needs a window: bpy as a module has none.
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest

from blender_checks import check_bone_maps
from helpers import BPY_PYTHONS as PYTHONS, ROOT

@pytest.mark.parametrize("python", PYTHONS or [None], ids=lambda p: Path(p).parent.parent.name if p else "none")
def test_bone_maps_end_to_end(python, extension_zip, tmp_path):
    if python is None:
        pytest.skip("no bpy venv configured (PHOTOPOSE_BPY_PYTHONS): run the suite with tools/test.sh")
    out = subprocess.run([python, str(ROOT / "tests" / "blender" / "e2e_bonemap.py"), str(extension_zip),
                          str(tmp_path), str(ROOT / "samples" / "taylor_pose.json"), str(ROOT / "samples" / "walk")],
                         capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    assert "Traceback" not in out.stderr, out.stderr[-3000:]
    r = json.loads(next(l for l in out.stdout.splitlines() if l.startswith("RESULT "))[len("RESULT "):])
    check_bone_maps(r)
