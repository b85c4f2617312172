"""Left/right label swaps in a keypoint series: found by 2D continuity, fixed or flagged.

Detectors often exchange the labels of a left and a right point (both knees,
the ankles, a whole side), typically when the person turns away or the legs
cross.  The learned near-end prior reads labelled left and right, so a swap
mirrors the body it sees.  Here every pair of joints named ``left_X`` /
``right_X`` is followed through the series: at each frame the pair keeps its
labels or exchanges them, whichever lands nearer where the pair should be:
its positions in the previous (already corrected) frame moved on at their last
velocity, so limbs crossing in the image are not taken for a swap.  An
exchange is taken only when it is
clearly better (its distance under :data:`MARGIN` of the kept labels') and the
two points are not on top of each other.  A swap present from the very first
frame cannot be seen this way and stays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import Model

#: An exchange must bring the pair this much nearer where it should be (a ratio of distances).
MARGIN = 0.5
#: ... and the two points must be at least this far apart, as a fraction of the figure's image size.
MIN_APART = 0.03


@dataclass(frozen=True)
class Swap:
    """Frame index ``f`` (into the series) had the labels of these joint pairs exchanged."""

    f: int
    pairs: tuple[str, ...]     # the pairs' shared names, e.g. ("knee", "ankle")


def pairs_of(model: Model) -> list[tuple[int, int, str]]:
    """``(left index, right index, name)`` of the observed joints named ``left_X`` / ``right_X``."""
    index = {name: j for j, name in enumerate(model.observed)}
    out = []
    for name, j in index.items():
        if name.startswith("left_") and "right_" + name[5:] in index:
            out.append((j, index["right_" + name[5:]], name[5:]))
    return out


def fix_swaps(model: Model, pixels: np.ndarray) -> tuple[np.ndarray, list[Swap]]:
    """Which observed joint each label should read in every frame, ``(F, n)`` indices (the
    identity where nothing was swapped), and the swaps found, for ``pixels`` ``(F, n, 2)`` (NaN:
    missing).  ``np.take_along_axis(pixels, order[..., None], 1)`` gives the corrected pixels."""
    pairs = pairs_of(model)
    out = np.array(pixels, dtype=float, copy=True)
    order = np.tile(np.arange(out.shape[1]), (len(out), 1))
    if not pairs or len(out) < 2:
        return order, []
    seen = ~np.isnan(out[..., 0])
    high = np.where(seen[..., None], out, -np.inf).max(1)
    low = np.where(seen[..., None], out, np.inf).min(1)
    with np.errstate(invalid="ignore"):
        span = (high - low).max(-1)                              # the figure's image size per frame
    span = np.where(np.isfinite(span) & (span > 0), span, 1.0)
    left = np.array([p[0] for p in pairs])
    right = np.array([p[1] for p in pairs])
    # Every frame at once as if nothing were swapped; the exact frame-by-frame pass (each
    # decision moves the state on) starts at the first frame that test flags, if any.
    last_seen, velocity_after = _unswapped_state(out, seen)
    flips = _decide(out[1:, left], out[1:, right], (last_seen + velocity_after)[:-1], left, right, span[1:])
    candidates = np.flatnonzero(flips.any(-1)) + 1
    swaps: list[Swap] = []
    if not len(candidates):
        return order, swaps
    first = int(candidates[0])
    last = last_seen[first - 1].copy()        # each joint's last seen (corrected) position ...
    velocity = velocity_after[first - 1].copy()   # ... and its motion per frame since the one before
    for f in range(first, len(out)):
        a, b = out[f, left], out[f, right]                       # (P, 2) each
        flip = _decide(a[None], b[None], (last + velocity)[None], left, right, span[f:f + 1])[0]
        if flip.any():
            out[f, left[flip]], out[f, right[flip]] = b[flip], a[flip]
            order[f, left[flip]], order[f, right[flip]] = right[flip], left[flip]
            swaps.append(Swap(f, tuple(pairs[k][2] for k in np.flatnonzero(flip))))
        now = ~np.isnan(out[f, :, 0])
        moved = out[f, now] - last[now]
        velocity[now] = np.where(np.isfinite(moved), moved, 0.0)
        velocity[~now] = 0.0
        last[now] = out[f, now]
    return order, swaps


def _unswapped_state(out: np.ndarray, seen: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per frame ``f``: each joint's last seen position up to ``f`` and its motion since the seen
    position before (0 when not seen at ``f``), both ``(F, n, 2)``, as :func:`fix_swaps`'s pass keeps
    them when no label is exchanged (NaN for a joint not seen yet)."""
    frames, joints = seen.shape
    upto = np.maximum.accumulate(np.where(seen, np.arange(frames)[:, None], -1), axis=0)
    last = out[np.maximum(upto, 0), np.arange(joints)]
    last[upto < 0] = np.nan
    velocity = np.zeros_like(last)
    with np.errstate(invalid="ignore"):
        moved = out[1:] - last[:-1]
    velocity[1:] = np.where(seen[1:, :, None] & np.isfinite(moved), moved, 0.0)
    return last, velocity


def _decide(a: np.ndarray, b: np.ndarray, guess: np.ndarray, left: np.ndarray, right: np.ndarray,
            span: np.ndarray) -> np.ndarray:
    """``(F, P)`` True where a pair's labels should be exchanged: ``a``, ``b`` ``(F, P, 2)`` its left and
    right points, ``guess`` ``(F, n, 2)`` where every joint should be, ``span`` ``(F,)`` figure sizes."""
    pa, pb = guess[:, left], guess[:, right]
    keep = _dist(a, pa) + _dist(b, pb)
    cross = _dist(a, pb) + _dist(b, pa)
    usable = np.isfinite(keep) & np.isfinite(cross)
    apart = np.linalg.norm(a - b, axis=-1) > MIN_APART * span[:, None]
    with np.errstate(invalid="ignore"):
        return usable & apart & (cross < MARGIN * keep)


def _dist(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    return np.linalg.norm(p - q, axis=-1)
