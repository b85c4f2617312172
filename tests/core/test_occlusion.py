"""core.solve.occlusion: hidden joints are inferred keeping the lengths and the seen pixels; at the
default scale s = "min" leaves room for the hidden joint to reach; what cannot be inferred is named."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from helpers import (HUMAN, SOME, Truth, assert_lengths, chain_dict, chain_model, make_truth, random_pose,
                     truths)
from core import Model, errors
from core.errors import InferenceError
from core.solve import occlusion, solver
from core.solve.reconstruct import reconstruct


def _stretched_arm() -> np.ndarray:
    """Shoulder and hand far apart in the image: only a large s lets the hidden elbow reach."""
    pixels = np.array([[300.0, 100], [0, 0], [300 + 280.0, 100],   # left arm: elbow hidden
                       [200, 100], [180, 180], [170, 250],
                       [280, 250], [285, 350], [290, 450],
                       [220, 250], [215, 350], [210, 450]])
    pixels[1] = np.nan
    return pixels


def test_reach_s_min_is_the_gap_over_the_two_segments():
    pixels = _stretched_arm()
    plane = solver.image_plane(HUMAN, pixels[None])
    assert occlusion.reach_s_min(HUMAN, plane)[0] == pytest.approx(280.0 / (15 + 14))
    assert solver.s_min(HUMAN, plane)[0][0] < 280.0 / 29  # the seen segments alone allow less


def test_default_scale_places_a_hidden_elbow_across_a_wide_gap():
    r = reconstruct(HUMAN, _stretched_arm())
    assert r.s[0] == pytest.approx(280.0 / 29)
    assert r.inferred[0, HUMAN.joint_index("left_elbow")]
    P = r.joints[0]
    lengths = np.linalg.norm(P[HUMAN.seg_b] - P[HUMAN.seg_a], axis=-1)
    np.testing.assert_allclose(lengths, HUMAN.lengths, rtol=1e-9)


def test_explicit_scale_too_small_for_the_gap_names_both_neighbours():
    with pytest.raises(InferenceError, match="'left_shoulder' and 'left_hand'.*raise s"):
        reconstruct(HUMAN, _stretched_arm(), s=0.9 * 280.0 / 29)


# ======================================================================= 10. occlusion
MIDDLE = ("left_elbow", "right_elbow", "left_knee", "right_knee")


ENDS = ("left_hand", "right_hand", "left_foot", "right_foot")


@SOME
@given(truth=truths(model=HUMAN, with_aspect=True), missing=st.sampled_from(MIDDLE + ENDS),
       auto=st.booleans())
def test_one_hidden_joint_is_inferred_keeping_lengths_and_seen_pixels(truth: Truth, missing, auto):
    m = truth.model
    pixels = truth.pixels.copy()
    j = m.observed.index(missing)
    pixels[j] = np.nan
    r = reconstruct(m, pixels, s=truth.s, near="auto" if auto else truth.near, aspect=truth.aspect)
    assert [m.joints[k] for k in np.flatnonzero(r.inferred[0])] == [missing]
    assert r.frame(0)["inferred"] == [missing]
    assert np.isfinite(r.joints).all()
    assert_lengths(m, r.joints)
    seen = np.ones(len(m.observed), bool)
    seen[j] = False
    got = solver.reproject(m, r.joints, r.s, truth.aspect)[0]
    np.testing.assert_allclose(got[seen], truth.pixels[seen], rtol=0,
                               atol=1e-9 * max(1.0, np.abs(truth.pixels).max()))
    assert r.joints[0, m.joint_index(m.root), 2] == pytest.approx(0.0, abs=1e-12)


@SOME
@given(seed=st.integers(0, 2**32 - 1), hidden=st.lists(st.sampled_from(MIDDLE + ENDS + ("left_hip",)),
                                                       min_size=3, max_size=6))
def test_frames_inferred_together_are_each_frame_inferred_alone(seed, hidden):
    # one hidden joint per frame (a hip: an InferenceError kept for its frame), some segments fixed
    rng = np.random.default_rng(seed)
    truths_ = [make_truth(HUMAN, random_pose(HUMAN, rng), 5.0) for _ in hidden]
    pixels = np.stack([t.pixels for t in truths_])
    for f, name in enumerate(hidden):
        pixels[f, HUMAN.observed.index(name)] = np.nan
    s = np.array([5.0 * rng.uniform(1.0, 1.3) for _ in hidden])
    near = rng.random((len(hidden), len(HUMAN.tree))) < 0.5
    fixed = rng.random(near.shape) < 0.3
    frames = np.arange(len(hidden)) + 10
    run = occlusion.infer_ranked_frames(HUMAN, pixels, s, near, 1.0, frames, fixed)
    progress = []
    while True:
        try:
            progress.append(next(run))
        except StopIteration as stop:
            results = stop.value
            break
    assert progress[-1][0] == "infer" and progress[-1][1] <= progress[-1][2] == 2 * len(hidden)
    for f, got in enumerate(results):
        try:
            want = occlusion.infer_ranked(HUMAN, pixels[f], s[f], near[f], 1.0, int(frames[f]), fixed=fixed[f])
        except InferenceError as error:
            assert isinstance(got, InferenceError) and str(got) == str(error)
            continue
        np.testing.assert_allclose(got[0], want[0], rtol=0, atol=1e-9)
        np.testing.assert_array_equal(got[1], want[1])
        np.testing.assert_array_equal(got[2], want[2])
        assert got[3] == pytest.approx(want[3], rel=1e-9, abs=1e-12)


@pytest.mark.parametrize("missing", ["left_hip", "right_hip", "left_shoulder", "right_shoulder"])
def test_hidden_root_defining_joint_raises_inference_error(missing):
    rng = np.random.default_rng(2)
    truth = make_truth(HUMAN, random_pose(HUMAN, rng), 5.0)
    pixels = truth.pixels.copy()
    pixels[HUMAN.observed.index(missing)] = np.nan
    with pytest.raises(errors.InferenceError, match=f"'{missing}'"):
        reconstruct(HUMAN, pixels, s=truth.s, near=truth.near)


@pytest.mark.parametrize("missing", ["left_elbow", "right_foot", "left_hip"])
def test_hidden_joint_without_inference_is_an_input_error(missing):
    rng = np.random.default_rng(4)
    truth = make_truth(HUMAN, random_pose(HUMAN, rng), 5.0)
    pixels = truth.pixels.copy()
    pixels[HUMAN.observed.index(missing)] = np.nan
    with pytest.raises(errors.InputError, match=f"'{missing}'"):
        reconstruct(HUMAN, pixels, s=truth.s, near=truth.near, infer=False)


def test_hidden_elbow_and_hand_of_one_arm_are_both_inferred():
    rng = np.random.default_rng(6)
    truth = make_truth(HUMAN, random_pose(HUMAN, rng), 5.0)
    pixels = truth.pixels.copy()
    for name in ("left_elbow", "left_hand"):
        pixels[HUMAN.observed.index(name)] = np.nan
    r = reconstruct(HUMAN, pixels, s=truth.s, near=truth.near)
    assert {HUMAN.joints[k] for k in np.flatnonzero(r.inferred[0])} == {"left_elbow", "left_hand"}
    assert_lengths(HUMAN, r.joints)


# ====================================================================== inference
def test_two_hidden_joints_in_a_row_with_a_seen_joint_beyond():
    data = chain_dict([1, 1, 1, 1])
    m = Model.from_dict(data)
    pixels = np.array([[0, 0], [np.nan, np.nan], [np.nan, np.nan], [3, 0], [4, 0]], float)
    with pytest.raises(InferenceError, match="'j[12]'"):
        reconstruct(m, pixels, s=1.0)


def test_hidden_root_of_a_chain():
    m = chain_model([1, 1])
    with pytest.raises(InferenceError, match="'j0'.*root"):
        reconstruct(m, [[np.nan, np.nan], [1, 0], [2, 0]], s=1.0)
