"""A motion-capture subject seen as a detector sees it: BODY_25 keypoints of a BVH clip, filmed
by a phone-like pinhole camera.

BODY_25's points are the clip's joint centres: shoulders, elbows, wrists, hips, knees, ankles; neck
and mid_hip the shoulders' and hips' midpoints; big toe the toe's end site; the others ride rigidly on
their bones (virtual end sites in the rest pose: small toe 4 cm outward of 70 % along the toes; heel
6 cm behind and 5 cm below the ankle; on the head, nose 10 cm forward, eyes 8 cm forward and 3.2 cm
aside, ears 7.5 cm aside).  The same construction as ``tools/bench_metarig.py``.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass

import numpy as np

from .bvh import Motion, forward_kinematics

FORMATS = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "core", "keypoints", "formats")
#: 35 mm-equivalent focal length of a phone's main camera, mm, and the frame's diagonal.
PHONE_LENS_MM = 26.0
FULL_FRAME_DIAGONAL_MM = float(np.hypot(36.0, 24.0))
#: A phone held upright: 1080 x 1920 px.
PHONE_IMAGE = (1080, 1920)


def body25_order() -> list[str]:
    with open(os.path.join(FORMATS, "openpose_body25.json"), encoding="utf-8") as handle:
        return list(json.load(handle)["keypoints"])


def body25_points(motion: Motion, every: int = 1) -> dict[str, np.ndarray]:
    """World positions ``{BODY_25 name: (F, 3)}`` (metres, Y up) of every ``every``-th frame."""
    rest_left = np.sign(motion.offsets[motion.index("LeftHip")][0]) * np.array([1.0, 0.0, 0.0])
    rest_up = np.array([0.0, 1.0, 0.0])
    rest_fwd = np.cross(rest_left, rest_up)
    virtual = {}
    for side, s_ in (("left", "Left"), ("right", "Right")):
        out_ = rest_left if side == "left" else -rest_left
        toe_end = motion.offsets[motion.index(s_ + "Toe_End")]
        toe = motion.offsets[motion.index(s_ + "Toe")]
        virtual[f"{side}_small_toe"] = (s_ + "Toe", 0.7 * toe_end + 0.04 * out_)
        virtual[f"{side}_heel"] = (s_ + "Ankle", -0.06 * toe / np.linalg.norm(toe) - 0.05 * rest_up)
    virtual["nose"] = ("Head", 0.10 * rest_fwd + 0.02 * rest_up)
    for side, sign in (("left", 1.0), ("right", -1.0)):
        virtual[f"{side}_eye"] = ("Head", 0.08 * rest_fwd + 0.05 * rest_up + sign * 0.032 * rest_left)
        virtual[f"{side}_ear"] = ("Head", 0.03 * rest_up + sign * 0.075 * rest_left)
    parents = list(motion.parents) + [motion.index(parent) for parent, _ in virtual.values()]
    offsets = np.concatenate([motion.offsets, np.array([offset for _, offset in virtual.values()])])
    channels = list(motion.channels) + [()] * len(virtual)
    everything = forward_kinematics(parents, offsets, channels, motion.values)[::every]
    joints = everything[:, :len(motion.names)]

    def j(name: str) -> np.ndarray:
        return joints[:, motion.index(name)]

    points = {"neck": (j("LeftShoulder") + j("RightShoulder")) / 2, "mid_hip": (j("LeftHip") + j("RightHip")) / 2}
    for side, s_ in (("left", "Left"), ("right", "Right")):
        for name, bone in (("shoulder", "Shoulder"), ("elbow", "Elbow"), ("wrist", "Wrist"), ("hip", "Hip"),
                           ("knee", "Knee"), ("ankle", "Ankle")):
            points[f"{side}_{name}"] = j(s_ + bone)
        points[f"{side}_big_toe"] = j(s_ + "Toe_End")
    for k, name in enumerate(virtual):
        points[name] = everything[:, len(motion.names) + k]
    points["head_top"] = j("Head_End")
    return points


def unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


@dataclass(frozen=True)
class View:
    """One fixed camera on a clip: ``camera`` ``{name: (F, 3)}`` in the camera frame (x right, y up,
    z toward the viewer, metres), the pixels ``{name: (F, 2)}`` it sees (no noise), its focal (px)."""

    camera: dict[str, np.ndarray]
    pixels: dict[str, np.ndarray]
    focal: float
    image: tuple[int, int]


def phone_view(points: dict[str, np.ndarray], distance: float, yaw_deg: float, elevation_deg: float = 10.0,
               lens_mm: float = PHONE_LENS_MM, image: tuple[int, int] = PHONE_IMAGE) -> View:
    """A fixed pinhole camera ``distance`` m from the subject's mean pelvis, ``yaw_deg`` from the
    start facing, ``elevation_deg`` above, looking at the pelvis; ``lens_mm`` 35 mm-equivalent."""
    left = unit(points["left_shoulder"] - points["right_shoulder"])
    forward = unit(np.cross(left, unit(points["neck"] - points["mid_hip"])))
    start = np.arctan2(forward[0, 0], forward[0, 2])
    yaw, pitch = start + np.radians(yaw_deg), np.radians(elevation_deg)
    towards = np.array([np.sin(yaw) * np.cos(pitch), np.sin(pitch), np.cos(yaw) * np.cos(pitch)])
    target = points["mid_hip"].mean(0)
    eye = target + distance * towards
    cam_x = unit(np.cross(np.array([0.0, 1.0, 0.0]), towards))
    cam_y = np.cross(towards, cam_x)
    focal = lens_mm / FULL_FRAME_DIAGONAL_MM * float(np.hypot(*image))
    camera, pixels = {}, {}
    for name, p in points.items():
        rel = p - eye
        c = np.stack([(rel * cam_x).sum(-1), (rel * cam_y).sum(-1), (rel * towards).sum(-1)], -1)
        camera[name] = c
        pixels[name] = np.stack([image[0] / 2 + focal * c[:, 0] / -c[:, 2],
                                 image[1] / 2 - focal * c[:, 1] / -c[:, 2]], -1)
    return View(camera, pixels, focal, image)
