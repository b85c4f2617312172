"""Temporal smoothing of joint trajectories (Gaussian, within runs of neighbouring frames)."""

from __future__ import annotations

import numpy as np

from ..errors import InputError


def runs(frames: np.ndarray, max_gap: float | None = None) -> list[slice]:
    """Slices of consecutive frames whose gaps are at most ``max_gap`` (default: twice the median gap)."""
    frames = np.asarray(frames)
    if len(frames) < 2:
        return [slice(0, len(frames))]
    gaps = np.diff(frames)
    limit = 2 * float(np.median(gaps)) if max_gap is None else max_gap
    cuts = np.flatnonzero(gaps > limit) + 1
    edges = [0, *cuts.tolist(), len(frames)]
    return [slice(a, b) for a, b in zip(edges[:-1], edges[1:])]


def gaussian(points: np.ndarray, frames: np.ndarray, sigma: float) -> np.ndarray:
    """``points`` ``(F, ...)`` smoothed over frames by a Gaussian of ``sigma`` frames.

    Each run of neighbouring frames (:func:`runs`) is smoothed on its own, with
    the kernel renormalised at the ends, so a gap never blends two takes.
    ``sigma = 0`` returns a copy.
    """
    if isinstance(sigma, bool) or not isinstance(sigma, (int, float)) or not np.isfinite(sigma) or sigma < 0:
        raise InputError(f"smoothing strength must be a number of frames >= 0, got {sigma!r}")
    points = np.asarray(points, dtype=float)
    out = points.copy()
    if sigma == 0:
        return out
    frames = np.asarray(frames, dtype=float)
    radius = max(1, int(np.ceil(3 * sigma)))
    kernel = np.exp(-0.5 * (np.arange(-radius, radius + 1) / sigma) ** 2)
    for run in runs(np.asarray(frames, dtype=float)):
        block = points[run].reshape(run.stop - run.start, -1)
        count = len(block)
        if count < 2:
            continue
        total = np.zeros_like(block)
        weight = np.zeros((count, 1))
        for offset, w in zip(range(-radius, radius + 1), kernel):
            lo, hi = max(0, -offset), min(count, count - offset)
            if lo >= hi:
                continue
            total[lo:hi] += w * block[lo + offset:hi + offset]
            weight[lo:hi] += w
        out[run] = (total / weight).reshape(points[run].shape)
    return out
