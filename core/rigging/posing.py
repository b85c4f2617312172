"""Bone rotations that point a chain of bones at joint positions, vectorized over frames.

A bone is described by its rest matrix in armature space (Blender's
``bone.matrix_local``: columns x, y, z and the head; the bone runs along +y),
its parent, the two joints its head and tail should reach, and optionally a
second pair of joints giving a *reference direction* that fixes the twist about
the bone's axis (the pelvic line for the spine, the spine for a girdle...).
The solve composes parents first and returns, per frame and bone, the pose
basis (``pose_bone.matrix_basis``) as a unit quaternion ``(w, x, y, z)`` and a
location.  Pure numpy; Blender's conventions only.

Bones come in three modes (:data:`POINT`, :data:`PASSIVE`, :data:`FRAME`): a
bone of the generated rig or a mapped bone of any armature *points* along its
segment; a bone between mapped ones (a clavicle, Rigify's mechanism bones) is
*passive*: it keeps its rest rotation and offset relative to its parent; a root
bone that belongs to no segment (``Hips``) turns with a *frame* of two
directions (spine and pelvic line).  :func:`mapped_chain` builds such a chain
for an armature and a :class:`core.bonemap.BoneMap`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Mapping, Sequence

import numpy as np

from ..vectors import unit
from ..errors import InputError
from ..model import Model
from . import body as body_parts
from .body import BoneTree, bone_tree  # noqa: F401 - re-exported: the generated rig's bone order

if TYPE_CHECKING:
    from .bonemap import BoneMap

_EPS = 1e-12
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



def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.cross`` over the last axis of 3-vectors, without its per-call overhead (a live slider
    update solves one frame of a dozen bones)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], -1)


def _frames(primary: np.ndarray, secondary: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Orthonormal frames ``(..., 3, 3)`` (columns x, y, z) with y along ``primary`` and x
    toward ``secondary``; and a mask of where ``secondary`` is usable."""
    y = unit(primary)
    x = secondary - (secondary * y).sum(-1, keepdims=True) * y
    norm = np.linalg.norm(x, axis=-1)
    ok = norm > 1e-6 * np.maximum(np.linalg.norm(secondary, axis=-1), _EPS)
    x = x / np.maximum(norm, _EPS)[..., None]
    z = _cross(x, y)
    return np.stack([x, y, z], axis=-1), ok


def _swing(frm: np.ndarray, to: np.ndarray) -> np.ndarray:
    """The minimal rotations ``(..., 3, 3)`` taking unit ``frm`` onto unit ``to``."""
    axis = _cross(frm, to)
    c = (frm * to).sum(-1)
    k = np.zeros(axis.shape + (3,))
    k[..., 0, 1], k[..., 0, 2] = -axis[..., 2], axis[..., 1]
    k[..., 1, 0], k[..., 1, 2] = axis[..., 2], -axis[..., 0]
    k[..., 2, 0], k[..., 2, 1] = -axis[..., 1], axis[..., 0]
    eye = np.broadcast_to(np.eye(3), k.shape)
    out = eye + k + (k @ k) / np.maximum(1 + c, _EPS)[..., None, None]
    # opposite directions: a half turn about any axis perpendicular to frm
    opposite = c < -1 + 1e-9
    if opposite.any():
        helper = np.where(np.abs(frm[..., :1]) < 0.9, np.array([1.0, 0, 0]), np.array([0, 1.0, 0]))
        n = unit(_cross(frm, np.broadcast_to(helper, frm.shape)))
        half = 2 * n[..., :, None] * n[..., None, :] - eye
        out = np.where(opposite[..., None, None], half, out)
    return out


