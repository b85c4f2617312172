"""Property tests of Taylor's orthographic solver and everything built on it.

Ground truth comes from ``conftest.random_pose`` (3D joints satisfying the
model's lengths) projected by ``conftest.project``; nothing here is derived
from the solver under test.  Numbered comments refer to the test plan:
1 reprojection, 2 lengths and the family, 3 truth recovery, 4 near ends,
5 s_min, 6 vectorization, 7 perspective, 9 ranking, 10 occlusion, 11 JSON.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from conftest import (FEW, HUMAN, MANY, SOME, Truth, aspects, make_truth, models, random_pose,
                      root_to_zero, segment_lengths, seeds, size_of, standing_human, true_near,
                      truths, tree_models)
from core import Model, errors, load_model, preset_names
from core.solve import family, perspective
from core.rank import prior
from core.rank import ranking
from core.solve import solver
from core.solve.reconstruct import parse_points, reconstruct
from bench.perf import loop_solve  # the benchmark's per-frame baseline: an independent reference


def near_rows(data, model, frames=None):
    """Random near-end booleans ``(S,)`` (or ``(frames, S)``)."""
    count = len(model.tree)
    shape = count if frames is None else frames * count
    flags = data.draw(st.lists(st.booleans(), min_size=shape, max_size=shape))
    array = np.array(flags, dtype=bool)
    return array if frames is None else array.reshape(frames, count)


def assert_reprojects(model, joints, pixels, s, aspect):
    got = solver.reproject(model, joints, s, aspect)
    scale = max(1.0, float(np.abs(pixels).max()))
    np.testing.assert_allclose(got.reshape(pixels.shape), pixels, rtol=0, atol=1e-9 * scale)
    # and by the documented formula, independently of solver.reproject
    n = len(model.observed)
    s = np.asarray(s, dtype=float).reshape(-1, 1)
    u = s * joints[..., :n, 0] / aspect
    v = -s * joints[..., :n, 1]
    np.testing.assert_allclose(np.stack([u, v], -1).reshape(pixels.shape), pixels,
                               rtol=0, atol=1e-9 * scale)


def assert_lengths(model, joints, rtol=1e-9):
    got = segment_lengths(model, joints)
    np.testing.assert_allclose(got, np.broadcast_to(model.lengths, got.shape), rtol=rtol, atol=0)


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


@SOME
@given(truth=truths(with_aspect=True), factor=st.floats(1.0, 4.0), data=st.data())
def test_reconstruct_reprojects_onto_input(truth: Truth, factor, data):
    m = truth.model
    near = near_rows(data, m)
    r = reconstruct(m, truth.pixels, s=truth.s_min * factor, near=near, aspect=truth.aspect)
    assert_reprojects(m, r.joints, truth.pixels[None], r.s, truth.aspect)
    assert r.joints[0, m.joint_index(m.root), 2] == 0.0
    assert not r.inferred.any()


# ======================================================================= 2. lengths, family
@MANY
@given(truth=truths(with_aspect=True), factor=st.just(1.0) | st.just(3.0) | st.floats(1.0, 3.0),
       data=st.data())
def test_every_tree_segment_keeps_its_model_length(truth: Truth, factor, data):
    m = truth.model
    near = near_rows(data, m)
    s, _, _ = solver.check_scale(m, truth.plane[None], truth.s_min * factor)
    joints = solver.solve(m, truth.plane[None], s, near[None])
    assert_lengths(m, joints)


@FEW
@given(truth=truths(), samples=st.integers(1, 6), data=st.data())
def test_family_poses_reproject_and_keep_lengths(truth: Truth, samples, data):
    m = truth.model
    fam = family.family(m, truth.plane, samples=samples)
    count = len(m.tree)
    assert fam.near.shape == (2 ** count, count)
    assert len({tuple(row) for row in fam.near}) == 2 ** count        # every choice, once
    assert fam.poses.shape == (samples, 2 ** count, len(m.joints), 3)
    assert math.isclose(fam.s_min, truth.s_min, rel_tol=1e-9)
    assert fam.s[0] == pytest.approx(fam.s_min, rel=1e-12)
    if samples > 1:
        assert fam.s[-1] == pytest.approx(3 * fam.s_min, rel=1e-12)
        assert (np.diff(fam.s) > 0).all()
    assert_lengths(m, fam.poses)
    for i, s in enumerate(fam.s):
        pix = np.broadcast_to(truth.pixels, (2 ** count,) + truth.pixels.shape)
        assert_reprojects(m, fam.poses[i], pix, np.full(2 ** count, s), 1.0)
    # near rows are honoured: fam.poses[i, c] is solver.solve at (s[i], near[c])
    c = data.draw(st.integers(0, 2 ** count - 1))
    i = data.draw(st.integers(0, samples - 1))
    alone = solver.solve(m, truth.plane[None], fam.s[i:i + 1], fam.near[c][None])[0]
    np.testing.assert_allclose(fam.poses[i, c], alone, rtol=0, atol=1e-12 * size_of(m))


def test_human_family_has_2048_near_rows():
    rng = np.random.default_rng(7)
    truth = make_truth(HUMAN, random_pose(HUMAN, rng), 4.0)
    fam = family.family(HUMAN, truth.plane, samples=3)
    assert fam.near.shape == (2048, 11)
    assert len(np.unique(fam.near, axis=0)) == 2048
    assert_lengths(HUMAN, fam.poses)


def test_family_with_given_near_rows_and_s_max():
    rng = np.random.default_rng(3)
    truth = make_truth(HUMAN, random_pose(HUMAN, rng), 4.0)
    fam = family.family(HUMAN, truth.plane, samples=4, s_max=2 * truth.s_min, near=truth.near)
    assert fam.near.shape == (1, 11)
    assert fam.s[-1] == pytest.approx(2 * truth.s_min)
    assert_lengths(HUMAN, fam.poses)


# ======================================================================= 3. truth recovery
@MANY
@given(truth=truths(with_aspect=True))
def test_solver_recovers_truth_at_true_s_and_near_ends(truth: Truth):
    m = truth.model
    s, _, _ = solver.check_scale(m, truth.plane[None], truth.s)
    joints = solver.solve(m, truth.plane[None], s, truth.near[None])[0]
    np.testing.assert_allclose(joints, root_to_zero(m, truth.joints), rtol=0, atol=1e-6 * size_of(m))


@SOME
@given(truth=truths(model=HUMAN, with_aspect=True))
def test_reconstruct_recovers_human_truth(truth: Truth):
    m = truth.model
    r = reconstruct(m, truth.pixels, s=truth.s, near=truth.near, aspect=truth.aspect)
    np.testing.assert_allclose(r.joints[0], root_to_zero(m, truth.joints), rtol=0, atol=1e-6 * 70)
    assert r.s[0] == truth.s
    # the near ends given as a {segment: joint} mapping work the same
    mapping = solver.near_to_dict(m, truth.near)
    r2 = reconstruct(m, truth.pixels, s=truth.s, near=mapping, aspect=truth.aspect)
    np.testing.assert_array_equal(r2.joints, r.joints)
    np.testing.assert_array_equal(r2.near[0], truth.near)


@SOME
@given(truth=truths())
def test_reconstruct_recovers_truth_any_model(truth: Truth):
    m = truth.model
    r = reconstruct(m, truth.pixels.tolist(), s=truth.s, near=truth.near.tolist())
    np.testing.assert_allclose(r.joints[0], root_to_zero(m, truth.joints), rtol=0,
                               atol=1e-6 * size_of(m))


def test_parse_points_round_trip_recovers_truth():
    rng = np.random.default_rng(11)
    truth = make_truth(HUMAN, random_pose(HUMAN, rng, offset=3), 6.5)
    points = {name: [float(u), float(v)] for name, (u, v) in zip(HUMAN.observed, truth.pixels)}
    pixels = parse_points(HUMAN, points)
    np.testing.assert_array_equal(pixels, truth.pixels)
    r = reconstruct(HUMAN, pixels, s=truth.s, near=truth.near)
    np.testing.assert_allclose(r.joints[0], root_to_zero(HUMAN, truth.joints), atol=1e-6 * 70)
    summary = r.frame(0)
    assert summary["near"] == solver.near_to_dict(HUMAN, truth.near)
    assert set(summary["joints"]) == set(HUMAN.joints)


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
@st.composite
def frame_stacks(draw, model=None):
    m = draw(models) if model is None else model
    frames = draw(st.integers(1, 6))
    out = []
    for _ in range(frames):
        rng = np.random.default_rng(draw(seeds))
        out.append(make_truth(m, random_pose(m, rng, offset=4.0), draw(st.floats(0.3, 30.0))))
    return m, out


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


@FEW
@given(stack=frame_stacks(model=HUMAN))
def test_reconstruct_auto_many_frames_equals_one_by_one(stack):
    m, frames = stack
    pixels = np.stack([t.pixels for t in frames])
    r = reconstruct(m, pixels)            # s = "min", near = "auto"
    for f, t in enumerate(frames):
        one = reconstruct(m, t.pixels)
        np.testing.assert_allclose(r.joints[f], one.joints[0], rtol=0, atol=1e-12 * 70)
        np.testing.assert_array_equal(r.near[f], one.near[0])
        assert r.scores[f] == pytest.approx(one.scores[0], abs=1e-12)


def test_reconstruct_mixed_complete_and_occluded_frames_equal_one_by_one():
    rng = np.random.default_rng(21)
    frames = [make_truth(HUMAN, random_pose(HUMAN, rng), s) for s in (3.0, 4.0, 5.0)]
    pixels = np.stack([t.pixels for t in frames])
    pixels[1, HUMAN.observed.index("right_hand")] = np.nan
    near = np.stack([t.near for t in frames])
    s = np.array([t.s for t in frames])
    r = reconstruct(HUMAN, pixels, s=s, near=near)
    for f in range(3):
        one = reconstruct(HUMAN, pixels[f], s=s[f], near=near[f])
        np.testing.assert_allclose(r.joints[f], one.joints[0], rtol=0, atol=1e-12 * 70)
        np.testing.assert_array_equal(r.inferred[f], one.inferred[0])
    assert [HUMAN.joints[j] for j in np.flatnonzero(r.inferred[1])] == ["right_hand"]
    assert not r.inferred[[0, 2]].any()


# ======================================================================= 7. perspective
def perspective_pixels(model, camera, focal, principal, aspect=1.0):
    """Pinhole pixels of camera-frame joints (camera at the origin looking down -z)."""
    n = len(model.observed)
    depth = -camera[:n, 2]
    u = principal[0] + focal * camera[:n, 0] / depth / aspect
    v = principal[1] - focal * camera[:n, 1] / depth
    return np.stack([u, v], -1)


@SOME
@given(truth=truths(model=HUMAN), factor=st.floats(1.1, 2.5), data=st.data())
def test_perspective_tends_to_orthographic_as_focal_grows(truth: Truth, factor, data):
    m = truth.model
    near = near_rows(data, m)
    s = np.array([truth.s_min * factor])
    ortho = solver.solve(m, truth.plane[None], s, near[None])[0]
    errs = []
    for focal in (1e5, 1e6, 1e7):
        camera, ok = perspective.solve(m, truth.pixels[None], focal, (0.0, 0.0), s, near[None])
        assert ok.all()
        errs.append(np.abs(perspective.camera_to_model(m, camera)[0] - ortho).max())
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 1e-3 * 70
    # roughly 1/f: a tenfold focal length divides the error by about ten
    for big, small in zip(errs, errs[1:]):
        if small > 1e-9:
            assert 3 < big / small < 30


GIRDLE_SPINE = [HUMAN.tree_index("spine"), HUMAN.tree_index("shoulder_girdle")]


@st.composite
def perspective_scenes(draw, distance=(1000.0, 3000.0), min_dz=0.1, min_girdle_dz=0.25):
    """A human pose in front of a pinhole camera: (model, camera joints, pixels, focal, centre, aspect).

    ``min_dz``: every segment's |dz| / length exceeds it (near ends clear-cut);
    ``min_girdle_dz``: the same for the spine and shoulder girdle, which the
    perspective solver finds by Newton from the orthographic pose (see
    test_perspective_honours_requested_girdle_near_end for what goes wrong below).
    """
    m = HUMAN
    rng = np.random.default_rng(draw(seeds))
    joints = random_pose(m, rng, offset=3.0)
    rel = np.abs(joints[m.seg_b, 2] - joints[m.seg_a, 2]) / m.lengths
    assume(rel.min() > min_dz and rel[GIRDLE_SPINE].min() > min_girdle_dz)
    camera = joints.copy()
    camera[:, 2] -= draw(st.floats(*distance))
    focal = draw(st.floats(300.0, 8000.0))
    centre = np.array([draw(st.floats(-500.0, 1500.0)), draw(st.floats(-500.0, 1500.0))])
    aspect = draw(st.sampled_from([1.0, 0.9, 1.2]))
    return m, camera, perspective_pixels(m, camera, focal, centre, aspect), focal, centre, aspect


@SOME
@given(scene=perspective_scenes())
def test_perspective_recovers_true_pose_at_true_anchor_depth(scene):
    m, camera, pixels, focal, centre, aspect = scene
    anchor = perspective._plan(m).anchor
    assert m.joints[anchor] == "left_hip"   # first joint of the root midpoint hip_center
    s = np.array([focal / -camera[anchor, 2]])
    near = true_near(m, camera)[None]
    got, ok = perspective.solve(m, pixels[None], focal, centre, s, near, aspect)
    assert ok.all()
    tol = 1e-6 * 70
    np.testing.assert_allclose(perspective.camera_to_model(m, got)[0],
                               perspective.camera_to_model(m, camera), rtol=0, atol=tol)
    np.testing.assert_allclose(got[0], camera, rtol=0, atol=tol)
    # and through reconstruct() (which also applies the orthographic s_min check, see
    # test_reconstruct_with_focal_accepts_feasible_perspective_scale)
    ortho_min = solver.s_min(m, solver.image_plane(m, pixels[None], aspect))[0][0]
    if s[0] >= ortho_min:
        r = reconstruct(m, pixels, s=float(s[0]), near=near, aspect=aspect, focal=focal,
                        principal=centre)
        np.testing.assert_allclose(r.joints[0], perspective.camera_to_model(m, camera), atol=tol)
        assert r.focal == focal


def test_reconstruct_with_focal_accepts_feasible_perspective_scale():
    m = HUMAN
    rng = np.random.default_rng(3)
    camera = random_pose(m, rng, offset=3.0)
    camera[:, 2] -= 1000.0
    focal, centre = 1000.0, np.array([320.0, 240.0])
    pixels = perspective_pixels(m, camera, focal, centre)
    s = focal / -camera[m.joint_index("left_hip"), 2]           # 0.99926...
    near = true_near(m, camera)
    got, ok = perspective.solve(m, pixels[None], focal, centre, np.array([s]), near[None])
    assert ok.all() and np.abs(got[0] - camera).max() < 1e-9    # the perspective solver is fine
    assert s < solver.s_min(m, solver.image_plane(m, pixels[None]))[0][0]   # 1.00057 orthographic
    r = reconstruct(m, pixels, s=s, near=near, focal=focal, principal=centre)  # raises ScaleError
    np.testing.assert_allclose(r.joints[0], perspective.camera_to_model(m, camera), atol=1e-6 * 70)


@SOME
@given(scene=perspective_scenes(distance=(100.0, 400.0), min_dz=0.0, min_girdle_dz=0.0),
       factor=st.floats(1.0, 1.5),
       data=st.data())
def test_perspective_solutions_lie_on_rays_and_keep_lengths(scene, factor, data):
    m, camera, pixels, focal, centre, aspect = scene
    anchor = perspective._plan(m).anchor
    s = np.array([focal / -camera[anchor, 2] * factor])
    near = near_rows(data, m)[None]
    got, ok = perspective.solve(m, pixels[None], focal, centre, s, near, aspect, strict=False)
    if not ok[0]:
        return
    assert_lengths(m, got, rtol=1e-7)
    np.testing.assert_allclose(perspective_pixels(m, got[0], focal, centre, aspect), pixels,
                               rtol=0, atol=1e-7 * max(1.0, np.abs(pixels).max()))
    np.testing.assert_allclose(got[0, anchor, 2], -focal / s[0], rtol=1e-12)


def _perspective_case(seed, distance, focal, centre, offset):
    """The exploration's generator: pose from ``seed``, then distance, focal and centre draws."""
    m = HUMAN
    rng = np.random.default_rng(seed)
    joints = random_pose(m, rng, offset=offset)
    d, f = rng.uniform(*distance), rng.uniform(*focal)
    c = rng.uniform(*centre, 2)
    camera = joints.copy()
    camera[:, 2] -= d
    return m, camera, perspective_pixels(m, camera, f, c), f, c


