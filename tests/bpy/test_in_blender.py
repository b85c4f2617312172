"""The built extension inside real Blender builds (bpy as a module): 4.2 LTS and 5.0.

Each bpy venv made by ``tools/setup.sh`` runs ``tests/blender/in_blender.py``: install the
zip into a temporary extensions repository, enable, run the bundled core on the sample,
disable and enable again.  The core's answer inside Blender (with Blender's numpy) must
equal the development venv's.
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

from blender_checks import (check_camera, check_detect, check_first_hour, check_refusals, check_series,
                            check_single_photo, detect_inputs)
from helpers import BPY_PYTHONS as PYTHONS, ROOT
import core
from core.solve.reconstruct import parse_points, reconstruct

SAMPLE = ROOT / "samples" / "taylor_pose.json"
#: The operators without UNDO, and why (every other operator must have it)
CHANGES_NOTHING_UNDOABLE = {
    "photo_pose.jump_to_flag": "it only sets the current frame, which Blender's undo never restores",
    "photo_pose.export_animation": "it writes a file and leaves the scene as it was",
    "photo_pose.save_map": "it writes a preset file and leaves the scene as it was",
}


def test_both_blender_builds_are_configured():
    # the suite must exercise the oldest (4.2 LTS), 4.5 LTS (slotted actions) and the newest (5.0) bpy
    # a guard: it fails (never skips) when the venvs are not configured, or the whole tier did not run
    assert PYTHONS, "PHOTOPOSE_BPY_PYTHONS not set: the bpy tier did not run; run the suite with tools/test.sh"
    versions = sorted(Path(p).parent.parent.name for p in PYTHONS)
    assert versions == [".venv-bpy-4.2.0", ".venv-bpy-4.5.15", ".venv-bpy-5.0.1"]


@pytest.mark.parametrize("python", PYTHONS or [None], ids=lambda p: Path(p).parent.parent.name if p else "none")
def test_installed_extension_runs_its_core_and_unregisters_cleanly(python, extension_zip, tmp_path):
    if python is None:
        pytest.skip("no bpy venv configured (PHOTOPOSE_BPY_PYTHONS): run the suite with tools/test.sh")
    out = subprocess.run([python, str(ROOT / "tests" / "blender" / "in_blender.py"), str(extension_zip),
                          str(tmp_path / "user"), str(SAMPLE)], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    assert "Traceback" not in out.stderr, out.stderr[-2000:]
    line = next(l for l in out.stdout.splitlines() if l.startswith("RESULT "))
    report = json.loads(line[len("RESULT "):])
    assert report["install"] == ["FINISHED"]
    assert report["enabled"] == [True, True] and report["reenabled"] == [True, True]
    assert report["after_disable"] == [] and report["after_second_disable"] == []
    assert report["draw_handlers_removed"] and report["draw_handler_left_behind"] is False
    assert report["keys_enabled"] == ["Object Mode: photo_pose.flip_near_end F",
                                      "Pose: photo_pose.flip_near_end F"]   # F flips the selected segment
    assert report["keys_after_disable"] == []
    assert report["app_handlers_enabled"] and report["app_handlers_after_disable"] == [], report
    assert (report["scene_props_before"], report["scene_props"], report["scene_props_after_disable"]) == \
        (False, True, False)
    assert report["numpy"].startswith("1.26")        # what Blender 4.2-5.0 ship
    assert report["typed_error"] == "ScaleError"
    assert len(report["empty_scene"]) == 28               # every operator the extension has
    for name, outcome in report["empty_scene"].items():   # nothing to act on: unavailable or an error
        assert outcome in (["poll"], ["ERROR"], ["CANCELLED"]), (name, outcome)
        assert report["empty_scene_unchanged"][name], name   # and the scene exactly as it was
    # every operator that changes the scene has UNDO: without it Blender pushes no undo step, and
    # Ctrl+Z then undoes the step before (the real-window undo test drives them as the UI does)
    options = report["operator_options"]
    assert sorted(n.split(".")[1] for n in options) == sorted(report["empty_scene"])
    for name, flags in options.items():
        if name in CHANGES_NOTHING_UNDOABLE:
            assert "UNDO" not in flags, (name, CHANGES_NOTHING_UNDOABLE[name])
        else:
            assert "UNDO" in flags and "REGISTER" in flags, (name, flags)

    doc = json.loads(SAMPLE.read_text())
    model = core.load_model(doc["model"])
    here = reconstruct(model, parse_points(model, doc["points"]), s="min", near="auto").frame(0)
    there = report["frame"]
    assert there["near"] == here["near"] and there["inferred"] == here["inferred"]
    assert there["s"] == pytest.approx(here["s"], rel=1e-12)
    got = np.array([there["joints"][n] for n in model.joints])
    want = np.array([here["joints"][n] for n in model.joints])
    assert np.abs(got - want).max() < 1e-9 * model.height


def _script_result(python: str, script: str, *args, cwd=None) -> dict:
    """Run ``tests/blender/SCRIPT ARGS...`` in ``python`` (a bpy venv): it must exit 0 with no
    traceback on stderr; its one ``RESULT {json}`` line, parsed."""
    out = subprocess.run([python, str(ROOT / "tests" / "blender" / script), *map(str, args)], capture_output=True,
                         text=True, timeout=600, cwd=cwd)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    assert "Traceback" not in out.stderr, out.stderr[-3000:]
    return json.loads(next(l for l in out.stdout.splitlines() if l.startswith("RESULT "))[len("RESULT "):])


@pytest.mark.parametrize("python", PYTHONS or [None], ids=lambda p: Path(p).parent.parent.name if p else "none")
def test_single_photo_end_to_end(python, extension_zip, tmp_path):
    """add photo -> import keypoints -> auto near ends -> create rig, the slider, save/reload, bad input."""
    if python is None:
        pytest.skip("no bpy venv configured (PHOTOPOSE_BPY_PYTHONS): run the suite with tools/test.sh")
    check_single_photo(_script_result(python, "e2e_single_photo.py", extension_zip, tmp_path, SAMPLE))


@pytest.mark.parametrize("python", PYTHONS or [None], ids=lambda p: Path(p).parent.parent.name if p else "none")
def test_the_first_hour_on_the_factory_scene(python, extension_zip, tmp_path):
    """#14 as state: the photo clear of the default cube, the rig's name, s / s_min, typed names,
    ranked choices with a hidden joint, what a flip did, a model switch, the tool's Numpad keys."""
    if python is None:
        pytest.skip("no bpy venv configured (PHOTOPOSE_BPY_PYTHONS): run the suite with tools/test.sh")
    check_first_hour(_script_result(python, "e2e_first_hour.py", extension_zip, tmp_path, SAMPLE))


