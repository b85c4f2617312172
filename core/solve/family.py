"""The whole solution family (§2): every ``s`` in ``[s_min, s_max]`` times every near-end choice."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..model import Model
from ..rank.ranking import combination_poses, combinations
from .solver import s_min as frame_s_min

#: Default upper end of the family, as a multiple of ``s_min``.
DEFAULT_S_MAX_FACTOR = 3.0


@dataclass(frozen=True)
class Family:
    """``poses[i, c]`` is the pose at ``s[i]`` with near ends ``near[c]``: ``(K, C, J, 3)``."""

    s: np.ndarray
    near: np.ndarray
    poses: np.ndarray
    s_min: float


def scale_range(low: float, s_max: float | None, count: int, geometric: bool = False) -> np.ndarray:
    """``count`` scales from ``low`` to ``s_max`` (default ``3 x low``), inclusive.

    ``geometric`` spaces them by a constant ratio, denser near ``s_min`` where
    the depths change fastest.
    """
    high = DEFAULT_S_MAX_FACTOR * low if s_max is None else float(s_max)
    if not np.isfinite(high) or high < low:
        raise InputError(f"s_max = {high:g} is below s_min = {low:g}")
    if count < 1:
        raise InputError(f"need at least one sample of s, got {count}")
    if count == 1:
        return np.array([low])
    return np.geomspace(low, high, count) if geometric and low > 0 else np.linspace(low, high, count)


def family(model: Model, plane: np.ndarray, samples: int = 16, s_max: float | None = None,
           near: np.ndarray | None = None) -> Family:
    """Sample the family of one fully observed frame (image plane ``(J, 2)``).

    ``near`` restricts the near-end rows (default: all ``2^S``).
    """
    low = float(frame_s_min(model, plane[None])[0][0])
    s = scale_range(low, s_max, samples)
    rows = combinations(len(model.tree)) if near is None else np.atleast_2d(np.asarray(near, bool))
    planes = np.broadcast_to(plane, (len(s),) + plane.shape)
    return Family(s, rows, combination_poses(model, planes, s, rows), low)
