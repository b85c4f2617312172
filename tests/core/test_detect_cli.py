"""The detector's output: MediaPipe JSON keypoints (core.detect.keypoints) read back by
core.keypoints.load onto every human preset, and ``python3 -m core detect`` (core.detect.command).

The joint maps are written out here from MediaPipe's documented landmark order, independently of
``core/keypoints/formats/mediapipe_pose33.json``: body25's neck and mid hip are the shoulders' and
hips' midpoints (confidence the lower of the two), its big toes the foot indices.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from helpers import MEDIAPIPE_LANDMARKS, ROOT
from core import keypoints, load_model
from core.cli import main
from core.errors import InputError
from core.detect import blazepose, tracking
from core.detect import keypoints as detected
from core.detect.images import read_png

Image = pytest.importorskip("PIL.Image")

WALK = ROOT / "samples" / "walk"
#: per preset, the joints that are not the landmark of the same name: a landmark, or a midpoint of two
SPECIAL = {
    "mediapipe_pose": {},
    "coco17": {},
    "taylor_human": {"left_hand": "left_wrist", "right_hand": "right_wrist", "left_foot": "left_ankle",
                     "right_foot": "right_ankle"},
    "body25": {"neck": ("left_shoulder", "right_shoulder"), "mid_hip": ("left_hip", "right_hip"),
               "left_big_toe": "left_foot_index", "right_big_toe": "right_foot_index",
               "left_small_toe": None, "right_small_toe": None},
}


def frame_path(frame: int) -> Path:
    return WALK / f"walk_{frame:012d}.png"


def expected_joints(pose, model_name: str) -> dict[str, tuple[float, float, float] | None]:
    """``{joint: (u, v, confidence)}`` in pixels, from the pose's landmarks by name."""
    where = {n: k for k, n in enumerate(MEDIAPIPE_LANDMARKS)}
    out = {}
    for joint in load_model(model_name).observed:
        source = SPECIAL[model_name].get(joint, joint)
        if source is None:
            out[joint] = None
        elif isinstance(source, tuple):
            a, b = where[source[0]], where[source[1]]
            u, v = (pose.points[a] + pose.points[b]) / 2
            out[joint] = (u, v, min(pose.visibility[a], pose.visibility[b]))
        else:
            k = where[source]
            out[joint] = (pose.points[k][0], pose.points[k][1], pose.visibility[k])
    return out


@pytest.fixture(scope="module")
def frames():
    return {k: np.asarray(Image.open(frame_path(k)).convert("RGB")) for k in (0, 1, 2)}


@pytest.fixture(scope="module")
def static(frames):
    """detect() of walk frames 0 and 2, each on its own."""
    return {k: blazepose.detect(frames[k]) for k in (0, 2)}


@pytest.fixture(scope="module")
def tracked(frames):
    return list(tracking.track([frames[k] for k in (0, 1, 2)]))


@pytest.fixture(scope="module")
def walk_dir(tmp_path_factory):
    folder = tmp_path_factory.mktemp("walk")
    for k in (0, 1, 2):
        shutil.copy(frame_path(k), folder / frame_path(k).name)
    return folder


# ====================================================================== the JSON document
@pytest.mark.parametrize("model_name", ["mediapipe_pose", "body25", "coco17", "taylor_human"])
def test_document_reads_back_onto_every_preset(tmp_path, static, model_name):
    doc = detected.document([detected.frame_entry(0, "/some/where/walk_0.png", (480, 480), static[0]),
                             detected.frame_entry(5, "nobody.png", (480, 480), None),
                             detected.frame_entry(7, "walk_2.png", (480, 480), static[2])])
    path = tmp_path / "keypoints.json"
    path.write_text(json.dumps(doc))
    series = keypoints.load(str(path), model=model_name)
    assert series.format == "mediapipe" and series.model.name == model_name
    assert list(series.frames) == [0, 7]                        # the frame with nobody is left out
    assert any("frame 5" in w for w in series.warnings)
    assert series.image_size == (480, 480)
    model = load_model(model_name)
    for row, pose in ((0, static[0]), (1, static[2])):
        want = expected_joints(pose, model_name)
        got = series.frame_points(row)
        from_pose = detected.joints(pose, model)
        for joint in model.observed:
            if want[joint] is None:
                assert got[joint] is None and joint not in from_pose, joint
                continue
            np.testing.assert_allclose(got[joint], want[joint], atol=1e-6, err_msg=joint)
            np.testing.assert_allclose(from_pose[joint], want[joint], atol=1e-9, err_msg=joint)
        assert set(from_pose) == {j for j in model.observed if want[j] is not None}


