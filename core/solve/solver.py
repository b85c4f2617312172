"""Taylor's scaled-orthographic reconstruction (CVIU 2000, Eqs. 1-3).

Conventions
-----------
* Input pixels ``(u, v)``: origin at the top-left, ``v`` down, as in image
  files and detector JSON.  ``aspect`` is the pixel aspect ratio (width of a
  pixel over its height); image-plane coordinates are ``x = u * aspect``,
  ``y = -v``.
* Output: 3D joints in the camera frame, x right, y up, z toward the viewer,
  in the model's length units.  ``X = x / s``, ``Y = y / s``; the root joint
  has ``Z = 0``.  Reprojection is therefore ``u = s X / aspect``, ``v = -s Y``.
* Near ends: one boolean per tree segment, ``True`` when the segment's second
  joint (``b``) is nearer the viewer, i.e. ``z_b > z_a``.

Everything is vectorized over frames: points ``(F, n_observed, 2)``, scales
``(F,)``, near ends ``(F, S)``, joints ``(F, J, 3)``.
"""

from __future__ import annotations

from typing import Any, Mapping, Sequence

import numpy as np

from .. import jsonio
from ..errors import InputError, ScaleError
from ..model import Model

#: Relative slack under which ``l^2 - d^2/s^2`` counts as zero, not negative.
ROUNDING = 1e-9
#: Largest accepted pixel coordinate magnitude.
MAX_COORDINATE = 1e7


def as_points(model: Model, points: np.ndarray | Sequence, allow_missing: bool = True) -> np.ndarray:
    """Validate keypoints: ``(n_observed, 2)`` or ``(F, n_observed, 2)`` -> float ``(F, n, 2)``.

    Missing joints are NaN (both coordinates); infinities and absurd magnitudes
    are errors naming the joint.
    """
    try:
        array = np.array(points, dtype=float)
    except (TypeError, ValueError):
        raise InputError("keypoints must be numbers arranged (frames, joints, 2)") from None
    except OverflowError:
        raise InputError("keypoints: a coordinate is far too large") from None
    if array.ndim == 2:
        array = array[None]
    n = len(model.observed)
    if array.ndim != 3 or array.shape[1:] != (n, 2):
        raise InputError(f"keypoints have shape {np.shape(points)}; model '{model.name}' expects "
                         f"({n}, 2) or (frames, {n}, 2) for joints {', '.join(model.observed)}")
    if array.shape[0] == 0:
        raise InputError("no frames: the keypoint array is empty")
    nan = np.isnan(array)
    half = nan.any(-1) & ~nan.all(-1)
    bad = ~np.isfinite(array) & ~nan
    huge = np.abs(np.where(nan, 0.0, array)) > MAX_COORDINATE
    for mask, why in ((half, "has one coordinate missing (NaN)"),
                      (bad, "is infinite"),
                      (huge, f"is absurdly large (|coordinate| > {MAX_COORDINATE:g} px)")):
        if mask.any():
            f, j = np.argwhere(mask.reshape(mask.shape[0], n, -1).any(-1))[0]
            raise InputError(f"frame {f}: joint '{model.observed[j]}' {why}")
    if not allow_missing and nan.any():
        f, j = np.argwhere(nan.any(-1))[0]
        raise InputError(f"frame {f}: joint '{model.observed[j]}' is missing")
    return array


def image_plane(model: Model, pixels: np.ndarray, aspect: float = 1.0) -> np.ndarray:
    """Observed pixels ``(F, n, 2)`` -> image-plane points of every joint ``(F, J, 2)``.

    Midpoint joints are the midpoints of their defining joints' images (exact
    under orthography).  A joint depending on a missing one is NaN.
    """
    aspect = jsonio.finite_number(aspect, "pixel aspect")
    if aspect <= 0:
        raise InputError(f"pixel aspect must be a positive number, got {aspect!r}")
    plane = pixels * np.array([aspect, -1.0])
    matrix = model.image_matrix
    missing = np.isnan(plane[..., 0])
    if not missing.any():
        return apply_rows(matrix, plane)
    out = apply_rows(matrix, np.where(missing[..., None], 0.0, plane))
    depends = (missing.astype(float) @ (matrix != 0).T.astype(float)) > 0
    out[depends] = np.nan
    return out


def apply_rows(matrix: np.ndarray, points: np.ndarray) -> np.ndarray:
    """``matrix @ points[f]`` for every frame: ``(M, K)`` x ``(F, K, C)`` -> ``(F, M, C)``.

    One large matrix product instead of ``F`` small ones.
    """
    frames, k, c = points.shape
    flat = points.transpose(0, 2, 1).reshape(frames * c, k) @ matrix.T
    return flat.reshape(frames, c, -1).transpose(0, 2, 1)


