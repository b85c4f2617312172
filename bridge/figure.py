# SPDX-License-Identifier: GPL-3.0-or-later
"""The active figure and its state: the one place that reads a figure's model, photo and near ends.

A figure (``scene.photo_pose.figures[i]``, :class:`properties.PHOTOPOSE_PG_figure`) holds its
declared properties, and beside them a few ID properties that only the extension writes (no UI,
raw writes that fire no update).  Their keys are the constants below; read and write them through
the accessors here, never by a bare string:

=====================  ==========================================================================
key                    what it holds
=====================  ==========================================================================
``s_value``            the scale ``s`` behind the ``s`` property (its getter and setter)
``s_min_value``        the smallest feasible ``s`` of the current markers
``limiting``           the segment that sets ``s_min``
``rank``               the rank of the near-end choice shown (◀ ▶), 0 when not ranked
``rig_size``           the driven character's height the photo is scaled to ("'Knight' is 1.8 m …")
``rig_warnings``       the last warnings about the driven rig (scale, constraints)
``estimated_lengths``  the subject's proportions estimated from the series
``photo_lens``         the lens the photo's EXIF gives (``{"focal_35mm": …}`` or ``{"focal_mm": …,
                       "sensor_mm": …}``; empty: none), and ``photo_lens_note`` what reading it said
``detect_box``         the box (pixels x0, y0, x1, y1) the user drew to pick the person to detect
``person_box``         the last detected person's box and its score ``(x0, y0, x1, y1, score)``
``series_frames``      the keypoint series' frame numbers ``(F,)``
``series_by_number``   1 when those numbers index the photo series (a detected one, where frames
                       without a person are gaps), else the series' frames and photos pair in order
``series_pixels``      its pixels, ``(F, n_observed, 2)`` flattened, NaN for missing
``series_confidence``  its confidences ``(F, n_observed)`` flattened
``series_solved``      the frame numbers of the last series solve
``series_near``        their near flags ``(F, S)`` flattened (0/1)
``series_s``           their ``s``
``series_s_min``       their ``s_min``
=====================  ==========================================================================
"""

from __future__ import annotations

import os

from functools import lru_cache
from typing import Any

import bpy
import numpy as np

from ..core import jsonio
from ..core.errors import InputError
from ..core.model import Model, load_model

#: The ``model`` value of a figure whose model is a JSON file kept in the .blend.
CUSTOM = "custom"

S_VALUE = "s_value"
S_MIN = "s_min_value"
LIMITING = "limiting"
RANK = "rank"
RIG_SIZE = "rig_size"
RIG_WARNINGS = "rig_warnings"
ESTIMATED_LENGTHS = "estimated_lengths"
PHOTO_LENS = "photo_lens"
PHOTO_LENS_NOTE = "photo_lens_note"
DETECT_BOX = "detect_box"
RULER = "height_ruler"
PERSON_BOX = "person_box"
SERIES_FRAMES = "series_frames"
SERIES_BY_NUMBER = "series_by_number"
SERIES_PIXELS = "series_pixels"
SERIES_CONFIDENCE = "series_confidence"
NEAR_CONFIDENCE = "near_confidence"
CHECK_FIRST = "near_check_first"
MARKERS_SEEN = "markers_seen"
SOLVED_FRAMES = "series_solved"
SOLVED_NEAR = "series_near"
SOLVED_S = "series_s"
SOLVED_S_MIN = "series_s_min"
SOLVED_CONFIDENCE = "series_near_confidence"
SOLVED_CHECK = "series_check_first"
#: a baked series' world targets before smoothing (solved frames x joints x 3), and how it was
#: baked (the photo's reference s and depth, lengths, smoothing, root motion, ground, frames):
#: what a hand edit needs to key its frame again (bridge/keys.py)
SOLVED_WORLD = "series_world"
SOLVED_STAGE = "series_stage"
#: The keys of a solved series (forgotten together when the keypoints change).
SOLVED = (SOLVED_FRAMES, SOLVED_NEAR, SOLVED_S, SOLVED_S_MIN, SOLVED_CONFIDENCE, SOLVED_CHECK, SOLVED_WORLD,
          SOLVED_STAGE)


# ------------------------------------------------------------------ the ID-property accessors
def s_min(fig: Any) -> float:
    """The figure's ``s_min`` (0 before any markers)."""
    return float(fig.get(S_MIN, 0.0))


def set_bounds(fig: Any, low: float, limiting: str) -> None:
    """Keep ``s_min`` and the segment that sets it."""
    fig[S_MIN], fig[LIMITING] = float(low), limiting


def limiting(fig: Any) -> str:
    return str(fig.get(LIMITING, ""))


def rank(fig: Any) -> int:
    """The rank of the near-end choice shown, 0 when it is not a ranked choice."""
    return int(fig.get(RANK, 0))


