"""Property tests of Taylor's orthographic solver (core.solve.solver).

Ground truth comes from ``helpers.random_pose`` (3D joints satisfying the
model's lengths) projected by ``helpers.project``; nothing here is derived
from the solver under test.  Numbered comments refer to the test plan:
1 reprojection, 2 lengths, 3 truth recovery, 4 near ends, 5 s_min, 6 vectorization
(2 the family: test_family.py, 7 perspective: test_perspective.py, 9 ranking:
test_ranking.py, 10 occlusion: test_occlusion.py, 11 JSON: test_schema.py, test_library.py).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from helpers import (HUMAN, MANY, SOME, Truth, aspects, assert_lengths, assert_reprojects, frame_stacks,
                     make_truth, near_rows, random_pose, root_to_zero, size_of, truths)
from core import errors
from core.solve import solver
from core.solve.reconstruct import reconstruct
from bench.perf import loop_solve


# ======================================================================= 1. reprojection
@MANY
@given(truth=truths(with_aspect=True), factor=st.just(1.0) | st.floats(1.0, 6.0), data=st.data())
def test_solution_reprojects_onto_input_for_any_s_and_near_ends(truth: Truth, factor, data):
    m = truth.model
    near = near_rows(data, m)
    s = np.array([truth.s_min * factor])
    s, _, _ = solver.check_scale(m, truth.plane[None], s)
    joints = solver.solve(m, truth.plane[None], s, near[None])
    assert joints.shape == (1, len(m.joints), 3)
    assert np.isfinite(joints).all()
    assert_reprojects(m, joints, truth.pixels[None], s, truth.aspect)


# ======================================================================= 2. lengths
@MANY
@given(truth=truths(with_aspect=True), factor=st.just(1.0) | st.just(3.0) | st.floats(1.0, 3.0),
       data=st.data())
def test_every_tree_segment_keeps_its_model_length(truth: Truth, factor, data):
    m = truth.model
    near = near_rows(data, m)
    s, _, _ = solver.check_scale(m, truth.plane[None], truth.s_min * factor)
    joints = solver.solve(m, truth.plane[None], s, near[None])
    assert_lengths(m, joints)


# ======================================================================= 3. truth recovery
@MANY
@given(truth=truths(with_aspect=True))
def test_solver_recovers_truth_at_true_s_and_near_ends(truth: Truth):
    m = truth.model
    s, _, _ = solver.check_scale(m, truth.plane[None], truth.s)
    joints = solver.solve(m, truth.plane[None], s, truth.near[None])[0]
    np.testing.assert_allclose(joints, root_to_zero(m, truth.joints), rtol=0, atol=1e-6 * size_of(m))


# ======================================================================= 4. near ends
@MANY
@given(truth=truths(with_aspect=True), factor=st.floats(1.0, 3.0), data=st.data())
def test_joint_named_nearer_has_larger_z(truth: Truth, factor, data):
    m = truth.model
    near = near_rows(data, m)
    s, _, _ = solver.check_scale(m, truth.plane[None], truth.s_min * factor)
    joints = solver.solve(m, truth.plane[None], s, near[None])[0]
    dz = joints[m.seg_b, 2] - joints[m.seg_a, 2]
    clear = np.abs(dz) > 1e-6 * m.lengths
    np.testing.assert_array_equal((dz > 0)[clear], near[clear])
    names = solver.near_to_dict(m, near)
    for k, seg in enumerate(m.tree):
        if clear[k]:
            other = seg.a if names[seg.name] == seg.b else seg.b
            assert joints[m.joint_index(names[seg.name]), 2] > joints[m.joint_index(other), 2]
    # the mapping form names the same joints and round-trips
    np.testing.assert_array_equal(solver.as_near(m, names, 1)[0], near)


@SOME
@given(truth=truths(), data=st.data())
def test_near_mapping_defaults_to_b_and_overrides(truth: Truth, data):
    m = truth.model
    k = data.draw(st.integers(0, len(m.tree) - 1))
    seg = m.tree[k]
    row = solver.as_near(m, {seg.name: seg.a}, 3)
    expected = np.ones((3, len(m.tree)), bool)
    expected[:, k] = False
    np.testing.assert_array_equal(row, expected)
    np.testing.assert_array_equal(solver.as_near(m, None, 2), np.ones((2, len(m.tree)), bool))


# ======================================================================= 5. s_min
@MANY
@given(truth=truths(with_aspect=True))
def test_s_min_is_max_image_length_over_model_length(truth: Truth):
    m = truth.model
    got, limiting = solver.s_min(m, truth.plane[None])
    # Eq. 3 straight from the pixels
    xy = np.stack([truth.pixels[:, 0] * truth.aspect, -truth.pixels[:, 1]], -1)
    plane = (m.image_matrix @ xy)
    d = np.linalg.norm(plane[m.seg_b] - plane[m.seg_a], axis=-1)
    ratio = d / m.lengths
    assert got[0] == pytest.approx(ratio.max(), rel=1e-12)
    assert ratio[limiting[0]] == pytest.approx(ratio.max(), rel=1e-12)
    assert got[0] == pytest.approx(truth.s_min, rel=1e-9)
    assert got[0] <= truth.s * (1 + 1e-12)


@SOME
@given(truth=truths(with_aspect=True), data=st.data())
def test_at_s_min_the_limiting_segment_is_parallel_to_the_image(truth: Truth, data):
    m = truth.model
    near = near_rows(data, m)
    r = reconstruct(m, truth.pixels, s="min", near=near, aspect=truth.aspect)
    assert r.s[0] == r.s_min[0]
    joints = r.joints[0]
    dz = np.abs(joints[m.seg_b, 2] - joints[m.seg_a, 2])
    k = int(r.limiting[0])
    # sqrt(l^2 - d^2/s^2) at s = d/l: zero up to the square root of rounding
    assert dz[k] <= 1e-7 * m.lengths[k]
    assert (dz / m.lengths).min() <= 1e-7
    assert_lengths(m, r.joints)
    assert r.frame(0)["limiting_segment"] == m.tree[k].name


@SOME
@given(truth=truths(with_aspect=True), shrink=st.floats(1e-6, 0.5))
def test_s_below_s_min_raises_scale_error_naming_the_limiting_segment(truth: Truth, shrink):
    m = truth.model
    lo, limiting = solver.s_min(m, truth.plane[None])
    seg = m.tree[int(limiting[0])]
    s = float(lo[0]) * (1 - shrink)
    with pytest.raises(errors.ScaleError) as info:
        reconstruct(m, truth.pixels, s=s, near=truth.near, aspect=truth.aspect)
    assert f"'{seg.name}'" in str(info.value)
    assert "s_min" in str(info.value)
    assert info.value.segment == seg.name
    assert info.value.s_min == pytest.approx(float(lo[0]))
    # clamp=True uses s_min instead
    r = reconstruct(m, truth.pixels, s=s, near=truth.near, aspect=truth.aspect, clamp=True)
    assert r.s[0] == pytest.approx(float(lo[0]), rel=1e-15)
    assert_lengths(m, r.joints)


def test_s_min_per_frame_and_clamp_only_lifts_low_frames():
    rng = np.random.default_rng(5)
    truths_ = [make_truth(HUMAN, random_pose(HUMAN, rng), s) for s in (2.0, 5.0, 9.0)]
    pixels = np.stack([t.pixels for t in truths_])
    lows = np.array([t.s_min for t in truths_])
    s = np.array([lows[0] * 0.5, lows[1] * 1.5, lows[2] * 0.99])
    r = reconstruct(HUMAN, pixels, s=s, near=np.stack([t.near for t in truths_]), clamp=True)
    np.testing.assert_allclose(r.s, [lows[0], s[1], lows[2]], rtol=1e-12)
    np.testing.assert_allclose(r.s_min, lows, rtol=1e-9)


# ======================================================================= 6. vectorization
@SOME
@given(stack=frame_stacks(), aspect=aspects, data=st.data())
def test_many_frames_at_once_equal_each_frame_alone(stack, aspect, data):
    m, frames = stack
    pixels = np.stack([t.pixels for t in frames])
    near = near_rows(data, m, len(frames))
    factors = np.array(data.draw(st.lists(st.floats(1.0, 3.0), min_size=len(frames),
                                          max_size=len(frames))))
    plane = solver.image_plane(m, pixels, aspect)
    lo, _ = solver.s_min(m, plane)
    s = lo * factors
    together = solver.solve(m, plane, s, near)
    for f in range(len(frames)):
        alone = solver.solve(m, plane[f:f + 1], s[f:f + 1], near[f:f + 1])
        np.testing.assert_allclose(together[f], alone[0], rtol=1e-13, atol=1e-13 * size_of(m))
    looped = loop_solve(m, pixels, s, near, aspect)
    # At s = s_min (factor 1) the limiting segment's depth is the square root of a rounding
    # residue, so one ulp of difference in the midpoints (BLAS kernels differ between one
    # frame and many) shows as ~1e-8 of its length; elsewhere the paths agree to 1e-12.
    at_min = factors == 1.0
    np.testing.assert_allclose(together[~at_min], looped[~at_min], rtol=1e-12, atol=1e-12 * size_of(m))
    np.testing.assert_allclose(together[at_min], looped[at_min], rtol=0, atol=1e-7 * size_of(m))
