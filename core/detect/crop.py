"""Rotated crops of an 8-bit RGB image, resampled exactly as MediaPipe's CPU path does.

MediaPipe cuts its network inputs with OpenCV's ``warpPerspective`` (``INTER_LINEAR``) on the
8-bit image and only then converts to float. OpenCV's 8-bit bilinear resampling is fixed point:
each source coordinate is rounded to 1/32 pixel, the four weights are integers summing to 32768,
and the weighted sum is rounded back to 8 bits. A plain float bilinear crop differs by up to one
grey level per pixel, enough to move the networks' joints by many pixels; this module reproduces
the fixed-point arithmetic so the crops are identical.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

_TAB = 32          # OpenCV's INTER_TAB_SIZE (5 fractional bits)
_SHIFT = 15        # INTER_REMAP_COEF_BITS: the four weights sum to 1 << 15


@dataclass(frozen=True)
class Rect:
    """A rotated rectangle in pixels: centre, width, height and rotation (radians, clockwise on screen)."""

    cx: float
    cy: float
    width: float
    height: float
    rotation: float = 0.0

    def corners(self) -> np.ndarray:
        """OpenCV's ``boxPoints`` order: bottom-left, top-left, top-right, bottom-right (float32)."""
        angle = float(np.float32(self.rotation * 180.0 / math.pi)) * math.pi / 180.0  # degrees in a float
        b = np.float32(math.cos(angle)) * np.float32(0.5)
        a = np.float32(math.sin(angle)) * np.float32(0.5)
        cx, cy = np.float32(self.cx), np.float32(self.cy)
        w, h = np.float32(self.width), np.float32(self.height)
        p0 = (cx - a * h - b * w, cy + b * h - a * w)
        p1 = (cx + a * h - b * w, cy - b * h - a * w)
        p2 = (np.float32(2) * cx - p0[0], np.float32(2) * cy - p0[1])
        p3 = (np.float32(2) * cx - p1[0], np.float32(2) * cy - p1[1])
        return np.array([p0, p1, p2, p3], dtype=np.float32)


def source_coordinates(rect: Rect, size: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """For each output pixel of a ``size`` = (width, height) crop, its source position (x, y) in the image."""
    width, height = size
    p0, p1, p2, _ = rect.corners().astype(np.float64)
    xs = np.arange(width, dtype=np.float64) / width
    ys = np.arange(height, dtype=np.float64) / height
    along, down = p2 - p1, p0 - p1
    x = p1[0] + xs[None, :] * along[0] + ys[:, None] * down[0]
    y = p1[1] + xs[None, :] * along[1] + ys[:, None] * down[1]
    return x, y


def warp(image: np.ndarray, rect: Rect, size: tuple[int, int], replicate: bool) -> np.ndarray:
    """The ``rect`` of ``image`` (H, W, 3) uint8 resampled to ``size`` = (width, height), uint8.

    Outside the image the border is replicated (``replicate``) or black.
    """
    x, y = source_coordinates(rect, size)
    limit = 2.0 ** 30
    fx = np.rint(np.clip(x * _TAB, -limit, limit)).astype(np.int32)  # OpenCV's cvRound: half to even
    fy = np.rint(np.clip(y * _TAB, -limit, limit)).astype(np.int32)
    x0, ax = fx >> 5, fx & (_TAB - 1)
    y0, ay = fy >> 5, fy & (_TAB - 1)
    rows, cols, channels = image.shape
    flat = image.reshape(rows * cols, channels)
    total = None
    for dy, wy in ((0, _TAB - ay), (1, ay)):
        yy = y0 + dy
        line = np.clip(yy, 0, rows - 1) * cols
        for dx, wx in ((0, _TAB - ax), (1, ax)):
            xx = x0 + dx
            weight = wy * wx * _TAB
            if not replicate:
                weight *= (yy >= 0) & (yy < rows) & (xx >= 0) & (xx < cols)
            pixels = np.take(flat, (line + np.clip(xx, 0, cols - 1)).ravel(), axis=0)
            term = pixels.reshape(x.shape + (channels,)) * weight[..., None]
            total = term if total is None else np.add(total, term, out=total)
    total += 1 << (_SHIFT - 1)
    total >>= _SHIFT
    return total.astype(np.uint8)


def letterbox(rect: Rect, size: tuple[int, int]) -> tuple[Rect, tuple[float, float]]:
    """``rect`` grown to the crop's aspect ratio, and the (horizontal, vertical) padding that adds per side.

    The padding is a fraction of the crop, as MediaPipe's ``keep_aspect_ratio`` computes it.
    """
    tensor_aspect = size[1] / size[0]
    roi_aspect = rect.height / rect.width
    if tensor_aspect > roi_aspect:
        grown = Rect(rect.cx, rect.cy, rect.width, rect.width * tensor_aspect, rect.rotation)
        return grown, (0.0, (1.0 - roi_aspect / tensor_aspect) / 2.0)
    grown = Rect(rect.cx, rect.cy, rect.height / tensor_aspect, rect.height, rect.rotation)
    return grown, ((1.0 - tensor_aspect / roi_aspect) / 2.0, 0.0)
