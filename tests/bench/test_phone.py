"""bench.phone, bench.subjects, bench.fit_presets and bench.tune_proportions on tiny synthetic data
(the suite never reads ../shared)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from bench import fit_presets, phone, subjects, tune_proportions
from bench.bvh import parse_bvh
from helpers import cmu_like_clip
from core.model import load_model


def test_body25_points_ride_on_their_bones_and_the_phone_camera_projects_them():
    motion = parse_bvh(cmu_like_clip(6))
    points = subjects.body25_points(motion)
    assert set(subjects.body25_order()) <= set(points) and "head_top" in points
    np.testing.assert_allclose(points["neck"], (points["left_shoulder"] + points["right_shoulder"]) / 2)
    # a virtual end site keeps its distance from its bone's joint in every frame
    gap = np.linalg.norm(points["left_heel"] - points["left_ankle"], axis=-1)
    np.testing.assert_allclose(gap, gap[0], rtol=1e-9)
    view = subjects.phone_view(points, 3.0, 30.0)
    assert view.focal == pytest.approx(26 / np.hypot(36, 24) * np.hypot(1080, 1920))
    for name in ("neck", "left_ankle"):         # the pinhole's projection, recomputed here
        c = view.camera[name]
        np.testing.assert_allclose(view.pixels[name][:, 0], 540 + view.focal * c[:, 0] / -c[:, 2])
        np.testing.assert_allclose(view.pixels[name][:, 1], 960 - view.focal * c[:, 1] / -c[:, 2])
    pelvis = view.camera["mid_hip"].mean(0)
    assert np.linalg.norm(pelvis) == pytest.approx(3.0, rel=1e-9)


def test_the_phone_bench_runs_and_prints_every_line(tmp_path):
    path = tmp_path / "clip.bvh"
    path.write_text(cmu_like_clip(60))
    text = phone.run(str(path), every=2)
    for words in ("single photo, true near ends and lengths: orthographic", "focal known",
                  "series end to end, estimated from the series lengths", "mean relative error per segment",
                  "-frame series (every frame of the clip, one camera)"):
        assert words in text


def _corpus(path, rng):
    joints = ["pelvis", "left_hip", "left_knee", "left_ankle", "left_toe", "right_hip", "right_knee", "right_ankle",
              "right_toe", "spine", "chest", "neck", "head", "left_clavicle", "left_shoulder", "left_elbow",
              "left_wrist", "right_clavicle", "right_shoulder", "right_elbow", "right_wrist"]
    base = {"left_hip": (0.1, 1.0, 0), "right_hip": (-0.1, 1.0, 0), "left_knee": (0.1, 0.55, 0),
            "right_knee": (-0.1, 0.55, 0), "left_ankle": (0.1, 0.1, 0), "right_ankle": (-0.1, 0.1, 0),
            "left_shoulder": (0.2, 1.5, 0), "right_shoulder": (-0.2, 1.5, 0), "left_elbow": (0.2, 1.2, 0.1),
            "right_elbow": (-0.2, 1.2, 0.1), "left_wrist": (0.2, 0.95, 0.2), "right_wrist": (-0.2, 0.95, 0.2)}
    clips = {}
    for c in range(3):
        poses = np.zeros((40, len(joints), 3), np.float32)
        for name, p in base.items():
            poses[:, joints.index(name)] = np.array(p) + rng.normal(0, 0.02, (40, 3))
        clips[f"clip_00{c}_01"] = poses
    np.savez(path, joints=np.array(joints), clips=np.array(list(clips)), **clips)
    return base


def test_fit_presets_measures_joint_centres_in_the_presets_units(tmp_path):
    path = tmp_path / "corpus.npz"
    _corpus(path, np.random.default_rng(1))
    fitted = fit_presets.measure(str(path))
    # limbs about 0.3 + 0.25 + 0.45 + 0.45 = 1.45 m map onto Winter's 82.3; hips 0.2 m apart
    assert fitted["hip_width"] == pytest.approx(0.2 * 82.3 / 1.45, rel=0.05)
    assert fitted["shoulder_width"] == pytest.approx(0.4 * 82.3 / 1.45, rel=0.05)
    assert fitted["poses"] == 120


def test_the_shipped_presets_carry_the_fitted_girdles_and_say_where_from():
    for name, halves in (("body25", True), ("coco17", False), ("mediapipe_pose", False)):
        model = load_model(name)
        hips = (model.segment("left_pelvic_girdle").length * 2 if halves else model.segment("pelvic_girdle").length)
        assert hips == pytest.approx(10.74, abs=0.02)
        assert "fitted to joint centres" in json.dumps(model.to_dict())


def test_tune_proportions_ranks_every_setting(tmp_path):
    path = tmp_path / "corpus.npz"
    _corpus(path, np.random.default_rng(2))
    lines = tune_proportions.run(str(path)).splitlines()
    assert len(lines) == 1 + len(tune_proportions.PERCENTILES) * len(tune_proportions.WINDOWS)
    errors = [float(line.split(": ")[1].split(" %")[0]) for line in lines[1:]]
    assert errors == sorted(errors)                      # best first
