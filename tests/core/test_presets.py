"""The bundled skeleton presets: they load, round-trip, cite a source and have the expected structure."""

from __future__ import annotations

import json
from importlib import resources

import numpy as np
import pytest

from helpers import HUMAN, MEDIAPIPE_LANDMARKS
import core
from core import Model, jsonio, load_model, preset_names
from core.rank import prior

PRESETS = ["coco17", "body25", "mediapipe_pose", "hand21", "quadruped", "chain"]
HUMAN_PRESETS = ["coco17", "body25", "mediapipe_pose"]

COCO17 = ["nose", "left_eye", "right_eye", "left_ear", "right_ear", "left_shoulder", "right_shoulder",
          "left_elbow", "right_elbow", "left_wrist", "right_wrist", "left_hip", "right_hip", "left_knee",
          "right_knee", "left_ankle", "right_ankle"]

BODY25 = ["nose", "neck", "right_shoulder", "right_elbow", "right_wrist", "left_shoulder", "left_elbow",
          "left_wrist", "mid_hip", "right_hip", "right_knee", "right_ankle", "left_hip", "left_knee", "left_ankle",
          "right_eye", "left_eye", "right_ear", "left_ear", "left_big_toe", "left_small_toe", "left_heel",
          "right_big_toe", "right_small_toe", "right_heel"]


HAND21 = ["wrist", "thumb_cmc", "thumb_mcp", "thumb_ip", "thumb_tip",
          "index_finger_mcp", "index_finger_pip", "index_finger_dip", "index_finger_tip",
          "middle_finger_mcp", "middle_finger_pip", "middle_finger_dip", "middle_finger_tip",
          "ring_finger_mcp", "ring_finger_pip", "ring_finger_dip", "ring_finger_tip",
          "pinky_mcp", "pinky_pip", "pinky_dip", "pinky_tip"]


def raw_preset(name: str) -> dict:
    text = (resources.files(core.model.PRESET_PACKAGE) / f"{name}.json").read_text(encoding="utf-8")
    return json.loads(text)


def chain_of(model: Model, joints: list[str]) -> list[str]:
    """Names of the tree segments joining consecutive ``joints`` (each must exist, proximal -> distal)."""
    names = []
    for a, b in zip(joints, joints[1:]):
        found = [s.name for s in model.tree if (s.a, s.b) == (a, b)]
        assert found, f"{model.name}: no segment {a} -> {b}"
        names.append(found[0])
    return names


# ------------------------------------------------------------------ every preset
def test_presets_are_bundled():
    assert set(PRESETS) <= set(preset_names())


@pytest.mark.parametrize("name", PRESETS)
def test_loads_with_name_source_and_description(name):
    model = load_model(name)
    assert model.name == name
    assert model.source.strip()
    assert model.description.strip()


@pytest.mark.parametrize("name", PRESETS)
def test_round_trip_to_dict_from_dict(name):
    data = load_model(name).to_dict()
    again = Model.from_dict(data).to_dict()
    assert again == data
    # and through JSON text
    assert Model.from_dict(jsonio.loads(jsonio.dumps(data))).to_dict() == data


@pytest.mark.parametrize("name", PRESETS)
def test_nothing_in_the_file_is_lost_on_load(name):
    raw = raw_preset(name)
    data = load_model(name).to_dict()
    for key, value in raw.items():
        assert key in data, key
        assert data[key] == value, key


@pytest.mark.parametrize("name", PRESETS)
def test_segments_form_a_tree(name):
    model = load_model(name)
    assert not model.closing
    assert len(model.tree) == len(model.joints) - 1 - len(model.midpoints)
    assert model.depth_matrix.shape == (len(model.joints), len(model.tree))
    assert (model.lengths > 0).all()


