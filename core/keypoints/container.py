"""The result of every importer: a model's observed joints, frame by frame, in pixels."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InputError
from ..model import Model


@dataclass(frozen=True, eq=False)
class KeypointSeries:
    """Keypoints of a photo series mapped onto ``model``; arrays are read-only.

    ``points`` are pixels ``(u, v)``, top-left origin, v down (as
    :func:`core.reconstruct.parse_points`), ``(F, len(model.observed), 2)``
    with NaN for a missing joint; ``confidence`` is ``(F, len(model.observed))``,
    NaN where missing and 1.0 when the format has none.  ``frames`` are strictly
    increasing; ``sources`` say per frame where it came from (``"file"`` or
    ``"file:line"``); ``warnings`` list everything skipped or changed.
    """

    model: Model
    frames: np.ndarray
    points: np.ndarray
    confidence: np.ndarray
    image_size: tuple[int, int] | None
    sources: tuple[str, ...]
    format: str
    warnings: tuple[str, ...]

    def __post_init__(self) -> None:
        setter = object.__setattr__  # own read-only copies: the caller's arrays stay as they were
        setter(self, "frames", np.array(self.frames, dtype=np.int64).reshape(-1))
        setter(self, "points", np.array(self.points, dtype=float))
        setter(self, "confidence", np.array(self.confidence, dtype=float))
        setter(self, "sources", tuple(self.sources))
        setter(self, "warnings", tuple(self.warnings))
        n, count = len(self.frames), len(self.model.observed)
        if self.points.shape != (n, count, 2) or self.confidence.shape != (n, count) or len(self.sources) != n:
            raise InputError(f"KeypointSeries: points {self.points.shape}, confidence {self.confidence.shape} "
                             f"and {len(self.sources)} sources do not fit {n} frames of {count} joints")
        if n > 1 and not bool((np.diff(self.frames) > 0).all()):
            raise InputError("KeypointSeries: frame numbers must be strictly increasing")
        for array in (self.frames, self.points, self.confidence):
            array.flags.writeable = False

    def __len__(self) -> int:
        return len(self.frames)

    def frame_points(self, index: int) -> dict[str, Any]:
        """Frame ``index`` (a position, not a frame number) as ``{joint: [u, v, confidence] or None}``,
        the mapping :func:`core.reconstruct.parse_points` reads."""
        out: dict[str, Any] = {}
        for j, joint in enumerate(self.model.observed):
            u, v = self.points[index, j]
            out[joint] = None if u != u else [float(u), float(v), float(self.confidence[index, j])]
        return out
