"""MediaPipe Pose's hands: knuckle points, align terms (the hand tends to continue the forearm) and
the hand as a frame part.

Ground truth: ``helpers.random_pose`` of ``mediapipe_pose`` projected by ``helpers.project``; the
align term is checked against its formula, and the ranking against every choice of a hand's
near ends: the one kept turns the hand least from the reconstructed forearm.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given

from helpers import SOME, project, random_pose, seeds
from core.errors import ModelError
from core.model import Model, load_model
from core.rank import prior as core_prior
from core.rigging import body
from core.solve.reconstruct import reconstruct

MP = load_model("mediapipe_pose")
HAND = ("left_hand_index", "left_hand_pinky", "left_hand_thumb")


def _unit(v):
    return v / np.linalg.norm(v)


def test_the_hands_are_frame_parts_from_the_wrist_to_the_knuckles():
    part = body.body(MP).parts["left_hand"]
    assert (part.kind, part.a, part.b, part.ref) == (body.FRAME, "left_wrist", "left_knuckles",
                                                     ("left_pinky", "left_index"))
    assert body.body(MP).derived["left_knuckles"] == ("left_index", "left_pinky")
    assert {a.child for a in MP.prior.aligns} == {f"{s}_hand_{p}" for s in body.SIDES for p in ("index", "pinky", "thumb")}
    assert all(not MP.segment(name).scale for name in HAND)
    assert body.body(load_model("body25")).parts["left_hand"].kind == body.REST


@SOME
@given(seed=seeds)
def test_the_align_term_is_half_one_minus_the_cosine(seed):
    rng = np.random.default_rng(seed)
    pose = random_pose(MP, rng)
    terms = core_prior.term_values(MP, pose[None])[0]
    idx = core_prior._indexed(MP)
    first = len(idx.hinge[0]) + len(idx.limit[0]) + len(idx.twist[0])
    j = MP.joint_index
    for k, align in enumerate(MP.prior.aligns):
        p, c = MP.segment(align.parent), MP.segment(align.child)
        cos = _unit(pose[j(p.b)] - pose[j(p.a)]) @ _unit(pose[j(c.b)] - pose[j(c.a)])
        assert terms[first + k] == pytest.approx(align.weight * (1 - cos) / 2, abs=1e-12)


@SOME
@given(seed=seeds)
def test_each_hand_point_keeps_the_depth_that_turns_it_least_from_the_forearm(seed):
    rng = np.random.default_rng(seed)
    pose = random_pose(MP, rng)
    s = 3.0
    result = reconstruct(MP, project(MP, pose, s), s=s * 1.0001, near="auto", with_confidence=False)
    got = result.joints[0]
    j = MP.joint_index
    forearm = _unit(got[j("left_wrist")] - got[j("left_elbow")])
    for name in HAND:
        seg = MP.segment(name)
        k = MP.tree_index(name)
        chosen = forearm @ _unit(got[j(seg.b)] - got[j(seg.a)])
        near = result.near[0].copy()
        near[k] = ~near[k]
        other = reconstruct(MP, project(MP, pose, s), s=s * 1.0001, near=near, with_confidence=False).joints[0]
        flipped = _unit(other[j("left_wrist")] - other[j("left_elbow")]) @ _unit(other[j(seg.b)] - other[j(seg.a)])
        assert chosen >= flipped - 1e-9, name


def test_align_terms_round_trip_and_name_their_segments():
    again = Model.from_dict(json.loads(json.dumps(MP.to_dict())))
    assert again.prior.aligns == MP.prior.aligns
    data = MP.to_dict()
    data["prior"]["aligns"][0]["child"] = "left_tentacle"
    with pytest.raises(ModelError, match="left_tentacle"):
        Model.from_dict(data)


def test_a_layout_with_a_nose_but_no_eyes_or_ears_still_turns_the_head():
    data = load_model("coco17").to_dict()
    face = {"left_eye", "right_eye", "left_ear", "right_ear"}
    data["name"] = "coco_nose"
    data["joints"] = [j for j in data["joints"] if j not in face]
    data["segments"] = [s for s in data["segments"] if not set(s["joints"]) & face]
    data["prior"]["twists"] = [t for t in data["prior"]["twists"] if "joints" not in t]
    model = Model.from_dict(data)
    head = body.body(model).parts["head"]
    assert (head.kind, head.a, head.b) == (body.FRAME, "shoulder_center", "nose")
    assert head.ref == ("right_shoulder", "left_shoulder") and body.body(model).derived == {}