def test_frame_entry_fields(static):
    pose = static[0]
    entry = detected.frame_entry(12, "/a/b/photo_12.png", (600, 500), pose)   # not square: x by width
    assert entry["frame"] == 12 and entry["image"] == "photo_12.png"
    assert (entry["image_width"], entry["image_height"]) == (600, 500)
    (marks,) = entry["pose_landmarks"]
    assert len(marks) == 33
    got = np.array([[m["x"] * 600, m["y"] * 500, m["z"] * 600, m["visibility"], m["presence"]] for m in marks])
    np.testing.assert_allclose(got[:, :2], pose.points, atol=1e-9)
    np.testing.assert_allclose(got[:, 2], pose.depth, atol=1e-9)
    np.testing.assert_allclose(got[:, 3], pose.visibility)
    np.testing.assert_allclose(got[:, 4], pose.presence)
    np.testing.assert_allclose(entry["box"], pose.box, atol=5e-4)
    assert entry["score"] == pytest.approx(pose.score, abs=1e-6)
    json.dumps(entry, allow_nan=False)
    empty = detected.frame_entry(3, "x.png", (640, 480), None)
    assert empty["pose_landmarks"] == [] and "box" not in empty and "score" not in empty
    doc = detected.document([empty])
    assert doc["layout"] == "mediapipe_pose33" and doc["frames"] == [empty]


def test_a_document_with_nobody_in_it_is_refused_by_the_loader(tmp_path):
    path = tmp_path / "empty.json"
    path.write_text(json.dumps(detected.document([detected.frame_entry(0, "x.png", (64, 64), None)])))
    with pytest.raises(InputError, match="nobody"):
        keypoints.load(str(path))


# ====================================================================== python3 -m core detect
def _summary(capsys) -> tuple[dict, str]:
    out = capsys.readouterr()
    return json.loads(out.out), out.err


def test_detect_tracks_a_folder(tmp_path, capsys, walk_dir, static, tracked):
    out = tmp_path / "walk.json"
    assert main(["detect", str(walk_dir), "--out", str(out), "--quiet"]) == 0
    summary, err = _summary(capsys)
    assert err == ""
    assert (summary["photos"], summary["found"], summary["nobody"], summary["detector_runs"]) == (3, 3, 0, 1)
    assert summary["out"] == str(out)
    doc = json.loads(out.read_text())
    assert [f["frame"] for f in doc["frames"]] == [0, 1, 2]
    assert [f["image"] for f in doc["frames"]] == [frame_path(k).name for k in (0, 1, 2)]
    series = keypoints.load(str(out), model="mediapipe_pose")
    assert list(series.frames) == [0, 1, 2]
    for row, pose in enumerate(tracked):
        want = expected_joints(pose, "mediapipe_pose")
        got = series.frame_points(row)
        for joint in series.model.observed:
            np.testing.assert_allclose(got[joint], want[joint], atol=1e-6)
    first = expected_joints(static[0], "mediapipe_pose")          # frame 0 is a detection
    np.testing.assert_allclose(series.frame_points(0)["nose"], first["nose"], atol=1e-6)
    assert not list(tmp_path.glob("*.part"))


def test_detect_each_photo_on_its_own(tmp_path, capsys, walk_dir, static):
    out = tmp_path / "each.json"
    photos = [walk_dir / frame_path(k).name for k in (0, 2)]
    assert main(["detect", *map(str, photos), "--each", "--out", str(out)]) == 0
    summary, err = _summary(capsys)
    assert summary["detector_runs"] == 2 and summary["found"] == 2
    assert err.splitlines() == [f"{p}: person" for p in photos]   # one line per photo
    series = keypoints.load(str(out), model="body25")
    assert list(series.frames) == [0, 2]                           # the file names' numbers
    for row, k in enumerate((0, 2)):
        want = expected_joints(static[k], "body25")
        np.testing.assert_allclose(series.frame_points(row)["neck"], want["neck"], atol=1e-6)


