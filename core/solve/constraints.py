"""Constraints that pin ``s`` (§2.1): objectives in ``s`` and a 1-D search.

Each constraint maps a batch of poses ``(K, J, 3)`` at scales ``(K,)`` to a
non-negative residual that is zero when it holds.  Residuals are unitless so
they can be summed: distances are divided by the mean segment length, and
coplanarity (colinearity) is the joints' squared spread off their best plane
(line) over their spread along the next principal axis, since plain residuals
also shrink toward zero as ``s`` grows and the figure collapses onto the view
axis.
:func:`search` scans ``[s_min, s_max]``, brackets every local minimum and
refines it by golden-section search, vectorized over brackets.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np

from ..errors import ConstraintError, InputError
from ..jsonio import finite_number
from .family import scale_range
from ..model import Model
from .search1d import minima
from .solver import s_min as frame_s_min, squared_extents

KINDS = ("closure", "coplanar", "perpendicular", "colinear", "angle", "height")


@dataclass(frozen=True)
class Constraint:
    """One constraint.

    * ``closure``: ``joints`` ``[a, b]`` are ``value`` apart (0: they coincide).
    * ``coplanar`` / ``colinear``: ``joints`` (>= 4 / >= 3) lie on a plane / line.
    * ``perpendicular``: ``segments`` ``[s1, s2]`` are at right angles.
    * ``angle``: ``segments`` ``[s1, s2]`` make ``value`` degrees.
    * ``height``: the figure is ``value`` pixels tall (needs the model's height).
    """

    kind: str
    joints: tuple[str, ...] = ()
    segments: tuple[str, ...] = ()
    value: float = 0.0
    weight: float = 1.0

    def describe(self) -> str:
        names = ", ".join(self.joints or self.segments)
        extra = f" = {self.value:g}" if self.kind in ("closure", "angle", "height") and self.value else ""
        return f"{self.kind}({names}){extra}"

    @classmethod
    def from_dict(cls, data: Any, where: str = "constraint") -> "Constraint":
        if not isinstance(data, Mapping) or data.get("kind") not in KINDS:
            raise ConstraintError(f"{where}: needs 'kind', one of {', '.join(KINDS)}; got {data!r}")
        value = finite_number(data.get("value", 0.0), f"{where}: 'value'", ConstraintError)
        weight = finite_number(data.get("weight", 1.0), f"{where}: 'weight'", ConstraintError)
        names = {}
        for key in ("joints", "segments"):
            raw = data.get(key, [])
            if not isinstance(raw, list) or not all(isinstance(n, str) for n in raw):
                raise ConstraintError(f"{where}: '{key}' must be a list of names, got {raw!r}"[:200])
            names[key] = tuple(raw)
        return cls(data["kind"], names["joints"], names["segments"], value, weight)

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"kind": self.kind}
        if self.joints:
            out["joints"] = list(self.joints)
        if self.segments:
            out["segments"] = list(self.segments)
        if self.value:
            out["value"] = self.value
        if self.weight != 1.0:
            out["weight"] = self.weight
        return out


def closing_constraints(model: Model) -> list[Constraint]:
    """A closure constraint for each of the model's closing segments."""
    return [Constraint("closure", (s.a, s.b), value=s.length) for s in model.closing]


@dataclass(frozen=True)
class _Compiled:
    kind: str
    joints: np.ndarray
    segments: tuple[tuple[int, int], ...]
    value: float
    weight: float


def _compile(model: Model, c: Constraint) -> _Compiled:
    where = f"constraint {c.describe()}"
    if c.kind not in KINDS:
        raise ConstraintError(f"{where}: unknown kind '{c.kind}' (use one of {', '.join(KINDS)})")
    need_joints = {"closure": 2, "coplanar": 4, "colinear": 3}.get(c.kind)
    if need_joints is not None:
        if len(c.joints) < need_joints or (c.kind == "closure" and len(c.joints) != 2):
            raise ConstraintError(f"{where}: needs {'exactly' if c.kind == 'closure' else 'at least'} "
                                  f"{need_joints} joints")
        if len(set(c.joints)) != len(c.joints):
            raise ConstraintError(f"{where}: a joint is listed twice")
    if c.kind in ("perpendicular", "angle") and len(c.segments) != 2:
        raise ConstraintError(f"{where}: needs exactly two segments")
    for name in c.joints:
        if name not in model.joints:
            raise ConstraintError(f"{where}: model '{model.name}' has no joint '{name}'")
    segments = []
    for name in c.segments:
        if name not in [s.name for s in model.segments]:
            raise ConstraintError(f"{where}: model '{model.name}' has no segment '{name}'")
        seg = model.segment(name)
        segments.append((model.joint_index(seg.a), model.joint_index(seg.b)))
    if c.kind == "closure" and c.value < 0:
        raise ConstraintError(f"{where}: a distance cannot be negative")
    if c.kind == "height":
        if model.height is None:
            raise ConstraintError(f"{where}: model '{model.name}' has no 'height'")
        if not c.value >= 1e-3:
            raise ConstraintError(f"{where}: the height in pixels must be positive (at least 0.001 px)")
    if not math.isfinite(c.weight) or c.weight < 0:
        raise ConstraintError(f"{where}: weight must be a non-negative number")
    return _Compiled(c.kind, np.array([model.joint_index(j) for j in c.joints], dtype=np.intp),
                     tuple(segments), c.value, c.weight)


def _cos(poses: np.ndarray, segments: tuple[tuple[int, int], ...]) -> np.ndarray:
    (a1, b1), (a2, b2) = segments
    d1 = poses[..., b1, :] - poses[..., a1, :]
    d2 = poses[..., b2, :] - poses[..., a2, :]
    norms = np.linalg.norm(d1, axis=-1) * np.linalg.norm(d2, axis=-1)
    return (d1 * d2).sum(-1) / np.maximum(norms, 1e-300)


def _principal(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    centred = points - points.mean(-2, keepdims=True)
    _, vectors = np.linalg.eigh(np.einsum("...ni,...nj->...ij", centred, centred))
    return centred, vectors  # eigenvalues ascending: vectors[..., :, 0] is the plane normal


def residual(model: Model, c: _Compiled, poses: np.ndarray, s: np.ndarray) -> np.ndarray:
    unit2 = float(np.mean(model.lengths)) ** 2
    if c.kind == "closure":
        a, b = c.joints
        gap = np.linalg.norm(poses[..., b, :] - poses[..., a, :], axis=-1)
        value = ((gap - c.value) ** 2 if c.value > 0 else gap ** 2) / unit2
    elif c.kind in ("coplanar", "colinear"):
        # Spread of the joints along each principal axis (smallest first).  Scale-free ratios:
        # plain residuals also vanish as s grows, when the figure collapses onto the view axis.
        centred, vectors = _principal(poses[..., c.joints, :])
        spread = (np.einsum("...ni,...ik->...nk", centred, vectors) ** 2).sum(-2)
        if c.kind == "coplanar":
            value = spread[..., 0] / np.maximum(spread[..., 1], 1e-300)
        else:
            value = (spread[..., 0] + spread[..., 1]) / np.maximum(spread[..., 2], 1e-300)
    elif c.kind == "perpendicular":
        value = _cos(poses, c.segments) ** 2
    elif c.kind == "angle":
        value = (_cos(poses, c.segments) - math.cos(math.radians(c.value))) ** 2
    else:  # height
        assert model.height is not None
        value = (s * model.height / c.value - 1.0) ** 2
    return c.weight * value


@dataclass(frozen=True)
class Minimum:
    """A local minimum of the combined objective: scale ``s`` and its ``residual``."""

    s: float
    residual: float


def objective(model: Model, plane: np.ndarray, near: np.ndarray,
              constraints: Sequence[Constraint]) -> "Objective":
    """The summed residual of ``constraints`` as a function of ``s`` for one frame."""
    if not constraints:
        raise ConstraintError("no constraints given to pin s")
    near = np.asarray(near)
    if near.dtype != bool or near.shape != (len(model.tree),):
        raise InputError(f"near ends must be {len(model.tree)} booleans (one per tree segment of "
                              f"'{model.name}'), got shape {near.shape}")
    return Objective(model, plane, near, [_compile(model, c) for c in constraints])


class Objective:
    """Callable ``s (K,) -> residual (K,)`` for one frame's image plane and near ends."""

    def __init__(self, model: Model, plane: np.ndarray, near: np.ndarray, compiled: list[_Compiled]):
        self.model, self.plane, self.near, self.compiled = model, plane, near, compiled
        self.s_min = float(frame_s_min(model, plane[None])[0][0])
        self._d2 = squared_extents(model, plane[None])[0]
        self._sign = np.where(near, 1.0, -1.0)
        self._l2 = model.lengths ** 2

    def __call__(self, s: np.ndarray) -> np.ndarray:
        s = np.maximum(np.asarray(s, dtype=float), self.s_min)
        magnitude = np.sqrt(np.maximum(self._l2 - self._d2 / (s[:, None] ** 2), 0.0))
        poses = np.empty((len(s), len(self.model.joints), 3))
        poses[..., :2] = self.plane / s[:, None, None]
        poses[..., 2] = (self._sign * magnitude) @ self.model.depth_matrix.T
        return sum(residual(self.model, c, poses, s) for c in self.compiled)


def search(model: Model, plane: np.ndarray, near: np.ndarray, constraints: Sequence[Constraint],
           s_max: float | None = None, samples: int = 1024, iterations: int = 80) -> list[Minimum]:
    """Every local minimum of the constraints' residual over ``[s_min, s_max]``, best first.

    One frame: ``plane`` ``(J, 2)`` from :func:`core.solver.image_plane`,
    ``near`` ``(S,)``.  A scan of ``samples`` geometrically spaced scales (0.1 %
    apart by default over ``[s_min, 3 s_min]``) brackets the minima, so two
    minima closer than about two steps can merge into one;
    golden-section search refines all brackets together (:mod:`core.search1d`).
    """
    f = objective(model, plane, near, constraints)
    grid = scale_range(f.s_min, s_max, samples, geometric=True)
    return [Minimum(s, r) for s, r in minima(f, grid, iterations, rtol=1e-10)]
