"""Bad input: every failure is a typed ``PhotoPoseError`` whose message names the offender.

Known core bugs are pinned by ``xfail(strict=True)`` tests (see their reasons);
the fuzzers below them steer clear of exactly those inputs so that they stay
meaningful for everything else.
"""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest
from hypothesis import Phase, assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from conftest import HUMAN, MANY, SOME, _QUIET, chain_dict, chain_model, make_truth, random_pose
from core import Model, jsonio, load_model
from core.solve import family, perspective, solver
from core.rank import ranking
from core.solve import constraints as C
from core.errors import (ConstraintError, InferenceError, InputError, JSONFormatError, ModelError,
                         PhotoPoseError, ScaleError)
from core.solve.reconstruct import parse_points, reconstruct

N = len(HUMAN.observed)


def good_pixels(seed=0, s=5.0):
    truth = make_truth(HUMAN, random_pose(HUMAN, np.random.default_rng(seed)), s)
    return truth.pixels.copy(), truth


def human_dict():
    return copy.deepcopy(HUMAN.to_dict())


def test_every_error_class_is_a_photo_pose_error():
    for cls in (ModelError, InputError, ScaleError, ConstraintError, InferenceError, JSONFormatError):
        assert issubclass(cls, PhotoPoseError)
    assert issubclass(PhotoPoseError, Exception)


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


# ====================================================================== models
def expect_model_error(data, *fragments):
    with pytest.raises(ModelError) as info:
        Model.from_dict(data)
    message = str(info.value)
    for fragment in fragments:
        assert fragment in message, f"{fragment!r} not in {message!r}"
    return message


def test_duplicate_joint_names():
    data = chain_dict([1, 2])
    data["joints"].append("j1")
    expect_model_error(data, "duplicate joint 'j1'")
    data = human_dict()
    data["midpoints"]["left_knee"] = ["left_hip", "left_foot"]
    expect_model_error(data, "duplicate joint 'left_knee'")


def test_duplicate_segment_names():
    data = chain_dict([1, 2, 3])
    data["segments"][2]["name"] = "s1"
    expect_model_error(data, "duplicate segment 's1'")


@pytest.mark.parametrize("length", [0, 0.0, -1, -0.5])
def test_non_positive_segment_length_names_the_segment(length):
    data = chain_dict([1, 2, 3])
    data["segments"][1]["length"] = length
    expect_model_error(data, "segment 's2'", "positive")


@pytest.mark.parametrize("length", [float("nan"), float("inf"), "2", None, True, [2]])
def test_non_numeric_segment_length_names_the_segment(length):
    data = chain_dict([1, 2, 3])
    data["segments"][2]["length"] = length
    expect_model_error(data, "segment 's3'", "length")


def test_zero_length_is_allowed_only_for_a_closing_segment():
    m = Model.from_dict(chain_dict([1, 2], closing_length=0))
    assert m.closing[0].length == 0.0
    data = chain_dict([1, 2], closing_length=-1)
    expect_model_error(data, "segment 'close'", "positive")


def test_segment_on_an_unknown_joint():
    data = chain_dict([1, 2])
    data["segments"][1]["joints"] = ["j1", "j9"]
    expect_model_error(data, "segment 's2'", "unknown joint 'j9'")


def test_segment_joining_a_joint_to_itself():
    data = chain_dict([1, 2])
    data["segments"][1]["joints"] = ["j1", "j1"]
    expect_model_error(data, "segment 's2'", "itself")


def test_loop_not_declared_closing_names_the_segment():
    data = chain_dict([1, 2, 3])
    data["segments"].append({"name": "back", "joints": ["j3", "j0"], "length": 2.0})
    message = expect_model_error(data, "segment 'back'", "closing")
    assert '"closing": true' in message
    data["segments"][-1]["closing"] = True
    assert Model.from_dict(data).closing[0].name == "back"


def test_human_loop_through_the_girdles_must_be_closing():
    data = human_dict()
    data["segments"].append({"name": "diagonal", "joints": ["left_shoulder", "right_hip"], "length": 30})
    expect_model_error(data, "segment 'diagonal'", "closing")


def test_disconnected_joint_is_named():
    data = chain_dict([1, 2])
    data["joints"].append("stray")
    expect_model_error(data, "'stray'", "not connected")
    data = chain_dict([1, 2, 3])
    data["segments"][1]["closing"] = True        # j1-j2 no longer in the tree: j2, j3 float
    message = expect_model_error(data, "not connected")
    assert "'j2'" in message and "'j3'" in message