def squared_extents(model: Model, plane: np.ndarray) -> np.ndarray:
    """``|b - a|^2`` per frame and tree segment, ``(F, S)``; NaN where an end is missing."""
    frames, joints, _ = plane.shape
    rows = plane.transpose(0, 2, 1).reshape(frames * 2, joints)
    missing = np.isnan(rows)
    if missing.any():
        d = (np.where(missing, 0.0, rows) @ model.incidence.T).reshape(frames, 2, -1)
        d2 = d[:, 0] ** 2 + d[:, 1] ** 2
        unseen = missing.reshape(frames, 2, joints)[:, 0].astype(float) @ (model.incidence != 0).T.astype(float)
        d2[unseen > 0] = np.nan
        return d2
    d = (rows @ model.incidence.T).reshape(frames, 2, -1)
    return d[:, 0] ** 2 + d[:, 1] ** 2


def segment_extents(model: Model, plane: np.ndarray) -> np.ndarray:
    """Image length of every tree segment, ``(F, S)``; NaN where an end is missing."""
    return np.sqrt(squared_extents(model, plane))


def s_min(model: Model, plane: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 3 per frame: ``max_k |d_k| / l_k`` over segments with both ends seen that set the
    scale (``Segment.scale``; all of them unless the model says otherwise).

    Returns ``(s_min (F,), limiting segment index (F,))``.
    """
    ratio2 = squared_extents(model, plane) / model.lengths ** 2
    if not model.scale_mask.all():
        ratio2 = np.where(model.scale_mask, ratio2, np.nan)
    seen = np.isfinite(ratio2)
    filled = np.where(seen, ratio2, -1.0) if not seen.all() else ratio2
    limiting = filled.argmax(-1)
    value = np.sqrt(np.maximum(np.take_along_axis(filled, limiting[:, None], -1)[:, 0], 0.0))
    for f in np.flatnonzero(value <= 0):
        if not seen[f].any():
            raise InputError(f"frame {f}: no segment has both of its joints located")
        raise InputError(f"frame {f}: every located segment has zero length in the image "
                         "(all joints on one pixel); the scale is undetermined")
    return value, limiting


#: The largest ``s / s_min`` a reconstruction accepts (beyond it every segment points along the
#: camera axis to within a millionth, and squares of ``s`` head for overflow).
MAX_S_FACTOR = 1e6


def check_scale(model: Model, plane: np.ndarray, s: np.ndarray | float, clamp: bool = False,
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Broadcast ``s`` to frames and check ``s >= s_min``.

    Returns ``(s, s_min, limiting)``.  Below ``s_min`` raises :class:`ScaleError`
    naming the limiting segment, or clamps when ``clamp`` is true.
    """
    lo, limiting = s_min(model, plane)
    scale = as_scale(s, len(lo))
    if (scale <= 0).any():
        raise InputError(f"s must be a positive finite number, got {s!r}")
    huge = scale > MAX_S_FACTOR * lo
    if (huge & (lo > 0)).any():
        f = int(np.flatnonzero(huge & (lo > 0))[0])
        raise InputError(f"frame {f}: s = {scale[f]:.6g} is more than {MAX_S_FACTOR:.0e} x s_min = {lo[f]:.6g}: "
                         "every segment would point almost straight at the camera; use an s near s_min")
    below = scale < lo * (1 - ROUNDING)
    if below.any():
        if clamp:
            scale = np.maximum(scale, lo)
        else:
            f = int(np.flatnonzero(below)[0])
            seg = model.tree[limiting[f]]
            raise ScaleError(
                f"frame {f}: s = {scale[f]:.6g} is below s_min = {lo[f]:.6g}, set by segment "
                f"'{seg.name}' ({seg.a}–{seg.b} spans {lo[f] * seg.length:.4g} px in the image, "
                f"more than s × its length {seg.length:g} = {scale[f] * seg.length:.4g} px)",
                segment=seg.name, s_min=float(lo[f]))
    return scale, lo, limiting


def as_scale(s: Any, frames: int) -> np.ndarray:
    """``s`` (a number or one per frame) as a finite float array ``(frames,)``."""
    try:
        values = np.asarray(s, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise InputError(f"s must be a number or one number per frame, got {s!r}"[:200]) from None
    if values.ndim > 1 or (values.ndim == 1 and len(values) not in (1, frames)):
        raise InputError(f"s has {values.size} values for {frames} frame(s); give one, or one per frame")
    if not np.isfinite(values).all():
        raise InputError(f"s must be a positive finite number, got {s!r}"[:200])
    return np.broadcast_to(values.reshape(-1), (frames,)).copy() if values.ndim else np.full(frames, float(values))


def depth_magnitudes(model: Model, plane: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Eq. 2: ``|dZ| = sqrt(l^2 - |d|^2 / s^2)`` per frame and tree segment, ``(F, S)``.

    ``s`` must already be checked; rounding just below zero counts as zero, and so does any
    negative value of a segment that does not set the scale (seen longer than ``s l``, it lies in
    the image plane).
    """
    l2 = model.lengths ** 2
    radicand = l2 - squared_extents(model, plane) / (s[:, None] ** 2)
    radicand = np.where((radicand < 0) & ((radicand > -ROUNDING * 4 * l2) | ~model.scale_mask), 0.0, radicand)
    return np.sqrt(radicand)


def assemble(model: Model, plane: np.ndarray, s: np.ndarray, dz: np.ndarray) -> np.ndarray:
    """Joints ``(..., J, 3)`` from image-plane points, scales and signed depth steps.

    ``plane`` ``(F, J, 2)``, ``s`` ``(F,)``, ``dz`` ``(F, ..., S)``: extra middle
    axes of ``dz`` (for instance all near-end combinations) broadcast.
    """
    z = dz @ model.depth_matrix.T
    out = np.empty(z.shape + (3,))
    shape = (plane.shape[0],) + (1,) * (dz.ndim - 2) + (1, 1)
    np.divide(plane.reshape(shape[:-2] + plane.shape[1:]), s.reshape(shape), out=out[..., :2])
    out[..., 2] = z
    return out


def assemble_components(model: Model, plane: np.ndarray, s: np.ndarray, dz: np.ndarray) -> np.ndarray:
    """:func:`assemble` component-first, ``(3, F, ..., J)`` (x, y, z planes, each contiguous): what the
    prior's terms read, without the strided writes and the transposed copy."""
    z = dz @ model.depth_matrix.T
    out = np.empty((3,) + z.shape)
    shape = (plane.shape[0],) + (1,) * (dz.ndim - 2) + (plane.shape[1],)
    scale = s.reshape((plane.shape[0],) + (1,) * (dz.ndim - 1))
    out[0] = (plane[..., 0] / scale.reshape(-1, 1)).reshape(shape)
    out[1] = (plane[..., 1] / scale.reshape(-1, 1)).reshape(shape)
    out[2] = z
    return out


def solve(model: Model, plane: np.ndarray, s: np.ndarray, near: np.ndarray) -> np.ndarray:
    """Reconstruction of fully observed frames at checked scales ``s`` with near ends ``near``."""
    magnitude = depth_magnitudes(model, plane, s)
    dz = np.where(near, magnitude, -magnitude)
    return assemble(model, plane, s, dz)


def as_near(model: Model, near: Mapping[str, str] | np.ndarray | Sequence[bool] | None,
            frames: int) -> np.ndarray:
    """Near ends as a boolean ``(F, S)`` array (``True``: the segment's ``b`` joint is nearer).

    Accepts ``{segment: nearer joint}`` (missing segments default to ``b``),
    an ``(S,)`` or ``(F, S)`` boolean array, or ``None`` (all ``b``).
    """
    count = len(model.tree)
    if near is None:
        return np.ones((frames, count), dtype=bool)
    if isinstance(near, Mapping):
        row = np.ones(count, dtype=bool)
        for name, joint in near.items():
            k = model.tree_index(name)
            seg = model.tree[k]
            if joint not in (seg.a, seg.b):
                raise InputError(f"near end of segment '{name}' must be '{seg.a}' or '{seg.b}', "
                                 f"got {joint!r}")
            row[k] = joint == seg.b
        return np.broadcast_to(row, (frames, count)).copy()
    array = np.asarray(near)
    if array.dtype != bool:
        raise InputError("near ends must be booleans (True: the segment's second joint is nearer)")
    if array.shape == (count,):
        array = np.broadcast_to(array, (frames, count))
    if array.shape != (frames, count):
        raise InputError(f"near ends have shape {array.shape}, expected ({count},) or ({frames}, {count})")
    return array.copy()


def near_to_dict(model: Model, near: np.ndarray) -> dict[str, str]:
    """One frame's boolean near ends as ``{segment: nearer joint}``."""
    return {seg.name: (seg.b if flag else seg.a) for seg, flag in zip(model.tree, near)}


def reproject(model: Model, joints: np.ndarray, s: np.ndarray | float, aspect: float = 1.0) -> np.ndarray:
    """Scaled-orthographic projection of observed joints back to pixels ``(F, n, 2)``."""
    s = np.asarray(s, dtype=float).reshape(-1, 1)
    n = len(model.observed)
    u = s * joints[..., :n, 0] / aspect
    v = -s * joints[..., :n, 1]
    return np.stack([u, v], axis=-1)
