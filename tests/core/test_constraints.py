"""§2.1: constraints pin the scale ``s``.

Noise-free synthetic objects are built in 3D, seen orthographically at a true
``s`` strictly inside ``(s_min, 3 s_min)`` (poses where the true ``s`` does not
exceed ``s_min`` by 2 % or comes within 3 % of the default ``s_max`` are
skipped), and :func:`core.constraints.search` must find the true ``s`` (1e-6
relative) among its minima, with a residual that is zero up to rounding.
Several exact solutions can exist (Figure 10b has more than one zero); the
true one must then tie with the best.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from helpers import (FEW, HUMAN, NAMES, SOME, chain_dict, chain_model, make_truth, only_typed_errors,
                     random_pose, seeds, unit)
from core import Model
from core.errors import ConstraintError, InputError
from core.solve import constraints as C
from core.solve import solver
from core.solve.reconstruct import reconstruct

ZERO = 1e-18          # residuals are unitless squares: noise-free minima are ~1e-30
REL = 1e-6


def in_range(truth, lo=1.02, hi=2.9):
    return lo < truth.s / truth.s_min < hi


def isolated(truth, constraints, apart=0.015):
    """True unless another local minimum of the residual lies within ``apart`` (relative)
    of the true s, found by a dense scan: closer pairs are below the search grid's
    resolution (see test_search_separates_two_close_exact_solutions)."""
    f = C.objective(truth.model, truth.plane, truth.near, constraints)
    grid = np.geomspace(truth.s_min, 3 * truth.s_min, 4001)
    v = f(grid)
    inner = np.flatnonzero((v[1:-1] < v[:-2]) & (v[1:-1] <= v[2:])) + 1
    near_true = np.abs(grid[inner] / truth.s - 1)
    others = near_true[near_true > 6e-4]          # the true minimum itself: within ~2 dense steps
    return not (others < apart).any()


def search_true(truth, constraints, best=True):
    assume(isolated(truth, constraints))
    return assert_true_s_found(truth, C.search(truth.model, truth.plane, truth.near, constraints), best)


def assert_true_s_found(truth, minima, best=True):
    assert minima, "search found no minimum"
    assert all(m1.residual <= m2.residual for m1, m2 in zip(minima, minima[1:]))  # best first
    assert all(truth.s_min * (1 - 1e-12) <= m.s <= 3 * truth.s_min * (1 + 1e-12) for m in minima)
    hits = [m for m in minima if abs(m.s - truth.s) <= REL * truth.s]
    assert hits, f"true s = {truth.s} not among {[(m.s, m.residual) for m in minima]}"
    assert hits[0].residual <= ZERO
    if best:
        assert hits[0].residual <= minima[0].residual + ZERO
    return hits[0]


def reconstruct_at(truth, s):
    joints = solver.solve(truth.model, truth.plane[None], np.array([s]), truth.near[None])[0]
    return joints


# ------------------------------------------------------------------ closure (Figure 10)
@st.composite
def closed_chains(draw):
    """A closed polygon j0..jn-1 in 3D; a closing segment jn-1 -> j0 of the true length."""
    seed = draw(seeds)
    rng = np.random.default_rng(seed)
    n = draw(st.integers(3, 6))
    pts = rng.normal(size=(n, 3)) * 3
    lengths = np.linalg.norm(np.diff(pts, axis=0), axis=-1)
    closing = float(np.linalg.norm(pts[-1] - pts[0]))
    model = chain_model(lengths, closing_length=closing, name="closed")
    truth = make_truth(model, pts, draw(st.floats(0.5, 5.0)), seed=seed)
    assume(in_range(truth))
    return truth


@SOME
@given(truth=closed_chains())
def test_closing_segment_pins_the_true_scale(truth):
    m = truth.model
    assert [s.name for s in m.closing] == ["close"]
    cons = C.closing_constraints(m)
    assert cons == [C.Constraint("closure", (m.closing[0].a, m.closing[0].b),
                                 value=m.closing[0].length)]
    hit = search_true(truth, cons)
    joints = reconstruct_at(truth, hit.s)
    gap = np.linalg.norm(joints[m.joint_index("j0")] - joints[len(m.observed) - 1])
    assert gap == pytest.approx(m.closing[0].length, rel=1e-6)
    np.testing.assert_allclose(joints[:, :2], truth.joints[:, :2] * truth.s / hit.s, rtol=0,
                               atol=1e-12 * np.abs(truth.joints).max())


@st.composite
def coincident_chains(draw):
    """Figure 10a: a chain whose first and last joints coincide."""
    seed = draw(seeds)
    rng = np.random.default_rng(seed)
    n = draw(st.integers(3, 6))
    pts = rng.normal(size=(n, 3)) * 3
    pts = np.vstack([pts, pts[:1]])
    model = chain_model(np.linalg.norm(np.diff(pts, axis=0), axis=-1), name="loop")
    truth = make_truth(model, pts, draw(st.floats(0.5, 5.0)), seed=seed)
    assume(in_range(truth))
    return truth


@SOME
@given(truth=coincident_chains())
def test_first_and_last_joints_coincide(truth):
    m = truth.model
    c = C.Constraint("closure", (m.observed[0], m.observed[-1]))
    hit = search_true(truth, [c])
    f = C.objective(m, truth.plane, truth.near, [c])
    assert f(np.array([truth.s]))[0] <= ZERO
    assert f(np.array([hit.s]))[0] == pytest.approx(hit.residual, abs=1e-20)


def test_search_separates_two_close_exact_solutions():
    rng = np.random.default_rng(4016454336)
    pts = rng.normal(size=(5, 3)) * 3
    m = chain_model(np.linalg.norm(np.diff(pts, axis=0), axis=-1),
                    closing_length=float(np.linalg.norm(pts[-1] - pts[0])))
    truth = make_truth(m, pts, 1.0)
    cons = C.closing_constraints(m)
    f = C.objective(m, truth.plane, truth.near, cons)
    assert f(np.array([1.0]))[0] <= ZERO                           # the truth is exact
    dense = C.search(m, truth.plane, truth.near, cons, samples=2000)
    assert sum(mn.residual <= ZERO for mn in dense) == 2           # and there is a twin
    assert_true_s_found(truth, C.search(m, truth.plane, truth.near, cons))


def test_closed_chain_truth_recovered_up_to_depth_shift():
    rng = np.random.default_rng(12)
    while True:
        pts = rng.normal(size=(5, 3)) * 3
        m = chain_model(np.linalg.norm(np.diff(pts, axis=0), axis=-1),
                        closing_length=float(np.linalg.norm(pts[-1] - pts[0])))
        truth = make_truth(m, pts, 2.0)
        if in_range(truth, 1.1, 2.5):
            break
    minima = C.search(m, truth.plane, truth.near, C.closing_constraints(m))
    hit = assert_true_s_found(truth, minima)
    r = reconstruct(m, truth.pixels, s=hit.s, near=truth.near)
    expected = pts - [0, 0, pts[0, 2]]
    np.testing.assert_allclose(r.joints[0], expected, rtol=0, atol=1e-5 * m.lengths.sum())


# ------------------------------------------------------------------ coplanar (Figure 11)
@st.composite
def planar_chains(draw, min_joints=4, max_joints=7):
    seed = draw(seeds)
    rng = np.random.default_rng(seed)
    n = draw(st.integers(min_joints, max_joints))
    uv = rng.normal(size=(n, 2)) * 3
    e1 = unit(rng)
    e2 = unit(rng)
    e2 -= (e2 @ e1) * e1
    e2 /= np.linalg.norm(e2)
    pts = uv[:, :1] * e1 + uv[:, 1:] * e2 + rng.normal(size=3)
    model = chain_model(np.linalg.norm(np.diff(pts, axis=0), axis=-1), name="planar")
    truth = make_truth(model, pts, draw(st.floats(0.5, 5.0)), seed=seed)
    assume(in_range(truth))
    return truth


@SOME
@given(truth=planar_chains())
def test_coplanar_articulation_points_pin_the_true_scale(truth):
    m = truth.model
    c = C.Constraint("coplanar", tuple(m.joints))
    hit = search_true(truth, [c])
    joints = reconstruct_at(truth, hit.s)
    centred = joints - joints.mean(0)
    assert np.linalg.svd(centred, compute_uv=False)[-1] <= 1e-6 * m.lengths.sum()


# ------------------------------------------------------------------ perpendicular, angle
@st.composite
def right_angles(draw):
    seed = draw(seeds)
    rng = np.random.default_rng(seed)
    a = unit(rng)
    b = unit(rng)
    b -= (b @ a) * a
    b /= np.linalg.norm(b)
    l1, l2 = rng.uniform(1, 5, 2)
    pts = np.array([np.zeros(3), l1 * a, l1 * a + l2 * b]) + rng.normal(size=3)
    truth = make_truth(chain_model([l1, l2], name="elbow"), pts, draw(st.floats(0.5, 5.0)), seed=seed)
    assume(in_range(truth))
    return truth


@SOME
@given(truth=right_angles())
def test_perpendicular_segments_pin_the_true_scale(truth):
    c = C.Constraint("perpendicular", segments=("s1", "s2"))
    hit = search_true(truth, [c])
    joints = reconstruct_at(truth, hit.s)
    d1, d2 = joints[1] - joints[0], joints[2] - joints[1]
    assert abs(d1 @ d2) / (np.linalg.norm(d1) * np.linalg.norm(d2)) < 1e-6


@st.composite
def bent_chains(draw):
    seed = draw(seeds)
    rng = np.random.default_rng(seed)
    pts = rng.normal(size=(3, 3)) * 3
    model = chain_model(np.linalg.norm(np.diff(pts, axis=0), axis=-1), name="bent")
    truth = make_truth(model, pts, draw(st.floats(0.5, 5.0)), seed=seed)
    assume(in_range(truth))
    d1, d2 = pts[1] - pts[0], pts[2] - pts[1]
    degrees = float(np.degrees(np.arccos(d1 @ d2 / np.linalg.norm(d1) / np.linalg.norm(d2))))
    assume(5 < degrees < 175)
    return truth, degrees


@SOME
@given(case=bent_chains())
def test_angle_between_segments_pins_the_true_scale(case):
    truth, degrees = case
    c = C.Constraint("angle", segments=("s1", "s2"), value=degrees)
    hit = search_true(truth, [c])
    joints = reconstruct_at(truth, hit.s)
    d1, d2 = joints[1] - joints[0], joints[2] - joints[1]
    got = np.degrees(np.arccos(d1 @ d2 / np.linalg.norm(d1) / np.linalg.norm(d2)))
    assert got == pytest.approx(degrees, abs=1e-4)


def test_perpendicular_segments_that_share_no_joint():
    rng = np.random.default_rng(31)
    while True:
        a = unit(rng)
        b = unit(rng)
        b -= (b @ a) * a
        b /= np.linalg.norm(b)
        mid = rng.normal(size=3) * 3
        pts = np.array([np.zeros(3), 3 * a, 3 * a + mid, 3 * a + mid + 2 * b])
        m = chain_model(np.linalg.norm(np.diff(pts, axis=0), axis=-1))
        truth = make_truth(m, pts, 3.0)
        if in_range(truth):
            break
    c = C.Constraint("perpendicular", segments=("s1", "s3"))
    assert_true_s_found(truth, C.search(m, truth.plane, truth.near, [c]), best=False)


# ------------------------------------------------------------------ colinear
@st.composite
def colinear_cases(draw):
    """A, B, C on one line, C reached from B through an off-line joint D: chain A-B-D-C.

    (Colinear joints that follow each other along the chain pin nothing: they
    are colinear at every s.)"""
    seed = draw(seeds)
    rng = np.random.default_rng(seed)
    A = rng.normal(size=3) * 3
    B = A + unit(rng) * rng.uniform(1, 4)
    Cc = B + (B - A) * rng.uniform(0.3, 2)
    D = rng.normal(size=3) * 3
    pts = np.array([A, B, D, Cc])
    model = chain_model(np.linalg.norm(np.diff(pts, axis=0), axis=-1), name="colinear")
    truth = make_truth(model, pts, draw(st.floats(0.5, 5.0)), seed=seed)
    assume(in_range(truth))
    return truth


@SOME
@given(truth=colinear_cases())
def test_colinear_joints_pin_the_true_scale(truth):
    c = C.Constraint("colinear", ("j0", "j1", "j3"))
    hit = search_true(truth, [c])
    joints = reconstruct_at(truth, hit.s)
    u = joints[1] - joints[0]
    w = joints[3] - joints[0]
    assert np.linalg.norm(np.cross(u, w)) / (np.linalg.norm(u) * np.linalg.norm(w)) < 1e-6


def test_consecutive_colinear_joints_are_colinear_at_every_scale():
    rng = np.random.default_rng(1)
    a = unit(rng)
    pts = np.array([np.zeros(3), 2 * a, 5 * a])
    m = chain_model([2, 3])
    truth = make_truth(m, pts, 4.0)
    f = C.objective(m, truth.plane, truth.near, [C.Constraint("colinear", ("j0", "j1", "j2"))])
    values = f(np.linspace(truth.s_min, 3 * truth.s_min, 7))
    assert (values <= 1e-15).all()       # ~1e-19 at s_min, where dz is only ~1e-8


# ------------------------------------------------------------------ height (§3.3)
@FEW
@given(seed=seeds, s=st.floats(0.5, 10.0), factor=st.floats(1.05, 2.8))
def test_height_constraint_gives_pixels_over_height(seed, s, factor):
    m = HUMAN
    truth = make_truth(m, random_pose(m, np.random.default_rng(seed)), s)
    target = truth.s_min * factor
    pixels_tall = target * m.height
    minima = C.search(m, truth.plane, truth.near, [C.Constraint("height", value=pixels_tall)])
    assert minima[0].s == pytest.approx(pixels_tall / m.height, rel=1e-9)
    assert minima[0].residual <= 1e-20
    r = reconstruct(m, truth.pixels, s=("height", pixels_tall), near=truth.near)
    assert r.s[0] == pytest.approx(pixels_tall / 70)


def test_height_constraint_below_s_min_ends_at_s_min():
    m = HUMAN
    truth = make_truth(m, random_pose(m, np.random.default_rng(0)), 4.0)
    too_short = 0.5 * truth.s_min * m.height
    minima = C.search(m, truth.plane, truth.near, [C.Constraint("height", value=too_short)])
    assert minima[0].s == pytest.approx(truth.s_min, rel=1e-9)
    assert minima[0].residual > 0.1


# ------------------------------------------------------------------ combining, API
def test_weighted_sum_of_constraints_is_the_sum_of_residuals():
    rng = np.random.default_rng(4)
    pts = rng.normal(size=(5, 3)) * 3
    m = chain_model(np.linalg.norm(np.diff(pts, axis=0), axis=-1), height=10.0)
    truth = make_truth(m, pts, 2.0)
    cs = [C.Constraint("coplanar", tuple(m.joints), weight=2.0),
          C.Constraint("perpendicular", segments=("s1", "s2")),
          C.Constraint("height", value=25.0, weight=0.5)]
    grid = np.linspace(truth.s_min, 3 * truth.s_min, 9)
    total = C.objective(m, truth.plane, truth.near, cs)(grid)
    parts = sum(C.objective(m, truth.plane, truth.near, [c])(grid) for c in cs)
    np.testing.assert_allclose(total, parts, rtol=1e-12)
    assert (total >= 0).all()


def test_objective_clamps_below_s_min():
    rng = np.random.default_rng(9)
    pts = rng.normal(size=(4, 3))
    m = chain_model(np.linalg.norm(np.diff(pts, axis=0), axis=-1))
    truth = make_truth(m, pts, 2.0)
    f = C.objective(m, truth.plane, truth.near, [C.Constraint("coplanar", tuple(m.joints))])
    assert f.s_min == pytest.approx(truth.s_min, rel=1e-9)
    np.testing.assert_allclose(f(np.array([0.5 * truth.s_min])), f(np.array([truth.s_min])))


@pytest.mark.parametrize("data", [
    {"kind": "closure", "joints": ["a", "b"], "value": 2.5},
    {"kind": "coplanar", "joints": ["a", "b", "c", "d"], "weight": 0.5},
    {"kind": "perpendicular", "segments": ["x", "y"]},
    {"kind": "angle", "segments": ["x", "y"], "value": 30.0},
    {"kind": "height", "value": 400.0},
    {"kind": "colinear", "joints": ["a", "b", "c"]},
])
def test_constraint_dict_round_trip(data):
    c = C.Constraint.from_dict(data)
    assert c.to_dict() == data
    assert C.Constraint.from_dict(c.to_dict()) == c
    assert c.kind in c.describe()


def test_closing_constraints_of_a_model_without_loops_is_empty():
    assert C.closing_constraints(HUMAN) == []
    m = Model.from_dict(chain_dict([1.0, 2.0, 1.5], closing_length=0.0))
    assert C.closing_constraints(m) == [C.Constraint("closure", ("j3", "j0"), value=0.0)]


# ------------------------------------------------------------------ bad input: a ConstraintError naming the offender
def _plane_and_near(model, seed=0):
    truth = make_truth(model, random_pose(model, np.random.default_rng(seed)), 3.0)
    return truth.plane, truth.near


@pytest.mark.parametrize("constraint, match", [
    (C.Constraint("closure", ("left_hand", "tail")), "no joint 'tail'"),
    (C.Constraint("coplanar", ("left_hand", "right_hand", "left_foot", "wing")), "no joint 'wing'"),
    (C.Constraint("perpendicular", segments=("spine", "neck")), "no segment 'neck'"),
    (C.Constraint("angle", segments=("spine",), value=30), "exactly two segments"),
    (C.Constraint("closure", ("left_hand",)), "exactly 2 joints"),
    (C.Constraint("coplanar", ("left_hand", "right_hand", "left_foot")), "at least 4 joints"),
    (C.Constraint("colinear", ("left_hand", "left_hand", "left_foot")), "listed twice"),
    (C.Constraint("closure", ("left_hand", "right_hand"), value=-1), "negative"),
    (C.Constraint("height", value=0), "positive"),
    (C.Constraint("closure", ("left_hand", "right_hand"), weight=-1), "weight"),
    (C.Constraint("wiggle"), "unknown kind 'wiggle'"),
])
def test_bad_constraint_is_a_constraint_error(constraint, match):
    plane, near = _plane_and_near(HUMAN)
    with pytest.raises(ConstraintError, match=match):
        C.search(HUMAN, plane, near, [constraint])


def test_height_constraint_needs_model_height():
    m = chain_model([1, 2, 3])
    plane, near = _plane_and_near(m)
    with pytest.raises(ConstraintError, match="'chain' has no 'height'"):
        C.search(m, plane, near, [C.Constraint("height", value=100)])


def test_no_constraints():
    plane, near = _plane_and_near(HUMAN)
    with pytest.raises(ConstraintError, match="no constraints"):
        C.search(HUMAN, plane, near, [])


@pytest.mark.parametrize("data", [None, [], {"kind": "glue"}, {"joints": ["a", "b"]},
                                  {"kind": "angle", "value": "30"}, {"kind": "angle", "value": float("nan")},
                                  {"kind": "height", "value": True}])
def test_constraint_from_bad_dict(data):
    with pytest.raises(ConstraintError):
        C.Constraint.from_dict(data, where="constraints[3]")


def test_search_with_wrong_near_shape():
    plane, _ = _plane_and_near(HUMAN)
    with pytest.raises(InputError):
        C.search(HUMAN, plane, np.ones(3, bool), [C.Constraint("closure", ("left_hand", "right_hand"))])


@pytest.mark.parametrize("data", [{"kind": "closure", "joints": ["a", "b"], "weight": "heavy"},
                                  {"kind": "closure", "joints": 5},
                                  {"kind": "perpendicular", "segments": "ab"}])
def test_constraint_from_dict_unchecked_fields(data):
    with pytest.raises(ConstraintError):
        C.Constraint.from_dict(data)


@SOME
@given(kind=st.sampled_from(C.KINDS + ("wiggle",)), joints=st.lists(NAMES, max_size=5),
       segments=st.lists(NAMES, max_size=3), value=st.floats(-10, 400), weight=st.floats(-1, 3))
def test_fuzz_constraint_search(kind, joints, segments, value, weight):
    plane, near = _plane_and_near(HUMAN, seed=3)
    c = C.Constraint(kind, tuple(joints), tuple(segments), value, weight)
    out = only_typed_errors(C.search, HUMAN, plane, near, [c], None, 24, 30)
    if isinstance(out, list):
        assert all(np.isfinite(m.residual) and m.residual >= 0 for m in out)
