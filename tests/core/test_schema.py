"""core.model.schema: a model dict is checked field by field (every failure a ``ModelError`` naming
the offender) and round-trips through ``to_dict``/``from_dict`` and JSON."""

from __future__ import annotations

import copy
import json

import pytest
from hypothesis import Phase, assume, given, settings
from hypothesis import strategies as st

from helpers import (HUMAN, KEYS, MANY, QUIET, SOME, chain_dict, json_values, mutated, only_typed_errors,
                     tree_models)
from core import Model, jsonio, load_model
from core.errors import ModelError


def human_dict():
    return copy.deepcopy(HUMAN.to_dict())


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


def test_prior_hinge_without_a_shared_joint_is_refused_at_load():
    data = human_dict()
    data["prior"]["hinges"][0]["child"] = "spine"
    with pytest.raises(ModelError, match="'left_upper_arm' and 'spine' share no joint"):
        Model.from_dict(data)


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


BASES = [chain_dict([1.0, 2.0, 3.0], closing_length=1.5, height=4.0),
         {k: v for k, v in HUMAN.to_dict().items() if k != "prior"}]


@pytest.mark.slow
@MANY
@given(data=st.sampled_from(BASES).flatmap(mutated))
def test_fuzz_model_from_dict_mutations(data):
    assume("prior" not in data)     # prior blocks: see test_fuzz_model_prior_mutations
    out = only_typed_errors(Model.from_dict, data)
    if isinstance(out, Model):
        assert Model.from_dict(out.to_dict()).to_dict() == out.to_dict()


@SOME
@given(data=st.dictionaries(KEYS, json_values, max_size=8) | json_values)
def test_fuzz_model_from_random_dicts(data):
    assume(not (isinstance(data, dict) and "prior" in data))
    only_typed_errors(Model.from_dict, data)


@pytest.mark.slow
@settings(max_examples=300, deadline=None, derandomize=True, database=None,
          suppress_health_check=QUIET, phases=(Phase.explicit, Phase.generate))
@given(data=mutated(HUMAN.to_dict(), where=("prior",)))
def test_fuzz_model_prior_mutations(data):
    only_typed_errors(Model.from_dict, data)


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
