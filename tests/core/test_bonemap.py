"""core.bonemap: detection on bone lists captured from real rigs, JSON round trips, bad maps named."""

from __future__ import annotations

import json

import numpy as np
import pytest

from blender_checks import FULL_BONES
from helpers import DATA, HUMAN
from core.rigging import bonemap
from core.errors import InputError
from core.model import load_model

RIGS = DATA / "rigs"
MIXAMO = ("Hips Spine Spine1 Spine2 Neck Head LeftShoulder LeftArm LeftForeArm LeftHand RightShoulder RightArm "
          "RightForeArm RightHand LeftUpLeg LeftLeg LeftFoot LeftToeBase RightUpLeg RightLeg RightFoot "
          "RightToeBase").split()


def _captured(name):
    bones = json.loads((RIGS / f"{name}.json").read_text())["bones"]
    return [b for b, _ in bones], [p for _, p in bones]


LAYOUTS = [load_model(n) for n in ("taylor_human", "body25", "coco17", "mediapipe_pose")]
LIMBS = {"left_forearm", "left_upper_arm", "right_forearm", "right_upper_arm", "left_thigh", "left_foreleg",
         "right_thigh", "right_foreleg", "spine"}


def test_the_rigify_metarig_is_detected_bone_for_bone():
    found = bonemap.detect(HUMAN, *_captured("rigify_human_metarig"))
    assert found.family == "rigify_metarig" and found.unmapped == ()
    assert found.references == ("shoulder_girdle", "pelvic_girdle")
    assert found.map.bones == {"left_forearm": "forearm.L", "left_upper_arm": "upper_arm.L",
                               "right_forearm": "forearm.R", "right_upper_arm": "upper_arm.R",
                               "left_thigh": "thigh.L", "left_foreleg": "shin.L", "right_thigh": "thigh.R",
                               "right_foreleg": "shin.R", "spine": "spine.001", "head": "spine.004",
                               "left_clavicle": "shoulder.L", "right_clavicle": "shoulder.R",
                               "left_hand": "hand.L", "right_hand": "hand.R", "left_foot": "foot.L",
                               "right_foot": "foot.R", "left_toes": "toe.L", "right_toes": "toe.R"}
    assert found.map.chains == {"spine": ("spine.002", "spine.003"), "head": ("spine.005", "spine.006")}
    assert found.map.root == bonemap.RootDrive("spine", "hip_center", ("hip_center", "shoulder_center"),
                                               ("right_hip", "left_hip"))
    # taylor_human has no face, hand or toe keypoints: those bones are mapped and kept at rest
    assert set(found.at_rest) == {"head", "left_hand", "right_hand", "left_foot", "right_foot", "left_toes",
                                  "right_toes"}
    assert "kept at rest (no face keypoints" in found.message()


@pytest.mark.parametrize("model", LAYOUTS, ids=lambda m: m.name)
@pytest.mark.parametrize("rig", ["rigify_human_metarig", "rigify_generated", "mixamo"])
def test_every_layout_maps_limbs_head_clavicles_and_feet_onto_every_rig_family(model, rig):
    names = _captured(rig) if rig != "mixamo" else (["mixamorig:" + n for n in MIXAMO], None)
    found = bonemap.detect(model, *names)
    assert found.unmapped == (), found.message()
    assert found.limbs_mapped(model) and LIMBS <= set(found.map.bones)
    frames = {"head", "left_foot", "right_foot"} | ({"left_clavicle", "right_clavicle"} if rig != "rigify_generated" else set())
    assert frames <= set(found.map.bones)
    if rig == "rigify_generated":   # Rigify's arms follow the chest, not the shoulder controls: said so
        assert "left_clavicle" not in found.map.bones and "left_clavicle, right_clavicle kept at rest" in found.message()
    faces, toes = "left_ear" in model.joints, any("toe" in j or "foot_index" in j for j in model.joints)
    assert ("head" in found.at_rest) != faces and ("left_foot" in found.at_rest) != toes
    hands = "left_index" in model.joints                    # MediaPipe Pose's knuckles
    assert ("left_hand" in found.at_rest) != hands and {"left_toes", "right_toes"} <= set(found.at_rest)
    assert ("left_hand" in found.map.bones)
    # the map round-trips through JSON and validates against the layout
    again = bonemap.BoneMap.from_dict(json.loads(json.dumps(found.map.to_dict())), model)
    assert again == found.map


GENERATED = ["hips", "spine", "neck", "head"] + [f"{side}_{part}" for side in ("left", "right") for part in
                                                 ("clavicle", "upper_arm", "forearm", "hand", "thigh", "foreleg",
                                                  "foot", "toes")]
FAMILY_BONES = {"rigify_metarig": lambda: _captured("rigify_human_metarig"),
                "rigify_generated": lambda: _captured("rigify_generated"),
                "mixamo": lambda: (["mixamorig:" + n for n in MIXAMO], None),
                "generated": lambda: (GENERATED, None)}
