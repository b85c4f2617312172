# SPDX-License-Identifier: GPL-3.0-or-later
"""The figure's markers -> the core's reconstruction: marker pixels (refused off the photo), the
lens, ``s_min`` and the segment setting it, the solve at the figure's ``s`` and near ends, and the
reconstructed joints as world targets in front of the photo (or through its camera).

Imports bpy, mathutils, the core and the bridge's photo, camera, rig and figure modules; never
:mod:`bridge.single` (which re-exports these names) nor :mod:`bridge.choices`."""

from __future__ import annotations

from typing import Any

import bpy
import numpy as np
from mathutils import Vector

from ..core.errors import InputError
from ..core.model import Model
from ..core.solve import occlusion, solver
from ..core.solve.reconstruct import Reconstruction, reconstruct
from . import camera as camera_io
from . import photo as photo_io
from . import rig as rig_io
from .figure import model_of, near_flags, photo_of

#: The rig's root stands this many figure heights in front of the photo.
DEPTH_IN_HEIGHTS = 1.0


def read_pixels(photo: bpy.types.Object, model: Model) -> np.ndarray:
    """Marker positions as photo pixels ``(n_observed, 2)``, NaN where a joint has no marker or
    its marker is hidden (a series frame where the joint was not found: inferred, not the spot
    of the frame before)."""
    out = np.full((len(model.observed), 2), np.nan)
    for joint, marker in photo_io.markers(photo).items():
        if joint in model.observed and not marker.hide_viewport:
            out[model.observed.index(joint)] = photo_io.local_to_pixel(photo, marker.location)
    check_on_photo(photo, model, out, "marker")
    return out


def check_on_photo(photo: bpy.types.Object, model: Model, pixels: np.ndarray, what: str) -> None:
    """Refuse points outside the photo, naming the joint."""
    width, height = photo_io.image_size(photo)
    for joint, (u, v) in zip(model.observed, pixels):
        if u == u and not (-0.5 <= u <= width + 0.5 and -0.5 <= v <= height + 0.5):
            raise InputError(f"{what} of '{joint}' is off the photo at pixel ({u:.1f}, {v:.1f}); "
                             f"the photo is {width} x {height} px")


def lens(fig: Any) -> tuple[float | None, tuple[float, float] | None]:
    """``(focal px, principal point)`` of the figure's photo, ``(None, None)`` for orthographic."""
    focal = camera_io.focal_px(fig)
    if focal is None:
        return None, None
    width, height = photo_io.image_size(photo_of(fig))
    return focal, (width / 2.0, height / 2.0)


def scale_bounds(fig: Any, model: Model | None = None, near: np.ndarray | None = None
                 ) -> tuple[Model, np.ndarray, float, str]:
    """Model (default: the figure's), marker pixels, ``s_min`` and the segment setting it.  With a
    lens, ``s_min`` is the perspective one for ``near`` (default: the figure's near ends; the anchor
    joint's farthest feasible depth).  (:func:`_solve` passes it on, so the pinhole's scan for it
    runs once per update.)"""
    model = model_of(fig) if model is None else model
    pixels = read_pixels(photo_of(fig), model)
    plane = solver.image_plane(model, solver.as_points(model, pixels)[:1])
    low, limiting = solver.s_min(model, plane)
    low = max(float(low[0]), float(occlusion.reach_s_min(model, plane)[0]))
    focal, principal = lens(fig)
    if focal is not None:
        near = near_flags(fig, model) if near is None else near
        found = reconstruct(model, pixels, s="min", near=near, focal=focal, principal=principal,
                            with_confidence=False)
        low = float(found.s_min[0])
    return model, pixels, low, model.tree[int(limiting[0])].name


def _solve(fig: Any, with_confidence: bool = False, near: np.ndarray | None = None,
           model: Model | None = None) -> tuple[Reconstruction, float, str]:
    model, pixels, low, limiting = scale_bounds(fig, model, near)     # a flip may need a larger s
    s = max(fig.s, low)
    focal, principal = lens(fig)
    near = near_flags(fig, model) if near is None else near
    result = reconstruct(model, pixels, s=s, near=near, with_confidence=with_confidence,
                         focal=focal, principal=principal, known_s_min=None if focal is None else [low])
    return result, low, limiting


def solve(fig: Any) -> Reconstruction:
    """The core's reconstruction of the figure's markers at its ``s`` and near ends."""
    return _solve(fig)[0]


def depth(photo: bpy.types.Object, model: Model, s: float) -> float:
    """Photo-local depth of the rig's root: :data:`DEPTH_IN_HEIGHTS` figure heights in front."""
    width, height = photo_io.image_size(photo)
    return DEPTH_IN_HEIGHTS * s * model.figure_height / max(width, height)


def photo_distance(model: Model, s: float, focal: float) -> float:
    """A perspective photo's distance from its camera, model units: :data:`DEPTH_IN_HEIGHTS`
    figure heights behind the anchor joint's depth ``focal / s``."""
    return focal / s + DEPTH_IN_HEIGHTS * model.figure_height


def targets(photo: bpy.types.Object, model: Model, result: Reconstruction, f: int = 0) -> dict[str, Any]:
    """World positions of frame ``f``'s reconstructed joints, each on the ray through its pixel
    (orthographic, or through the perspective camera when the reconstruction has a focal)."""
    s = float(result.s[f])
    if result.focal is None:
        return rig_io.targets_from_reconstruction(photo, model, result.joints[f], s, depth(photo, model, s))
    camera = result.joints[f].copy()
    camera[:, 2] -= result.depth[f]
    local = photo_io.perspective_local(photo, camera, result.focal, photo_distance(model, s, result.focal))
    matrix = photo.matrix_basis
    return {name: matrix @ Vector(local[j]) for j, name in enumerate(model.joints)}