def set_rank(fig: Any, value: int) -> None:
    fig[RANK] = int(value)


def rig_size(fig: Any) -> str:
    return str(fig.get(RIG_SIZE, ""))


def set_rig_size(fig: Any, text: str) -> None:
    fig[RIG_SIZE] = text


def rig_warnings(fig: Any) -> list[str]:
    return [str(w) for w in fig.get(RIG_WARNINGS, [])]


def set_rig_warnings(fig: Any, warnings: list[str]) -> None:
    fig[RIG_WARNINGS] = list(warnings)


def estimated_lengths(fig: Any) -> dict[str, float]:
    """The subject's proportions estimated from the series (segment -> length), or {}."""
    found = fig.get(ESTIMATED_LENGTHS)
    return {str(k): float(v) for k, v in found.items()} if found else {}


def set_estimated_lengths(fig: Any, lengths: dict[str, float]) -> None:
    fig[ESTIMATED_LENGTHS] = dict(lengths)


def photo_lens(fig: Any) -> dict[str, float]:
    """The lens read from the photo's EXIF (see the table above), or {}."""
    found = fig.get(PHOTO_LENS)
    return {str(k): float(v) for k, v in found.items()} if found else {}


def set_photo_lens(fig: Any, lens: dict[str, float], note: str) -> None:
    fig[PHOTO_LENS] = dict(lens)
    fig[PHOTO_LENS_NOTE] = note


def photo_lens_note(fig: Any) -> str:
    return str(fig.get(PHOTO_LENS_NOTE, ""))


def _floats(fig: Any, key: str, count: int) -> tuple[float, ...] | None:
    """The figure's ``count`` floats kept under ``key``, or None (absent or another length)."""
    found = fig.get(key)
    return tuple(float(v) for v in found) if found is not None and len(found) == count else None


def _set_floats(fig: Any, key: str, values: tuple[float, ...] | None) -> None:
    if values is None:
        fig.pop(key, None)
    else:
        fig[key] = [float(v) for v in values]


def detect_box(fig: Any) -> tuple[float, float, float, float] | None:
    """The box the user drew around the person to detect (pixels), or None."""
    return _floats(fig, DETECT_BOX, 4)


def set_detect_box(fig: Any, box: tuple[float, float, float, float] | None) -> None:
    _set_floats(fig, DETECT_BOX, box)


def ruler(fig: Any) -> tuple[float, float, float, float] | None:
    """The height ruler being drawn on the photo ``(u0, v0, u1, v1)`` pixels, or None."""
    return _floats(fig, RULER, 4)


def set_ruler(fig: Any, line: tuple[float, float, float, float] | None) -> None:
    _set_floats(fig, RULER, line)


def person_box(fig: Any) -> tuple[float, ...] | None:
    """The last detected person's box and score ``(x0, y0, x1, y1, score)``, or None."""
    return _floats(fig, PERSON_BOX, 5)


def set_person_box(fig: Any, box: tuple[float, ...] | None) -> None:
    _set_floats(fig, PERSON_BOX, box)


def markers_seen(fig: Any) -> dict[str, list[float]]:
    """The markers' spots when the figure was last posed or its series frame shown: a marker
    elsewhere now was moved by the user (:func:`bridge.series.markers_moved`)."""
    found = fig.get(MARKERS_SEEN)
    return {k: [round(float(x), 7) for x in v] for k, v in found.items()} if found is not None else {}


def set_markers_seen(fig: Any, spots: dict[str, list[float]]) -> None:
    fig[MARKERS_SEEN] = spots


def near_confidence(fig: Any) -> dict[str, float]:
    """Segment -> probability that its near end as shown is right (from the last pose), or {}."""
    found = fig.get(NEAR_CONFIDENCE)
    return {str(k): float(v) for k, v in found.items()} if found else {}


def check_first(fig: Any) -> list[str]:
    """The segments whose near end is most worth checking (uncertain and clearly foreshortened)."""
    return [str(name) for name in fig.get(CHECK_FIRST, [])]


def set_near_confidence(fig: Any, confidence: dict[str, float], check: list[str]) -> None:
    fig[NEAR_CONFIDENCE] = {name: float(value) for name, value in confidence.items()}
    fig[CHECK_FIRST] = list(check)


def series_length(fig: Any) -> int:
    """How many keypoint frames the figure's series has (0: none)."""
    return len(fig[SERIES_FRAMES]) if SERIES_FRAMES in fig.keys() else 0


def forget_solved(fig: Any) -> None:
    """Forget the last series solve (its per-frame near ends and ``s``)."""
    for key in SOLVED:
        if key in fig.keys():
            del fig[key]