@pytest.mark.parametrize("case, segment", [
    # seed 94: distance 365, focal 1536: girdle dz +3.18 comes out -2.75
    ((94, (100, 600), (300, 5000), (0, 1000), 5.0), "shoulder_girdle"),
    # seed 1256: distance 1176, focal 6021 (weak perspective): girdle dz -2.84 comes out +2.37
    ((1256, (1000, 3000), (300, 8000), (-500, 1500), 3.0), "shoulder_girdle"),
    # seed 1026: distance 1330, focal 6999: spine dz +2.53 comes out -1.65
    ((1026, (1000, 3000), (300, 8000), (-500, 1500), 3.0), "spine"),
])
def test_perspective_honours_requested_girdle_near_end(case, segment):
    m, camera, pixels, focal, centre = _perspective_case(*case)
    anchor = perspective._plan(m).anchor
    s = np.array([focal / -camera[anchor, 2]])
    near = true_near(m, camera)
    got, ok = perspective.solve(m, pixels[None], focal, centre, s, near[None])
    assert ok.all()
    k = m.tree_index(segment)
    dz = got[0, m.seg_b[k], 2] - got[0, m.seg_a[k], 2]
    true_dz = camera[m.seg_b[k], 2] - camera[m.seg_a[k], 2]
    assert abs(true_dz) > 2.5          # clearly not parallel to the image
    assert (dz > 0) == near[k]
    np.testing.assert_allclose(got[0], camera, atol=1e-6 * 70)


