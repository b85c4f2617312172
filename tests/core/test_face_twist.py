"""The face's near ends: twist terms on joint lines (the ear and eye lines against the shoulder line).

A figure in the coco17 layout, built here from the preset's own geometry (the face points hang from
the shoulder centre at eye level, as the preset's source derives them), is turned ``yaw`` degrees
from the camera and its head a further ``head`` degrees.  The two ear flags give four ear lines
that fit the photo (the true one, its mirror image about the photo plane, and two with both ears
on one side, a pitched head); the twist term keeps the one that turns least from the shoulder
line, which is the true one for a head turned moderately with the body.  A head turned hard
against the body is the ambiguity this layout cannot resolve (its face points carry no depth
cue).  Also the schema: joint-line twists round-trip and are validated.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from core.errors import ModelError
from core.model import Model, load_model
from core.solve.reconstruct import reconstruct

COCO = load_model("coco17")


def _yaw(deg: float) -> np.ndarray:
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _figure(yaw: float, head: float) -> dict[str, np.ndarray]:
    """coco17 joints (camera frame: x right, y up, z toward the camera) of a standing figure."""
    L = {seg.name: seg.length for seg in COCO.segments}
    left, up, fwd = np.array([1.0, 0, 0]), np.array([0, 1.0, 0]), np.array([0, 0, 1.0])
    P = {"left_hip": left * L["pelvic_girdle"] / 2, "right_hip": -left * L["pelvic_girdle"] / 2}
    sc = up * L["spine"]
    P["left_shoulder"], P["right_shoulder"] = sc + left * L["shoulder_girdle"] / 2, sc - left * L["shoulder_girdle"] / 2
    for side, sign in (("left", 1.0), ("right", -1.0)):
        arm = np.array([0.15 * sign, -1.0, 0.25])
        P[f"{side}_elbow"] = P[f"{side}_shoulder"] + L[f"{side}_upper_arm"] * arm / np.linalg.norm(arm)
        fore = np.array([0.1 * sign, -0.6, 0.8])
        P[f"{side}_wrist"] = P[f"{side}_elbow"] + L[f"{side}_forearm"] * fore / np.linalg.norm(fore)
        thigh = np.array([0.05 * sign, -1.0, 0.3])
        P[f"{side}_knee"] = P[f"{side}_hip"] + L[f"{side}_thigh"] * thigh / np.linalg.norm(thigh)
        shin = np.array([0.0, -1.0, -0.25])
        P[f"{side}_ankle"] = P[f"{side}_knee"] + L[f"{side}_foreleg"] * shin / np.linalg.norm(shin)
    turn = _yaw(head)
    rise = L["head_nose"]
    P["nose"] = sc + up * rise
    for side, sign in (("left", 1.0), ("right", -1.0)):
        for part, seg in (("eye", f"head_{side}_eye"), ("ear", f"head_{side}_ear")):
            aside = np.sqrt(L[seg] ** 2 - rise ** 2)
            P[f"{side}_{part}"] = sc + up * rise + turn @ (left * sign * aside)
    body = _yaw(yaw)
    return {name: body @ p for name, p in P.items()}


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip(a @ b / np.linalg.norm(a) / np.linalg.norm(b), -1, 1))))


def _twist(at: dict) -> float:
    """The ear line's turn from the shoulder line, seen along the torso's axis (degrees)."""
    up = (at["left_shoulder"] + at["right_shoulder"]) / 2 - (at["left_hip"] + at["right_hip"]) / 2
    up /= np.linalg.norm(up)

    def flat(v):
        return v - (v @ up) * up

    return _angle(flat(at["left_ear"] - at["right_ear"]), flat(at["left_shoulder"] - at["right_shoulder"]))


@pytest.mark.parametrize("yaw, head", [(35, 0), (35, 25), (-35, -25), (50, 30), (-20, -40), (25, -15), (40, -60)])
def test_the_ear_flags_turn_the_ear_line_least_from_the_shoulders(yaw, head):
    joints = _figure(yaw, head)
    s = 4.0
    pixels = np.array([[s * joints[n][0], -s * joints[n][1]] for n in COCO.observed])
    result = reconstruct(COCO, pixels, s=s * 1.0001, near="auto")
    at = {n: result.joints[0, COCO.joint_index(n)] for n in COCO.joints}
    chosen = _twist(at)
    ears = [COCO.tree_index("head_left_ear"), COCO.tree_index("head_right_ear")]
    for flags in ((False, False), (False, True), (True, False), (True, True)):
        near = result.near[0].copy()
        near[ears] = flags
        other = reconstruct(COCO, pixels, s=s * 1.0001, near=near).joints[0]
        assert chosen <= _twist({n: other[COCO.joint_index(n)] for n in COCO.joints}) + 1e-6, (yaw, head, flags)
    # a head turned moderately with a body the prior gets right is right too
    shoulders = _angle(at["left_shoulder"] - at["right_shoulder"], joints["left_shoulder"] - joints["right_shoulder"])
    if shoulders < 1.0 and 0 <= head * np.sign(yaw) <= 30:
        assert _angle(at["left_ear"] - at["right_ear"], joints["left_ear"] - joints["right_ear"]) < 1.0, (yaw, head)


def test_joint_line_twists_round_trip_and_name_unknown_joints():
    again = Model.from_dict(json.loads(json.dumps(COCO.to_dict())))
    assert again.prior.twists == COCO.prior.twists
    data = COCO.to_dict()
    data["prior"]["twists"][1]["joints"][0] = ["right_ear", "left_antenna"]
    with pytest.raises(ModelError, match="twist 'joints' names unknown joint 'left_antenna'"):
        Model.from_dict(data)
    data["prior"]["twists"][1]["joints"] = [["right_ear", "left_ear"]]
    with pytest.raises(ModelError, match="twist 'joints' must be two"):
        Model.from_dict(data)
