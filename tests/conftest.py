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

Under ``CI=true`` (what CI sets; ``.ci/run`` sets it too) nothing may be skipped quietly: a test or
a whole module that skips is reported as a failure with its reason (a bpy build not configured,
no root for the Debian roots, no virtual screen, a sample missing from the checkout), so a tier
that did not run can never leave CI green.  The one allowed skip is :data:`ALLOWED_IN_CI`:
Debian sid's Blender when sid cannot install it that day (it says so loudly; trixie is required).
Locally, skips are allowed and ``-rs`` (``pytest.ini``) lists each with its reason.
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
#: CI=true (or 1/yes): every skip is a failure, but these (the reason starts with one of them)
CI = os.environ.get("CI", "").strip().lower() in ("1", "true", "yes")
ALLOWED_IN_CI = ("REAL BLENDER 'sid' SKIPPED: Debian sid's Blender does not install today",)


def _skip_reason(report) -> str:
    longrepr = report.longrepr
    if isinstance(longrepr, tuple) and len(longrepr) == 3:       # (path, line, "Skipped: reason")
        return str(longrepr[2]).removeprefix("Skipped: ")
    return str(longrepr)


def _fail_skip_in_ci(report, what: str) -> None:
    """Under CI, turn a skip ``report`` into a failure that says what did not run and why."""
    if not (CI and report.skipped) or hasattr(report, "wasxfail"):
        return
    reason = _skip_reason(report)
    if reason.startswith(ALLOWED_IN_CI):
        return
    report.outcome = "failed"
    report.longrepr = (f"{what} was SKIPPED under CI=true, and CI must run every tier: {reason}\n"
                       f"(run the suite with ./tools/test.sh, as root for the real-Blender stage)")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    _fail_skip_in_ci(outcome.get_result(), item.nodeid)


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector):
    outcome = yield
    _fail_skip_in_ci(outcome.get_result(), f"the module {collector.nodeid}")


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