@pytest.mark.parametrize("name", PRESETS)
def test_depth_matrix_recovers_joint_depths(name):
    """A pose built from the tree: depth_matrix maps its segment depth steps to its joint depths."""
    model = load_model(name)
    rng = np.random.default_rng(7)
    z = {model.root: 0.0}
    pending = list(model.tree)
    while pending:
        progress = False
        for m, (p, q) in model.midpoints.items():
            if m in z and p in z and q not in z:
                z[q] = 2 * z[m] - z[p]
            elif m in z and q in z and p not in z:
                z[p] = 2 * z[m] - z[q]
            elif p in z and q in z and m not in z:
                z[m] = 0.5 * (z[p] + z[q])
        for seg in list(pending):
            mid = next((m for m, pq in model.midpoints.items() if set(pq) == {seg.a, seg.b}), None)
            step = rng.uniform(-1, 1) * seg.length
            if seg.a in z and seg.b not in z:
                z[seg.b] = z[seg.a] + step
            elif seg.b in z and seg.a not in z:
                z[seg.a] = z[seg.b] - step
            elif mid is not None and mid in z and seg.a not in z and seg.b not in z:
                z[seg.a], z[seg.b] = z[mid] - step / 2, z[mid] + step / 2
            else:
                continue
            pending.remove(seg)
            progress = True
        assert progress or not pending, f"{name}: cannot place every joint from the root"
    for m, (p, q) in model.midpoints.items():
        z.setdefault(m, 0.5 * (z[p] + z[q]))
    depths = np.array([z[j] for j in model.joints])
    steps = depths[model.seg_b] - depths[model.seg_a]
    np.testing.assert_allclose(model.depth_matrix @ steps, depths - z[model.root], atol=1e-9)


@pytest.mark.parametrize("name", PRESETS)
def test_left_and_right_segments_match(name):
    model = load_model(name)
    by_name = {s.name: s for s in model.segments}
    for seg in model.segments:
        if seg.name.startswith("left_"):
            twin = by_name.get("right_" + seg.name[len("left_"):])
            assert twin is not None, seg.name
            assert twin.length == seg.length, seg.name
            assert [j.replace("left_", "right_") for j in (seg.a, seg.b)] == [twin.a, twin.b]


# ------------------------------------------------------------------ humans
@pytest.mark.parametrize("name", HUMAN_PRESETS)
def test_human_presets_have_shoulders_hips_and_a_prior(name):
    model = load_model(name)
    for joint in ("left_shoulder", "right_shoulder", "left_hip", "right_hip"):
        assert joint in model.observed
    assert model.height == 100
    prior = model.prior
    assert prior is not None
    assert ("right_shoulder", "left_shoulder") in prior.left and ("right_hip", "left_hip") in prior.left
    hinges = {(h.parent, h.child): h.bend for h in prior.hinges}
    for side in ("left", "right"):
        assert hinges[(f"{side}_upper_arm", f"{side}_forearm")] == "forward"
        assert hinges[(f"{side}_thigh", f"{side}_foreleg")] == "backward"
    limits = {(l.segment, l.toward): l.max_deg for l in prior.limits}
    assert limits[("left_upper_arm", "backward")] == 60 and limits[("right_thigh", "backward")] == 30
    assert [t.max_deg for t in prior.twists if t.lines is None] == [45]
    # layouts with a face: the ear and eye lines turn with the shoulders as little as they can
    faces = [t.lines for t in prior.twists if t.lines is not None]
    assert faces == ([] if "left_ear" not in model.joints else
                     [(("right_ear", "left_ear"), ("right_shoulder", "left_shoulder")),
                      (("right_eye", "left_eye"), ("right_shoulder", "left_shoulder"))])
    # the same Winter (2009) limb proportions in every human preset
    lengths = {s.name: s.length for s in model.segments}
    assert (lengths["left_upper_arm"], lengths["left_forearm"], lengths["left_thigh"],
            lengths["left_foreleg"]) == (18.6, 14.6, 24.5, 24.6)


