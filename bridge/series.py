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

from dataclasses import dataclass
from typing import Any, Iterator

import bpy
import numpy as np

from ..core.rigging import posing
from ..core.series import smoothing
from ..core.errors import InputError
from ..core.keypoints import KeypointSeries
from ..core.model import Model
from ..core.series.sequence import Series
from . import anim
from . import photo as photo_io
from . import rig as rig_io

FRAMES, PIXELS, CONFIDENCE = "series_frames", "series_pixels", "series_confidence"


# ------------------------------------------------------------------ stored keypoints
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
    if frame - int(fig.series_start + (numbers[i] - numbers[0]) * fig.series_step) >= fig.series_step:
        row[:] = np.nan  # a gap in the keypoints: the markers hide, nothing is invented
    _show_photo(fig, i, int(numbers[i]), frame)
    for joint, marker in photo_io.markers(photo).items():
        if joint not in model.observed:
            continue
        u, v = row[model.observed.index(joint)]
        missing = u != u
        if not missing:
            local = photo_io.pixel_to_local(photo, float(u), float(v))
            marker.location.x, marker.location.y = local.x, local.y
        marker.hide_viewport = bool(missing)  # not numpy.bool: Blender 5.2 refuses it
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
    item = photos[min(index, len(photos) - 1)]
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


# ------------------------------------------------------------------ world targets
@dataclass(frozen=True)
class Stage:
    """Where reconstructed joints go in the world.

    With a ``photo`` they sit in front of it as for a single photo (each joint on
    the ray through its pixel, sized for the photo's current scale).  Without one
    (the batch command), the camera looks along +Y: camera x -> world X,
    camera y -> world Z, toward the camera -> -Y, in metres for ``height_m``.
    """

    height_m: float
    photo: Any = None
    depth: float = 0.0
    root_motion: bool = True
    ground: float | None = None


def targets(model: Model, result: Series, stage: Stage) -> np.ndarray:
    """World positions ``(F, J, 3)`` of the series' joints on ``stage``."""
    joints = result.joints
    s = result.s[:, None]
    root = model.joint_index(model.root)
    if stage.photo is not None:
        width, height = photo_io.image_size(stage.photo)
        longer = float(max(width, height))
        local = np.stack([(s * joints[..., 0] - width / 2) / longer,
                          (s * joints[..., 1] + height / 2) / longer,
                          s * joints[..., 2] / longer + stage.depth], -1)
        matrix = np.array(stage.photo.matrix_world)
        world = local @ matrix[:3, :3].T + matrix[:3, 3]
    else:
        k = stage.height_m / model.figure_height
        world = k * np.stack([joints[..., 0], -joints[..., 2], joints[..., 1]], -1)
        world -= world[:1, root] * np.array([1.0, 1.0, 0.0])       # first frame's root over the origin
        world[..., 2] -= world[0, :, 2].min()                         # first frame's lowest joint on z = 0
    if not stage.root_motion:
        world -= (world[:, root:root + 1] - world[:1, root:root + 1])
    if stage.ground is not None:
        world[..., 2] += stage.ground - world[..., 2].min(axis=1, keepdims=True)
    return world


# ------------------------------------------------------------------ the rig
def chain_of(rig: bpy.types.Object, model: Model, bone_map: Any = None) -> posing.Chain:
    """The :class:`core.posing.Chain` of a generated rig of ``model``, or of any armature
    driven through ``bone_map`` (a :class:`core.bonemap.BoneMap`)."""
    if bone_map is not None:
        from . import bonemap as bonemap_io

        return bonemap_io.chain(rig, model, bone_map)
    rig_io.check_rig(rig, model)
    bones = rig.data.bones
    rest = np.array([np.array(bones[seg.name].matrix_local) for seg in model.tree])
    connected = np.array([bones[seg.name].use_connect for seg in model.tree])
    rest_joints = np.zeros((len(model.joints), 3))
    for k, seg in enumerate(model.tree):
        rest_joints[model.seg_a[k]] = np.array(bones[seg.name].head_local)
        rest_joints[model.seg_b[k]] = np.array(bones[seg.name].tail_local)
    return posing.model_chain(model, rest, rest_joints, connected)