# ======================================================================= 9. ranking
@FEW
@given(truth=truths(model=HUMAN), factor=st.floats(1.0, 2.0))
def test_rank_returns_every_combination_sorted_by_score(truth: Truth, factor):
    m = truth.model
    s = truth.s_min * factor
    ranked = ranking.rank(m, truth.plane, s)
    assert ranked.near.shape == (2048, 11)
    assert ranked.scores.shape == (2048,)
    assert (np.diff(ranked.scores) >= 0).all()
    assert (ranked.scores >= 0).all()
    assert len(np.unique(ranked.near, axis=0)) == 2048
    # the scores are the prior's penalty of the poses with those near ends
    pick = [0, 1, 777, 2047]
    poses = solver.solve(m, np.repeat(truth.plane[None], 4, 0), np.full(4, s), ranked.near[pick])
    np.testing.assert_allclose(prior.penalty(m, poses), ranked.scores[pick], rtol=1e-9, atol=1e-12)
    top = ranking.rank(m, truth.plane, s, top=5)
    np.testing.assert_array_equal(top.near, ranked.near[:5])


def top_pose(model, truth, s):
    ranked = ranking.rank(model, truth.plane, s)
    return ranked, solver.solve(model, truth.plane[None], np.array([s]), ranked.near[:1])[0]


