"""Plausibility of a pose: the prior used to rank near-end choices and place hidden joints.

A penalty ``>= 0`` per pose (lower is more plausible), from the model's
``prior`` block: hinges that must not bend backwards (knees, elbows), limits on
how far a segment may lean in a torso direction (hip and shoulder extension),
torso twist between the girdles (which also catches left/right swaps), and
optionally closeness to a neighbouring frame's pose.  Vectorized over any
leading axes of ``(..., J, 3)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..vectors import unit
from ..errors import ModelError
from ..model import TORSO_DIRECTIONS, Model

#: Weight of the closeness-to-previous-frame term, per unit of ``1 - cos``.
CONTINUITY_WEIGHT = 2.0
_EPS = 1e-12



@dataclass(frozen=True)
class _Indexed:
    """The prior as index arrays, so every term is a few whole-array operations."""

    up: tuple[int, int]
    left: tuple[tuple[int, int], ...]
    hinge: tuple[np.ndarray, ...]    # parent a, parent b, child a, child b, bend, rest, weight, sin(tol)
    limit: tuple[np.ndarray, ...]    # a, b, toward, max (rad), weight
    twist: tuple[np.ndarray, ...]    # a1, b1, a2, b2, max (rad), weight
    align: tuple[np.ndarray, ...]    # parent a, parent b, child a, child b, weight
    view: float
    view_segments: np.ndarray        # tree segments upright at rest (limbs, the torso axis)


def _direction_index(name: str) -> int:
    return TORSO_DIRECTIONS.index(name)


@lru_cache(maxsize=64)
def _indexed(model: Model) -> _Indexed | None:
    prior = model.prior
    if prior is None:
        return None
    j = model.joint_index

    def ends(name: str) -> tuple[int, int]:
        seg = model.segment(name)
        return j(seg.a), j(seg.b)

    hinges = []
    for h in prior.hinges:
        pa, pb = ends(h.parent)
        ca, cb = ends(h.child)
        shared = {pa, pb} & {ca, cb}
        if not shared:
            raise ModelError(f"model '{model.name}' prior: hinge segments '{h.parent}' and "
                             f"'{h.child}' share no joint")
        joint = shared.pop()
        pa, pb = (pb, pa) if pa == joint else (pa, pb)   # parent runs into the hinge joint
        ca, cb = (ca, cb) if ca == joint else (cb, ca)   # child runs out of it
        hinges.append((pa, pb, ca, cb, _direction_index(h.bend), _direction_index(h.rest), h.weight,
                       np.sin(np.radians(h.tolerance_deg))))
    limits = [ends(l.segment) + (_direction_index(l.toward), np.radians(l.max_deg), l.weight)
              for l in prior.limits]
    twists = [((j(t.lines[0][0]), j(t.lines[0][1]), j(t.lines[1][0]), j(t.lines[1][1])) if t.lines
               else ends(t.first) + ends(t.second)) + (np.radians(t.max_deg), t.weight) for t in prior.twists]

    def columns(rows: list[tuple], count: int, floats: int) -> tuple[np.ndarray, ...]:
        if not rows:
            return tuple(np.zeros(0, dtype=np.intp) for _ in range(count - floats)) + \
                tuple(np.zeros(0) for _ in range(floats))
        cols = list(zip(*rows))
        return tuple(np.array(c, dtype=np.intp) for c in cols[:count - floats]) + \
            tuple(np.array(c, dtype=float) for c in cols[count - floats:])

    aligns = [ends(a.parent) + ends(a.child) + (a.weight,) for a in prior.aligns]
    return _Indexed((j(prior.up[0]), j(prior.up[1])), tuple((j(a), j(b)) for a, b in prior.left),
                    columns(hinges, 8, 2), columns(limits, 5, 2), columns(twists, 6, 2), columns(aligns, 5, 1),
                    prior.view, _upright_segments(model))


def _upright_segments(model: Model) -> np.ndarray:
    """Tree segments that point up or down at rest: the prior's ``rest`` up/down
    segments and the segment along the torso axis, if there is one."""
    prior = model.prior
    assert prior is not None
    upright = {name for name, d in prior.rest.items() if d in ("up", "down")}
    out = [k for k, seg in enumerate(model.tree)
           if seg.name in upright or {seg.a, seg.b} == set(prior.up)]
    return np.array(out, dtype=np.intp)


# Vectors below are component-first, ``(3, ...)``: sums over a length-3 last axis
# are slow in numpy, three whole-array products are fast.
def _dot3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _unit3(a: np.ndarray) -> np.ndarray:
    return a / np.maximum(np.sqrt(_dot3(a, a)), _EPS)


def _frame3(idx: _Indexed, comp: np.ndarray) -> np.ndarray:
    """Torso directions in :data:`TORSO_DIRECTIONS` order, ``(3, ..., 6)``."""
    up = _unit3(comp[..., idx.up[1]] - comp[..., idx.up[0]])
    left = sum(_unit3(comp[..., b] - comp[..., a]) for a, b in idx.left)
    left = _unit3(left - _dot3(left, up) * up)
    forward = _cross3(left, up)
    return np.stack([up, -up, left, -left, forward, -forward], axis=-1)


def torso_frame(model: Model, poses: np.ndarray) -> dict[str, np.ndarray] | None:
    """Unit torso directions ``up/down/left/right/forward/backward`` per pose, or None."""
    idx = _indexed(model)
    if idx is None:
        return None
    stack = np.moveaxis(_frame3(idx, np.moveaxis(poses, -1, 0)), 0, -1)
    return {name: stack[..., k, :] for k, name in enumerate(TORSO_DIRECTIONS)}


def _carry(vector: np.ndarray, rest: np.ndarray, target: np.ndarray, fallback_axis: np.ndarray) -> np.ndarray:
    """Apply the minimal rotation taking unit ``rest`` onto unit ``target`` to ``vector`` (all ``(3, ...)``)."""
    axis = _cross3(rest, target)
    c = _dot3(rest, target)
    rotated = vector * c + _cross3(axis, vector) + axis * (_dot3(axis, vector) / np.maximum(1 + c, _EPS))
    # Opposite directions: half turn about an axis perpendicular to rest.
    k = _unit3(fallback_axis - _dot3(fallback_axis, rest) * rest)
    flipped = 2 * _dot3(k, vector) * k - vector
    return np.where(c < -1 + 1e-6, flipped, rotated)


def _select(idx: _Indexed, which: np.ndarray) -> _Indexed:
    """The prior restricted to the terms ``which`` (a mask over hinges, limits, twists, aligns, view)."""
    counts = [len(idx.hinge[0]), len(idx.limit[0]), len(idx.twist[0]), len(idx.align[0]),
              len(idx.view_segments) if idx.view else 0]
    edges = np.cumsum([0] + counts)
    masks = [which[edges[i]:edges[i + 1]] for i in range(5)]
    return _Indexed(idx.up, idx.left, tuple(c[masks[0]] for c in idx.hinge), tuple(c[masks[1]] for c in idx.limit),
                    tuple(c[masks[2]] for c in idx.twist), tuple(c[masks[3]] for c in idx.align),
                    idx.view if masks[4].any() else 0.0,
                    idx.view_segments[masks[4]] if idx.view else idx.view_segments)


def term_values(model: Model, poses: np.ndarray | None, previous: np.ndarray | None = None,
                which: np.ndarray | None = None, components: np.ndarray | None = None) -> np.ndarray:
    """Every prior term of every pose, ``(..., T)``: hinges, limits, twists, aligns, the view
    term, then (with ``previous``) one continuity term per tree segment.  :func:`penalty` is their sum.

    ``which`` (booleans over the terms without continuity, in that order)
    evaluates only those terms, in the same order.  ``components`` may give the
    poses component-first, ``(3, ..., J)`` (then ``poses`` is only needed with ``previous``).
    """
    parts: list[np.ndarray] = []
    idx = _indexed(model)
    if idx is not None and which is not None:
        idx = _select(idx, np.asarray(which, dtype=bool))
    if components is None:
        assert poses is not None
        components = np.ascontiguousarray(np.moveaxis(poses, -1, 0))
    if idx is not None:
        comp = components
        frame = _frame3(idx, comp)
        pa, pb, ca, cb, bend, rest, weight, tolerance = idx.hinge
        if len(pa):
            u = _unit3(comp[..., pb] - comp[..., pa])
            w = _unit3(comp[..., cb] - comp[..., ca])
            left = np.broadcast_to(frame[..., 2:3], u.shape)
            hint = _carry(frame[..., bend], frame[..., rest], u, left)
            perp = w - _dot3(w, u) * u
            parts.append(weight * np.maximum(0.0, -_dot3(perp, hint) - tolerance))
        a, b, toward, max_rad, weight = idx.limit
        if len(a):
            d = _unit3(comp[..., b] - comp[..., a])
            lean = np.arcsin(np.clip(_dot3(d, frame[..., toward]), -1, 1))
            parts.append(weight * np.maximum(0.0, lean - max_rad))
        a1, b1, a2, b2, max_rad, weight = idx.twist
        if len(a1):
            up = frame[..., 0:1]
            lines = []
            for a, b in ((a1, b1), (a2, b2)):
                d = comp[..., b] - comp[..., a]
                lines.append(_unit3(d - _dot3(d, up) * up))
            angle = np.arccos(np.clip(_dot3(lines[0], lines[1]), -1, 1))
            parts.append(weight * np.maximum(0.0, angle - max_rad))
        pa, pb, ca, cb, weight = idx.align
        if len(pa):
            u = _unit3(comp[..., pb] - comp[..., pa])
            w = _unit3(comp[..., cb] - comp[..., ca])
            parts.append(weight * (1 - _dot3(u, w)) / 2)
        if idx.view and len(idx.view_segments):
            # Photos are taken from above the pelvis: an upright segment's lower end tends to be
            # the farther one (for a level segment seen from above it is the nearer one, so
            # girdles are left out).
            k = idx.view_segments
            d = comp[..., model.seg_b[k]] - comp[..., model.seg_a[k]]
            parts.append(idx.view * np.maximum(0.0, -d[1] * d[2]) / model.lengths[k] ** 2)
    if previous is not None:
        parts.append(continuity_terms(model, np.moveaxis(components, 0, -1) if poses is None else poses, previous))
    if not parts:
        return np.zeros(components.shape[1:-1] + (0,))
    return np.concatenate(parts, axis=-1)


def penalty(model: Model, poses: np.ndarray, previous: np.ndarray | None = None) -> np.ndarray:
    """Implausibility of each pose ``(..., J, 3)`` -> ``(...)``; 0 when nothing is violated."""
    return term_values(model, poses, previous).sum(-1)


@lru_cache(maxsize=128)
def frame_dependencies(model: Model) -> np.ndarray:
    """Tree segments whose near end can change the torso frame (empty without a prior)."""
    idx = _indexed(model)
    if idx is None:
        return np.zeros(0, dtype=np.intp)
    depth = model.depth_matrix
    out: set[int] = set()
    for a, b in (idx.up,) + idx.left:
        out |= set(np.flatnonzero(np.abs(depth[b] - depth[a]) > 1e-12).tolist())
    return np.array(sorted(out), dtype=np.intp)


@lru_cache(maxsize=128)
def term_dependencies(model: Model, with_previous: bool = False) -> tuple[np.ndarray, ...]:
    """For each term of :func:`term_values`, the tree segments whose near end can change it.

    Terms only use differences of joints; the depth difference of two joints
    depends on the segments between them (non-zero columns of the depth matrix).
    """
    idx = _indexed(model)
    depth = model.depth_matrix

    def between(*pairs: tuple[int, int]) -> set[int]:
        out: set[int] = set()
        for a, b in pairs:
            out |= set(np.flatnonzero(np.abs(depth[b] - depth[a]) > 1e-12).tolist())
        return out

    deps: list[set[int]] = []
    if idx is not None:
        frame = set(frame_dependencies(model).tolist())
        pa, pb, ca, cb = idx.hinge[:4]
        deps += [frame | between((pa[h], pb[h]), (ca[h], cb[h])) for h in range(len(pa))]
        a, b = idx.limit[:2]
        deps += [frame | between((a[k], b[k])) for k in range(len(a))]
        a1, b1, a2, b2 = idx.twist[:4]
        up = between(idx.up)
        deps += [up | between((a1[k], b1[k]), (a2[k], b2[k])) for k in range(len(a1))]
        pa, pb, ca, cb = idx.align[:4]
        deps += [between((pa[k], pb[k]), (ca[k], cb[k])) for k in range(len(pa))]
        if idx.view:
            deps += [{int(k)} for k in idx.view_segments]
    if with_previous:
        deps += [{k} for k in range(len(model.tree))]
    return tuple(np.array(sorted(d), dtype=np.intp) for d in deps)


def continuity_terms(model: Model, poses: np.ndarray, previous: np.ndarray) -> np.ndarray:
    """Per tree segment: ``CONTINUITY_WEIGHT x (1 - cos)`` to ``previous``'s direction / S."""
    a, b = model.seg_a, model.seg_b
    d = unit(poses[..., b, :] - poses[..., a, :])
    p = unit(previous[..., b, :] - previous[..., a, :])
    return CONTINUITY_WEIGHT * (1 - (d * p).sum(-1)) / len(a)


def continuity(model: Model, poses: np.ndarray, previous: np.ndarray) -> np.ndarray:
    """``CONTINUITY_WEIGHT x`` mean ``(1 - cos)`` between segment directions and ``previous``'s."""
    return continuity_terms(model, poses, previous).sum(-1)
