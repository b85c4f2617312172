"""core.solve.perspective: the perspective solver tends to the orthographic one, recovers the truth
at the true anchor depth, keeps its solutions on the rays and refuses infeasible depths."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from helpers import (HUMAN, SOME, Truth, assert_lengths, good_pixels, near_rows, random_pose, seeds,
                     true_near, truths)
from core.errors import ScaleError
from core.solve import perspective, solver
from core.solve.reconstruct import reconstruct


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


@pytest.mark.slow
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


def test_perspective_infeasible_depth_raises_scale_error():
    pixels, truth = good_pixels()
    near = truth.near[None]
    with pytest.raises(ScaleError, match=r"segment '\w+' .* cannot reach .*perspective s_min = ") as info:
        perspective.solve(HUMAN, pixels[None], 800.0, (0.0, 0.0), np.array([0.2 * truth.s_min]), near)
    assert info.value.segment in [s.name for s in HUMAN.tree]