@SOME
@given(forearm=st.floats(10, 30), thigh=st.floats(3, 15), above=st.floats(5, 15),
       shin=st.floats(-25, -5), upper_arm=st.floats(-15, 5), arm_side=st.floats(5, 20),
       leg_side=st.floats(0, 8), s=st.floats(2.0, 10.0))
def test_plausible_standing_pose_is_the_top_choice(forearm, thigh, above, shin, upper_arm,
                                                   arm_side, leg_side, s):
    """Facing the camera, seen from above (the usual photo): the top-ranked near ends
    rebuild the true pose.  (Poses are compared, not near-end rows: the girdles are
    parallel to the image, so their near ends do not matter.)"""
    m = HUMAN
    joints = standing_human(yaw=0.0, pitch=max(forearm, thigh) + above, thigh=thigh, shin=shin,
                            forearm=forearm, upper_arm=upper_arm, arm_side=arm_side,
                            leg_side=leg_side)
    truth = make_truth(m, joints, s)
    ranked, best = top_pose(m, truth, s)
    np.testing.assert_allclose(best, root_to_zero(m, joints), rtol=0, atol=1e-6 * 70)
    truth_score = prior.penalty(m, joints[None])[0]
    assert ranked.scores[0] == pytest.approx(truth_score, abs=1e-12)
    # the mirror image (every near end reversed: the Necker reversal) is implausible
    mirror = np.flatnonzero((ranked.near == ~truth.near).all(-1))[0]
    assert ranked.scores[mirror] > ranked.scores[0] + 1e-3


