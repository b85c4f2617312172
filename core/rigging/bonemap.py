"""Bone maps: which bone of an armature follows which model segment, and what drives the root.

A :class:`BoneMap` ties a model's tree segments to bone names.  Each mapped bone
points along its segment (its y axis, Blender's bone axis), with its twist from a
second reference segment.  Segments left unmapped are still reconstructed: the
girdles (``shoulder_girdle``, ``pelvic_girdle``) usually have no bone of their
own in character rigs and serve only as twist references (the pelvic line turns
the root, the shoulder line twists the spine).  Bones between mapped ones keep
their rest rotation relative to their parent.

The *root drive* names a bone that belongs to no segment (``Hips``, Rigify's
``torso``): it is turned so that its rest frame built from the ``primary``
direction (the spine, ``hip_center -> shoulder_center``) and the ``secondary``
one (the pelvic line) matches the reconstructed frame, and its head follows
``joint``.  Without one, the first mapped bone of the hierarchy is the root (the
generated rig's ``pelvic_girdle``).

:func:`detect` finds a map from bone names with the patterns of rig families in
``rigmaps/*.json`` (data, not code).  Maps are saved as JSON presets:
``{"format": "photo_pose.bonemap", "model": ..., "family": ..., "bones": {segment:
bone}, "root": {"bone", "joint", "primary", "secondary"}}``.  Pure Python.

The map data type, its presets and their validation live in :mod:`.mapdata`, the detection in
:mod:`.automap`; both are re-exported here.  This module reads the rig's rest joints and size
through a map (:func:`rest_joints`, :func:`rig_scale`).
"""

from __future__ import annotations

from typing import Mapping

import numpy as np

from ..errors import InputError
from ..model import Model
from . import body
from .automap import FAMILIES, RIGMAP_PACKAGE, Detection, detect, family, family_map, side_and_word  # noqa: F401
from .mapdata import FORMAT, BoneMap, RootDrive, default_root, load  # noqa: F401 - re-exported: the map type


# ------------------------------------------------------------------ the rig's rest joints and size
def rest_joints(model: Model, bone_map: BoneMap, heads: Mapping[str, np.ndarray],
                tails: Mapping[str, np.ndarray], at_rest: bool = True) -> dict[str, np.ndarray]:
    """Rest positions of the model's joints read from mapped bones (armature space).

    A segment's bones give its ``a`` joint (the first bone's head) and its ``b`` joint (the
    last bone's tail); then a foot's bones give the ankle (head) and the toe keypoint (the toe
    bone's tail, else the foot bone's); a midpoint is the middle of its pair, and so is a human
    layout's observed hip centre (``mid_hip``: a spine bone starting above the pelvis, as Rigify's
    ``spine.001`` does, does not place it) and, ``at_rest``, its observed shoulder centre
    (``neck``: a rig's spine may end above the shoulders).  Read from a posed rig (not
    ``at_rest``), the root joint is the root bone's head and the shoulder centre where the spine
    ends, as posing put them.  A joint no mapped bone reaches is left out.
    """
    out: dict[str, np.ndarray] = {}
    parts = body.body(model).parts
    segments = {seg.name for seg in model.tree}
    points = [(name, parts[name]) for name in bone_map.bones if name in segments and parts[name].kind == body.POINT]
    for name, part in points:
        if part.a not in model.midpoints and part.b not in model.midpoints:
            out.setdefault(part.a, np.asarray(heads[bone_map.bones[name]], float))
    for name, part in points:
        if part.b not in model.midpoints:
            out.setdefault(part.b, np.asarray(tails[bone_map.bones_of(name)[-1]], float))
    for side in body.SIDES:
        foot = parts.get(f"{side}_foot")
        if foot is None or foot.kind != body.FRAME or f"{side}_foot" not in bone_map.bones:
            continue
        out.setdefault(foot.a, np.asarray(heads[bone_map.bones[f"{side}_foot"]], float))
        tip = bone_map.bones.get(f"{side}_toes", bone_map.bones[f"{side}_foot"])
        out.setdefault(foot.b, np.asarray(tails[tip], float))
    roles = body.body(model).roles
    centres = [("hip_center", ("right_hip", "left_hip"))]
    if at_rest:
        centres.append(("shoulder_center", ("right_shoulder", "left_shoulder")))
    elif bone_map.root is not None and bone_map.root.bone in heads:   # posed: the root bone carries it
        out[bone_map.root.joint] = np.asarray(heads[bone_map.root.bone], float)
        centres = [c for c in centres if roles.get(c[0]) != bone_map.root.joint]
    for centre, (right, left) in centres:
        if centre in roles and roles[centre] not in model.midpoints and roles[right] in out and roles[left] in out:
            out[roles[centre]] = (out[roles[right]] + out[roles[left]]) / 2
    changed = True
    while changed:
        changed = False
        for m, (p, q) in model.midpoints.items():
            if m not in out and p in out and q in out:
                out[m] = (out[p] + out[q]) / 2
                changed = True
    return out


def rig_scale(model: Model, joints: Mapping[str, np.ndarray]) -> float:
    """The rig's units per model unit: the median, over the segments whose two joints the rig
    locates, of the rig's length over the model's.  The reconstruction keeps the model's
    (human) proportions; this only sizes the photo so that the character stands in register:
    a rig with human proportions lands every joint on its marker, one with shorter legs keeps
    its torso and arms there."""
    ratios = [float(np.linalg.norm(joints[seg.b] - joints[seg.a])) / seg.length for seg in model.tree
              if seg.a in joints and seg.b in joints]
    ratios = [r for r in ratios if r > 0]
    if not ratios:
        raise InputError("the bone map locates no segment's two joints: the rig's size cannot be read")
    return float(np.median(ratios))
