"""From the readers' raw frames to a :class:`KeypointSeries`, in this order:

1. frames sorted by number; a number given twice is an error naming both
   (``on_error="skip"``: the later one is dropped with a warning);
2. one image size for the series: the ``image_size`` argument, else the first
   frame's own; a frame with another size is an error naming both frames
   (skip: dropped); frames without a size of their own take the common one;
3. one person per frame (:mod:`.people`);
4. one numpy conversion of every chosen person, ``(0, 0, 0)`` -> missing where
   the format says so, then the layout's map onto the model's joints;
5. points outside ``[-0.5, width + 0.5] x [-0.5, height + 0.5]`` made missing
   (a warning naming file, frame and joint);
6. points below ``min_confidence`` made missing (one warning with the counts);
7. frames left without any joint dropped (a warning each);
8. a warning per gap in the frame numbers ("frames 13-20 have no keypoints").
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from ..errors import InputError
from ..model import Model
from . import people
from .layouts import Layout, map_indices, with_derived
from .raw import Notes, RawFrame
from .container import KeypointSeries

OUTSIDE = "points outside the image"
EMPTY = "frames without a joint"
GAPS = "gaps"
REPEATED = "repeated frames"
SIZES = "image sizes"
TOLERANCE = 0.5


def _unique(frames: list[RawFrame], skip: bool, notes: Notes) -> list[RawFrame]:
    frames = sorted(frames, key=lambda f: f.frame)
    out: list[RawFrame] = []
    for frame in frames:
        if out and out[-1].frame == frame.frame:
            message = f"frame {frame.frame} is given twice: by {out[-1].where} and by {frame.where}"
            if not skip:
                raise InputError(message)
            notes.add(REPEATED, f"{message}; the second skipped")
            continue
        out.append(frame)
    return out


def _size_text(size: tuple[int, int]) -> str:
    return f"{size[0]}x{size[1]}"


def _common_size(frames: list[RawFrame], argument: tuple[int, int] | None, skip: bool,
                 notes: Notes) -> tuple[list[RawFrame], tuple[int, int] | None]:
    reference = argument
    first: RawFrame | None = None
    out = []
    for frame in frames:
        if frame.size is not None:
            if reference is None:
                reference, first = frame.size, frame
            elif frame.size != reference:
                by = (f"{first.where} frame {first.frame} is {_size_text(reference)}" if first is not None
                      else f"the image_size argument is {_size_text(reference)}")
                message = (f"mixed image sizes: {frame.where} frame {frame.frame} is {_size_text(frame.size)} "
                           f"but {by}; one image size per series")
                if not skip:
                    raise InputError(message)
                notes.add(SIZES, f"{message}; frame {frame.frame} skipped")
                continue
        out.append(frame)
    return out, reference


def _dropped_keypoints(layout: Layout, model: Model, index: np.ndarray, raw: np.ndarray, notes: Notes) -> None:
    """One warning naming the layout keypoints that carry points but have no joint in the model."""
    used = set(index[index >= 0].tolist())
    carried = ~np.isnan(raw[..., 0]).all(axis=0)
    dropped = [name for k, name in enumerate(layout.keypoints) if k not in used and carried[k]
               and not any(name in parts for parts in (layout.derived or {}).values())]
    if dropped:
        notes.add("dropped keypoints", f"{layout.title} keypoint(s) {', '.join(dropped)} have no joint "
                                       f"in model '{model.name}'; dropped")


def _map(raw: np.ndarray, index: np.ndarray) -> np.ndarray:
    """``(F, K, 3)`` layout keypoints -> ``(F, J, 3)`` model joints (NaN where unmapped)."""
    padded = np.concatenate([raw, np.full((len(raw), 1, 3), np.nan)], axis=1)
    return padded[:, index]          # index -1 takes the NaN column


def _outside(values: np.ndarray, size: tuple[int, int] | None, frames: np.ndarray, wheres: Sequence[str],
             model: Model, notes: Notes) -> None:
    if size is None:
        return
    u, v = values[..., 0], values[..., 1]
    with np.errstate(invalid="ignore"):
        mask = (u < -TOLERANCE) | (u > size[0] + TOLERANCE) | (v < -TOLERANCE) | (v > size[1] + TOLERANCE)
    hits = np.argwhere(mask)
    room = max(notes.room(OUTSIDE), 0)
    for f, j in hits[:room]:
        notes.add(OUTSIDE, f"{wheres[f]}: frame {frames[f]}: joint '{model.observed[j]}' at "
                           f"({u[f, j]:.1f}, {v[f, j]:.1f}) is outside the {_size_text(size)} image; made missing")
    notes.uncounted(OUTSIDE, len(hits) - room)
    values[mask] = np.nan


def _threshold(values: np.ndarray, min_confidence: float | None, notes: Notes) -> None:
    if min_confidence is None:
        return
    with np.errstate(invalid="ignore"):
        mask = values[..., 2] < min_confidence
    if mask.any():
        notes.add("confidence", f"min_confidence {min_confidence:g}: {int(mask.sum())} point(s) in "
                                f"{int(mask.any(axis=1).sum())} frame(s) below it made missing")
        values[mask] = np.nan


def _gaps(frames: np.ndarray, notes: Notes) -> None:
    for i in np.flatnonzero(np.diff(frames) > 1):
        start, end = int(frames[i]) + 1, int(frames[i + 1]) - 1
        notes.add(GAPS, f"frame {start} has no keypoints" if start == end
                  else f"frames {start}-{end} have no keypoints")


def finalize(model: Model, frames: Sequence[int], sources: Sequence[str], wheres: Sequence[str],
             values: np.ndarray, size: tuple[int, int] | None, fmt: str, notes: Notes,
             min_confidence: float | None, what: str) -> KeypointSeries:
    """Steps 5-8 on ``values`` ``(F, J, 3)`` (u, v, confidence; NaN missing), frames sorted."""
    numbers = np.array(frames, dtype=np.int64)
    _outside(values, size, numbers, wheres, model, notes)
    _threshold(values, min_confidence, notes)
    keep = ~np.isnan(values[..., 0]).all(axis=1)
    empty, room = np.flatnonzero(~keep), max(notes.room(EMPTY), 0)
    for f in empty[:room]:
        notes.add(EMPTY, f"{wheres[f]}: frame {numbers[f]}: no joint of model '{model.name}' has a point; skipped")
    notes.uncounted(EMPTY, len(empty) - room)
    if not keep.any():
        raise InputError(f"{what}: no frame has a point for any joint of model '{model.name}' "
                         f"({len(values)} frame(s) read; see the thresholds and the image size)")
    values = values[keep]
    _gaps(numbers[keep], notes)
    return KeypointSeries(model, numbers[keep], values[..., :2], values[..., 2], size,
                          tuple(s for s, k in zip(sources, keep) if k), fmt, notes.lines())


def build(frames: list[RawFrame], layout: Layout, model: Model, *, zeros_missing: bool, person: int | str,
          min_confidence: float | None, image_size: tuple[int, int] | None, skip: bool, fmt: str,
          notes: Notes, what: str) -> KeypointSeries:
    """Steps 1-8 for the frames of every file read (``what`` names the input in messages)."""
    index = map_indices(layout, model)
    frames = _unique(frames, skip, notes)
    frames, size = _common_size(frames, image_size, skip, notes)
    kept, rows = people.choose(frames, person, zeros_missing, len(layout.keypoints), notes)
    if not kept:
        raise InputError(f"{what}: nobody detected in any frame")
    raw = people.finish(np.array(rows, dtype=float).reshape(len(rows), len(layout.keypoints), 3), zeros_missing)
    raw = with_derived(layout, raw)
    _dropped_keypoints(layout, model, index, raw, notes)
    return finalize(model, [f.frame for f in kept], [f.source for f in kept], [f.where for f in kept],
                    _map(raw, index), size, fmt, notes, min_confidence, what)