def test_turned_standing_pose_is_the_top_choice():
    # seen from above, a level segment's lower image end is its nearer end: the view term
    # must leave the girdles alone (it once reversed both here)
    m = HUMAN
    joints = standing_human(yaw=25.0, pitch=30.0)
    truth = make_truth(m, joints, 5.0)
    assert (np.abs(truth.dz) > 1.0).all()                     # every near end is clear-cut
    ranked, best = top_pose(m, truth, 5.0)
    np.testing.assert_array_equal(ranked.near[0], truth.near)
    np.testing.assert_allclose(best, root_to_zero(m, joints), atol=1e-6 * 70)


def test_knee_bent_forward_scores_worse_than_bent_backward():
    m = HUMAN
    backward = standing_human()
    forward = standing_human(left_knee_forward=True)
    # same everything but the left shin
    same = [j for j in range(len(m.joints)) if m.joints[j] != "left_foot"]
    np.testing.assert_allclose(forward[same], backward[same])
    np.testing.assert_allclose(segment_lengths(m, forward), m.lengths)
    p_back, p_fwd = prior.penalty(m, np.stack([backward, forward]))
    assert p_fwd > p_back + 0.1
    # and through rank(): the combination reproducing the forward knee scores higher
    for joints, expected in ((backward, p_back), (forward, p_fwd)):
        truth = make_truth(m, joints, 5.0)
        ranked = ranking.rank(m, truth.plane, 5.0)
        row = np.flatnonzero((ranked.near == truth.near).all(-1))[0]
        assert ranked.scores[row] == pytest.approx(expected, abs=1e-9)


