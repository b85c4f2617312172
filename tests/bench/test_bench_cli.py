"""``python3 -m bench`` (bench.cli): table1, perf and nearends print their figures; bad input exits 2."""

from __future__ import annotations

import subprocess
import sys

import pytest

from helpers import ROOT, cmu_like_clip


def run_bench(*args: str) -> subprocess.CompletedProcess:
    """``python3 -m bench``: the benchmarks, outside the extension."""
    return subprocess.run([sys.executable, "-m", "bench", *args], cwd=ROOT, capture_output=True, text=True)


@pytest.mark.slow
def test_table1_prints_ours_beside_the_paper():
    out = run_bench("table1", "--trials", "2", "--seed", "1")
    assert out.returncode == 0, out.stderr
    assert "0.1176" in out.stdout and "Perspective solver" in out.stdout and "ratio" in out.stdout


@pytest.mark.slow
def test_bench_command_prints_its_figures():
    out = run_bench("perf", "--frames", "300")
    assert out.returncode == 0, out.stderr
    for line in ("speed-up", "rank all 2048", "frame series", "constraint search"):
        assert line in out.stdout


def test_core_cli_nearends_runs_the_benchmark(tmp_path) -> None:
    path = tmp_path / "clip.bvh"
    path.write_text(cmu_like_clip(8))
    out = subprocess.run([sys.executable, "-m", "bench", "nearends", "--bvh", str(path), "--cameras", "1",
                          "--step", "4"], cwd=ROOT, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert "near-end accuracy" in out.stdout
    missing = subprocess.run([sys.executable, "-m", "bench", "nearends", "--bvh", str(tmp_path / "none.bvh")],
                             cwd=ROOT, capture_output=True, text=True)
    assert missing.returncode == 2 and missing.stdout == "" and "none.bvh" in missing.stderr
