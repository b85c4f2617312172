"""The per-frame scale ``s`` of a photo series: named policies, a number or a height, the user's overrides.

Every frame's ``s`` is checked against its ``s_min`` (a :class:`~core.errors.ScaleError` names the
segment that sets it).  Used by :mod:`.sequence` (scaled orthography) and :mod:`.pinhole` (over the
perspective ``s_min``).

May import: :mod:`core.errors`, :mod:`core.model` and :mod:`core.solve`.
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from ..errors import InputError, ScaleError
from ..model import Model
from ..solve import occlusion, solver

#: Named policies for the per-frame scale ``s``.
SCALE_POLICIES = ("min", "constant", "smoothed")


def _frame_label(frames: np.ndarray, f: int) -> int:
    return int(frames[f])


#: An ``s`` override this close below a frame's ``s_min`` is that ``s_min`` (a float32 property's
#: rounding of it: Blender keeps float properties in 32 bits, about 6e-8 relative).
OVERRIDE_ROUNDING = 1e-6


def scales(model: Model, plane: np.ndarray, frames: np.ndarray, policy: Any = "min",
           window: int = 9, overrides: Mapping[int, float] | None = None,
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(s, s_min, limiting)`` per frame under ``policy``.

    * ``"min"``: every frame at its own ``s_min`` (also high enough for hidden
      middle joints to reach across their gap);
    * ``"constant"``: one ``s`` for the series, the largest ``s_min`` (a camera
      and subject that keep their distance);
    * ``"smoothed"``: a moving maximum of ``s_min`` over ``window`` frames,
      averaged over the same window, never below a frame's ``s_min``;
    * ``("height", pixels)``: the constant ``s`` of §3.3 (checked on every frame);
    * a number: that constant ``s`` (checked).

    ``overrides`` maps frame numbers to a user's ``s`` for that frame.
    """
    low, limiting = solver.s_min(model, plane)
    low = np.maximum(low, occlusion.reach_s_min(model, plane))
    return _policy(model, low, limiting, frames, policy, window, overrides), low, limiting


def _policy(model: Model, low: np.ndarray, limiting: np.ndarray, frames: np.ndarray, policy: Any,
            window: int, overrides: Mapping[int, float] | None) -> np.ndarray:
    """``s`` per frame under ``policy`` (see :func:`scales`) from each frame's ``s_min`` ``low``."""
    count = len(low)
    if isinstance(policy, str) and policy == "min":
        s = low.copy()
    elif isinstance(policy, str) and policy == "constant":
        s = np.full(count, low.max())
    elif isinstance(policy, str) and policy == "smoothed":
        if isinstance(window, bool) or not isinstance(window, (int, np.integer)) or window < 1:
            raise InputError(f"smoothing window must be a whole number of frames >= 1, got {window!r}")
        half = int(window) // 2
        padded = np.pad(low, half, mode="edge")
        envelope = np.lib.stride_tricks.sliding_window_view(padded, 2 * half + 1).max(-1)
        padded = np.pad(envelope, half, mode="edge")
        s = np.maximum(np.lib.stride_tricks.sliding_window_view(padded, 2 * half + 1).mean(-1), low)
    elif isinstance(policy, tuple) and len(policy) == 2 and policy[0] == "height":
        from ..solve.reconstruct import scale_from_height
        s = np.full(count, scale_from_height(model, policy[1]))
    elif isinstance(policy, (int, float, np.floating)) and not isinstance(policy, bool):
        s = solver.as_scale(policy, count)
        if (s <= 0).any():
            raise InputError(f"s must be a positive finite number, got {policy!r}")
    else:
        raise InputError(f"scale policy must be one of {', '.join(SCALE_POLICIES)}, "
                         f"('height', pixels) or a number; got {policy!r}"[:300])
    if overrides:
        index = {int(n): f for f, n in enumerate(frames)}
        for number, value in overrides.items():
            if int(number) not in index:
                raise InputError(f"s override for frame {number}: the series has no such frame")
            f = index[int(number)]
            s[f] = solver.as_scale(value, 1)[0]
            if low[f] * (1 - OVERRIDE_ROUNDING) <= s[f] < low[f]:
                s[f] = low[f]       # s_min as a UI field holds it (float32): s_min, not below it
    below = s < low * (1 - solver.ROUNDING)
    if below.any():
        f = int(np.flatnonzero(below)[0])
        seg = model.tree[int(limiting[f])]
        raise ScaleError(f"frame {_frame_label(frames, f)}: s = {s[f]:.6g} is below s_min = {low[f]:.6g}, "
                         f"set by segment '{seg.name}'", segment=seg.name, s_min=float(low[f]))
    return s
