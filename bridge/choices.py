# SPDX-License-Identifier: GPL-3.0-or-later
"""Near-end choices for one photo: the automatic one and the ranked list at the current ``s``, and
the selected segment's flip -- the pose it would give (:class:`FlipView`, for the viewport's ghost
and side-view inset), the key the ghost is cached on, and what a flip did, in words.

Imports the core and the bridge's :mod:`bridge.reconstruction`, photo and figure modules; never
:mod:`bridge.single` (which re-exports these names)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..core.rank import ranking
from ..core.solve import solver
from ..core.solve.reconstruct import Reconstruction, reconstruct
from . import figure
from . import photo as photo_io
from .figure import near_flags, photo_of
from .reconstruction import lens, scale_bounds, targets


def auto_near(fig: Any) -> tuple[np.ndarray, float]:
    """The most plausible near ends at the current ``s`` (the full ranking's top)."""
    model, pixels, low, _ = scale_bounds(fig)
    s = max(fig.s, low)
    focal, principal = lens(fig)
    result = reconstruct(model, pixels, s=s, near="auto", with_confidence=False,   # repose shows it
                         focal=focal, principal=principal)
    return result.near[0], float(result.scores[0]) if result.scores is not None else 0.0


def ranked(fig: Any, top: int = 10) -> ranking.Ranked:
    """The ``top`` most plausible near-end choices at the current ``s``.  Hidden joints are
    inferred first, as Auto Near Ends infers them, and the choices ranked on the completed image."""
    model, pixels, low, _ = scale_bounds(fig)
    s = max(fig.s, low)
    if np.isnan(pixels).any():
        inferred = reconstruct(model, pixels, s=s, near="auto", with_confidence=False)
        pixels = solver.reproject(model, inferred.joints[:1], inferred.s[:1])[0]
    plane = solver.image_plane(model, pixels[None])
    return ranking.rank(model, plane[0], s, top=top)


def ghost_key(fig: Any) -> tuple:
    """Everything :func:`ghost_lines` reads, as a value to compare: the viewport redraws often and
    the ghost changes only with these (through a lens each one costs two pinhole solves)."""
    photo = fig.photo
    markers = tuple(sorted((joint, tuple(m.location), m.hide_viewport)
                           for joint, m in photo_io.markers(photo).items())) if photo else ()
    return (fig.as_pointer(), fig.s, fig.segment_index, fig.model, fig.custom_model, fig.height,
            tuple((item.near_b, item.length) for item in fig.segments), fig.lens_mode, fig.lens_35mm, fig.lens_mm,
            fig.sensor_mm, tuple(figure.photo_lens(fig).items()), markers,
            tuple(map(tuple, photo.matrix_world)) if photo is not None else (),
            fig.rig.name if fig.rig is not None else "")


@dataclass(frozen=True)
class FlipView:
    """The pose now and the pose the selected segment's flip would give (frame 0 of each), for
    the viewport's ghost and its side-view inset."""

    now: Reconstruction
    alt: Reconstruction
    segment: int                 # the selected segment, index into model.tree
    moved: np.ndarray            # (J,) joints the flip moves (the flipped limb and what hangs from it)

    def side(self) -> tuple[np.ndarray, np.ndarray]:
        """Both poses seen from the side, ``(J, 2)`` each: ``(depth away from the camera, height)``
        in model units (camera frame: ``-z``, ``y``; the camera looks from negative depth)."""
        return tuple(np.stack([-r.joints[0, :, 2], r.joints[0, :, 1]], axis=-1) for r in (self.now, self.alt))

    def depth_change(self) -> float:
        """How far the flip moves the selected segment's far end in depth, over its length."""
        model = self.now.model
        seg = model.tree[self.segment]
        a, b = model.joint_index(seg.a), model.joint_index(seg.b)
        dz = [float(r.joints[0, b, 2] - r.joints[0, a, 2]) for r in (self.now, self.alt)]
        return abs(dz[1] - dz[0]) / seg.length


def flip_view(fig: Any) -> FlipView | None:
    """The selected segment's flip as :class:`FlipView`; None without a rig or a selected segment."""
    if fig.rig is None or not 0 <= fig.segment_index < len(fig.segments):
        return None
    model, pixels, low, _ = scale_bounds(fig)
    s = max(fig.s, low)
    near = near_flags(fig, model)
    flipped = near.copy()
    flipped[fig.segment_index] = ~flipped[fig.segment_index]
    focal, principal = lens(fig)
    now = reconstruct(model, pixels, s=s, near=near, with_confidence=False, focal=focal, principal=principal)
    alt = reconstruct(model, pixels, s=s, near=flipped, with_confidence=False, focal=focal, principal=principal,
                      clamp=True)
    moved = np.linalg.norm(alt.joints[0] - now.joints[0], axis=-1) > 1e-9 * model.figure_height
    return FlipView(now, alt, fig.segment_index, moved)


def ghost_lines(fig: Any, view: FlipView | None = None) -> list[tuple[Any, Any]]:
    """World-space lines of the pose the selected segment's flip would give: only the
    segments that would move (the flipped limb and what hangs from it)."""
    view = flip_view(fig) if view is None else view
    if view is None:
        return []
    model = view.alt.model
    world = targets(photo_of(fig), model, view.alt)
    return [(world[seg.a], world[seg.b]) for seg in model.segments
            if view.moved[model.joint_index(seg.a)] or view.moved[model.joint_index(seg.b)]]


def flip_effect(result: Reconstruction, k: int) -> str:
    """What flipping tree segment ``k`` did to the pose ``result`` (frame 0), in words: which end
    came nearer and by how much -- or why nothing visible changed (a segment lying in the photo
    plane; an end hidden, so the depth of an inferred joint moved)."""
    model = result.model
    seg = model.tree[k]
    a, b = model.joint_index(seg.a), model.joint_index(seg.b)
    dz = float(result.joints[0, b, 2] - result.joints[0, a, 2])
    nearer = seg.b if dz > 0 else seg.a
    hidden = [name for name, j in ((seg.a, a), (seg.b, b)) if result.inferred[0, j]]
    if abs(dz) < 0.02 * seg.length:
        return (f"lies in the photo plane (both ends at one depth): flipping it changes nothing; "
                "its near end matters only when it is foreshortened")
    note = f" ({', '.join(h.replace('_', ' ') for h in hidden)} hidden: inferred again)" if hidden else ""
    return (f"{nearer.replace('_', ' ')} is now the nearer end, {abs(dz) / seg.length:.0%} of the segment's "
            f"length nearer the camera{note}; the side view in the corner shows it")
