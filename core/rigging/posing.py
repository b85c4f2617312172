"""Bone rotations that point a chain of bones at joint positions, vectorized over frames.

A :class:`Chain` (:mod:`core.rigging.chain`, re-exported here with its modes and
:func:`model_chain`, :func:`mapped_chain`) lists the bones, each with its rest matrix in
armature space (Blender's ``bone.matrix_local``; the bone runs along +y), its parent, the
two joints its head and tail should reach, and optionally a second pair of joints giving a
*reference direction* that fixes the twist about the bone's axis.
The solve composes parents first and returns, per frame and bone, the pose
basis (``pose_bone.matrix_basis``) as a unit quaternion ``(w, x, y, z)`` and a
location.  Here too: the rotation maths it uses (frames of two directions, minimal swings,
quaternions and fractions of a turn) and the quaternion sign continuity of keys
(:func:`continuous`, :func:`align_signs`).  Pure numpy; Blender's conventions only.
"""

from __future__ import annotations

import numpy as np

from ..vectors import unit
from ..errors import InputError
from . import body as body_parts
from .body import BoneTree, bone_tree  # noqa: F401 - re-exported: the generated rig's bone order
from .chain import Chain, FOLLOW, FRAME, PASSIVE, POINT  # noqa: F401 - re-exported
from .chain import mapped_chain, model_chain  # noqa: F401 - re-exported: a chain's construction

_EPS = 1e-12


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

