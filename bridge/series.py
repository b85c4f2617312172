# SPDX-License-Identifier: GPL-3.0-or-later
"""A photo series in the scene: keypoints stored on a figure, world targets, baking a rig.

The figure keeps the imported keypoints as ID-property arrays (saved in the
.blend): ``series_frames`` (keypoint frame numbers), ``series_pixels`` (flat
``F x n x 2``, NaN for missing) and ``series_confidence``; scene frame =
``series_start + (number - first number) * series_step``.  A frame-change
handler moves the figure's markers (and swaps the photo of a photo series) so
scrubbing shows each frame's data.
"""

from __future__ import annotations

from typing import Any

import bpy
import numpy as np

from ..core.errors import InputError, PhotoPoseError
from ..core.keypoints import KeypointSeries
from ..core.model import Model
from . import figure, keys, single
from . import photo as photo_io
from .figure import SERIES_CONFIDENCE as CONFIDENCE
from .figure import SERIES_FRAMES as FRAMES
from .figure import SERIES_PIXELS as PIXELS


# ------------------------------------------------------------------ stored keypoints
def install(context: bpy.types.Context, fig: Any, photo: bpy.types.Object, model: Model,
            loaded: KeypointSeries, frame_start: int, frame_step: int, by_number: bool = False) -> None:
    """Make ``loaded`` the figure's keypoint series: every check first, then the scene changes.

    Imported files and detected joints both come here: the series is stored, old flags and the last
    solve are forgotten, the scene's frame range follows the series and the markers show its first frame.
    ``by_number``: the frame numbers are indices into the figure's photos (detected series: a photo
    where nobody was found is a gap); otherwise there must be one keypoint frame per photo, in order.
    """
    width, height = photo_io.image_size(photo)
    if loaded.image_size is not None and tuple(loaded.image_size) != (width, height):
        raise InputError(f"the keypoints are for {loaded.image_size[0]} x {loaded.image_size[1]} px images, "
                         f"the photo is {width} x {height} px")
    if photo.data.source == "MOVIE" and int(loaded.frames[-1]) >= photo.data.frame_duration:
        raise InputError(f"keypoint frame {int(loaded.frames[-1])} ({loaded.sources[-1]}) is past the end of "
                         f"the movie '{photo.data.name}' ({photo.data.frame_duration} frames, numbered from 0)")
    photos = len(fig.photos)
    if by_number and photos and not 0 <= int(loaded.frames[0]) <= int(loaded.frames[-1]) < photos:
        raise InputError(f"keypoint frames {int(loaded.frames[0])}-{int(loaded.frames[-1])} are not photos of the "
                         f"figure's series of {photos}")
    if photos and not by_number and photos != len(loaded):
        raise InputError(f"the figure's photo series has {photos} photos but the keypoints have {len(loaded)} "
                         f"frames ({loaded.sources[0]} ... {loaded.sources[-1]}); import matching files")
    for f, number in enumerate(loaded.frames):
        single.check_on_photo(photo, model, loaded.points[f], f"frame {int(number)} ({loaded.sources[f]}): point")
    # Only now change the scene.
    store(fig, loaded, frame_start, frame_step)
    fig[figure.SERIES_BY_NUMBER] = int(by_number)
    fig.flags.clear()
    figure.forget_solved(fig)
    figure.sync_segments(fig)
    scene = context.scene
    scene.frame_start = frame_start
    scene.frame_end = int(scene_frames(fig, loaded.frames)[-1])
    scene.frame_current = frame_start
    place_markers(context, fig, model)
    single.set_scale(fig)


def store(fig: Any, keypoints: KeypointSeries, start: int, step: int) -> None:
    """Keep ``keypoints`` on the figure (replacing an earlier series) and map them to scene frames."""
    if step < 1:
        raise InputError(f"frame step must be at least 1, got {step}")
    fig[FRAMES] = [int(n) for n in keypoints.frames]
    fig[PIXELS] = np.asarray(keypoints.points, dtype=float).ravel().tolist()
    fig[CONFIDENCE] = np.nan_to_num(np.asarray(keypoints.confidence, dtype=float), nan=0.0).ravel().tolist()
    fig.series_start, fig.series_step = int(start), int(step)
    fig.series_format = keypoints.format


def has_series(fig: Any) -> bool:
    return FRAMES in fig.keys() and len(fig[FRAMES]) > 0