def test_coco17_has_the_17_coco_keypoints_in_order():
    model = load_model("coco17")
    assert list(model.observed) == COCO17
    assert set(model.midpoints) == {"shoulder_center", "hip_center"}
    assert model.root == "hip_center"
    assert model.prior.up == ("hip_center", "shoulder_center")
    assert model.segment("spine").a == "hip_center"


def test_body25_has_the_25_openpose_keypoints_in_order():
    model = load_model("body25")
    assert list(model.observed) == BODY25
    assert not model.midpoints  # neck and mid_hip are observed, not midpoints
    assert model.root == "mid_hip"
    assert model.prior.up == ("mid_hip", "neck")
    for side in ("left", "right"):
        chain_of(model, ["mid_hip", f"{side}_hip", f"{side}_knee", f"{side}_ankle", f"{side}_big_toe",
                         f"{side}_small_toe"])
        chain_of(model, [f"{side}_ankle", f"{side}_heel"])


def test_mediapipe_pose_uses_a_body_subset_in_mediapipe_order():
    model = load_model("mediapipe_pose")
    observed = list(model.observed)
    assert set(observed) <= set(MEDIAPIPE_LANDMARKS)
    assert observed == [n for n in MEDIAPIPE_LANDMARKS if n in observed]
    required = ["nose"] + [f"{side}_{part}" for side in ("left", "right")
                           for part in ("shoulder", "elbow", "wrist", "hip", "knee", "ankle", "heel", "foot_index")]
    assert set(required) <= set(observed)
    for ignored in set(MEDIAPIPE_LANDMARKS) - set(observed):
        assert ignored in model.description, f"description does not mention ignored landmark {ignored}"


# ------------------------------------------------------------------ hand, animal, chain
def test_hand21_has_the_21_mediapipe_hand_points_in_order():
    model = load_model("hand21")
    assert list(model.observed) == HAND21
    assert model.root == "wrist"
    chain_of(model, ["wrist", "thumb_cmc", "thumb_mcp", "thumb_ip", "thumb_tip"])
    for finger in ("index_finger", "middle_finger", "ring_finger", "pinky"):
        chain_of(model, ["wrist"] + [f"{finger}_{j}" for j in ("mcp", "pip", "dip", "tip")])
    assert model.prior.up == ("wrist", "middle_finger_mcp")
    assert model.prior.left == (("pinky_mcp", "index_finger_mcp"),)  # a right hand, palm forward
    assert {h.bend for h in model.prior.hinges} == {"forward"}


def test_quadruped_has_spine_head_and_four_legs():
    model = load_model("quadruped")
    assert len(model.observed) == 20 and not model.midpoints
    chain_of(model, ["withers", "poll", "nose"])
    chain_of(model, ["withers", "tail_base"])
    for side in ("left", "right"):
        assert len(chain_of(model, ["withers", f"{side}_shoulder", f"{side}_elbow", f"{side}_carpus",
                                    f"{side}_front_paw"])) == 4
        assert len(chain_of(model, ["tail_base", f"{side}_hip", f"{side}_stifle", f"{side}_hock",
                                    f"{side}_hind_paw"])) == 4
    assert model.prior.up == ("tail_base", "withers")


def test_chain_is_a_neutral_six_joint_template():
    model = load_model("chain")
    assert list(model.observed) == [f"joint_{i}" for i in range(6)]
    chain_of(model, list(model.observed))
    assert len(set(model.lengths)) == 1 and model.lengths[0] == 1.0
    assert model.prior is None
    assert "neutral" in model.source and "template" in model.description


def test_taylor_human_is_the_paper_model():
    m = HUMAN
    assert len(m.observed) == 12 and len(m.tree) == 11 and m.root == "hip_center"
    assert dict(m.midpoints) == {"shoulder_center": ("left_shoulder", "right_shoulder"),
                                 "hip_center": ("left_hip", "right_hip")}
    assert m.segment("spine").length == 24 and m.height == 70