@pytest.mark.parametrize("mutate, fragments", [
    (lambda d: d.update(root="nowhere"), ["root 'nowhere'"]),
    (lambda d: d.update(colour="red"), ["unknown model key", "'colour'"]),
    (lambda d: d.update(name=""), ["'name'"]),
    (lambda d: d.update(joints=[]), ["'joints'"]),
    (lambda d: d.update(segments=[]), ["'segments'"]),
    (lambda d: d.update(height=-70), ["'height'"]),
    (lambda d: d["midpoints"].update(hip_center=["left_hip", "pelvis"]), ["'hip_center'", "'pelvis'"]),
    (lambda d: d["midpoints"].update(hip_center=["left_hip", "left_hip"]), ["'hip_center'"]),
    (lambda d: d["midpoints"].update(hip_center=["left_hip"]), ["'hip_center'"]),
    (lambda d: d["segments"][0].update(closing="yes"), ["'left_forearm'", "closing"]),
    (lambda d: d["segments"].__setitem__(3, "oops"), ["segment #4"]),
    (lambda d: d["prior"]["hinges"][0].update(bend="sideways"), ["hinge 'bend'", "'sideways'"]),
    (lambda d: d["prior"]["hinges"][0].update(parent="wing"), ["unknown segment 'wing'"]),
    (lambda d: d["prior"]["limits"][0].update(max_deg=-5), ["limit 'max_deg'"]),
    (lambda d: d["prior"]["torso"].update(up=["hip_center", "head"]), ["unknown joint 'head'"]),
    (lambda d: d["prior"].update(torso=5), ["'torso'"]),
    (lambda d: d["prior"]["rest"].update(spine="upward"), ["'spine'", "'upward'"]),
])
def test_human_model_mutations_are_named(mutate, fragments):
    data = human_dict()
    mutate(data)
    expect_model_error(data, *fragments)


def test_midpoints_defined_in_a_circle():
    data = {"name": "circle", "joints": ["a", "b"],
            "midpoints": {"m": ["a", "n"], "n": ["b", "m"]},
            "segments": [{"name": "ab", "joints": ["a", "b"], "length": 1}]}
    expect_model_error(data, "circle")


def test_model_must_be_an_object():
    for data in ([], "model", None, 5):
        expect_model_error(data, "JSON object")


def test_unknown_preset_or_file_is_named(tmp_path):
    with pytest.raises(ModelError, match="'stick_insect'"):
        load_model("stick_insect")
    bad = tmp_path / "model.json"
    bad.write_text('{"name": "x",\n "joints": [}\n')
    with pytest.raises(JSONFormatError) as info:
        load_model(str(bad))
    assert str(bad) in str(info.value) and "line 2" in str(info.value)


def test_lookup_errors_name_the_missing_thing():
    with pytest.raises(ModelError, match="no joint 'tail'"):
        HUMAN.joint_index("tail")
    with pytest.raises(ModelError, match="no segment 'tail'"):
        HUMAN.segment("tail")
    with pytest.raises(ModelError, match="'tail'"):
        HUMAN.with_lengths({"tail": 3})
    m = chain_model([1, 1], closing_length=1)
    with pytest.raises(ModelError, match="'close' closes a loop"):
        m.tree_index("close")


def test_prior_hinge_without_a_shared_joint_is_refused_at_load():
    data = human_dict()
    data["prior"]["hinges"][0]["child"] = "spine"
    with pytest.raises(ModelError, match="'left_upper_arm' and 'spine' share no joint"):
        Model.from_dict(data)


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


def test_family_s_max_below_s_min():
    _, truth = good_pixels()
    with pytest.raises(InputError, match="below s_min"):
        family.family(HUMAN, truth.plane, s_max=0.5 * truth.s_min)
    with pytest.raises(InputError, match="at least one sample"):
        family.family(HUMAN, truth.plane, samples=0)


def test_too_many_segments_to_enumerate():
    with pytest.raises(InputError, match="17 segments"):
        ranking.combinations(17)
    m = chain_model([1.0] * 17)
    pixels = np.column_stack([np.arange(18.0), np.zeros(18)])
    plane = solver.image_plane(m, pixels[None])[0]
    with pytest.raises(InputError, match="17 segments"):
        family.family(m, plane)             # the family is every one of the 2^17 rows
    with pytest.raises(InputError, match="top"):
        ranking.rank(HUMAN, good_pixels()[1].plane, 5.0, top=0)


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
    pixels[0] = np.nan
    with pytest.raises(InputError, match="every joint"):
        reconstruct(HUMAN, pixels, s=10.0, focal=800.0)


def test_perspective_infeasible_depth_raises_scale_error():
    pixels, truth = good_pixels()
    near = truth.near[None]
    with pytest.raises(ScaleError, match=r"segment '\w+' .* cannot reach .*perspective s_min = ") as info:
        perspective.solve(HUMAN, pixels[None], 800.0, (0.0, 0.0), np.array([0.2 * truth.s_min]), near)
    assert info.value.segment in [s.name for s in HUMAN.tree]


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