@pytest.mark.parametrize("python", PYTHONS or [None], ids=lambda p: Path(p).parent.parent.name if p else "none")
def test_refused_calls_leave_the_scene_as_it_was(python, extension_zip, tmp_path):
    """On a posed figure: operators refused (the photo deleted, a boneless rig, exports to a folder,
    nothing, /proc) and property values refused (NaN, infinity, a mesh as the rig) change nothing."""
    if python is None:
        pytest.skip("no bpy venv configured (PHOTOPOSE_BPY_PYTHONS): run the suite with tools/test.sh")
    check_refusals(_script_result(python, "e2e_refusals.py", extension_zip, tmp_path, SAMPLE, cwd=tmp_path))


@pytest.mark.parametrize("python", PYTHONS or [None], ids=lambda p: Path(p).parent.parent.name if p else "none")
def test_real_camera_end_to_end(python, extension_zip, tmp_path):
    """A phone photo's EXIF lens -> a perspective camera -> the rig on the markers through it; the
    lens setting; a damaged EXIF; the batch with --photo/--lens/--focal in perspective."""
    if python is None:
        pytest.skip("no bpy venv configured (PHOTOPOSE_BPY_PYTHONS): run the suite with tools/test.sh")
    out = subprocess.run([python, str(ROOT / "tests" / "blender" / "e2e_camera.py"), str(extension_zip),
                          str(tmp_path)], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    assert "Traceback" not in out.stdout + out.stderr, (out.stdout + out.stderr)[-3000:]
    check_camera(json.loads(next(l for l in out.stdout.splitlines() if l.startswith("RESULT "))[len("RESULT "):]))


@pytest.mark.parametrize("python", PYTHONS or [None], ids=lambda p: Path(p).parent.parent.name if p else "none")
def test_detect_joints_end_to_end(python, extension_zip, tmp_path):
    """Detect Joints: markers where the real MediaPipe finds the person (a JPEG, a grey PNG, RGBA,
    16-bit), refusals that change nothing, Pick Person, a tracked series, a movie, the batch --photos."""
    if python is None:
        pytest.skip("no bpy venv configured (PHOTOPOSE_BPY_PYTHONS): run the suite with tools/test.sh")
    inputs = tmp_path / "inputs.json"
    inputs.write_text(json.dumps(detect_inputs(tmp_path)))
    out = subprocess.run([python, str(ROOT / "tests" / "blender" / "e2e_detect.py"), str(extension_zip),
                          str(tmp_path), str(inputs)], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    assert "Traceback" not in out.stdout + out.stderr, (out.stdout + out.stderr)[-3000:]
    fixture = json.loads((ROOT / "tests" / "core" / "data" / "blazepose_reference.json").read_text())
    check_detect(json.loads(next(l for l in out.stdout.splitlines() if l.startswith("RESULT "))[len("RESULT "):]),
                 fixture)


def test_blender_bench_script_runs():
    """tools/bench_blender.py keeps working (it prints timings; nothing is asserted about them)."""
    python = next((p for p in PYTHONS if "5.0.1" in p), None)
    if python is None:
        pytest.skip("no bpy 5.0.1 venv configured (PHOTOPOSE_BPY_PYTHONS): run the suite with tools/test.sh")
    out = subprocess.run([python, str(ROOT / "tools" / "bench_blender.py")], capture_output=True, text=True,
                         timeout=300, cwd=ROOT)
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    assert "one update (solve + re-pose): median" in out.stdout and "core solve alone" in out.stdout


WALK = ROOT / "samples" / "walk"


@pytest.mark.parametrize("python", PYTHONS or [None], ids=lambda p: Path(p).parent.parent.name if p else "none")
def test_photo_series_end_to_end(python, extension_zip, tmp_path):
    """The batch command, re-baking, bad input, cancelling, and the series UI path (import a folder,
    scrub, override a near end, Solve & Bake, export, save and reload)."""
    if python is None:
        pytest.skip("no bpy venv configured (PHOTOPOSE_BPY_PYTHONS): run the suite with tools/test.sh")
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    out = subprocess.run([python, str(ROOT / "tests" / "blender" / "e2e_series.py"), str(extension_zip),
                          str(tmp_path / "user"), str(WALK), str(out_dir)], capture_output=True, text=True,
                         timeout=600, cwd=ROOT / "tests" / "blender")
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    assert "Traceback" not in out.stdout + out.stderr, (out.stdout + out.stderr)[-3000:]
    check_series(json.loads(next(l for l in out.stdout.splitlines() if l.startswith("RESULT "))[len("RESULT "):]))


def test_demo_series_runs_and_reports_its_accuracy(extension_zip, tmp_path):
    """tools/demo_series.py (the README's main job) writes its files and prints the accuracy."""
    python = next((p for p in PYTHONS if "5.0.1" in p), None)
    if python is None:
        pytest.skip("no bpy 5.0.1 venv configured (PHOTOPOSE_BPY_PYTHONS): run the suite with tools/test.sh")
    out = subprocess.run([python, str(ROOT / "tools" / "demo_series.py"), str(extension_zip), "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    assert "Traceback" not in out.stdout + out.stderr
    for name in ("walk.blend", "walk_orthographic.blend", "walk.bvh", "overlay_0000.png", "overlay_0020.png",
                 "novel_view.png"):
        assert (tmp_path / name).stat().st_size > 0, name
    # the lens is read from the first photo's EXIF; accuracy with and without it
    assert "camera: 26 mm (35 mm equiv.), from the photo's EXIF: focal length 408 px on 480 x 480" in out.stdout
    assert "camera: no lens given: scaled orthography" in out.stdout
    # the accuracy it prints, as measured (bpy 5.0.1, numpy 1.26.4; the README quotes these): a change
    # of the solve, the prior, the lens or the pipeline moves them -- if it is an improvement,
    # measure again and update them here and in the README
    assert "joint RMS with the lens (read from walk_000000000000.png's EXIF): mean 11.0 cm, median 11.1 cm, " \
           "worst 17.4 cm (frame 26)" in out.stdout, out.stdout[-3000:]
    assert "joint RMS without it (scaled orthography):     mean 11.9 cm, median 11.5 cm, worst 17.0 cm" \
        in out.stdout, out.stdout[-3000:]
    assert "near ends right: 76.9% with continuity across frames, 76.7% with every frame on its own" in out.stdout
    assert "inferred joints: left_elbow (frame 20)" in out.stdout and "flagged frames: 5 (2 near-end flips)" in out.stdout
    worst = float(out.stdout.split("onto the detected keypoints: worst ")[1].split(" px")[0])
    assert worst < 0.5                        # the keyed rig meets the keypoints through the lens


def test_series_bench_script_runs():
    """tools/bench_series.py keeps working on a short series (it prints timings; nothing is asserted)."""
    python = next((p for p in PYTHONS if "5.0.1" in p), None)
    if python is None:
        pytest.skip("no bpy 5.0.1 venv configured (PHOTOPOSE_BPY_PYTHONS): run the suite with tools/test.sh")
    out = subprocess.run([python, str(ROOT / "tools" / "bench_series.py"), "--frames", "300", "--insert-frames", "30",
                          "--edit-frames", "100"], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    assert "end to end:" in out.stdout and "keyframe_insert per frame" in out.stdout and "ratio" in out.stdout
    assert out.stdout.count("a flip keyed again at once") == 2, out.stdout[-2000:]
    assert "(keyed again at once: scene frames 4" in out.stdout       # smoothing 2: frames 44-56 of 100