def test_detect_smooth_and_box(tmp_path, capsys, walk_dir):
    plain, smooth, boxed = tmp_path / "plain.json", tmp_path / "smooth.json", tmp_path / "boxed.json"
    assert main(["detect", str(walk_dir), "--out", str(plain), "--fps", "24", "--quiet"]) == 0
    assert main(["detect", str(walk_dir), "--out", str(smooth), "--smooth", "--fps", "24", "--quiet"]) == 0
    assert main(["detect", str(walk_dir), "--out", str(boxed), "--box", "100,0,380,480", "--quiet"]) == 0
    capsys.readouterr()
    a, b, c = (keypoints.load(str(p), model="mediapipe_pose").points for p in (plain, smooth, boxed))
    np.testing.assert_allclose(b[0], a[0], atol=1e-9)                 # a run starts unfiltered
    moved = np.hypot(*(b[1:] - a[1:]).reshape(-1, 2).T)
    assert moved.max() > 1e-3 and moved.max() < 10.0                 # filtered, not thrown away
    assert c.shape == a.shape and np.nanmean(np.hypot(*(c - a).reshape(-1, 2).T)) < 5.0


def test_detect_writes_nobody_frames(tmp_path, capsys):
    folder = tmp_path / "mixed"
    folder.mkdir()
    Image.fromarray(np.full((480, 480, 3), 90, np.uint8)).save(folder / "a_blank.png")   # no person
    shutil.copy(frame_path(0), folder / "b_walk.png")
    out = tmp_path / "mixed.json"
    assert main(["detect", str(folder), "--out", str(out)]) == 0
    summary, err = _summary(capsys)
    assert (summary["photos"], summary["found"], summary["nobody"]) == (2, 1, 1)
    assert err.splitlines() == [f"{folder / 'a_blank.png'}: nobody", f"{folder / 'b_walk.png'}: person"]
    doc = json.loads(out.read_text())
    assert [len(f["pose_landmarks"]) for f in doc["frames"]] == [0, 1]
    series = keypoints.load(str(out))
    assert list(series.frames) == [1]


def _refusal_cases(tmp_path: Path) -> dict[str, list[str]]:
    photo = tmp_path / "walk_000000000000.png"
    shutil.copy(frame_path(0), photo)
    jpeg = tmp_path / "photo.jpg"
    Image.open(photo).save(jpeg, format="JPEG")
    (tmp_path / "outdir").mkdir()
    (tmp_path / "jpegs").mkdir()
    Image.open(photo).save(tmp_path / "jpegs" / "one.jpg", format="JPEG")
    out = str(tmp_path / "out.json")
    return {
        "out is an input": [str(photo), "--out", str(photo)],
        "out is a folder": [str(photo), "--out", str(tmp_path / "outdir")],
        "out in a missing folder": [str(photo), "--out", str(tmp_path / "nowhere" / "out.json")],
        "missing input": [str(tmp_path / "missing.png"), "--out", out],
        "a JPEG": [str(jpeg), "--out", out],
        "a folder without PNG": [str(tmp_path / "jpegs"), "--out", out],
        "box of three numbers": [str(photo), "--out", out, "--box", "1,2,3"],
        "box not numbers": [str(photo), "--out", out, "--box", "a,b,c,d"],
        "box x1 <= x0": [str(photo), "--out", out, "--box", "50,0,50,100"],
        "box y1 <= y0": [str(photo), "--out", out, "--box", "0,100,50,20"],
    }


MESSAGES = {"out is an input": "one of the photos", "out is a folder": "folder", "out in a missing folder":
            "does not exist", "missing input": "no such", "a JPEG": "PNG", "a folder without PNG": "PNG",
            "box of three numbers": "--box", "box not numbers": "--box", "box x1 <= x0": "X1 > X0",
            "box y1 <= y0": "Y1 > Y0"}


