"""The result of a photo series: the :class:`Series` of solved frames and each :class:`Flag` on them.

Built by :mod:`.sequence` (orthographic) and :mod:`.pinhole` (a perspective series).

May import: :mod:`core.model`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import Model


@dataclass(frozen=True)
class Flag:
    """Something the user should look at on ``frame`` (a frame number)."""

    frame: int
    kind: str      # "flip", "inferred", "confidence", "uncertain", "swap", "override", "skipped", "camera"
    detail: str

    def __str__(self) -> str:
        return f"frame {self.frame}: {self.detail}"


@dataclass(frozen=True)
class Series:
    """Reconstructed frames (skipped frames are absent; see ``skipped``)."""

    model: Model
    frames: np.ndarray        # (F,) frame numbers
    joints: np.ndarray        # (F, J, 3) camera frame, model units, root at z = 0
    pixels: np.ndarray        # (F, n, 2) the observed pixels, NaN where inferred
    s: np.ndarray             # (F,)
    s_min: np.ndarray         # (F,)
    limiting: np.ndarray      # (F,) tree index of the segment setting s_min
    near: np.ndarray          # (F, S) True: segment's b joint nearer
    inferred: np.ndarray      # (F, J)
    scores: np.ndarray        # (F,) prior penalty of the chosen near ends
    flags: tuple[Flag, ...]
    skipped: tuple[Flag, ...]
    sweeps: int = 0
    #: (F, S) each frame's own probability that the chosen near end is right (its photo alone)
    near_confidence: np.ndarray | None = None
    #: (F, S) near ends worth checking first: uncertain, clearly foreshortened, not set by hand
    check_first: np.ndarray | None = None
    #: the pinhole camera's focal length (px) and principal point (px) of a perspective series;
    #: None: scaled orthography.  Then ``joints`` are the pinhole camera's frame (metric ``x, y``
    #: about the principal ray) shifted so that the root has ``z = 0``; ``depth`` ``(F,)`` is the
    #: root's distance from the camera (model units): the camera frame is ``joints - (0, 0, depth)``.
    focal: float | None = None
    principal: tuple[float, float] | None = None
    depth: np.ndarray | None = None

    def flagged_frames(self) -> list[int]:
        return sorted({f.frame for f in self.flags})
