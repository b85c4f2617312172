"""A subject's proportions from a whole photo series (same person in every frame).

Under scaled orthography a segment's image is never longer than ``s`` times its
length, and over a long series nearly every segment is seen nearly parallel to
the image at some point.  With the camera at a steady distance (one ``s``), a
high percentile of each segment's image length over all frames estimates its
length up to the common scale; a percentile rather than the maximum keeps
detector noise and mismatched keypoints out.  Pure numpy.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..model import Model


def estimate(model: Model, pixels: np.ndarray, percentile: float = 95.0, aspect: float = 1.0) -> dict[str, float]:
    """Relative lengths of ``model``'s tree segments from keypoints ``(F, n_observed, 2)`` (NaN:
    missing), scaled so that they sum to the model's own; segments never seen are left out."""
    pixels = np.asarray(pixels, dtype=float)
    if pixels.ndim != 3 or pixels.shape[1:] != (len(model.observed), 2):
        raise InputError(f"keypoints must be (frames, {len(model.observed)}, 2), got shape {pixels.shape}")
    points = pixels * np.array([aspect, 1.0])
    where = {name: points[:, i] for i, name in enumerate(model.observed)}
    pending = dict(model.midpoints)
    while pending:
        ready = [m for m, (p, q) in pending.items() if p in where and q in where]
        if not ready:  # validated models never get here
            raise InputError(f"midpoints {', '.join(pending)} cannot be placed")
        for m in ready:
            p, q = pending.pop(m)
            where[m] = (where[p] + where[q]) / 2
    seen: dict[str, float] = {}
    for seg in model.tree:
        image = np.linalg.norm(where[seg.b] - where[seg.a], axis=-1)
        image = image[np.isfinite(image)]
        if len(image):
            seen[seg.name] = float(np.percentile(image, percentile))
    seen = {k: v for k, v in seen.items() if v > 0}
    if not seen:
        raise InputError("no segment is seen in any frame: proportions cannot be estimated")
    total = sum(model.segment(k).length for k in seen)
    scale = total / sum(seen.values())
    return {k: v * scale for k, v in seen.items()}
