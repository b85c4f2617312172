"""``python3 -m core`` (core.cli): reconstruct, models; bad input exits 2 with a message; tools/demo.py."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from helpers import ROOT, project, random_pose, true_near
import core
from core.cli import parse_scale
from core.errors import InputError
from core.solve import solver


def run(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "core", *args], cwd=cwd, capture_output=True, text=True)


def _exact_case(tmp_path: Path, seed: int = 3):
    """An exact orthographic projection of a random Taylor pose, with its s and near ends."""
    model = core.load_model("taylor_human")
    rng = np.random.default_rng(seed)
    truth = random_pose(model, rng)
    s = 7.5
    pixels = project(model, truth, s) + np.array([300.0, 400.0])
    near = true_near(model, truth)
    low = float(solver.s_min(model, solver.image_plane(model, pixels[None]))[0][0])
    assert s >= low
    doc = {"model": "taylor_human",
           "points": {n: [float(u), float(v)] for n, (u, v) in zip(model.observed, pixels)},
           "near": solver.near_to_dict(model, near)}
    path = tmp_path / "in.json"
    path.write_text(json.dumps(doc))
    return model, truth, s, path


def test_reconstruct_reproduces_an_exact_pose_given_true_s_and_near(tmp_path):
    model, truth, s, path = _exact_case(tmp_path)
    out = run("reconstruct", str(path), "--s", repr(s), "--near", "given")
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    got = np.array([doc["joints"][n] for n in model.joints])
    expected = truth.copy()
    expected[:, :2] += np.array([300.0, -400.0]) / s  # the image offset, in model units
    expected[:, 2] -= expected[model.joint_index(model.root), 2]
    assert np.abs(got - expected).max() < 1e-6 * model.height
    assert doc["s"] == pytest.approx(s)
    assert set(doc) >= {"s", "s_min", "joints", "near", "inferred"}
    assert doc["inferred"] == []


def test_reconstruct_defaults_and_scale_policies(tmp_path):
    model, truth, s, path = _exact_case(tmp_path)
    at_min = json.loads(run("reconstruct", str(path)).stdout)
    assert at_min["s"] == pytest.approx(at_min["s_min"])
    tall = json.loads(run("reconstruct", str(path), "--s", "height:700").stdout)
    assert tall["s"] == pytest.approx(10.0)
    parallel = json.loads(run("reconstruct", str(path), "--s", "parallel:" + at_min["limiting_segment"]).stdout)
    assert parallel["s"] == pytest.approx(at_min["s_min"])
    auto = json.loads(run("reconstruct", str(path), "--near", "auto").stdout)
    assert "plausibility_penalty" in auto


def test_reconstruct_with_a_focal_length_uses_the_perspective_solver(tmp_path):
    _, _, s, path = _exact_case(tmp_path)
    out = run("reconstruct", str(path), "--focal", "1e9", "--s", repr(s), "--near", "given")
    ortho = run("reconstruct", str(path), "--s", repr(s), "--near", "given")
    a, b = json.loads(out.stdout), json.loads(ortho.stdout)
    assert a["focal"] == 1e9
    # a very long lens is orthographic; x, y differ only by the principal-point offset
    za = np.array([a["joints"][n][2] for n in a["joints"]])
    zb = np.array([b["joints"][n][2] for n in b["joints"]])
    assert np.abs(za - zb).max() < 1e-3


def test_reconstruct_infers_a_missing_joint(tmp_path):
    model, _, _, path = _exact_case(tmp_path)
    doc = json.loads(path.read_text())
    doc["points"]["left_elbow"] = None
    path.write_text(json.dumps(doc))
    out = run("reconstruct", str(path), "--near", "auto")
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["inferred"] == ["left_elbow"]


def test_low_confidence_points_are_missing_and_inferred(tmp_path):
    model, _, _, path = _exact_case(tmp_path)
    doc = json.loads(path.read_text())
    doc["points"] = {n: p + [0.9] for n, p in doc["points"].items()}
    doc["points"]["right_knee"][2] = 0.2
    path.write_text(json.dumps(doc))
    kept = json.loads(run("reconstruct", str(path), "--near", "auto").stdout)
    assert kept["inferred"] == []
    out = run("reconstruct", str(path), "--near", "auto", "--min-confidence", "0.5")
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["inferred"] == ["right_knee"]


def test_models_lists_every_preset():
    out = run("models")
    assert out.returncode == 0
    for name in core.preset_names():
        assert name in out.stdout


@pytest.mark.parametrize("content, args, expected", [
    ('{"model": "taylor_human", "points": {"left_elbow": [1, 2],}}', [], "line 1, column"),
    ('{\n  "model": "taylor_human",\n  "points": {\n    "left_knee": [1, 2\n  }\n}', [], "line 5"),
    ("", [], "empty"),
    ('{"model": "nobody", "points": {}}', [], "nobody"),
    ('{"model": "taylor_human", "points": {"left_tail": [1, 2]}}', [], "left_tail"),
    ('{"model": "taylor_human", "points": {"left_knee": [1, NaN]}}', [], "NaN"),
    ('{"model": "taylor_human", "points": {"left_knee": [1e300, 5]}}', [], "left_knee"),
    ('{"model": "taylor_human", "points": {}}', [], "no joint"),
    ('{"model": "taylor_human", "points": {"left_knee": [1, 2]}}', ["--near", "given"], "'near'"),
    ('[1, 2, 3]', [], "object"),
])
def test_bad_input_exits_2_with_a_message_and_no_stdout(tmp_path, content, args, expected):
    path = tmp_path / "bad.json"
    path.write_text(content)
    out = run("reconstruct", str(path), *args)
    assert out.returncode == 2
    assert out.stdout == ""
    assert expected in out.stderr
    assert "Traceback" not in out.stderr


def test_s_below_s_min_exits_2_naming_the_segment(tmp_path):
    _, _, _, path = _exact_case(tmp_path)
    at_min = json.loads(run("reconstruct", str(path)).stdout)
    out = run("reconstruct", str(path), "--s", repr(at_min["s_min"] * 0.9))
    assert out.returncode == 2 and out.stdout == ""
    assert at_min["limiting_segment"] in out.stderr
    clamped = json.loads(run("reconstruct", str(path), "--s", repr(at_min["s_min"] * 0.9), "--clamp").stdout)
    assert clamped["s"] == pytest.approx(at_min["s_min"])


def test_missing_file_and_bad_options_exit_2(tmp_path):
    out = run("reconstruct", str(tmp_path / "nope.json"))
    assert out.returncode == 2 and out.stdout == "" and "nope.json" in out.stderr
    out = run("reconstruct", str(tmp_path / "nope.json"), "--s", "tall")
    assert out.returncode == 2 and out.stdout == ""
    # a misspelt scale word on a valid input: exit 2 naming it, never a traceback
    path = _exact_case(tmp_path)[3]
    out = run("reconstruct", str(path), "--s", "tall")
    assert out.returncode == 2 and out.stdout == "" and "--s 'tall'" in out.stderr, out.stderr
    assert "Traceback" not in out.stderr and len(out.stderr.strip().splitlines()) == 1
    for text in ("fast", "height:", "height:tall", ""):
        with pytest.raises(InputError, match="--scale"):
            parse_scale(text, "--scale", ("min", "constant", "smoothed"))
    out = run("frobnicate")
    assert out.returncode == 2 and out.stdout == ""


def test_demo_script_prints_the_table_and_writes_the_plot(tmp_path):
    """tools/demo.py, the README's main job: table, ranked choices, accuracy, three-view PNG."""
    png = tmp_path / "demo.png"
    out = subprocess.run([sys.executable, str(ROOT / "tools" / "demo.py"), "--out", str(png)],
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert "left_elbow" in out.stdout and "most plausible near-end choices" in out.stdout
    assert "accuracy vs ground truth" in out.stdout
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"




def test_reconstruct_lists_ranked_alternatives_with_probabilities(tmp_path):
    model, truth, s, path = _exact_case(tmp_path)
    doc = json.loads(run("reconstruct", str(path), "--near", "auto", "--alternatives", "5").stdout)
    alternatives = doc["alternatives"]
    assert len(alternatives) == 5
    assert alternatives[0]["near"] == doc["near"]
    penalties = [a["penalty"] for a in alternatives]
    assert penalties == sorted(penalties)
    probabilities = [a["probability"] for a in alternatives]
    assert probabilities == sorted(probabilities, reverse=True) and 0 < sum(probabilities) <= 1 + 1e-6
    # the probabilities are exp(-penalty) normalized over every combination: ratios follow the penalties
    assert probabilities[1] / probabilities[0] == pytest.approx(np.exp(penalties[0] - penalties[1]), rel=1e-3)
    assert set(doc["confidence"]) == {seg.name for seg in model.tree}
    bad = run("reconstruct", str(path), "--alternatives", "0")
    assert bad.returncode == 0 and "alternatives" not in json.loads(bad.stdout)
    for bad_count in ("-2", "1001"):
        worse = run("reconstruct", str(path), "--alternatives", bad_count)
        assert worse.returncode == 2 and "--alternatives" in worse.stderr and not worse.stdout