def stored(fig: Any, model: Model) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(numbers (F,), pixels (F, n, 2), confidence (F, n))`` of the figure's series."""
    if not has_series(fig):
        raise InputError("no photo series: import keypoints for several frames first")
    numbers = np.array(fig[FRAMES], dtype=np.int64)
    n = len(model.observed)
    pixels = np.array(fig[PIXELS], dtype=float)
    if pixels.size != len(numbers) * n * 2:
        raise InputError(f"the stored series has {pixels.size // max(2 * len(numbers), 1)} joints per frame, "
                         f"model '{model.name}' has {n}: import the keypoints again for this model")
    confidence = np.array(fig[CONFIDENCE], dtype=float).reshape(len(numbers), n)
    return numbers, pixels.reshape(len(numbers), n, 2), confidence


def scene_frames(fig: Any, numbers: np.ndarray) -> np.ndarray:
    """Scene frames of keypoint frame ``numbers``."""
    return fig.series_start + (numbers - numbers[0]) * fig.series_step if len(numbers) else numbers


def index_at(fig: Any, numbers: np.ndarray, frame: int) -> int:
    """The series frame shown at scene ``frame`` (the last one at or before it), or -1."""
    frames = scene_frames(fig, numbers)
    i = int(np.searchsorted(frames, frame, side="right")) - 1
    return i


def show_frame(fig: Any, model: Model, frame: int) -> int | None:
    """Move the markers to the keypoints of the series frame shown at ``frame`` (no undo step,
    no operator: safe in a frame-change handler).  Joints missing there are hidden.

    Returns the keypoint frame number shown (None before the series starts or without a photo)."""
    photo = fig.photo
    if photo is None or photo.data is None or not has_series(fig) or 0 in tuple(photo.data.size):
        return None
    numbers = np.array(fig[FRAMES], dtype=np.int64)
    n = len(model.observed)
    i = index_at(fig, numbers, frame)
    if i < 0:
        return None
    flat = fig[PIXELS]
    row = np.array(flat[i * n * 2:(i + 1) * n * 2], dtype=float).reshape(n, 2)
    number = int(numbers[i])
    if frame - int(fig.series_start + (numbers[i] - numbers[0]) * fig.series_step) >= fig.series_step:
        row[:] = np.nan  # a gap in the keypoints: the markers hide, nothing is invented
        number = int(numbers[0]) + (frame - int(fig.series_start)) // int(fig.series_step)  # its own photo
    _show_photo(fig, i, number, frame)
    for joint, marker in photo_io.markers(photo).items():
        if joint not in model.observed:
            continue
        u, v = row[model.observed.index(joint)]
        missing = u != u
        if not missing:
            local = photo_io.pixel_to_local(photo, float(u), float(v))
            marker.location.x, marker.location.y = local.x, local.y
        marker.hide_viewport = bool(missing)  # not numpy.bool: Blender 5.2 refuses it
    remember_markers(fig)                     # moved by the frame, not by the user
    return int(numbers[i])


def _show_photo(fig: Any, index: int, number: int, frame: int) -> None:
    image = fig.photo.data if fig.photo is not None else None
    if image is not None and image.source == "MOVIE":
        # the movie frame with index ``number`` (keypoint frames are numbered from 0, as detectors do)
        user = fig.photo.image_user
        user.frame_start, user.frame_offset = frame, number
        return
    photos = fig.photos
    if not len(photos) or fig.photo is None:
        return
    if fig.get(figure.SERIES_BY_NUMBER):
        index = number
    item = photos[min(max(index, 0), len(photos) - 1)]
    if item.image is not None and fig.photo.data != item.image:
        fig.photo.data = item.image


def place_markers(context: bpy.types.Context, fig: Any, model: Model) -> None:
    """Create a marker for every joint seen anywhere in the series, then show the current frame."""
    photo = fig.photo
    if photo is None:
        return
    _, pixels, _ = stored(fig, model)
    for j, joint in enumerate(model.observed):
        seen = np.flatnonzero(~np.isnan(pixels[:, j, 0]))
        if len(seen):
            u, v = pixels[seen[0], j]
            photo_io.set_marker(context, photo, joint, float(u), float(v))
        else:
            photo_io.remove_marker(photo, joint)
    show_frame(fig, model, context.scene.frame_current)


# ------------------------------------------------------------------ overrides and solved frames
def record_override(fig: Any, kind: str, segment: str, value: float, frame: int) -> None:
    """In a photo series, remember a near end or ``s`` the user set on the frame shown (a baked
    series keys it at once: :func:`bridge.keys.edit_frame`)."""
    if not has_series(fig) or keys.baked_number(fig, frame) is not None:   # keyed at once: repose
        return
    numbers = np.array(fig[FRAMES], dtype=np.int64)
    i = index_at(fig, numbers, frame)
    if i >= 0:
        figure.set_override(fig, int(numbers[i]), kind, segment, value)


