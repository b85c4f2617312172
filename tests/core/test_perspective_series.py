"""core.series.sequence with a focal length: every frame solved through the pinhole.  The checks
are the pinhole's own geometry, computed here: each located joint on the ray through its pixel,
every segment at its length, the root's depth, the truth at the true scale and near ends."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from helpers import FEW, HUMAN, random_pose, seeds, segment_lengths, true_near
from core.model import load_model
from core.series.sequence import reconstruct_series
from core.solve import perspective, solver
from core.solve.reconstruct import reconstruct

BODY25 = load_model("body25")


def pinhole(model, camera, focal, centre):
    """Pixels ``(F, n, 2)`` of camera-frame joints ``(F, J, 3)`` (camera at the origin, looking down -z)."""
    n = len(model.observed)
    depth = -camera[:, :n, 2]
    return np.stack([centre[0] + focal * camera[:, :n, 0] / depth, centre[1] - focal * camera[:, :n, 1] / depth], -1)


def scene(model, seed, frames, distance, moving=False):
    """Random poses of ``model`` in front of a pinhole, ``distance`` figure sizes away (``moving``:
    walking from 1.5x to 0.75x that distance)."""
    rng = np.random.default_rng(seed)
    size = model.figure_height
    poses = np.stack([random_pose(model, rng) for _ in range(frames)])
    depth = distance * size * (np.linspace(1.5, 0.75, frames) if moving else np.ones(frames))
    root = model.joint_index(model.root)
    camera = poses - poses[:, root:root + 1] + np.stack([rng.normal(0, 0.1 * size, frames),
                                                        rng.normal(0, 0.1 * size, frames), -depth], -1)[:, None]
    return camera


def near_maps(model, camera):
    flags = perspective.near_of(model, camera)
    return {f: {seg.name: (seg.b if flags[f, k] else seg.a) for k, seg in enumerate(model.tree)}
            for f in range(len(camera))}


def assert_on_rays(model, result, pixels, focal, centre, atol=1e-6):
    camera = result.joints.copy()
    camera[..., 2] -= result.depth[:, None]
    seen = pinhole(model, camera, focal, centre)
    located = ~np.isnan(pixels[result.frames][..., 0])
    assert np.abs(seen - pixels[result.frames])[located].max() < atol
    assert (camera[..., 2] < 0).all()                    # in front of the camera
    return camera


@pytest.mark.slow
@FEW
@given(seed=seeds, distance=st.floats(1.5, 8.0), moving=st.booleans(), model=st.sampled_from([HUMAN, BODY25]))
def test_every_frame_lies_on_its_rays_with_every_segment_at_its_length(seed, distance, moving, model):
    focal, centre = 1500.0, (540.0, 960.0)
    camera = scene(model, seed, 12, distance, moving)
    pixels = pinhole(model, camera, focal, centre)
    result = reconstruct_series(model, pixels, near_overrides=near_maps(model, camera), swaps="off", focal=focal,
                                principal=centre)
    assert len(result.frames) == 12 and result.focal == focal and result.principal == centre
    solved = assert_on_rays(model, result, pixels, focal, centre)
    scale = np.asarray(model.scale_mask)
    np.testing.assert_allclose(segment_lengths(model, solved)[:, scale], np.broadcast_to(
        model.lengths[scale], (12, scale.sum())), rtol=1e-7)
    assert (result.near == perspective.near_of(model, camera)).all()       # the overrides were kept
    assert not [f for f in result.flags if f.kind == "camera"]


@FEW
@given(seed=seeds, distance=st.floats(1.5, 6.0))
def test_at_the_true_scale_and_near_ends_the_truth_comes_back(seed, distance):
    model = BODY25                                   # the root (mid_hip) is a located joint: s = focal / its depth
    focal, centre = 1200.0, (500.0, 500.0)
    camera = scene(model, seed, 1, distance)
    pixels = pinhole(model, camera, focal, centre)
    root = model.joint_index(model.root)
    s_true = focal / -camera[0, root, 2]
    # the scan for s_min can step over a narrow feasible pocket (about 1 frame in 100 here)
    assume(perspective.s_min(model, pixels, focal, centre, perspective.near_of(model, camera))[0] <= s_true)
    result = reconstruct_series(model, pixels, near_overrides=near_maps(model, camera), swaps="off", focal=focal,
                                principal=centre, s=float(s_true))
    solved = assert_on_rays(model, result, pixels, focal, centre)
    np.testing.assert_allclose(solved, camera, atol=1e-6 * model.figure_height)
    np.testing.assert_allclose(result.depth, -camera[:, root, 2], rtol=1e-9)


def test_a_figure_walking_toward_the_camera_comes_nearer_in_depth():
    focal, centre = 1500.0, (540.0, 960.0)
    camera = scene(BODY25, 5, 20, 4.0, moving=True)
    pixels = pinhole(BODY25, camera, focal, centre)
    result = reconstruct_series(BODY25, pixels, near_overrides=near_maps(BODY25, camera), swaps="off", focal=focal,
                                principal=centre)
    assert_on_rays(BODY25, result, pixels, focal, centre)
    truth = -camera[:, BODY25.joint_index(BODY25.root), 2]
    # s = s_min: each frame's depth is the farthest feasible, so at or beyond the truth, and it follows it
    assert (result.depth >= truth * (1 - 1e-9)).all()
    assert np.corrcoef(result.depth, truth)[0, 1] > 0.95
    ortho = reconstruct_series(BODY25, pixels, near_overrides=near_maps(BODY25, camera), swaps="off")
    assert ortho.depth is None and ortho.focal is None


def test_hidden_joints_are_inferred_and_the_located_ones_stay_on_their_rays():
    focal, centre = 1500.0, (540.0, 960.0)
    camera = scene(HUMAN, 9, 10, 3.0)
    pixels = pinhole(HUMAN, camera, focal, centre)
    hand = HUMAN.observed.index("left_hand")
    pixels[::3, hand] = np.nan
    result = reconstruct_series(HUMAN, pixels, swaps="off", focal=focal, principal=centre)
    assert result.inferred[::3, HUMAN.joint_index("left_hand")].all()
    assert not result.inferred[1::3].any()
    assert_on_rays(HUMAN, result, pixels, focal, centre)


@FEW
@given(seed=seeds)
def test_a_hidden_middle_joint_leaves_the_located_ones_on_their_rays(seed):
    focal, centre = 1500.0, (540.0, 960.0)
    camera = scene(HUMAN, seed, 4, 2.5)
    pixels = pinhole(HUMAN, camera, focal, centre)
    pixels[1, HUMAN.observed.index("left_elbow")] = np.nan          # between two located joints
    result = reconstruct_series(HUMAN, pixels, swaps="off", focal=focal, principal=centre)
    assume(1 in result.frames and not [f for f in result.flags if f.kind == "camera"])
    assert result.inferred[list(result.frames).index(1), HUMAN.joint_index("left_elbow")]
    assert_on_rays(HUMAN, result, pixels, focal, centre, atol=1e-3)


def test_a_long_focal_length_is_the_orthographic_series():
    camera = scene(HUMAN, 2, 8, 3.0)
    flat = camera.copy()
    flat[..., 2] = 0.0
    pixels = pinhole(HUMAN, camera - np.array([0, 0, 1e7]), 1e9, (0.0, 0.0))   # telephoto from afar
    near = near_maps(HUMAN, camera)
    ortho = reconstruct_series(HUMAN, pixels, near_overrides=near, swaps="off")
    far = reconstruct_series(HUMAN, pixels, near_overrides=near, swaps="off", focal=1e9, principal=(0.0, 0.0))
    shift = far.joints - far.joints[:, :1] - (ortho.joints - ortho.joints[:, :1])
    assert np.abs(shift).max() < 1e-3 * HUMAN.figure_height


def test_single_photo_perspective_with_a_hidden_joint():
    focal, centre = 1500.0, (540.0, 960.0)
    camera = scene(HUMAN, 11, 1, 3.0)
    pixels = pinhole(HUMAN, camera, focal, centre)
    pixels[0, HUMAN.observed.index("right_hand")] = np.nan
    result = reconstruct(HUMAN, pixels, focal=focal, principal=centre)
    assert result.inferred[0, HUMAN.joint_index("right_hand")] and result.inferred[0].sum() == 1
    solved = result.joints.copy()
    solved[..., 2] -= result.depth[:, None]
    seen = pinhole(HUMAN, solved, focal, centre)
    located = ~np.isnan(pixels[..., 0])
    assert np.abs(seen - pixels)[located].max() < 1e-6
    assert result.principal == centre
    assert float(result.s[0]) == pytest.approx(float(result.s_min[0]))
    assert solver.as_points(HUMAN, pixels, allow_missing=True).shape == pixels.shape
