"""The committed demo series ``samples/walk`` (made by ``tools/make_series.py``) is consistent.

numpy only (no bpy): the keypoint files, the renders and ``truth.json`` agree with each other, and
the truth reprojected through the stored camera lands on the keypoints within the stated noise.
"""

from __future__ import annotations

import json
import struct

import numpy as np
import pytest

from helpers import ROOT
from core import load_model

SERIES = ROOT / "samples" / "walk"
FRAMES = 48
NOISE = 1.0 + 1e-3           # uniform [-1, 1] px, rounded to 0.001 px


@pytest.fixture(scope="module")
def truth() -> dict:
    return json.loads((SERIES / "truth.json").read_text())


def keypoints(name: str) -> np.ndarray:
    doc = json.loads((SERIES / name).read_text())
    assert doc["version"] == 1.3 and len(doc["people"]) == 1
    person = doc["people"][0]
    assert person["person_id"] == [-1]
    for key in ("face_keypoints_2d", "hand_left_keypoints_2d", "hand_right_keypoints_2d",
                "pose_keypoints_3d", "face_keypoints_3d", "hand_left_keypoints_3d",
                "hand_right_keypoints_3d"):
        assert person[key] == []
    return np.array(person["pose_keypoints_2d"], dtype=float).reshape(25, 3)


def project(camera: dict, points: np.ndarray) -> np.ndarray:
    M = np.array(camera["world_matrix"])
    pc = (points - M[:3, 3]) @ M[:3, :3]
    f = camera["focal_px"]
    cx, cy = camera["principal_point"]
    return np.stack([cx + f * pc[:, 0] / -pc[:, 2], cy - f * pc[:, 1] / -pc[:, 2]], axis=-1)


def test_files_are_there_with_openpose_names(truth):
    names = sorted(p.name for p in SERIES.glob("walk_*_keypoints.json"))
    assert names == [f"walk_{i:012d}_keypoints.json" for i in range(FRAMES)]
    images = sorted(p.name for p in SERIES.glob("walk_*.png"))
    assert images == [f"walk_{i:012d}.png" for i in range(FRAMES)]
    assert truth["frames"] == list(range(FRAMES)) and truth["fps"] == 24
    assert [f["frame"] for f in truth["per_frame"]] == truth["frames"]
    assert [f["keypoints"] for f in truth["per_frame"]] == names
    assert [f["image"] for f in truth["per_frame"]] == images
    assert (SERIES / "README.md").is_file()


def test_renders_have_the_camera_resolution_and_stay_small(truth):
    total = 0
    for f in truth["per_frame"]:
        data = (SERIES / f["image"]).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n"
        assert list(struct.unpack(">II", data[16:24])) == truth["camera"]["resolution"]
        total += len(data)
    total += sum(p.stat().st_size for p in SERIES.iterdir() if p.suffix != ".png")
    assert total < 2.2e6


def test_truth_reprojects_onto_the_keypoints_within_the_noise(truth):
    camera = truth["camera"]
    missing, errors = [], []
    for f in truth["per_frame"]:
        kp = keypoints(f["keypoints"])
        exact = project(camera, np.array(f["body25"]))
        for i in range(25):
            if kp[i, 2] == 0:
                assert kp[i, 0] == kp[i, 1] == 0
                missing.append({"frame": f["frame"], "body25_index": i})
                continue
            assert 0.6 <= kp[i, 2] <= 0.95
            errors.append(kp[i, :2] - exact[i])
    errors = np.array(errors)
    assert np.abs(errors).max() <= NOISE
    assert np.abs(errors).mean() > 0.3            # the noise is really there
    (und,) = truth["keypoints"]["undetected"]
    assert missing == [{"frame": und["frame"], "body25_index": und["body25_index"]}]
    assert truth["keypoints"]["order"][und["body25_index"]] == und["body25_name"]
    width, height = camera["resolution"]
    for f in truth["per_frame"]:
        px = project(camera, np.array(f["body25"]))
        assert (px > 5).all() and (px[:, 0] < width - 5).all() and (px[:, 1] < height - 5).all()


def test_truth_is_the_taylor_human_at_scale(truth):
    model = load_model("taylor_human")
    unit_m = truth["metres_per_model_unit"]
    assert unit_m == pytest.approx(truth["height_m"] / model.height)
    order = truth["keypoints"]["order"]
    mapping = truth["keypoints"]["taylor_to_body25"]
    assert set(mapping) == set(model.observed)
    assert truth["segments"] == {s.name: [s.a, s.b] for s in model.segments}
    M = np.array(truth["camera"]["world_matrix"])
    for f in truth["per_frame"]:
        J = {k: np.array(v) for k, v in f["joints"].items()}
        for seg in model.segments:
            assert np.linalg.norm(J[seg.b] - J[seg.a]) == pytest.approx(seg.length * unit_m, abs=1e-5)
        for mid, (a, b) in model.midpoints.items():
            assert np.allclose(J[mid], (J[a] + J[b]) / 2, atol=1e-6)
        for joint, name in mapping.items():
            assert np.allclose(J[joint], f["body25"][order.index(name)], atol=1e-6)
        for joint, name in truth["keypoints"]["midpoints"].items():
            assert np.allclose(J[joint], f["body25"][order.index(name)], atol=1e-6)
        cam = {k: (np.array(v) - M[:3, 3]) @ M[:3, :3] for k, v in f["joints"].items()}
        for k, v in f["joints_camera"].items():
            assert np.allclose(cam[k], v, atol=1e-5)
        for seg in model.segments:
            nearer = seg.b if cam[seg.b][2] > cam[seg.a][2] else seg.a
            assert f["near"][seg.name] == nearer
        assert f["s"] == pytest.approx(truth["camera"]["focal_px"] * unit_m / -cam["hip_center"][2])


def test_near_ends_change_across_the_clip(truth):
    """The turn and the gait make the depth order of some segments flip: a real series test."""
    flips = {name for name in truth["segments"]
             if len({f["near"][name] for f in truth["per_frame"]}) == 2}
    assert {"left_thigh", "right_thigh", "left_upper_arm", "right_upper_arm"} <= flips