FAMILY_CHAINS = {"rigify_metarig": {"spine": ("spine.002", "spine.003"), "head": ("spine.005", "spine.006")},
                 "rigify_generated": {}, "mixamo": {"spine": ("mixamorig:Spine1", "mixamorig:Spine2"),
                                                    "head": ("mixamorig:Head",)},
                 "generated": {"head": ("head",)}}
FAMILY_ROOTS = {"rigify_metarig": "spine", "rigify_generated": "torso", "mixamo": "mixamorig:Hips",
                "generated": "hips"}


@pytest.mark.parametrize("model", LAYOUTS, ids=lambda m: m.name)
@pytest.mark.parametrize("family", sorted(FAMILY_BONES))
def test_every_rig_family_maps_every_part_to_its_own_bone(model, family):
    """The whole map, part by part, against the family's naming written out in blender_checks
    (a left/right or forearm/upper-arm swap anywhere fails), with its chains and root."""
    found = bonemap.detect(model, *FAMILY_BONES[family]())
    assert found.family == family
    assert found.map.bones == FULL_BONES[family]
    assert found.map.chains == FAMILY_CHAINS[family] and found.map.root.bone == FAMILY_ROOTS[family]


def test_a_generated_rigify_rig_drives_its_fk_controls():
    found = bonemap.detect(HUMAN, *_captured("rigify_generated"))
    assert found.family == "rigify_generated" and found.unmapped == ()
    assert found.map.root.bone == "torso"
    assert found.map.bones["left_upper_arm"] == "upper_arm_fk.L" and found.map.bones["right_foreleg"] == "shin_fk.R"
    assert found.map.bones["spine"] == "spine_fk.002" and found.map.bones["head"] == "head"
    assert found.map.bones["left_foot"] == "foot_fk.L" and found.map.bones["left_toes"] == "toe_fk.L"
    limbs = {s: b for s, b in found.map.bones.items() if s in LIMBS or s.endswith(("_hand", "_foot", "_toes"))}
    assert all("_fk" in b for b in limbs.values())


@pytest.mark.parametrize("prefix", ["mixamorig:", "mixamorig1:", "mixamorig_"])
def test_mixamo_names_with_any_prefix(prefix):
    found = bonemap.detect(HUMAN, [prefix + n for n in MIXAMO])
    assert found.family == "mixamo" and found.unmapped == ()
    assert found.map.bones["left_upper_arm"] == prefix + "LeftArm"
    assert found.map.bones["left_foreleg"] == prefix + "LeftLeg" and found.map.root.bone == prefix + "Hips"
    assert found.map.bones_of("spine") == tuple(prefix + n for n in ("Spine", "Spine1", "Spine2"))
    assert found.map.bones_of("head") == (prefix + "Neck", prefix + "Head")
    assert found.map.bones["left_clavicle"] == prefix + "LeftShoulder"


def test_the_generated_humanoid_maps_by_name_with_hips_as_its_root():
    names = ["hips", "spine", "neck", "head"] + [f"{side}_{part}" for side in ("left", "right") for part in
                                                 ("clavicle", "upper_arm", "forearm", "hand", "thigh", "foreleg",
                                                  "foot", "toes")]
    for model in LAYOUTS:
        found = bonemap.detect(model, names)
        assert found.family == "generated" and found.unmapped == () and found.map.root.bone == "hips"
        assert found.map.bones_of("head") == ("neck", "head") and found.map.bones["spine"] == "spine"
        assert all(found.map.bones[p] == p for p in LIMBS)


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
    assert found.family == "common" and found.limbs_mapped(HUMAN), found.message()
    assert set(found.unmapped) <= {"head", "left_clavicle", "right_clavicle"}, found.message()
    assert found.map.root.bone == root
    assert not any(w in b.lower() for b in found.map.bones.values() for w in ("twist", "_ik"))
    left = {s: b for s, b in found.map.bones.items() if s.startswith("left")}
    assert all(bonemap.side_and_word(b)[0] == "left" for b in left.values())


def test_detection_reports_what_it_could_not_map():
    found = bonemap.detect(HUMAN, [n for n in ["mixamorig:" + m for m in MIXAMO] if "RightForeArm" not in n])
    assert found.unmapped == ("right_forearm",) and not found.limbs_mapped(HUMAN)
    assert "no bone found for right_forearm" in found.message()
    body25 = load_model("body25")    # it has face keypoints: a rig without a head is told so
    headless = bonemap.detect(body25, [n for n in ["mixamorig:" + m for m in MIXAMO] if "Head" not in n
                                       and "Neck" not in n])
    assert headless.unmapped == ("head",) and headless.limbs_mapped(body25)
    assert bonemap.detect(HUMAN, ["mixamorig:" + m for m in MIXAMO if "Head" not in m]).unmapped == ()


