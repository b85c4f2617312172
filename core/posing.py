"""Bone rotations that point a chain of bones at joint positions, vectorized over frames.

A bone is described by its rest matrix in armature space (Blender's
``bone.matrix_local``: columns x, y, z and the head; the bone runs along +y),
its parent, the two joints its head and tail should reach, and optionally a
second pair of joints giving a *reference direction* that fixes the twist about
the bone's axis (the pelvic line for the spine, the spine for a girdle...).
The solve composes parents first and returns, per frame and bone, the pose
basis (``pose_bone.matrix_basis``) as a unit quaternion ``(w, x, y, z)`` and a
location.  Pure numpy; Blender's conventions only.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .errors import InputError
from .model import Model

_EPS = 1e-12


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

    def __post_init__(self) -> None:
        count = len(self.names)
        for name in ("parent", "head", "tail", "ref_a", "ref_b", "connected"):
            if np.shape(getattr(self, name)) != (count,):
                raise InputError(f"chain: '{name}' must have one entry per bone ({count})")
        if np.shape(self.rest) != (count, 4, 4) or np.shape(self.rest_ref) != (count, 3):
            raise InputError(f"chain: rest matrices must be ({count}, 4, 4) and references ({count}, 3)")
        for b, p in enumerate(self.parent):
            if not -1 <= p < b:
                raise InputError(f"chain: bone '{self.names[b]}' must come after its parent")


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), _EPS)


def _frames(primary: np.ndarray, secondary: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Orthonormal frames ``(..., 3, 3)`` (columns x, y, z) with y along ``primary`` and x
    toward ``secondary``; and a mask of where ``secondary`` is usable."""
    y = _unit(primary)
    x = secondary - (secondary * y).sum(-1, keepdims=True) * y
    norm = np.linalg.norm(x, axis=-1)
    ok = norm > 1e-6 * np.maximum(np.linalg.norm(secondary, axis=-1), _EPS)
    x = x / np.maximum(norm, _EPS)[..., None]
    z = np.cross(x, y)
    return np.stack([x, y, z], axis=-1), ok


def _swing(frm: np.ndarray, to: np.ndarray) -> np.ndarray:
    """The minimal rotations ``(..., 3, 3)`` taking unit ``frm`` onto unit ``to``."""
    axis = np.cross(frm, to)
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
        n = _unit(np.cross(frm, helper))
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
    q = _unit(q)
    return np.where(q[..., :1] < 0, -q, q)


def continuous(q: np.ndarray, axis: int = 0) -> np.ndarray:
    """Flip quaternion signs along ``axis`` (frames) so consecutive keys have a dot product >= 0."""
    q = np.moveaxis(np.asarray(q, dtype=float), axis, 0)
    if len(q) < 2:
        return np.moveaxis(q.copy(), 0, axis)
    dots = (q[1:] * q[:-1]).sum(-1)
    signs = np.concatenate([np.ones((1,) + dots.shape[1:]), np.cumprod(np.where(dots < 0, -1.0, 1.0), axis=0)])
    return np.moveaxis(q * signs[..., None], 0, axis)


def solve(chain: Chain, targets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pose bases for joint ``targets`` ``(F, J, 3)`` in armature space.

    Returns ``(quaternions (F, B, 4) w-first, locations (F, B, 3))``.  Every
    bone's y axis points exactly from its head target to its tail target; the
    twist follows the reference direction where it is not parallel to the bone,
    else the parent's frame is carried by the minimal swing.  Connected bones
    get zero location; others are moved so their heads reach their targets.
    """
    targets = np.asarray(targets, dtype=float)
    if targets.ndim != 3 or targets.shape[-1] != 3:
        raise InputError(f"targets must be (frames, joints, 3), got shape {targets.shape}")
    if not np.isfinite(targets).all():
        raise InputError("targets contain NaN or infinite coordinates")
    frames, count = targets.shape[0], len(chain.names)
    rest_rot = chain.rest[:, :3, :3]
    posed_rot = np.empty((frames, count, 3, 3))
    posed_pos = np.empty((frames, count, 3))
    quats = np.empty((frames, count, 4))
    locs = np.zeros((frames, count, 3))
    for b in range(count):
        head = targets[:, chain.head[b]]
        direction = targets[:, chain.tail[b]] - head
        if (np.linalg.norm(direction, axis=-1) < _EPS).any():
            f = int(np.flatnonzero(np.linalg.norm(direction, axis=-1) < _EPS)[0])
            raise InputError(f"frame {f}: bone '{chain.names[b]}' has its head and tail targets on one point")
        p = chain.parent[b]
        carried = np.broadcast_to(rest_rot[b], (frames, 3, 3)) if p < 0 else \
            posed_rot[:, p] @ (rest_rot[p].T @ rest_rot[b])
        rotation = _swing(_unit(carried[..., :, 1]), _unit(direction)) @ carried
        if chain.ref_a[b] >= 0:
            rest_frame, rest_ok = _frames(rest_rot[b][:, 1], chain.rest_ref[b])
            if rest_ok:
                ref = targets[:, chain.ref_b[b]] - targets[:, chain.ref_a[b]]
                target_frame, ok = _frames(direction, ref)
                twisted = target_frame @ rest_frame.T @ rest_rot[b]
                rotation = np.where(ok[:, None, None], twisted, rotation)
        posed_rot[:, b], posed_pos[:, b] = rotation, head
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
        quats[:, b] = quaternions(basis_rot)
        if not chain.connected[b]:
            locs[:, b] = basis_pos
    return quats, locs


def pose_matrices(chain: Chain, quats: np.ndarray, locs: np.ndarray) -> np.ndarray:
    """Forward kinematics: armature-space pose matrices ``(F, B, 4, 4)`` of bones posed by
    bases ``quats``/``locs`` (Blender's ``pose_bone.matrix``); the inverse check of :func:`solve`."""
    frames, count = quats.shape[:2]
    w, x, y, z = np.moveaxis(_unit(quats), -1, 0)
    rot = np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], -2)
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
