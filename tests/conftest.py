"""Fixtures and hooks of the suite.  The shared helpers (ground truth, strategies, hypothesis
settings, paths) are in ``helpers.py``, imported as ``helpers``; no test imports this file.

The folders are the tiers, and each gets its marker here (declared in ``pytest.ini``):

* ``core/``: ``core`` -- the pure core (numpy only, no Blender), one file per core module;
* ``bench/``: ``bench`` -- the benchmarks and evaluation (``python3 -m bench``), no Blender;
* ``test_*.py`` here: ``layout`` -- the project's layout (imports, manifest, the built zip);
* ``bpy/``: ``bpy`` -- Blender as a Python module (the venvs of ``$PHOTOPOSE_BPY_PYTHONS``);
* ``real_blender/``: ``real_blender`` -- Debian Blender binaries in chroots, under Xvfb.

``slow`` is set by hand on the slowest tests (they still run by default).  Quick loop:
``./tools/test.sh -m "not real_blender"``; the pure core only: ``-m core``.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent
ROOT = TESTS.parent
# the project (core, bench) first, then this folder (helpers, blender_checks): whatever the
# arguments (tests, tests/core, a single file) and the import mode
for _path in (str(ROOT), str(TESTS)):
    if _path not in sys.path:
        sys.path.insert(0 if _path == str(ROOT) else 1, _path)

from helpers import HUMAN  # noqa: E402
from core import Model  # noqa: E402

#: folder under tests/ -> its tier marker; test files directly in tests/ are the ``layout`` tier
TIERS = {"core": "core", "bench": "bench", "bpy": "bpy", "real_blender": "real_blender"}
TOP_LEVEL = "layout"


def pytest_collection_modifyitems(config, items):
    """Mark every test with the tier of its folder (``-m core``, ``-m "not real_blender"`` ...)."""
    for item in items:
        parts = Path(item.path).resolve().relative_to(TESTS).parts
        if len(parts) == 1:
            tier = TOP_LEVEL
        elif parts[0] in TIERS:
            tier = TIERS[parts[0]]
        else:
            raise pytest.UsageError(f"{item.nodeid}: tests/{parts[0]}/ is not a tier folder ({sorted(TIERS)})")
        item.add_marker(getattr(pytest.mark, tier))


@pytest.fixture(scope="session")
def extension_zip(tmp_path_factory):
    """The extension built from the source tree by Blender's own tool, once per test session."""
    tool = os.environ.get("PHOTOPOSE_BLENDER_EXT")
    if not tool:
        pytest.skip("PHOTOPOSE_BLENDER_EXT not set: run the suite with tools/test.sh")
    out = tmp_path_factory.mktemp("zip")
    subprocess.run([sys.executable, tool, "build", "--source-dir", str(ROOT), "--output-dir", str(out)],
                   check=True, capture_output=True)
    return next(Path(out).glob("photo_pose-*.zip"))


@pytest.fixture(scope="session")
def human() -> Model:
    return HUMAN