def bake_steps(rig: bpy.types.Object, model: Model, frames: np.ndarray, world: np.ndarray,
               smooth: float = 0.0, bone_map: Any = None) -> Iterator[tuple[str, int, int]]:
    """Generator: pose ``rig`` at scene ``frames`` from world targets ``(F, J, 3)`` and key it.

    With a ``bone_map`` any armature is driven: its mapped and root bones are keyed,
    the bones between them are set to their rest pose relative to their parents.
    Yields ``(stage, done, total)``; the scene changes only in the last step.
    Returns the number of keys written.
    """
    if smooth:
        world = smoothing.gaussian(world, frames, smooth)
    chain = chain_of(rig, model, bone_map)
    if bone_map is not None:
        from . import bonemap as bonemap_io

        bonemap_io.use_fk(rig, bone_map)  # a Rigify rig's limbs follow the FK controls keyed here
    inverse = np.array(rig.matrix_world.inverted())
    local = world @ inverse[:3, :3].T + inverse[:3, 3]
    yield "pose", 0, len(frames)
    quats, locs = posing.solve(chain, local)
    quats = posing.continuous(quats)
    yield "pose", len(frames), len(frames)
    curves, columns = [], []
    for b, name in enumerate(chain.names):
        if chain.mode[b] == posing.PASSIVE:
            continue
        path = f'pose.bones["{bpy.utils.escape_identifier(name)}"]'
        for i in range(4):
            curves.append(anim.Curve(path + ".rotation_quaternion", i, name))
            columns.append(quats[:, b, i])
        if not chain.connected[b]:
            for i in range(3):
                curves.append(anim.Curve(path + ".location", i, name))
                columns.append(locs[:, b, i])
    pose_bones = rig.pose.bones
    for b, name in enumerate(chain.names):
        pose_bones[name].rotation_mode = "QUATERNION"
        if chain.mode[b] == posing.PASSIVE:
            pose_bones[name].rotation_quaternion = (1.0, 0.0, 0.0, 0.0)
            pose_bones[name].location = (0.0, 0.0, 0.0)
            pose_bones[name].scale = (1.0, 1.0, 1.0)
    if bone_map is None:
        for pose_bone in pose_bones:
            pose_bone.rotation_mode = "QUATERNION"
    keys = anim.write(rig, curves, frames, np.stack(columns, -1), f"{rig.name}Action")
    yield "keys", len(frames), len(frames)
    return keys


def bake(rig: bpy.types.Object, model: Model, frames: np.ndarray, world: np.ndarray,
         smooth: float = 0.0, bone_map: Any = None) -> int:
    """:func:`bake_steps` run to the end."""
    gen = bake_steps(rig, model, frames, world, smooth, bone_map)
    while True:
        try:
            next(gen)
        except StopIteration as stop:
            return stop.value


# ------------------------------------------------------------------ scrubbing
@bpy.app.handlers.persistent
def on_frame_change(scene: bpy.types.Scene, *_: Any) -> None:
    """Frame-change handler: every figure with a series shows the current frame's markers,
    photo, near ends and ``s``.  Never raises (a broken figure is left as it is)."""
    from ..core.errors import PhotoPoseError
    from . import state

    settings = getattr(scene, "photo_pose", None)
    if settings is None:
        return
    for fig in settings.figures:
        if not has_series(fig):
            continue
        try:
            number = show_frame(fig, state.model_of(fig), scene.frame_current)
            if number is not None:
                state.show_solved(fig, number)
        except PhotoPoseError as exc:
            fig.status = str(exc)


def register_handlers() -> None:
    if on_frame_change not in bpy.app.handlers.frame_change_post:
        bpy.app.handlers.frame_change_post.append(on_frame_change)


def unregister_handlers() -> None:
    while on_frame_change in bpy.app.handlers.frame_change_post:
        bpy.app.handlers.frame_change_post.remove(on_frame_change)


# ------------------------------------------------------------------ export
def export(context: bpy.types.Context, rig: bpy.types.Object, path: str, kind: str,
           frame_start: int, frame_end: int) -> None:
    """Write ``rig``'s animation with Blender's own BVH or FBX exporter."""
    import os

    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise InputError(f"{path}: folder {folder} does not exist")
    scene = context.scene
    with context.temp_override(active_object=rig, object=rig, selected_objects=[rig],
                               selected_editable_objects=[rig]):
        if kind == "BVH":
            result = bpy.ops.export_anim.bvh(filepath=path, frame_start=frame_start, frame_end=frame_end,
                                             rotate_mode="NATIVE", root_transform_only=False)
        elif kind == "FBX":
            previous = [o for o in scene.objects if o.select_get()]
            for o in previous:
                o.select_set(False)
            rig.select_set(True)
            try:
                result = bpy.ops.export_scene.fbx(filepath=path, use_selection=True, object_types={"ARMATURE"},
                                                  bake_anim=True, add_leaf_bones=False,
                                                  bake_anim_use_all_actions=False, bake_anim_use_nla_strips=False)
            finally:
                rig.select_set(False)
                for o in previous:
                    o.select_set(True)
        else:
            raise InputError(f"unknown export format {kind!r}: BVH or FBX")
    if "FINISHED" not in result or not os.path.isfile(path):
        raise InputError(f"{path}: Blender's {kind} exporter did not write the file")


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