def quaternions(rotations: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(..., 3, 3)`` -> unit quaternions ``(..., 4)`` (w, x, y, z), w >= 0."""
    m = rotations
    trace = m[..., 0, 0] + m[..., 1, 1] + m[..., 2, 2]
    cand = np.stack([
        np.stack([1 + trace, m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0], m[..., 1, 0] - m[..., 0, 1]], -1),
        np.stack([m[..., 2, 1] - m[..., 1, 2], 1 + m[..., 0, 0] - m[..., 1, 1] - m[..., 2, 2],
                  m[..., 0, 1] + m[..., 1, 0], m[..., 0, 2] + m[..., 2, 0]], -1),
        np.stack([m[..., 0, 2] - m[..., 2, 0], m[..., 0, 1] + m[..., 1, 0],
                  1 - m[..., 0, 0] + m[..., 1, 1] - m[..., 2, 2], m[..., 1, 2] + m[..., 2, 1]], -1),
        np.stack([m[..., 1, 0] - m[..., 0, 1], m[..., 0, 2] + m[..., 2, 0], m[..., 1, 2] + m[..., 2, 1],
                  1 - m[..., 0, 0] - m[..., 1, 1] + m[..., 2, 2]], -1),
    ], -2)  # (..., 4 candidates, 4); candidate i is 4 q_i q
    diag = np.stack([1 + trace, 1 + m[..., 0, 0] - m[..., 1, 1] - m[..., 2, 2],
                     1 - m[..., 0, 0] + m[..., 1, 1] - m[..., 2, 2], 1 - m[..., 0, 0] - m[..., 1, 1] + m[..., 2, 2]], -1)
    best = diag.argmax(-1)
    q = np.take_along_axis(cand, best[..., None, None], -2)[..., 0, :]
    q = unit(q)
    return np.where(q[..., :1] < 0, -q, q)


def rotation_matrices(q: np.ndarray) -> np.ndarray:
    """Unit quaternions ``(..., 4)`` (w, x, y, z) -> rotation matrices ``(..., 3, 3)``."""
    w, x, y, z = np.moveaxis(unit(np.asarray(q, dtype=float)), -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def fraction(rotations: np.ndarray, t: float) -> np.ndarray:
    """The rotations ``(..., 3, 3)`` by ``t`` times their angle about the same axis (``t = 1/n``
    applied ``n`` times gives the rotation back)."""
    q = quaternions(rotations)
    half = np.arctan2(np.linalg.norm(q[..., 1:], axis=-1), q[..., 0])
    axis = unit(q[..., 1:])
    out = np.concatenate([np.cos(t * half)[..., None], np.sin(t * half)[..., None] * axis], -1)
    return rotation_matrices(out)


def continuous(q: np.ndarray, axis: int = 0) -> np.ndarray:
    """Flip quaternion signs along ``axis`` (frames) so consecutive keys have a dot product >= 0."""
    q = np.moveaxis(np.asarray(q, dtype=float), axis, 0)
    if len(q) < 2:
        return np.moveaxis(q.copy(), 0, axis)
    dots = (q[1:] * q[:-1]).sum(-1)
    signs = np.concatenate([np.ones((1,) + dots.shape[1:]), np.cumprod(np.where(dots < 0, -1.0, 1.0), axis=0)])
    return np.moveaxis(q * signs[..., None], 0, axis)


#: Below this |dot| a reference key and a new one are not taken for the same rotation.
SAME_ROTATION = 0.3


def align_signs(q: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Quaternions ``q`` ``(F, B, 4)`` with signs that fit among existing keys ``reference``
    ``(F, B, 4)`` at the same frames (NaN where none): where a key exists and is clearly the same
    rotation (``|dot| >= SAME_ROTATION``) the sign agrees with it, elsewhere it continues from the
    frame before (the first frame's as given).  Every rotation is unchanged; keyed again inside
    a run of keys, a window joins its neighbours without a sign jump."""
    out = np.array(q, dtype=float, copy=True)
    reference = np.asarray(reference, dtype=float)
    for f in range(len(out)):
        with np.errstate(invalid="ignore"):
            dot_ref = (out[f] * reference[f]).sum(-1)
        known = np.isfinite(dot_ref) & (np.abs(dot_ref) >= SAME_ROTATION)
        follow = (out[f] * out[f - 1]).sum(-1) if f else np.ones(out.shape[1])
        sign = np.where(known, np.sign(dot_ref), np.where(follow < 0, -1.0, 1.0))
        out[f] *= sign[..., None]
    return out


def solve(chain: Chain, targets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pose bases for joint ``targets`` ``(F, J, 3)`` in armature space.

    Returns ``(quaternions (F, B, 4) w-first, locations (F, B, 3))``.  Every
    POINT bone's y axis points exactly from its head target to its tail target; the
    twist follows the reference direction where it is not parallel to the bone,
    else the parent's frame is carried by the minimal swing.  A FRAME bone turns
    its rest direction ``rest_dir`` onto ``tail - head`` the same way.  PASSIVE
    bones get the identity basis.  Connected bones get zero location (their heads
    stay on the parent's tail); others are moved so their heads reach their anchor
    joint plus their rest offset, turned with the parent (FRAME and FOLLOW bones with no anchor,
    ``anchor < 0``, keep their rest offset from the parent).

    A chain of ``n`` bones following one part (a spine, a neck and head) shares the turn: its
    first bone is solved as a FRAME bone, then takes ``share = 1/n`` of the turn beyond its
    carried pose, and each FOLLOW bone after it the same turn again, so that the last bone ends
    exactly as the part's frame.  ``chain.derived`` joints (midpoints) are appended to
    ``targets`` when they hold the model's joints only.
    """
    targets = np.asarray(targets, dtype=float)
    if targets.ndim != 3 or targets.shape[-1] != 3:
        raise InputError(f"targets must be (frames, joints, 3), got shape {targets.shape}")
    if not np.isfinite(targets).all():
        raise InputError("targets contain NaN or infinite coordinates")
    targets = body_parts.append_midpoints(targets, chain.derived)
    frames, count = targets.shape[0], len(chain.names)
    rest_rot = chain.rest[:, :3, :3]
    posed_rot = np.empty((frames, count, 3, 3))
    posed_pos = np.empty((frames, count, 3))
    bases = np.broadcast_to(np.eye(3), (frames, count, 3, 3)).copy()   # PASSIVE bones: identity
    locs = np.zeros((frames, count, 3))
    turn: dict[int, np.ndarray] = {}     # a chain's first bone -> the turn each of its bones takes
    # Everything that does not depend on the parents, for all bones at once: directions, the rest
    # and target frames, and the twisted rotations where the reference is usable.
    # The rest frames do not depend on the pose: all bones at once.  The target frames are built
    # bone by bone below, so a long series never holds (F, B, 3, 3) temporaries for every bone.
    rest_axes = np.where((chain.mode == FRAME)[:, None], chain.rest_dir, rest_rot[:, :, 1])
    rest_frames, rest_ok = _frames(rest_axes, chain.rest_ref)
    with_ref = (chain.ref_a >= 0) & rest_ok
    for b in range(count):
        mode, p = chain.mode[b], chain.parent[b]
        carried = np.broadcast_to(rest_rot[b], (frames, 3, 3)) if p < 0 else \
            posed_rot[:, p] @ (rest_rot[p].T @ rest_rot[b])
        carried_pos = np.broadcast_to(chain.rest[b, :3, 3], (frames, 3)) if p < 0 else \
            posed_pos[:, p] + posed_rot[:, p] @ (rest_rot[p].T @ (chain.rest[b, :3, 3] - chain.rest[p, :3, 3]))
        if mode == PASSIVE:
            posed_rot[:, b], posed_pos[:, b] = carried, carried_pos
            continue
        if mode == FOLLOW:
            rotation, head = turn[int(chain.lead[b])] @ carried, carried_pos
            posed_rot[:, b], posed_pos[:, b] = rotation, head
            _basis(chain, b, p, rotation, head, posed_rot, posed_pos, bases, locs)
            continue
        direction = targets[:, chain.tail[b]] - targets[:, chain.head[b]]
        if (np.linalg.norm(direction, axis=-1) < _EPS).any():
            f = int(np.flatnonzero(np.linalg.norm(direction, axis=-1) < _EPS)[0])
            raise InputError(f"frame {f}: bone '{chain.names[b]}' has its head and tail targets on one point")
        ok = np.zeros(frames, dtype=bool)
        if with_ref[b]:
            ref = targets[:, chain.ref_b[b]] - targets[:, chain.ref_a[b]]
            target_frame, ok = _frames(direction, ref)
            twisted = target_frame @ (rest_frames[b].T @ rest_rot[b])
        if ok.all():
            rotation = twisted
        else:   # no usable reference somewhere: the minimal swing of the carried frame there
            swing = _swing(unit(carried @ (rest_rot[b].T @ unit(rest_axes[b]))), unit(direction)) @ carried
            rotation = np.where(ok[:, None, None], twisted, swing) if ok.any() else swing
        if chain.share[b] < 1:
            turn[b] = fraction(rotation @ np.swapaxes(carried, -1, -2), float(chain.share[b]))
            rotation = turn[b] @ carried
        if (chain.connected[b] and p >= 0) or (chain.anchor[b] < 0 and mode == FRAME):
            head = carried_pos
        else:
            # the rest offset of the head from its joint lives in the parent's body (a root: its own)
            body = p if p >= 0 and mode != FRAME else b
            delta = (posed_rot[:, p] if body == p else rotation) @ rest_rot[body].T
            head = targets[:, chain.anchor[b]] + delta @ chain.offset[b]
        posed_rot[:, b], posed_pos[:, b] = rotation, head
        _basis(chain, b, p, rotation, head, posed_rot, posed_pos, bases, locs)
    quats = quaternions(bases)
    quats[:, chain.mode == PASSIVE] = (1.0, 0.0, 0.0, 0.0)
    return quats, locs


def _basis(chain: Chain, b: int, p: int, rotation: np.ndarray, head: np.ndarray, posed_rot: np.ndarray,
           posed_pos: np.ndarray, bases: np.ndarray, locs: np.ndarray) -> None:
    """Write bone ``b``'s pose basis (rotation matrix, location) for its posed ``rotation`` and
    ``head`` (armature space)."""
    rest_rot = chain.rest[:, :3, :3]
    if p < 0:
        basis_rot = rest_rot[b].T @ rotation
        basis_pos = (head - chain.rest[b, :3, 3]) @ rest_rot[b]
    else:
        # basis = (parent_rest^-1 rest)^-1 (posed_parent^-1 pose)
        relative_rest = rest_rot[p].T @ rest_rot[b]
        offset_rest = (chain.rest[b, :3, 3] - chain.rest[p, :3, 3]) @ rest_rot[p]
        rel_rot = np.swapaxes(posed_rot[:, p], -1, -2) @ rotation
        rel_pos = np.einsum("fji,fj->fi", posed_rot[:, p], head - posed_pos[:, p])
        basis_rot = relative_rest.T @ rel_rot
        basis_pos = (rel_pos - offset_rest) @ relative_rest
    bases[:, b] = basis_rot
    if not chain.connected[b]:
        locs[:, b] = basis_pos


def pose_matrices(chain: Chain, quats: np.ndarray, locs: np.ndarray) -> np.ndarray:
    """Forward kinematics: armature-space pose matrices ``(F, B, 4, 4)`` of bones posed by
    bases ``quats``/``locs`` (Blender's ``pose_bone.matrix``); the inverse check of :func:`solve`."""
    frames, count = quats.shape[:2]
    rot = rotation_matrices(quats)
    mats = np.empty((frames, count, 4, 4))
    basis = np.zeros((frames, count, 4, 4))
    basis[..., :3, :3] = rot
    basis[..., :3, 3] = np.where(chain.connected[None, :, None], 0.0, locs)
    basis[..., 3, 3] = 1
    for b in range(count):
        p = chain.parent[b]
        if p < 0:
            mats[:, b] = chain.rest[b] @ basis[:, b]
        else:
            mats[:, b] = mats[:, p] @ (np.linalg.inv(chain.rest[p]) @ chain.rest[b]) @ basis[:, b]
    return mats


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
