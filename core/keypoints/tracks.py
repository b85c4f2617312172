"""``from_tracks``: a series from 2D tracks (Blender's Movie Clip markers), joint name -> {frame: (u, v)}."""

from __future__ import annotations

import math
import os
from typing import Any, Mapping

import numpy as np

from ..errors import InputError
from ..model import Model
from . import assemble, checks
from .layouts import resolve_model
from .raw import Notes
from .container import KeypointSeries

SOURCE = "tracks"


def _point(value: Any, what: str) -> tuple[float, float] | None:
    if value is None:
        return None
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) != 2:
        raise InputError(f"{what} must be (u, v) pixels or None, got {checks.describe(value)}")
    return checks.number(_plain(value[0]), f"{what} u"), checks.number(_plain(value[1]), f"{what} v")


def _plain(value: Any) -> Any:
    """numpy and other real scalars as a Python float (bool and text stay as they are, to be refused)."""
    if isinstance(value, (bool, str, bytes)) or type(value) in (int, float):
        return value
    try:
        return float(value)
    except (TypeError, ValueError, OverflowError):
        return value


def _known_tracks(model: Model, tracks: Mapping[Any, Any], notes: Notes) -> dict[str, Mapping[Any, Any]]:
    known: dict[str, Mapping[Any, Any]] = {}
    for name, track in tracks.items():
        if name not in model.observed:
            why = (f"the midpoint of {' and '.join(model.midpoints[name])}, computed" if name in model.midpoints
                   else "not a joint of the model")
            notes.add("unknown tracks", f"track {checks.describe(name)} ignored: {why} (model '{model.name}')")
            continue
        if not isinstance(track, Mapping):
            raise InputError(f"track '{name}' must map frame numbers to (u, v), got {checks.describe(track)}")
        known[name] = track
    if not known:
        raise InputError(f"no track names a joint of model '{model.name}' "
                         f"(given: {', '.join(checks.describe(n) for n in list(tracks)[:10]) or 'none'}; "
                         f"joints: {', '.join(model.observed)})")
    return known


def from_tracks(model: Model | str | os.PathLike, tracks: Mapping[str, Mapping[int, tuple[float, float]]],
                image_size: tuple[int, int] | None = None) -> KeypointSeries:
    """A series from ``{joint: {frame: (u, v)}}`` pixels (top-left origin, v down); confidence 1.0.

    Track names that are not observed joints of ``model`` become warnings; a
    ``None`` point is missing.  With ``image_size``, points outside the image
    are made missing (warned).  No known joint at all: InputError.
    """
    target = resolve_model(model, "taylor_human")
    size = checks.image_size_argument(image_size)
    if not isinstance(tracks, Mapping):
        raise InputError(f"tracks must map joint names to {{frame: (u, v)}}, got {checks.describe(tracks)}")
    notes = Notes()
    known = _known_tracks(target, tracks, notes)
    points: dict[int, dict[int, tuple[float, float]]] = {}
    for name, track in known.items():
        j = target.observed.index(name)
        for frame, value in track.items():
            number = checks.frame_number(frame, f"track '{name}': frame")
            point = _point(value, f"track '{name}' frame {number}")
            row = points.setdefault(number, {})
            if point is not None:
                row[j] = point
    if not points:
        raise InputError(f"the tracks of {', '.join(known)} hold no frame")
    frames = sorted(points)
    values = np.full((len(frames), len(target.observed), 3), math.nan)
    for f, frame in enumerate(frames):
        for j, (u, v) in points[frame].items():
            values[f, j] = (u, v, 1.0)
    sources = [SOURCE] * len(frames)
    return assemble.finalize(target, frames, sources, sources, values, size, SOURCE, notes, None, SOURCE)
