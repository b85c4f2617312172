"""A perspective photo series: the orthographic series' near ends, every frame solved through the pinhole.

:func:`.sequence.steps` with a focal length runs the orthographic series first, then
:func:`_perspective` here; a frame the pinhole cannot fit keeps its orthographic pose and is flagged.

May import: :mod:`core.errors`, :mod:`core.model`, :mod:`core.solve` and :mod:`.result`, :mod:`.scaling`.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any, Iterator, Mapping

import numpy as np

from .result import Flag, Series
from .scaling import _policy
from ..errors import ScaleError
from ..model import Model
from ..solve import occlusion, perspective


def _perspective(model: Model, observed: np.ndarray, ortho: Series, policy: Any, window: int,
                 s_overrides: Mapping[int, float] | None, focal: float, centre: np.ndarray, aspect: float,
                 ) -> Iterator[tuple[str, int, int]]:
    """The perspective series: ``ortho``'s near ends and hidden joints (chosen in the orthographic
    approximation), joints from the exact pinhole solver (:func:`core.solve.perspective.solve`) at
    ``s`` from ``policy`` over the perspective ``s_min``; a frame the pinhole cannot fit with these
    near ends keeps its orthographic pose and is flagged."""
    count = len(ortho.frames)
    yield "perspective", 0, count
    # the inferred joints' pixels: the orthographic pose seen through the pinhole
    pixels = perspective.complete(model, observed, ortho.joints, ortho.s, focal, centre, aspect)
    soft = perspective.soft_segments(model, ortho.inferred)
    try:
        low = perspective.s_min(model, pixels, focal, centre, ortho.near, aspect, soft=soft)
    except ScaleError:        # some frame has no feasible depth: those frames stay orthographic
        low = np.array([_frame_s_min(model, pixels[f:f + 1], focal, centre, ortho.near[f:f + 1], aspect,
                                     soft[f:f + 1], ortho.s[f]) for f in range(count)])
    scale = _policy(model, low, ortho.limiting, ortho.frames, policy, window, s_overrides)
    camera, ok = perspective.solve(model, pixels, focal, centre, scale, ortho.near, aspect, strict=False, soft=soft)
    if ortho.inferred.any():   # hidden joints again, on the image perspective no longer distorts
        pixels = occlusion.through_pinhole(model, observed, pixels, camera, ortho.near, ortho.inferred, focal,
                                           centre, aspect, ortho.frames)
        again, ok_again = perspective.solve(model, pixels, focal, centre, scale, ortho.near, aspect, strict=False,
                                            soft=soft)
        camera, ok = np.where(ok_again[:, None, None], again, camera), ok | ok_again
    fallback = perspective.camera_frame(ortho.joints, ortho.s, focal, centre, aspect)
    camera = np.where(ok[:, None, None], camera, fallback)
    depth = -camera[:, model.joint_index(model.root), 2]
    joints = perspective.camera_to_model(model, camera)
    scale = np.where(ok, scale, ortho.s)
    flags = list(ortho.flags) + [Flag(int(ortho.frames[f]), "camera", "no depth lets every segment reach its "
                                      "joint's viewing ray with these near ends: solved in scaled orthography")
                                 for f in np.flatnonzero(~ok)]
    yield "perspective", count, count
    return replace(ortho, joints=joints, s=scale, s_min=np.where(ok, low, ortho.s_min),
                   flags=tuple(sorted(flags, key=lambda x: (x.frame, x.kind))), focal=focal,
                   principal=(float(centre[0]), float(centre[1])), depth=depth)


def _frame_s_min(model: Model, pixels: np.ndarray, focal: float, centre: np.ndarray, near: np.ndarray,
                 aspect: float, soft: np.ndarray, fallback: float) -> float:
    """One frame's perspective ``s_min``, or ``fallback`` when no depth is feasible (the frame
    then stays orthographic)."""
    try:
        return float(perspective.s_min(model, pixels, focal, centre, near, aspect, soft=soft)[0])
    except ScaleError:
        return float(fallback)
