"""Segments that do not set the scale (``"scale": false``: the human presets' face and foot segments).

Their image length never raises ``s_min`` (Eq. 3 runs over the others); seen longer than ``s``
times their length they lie in the image plane (zero depth) while every other segment keeps its
length, and every joint still reprojects onto its pixel, orthographic and perspective alike.
Ground truth: ``helpers.random_pose`` projected by ``helpers.project``, then the face and foot
points pushed outward in the image (a detector's noise, a length the preset underestimates).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from helpers import SOME, assert_reprojects, project, random_pose, seeds
from core.errors import ModelError
from core.model import Model, load_model
from core.solve import perspective, solver
from core.solve.reconstruct import reconstruct

BODY25 = load_model("body25")
FREE = [k for k, seg in enumerate(BODY25.tree) if not seg.scale]


def test_the_human_presets_free_their_face_and_foot_segments_only():
    for name in ("body25", "coco17", "mediapipe_pose"):
        model = load_model(name)
        free = {seg.name for seg in model.tree if not seg.scale}
        assert free and all(n.startswith(("head_", "left_hand_", "right_hand_")) or
                            n.endswith(("_foot", "_heel_bone", "_toes")) for n in free)
        assert {"left_thigh", "spine", "left_forearm"}.isdisjoint(free)
    assert all(seg.scale for seg in load_model("taylor_human").tree)


def _stretched(seed: int, stretch: float):
    """A body25 pose, its pixels, and the pixels with every free segment's child pushed
    ``stretch`` times as far from its parent in the image."""
    rng = np.random.default_rng(seed)
    joints = random_pose(BODY25, rng)
    s = 3.0
    pixels = project(BODY25, joints, s)
    pushed = pixels.copy()
    for k in FREE:            # the free segments' children are leaves or toes: push them in turn
        seg = BODY25.tree[k]
        a, b = BODY25.observed.index(seg.a), BODY25.observed.index(seg.b)
        pushed[b] = pushed[a] + stretch * (pushed[b] - pushed[a])
    return joints, s, pixels, pushed


@SOME
@given(seed=seeds, stretch=st.floats(1.0, 3.0))
def test_free_segments_never_raise_s_min(seed, stretch):
    _, _, pixels, pushed = _stretched(seed, stretch)
    plane, moved = (solver.image_plane(BODY25, p[None]) for p in (pixels, pushed))
    low, limiting = solver.s_min(BODY25, moved)
    assert low[0] == pytest.approx(solver.s_min(BODY25, plane)[0][0], rel=1e-12)
    assert BODY25.tree[int(limiting[0])].scale
    # and by Eq. 3 directly, over the segments that set the scale
    extents = solver.segment_extents(BODY25, moved)[0]
    ratio = [extents[k] / seg.length for k, seg in enumerate(BODY25.tree) if seg.scale]
    assert low[0] == pytest.approx(max(ratio), rel=1e-12)


@SOME
@given(seed=seeds, stretch=st.floats(1.5, 3.0), factor=st.floats(1.0, 1.5), flags=st.integers(0, 2 ** 24 - 1))
def test_a_stretched_free_segment_lies_in_the_image_plane_and_all_joints_reproject(seed, stretch, factor, flags):
    _, _, _, pushed = _stretched(seed, stretch)
    plane = solver.image_plane(BODY25, pushed[None])
    s = solver.s_min(BODY25, plane)[0] * factor
    near = np.array([(flags >> k) & 1 for k in range(len(BODY25.tree))], dtype=bool)[None]
    joints = solver.solve(BODY25, plane, s, near)
    assert np.isfinite(joints).all()
    assert_reprojects(BODY25, joints, pushed[None], s, 1.0)
    lengths = np.linalg.norm(joints[0, BODY25.seg_b] - joints[0, BODY25.seg_a], axis=-1)
    extents = solver.segment_extents(BODY25, plane)[0] / s[0]
    for k, seg in enumerate(BODY25.tree):
        if seg.scale:
            assert lengths[k] == pytest.approx(seg.length, rel=1e-9)
        elif extents[k] > seg.length:           # too long for its length at this s: flat, as seen
            dz = joints[0, BODY25.seg_b[k], 2] - joints[0, BODY25.seg_a[k], 2]
            assert dz == pytest.approx(0.0, abs=1e-9) and lengths[k] == pytest.approx(extents[k], rel=1e-9)
        else:
            assert lengths[k] == pytest.approx(seg.length, rel=1e-9)


def test_reconstruct_at_s_min_with_a_stretched_face_keeps_the_body_exact():
    joints, s, pixels, pushed = _stretched(7, 2.0)
    plain = reconstruct(BODY25, pixels, s=s)
    stretched = reconstruct(BODY25, pushed, s=s)
    body = [BODY25.joint_index(n) for n in ("left_elbow", "right_knee", "neck", "mid_hip", "left_ankle")]
    np.testing.assert_allclose(stretched.joints[0, body], plain.joints[0, body], atol=1e-9)


def test_perspective_places_a_free_segment_that_cannot_reach_its_ray():
    rng = np.random.default_rng(3)
    joints = random_pose(BODY25, rng)
    camera = joints + np.array([0.0, 0.0, -800.0])
    focal, centre = 2000.0, (0.0, 0.0)
    pixels = np.stack([focal * camera[:len(BODY25.observed), 0] / -camera[:len(BODY25.observed), 2],
                       -focal * camera[:len(BODY25.observed), 1] / -camera[:len(BODY25.observed), 2]], -1)
    nose = BODY25.observed.index("nose")
    neck = BODY25.observed.index("neck")
    pixels[nose] = pixels[neck] + 3.0 * (pixels[nose] - pixels[neck])    # far beyond its length
    near = np.zeros((1, len(BODY25.tree)), dtype=bool)
    s = perspective.s_min(BODY25, pixels[None], focal, centre, near)
    out, ok = perspective.solve(BODY25, pixels[None], focal, centre, s * 1.01, near)
    assert ok.all() and np.isfinite(out).all()


@pytest.mark.parametrize("value", ["no", 0, None])
def test_a_scale_flag_must_be_a_boolean(value):
    data = load_model("chain").to_dict()
    data["segments"][0]["scale"] = value
    with pytest.raises(ModelError, match=f"segment '{data['segments'][0]['name']}' 'scale' must be true or false"):
        Model.from_dict(data)


def test_the_flag_round_trips_through_json():
    again = Model.from_dict(json.loads(json.dumps(BODY25.to_dict())))
    assert [seg.scale for seg in again.tree] == [seg.scale for seg in BODY25.tree]
    assert "scale" not in json.dumps(load_model("taylor_human").to_dict())
