"""The suite's own rules, run on a scratch copy of its hooks: under ``CI=true`` a skipped test or
module is a failure (only sid's Blender may be missing); locally it is a listed skip; the
hypothesis profile is derandomized in CI.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from helpers import ROOT

SKIPS = '''
import pytest
from hypothesis import given, settings, strategies as st

def test_runs():
    pass

def test_skips():
    pytest.skip("no bpy venv configured")

def test_sid_may_be_missing():
    pytest.skip("REAL BLENDER 'sid' SKIPPED: Debian sid's Blender does not install today (...)")

def test_sid_not_root_is_not_excused():
    pytest.skip("REAL BLENDER 'sid' SKIPPED: not root (the Debian roots need debootstrap and chroot)")

def test_profile():
    print("PROFILE", settings.default.derandomize, settings.default.database is None)
'''
MODULE_SKIP = '''
import pytest
pytest.importorskip("no_such_module_here")

def test_never():
    pass
'''


def _suite(tmp_path: Path, ci: str | None) -> subprocess.CompletedProcess:
    tests = tmp_path / "tests"
    (tests / "core").mkdir(parents=True)
    for name in ("conftest.py", "helpers.py", "pytest.ini"):
        shutil.copy(ROOT / "tests" / name, tests / name)
    (tests / "core" / "test_skips.py").write_text(SKIPS)
    (tests / "core" / "test_module_skip.py").write_text(MODULE_SKIP)
    env = {k: v for k, v in os.environ.items() if k not in ("CI", "HYPOTHESIS_PROFILE")}
    env["PYTHONPATH"] = str(ROOT)                     # the core the helpers import
    if ci is not None:
        env["CI"] = ci
    return subprocess.run([sys.executable, "-m", "pytest", "-c", "tests/pytest.ini", "-p", "no:cacheprovider",
                           "-s", "tests", "--continue-on-collection-errors"],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)


def _outcomes(out: subprocess.CompletedProcess) -> str:
    return out.stdout.strip().splitlines()[-1].strip("= ")


def test_locally_a_skip_is_listed_with_its_reason(tmp_path):
    out = _suite(tmp_path, None)
    assert out.returncode == 0, out.stdout[-3000:]
    assert "SKIPPED" in out.stdout and "no bpy venv configured" in out.stdout      # -rs lists it
    assert "no_such_module_here" in out.stdout
    assert _outcomes(out).startswith("2 passed, 4 skipped"), _outcomes(out)
    assert "PROFILE False False" in out.stdout                 # dev: random examples, a database


@pytest.mark.parametrize("value", ["true", "1"])
def test_under_ci_every_skip_but_sids_fails_with_its_reason(tmp_path, value):
    out = _suite(tmp_path, value)
    assert out.returncode == 1, out.stdout[-3000:]
    # the plain skip and sid's not-root skip fail; sid's "does not install today" stays a skip
    assert "test_skips was SKIPPED under CI=true" in out.stdout and "no bpy venv configured" in out.stdout
    assert "test_sid_not_root_is_not_excused was SKIPPED under CI=true" in out.stdout
    assert "test_sid_may_be_missing was SKIPPED" not in out.stdout
    assert "the module core/test_module_skip.py was SKIPPED under CI=true" in out.stdout
    summary = _outcomes(out)
    assert "2 failed" in summary and "2 passed" in summary and "1 skipped" in summary and "1 error" in summary, \
        summary
    assert "PROFILE True True" in out.stdout                   # ci: derandomized, no database


def test_the_mutation_runs_list_is_valid_against_the_code():
    """tools/mutate.py (issue #16's mutation run, not part of CI's time) keeps at least 20 bugs
    across every area, each snippet still found exactly once in the code it mutates: a change that
    makes a planted bug stale fails here, not months later."""
    out = subprocess.run([sys.executable, str(ROOT / "tools" / "mutate.py"), "--list"], capture_output=True,
                         text=True, timeout=120, cwd=ROOT)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-2000:]
    assert "REFUSED" not in out.stdout
    summary = out.stdout.strip().splitlines()[-1]
    count = int(summary.split(" mutants:")[0])
    assert count >= 20, summary
    for area in ("solver", "ranking", "series", "posing", "bone maps", "importers", "registration", "undo",
                 "batch validation", "output writing"):
        assert f"{area} " in summary.split(":", 1)[1], (area, summary)
