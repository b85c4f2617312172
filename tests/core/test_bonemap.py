"""core.bonemap: detection on bone lists captured from real rigs, JSON round trips, bad maps named."""

from __future__ import annotations

import json

import numpy as np
import pytest

from helpers import DATA, HUMAN
from core.rigging import bonemap
from core.errors import InputError

RIGS = DATA / "rigs"
MIXAMO = ("Hips Spine Spine1 Spine2 Neck Head LeftShoulder LeftArm LeftForeArm LeftHand RightShoulder RightArm "
          "RightForeArm RightHand LeftUpLeg LeftLeg LeftFoot LeftToeBase RightUpLeg RightLeg RightFoot "
          "RightToeBase").split()


def _captured(name):
    bones = json.loads((RIGS / f"{name}.json").read_text())["bones"]
    return [b for b, _ in bones], [p for _, p in bones]


def test_the_rigify_metarig_is_detected_bone_for_bone():
    found = bonemap.detect(HUMAN, *_captured("rigify_human_metarig"))
    assert found.family == "rigify_metarig" and found.unmapped == ()
    assert found.references == ("shoulder_girdle", "pelvic_girdle")
    assert found.map.bones == {"left_forearm": "forearm.L", "left_upper_arm": "upper_arm.L",
                               "right_forearm": "forearm.R", "right_upper_arm": "upper_arm.R",
                               "left_thigh": "thigh.L", "left_foreleg": "shin.L", "right_thigh": "thigh.R",
                               "right_foreleg": "shin.R", "spine": "spine.001"}
    assert found.map.root == bonemap.RootDrive("spine", "hip_center", ("hip_center", "shoulder_center"),
                                               ("right_hip", "left_hip"))


def test_a_generated_rigify_rig_drives_its_fk_controls():
    found = bonemap.detect(HUMAN, *_captured("rigify_generated"))
    assert found.family == "rigify_generated" and found.unmapped == ()
    assert found.map.root.bone == "torso"
    assert found.map.bones["left_upper_arm"] == "upper_arm_fk.L" and found.map.bones["right_foreleg"] == "shin_fk.R"
    assert found.map.bones["spine"] == "spine_fk.002"
    assert all("_fk" in b for s, b in found.map.bones.items())


@pytest.mark.parametrize("prefix", ["mixamorig:", "mixamorig1:", "mixamorig_"])
def test_mixamo_names_with_any_prefix(prefix):
    found = bonemap.detect(HUMAN, [prefix + n for n in MIXAMO])
    assert found.family == "mixamo" and found.unmapped == ()
    assert found.map.bones["left_upper_arm"] == prefix + "LeftArm"
    assert found.map.bones["left_foreleg"] == prefix + "LeftLeg" and found.map.root.bone == prefix + "Hips"


def test_the_generated_rig_maps_every_segment_and_has_no_extra_root():
    found = bonemap.detect(HUMAN, [s.name for s in HUMAN.tree])
    assert found.family == "generated" and found.map.root is None
    assert found.map.bones == {s.name: s.name for s in HUMAN.tree}


@pytest.mark.parametrize("names, root", [
    (["pelvis", "spine_01", "clavicle_l", "upperarm_l", "lowerarm_l", "upperarm_r", "lowerarm_r", "thigh_l",
      "calf_l", "thigh_r", "calf_r", "thigh_twist_01_l"], "pelvis"),
    (["Hips", "Spine", "LeftUpperArm", "LeftLowerArm", "RightUpperArm", "RightLowerArm", "LeftUpperLeg",
      "LeftLowerLeg", "RightUpperLeg", "RightLowerLeg"], "Hips"),
    (["root", "pelvis", "Spine", "L_UpperArm", "L_Forearm", "R_UpperArm", "R_Forearm", "L_Thigh", "L_Calf",
      "R_Thigh", "R_Calf", "L_Thigh_twist"], "pelvis"),
    (["hips", "spine", "left_arm", "left_forearm", "right_arm", "right_forearm", "left_thigh", "left_shin",
      "right_thigh", "right_shin", "left_arm_ik"], "hips"),
])
def test_common_naming_finds_sides_and_parts_and_skips_helpers(names, root):
    parents = [None] + [names[0]] * (len(names) - 1)
    found = bonemap.detect(HUMAN, names, parents)
    assert found.family == "common" and found.unmapped == (), found.message()
    assert found.map.root.bone == root
    assert not any(w in b.lower() for b in found.map.bones.values() for w in ("twist", "_ik"))
    left = {s: b for s, b in found.map.bones.items() if s.startswith("left")}
    assert all(bonemap.side_and_word(b)[0] == "left" for b in left.values())