@pytest.mark.parametrize("case", list(MESSAGES))
def test_detect_refuses_bad_arguments_and_writes_nothing(tmp_path, capsys, case):
    args = _refusal_cases(tmp_path)[case]
    before = {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    assert main(["detect", *args]) == 2
    out = capsys.readouterr()
    assert out.out == ""
    lines = out.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), out.err
    assert MESSAGES[case] in lines[0]
    after = {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    assert after == before                                   # nothing written, nothing changed


def test_python_m_core_detect(tmp_path):
    photo = tmp_path / "walk_000000000001.png"
    shutil.copy(frame_path(1), photo)
    out = tmp_path / "one.json"
    done = subprocess.run([sys.executable, "-m", "core", "detect", str(photo), "--out", str(out), "--quiet"],
                          cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["found"] == 1
    series = keypoints.load(str(out), model="taylor_human")
    assert list(series.frames) == [1] and not np.isnan(series.points).any()
    # the PNG reader gives the detector the pixels Pillow decodes
    np.testing.assert_array_equal(read_png(str(photo)), np.asarray(Image.open(photo).convert("RGB")))


def test_detect_tracks_only_photos_of_one_size_and_warns_on_mixed_sizes_with_each(tmp_path, capsys):
    from PIL import Image

    folder = tmp_path / "mixed"
    folder.mkdir()
    shutil.copy(frame_path(0), folder / "a_0.png")
    Image.open(frame_path(1)).resize((240, 240)).save(folder / "b_1.png")
    out = tmp_path / "mixed.json"
    assert main(["detect", str(folder), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "2 different sizes (240x240, 480x480)" in err and "--each" in err and not out.exists()
    assert main(["detect", str(folder), "--out", str(out), "--quiet", "--each"]) == 0
    err = capsys.readouterr().err
    assert "warning: the photos have 2 different sizes" in err
    assert len(json.loads(out.read_text())["frames"]) == 2


def test_detect_writes_a_landscape_photos_size_and_joints_as_they_are(tmp_path, capsys):
    """A non-square photo (the walk frame cropped to 480 x 360): the written frame says 480 x 360,
    the loader reads that size back, and the joints are the ones found on the crop itself."""
    from PIL import Image

    folder = tmp_path / "landscape"
    folder.mkdir()
    crop = np.asarray(Image.open(frame_path(0)).convert("RGB"))[60:420]       # 360 rows, 480 columns
    Image.fromarray(crop).save(folder / "wide_0.png")
    out = tmp_path / "wide.json"
    assert main(["detect", str(folder), "--out", str(out), "--quiet"]) == 0
    capsys.readouterr()
    (frame,) = json.loads(out.read_text())["frames"]
    assert (frame["image_width"], frame["image_height"]) == (480, 360)
    series = keypoints.load(str(out), model="mediapipe_pose")
    assert tuple(series.image_size) == (480, 360)
    want = blazepose.detect(read_png(folder / "wide_0.png"))
    assert want is not None
    got = series.frame_points(0)
    for joint in ("nose", "left_shoulder", "right_hip"):
        k = MEDIAPIPE_LANDMARKS.index(joint)
        np.testing.assert_allclose(got[joint][:2], want.points[k], atol=1e-3)


# ====================================================================== which unsure joints stay hidden
from hypothesis import given, settings, strategies as st  # noqa: E402

from core.solve.occlusion import inferable  # noqa: E402


@pytest.mark.parametrize("name", ["body25", "mediapipe_pose", "coco17", "taylor_human"])
def test_unsure_joints_stay_hidden_only_as_far_as_they_can_be_inferred(name):
    model = load_model(name)
    n = len(model.observed)
    sure = np.ones(n)
    assert not detected.hidden(model, sure, 0.5).any()
    # the root (or a hip the root is the midpoint of) under the threshold: shown again, it is needed
    needed = model.root if model.root in model.observed else "left_hip"
    unsure = sure.copy()
    unsure[model.observed.index(needed)] = 0.1
    assert not detected.hidden(model, unsure, 0.5).any()
    # an unsure knee alone is inferred between hip and ankle
    knee = model.observed.index("left_knee")
    unsure = sure.copy()
    unsure[knee] = 0.2
    assert detected.hidden(model, unsure, 0.5).tolist() == [j == knee for j in range(n)]


@settings(max_examples=60, deadline=None)
@given(st.sampled_from(["body25", "mediapipe_pose", "coco17", "taylor_human"]), st.data())
def test_hidden_joints_always_leave_a_frame_the_core_can_solve(name, data):
    model = load_model(name)
    n = len(model.observed)
    confidence = np.array(data.draw(st.lists(st.floats(0, 1), min_size=n, max_size=n)))
    missing = detected.hidden(model, confidence, 0.5)
    assert inferable(model, missing)
    assert not (missing & (confidence >= 0.5)).any()            # a sure joint is never hidden
    shown_unsure = confidence[~missing & (confidence < 0.5)]
    hidden_unsure = confidence[missing]
    if len(shown_unsure) and len(hidden_unsure):               # the surest unsure ones are shown first
        assert shown_unsure.min() >= hidden_unsure.max()