def test_best_per_frame_matches_rank_top_score():
    rng = np.random.default_rng(8)
    frames = [make_truth(HUMAN, random_pose(HUMAN, rng), 4.0) for _ in range(3)]
    plane = np.stack([t.plane for t in frames])
    s = np.array([t.s_min * 1.2 for t in frames])
    best, scores = ranking.best_per_frame(HUMAN, plane, s)
    for f in range(3):
        ranked = ranking.rank(HUMAN, plane[f], s[f])
        assert scores[f] == pytest.approx(ranked.scores[0], abs=1e-12)
    best_c, scores_c = ranking.best_per_frame(HUMAN, plane, s, continuity=True)
    assert scores_c[0] == pytest.approx(scores[0], abs=1e-12)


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


# ======================================================================= 11. model JSON
@pytest.mark.parametrize("name", preset_names())
def test_preset_json_round_trip(name, tmp_path):
    m = load_model(name)
    data = m.to_dict()
    assert Model.from_dict(data).to_dict() == data
    path = tmp_path / f"{name}.json"
    m.save(path)
    again = load_model(str(path))
    assert again.to_dict() == data
    np.testing.assert_array_equal(again.depth_matrix, m.depth_matrix)
    np.testing.assert_array_equal(again.image_matrix, m.image_matrix)


def test_taylor_human_is_the_paper_model():
    m = HUMAN
    assert len(m.observed) == 12 and len(m.tree) == 11 and m.root == "hip_center"
    assert dict(m.midpoints) == {"shoulder_center": ("left_shoulder", "right_shoulder"),
                                 "hip_center": ("left_hip", "right_hip")}
    assert m.segment("spine").length == 24 and m.height == 70


@SOME
@given(model=tree_models())
def test_random_model_round_trip(model, tmp_path_factory):
    data = model.to_dict()
    assert Model.from_dict(data).to_dict() == data
    path = tmp_path_factory.mktemp("models") / "m.json"
    model.save(path)
    assert load_model(str(path)).to_dict() == data
    changed = model.with_lengths({model.tree[0].name: 2.5})
    assert changed.segment(model.tree[0].name).length == 2.5
