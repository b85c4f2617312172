"""core.solve.reconstruct: ``reconstruct`` and ``parse_points`` recover the truth, and bad input is a
typed ``PhotoPoseError`` whose message names the offender (joint, frame, segment).

The fuzzers at the end feed random points and pixels and accept only typed errors."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from helpers import (FEW, HUMAN, NAMES, SAFE_INT, SOME, Truth, assert_reprojects, chain_model, frame_stacks,
                     good_pixels, leaves, make_truth, near_rows, only_typed_errors, random_pose, root_to_zero,
                     size_of, truths)
from core.errors import InputError, ModelError, PhotoPoseError, ScaleError
from core.solve import solver
from core.solve.reconstruct import parse_points, reconstruct

N = len(HUMAN.observed)


# ======================================================================= truth recovery
@SOME
@given(truth=truths(with_aspect=True), factor=st.floats(1.0, 4.0), data=st.data())
def test_reconstruct_reprojects_onto_input(truth: Truth, factor, data):
    m = truth.model
    near = near_rows(data, m)
    r = reconstruct(m, truth.pixels, s=truth.s_min * factor, near=near, aspect=truth.aspect)
    assert_reprojects(m, r.joints, truth.pixels[None], r.s, truth.aspect)
    assert r.joints[0, m.joint_index(m.root), 2] == 0.0
    assert not r.inferred.any()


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


# ====================================================================== coordinates
@pytest.mark.parametrize("joint", ["left_shoulder", "right_hand", "left_knee", "right_foot"])
@pytest.mark.parametrize("value, why", [
    ((np.inf, 3.0), "infinite"), ((2.0, -np.inf), "infinite"), ((np.nan, 3.0), "one coordinate"),
    ((1.5e7, 0.0), "absurdly large"), ((0.0, -2e8), "absurdly large"), ((1e300, 1e300), "absurdly"),
])
def test_bad_coordinate_names_the_joint(joint, value, why):
    pixels, _ = good_pixels()
    pixels[HUMAN.observed.index(joint)] = value
    with pytest.raises(InputError) as info:
        reconstruct(HUMAN, pixels)
    assert f"'{joint}'" in str(info.value) and why in str(info.value)
    with pytest.raises(InputError, match=f"'{joint}'"):
        solver.as_points(HUMAN, pixels)


def test_bad_coordinate_in_a_later_frame_names_frame_and_joint():
    pixels, _ = good_pixels()
    frames = np.stack([pixels, pixels, pixels])
    frames[2, HUMAN.observed.index("left_elbow"), 1] = np.inf
    with pytest.raises(InputError, match=r"frame 2: joint 'left_elbow' is infinite"):
        reconstruct(HUMAN, frames)


def test_coordinates_just_inside_the_limit_are_fine():
    pixels, truth = good_pixels()
    pixels = pixels / np.abs(pixels).max() * 9.9e6
    r = reconstruct(HUMAN, pixels)
    assert np.isfinite(r.joints).all()


@pytest.mark.parametrize("joint", ["left_elbow", "right_hip"])
def test_missing_joint_with_infer_false_names_it(joint):
    pixels, _ = good_pixels()
    pixels[HUMAN.observed.index(joint)] = np.nan
    with pytest.raises(InputError, match=f"'{joint}' is missing"):
        reconstruct(HUMAN, pixels, infer=False)


# ====================================================================== shapes
@pytest.mark.parametrize("shape", [(N, 3), (N - 1, 2), (N + 1, 2), (2, N), (N,), (3, 2, N, 2), (1, N, 1)])
def test_wrong_keypoint_shape_is_an_input_error_listing_the_joints(shape):
    with pytest.raises(InputError) as info:
        reconstruct(HUMAN, np.ones(shape))
    message = str(info.value)
    assert str(shape) in message and "taylor_human" in message and "left_shoulder" in message


@pytest.mark.parametrize("points", [5.0, "pixels", [[1, 2], [3]], [[1, "a"]] * N, {"a": 1}, None,
                                    [[1 + 2j, 0]] * N])
def test_non_numeric_keypoints_are_an_input_error(points):
    with pytest.raises(InputError):
        reconstruct(HUMAN, points)


def test_wrong_near_shapes_and_types():
    pixels, _ = good_pixels()
    with pytest.raises(InputError, match=r"\(3,\)"):
        reconstruct(HUMAN, pixels, s=10.0, near=np.ones(3, bool))
    with pytest.raises(InputError, match=r"\(2, 11\)"):
        reconstruct(HUMAN, pixels, s=10.0, near=np.ones((2, 11), bool))
    with pytest.raises(InputError, match="booleans"):
        reconstruct(HUMAN, pixels, s=10.0, near=np.ones(11, int))
    with pytest.raises(InputError, match="'sideways'"):
        reconstruct(HUMAN, pixels, s=10.0, near="sideways")


def test_zero_frames_is_an_error():
    with pytest.raises(InputError, match="no frames"):
        reconstruct(HUMAN, np.zeros((0, N, 2)))
    with pytest.raises(InputError):
        reconstruct(HUMAN, [])


def test_empty_points_dict_is_an_error():
    pixels = parse_points(HUMAN, {})
    assert np.isnan(pixels).all()
    with pytest.raises(PhotoPoseError, match="no segment has both of its joints located"):
        reconstruct(HUMAN, pixels)


def test_all_joints_on_one_pixel_is_an_error():
    with pytest.raises(InputError, match="one pixel"):
        reconstruct(HUMAN, np.full((N, 2), 100.0))


# ====================================================================== parse_points
def test_parse_points_unknown_joint_is_named():
    with pytest.raises(InputError, match="no joint 'left_wing'") as info:
        parse_points(HUMAN, {"left_wing": [1, 2]})
    assert "left_shoulder" in str(info.value)        # lists the known joints


def test_parse_points_midpoint_is_refused_by_name():
    with pytest.raises(InputError, match="'hip_center' is the midpoint of left_hip and right_hip"):
        parse_points(HUMAN, {"hip_center": [1, 2]})


@pytest.mark.parametrize("value, match", [
    ([1], "must be \\[u, v\\], \\[u, v, confidence\\] or null"), ("12", "or null"), (3, "or null"),
    ([1, "2"], "coordinate '2' is not a number"), ([True, 2], "coordinate True"),
    ([1, 2, 3, 4], "must be \\[u, v\\]"), ([1, 2, "high"], "confidence 'high' is not a number"),
    ({"u": 1}, "or null"),
])
def test_parse_points_bad_value_names_the_joint(value, match):
    with pytest.raises(InputError, match=match) as info:
        parse_points(HUMAN, {"left_knee": value}, where="frame 7")
    assert "'left_knee'" in str(info.value) and "frame 7" in str(info.value)


def test_parse_points_not_a_mapping():
    with pytest.raises(InputError, match="expected an object"):
        parse_points(HUMAN, [[1, 2]] * N)


def test_parse_points_null_means_missing():
    pixels = parse_points(HUMAN, {"left_knee": None, "left_hip": [1.0, 2.0]})
    assert np.isnan(pixels[HUMAN.observed.index("left_knee")]).all()
    np.testing.assert_array_equal(pixels[HUMAN.observed.index("left_hip")], [1.0, 2.0])


# ====================================================================== scale
def test_s_below_s_min_names_the_segment():
    pixels, truth = good_pixels()
    lo, limiting = solver.s_min(HUMAN, truth.plane[None])
    name = HUMAN.tree[int(limiting[0])].name
    with pytest.raises(ScaleError, match=f"set by segment '{name}'") as info:
        reconstruct(HUMAN, pixels, s=0.9 * float(lo[0]))
    assert info.value.segment == name


@pytest.mark.parametrize("s", [0, -1.0, float("nan"), float("inf"), np.array([-2.0])])
def test_non_positive_or_non_finite_s(s):
    pixels, _ = good_pixels()
    with pytest.raises(InputError, match="positive finite"):
        reconstruct(HUMAN, pixels, s=s)


@pytest.mark.parametrize("s, error, match", [
    ("max", InputError, "'max'"), (True, InputError, "True"), (None, InputError, "None"),
    (("height", -3), InputError, "positive"), (("height", float("nan")), InputError, "positive"),
    (("parallel", "tail"), ModelError, "'tail'"), (("width", 3), InputError, "width"),
])
def test_bad_scale_policy(s, error, match):
    pixels, _ = good_pixels()
    with pytest.raises(error, match=match):
        reconstruct(HUMAN, pixels, s=s)


def test_height_policy_needs_a_model_height():
    m = chain_model([1, 2])
    with pytest.raises(InputError, match="'chain' has no relative 'height'"):
        reconstruct(m, [[0, 0], [1, 1], [2, 0]], s=("height", 100))


def test_parallel_policy_with_a_missing_joint():
    pixels, _ = good_pixels()
    pixels[HUMAN.observed.index("left_hand")] = np.nan
    with pytest.raises(InputError, match="'left_forearm' has a missing joint"):
        reconstruct(HUMAN, pixels, s=("parallel", "left_forearm"))


@pytest.mark.parametrize("aspect", [0, -1.0, float("nan"), float("inf")])
def test_bad_aspect(aspect):
    pixels, _ = good_pixels()
    with pytest.raises(InputError, match="aspect"):
        reconstruct(HUMAN, pixels, aspect=aspect)


def test_bad_focal_and_principal_point():
    pixels, _ = good_pixels()
    with pytest.raises(InputError, match="focal length"):
        reconstruct(HUMAN, pixels, s=10.0, focal=-100.0)
    with pytest.raises(InputError, match="focal length"):
        reconstruct(HUMAN, pixels, s=10.0, focal=float("nan"))
    with pytest.raises(InputError, match="principal point"):
        reconstruct(HUMAN, pixels, s=10.0, focal=800.0, principal=[1, 2, 3])
    with pytest.raises(InputError, match="principal point"):
        reconstruct(HUMAN, pixels, s=10.0, focal=800.0, principal=[1, float("inf")])
    hand = HUMAN.observed.index("left_hand")
    pixels[hand] = np.nan        # a hidden joint with a focal length: inferred, not refused
    assert reconstruct(HUMAN, pixels, focal=800.0).inferred[0, HUMAN.joint_index("left_hand")]


# ====================================================================== near mapping
def test_near_mapping_with_a_wrong_joint_names_segment_and_joint():
    pixels, _ = good_pixels()
    with pytest.raises(InputError) as info:
        reconstruct(HUMAN, pixels, near={"left_thigh": "left_hand"})
    message = str(info.value)
    assert "'left_thigh'" in message and "'left_hand'" in message
    assert "'left_hip'" in message and "'left_knee'" in message


def test_near_mapping_with_unknown_or_closing_segment():
    pixels, _ = good_pixels()
    with pytest.raises(ModelError, match="no segment 'tail'"):
        reconstruct(HUMAN, pixels, near={"tail": "left_hip"})
    m = chain_model([1, 1], closing_length=1.5)
    with pytest.raises(ModelError, match="'close' closes a loop"):
        reconstruct(m, [[0, 0], [10, 0], [5, 5]], near={"close": "j0"})


# ====================================================================== huge numbers, non-numeric s, aspect, focal
def test_huge_integer_point():
    with pytest.raises(InputError, match="'left_hand'"):
        parse_points(HUMAN, {"left_hand": [10 ** 400, 3]})


def test_huge_integer_keypoint_array():
    pixels, _ = good_pixels()
    points = pixels.tolist()
    points[2][0] = 10 ** 400
    with pytest.raises(InputError):
        reconstruct(HUMAN, points)


def test_per_frame_s_of_wrong_length():
    pixels, _ = good_pixels()
    with pytest.raises(InputError):
        reconstruct(HUMAN, np.stack([pixels, pixels]), s=[5.0, 6.0, 7.0])


def test_non_numeric_s_array():
    pixels, _ = good_pixels()
    with pytest.raises(InputError):
        reconstruct(HUMAN, pixels, s=np.array(["big"]))


@pytest.mark.parametrize("aspect", ["1.0", None])
def test_non_numeric_aspect(aspect):
    pixels, _ = good_pixels()
    with pytest.raises(InputError, match="aspect"):
        reconstruct(HUMAN, pixels, aspect=aspect)


@pytest.mark.parametrize("focal, principal", [("800", (0, 0)), (800.0, "centre")])
def test_non_numeric_focal_or_principal(focal, principal):
    pixels, _ = good_pixels()
    with pytest.raises(InputError):
        reconstruct(HUMAN, pixels, s=10.0, focal=focal, principal=principal)


# ====================================================================== fuzzing
@SOME
@given(points=st.dictionaries(NAMES | st.text(max_size=5),
                              st.none() | st.lists(st.floats(allow_nan=True, allow_infinity=True)
                                                   | SAFE_INT | st.text(max_size=3) | st.booleans(),
                                                   max_size=3) | leaves, max_size=14))
def test_fuzz_parse_points_and_reconstruct(points):
    out = only_typed_errors(parse_points, HUMAN, points)
    if isinstance(out, np.ndarray):
        only_typed_errors(reconstruct, HUMAN, out)


@SOME
@given(pixels=hnp.arrays(float, (N, 2), elements=st.floats(-1e3, 1e3) | st.just(np.nan)),
       s=st.just("min") | st.floats(0.01, 100.0), auto=st.booleans())
def test_fuzz_reconstruct_with_missing_joints(pixels, s, auto):
    pixels[np.isnan(pixels).any(-1)] = np.nan           # whole joints missing, not half
    out = only_typed_errors(reconstruct, HUMAN, pixels, s, "auto" if auto else None)
    if not isinstance(out, PhotoPoseError):
        assert np.isfinite(out.joints).all()
        assert np.allclose(np.linalg.norm(out.joints[0, HUMAN.seg_b] - out.joints[0, HUMAN.seg_a],
                                          axis=-1), HUMAN.lengths, rtol=1e-9)


def test_auto_near_ends_come_with_a_confidence_per_segment_and_what_to_check_first():
    from helpers import standing_human
    joints = standing_human(yaw=30.0, pitch=15.0)
    truth = make_truth(HUMAN, joints, 5.0)
    result = reconstruct(HUMAN, truth.pixels)
    out = result.frame(0)
    assert set(out["confidence"]) == {seg.name for seg in HUMAN.tree}
    assert all(0.0 <= p <= 1.0 for p in out["confidence"].values())
    assert set(out["check_first"]) <= set(out["confidence"])
    # every clearly foreshortened segment chosen with less than 0.8 is listed, nothing else
    dz = np.abs(result.joints[0, HUMAN.seg_b, 2] - result.joints[0, HUMAN.seg_a, 2])
    expect = [seg.name for k, seg in enumerate(HUMAN.tree)
              if result.confidence[0, k] < 0.8 and dz[k] > 0.2 * seg.length]
    assert out["check_first"] == expect
    # flipping a confident, clearly foreshortened segment by hand makes it unlikely
    k = int(np.argmax(np.where(dz > 0.2 * HUMAN.lengths, result.confidence[0], -1)))
    near = result.near[0].copy()
    near[k] = ~near[k]
    flipped = reconstruct(HUMAN, truth.pixels, near=near)
    assert flipped.confidence[0, k] == pytest.approx(1 - result.confidence[0, k], abs=0.2)
    assert HUMAN.tree[k].name in flipped.frame(0)["check_first"]