def set_override(fig: Any, number: int, kind: str, segment: str, value: float) -> None:
    """Keep a near end (``kind`` "near", value 1: the b end) or an ``s`` ("s", segment "") set by
    hand on keypoint frame ``number`` of the figure's series."""
    item = next((o for o in fig.overrides if o.number == number and o.kind == kind and o.segment == segment), None)
    if item is None:
        item = fig.overrides.add()
        item.number, item.kind, item.segment = number, kind, segment
    item.value = value


def clear_override(fig: Any, number: int, kind: str, segment: str) -> None:
    """Forget a hand-set value of keypoint frame ``number`` (the series' own choice again)."""
    for k in reversed(range(len(fig.overrides))):
        item = fig.overrides[k]
        if item.number == number and item.kind == kind and item.segment == segment:
            fig.overrides.remove(k)


# ------------------------------------------------------------------ the figure
def rig_name(fig: Any) -> str:
    """The name of the rig the panel generates for ``fig``: its photo's name without the file
    extension, then "Rig" (``Photo Pose walk_000000000000 Rig``)."""
    stem, ext = os.path.splitext(fig.name)
    return f"{stem if ext.lower() in IMAGE_EXTENSIONS else fig.name} Rig"


#: File extensions a photo's name may end with (dropped from the rig's name).
IMAGE_EXTENSIONS = frozenset({".png", ".jpg", ".jpeg", ".tif", ".tiff", ".bmp", ".exr", ".webp", ".heic",
                              ".mp4", ".mov", ".avi", ".mkv", ".webm"})


def active_or_none(scene: bpy.types.Scene) -> Any:
    """The scene's active figure (one per photo), or None before the first photo."""
    figures = scene.photo_pose.figures
    if not len(figures):
        return None
    return figures[min(max(scene.photo_pose.figure_index, 0), len(figures) - 1)]


def active(scene: bpy.types.Scene) -> Any:
    """The scene's active figure: every other function here takes a figure."""
    fig = active_or_none(scene)
    if fig is None:
        raise InputError("no reference photo: add one with Photo Pose > Add Photo")
    return fig


def base_model(fig: Any) -> Model:
    """The chosen preset, or the JSON model loaded into the scene (before length edits)."""
    if fig.model == CUSTOM:
        if not fig.custom_model:
            raise InputError("no JSON model loaded: use Load Model, or pick a preset")
        return _parse_custom(fig.custom_model)
    return load_model(fig.model)


@lru_cache(maxsize=8)
def _parse_custom(text: str) -> Model:
    return Model.from_dict(jsonio.loads(text, "the scene's model"), source="the scene's model")


def model_of(fig: Any) -> Model:
    """The chosen model, with the lengths edited in the segment list."""
    preset = base_model(fig)
    items = fig.segments
    edited = tuple((item.name, round(float(item.length), 9)) for item in items
                   if item.name in {s.name for s in preset.tree} and item.length > 0
                   and abs(item.length - preset.segment(item.name).length) > 1e-6 * preset.segment(item.name).length)
    return with_lengths(preset, edited) if edited else preset


@lru_cache(maxsize=16)
def with_lengths(model: Model, lengths: tuple[tuple[str, float], ...]) -> Model:
    return model.with_lengths(dict(lengths))


def photo_of(fig: Any) -> bpy.types.Object:
    photo = fig.photo
    if photo is None or photo.name not in fig.id_data.objects:
        raise InputError("no reference photo: add one with Photo Pose > Add Photo")
    if photo.data is None or tuple(photo.data.size) == (0, 0):
        image = photo.data.filepath if photo.data is not None else "?"
        raise InputError(f"the photo's image '{image}' cannot be read (missing from disk?)")
    return photo


def sync_segments(fig: Any, reset_lengths: bool = False) -> None:
    """Make the near-end list match the model's tree segments, keeping near flags by name.

    A rebuilt list, or ``reset_lengths`` (a newly chosen model), takes its
    lengths from the unedited model; otherwise the user's edits stay.
    """
    model = base_model(fig)
    items = fig.segments
    if [item.name for item in items] == [seg.name for seg in model.tree]:
        if reset_lengths:
            for item, seg in zip(items, model.tree):
                item["length"] = seg.length
        return
    keep = {item.name: item.near_b for item in items}
    items.clear()
    for seg in model.tree:
        item = items.add()
        item.name, item.a, item.b = seg.name, seg.a, seg.b
        item["near_b"] = keep.get(seg.name, True)  # raw writes: no update callbacks while syncing
        item["length"] = seg.length


def near_flags(fig: Any, model: Model) -> np.ndarray:
    sync_segments(fig)
    return np.array([item.near_b for item in fig.segments], dtype=bool)


def write_near(fig: Any, model: Model, near: np.ndarray) -> None:
    sync_segments(fig)
    for item, flag in zip(fig.segments, near):
        item["near_b"] = bool(flag)
