"""The body parts a character's bones follow: the model's segments, and for human models the head,
clavicles, feet, hands and toes as well.

A *part* is what one bone, or a chain of bones, of an armature is driven by:

- every tree segment of a model is a :data:`POINT` part: its bone points along the segment
  (``a -> b``), twisted by a reference direction (:func:`core.rigging.posing.bone_tree`'s choice);
- a human model (one bound to the learned prior, so its joints have known body roles) also has
  :data:`FRAME` parts, whose bones do not run between two keypoints and turn instead with a frame
  of two directions, from their rest direction onto the reconstructed one:

  =================  ==========================================  ======================================
  part               direction (twist)                           at rest
  =================  ==========================================  ======================================
  ``head``           neck -> the ears' centre (the ear line);    upright (the body's up and left:
                     without ears the eyes', without eyes the    the ears sit above the shoulders'
                     nose (the shoulder line)                    centre on the postural plumb line)
  ``*_clavicle``     shoulder centre -> shoulder (the spine)     the rig's own rest joints
  ``*_foot``         ankle -> toe keypoint (big -> small toe;    the rig's own rest joints (the toe
                     without a small toe, the shin)              bone's tail is the toe tip)
  ``*_hand``         wrist -> the index and little fingers'      the hand bone's own axis; the little
                     knuckles' centre (little -> index knuckle)  -> index knuckle line forward (palms
                                                                 down or toward the thighs)
  =================  ==========================================  ======================================

- parts a layout has no keypoints for (``head`` without a nose, ``*_foot`` without toes,
  ``*_hand`` without knuckles (MediaPipe Pose has them), the toes in every bundled layout) are
  :data:`REST` parts: their bones keep their rest pose
  relative to their parents, and the bone map says so.

Directions may end at a *derived* joint, the midpoint of two model joints (the ears' centre):
:class:`Body` lists them and :meth:`Body.extend` appends them to joint positions.  Pure Python.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..model import Model
from ..model.parts import LEARNED_JOINTS

POINT, FRAME, REST = "point", "frame", "rest"
SIDES = ("left", "right")
#: Human parts beyond the segments, in the order a bone map lists them.
EXTRA_PARTS = ("head", "left_clavicle", "right_clavicle", "left_hand", "right_hand", "left_foot",
               "right_foot", "left_toes", "right_toes")
#: Parts several bones may follow together (a spine or a neck-and-head chain shares the turn).
CHAINS = ("spine", "head")


@dataclass(frozen=True)
class Part:
    """What a bone (or a chain of bones) follows.

    ``a -> b`` is the direction (joint names, possibly derived); ``ref`` the twist reference
    (two joints) or None.  FRAME parts' rest directions: ``rest`` is ``"rig"`` (the rig's rest
    joints ``a``, ``b``), ``"bone"`` (the bone's own axis) or a body direction (``"up"``),
    ``rest_ref`` likewise (``"rig"``, or a body direction ``"left"``/``"right"``/``"forward"``).
    ``why`` says why a REST part has no keypoints.
    """

    name: str
    kind: str
    a: str = ""
    b: str = ""
    ref: tuple[str, str] | None = None
    rest: str = "rig"
    rest_ref: str = "rig"
    why: str = ""


@dataclass(frozen=True, eq=False)
class Body:
    """A model's parts and the derived joints their directions use."""

    model: Model
    parts: dict[str, Part]
    derived: dict[str, tuple[str, str]]
    roles: dict[str, str]                  #: canonical joint (``taylor_human`` name) -> model joint

    @property
    def joints(self) -> tuple[str, ...]:
        """The model's joints, then the derived ones (the index space of :meth:`extend`)."""
        return tuple(self.model.joints) + tuple(self.derived)

    def joint_index(self, name: str) -> int:
        return self.joints.index(name)

    def derived_pairs(self) -> tuple[tuple[int, int], ...]:
        """The derived joints as index pairs into the model's joints."""
        j = self.model.joint_index
        return tuple((j(p), j(q)) for p, q in self.derived.values())

    def extend(self, positions: np.ndarray) -> np.ndarray:
        """Joint positions ``(..., J, 3)`` -> ``(..., J + derived, 3)`` with the derived joints."""
        return append_midpoints(positions, self.derived_pairs())

    def driven(self) -> list[str]:
        """Parts with keypoints (POINT and FRAME), in order."""
        return [name for name, part in self.parts.items() if part.kind != REST]


def append_midpoints(positions: np.ndarray, pairs: "tuple[tuple[int, int], ...]") -> np.ndarray:
    """Joint positions ``(..., J, 3)`` with the midpoints of joint index ``pairs`` appended."""
    positions = np.asarray(positions, dtype=float)
    if not pairs:
        return positions
    mids = [(positions[..., p, :] + positions[..., q, :]) / 2 for p, q in pairs]
    return np.concatenate([positions, np.stack(mids, axis=-2)], axis=-2)


def _roles(model: Model) -> dict[str, str] | None:
    """Canonical body joint -> model joint, for models bound to the learned prior."""
    prior = model.prior
    if prior is None or prior.learned is None:
        return None
    roles = {name: name for name in LEARNED_JOINTS if name in model.joints}
    roles.update(dict(prior.learned.joints))
    return roles


def _first(model: Model, *names: str) -> str | None:
    return next((n for n in names if n in model.joints), None)


@lru_cache(maxsize=32)
def body(model: Model) -> Body:
    """The parts of ``model``: one POINT part per tree segment, plus the human parts of
    :data:`EXTRA_PARTS` for a model with body roles (see the module docstring)."""
    tree = _segment_parts(model)
    roles = _roles(model)
    if roles is None or "shoulder_center" not in roles or "hip_center" not in roles:
        return Body(model, tree, {}, roles or {})
    parts = dict(tree)
    derived: dict[str, tuple[str, str]] = {}
    neck, pelvis = roles["shoulder_center"], roles["hip_center"]
    ears = ("right_ear", "left_ear") if {"left_ear", "right_ear"} <= set(model.joints) else None
    eyes = ("right_eye", "left_eye") if {"left_eye", "right_eye"} <= set(model.joints) else None
    if ears or eyes:
        right, left = ears or eyes
        centre = "ears_center" if ears else "eyes_center"
        derived[centre] = (left, right)
        parts["head"] = Part("head", FRAME, neck, centre, (right, left), rest="up", rest_ref="left")
    elif "nose" in model.joints:
        parts["head"] = Part("head", FRAME, neck, "nose", (roles["right_shoulder"], roles["left_shoulder"]),
                             rest="up", rest_ref="left")
    else:
        parts["head"] = Part("head", REST, why="no face keypoints")
    for side in SIDES:
        parts[f"{side}_clavicle"] = Part(f"{side}_clavicle", FRAME, neck, roles[f"{side}_shoulder"],
                                         (pelvis, neck))
    for side in SIDES:
        index, pinky = _first(model, f"{side}_index"), _first(model, f"{side}_pinky")
        if index is None or pinky is None:
            parts[f"{side}_hand"] = Part(f"{side}_hand", REST, why="no hand keypoints")
            continue
        knuckles = f"{side}_knuckles"
        derived[knuckles] = (index, pinky)
        parts[f"{side}_hand"] = Part(f"{side}_hand", FRAME, roles[f"{side}_hand"], knuckles, (pinky, index),
                                     rest="bone", rest_ref="forward")
    for side in SIDES:
        ankle = roles[f"{side}_foot"]
        toe = _first(model, f"{side}_big_toe", f"{side}_foot_index", f"{side}_toe")
        small = _first(model, f"{side}_small_toe")
        if toe is None:
            parts[f"{side}_foot"] = Part(f"{side}_foot", REST, why="no toe keypoints")
        elif small is not None:
            parts[f"{side}_foot"] = Part(f"{side}_foot", FRAME, ankle, toe, (toe, small), rest_ref=side)
        else:
            parts[f"{side}_foot"] = Part(f"{side}_foot", FRAME, ankle, toe, (roles[f"{side}_knee"], ankle))
    for side in SIDES:
        parts[f"{side}_toes"] = Part(f"{side}_toes", REST, why="no keypoint beyond the toes")
    return Body(model, parts, derived, roles)


LIMB_ROLES = (("left_shoulder", "left_elbow"), ("left_elbow", "left_hand"), ("right_shoulder", "right_elbow"),
              ("right_elbow", "right_hand"), ("left_hip", "left_knee"), ("left_knee", "left_foot"),
              ("right_hip", "right_knee"), ("right_knee", "right_foot"), ("hip_center", "shoulder_center"))


def limbs(model: Model) -> tuple[str, ...]:
    """The segments that pose a character: a human model's arms, legs and spine (found by their
    joints' body roles), every tree segment of any other model."""
    parts = body(model)
    if not parts.roles:
        return tuple(seg.name for seg in model.tree)
    out = []
    for a, b in LIMB_ROLES:
        ends = {parts.roles.get(a), parts.roles.get(b)}
        out += [seg.name for seg in model.tree if {seg.a, seg.b} == ends]
    return tuple(out)


def expected(model: Model, references: "list[str] | tuple[str, ...]" = ()) -> tuple[str, ...]:
    """The parts a character rig is expected to have bones for: a human model's limbs, spine
    and FRAME parts (head, clavicles, feet with keypoints); every other model's segments except
    ``references``."""
    parts = body(model)
    if not parts.roles:
        return tuple(seg.name for seg in model.tree if seg.name not in references)
    return limbs(model) + tuple(n for n, p in parts.parts.items() if p.kind == FRAME)


def _segment_parts(model: Model) -> dict[str, Part]:
    tree = bone_tree(model)
    out = {}
    for k, seg in enumerate(model.tree):
        other = tree.secondary[k]
        ref = (model.tree[other].a, model.tree[other].b) if other >= 0 else None
        out[seg.name] = Part(seg.name, POINT, seg.a, seg.b, ref)
    return out


def body_frame(up: np.ndarray, left: np.ndarray) -> dict[str, np.ndarray]:
    """Unit body directions from an up and a (roughly) left vector: up, down, left, right,
    forward (``left x up``: -Y for a figure facing -Y with its left toward +X), backward."""
    u = np.asarray(up, float) / max(np.linalg.norm(up), 1e-300)
    l = np.asarray(left, float) - np.dot(left, u) * u
    l = l / max(np.linalg.norm(l), 1e-300)
    f = np.cross(l, u)
    return {"up": u, "down": -u, "left": l, "right": -l, "forward": f, "backward": -f}


@dataclass(frozen=True)
class BoneTree:
    order: tuple[int, ...]      # tree segment indices, parents first
    parent: dict[int, int]      # segment -> parent segment (-1 for the root bone)
    secondary: dict[int, int]   # segment -> segment giving its twist reference (-1: none)


@lru_cache(maxsize=32)
def bone_tree(model: Model) -> BoneTree:
    """Parent-first bone order: a segment hangs from the first placed one it touches
    (through a shared joint, or through the midpoint joint a girdle defines)."""
    mids = {m: set(pq) for m, pq in model.midpoints.items()}

    def attach(k: int) -> set[str]:
        seg = model.tree[k]
        joints = {seg.a, seg.b}
        joints |= {m for m, pq in mids.items() if pq == {seg.a, seg.b}}
        return joints

    count = len(model.tree)
    root = next((k for k in range(count) if model.root in attach(k)), 0)
    order, parent = [root], {root: -1}
    while len(order) < count:
        for k in range(count):
            if k in parent:
                continue
            host = next((o for o in order if attach(o) & attach(k)), None)
            if host is not None:
                order.append(k)
                parent[k] = host
                break
        else:  # disconnected pieces (validated models don't have them)
            k = next(k for k in range(count) if k not in parent)
            order.append(k)
            parent[k] = -1
    children = {k: [c for c in order if parent[c] == k] for k in order}
    secondary = {k: (children[k][0] if children[k] else parent[k]) for k in order}
    return BoneTree(tuple(order), parent, secondary)
