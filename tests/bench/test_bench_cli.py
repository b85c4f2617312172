"""``python3 -m bench`` (bench.cli): table1, perf and nearends print their figures; bad input exits 2."""

from __future__ import annotations

import re
import subprocess
import sys

import numpy as np
import pytest

from helpers import DATA, ROOT, cmu_like_clip


def run_bench(*args: str) -> subprocess.CompletedProcess:
    """``python3 -m bench``: the benchmarks, outside the extension."""
    return subprocess.run([sys.executable, "-m", "bench", *args], cwd=ROOT, capture_output=True, text=True)


@pytest.mark.slow
def test_table1_prints_ours_beside_the_paper_as_the_stored_run_of_its_seed():
    """Every computed cell, both solvers, against a stored run of the same command (tests/data):
    a change to the solver, the simulation or the error measure shows here."""
    out = run_bench("table1", "--trials", "2", "--seed", "1")
    assert out.returncode == 0, out.stderr
    assert "0.1176" in out.stdout and "Perspective solver" in out.stdout and "ratio" in out.stdout
    stored = (DATA / "table1_trials2_seed1.txt").read_text()
    assert out.stdout == stored, "the table differs from tests/data/table1_trials2_seed1.txt"


def _doc_cells(block: str) -> tuple[list[str], dict[str, np.ndarray]]:
    """docs/table1.md's fenced output: its lines and the 'ours' cells of each solver's table."""
    lines = block.splitlines()
    tables, current = {}, None
    for line in lines:
        if line.startswith(("Scaled orthographic", "Perspective solver")):
            current = "ortho" if line.startswith("Scaled") else "persp"
            tables[current] = []
        elif current and re.match(r"\s+\d+ \|", line):
            tables[current].append([float(c.split("/")[0]) for c in line.split("|")[1:]])
    return lines, {k: np.array(v) for k, v in tables.items()}


def test_docs_table1_is_the_output_of_the_command_it_names():
    """docs/table1.md shows a run of ``python3 -m bench table1 --trials 100 --seed 0``: its text is
    the command's (protocol, titles, the paper's column) and four of its cells, recomputed alone
    (each cell has its own generator), are the doc's to its four decimals."""
    from bench import simulate

    block = (ROOT / "docs" / "table1.md").read_text().split("```\n", 2)[1]
    lines, cells = _doc_cells(block)
    assert lines[0] == "python3 -m bench table1 --trials 100 --seed 0"
    assert cells["ortho"].shape == cells["persp"].shape == (len(simulate.NOISE_VALUES), len(simulate.Z0_VALUES))
    # the text around the numbers is what the command prints for these cells
    again = "\n\n".join([lines[0], (simulate.__doc__ or "").strip(),
                          simulate.format_table(cells["ortho"], "Scaled orthographic solver (Taylor), mean RMS in units:"),
                          simulate.format_table(cells["persp"], "Perspective solver with the true focal length, mean "
                                                                "RMS in units:")])
    for mine, theirs in zip(block.rstrip("\n").splitlines(), again.splitlines(), strict=True):
        if not re.match(r"\s+\d+ \|", mine):
            assert mine == theirs                       # the protocol, titles and headers, word for word
            continue
        for a, b in zip(mine.split("|")[1:], theirs.split("|")[1:], strict=True):   # ours / paper (ratio)
            ours_a, rest_a = a.split("/")
            ours_b, rest_b = b.split("/")
            assert ours_a == ours_b and rest_a.split("(")[0] == rest_b.split("(")[0], (mine, theirs)
            # the ratio was printed from the unrounded mean: within rounding of the one from 4 decimals
            assert abs(float(rest_a.split("(")[1].rstrip(") ")) - float(rest_b.split("(")[1].rstrip(") "))) <= 0.011
    for name, i, j in (("ortho", 0, 0), ("ortho", 4, 4), ("persp", 1, 2), ("persp", 3, 4)):
        got = simulate.cell(i, j, trials=100, seed=0, perspective_solver=name == "persp")
        assert abs(got - cells[name][i, j]) <= 5e-5, (name, i, j, got, cells[name][i, j])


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
