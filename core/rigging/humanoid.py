"""The generated rig of a human model: a conventional humanoid armature, laid out in rest.

Bones (names are the parts of :mod:`core.rigging.body`, so the rig family ``generated`` maps them
by name), parents first::

    hips (the root, at the pelvis centre)
      spine -> neck -> head
            -> left_clavicle -> left_upper_arm -> left_forearm -> left_hand   (and right_)
      left_thigh -> left_foreleg -> left_foot -> left_toes                    (and right_)

The limbs, the spine and the clavicles run between the model's joints in its upright rest pose
(figure facing -Y, its left toward +X, up +Z).  The head, hands and feet have no joints in every
layout, so they are laid out from D. A. Winter, *Biomechanics and Motor Control of Human
Movement* (4th ed., 2009), Figure 4.1, as fractions of the stature ``H``: chin 0.870 H and top of
the head 1.000 H over shoulders at 0.818 H; hand length 0.108 H along the forearm; ankle height
0.039 H above the sole, foot length 0.152 H (the heel below the ankle), the ball of the foot taken
at 73 % of the foot's length (the metatarsal heads; the toes bone runs from there to the tip).
The stature is the shoulders' height above the ankles over 0.818 - 0.039.  The sole stands on
z = 0.  Pure numpy.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np

from ..errors import InputError
from ..model import Model
from . import body

SHOULDER, CHIN, TOP = 0.818, 0.870, 1.0
HAND, FOOT, ANKLE, BALL = 0.108, 0.152, 0.039, 0.73
UP, FORWARD = np.array([0.0, 0.0, 1.0]), np.array([0.0, -1.0, 0.0])


@dataclass(frozen=True)
class Bone:
    name: str
    parent: str | None
    head: np.ndarray
    tail: np.ndarray
    connected: bool


def is_human(model: Model) -> bool:
    """A model with body roles (bound to the learned prior) gets the humanoid rig."""
    roles = body.body(model).roles
    return bool(roles) and {"shoulder_center", "hip_center"} <= set(roles)


def layout(model: Model, rest: Mapping[str, np.ndarray]) -> list[Bone]:
    """The humanoid bones for ``model`` from its joints' rest positions ``rest`` (metres)."""
    if not is_human(model):
        raise InputError(f"model '{model.name}' has no human body roles: it gets one bone per segment")
    roles = body.body(model).roles
    p = {name: np.asarray(rest[joint], float) for name, joint in roles.items()}
    ankles = (p["left_foot"][2] + p["right_foot"][2]) / 2
    stature = (p["shoulder_center"][2] - ankles) / (SHOULDER - ANKLE)
    if not stature > 0:
        raise InputError(f"model '{model.name}': the shoulders are not above the ankles at rest")
    hc, sc = p["hip_center"], p["shoulder_center"]
    bones = [Bone("hips", None, hc, hc + 0.2 * (sc - hc), False),
             Bone("spine", "hips", hc + 0.2 * (sc - hc), sc, True),
             Bone("neck", "spine", sc, sc + UP * (CHIN - SHOULDER) * stature, True),
             Bone("head", "neck", sc + UP * (CHIN - SHOULDER) * stature, sc + UP * (TOP - SHOULDER) * stature, True)]
    for side in body.SIDES:
        shoulder, elbow, wrist = p[f"{side}_shoulder"], p[f"{side}_elbow"], p[f"{side}_hand"]
        along = (wrist - elbow) / max(np.linalg.norm(wrist - elbow), 1e-12)
        bones += [Bone(f"{side}_clavicle", "spine", sc, shoulder, True),
                  Bone(f"{side}_upper_arm", f"{side}_clavicle", shoulder, elbow, True),
                  Bone(f"{side}_forearm", f"{side}_upper_arm", elbow, wrist, True),
                  Bone(f"{side}_hand", f"{side}_forearm", wrist, wrist + along * HAND * stature, True)]
    for side in body.SIDES:
        hip, knee, ankle = p[f"{side}_hip"], p[f"{side}_knee"], p[f"{side}_foot"]
        heel = ankle - UP * ANKLE * stature
        ball, tip = heel + FORWARD * BALL * FOOT * stature, heel + FORWARD * FOOT * stature
        bones += [Bone(f"{side}_thigh", "hips", hip, knee, False),
                  Bone(f"{side}_foreleg", f"{side}_thigh", knee, ankle, True),
                  Bone(f"{side}_foot", f"{side}_foreleg", ankle, ball, True),
                  Bone(f"{side}_toes", f"{side}_foot", ball, tip, True)]
    floor = min(min(b.head[2], b.tail[2]) for b in bones)
    lift = np.array([0.0, 0.0, floor])
    return [Bone(b.name, b.parent, b.head - lift, b.tail - lift, b.connected) for b in bones]
