"""One-dimensional minimisation in numpy (Blender ships no scipy).

:func:`minima` scans a grid, brackets every local minimum and refines all
brackets at once by golden-section search.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

_INV_PHI = (math.sqrt(5) - 1) / 2

Function = Callable[[np.ndarray], np.ndarray]


def golden(fn: Function, lo: np.ndarray, hi: np.ndarray, iterations: int = 80,
           rtol: float = 1e-15) -> tuple[np.ndarray, np.ndarray]:
    """Minimise ``fn`` on every bracket ``[lo[i], hi[i]]`` together: ``(x (B,), f(x) (B,))``."""
    lo, hi = np.asarray(lo, dtype=float).copy(), np.asarray(hi, dtype=float).copy()
    x1 = hi - _INV_PHI * (hi - lo)
    x2 = lo + _INV_PHI * (hi - lo)
    f1, f2 = fn(x1), fn(x2)
    for _ in range(iterations):
        if np.all(hi - lo <= rtol * np.abs(hi)):
            break
        left = f1 < f2  # the minimum lies in [lo, x2]
        hi, lo = np.where(left, x2, hi), np.where(left, lo, x1)
        x1, x2 = (np.where(left, hi - _INV_PHI * (hi - lo), x2),
                  np.where(left, x1, lo + _INV_PHI * (hi - lo)))
        fp = fn(np.where(left, x1, x2))
        f1, f2 = np.where(left, fp, f2), np.where(left, f1, fp)
    first = f1 <= f2
    return np.where(first, x1, x2), np.where(first, f1, f2)


def minima(fn: Function, grid: np.ndarray, iterations: int = 80,
           rtol: float = 1e-15) -> list[tuple[float, float]]:
    """Every local minimum of ``fn`` seen on the sorted ``grid``, refined: ``[(x, f(x))]`` best first.

    Minima closer than 1e-9 (relative) are merged.
    """
    values = fn(grid)
    padded = np.concatenate([[np.inf], values, [np.inf]])
    centre = padded[1:-1]
    is_min = ((centre <= padded[:-2]) & (centre < padded[2:])) | \
             ((centre < padded[:-2]) & (centre <= padded[2:]))
    idx = np.flatnonzero(is_min & np.isfinite(centre))
    if len(idx) == 0:
        return []
    lo = grid[np.maximum(idx - 1, 0)]
    hi = grid[np.minimum(idx + 1, len(grid) - 1)]
    xs, fs = golden(fn, lo, hi, iterations, rtol)
    found: list[tuple[float, float]] = []
    for k in np.argsort(fs, kind="stable"):
        x = float(xs[k])
        if all(abs(x - other) > 1e-9 * abs(x) for other, _ in found):
            found.append((x, float(fs[k])))
    return found