def overrides(fig: Any, model: Model) -> dict[str, Any]:
    """The figure's series settings and overrides as :func:`core.series.steps` keywords."""
    near: dict[int, dict[str, str]] = {}
    s_over: dict[int, float] = {}
    names = {seg.name: seg for seg in model.tree}
    for item in fig.overrides:
        if item.kind == "near" and item.segment in names:
            seg = names[item.segment]
            near.setdefault(item.number, {})[seg.name] = seg.b if item.value >= 0.5 else seg.a
        elif item.kind == "s":
            s_over[item.number] = item.value
    policy: Any = fig.scale_policy
    if policy == "height":
        policy = ("height", fig.height_px)
    return dict(s=policy, continuity=fig.continuity, near_overrides=near, s_overrides=s_over)


def write_series(fig: Any, result: Any) -> None:
    """Keep a solved series' per-frame near ends and ``s`` on the figure and list its flags."""
    fig[figure.SOLVED_FRAMES] = [int(n) for n in result.frames]
    fig[figure.SOLVED_NEAR] = result.near.astype(int).ravel().tolist()
    fig[figure.SOLVED_S] = [float(v) for v in result.s]
    fig[figure.SOLVED_S_MIN] = [float(v) for v in result.s_min]
    fig[figure.SOLVED_CONFIDENCE] = np.asarray(result.near_confidence, dtype=float).ravel().tolist()
    fig[figure.SOLVED_CHECK] = np.asarray(result.check_first, dtype=int).ravel().tolist()
    fig.flags.clear()
    numbers = np.array(fig[FRAMES], dtype=np.int64)
    first = int(numbers[0])
    for flag in list(result.skipped) + list(result.flags):
        item = fig.flags.add()
        item.frame = int(fig.series_start + (flag.frame - first) * fig.series_step)
        item.kind, item.detail = flag.kind, flag.detail


def show_solved(fig: Any, number: int) -> None:
    """Show the solved near ends, ``s`` and near-end confidence of keypoint frame ``number`` (raw
    writes: no update); nothing when that frame was not solved."""
    if figure.SOLVED_FRAMES not in fig.keys():
        return
    solved = np.array(fig[figure.SOLVED_FRAMES], dtype=np.int64)
    k = int(np.searchsorted(solved, number))
    if k >= len(solved) or solved[k] != number:
        return
    count = len(fig.segments)
    near = fig[figure.SOLVED_NEAR][k * count:(k + 1) * count]
    if len(near) == count:
        for item, flag in zip(fig.segments, near):
            item["near_b"] = bool(flag)
    fig[figure.S_MIN] = float(fig[figure.SOLVED_S_MIN][k])
    fig[figure.S_VALUE] = float(fig[figure.SOLVED_S][k])
    for item in fig.overrides:          # a hand edit made since the solve stays on its frame
        if item.number != number:
            continue
        if item.kind == "near" and item.segment in fig.segments:
            fig.segments[item.segment]["near_b"] = item.value >= 0.5
        elif item.kind == "s":
            fig[figure.S_VALUE] = max(float(item.value), float(fig[figure.S_MIN]))
    if figure.SOLVED_CONFIDENCE in fig.keys():   # the list shows that frame's confidence, not the last pose's
        names = [item.name for item in fig.segments]
        sure = fig[figure.SOLVED_CONFIDENCE][k * count:(k + 1) * count]
        check = fig[figure.SOLVED_CHECK][k * count:(k + 1) * count]
        if len(sure) == count == len(check):
            figure.set_near_confidence(fig, dict(zip(names, (float(v) for v in sure))),
                                       [n for n, c in zip(names, check) if c])


# ------------------------------------------------------------------ scrubbing
@bpy.app.handlers.persistent
def on_frame_change(scene: bpy.types.Scene, *_: Any) -> None:
    """Frame-change handler: every figure with a series shows the current frame's markers,
    photo, near ends and ``s``.  Never raises (a broken figure is left as it is)."""
    settings = getattr(scene, "photo_pose", None)
    if settings is None:
        return
    for fig in settings.figures:
        if not has_series(fig):
            continue
        try:
            number = show_frame(fig, figure.model_of(fig), scene.frame_current)
            if number is not None:
                show_solved(fig, number)
        except PhotoPoseError as exc:
            fig.status = str(exc)


