"""A subject's proportions from a whole photo series (same person in every frame).

A segment's image is never longer than ``s`` times its length, and over a long series nearly every
segment is seen nearly parallel to the image at some point.  Each frame's scale is estimated from
the lengths (its ``s_min``; with :data:`WINDOW` > 1 the moving maximum over that many frames), and
each segment's length is a high percentile (:data:`PERCENTILE`) of its image length over its
frame's scale, so a subject may walk toward the camera; the two steps repeat :data:`ROUNDS` times
from the model's own lengths.  :data:`PERCENTILE` and :data:`WINDOW` were chosen on the training
corpus (``python3 -m bench tune-proportions``), not on the subject the phone benchmark reports.  Left and right segments are averaged (people are
nearly symmetric, and a side that faces away half the time is estimated as well as the other).

Only segments that set the scale (:attr:`Segment.scale`: limbs, girdles, spine) are estimated; a
segment is *weak* (the preset is kept) when it is seen in fewer than :data:`MIN_FRAMES` frames or its
estimate is outside :data:`PLAUSIBLE` times the preset's (a girdle seen edge-on in every frame, a
detector that confuses joints).  The estimates are scaled so that the estimated segments keep the
preset's total.  Pure numpy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..model import Model
from ..solve import solver

PERCENTILE = 95.0
WINDOW = 1
ROUNDS = 4
MIN_FRAMES = 20
PLAUSIBLE = (0.75, 1.33)


@dataclass(frozen=True)
class Estimate:
    """Lengths estimated from a series: ``lengths`` ``{segment: relative length}`` for the strong
    segments (in the model's units), ``weak`` ``{segment: why}`` for those kept at the preset."""

    lengths: dict[str, float]
    weak: dict[str, str]
    frames: int

    def model(self, model: Model) -> Model:
        """``model`` with the strong segments' lengths replaced."""
        return model.with_lengths(self.lengths)


def _mirror(model: Model) -> list[tuple[int, int]]:
    names = [seg.name for seg in model.tree]
    pairs = []
    for k, name in enumerate(names):
        for left, right in (("left_", "right_"), ("left", "right")):
            if name.startswith(left) and right + name[len(left):] in names:
                pairs.append((k, names.index(right + name[len(left):])))
                break
    return pairs


def estimate_series(model: Model, pixels: np.ndarray, aspect: float = 1.0) -> Estimate:
    """The subject's relative lengths from keypoints ``(F, n_observed, 2)`` (NaN: missing)."""
    pixels = np.asarray(pixels, dtype=float)
    if pixels.ndim != 3 or pixels.shape[1:] != (len(model.observed), 2):
        raise InputError(f"keypoints must be (frames, {len(model.observed)}, 2), got shape {pixels.shape}")
    plane = solver.image_plane(model, pixels, aspect)
    extent = np.sqrt(solver.squared_extents(model, plane))          # (F, S), NaN where a joint is missing
    preset = model.lengths
    scale_mask = np.asarray(model.scale_mask, bool)
    seen = np.isfinite(extent) & (extent > 0)
    counts = seen.sum(0)
    weak: dict[str, str] = {}
    for k, seg in enumerate(model.tree):
        if scale_mask[k] and counts[k] < MIN_FRAMES:
            weak[seg.name] = f"seen in {int(counts[k])} frame(s), fewer than {MIN_FRAMES}"
    use = scale_mask & (counts >= MIN_FRAMES)
    if not use.any():
        raise InputError(f"no segment is seen in {MIN_FRAMES} frames: proportions cannot be estimated")
    rows = seen[:, use].any(-1)
    d = np.where(seen, extent, np.nan)[rows]
    lengths = preset.astype(float).copy()
    pairs = _mirror(model)
    half = min(WINDOW, 2 * len(d) + 1) // 2
    for _ in range(ROUNDS):
        ratio = np.where(use, d / lengths, np.nan)
        frame_s = np.nanmax(np.where(np.isfinite(ratio), ratio, -np.inf), axis=1)
        frame_s = np.where(np.isfinite(frame_s) & (frame_s > 0), frame_s, np.nan)
        padded = np.pad(np.nan_to_num(frame_s, nan=0.0), half, mode="edge")
        envelope = np.lib.stride_tricks.sliding_window_view(padded, 2 * half + 1).max(-1)
        envelope = np.where(envelope > 0, envelope, np.nan)
        over = d / envelope[:, None]
        for k in np.flatnonzero(use):
            column = over[:, k][np.isfinite(over[:, k])]
            if len(column):
                lengths[k] = float(np.percentile(column, PERCENTILE))
        for a, b in pairs:
            if use[a] and use[b]:
                lengths[a] = lengths[b] = 0.5 * (lengths[a] + lengths[b])
        lengths[use] *= preset[use].sum() / lengths[use].sum()
    out: dict[str, float] = {}
    for k in np.flatnonzero(use):
        seg = model.tree[k]
        ratio = lengths[k] / preset[k]
        if not PLAUSIBLE[0] <= ratio <= PLAUSIBLE[1]:
            weak[seg.name] = f"estimated {ratio:.2f} x the preset, outside {PLAUSIBLE[0]:g}-{PLAUSIBLE[1]:g}"
        else:
            out[seg.name] = float(lengths[k])
    if out:  # the kept estimates keep their preset total
        total = sum(model.segment(name).length for name in out) / sum(out.values())
        out = {name: value * total for name, value in out.items()}
    return Estimate(out, weak, int(rows.sum()))


def estimate(model: Model, pixels: np.ndarray, aspect: float = 1.0) -> dict[str, float]:
    """The strong segments' lengths of :func:`estimate_series` (what the sidebar shows)."""
    return estimate_series(model, pixels, aspect).lengths