def test_common_naming_finds_clavicles_hands_feet_and_a_neck_and_head_chain():
    names = ["pelvis", "spine_01", "neck_01", "head", "clavicle_l", "upperarm_l", "lowerarm_l", "hand_l",
             "clavicle_r", "upperarm_r", "lowerarm_r", "hand_r", "thigh_l", "calf_l", "foot_l", "ball_l",
             "thigh_r", "calf_r", "foot_r", "ball_r"]
    parent = {"spine_01": "pelvis", "neck_01": "spine_01", "head": "neck_01", "clavicle_l": "spine_01",
              "upperarm_l": "clavicle_l", "lowerarm_l": "upperarm_l", "hand_l": "lowerarm_l", "thigh_l": "pelvis",
              "calf_l": "thigh_l", "foot_l": "calf_l", "ball_l": "foot_l"}
    parent.update({k.replace("_l", "_r"): v.replace("_l", "_r") for k, v in list(parent.items()) if k.endswith("_l")})
    found = bonemap.detect(load_model("body25"), names, [parent.get(n) for n in names])
    assert found.family == "common" and found.unmapped == (), found.message()
    assert found.map.bones_of("head") == ("neck_01", "head") and found.map.bones["left_clavicle"] == "clavicle_l"
    assert found.map.bones["right_foot"] == "foot_r" and found.map.bones["left_toes"] == "ball_l"


def test_maps_round_trip_through_json(tmp_path):
    found = bonemap.detect(HUMAN, ["mixamorig:" + n for n in MIXAMO]).map
    path = tmp_path / "mixamo.json"
    found.save(path)
    again = bonemap.load(path, HUMAN)
    assert again == found and again.to_dict() == json.loads(path.read_text())


@pytest.mark.parametrize("change, message", [
    ({"bones": {"left_tail": "Tail"}}, "no segment or part 'left_tail'"),
    ({"bones": {"spine": 3}}, "'spine' needs a bone name"),
    ({"bones": {"left_thigh": ["A", "B"]}}, "only spine and head may be followed by several bones"),
    ({"bones": {"spine": []}}, "'spine' needs a bone name or a list"),
    ({"bones": {"spine": "B", "left_thigh": "B"}}, "bone 'B' is mapped to both 'spine' and 'left_thigh'"),
    ({"model": "body25"}, "for model 'body25'"),
    ({"root": {"bone": "Hips", "joint": "tail"}}, "unknown joint 'tail'"),
    ({"root": {"bone": "Spine"}}, "root bone 'Spine' is also mapped to segment 'spine'"),
    ({"format": "other"}, "'format' must be"),
])
def test_bad_maps_are_refused_naming_the_file_and_the_culprit(tmp_path, change, message):
    data = bonemap.detect(HUMAN, ["mixamorig:" + n for n in MIXAMO]).map.to_dict()
    data["bones"] = {k: [b.replace("mixamorig:", "") for b in v] if isinstance(v, list) else v.replace("mixamorig:", "")
                     for k, v in data["bones"].items()}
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


def test_the_rig_size_is_the_median_ratio_of_its_bones_to_the_model():
    heads = {"arm": np.array([1.0, 0, 1.5]), "fore": np.array([1.3, 0, 1.5]), "thigh": np.zeros(3)}
    tails = {"arm": np.array([1.3, 0, 1.5]), "fore": np.array([1.58, 0, 1.5]), "thigh": np.array([0, 0, -0.19])}
    m = bonemap.BoneMap("taylor_human", {"left_upper_arm": "arm", "left_forearm": "fore", "left_thigh": "thigh"})
    joints = bonemap.rest_joints(HUMAN, m, heads, tails)
    assert set(joints) == {"left_shoulder", "left_elbow", "left_hand", "left_hip", "left_knee"}
    # upper arm 0.30/15, forearm 0.28/14, thigh 0.19/19: a rig with short legs keeps the arms' size
    assert bonemap.rig_scale(HUMAN, joints) == pytest.approx(0.02)
    with pytest.raises(InputError, match="locates no segment"):
        bonemap.rig_scale(HUMAN, {"left_shoulder": np.zeros(3)})


def test_rest_joints_read_chains_from_their_ends_and_the_toe_tip_from_the_toe_bone():
    model = load_model("body25")
    m = bonemap.BoneMap("body25", {"spine": "s1", "left_foot": "foot", "left_toes": "toe", "left_foreleg": "shin"},
                        chains={"spine": ("s2", "s3")})
    points = {"s1": ([0, 0, 1.0], [0, 0, 1.2]), "s2": ([0, 0, 1.2], [0, 0, 1.4]), "s3": ([0, 0, 1.4], [0, 0, 1.6]),
              "shin": ([0.1, 0, 0.5], [0.1, 0, 0.08]), "foot": ([0.1, 0, 0.08], [0.1, -0.1, 0.02]),
              "toe": ([0.1, -0.1, 0.02], [0.1, -0.16, 0.02])}
    heads = {k: np.array(v[0]) for k, v in points.items()}
    tails = {k: np.array(v[1]) for k, v in points.items()}
    joints = bonemap.rest_joints(model, m, heads, tails)
    assert joints["mid_hip"].tolist() == [0, 0, 1.0] and joints["neck"].tolist() == [0, 0, 1.6]
    assert joints["left_ankle"].tolist() == [0.1, 0, 0.08] and joints["left_big_toe"].tolist() == [0.1, -0.16, 0.02]