# ------------------------------------------------------------------ markers moved by hand
def remember_markers(fig: Any) -> None:
    """Take the figure's markers as they are now as not moved by hand."""
    if fig.photo is not None:
        figure.set_markers_seen(fig, photo_io.marker_spots(fig.photo))


def markers_moved(fig: Any) -> str:
    """After the user moved markers of a posed figure (G, or typed locations): a series keeps
    the corrected points as that frame's keypoints, and the rig is posed again -- a baked series'
    frame keyed again at once.  Returns what the status line says ("" when nothing moved)."""
    photo = fig.photo
    if fig.rig is None or photo is None or photo.name not in fig.id_data.objects:
        return ""
    spots = photo_io.marker_spots(photo)
    before = figure.markers_seen(fig)
    markers = photo_io.markers(photo)
    moved = sorted(j for j, spot in spots.items() if j in before and before[j] != spot and markers[j].select_get())
    if not moved:
        return ""
    figure.set_markers_seen(fig, spots)
    model = figure.model_of(fig)
    if has_series(fig):
        _keep_points(fig, model, {j: photo_io.local_to_pixel(photo, markers[j].location) for j in moved})
    names = ", ".join(j.replace("_", " ") for j in moved)
    message = single.safe_repose(fig)
    return message or f"{names} moved: posed again" + (f"; {fig.status}" if fig.status else "")


def _keep_points(fig: Any, model: Model, points: dict[str, tuple[float, float]]) -> None:
    """Write corrected marker pixels into the series' keypoints of the frame shown."""
    numbers = np.array(fig[FRAMES], dtype=np.int64)
    frame = fig.id_data.frame_current
    i = index_at(fig, numbers, frame)
    if i < 0 or frame - int(scene_frames(fig, numbers)[i]) >= fig.series_step:
        return                               # a gap: no keypoints here to correct
    n = len(model.observed)
    flat = fig[PIXELS]
    for joint, (u, v) in points.items():
        if joint in model.observed:
            at = (i * n + model.observed.index(joint)) * 2
            flat[at], flat[at + 1] = float(u), float(v)


def _marker_moved(depsgraph: Any) -> bool:
    """Whether this update moved a joint marker (the rest of the scene's edits cost nothing here)."""
    for update in getattr(depsgraph, "updates", ()):
        item = update.id
        if update.is_updated_transform and isinstance(item, bpy.types.Object) and \
                photo_io.MARKER_KEY in item.original:
            return True
    return False


@bpy.app.handlers.persistent
def on_depsgraph_update(scene: bpy.types.Scene, depsgraph: Any = None, *_: Any) -> None:
    """Depsgraph handler: markers the user moved re-pose their figure live.  Never raises."""
    settings = getattr(scene, "photo_pose", None)
    if settings is None or not _marker_moved(depsgraph):
        return
    for fig in settings.figures:
        try:
            message = markers_moved(fig)
        except PhotoPoseError as exc:
            message = str(exc)
        if message and fig.status != message:
            fig.status = message


_HANDLERS = ((bpy.app.handlers.frame_change_post, on_frame_change),
             (bpy.app.handlers.depsgraph_update_post, on_depsgraph_update))


def register_handlers() -> None:
    for handlers, handler in _HANDLERS:
        if handler not in handlers:
            handlers.append(handler)


def unregister_handlers() -> None:
    for handlers, handler in reversed(_HANDLERS):
        while handler in handlers:
            handlers.remove(handler)


# ------------------------------------------------------------------ Movie Clip tracks
def tracks_of(clip: bpy.types.MovieClip) -> tuple[dict[str, dict[int, tuple[float, float]]], tuple[int, int]]:
    """The clip's tracks as ``{track name: {frame: (u, v) pixels}}`` (top-left origin, v down)
    and the clip's size.  Disabled (muted) markers are left out."""
    width, height = (int(v) for v in clip.size)
    if width == 0 or height == 0:
        raise InputError(f"movie clip '{clip.name}': its footage cannot be read (missing from disk?)")
    out: dict[str, dict[int, tuple[float, float]]] = {}
    for track in clip.tracking.tracks:
        points = {int(m.frame): (float(m.co[0]) * width, (1.0 - float(m.co[1])) * height)
                  for m in track.markers if not m.mute}
        if points:
            out[track.name] = points
    if not out:
        raise InputError(f"movie clip '{clip.name}' has no tracked markers")
    return out, (width, height)
