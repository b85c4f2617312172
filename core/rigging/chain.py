"""The :class:`Chain` a solve poses: an armature's bones parent-first, each with its mode and the
joints it follows, and its construction for the generated rig or for any armature and a bone map.

A bone is described by its rest matrix in armature space (Blender's
``bone.matrix_local``: columns x, y, z and the head; the bone runs along +y),
its parent, the two joints its head and tail should reach, and optionally a
second pair of joints giving a *reference direction* that fixes the twist about
the bone's axis (the pelvic line for the spine, the spine for a girdle...).

Bones come in three modes (:data:`POINT`, :data:`PASSIVE`, :data:`FRAME`): a
bone of the generated rig or a mapped bone of any armature *points* along its
segment; a bone between mapped ones (a clavicle, Rigify's mechanism bones) is
*passive*: it keeps its rest rotation and offset relative to its parent; a root
bone that belongs to no segment (``Hips``) turns with a *frame* of two
directions (spine and pelvic line).  :func:`model_chain` builds the chain of the
generated rig, :func:`mapped_chain` the chain of an armature and a
:class:`core.rigging.bonemap.BoneMap`.  The solve itself is :mod:`core.rigging.posing`'s.
Pure numpy; imports :mod:`core.errors`, :mod:`core.model` and :mod:`.body` only.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Mapping, Sequence

import numpy as np

from ..errors import InputError
from ..model import Model
from . import body as body_parts
from .body import bone_tree

if TYPE_CHECKING:
    from .bonemap import BoneMap

#: Bone modes: point along a segment; keep the rest pose relative to the parent; follow a frame;
#: take a chain lead's share of its turn (the bones after the first of a spine or neck chain).
POINT, PASSIVE, FRAME, FOLLOW = 0, 1, 2, 3


@dataclass(frozen=True, eq=False)
class Chain:
    """Bones parent-first.  Index arrays are ``(B,)``; ``ref_*`` are -1 without a reference."""

    names: tuple[str, ...]
    parent: np.ndarray        # index of the parent bone in this chain, -1 for a root
    rest: np.ndarray          # (B, 4, 4) rest matrices in armature space
    head: np.ndarray          # joint the bone's head goes to
    tail: np.ndarray          # joint the bone's tail points at
    ref_a: np.ndarray         # reference direction ref_b - ref_a (joints), -1: none
    ref_b: np.ndarray
    rest_ref: np.ndarray      # (B, 3) the reference direction in the rest pose (armature space)
    connected: np.ndarray     # bool: the bone's head is locked to its parent's tail
    mode: np.ndarray | None = None      # POINT (default), PASSIVE or FRAME per bone
    offset: np.ndarray | None = None    # (B, 3) rest head minus the rest position of its anchor joint
    anchor: np.ndarray | None = None    # joint the (unconnected) head follows; default: ``head``
    rest_dir: np.ndarray | None = None  # (B, 3) FRAME bones: rest direction of ``tail - head``
    lead: np.ndarray | None = None      # FOLLOW bones: the index of their chain's first bone, else -1
    share: np.ndarray | None = None     # the fraction of its chain's turn a bone takes (1: no chain)
    derived: tuple[tuple[int, int], ...] = ()   # joints appended to the targets: midpoints of two

    def __post_init__(self) -> None:
        count = len(self.names)
        defaults = {"mode": np.full(count, POINT, dtype=np.intp), "offset": np.zeros((count, 3)),
                    "anchor": np.asarray(self.head, dtype=np.intp).copy(), "rest_dir": np.zeros((count, 3)),
                    "lead": np.full(count, -1, dtype=np.intp), "share": np.ones(count)}
        for name, value in defaults.items():
            if getattr(self, name) is None:
                object.__setattr__(self, name, value)
        if np.shape(self.lead) != (count,) or np.shape(self.share) != (count,):
            raise InputError(f"chain: 'lead' and 'share' must have one entry per bone ({count})")
        if np.shape(self.mode) != (count,) or np.shape(self.anchor) != (count,):
            raise InputError(f"chain: 'mode' and 'anchor' must have one entry per bone ({count})")
        if np.shape(self.offset) != (count, 3) or np.shape(self.rest_dir) != (count, 3):
            raise InputError(f"chain: offsets and rest directions must be ({count}, 3)")
        for name in ("parent", "head", "tail", "ref_a", "ref_b", "connected"):
            if np.shape(getattr(self, name)) != (count,):
                raise InputError(f"chain: '{name}' must have one entry per bone ({count})")
        if np.shape(self.rest) != (count, 4, 4) or np.shape(self.rest_ref) != (count, 3):
            raise InputError(f"chain: rest matrices must be ({count}, 4, 4) and references ({count}, 3)")
        for b, p in enumerate(self.parent):
            if not -1 <= p < b:
                raise InputError(f"chain: bone '{self.names[b]}' must come after its parent")


def model_chain(model: Model, rest: np.ndarray, rest_joints: np.ndarray,
                connected: np.ndarray | None = None) -> Chain:
    """The :class:`Chain` of a rig with one bone per tree segment in :func:`bone_tree` order
    (the generated rig): ``rest`` ``(S, 4, 4)`` and ``connected`` ``(S,)`` indexed by tree
    segment, ``rest_joints`` ``(J, 3)`` the rest positions of the model's joints."""
    tree = bone_tree(model)
    order = list(tree.order)
    where = {k: i for i, k in enumerate(order)}
    seg_a, seg_b = model.seg_a, model.seg_b
    ref = [tree.secondary[k] for k in order]
    ref_a = np.array([seg_a[r] if r >= 0 else -1 for r in ref], dtype=np.intp)
    ref_b = np.array([seg_b[r] if r >= 0 else -1 for r in ref], dtype=np.intp)
    rest_ref = np.array([rest_joints[seg_b[r]] - rest_joints[seg_a[r]] if r >= 0 else np.zeros(3)
                         for r in ref])
    conn = np.zeros(len(order), bool) if connected is None else np.asarray(connected, bool)[order]
    return Chain(tuple(model.tree[k].name for k in order),
                 np.array([where[tree.parent[k]] if tree.parent[k] >= 0 else -1 for k in order], dtype=np.intp),
                 np.asarray(rest, float)[order], seg_a[order].copy(), seg_b[order].copy(),
                 ref_a, ref_b, rest_ref, conn)