def test_detection_reports_what_it_could_not_map():
    found = bonemap.detect(HUMAN, [n for n in ["mixamorig:" + m for m in MIXAMO] if "RightForeArm" not in n])
    assert found.unmapped == ("right_forearm",)
    assert "no bone found for right_forearm" in found.message()


def test_maps_round_trip_through_json(tmp_path):
    found = bonemap.detect(HUMAN, ["mixamorig:" + n for n in MIXAMO]).map
    path = tmp_path / "mixamo.json"
    found.save(path)
    again = bonemap.load(path, HUMAN)
    assert again == found and again.to_dict() == json.loads(path.read_text())


@pytest.mark.parametrize("change, message", [
    ({"bones": {"left_tail": "Tail"}}, "no segment 'left_tail'"),
    ({"bones": {"spine": 3}}, "segment 'spine' needs a bone name"),
    ({"bones": {"spine": "B", "left_thigh": "B"}}, "bone 'B' is mapped to both 'spine' and 'left_thigh'"),
    ({"model": "body25"}, "for model 'body25'"),
    ({"root": {"bone": "Hips", "joint": "tail"}}, "unknown joint 'tail'"),
    ({"root": {"bone": "Spine"}}, "root bone 'Spine' is also mapped to segment 'spine'"),
    ({"format": "other"}, "'format' must be"),
])
def test_bad_maps_are_refused_naming_the_file_and_the_culprit(tmp_path, change, message):
    data = bonemap.detect(HUMAN, ["mixamorig:" + n for n in MIXAMO]).map.to_dict()
    data["bones"] = {k.replace("mixamorig:", ""): v.replace("mixamorig:", "") for k, v in data["bones"].items()}
    data["root"]["bone"] = "Hips"
    data.update(change)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(InputError, match=message) as err:
        bonemap.load(path, HUMAN)
    assert str(path) in str(err.value)


def test_a_map_naming_missing_bones_lists_every_one():
    found = bonemap.detect(HUMAN, ["mixamorig:" + n for n in MIXAMO]).map
    with pytest.raises(InputError, match="armature 'Knight' has no bone 'mixamorig:Hips', 'mixamorig:LeftArm'"):
        found.check_bones([b for b in found.all_bones() if b not in ("mixamorig:Hips", "mixamorig:LeftArm")],
                          "Knight")


def test_lengths_from_a_rig_keep_the_model_units_and_take_the_rig_proportions():
    heads = {"arm": np.array([1.0, 0, 1.5]), "fore": np.array([1.3, 0, 1.5]), "thigh": np.zeros(3)}
    tails = {"arm": np.array([1.3, 0, 1.5]), "fore": np.array([1.5, 0, 1.5]), "thigh": np.array([0, 0, -0.5])}
    m = bonemap.BoneMap("taylor_human", {"left_upper_arm": "arm", "left_forearm": "fore", "left_thigh": "thigh"})
    joints = bonemap.rest_joints(HUMAN, m, heads, tails)
    assert set(joints) == {"left_shoulder", "left_elbow", "left_hand", "left_hip", "left_knee"}
    lengths, per_unit = bonemap.rig_lengths(HUMAN, joints)
    assert set(lengths) == {"left_upper_arm", "left_forearm", "left_thigh"}
    assert sum(lengths.values()) == pytest.approx(15 + 14 + 19)
    assert lengths["left_upper_arm"] / lengths["left_forearm"] == pytest.approx(0.3 / 0.2)
    assert per_unit == pytest.approx(1.0 / 48)
    with pytest.raises(InputError, match="locates no segment"):
        bonemap.rig_lengths(HUMAN, {"left_shoulder": np.zeros(3)})
