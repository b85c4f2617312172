"""Following one person through a photo series or a movie, as MediaPipe's video mode does.

The detector runs on the first frame only (and again whenever the pose is lost); every later frame
crops the region the previous frame's two auxiliary landmarks give, so a frame costs one landmark
pass instead of two and the same person is kept even when others enter the picture. The 2D tracks
are then smoothed over time with a one-euro filter (steady joints held still, fast ones followed),
scaled by the person's size in the image so it behaves the same on any resolution.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Iterable, Iterator

import numpy as np

from . import blazepose
from .blazepose import MIN_PRESENCE, Networks, Pose

#: One-euro filter settings (MediaPipe's for pose landmarks), in units of the person's size per second.
MIN_CUTOFF = 0.05
BETA = 80.0
DERIVATIVE_CUTOFF = 1.0


#: The auxiliary points' filter (MediaPipe's, always on): heavier, so a still person's crop stays still.
AUX_MIN_CUTOFF = 0.01
AUX_BETA = 10.0


class OneEuro:
    """MediaPipe's one-euro filter over arrays of values: call it once per frame, in order."""

    def __init__(self, min_cutoff: float, beta: float, derivative_cutoff: float = DERIVATIVE_CUTOFF):
        self.min_cutoff, self.beta, self.derivative_cutoff = min_cutoff, beta, derivative_cutoff
        self.raw: np.ndarray | None = None
        self.filtered: np.ndarray | None = None
        self.velocity: np.ndarray | None = None

    @staticmethod
    def _alpha(cutoff: np.ndarray | float, rate: float) -> np.ndarray:
        tau = 1.0 / (2.0 * math.pi * np.asarray(cutoff))
        return 1.0 / (1.0 + tau * rate)

    def __call__(self, value: np.ndarray, value_scale: float, rate: float) -> np.ndarray:
        value = np.asarray(value, dtype=np.float64)
        if self.raw is None:
            self.raw, self.filtered, self.velocity = value, value, np.zeros_like(value)
            return value
        change = (value - self.raw) * value_scale * rate
        a_d = self._alpha(self.derivative_cutoff, rate)
        self.velocity = a_d * change + (1 - a_d) * self.velocity
        a = self._alpha(self.min_cutoff + self.beta * np.abs(self.velocity), rate)
        self.filtered = a * value + (1 - a) * self.filtered
        self.raw = value
        return self.filtered


@dataclass
class Tracker:
    """Feed frames in order with :meth:`step`; each returns that frame's pose or None (no person).

    ``fps`` is the frame rate the region filter assumes; ``within`` a box (x0, y0, x1, y1) that picks
    the person at the first detection.
    """

    within: tuple[float, float, float, float] | None = None
    nets: Networks | None = None
    fps: float = 30.0
    detections: int = 0

    def __post_init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self._k = getattr(self, "_k", 1)
        self._region: blazepose.Rect | None = None
        self._aux = OneEuro(AUX_MIN_CUTOFF, AUX_BETA)

    def step(self, image: np.ndarray, what: str = "the frame") -> Pose | None:
        image = blazepose.check_image(image, what)
        nets = self.nets = self.nets or blazepose.networks()
        small, k = blazepose.reduced(image)
        if k != self._k:              # another size: start again (regions are in the reduced pixels)
            self.reset()
            self._k = k
        pose = None
        if self._region is not None:
            pose = blazepose.landmarks(small, self._region, nets)
            if pose.score < MIN_PRESENCE:
                pose = None
                self.reset()
        if pose is None:
            self.detections += 1
            box = None if self.within is None else tuple(float(v) for v in blazepose.to_reduced(
                np.array(self.within), k))
            pose = blazepose.find(small, box, nets)
        if pose is None:
            self.reset()
            return None
        size = blazepose.region(pose.aux[0], pose.aux[1]).width / blazepose.ROI_SCALE
        aux = self._aux(pose.aux, 1.0 / max(size, 1e-6), self.fps)
        self._region = blazepose.region(aux[0], aux[1])
        return blazepose.from_reduced(pose, k)


def track(frames: Iterable[np.ndarray], within: tuple[float, float, float, float] | None = None,
          nets: Networks | None = None, fps: float = 30.0) -> Iterator[Pose | None]:
    """The pose in each of ``frames`` (in order), tracked from frame to frame."""
    tracker = Tracker(within, nets, fps)
    for k, image in enumerate(frames):
        yield tracker.step(image, f"frame {k}")


def one_euro(points: np.ndarray, scale: np.ndarray, fps: float, min_cutoff: float = MIN_CUTOFF,
             beta: float = BETA) -> np.ndarray:
    """``points`` (F, J, 2) pixels filtered along F (a run of consecutive frames at ``fps``).

    ``scale`` (F,) is the person's size in pixels in each frame; the filter's speeds are measured in
    it, as MediaPipe's are, so its settings do not depend on the image resolution.
    """
    points = np.asarray(points, dtype=np.float64)
    flt = OneEuro(min_cutoff, beta)
    return np.stack([flt(points[f], 1.0 / float(scale[f]), fps) for f in range(len(points))])


def smooth(poses: list[Pose | None], fps: float) -> list[Pose | None]:
    """Each run of frames with a pose, its 2D points one-euro filtered; frames without a pose stay None."""
    out = list(poses)
    k = 0
    while k < len(poses):
        if poses[k] is None:
            k += 1
            continue
        end = k
        while end < len(poses) and poses[end] is not None:
            end += 1
        run = poses[k:end]
        points = np.stack([p.points for p in run])
        boxes = np.array([p.box for p in run])
        scale = np.maximum(((boxes[:, 2] - boxes[:, 0]) + (boxes[:, 3] - boxes[:, 1])) / 2.0, 1.0)
        filtered = one_euro(points, scale, fps)
        out[k:end] = [replace(p, points=q) for p, q in zip(run, filtered)]
        k = end
    return out