def mapped_chain(model: Model, bone_map: "BoneMap", names: Sequence[str], parents: Sequence[str | None],
                 rest: np.ndarray, connected: Sequence[bool], rest_joints: Mapping[str, np.ndarray]) -> Chain:
    """The :class:`Chain` of any armature driven through ``bone_map``.

    ``names``, ``parents`` (parent names, None for roots), ``rest`` ``(N, 4, 4)``
    (``bone.matrix_local``, roll included) and ``connected`` describe the armature;
    ``rest_joints`` are the model's joints at rest in armature space (from
    :func:`core.rigging.bonemap.rest_joints`).  The chain holds the mapped bones, the root
    drive's bone and every ancestor of theirs (passive), parents first.  A bone mapped to a
    segment points along it, twisted by the same reference as in the generated rig (its first
    child segment, else its parent: the shoulder line for the spine, the bend plane for a limb);
    a bone mapped to a frame part (head, clavicle, foot: :mod:`core.rigging.body`) turns with its
    frame; a chain of bones mapped to one part shares the turn; a bone of a part without
    keypoints (a hand) keeps its rest pose relative to its parent.
    """
    parts = body_parts.body(model)
    index = {name: i for i, name in enumerate(names)}
    bone_map.check_bones(names, "the armature")
    parent_of = {name: parent for name, parent in zip(names, parents)}
    wanted: set[str] = set()
    for bone in bone_map.all_bones():
        while bone is not None and bone not in wanted:
            wanted.add(bone)
            bone = parent_of.get(bone)
    depth: dict[str, int] = {}
    for bone in wanted:
        d, p = 0, parent_of.get(bone)
        while p is not None:
            d, p = d + 1, parent_of.get(p)
        depth[bone] = d
    order = sorted(wanted, key=lambda b: (depth[b], index[b]))
    where = {b: i for i, b in enumerate(order)}
    member: dict[str, tuple[str, int, int]] = {}     # bone -> (part, its place in the chain, chain length)
    for part, first in bone_map.bones.items():
        bones = (first,) + tuple(bone_map.chains.get(part, ()))
        for k, bone in enumerate(bones):
            if k and parent_of.get(bone) != bones[k - 1]:
                raise InputError(f"the bones of part '{part}' must each be a child of the one before: "
                                 f"'{bone}' is not a child of '{bones[k - 1]}'")
            member[bone] = (part, k, len(bones))
    count = len(order)
    mode = np.full(count, PASSIVE, dtype=np.intp)
    head, tail, ref_a, ref_b, anchor, lead = (np.full(count, -1, dtype=np.intp) for _ in range(6))
    share = np.ones(count)
    rest_ref, rest_dir, offset = np.zeros((count, 3)), np.zeros((count, 3)), np.zeros((count, 3))
    rest = np.asarray(rest, float)
    chain_rest = np.array([rest[index[b]] for b in order]).reshape(count, 4, 4)

    def joint(name: str, why: str) -> np.ndarray:
        if name not in rest_joints:
            raise InputError(f"{why} needs joint '{name}', which no mapped bone locates: map the bones "
                             f"of the segments that end there")
        return np.asarray(rest_joints[name], float)

    def frame_word(word: str, why: str) -> np.ndarray:
        roles = parts.roles
        up = joint(roles["shoulder_center"], why) - joint(roles["hip_center"], why)
        left = joint(roles["left_hip"], why) - joint(roles["right_hip"], why)
        return body_parts.body_frame(up, left)[word]

    def rest_pair(pair: tuple[str, str], word: str, why: str) -> np.ndarray:
        if word != "rig":
            return frame_word(word, why)
        return joint(pair[1], why) - joint(pair[0], why)

    for i, bone in enumerate(order):
        if bone in member:
            name, k, n = member[bone]
            part = parts.parts[name]
            why = f"bone '{bone}' ({name})"
            if part.kind == body_parts.REST:
                continue
            if k:
                mode[i], lead[i], share[i] = FOLLOW, where[bone_map.bones[name]], 1.0 / n
                continue
            head[i], tail[i] = parts.joint_index(part.a), parts.joint_index(part.b)
            if part.ref is not None:
                ref_a[i], ref_b[i] = parts.joint_index(part.ref[0]), parts.joint_index(part.ref[1])
            if part.kind == body_parts.POINT and n == 1:
                mode[i], anchor[i] = POINT, head[i]
                if part.a in rest_joints:
                    offset[i] = chain_rest[i, :3, 3] - np.asarray(rest_joints[part.a], float)
                if part.ref is None or part.ref[0] not in rest_joints or part.ref[1] not in rest_joints:
                    ref_a[i] = ref_b[i] = -1
                else:
                    rest_ref[i] = np.asarray(rest_joints[part.ref[1]], float) - np.asarray(rest_joints[part.ref[0]], float)
                continue
            mode[i], share[i] = FRAME, 1.0 / n
            rest_dir[i] = chain_rest[i, :3, 1] if part.rest == "bone" else rest_pair((part.a, part.b), part.rest, why)
            if part.ref is not None:
                rest_ref[i] = rest_pair(part.ref, part.rest_ref, why)
        elif bone_map.root is not None and bone == bone_map.root.bone:
            drive = bone_map.root
            why = f"root bone '{bone}'"
            mode[i] = FRAME
            head[i], tail[i] = model.joint_index(drive.primary[0]), model.joint_index(drive.primary[1])
            ref_a[i], ref_b[i] = model.joint_index(drive.secondary[0]), model.joint_index(drive.secondary[1])
            anchor[i] = model.joint_index(drive.joint)
            rest_dir[i] = joint(drive.primary[1], why) - joint(drive.primary[0], why)
            rest_ref[i] = joint(drive.secondary[1], why) - joint(drive.secondary[0], why)
            offset[i] = chain_rest[i, :3, 3] - joint(drive.joint, why)
    conn = np.array([bool(connected[index[b]]) and parent_of.get(b) is not None for b in order], dtype=bool)
    parent = np.array([where[parent_of[b]] if parent_of.get(b) is not None else -1 for b in order], dtype=np.intp)
    derived = parts.derived_pairs()
    return Chain(tuple(order), parent, chain_rest, head, tail, ref_a, ref_b, rest_ref, conn,
                 mode=mode, offset=offset, anchor=anchor, rest_dir=rest_dir, lead=lead, share=share,
                 derived=derived)