# ====================================================================== JSON
@pytest.mark.parametrize("text, line, column", [
    ('{"a": 1,}', 1, 9),
    ('{\n  "name": "x",\n  "joints": ["a" "b"]\n}', 3, 18),
    ('[1, 2\n', 2, 1),
    ('{"a": tru}', 1, 7),
    ('\n\n   }', 3, 4),
    ('{"a": 1} extra', 1, 10),
    ("{'a': 1}", 1, 2),
])
def test_malformed_json_names_line_and_column(text, line, column):
    with pytest.raises(JSONFormatError) as info:
        jsonio.loads(text, "pose.json")
    message = str(info.value)
    assert message.startswith("pose.json: ")
    assert f"line {line}" in message and f"column {column}" in message
    assert (info.value.line, info.value.column) == (line, column)
    assert info.value.source == "pose.json"


@pytest.mark.parametrize("text", ["", "   \n\t ", "NaN", '{"a": Infinity}', "[-Infinity]"])
def test_empty_and_non_finite_json(text):
    with pytest.raises(JSONFormatError) as info:
        jsonio.loads(text, "x.json")
    assert str(info.value).startswith("x.json: ")


def test_json_files(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        jsonio.load(tmp_path / "absent.json")
    with pytest.raises(InputError, match="is a directory"):
        jsonio.load(tmp_path)
    latin = tmp_path / "latin.json"
    latin.write_bytes(b'{"name": "caf\xe9"}')
    with pytest.raises(JSONFormatError, match="not UTF-8"):
        jsonio.load(latin)
    broken = tmp_path / "broken.json"
    broken.write_text('{\n "a": [1, 2,\n}')
    with pytest.raises(JSONFormatError, match=r"broken\.json: line 3, column 1"):
        jsonio.load(broken)
    good = tmp_path / "good.json"
    good.write_text(jsonio.dumps({"a": [1, 2.5, None]}))
    assert jsonio.load(good) == {"a": [1, 2.5, None]}


@pytest.mark.parametrize("value", ["3", None, True, float("nan"), [1]])
def test_finite_number_names_what(value):
    with pytest.raises(InputError, match="focal"):
        jsonio.finite_number(value, "focal")


# ====================================================================== constraints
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


# ====================================================================== known bugs
@pytest.mark.parametrize("field", ["length", "height"])
def test_huge_integer_in_model_json(field):
    text = json.dumps(chain_dict([1.0, 2.0], height=5.0))
    digits = "1" + "0" * 400
    if field == "length":
        text = text.replace('"length": 1.0', f'"length": {digits}', 1)
    else:
        text = text.replace('"height": 5.0', f'"height": {digits}', 1)
    with pytest.raises(ModelError, match=field):
        Model.from_dict(jsonio.loads(text))


@pytest.mark.parametrize("key, value", [("hinges", 5), ("hinges", ["knee"]), ("limits", [3]),
                                        ("twists", "spine"), ("rest", ["down"])])
def test_malformed_prior_lists(key, value):
    data = human_dict()
    data["prior"][key] = value
    with pytest.raises(ModelError, match=key[:-1] if key != "rest" else "rest"):
        Model.from_dict(data)


def test_deeply_nested_json():
    with pytest.raises(JSONFormatError):
        jsonio.loads("[" * 100_000)


def test_overlong_integer_json_names_line_and_column():
    with pytest.raises(JSONFormatError) as info:
        jsonio.loads('{"u": ' + "7" * 5000 + "}")
    assert "line 1" in str(info.value) and "NaN" not in str(info.value)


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


# ====================================================================== fuzzing
SAFE_INT = st.integers(-10 ** 12, 10 ** 12)   # huge ints: see test_huge_integer_in_model_json
NAMES = st.sampled_from(list(HUMAN.joints) + [s.name for s in HUMAN.segments]
                        + ["j0", "j1", "j2", "s1", "s2", "close", "x", ""])
KEYS = st.sampled_from(["name", "joints", "midpoints", "root", "segments", "length", "closing",
                        "height", "description", "source", "units", "prior", "a", "b"])
leaves = (st.none() | st.booleans() | SAFE_INT | st.floats(allow_nan=True, allow_infinity=True)
          | st.text(max_size=6) | NAMES)
json_values = st.recursive(
    leaves, lambda inner: st.lists(inner, max_size=4) | st.dictionaries(KEYS | st.text(max_size=5),
                                                                         inner, max_size=4),
    max_leaves=12)


def _paths(value, prefix=()):
    yield prefix
    if isinstance(value, dict):
        for k, v in value.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield from _paths(v, prefix + (i,))


@st.composite
def mutated(draw, base, where=()):
    """``base`` with a few random edits (replace, delete, insert) under the path ``where``."""
    data = copy.deepcopy(base)
    for _ in range(draw(st.integers(1, 3))):
        node = data
        for key in where:
            node = node[key]
        paths = [p for p in _paths(node) if p]
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent = node
        for key in path[:-1]:
            parent = parent[key]
        op = draw(st.sampled_from(["replace", "replace", "delete", "insert"]))
        if op == "replace":
            parent[path[-1]] = draw(json_values)
        elif op == "delete":
            del parent[path[-1]]
        elif isinstance(parent, dict):
            parent[draw(KEYS)] = draw(json_values)
        else:
            parent.insert(draw(st.integers(0, len(parent))), draw(json_values))
    return data


def _only_typed_errors(fn, *args):
    try:
        return fn(*args)
    except PhotoPoseError as exc:
        assert str(exc), "an error without a message"
        return exc


BASES = [chain_dict([1.0, 2.0, 3.0], closing_length=1.5, height=4.0),
         {k: v for k, v in HUMAN.to_dict().items() if k != "prior"}]


@MANY
@given(data=st.sampled_from(BASES).flatmap(mutated))
def test_fuzz_model_from_dict_mutations(data):
    assume("prior" not in data)     # prior blocks: see test_fuzz_model_prior_mutations
    out = _only_typed_errors(Model.from_dict, data)
    if isinstance(out, Model):
        assert Model.from_dict(out.to_dict()).to_dict() == out.to_dict()


@SOME
@given(data=st.dictionaries(KEYS, json_values, max_size=8) | json_values)
def test_fuzz_model_from_random_dicts(data):
    assume(not (isinstance(data, dict) and "prior" in data))
    _only_typed_errors(Model.from_dict, data)


@settings(max_examples=300, deadline=None, derandomize=True, database=None,
          suppress_health_check=_QUIET, phases=(Phase.explicit, Phase.generate))
@given(data=mutated(HUMAN.to_dict(), where=("prior",)))
def test_fuzz_model_prior_mutations(data):
    _only_typed_errors(Model.from_dict, data)


JSONISH = st.text(alphabet='{}[]":,0123456789.-+eE truefalsnulNaIiy\n\t\\/u', max_size=60)


@MANY
@given(text=JSONISH | st.text(max_size=40) | json_values.map(json.dumps))
def test_fuzz_jsonio_loads(text):
    out = _only_typed_errors(jsonio.loads, text, "fuzz.json")
    if isinstance(out, JSONFormatError):
        assert str(out).startswith("fuzz.json: ")
    else:
        assert out == json.loads(text)


@SOME
@given(points=st.dictionaries(NAMES | st.text(max_size=5),
                              st.none() | st.lists(st.floats(allow_nan=True, allow_infinity=True)
                                                   | SAFE_INT | st.text(max_size=3) | st.booleans(),
                                                   max_size=3) | leaves, max_size=14))
def test_fuzz_parse_points_and_reconstruct(points):
    out = _only_typed_errors(parse_points, HUMAN, points)
    if isinstance(out, np.ndarray):
        _only_typed_errors(reconstruct, HUMAN, out)


@SOME
@given(pixels=hnp.arrays(float, (N, 2), elements=st.floats(-1e3, 1e3) | st.just(np.nan)),
       s=st.just("min") | st.floats(0.01, 100.0), auto=st.booleans())
def test_fuzz_reconstruct_with_missing_joints(pixels, s, auto):
    pixels[np.isnan(pixels).any(-1)] = np.nan           # whole joints missing, not half
    out = _only_typed_errors(reconstruct, HUMAN, pixels, s, "auto" if auto else None)
    if not isinstance(out, PhotoPoseError):
        assert np.isfinite(out.joints).all()
        assert np.allclose(np.linalg.norm(out.joints[0, HUMAN.seg_b] - out.joints[0, HUMAN.seg_a],
                                          axis=-1), HUMAN.lengths, rtol=1e-9)


@SOME
@given(kind=st.sampled_from(C.KINDS + ("wiggle",)), joints=st.lists(NAMES, max_size=5),
       segments=st.lists(NAMES, max_size=3), value=st.floats(-10, 400), weight=st.floats(-1, 3))
def test_fuzz_constraint_search(kind, joints, segments, value, weight):
    plane, near = _plane_and_near(HUMAN, seed=3)
    c = C.Constraint(kind, tuple(joints), tuple(segments), value, weight)
    out = _only_typed_errors(C.search, HUMAN, plane, near, [c], None, 24, 30)
    if isinstance(out, list):
        assert all(np.isfinite(m.residual) and m.residual >= 0 for m in out)
