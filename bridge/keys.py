# SPDX-License-Identifier: GPL-3.0-or-later
"""Keys from world targets: where reconstructed joints go in the world (:class:`Stage`,
:func:`targets`), the rig posed onto them and keyed (:func:`bake_steps`), and a hand edit on a
baked series keyed again at once (:func:`rekey`): the edited frame, and its neighbours when the
series was smoothed.  The batch, the panel's bake and the live edits share these steps."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Iterator

import bpy
import numpy as np

from ..core.model import Model
from ..core.rigging import posing
from ..core.series import smoothing
from ..core.series.progress import run
from ..core.series.sequence import Series
from . import anim
from . import bonemap as bonemap_io
from . import figure
from . import photo as photo_io
from . import rig as rig_io


@dataclass(frozen=True)
class Stage:
    """Where reconstructed joints go in the world.

    With a ``photo`` they sit in front of it as for a single photo (each joint on
    the ray through its pixel, sized for the photo's current scale; through a
    perspective photo's camera when the series has a focal length,
    :func:`bridge.photo.perspective_local`).  Without one (the batch command), the
    camera looks along +Y: camera x -> world X, camera y -> world Z, toward the
    camera -> -Y, in metres for ``height_m``.
    """

    height_m: float
    photo: Any = None
    depth: float = 0.0
    root_motion: bool = True
    ground: float | None = None
    #: a perspective photo's distance from its camera, model units (:func:`bridge.single.photo_distance`)
    photo_distance: float = 0.0


def targets(model: Model, result: Series, stage: Stage) -> np.ndarray:
    """World positions ``(F, J, 3)`` of the series' joints on ``stage``."""
    joints = result.joints
    s = result.s[:, None]
    root = model.joint_index(model.root)
    if result.depth is not None:            # perspective: the pinhole camera's frame
        joints = joints.copy()
        joints[..., 2] -= result.depth[:, None]
    if stage.photo is not None and result.focal is not None:
        local = photo_io.perspective_local(stage.photo, joints, result.focal, stage.photo_distance)
        matrix = np.array(stage.photo.matrix_world)
        world = local @ matrix[:3, :3].T + matrix[:3, 3]
    elif stage.photo is not None:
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


def chain_of(rig: bpy.types.Object, model: Model, bone_map: Any = None) -> posing.Chain:
    """The :class:`core.posing.Chain` of a generated rig of ``model``, or of any armature
    driven through ``bone_map`` (a :class:`core.bonemap.BoneMap`)."""
    bone_map = bone_map if bone_map is not None else rig_io.own_map(rig, model)
    if bone_map is not None:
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


def _lowest(rig: bpy.types.Object, chain: posing.Chain, quats: np.ndarray, locs: np.ndarray) -> np.ndarray:
    """The world height ``(F,)`` of the lowest bone head or tail of the posed chain."""
    mats = posing.pose_matrices(chain, quats, locs)
    lengths = np.array([rig.data.bones[name].length for name in chain.names])
    points = np.concatenate([mats[..., :3, 3], mats[..., :3, 3] + mats[..., :3, 1] * lengths[None, :, None]], 1)
    to_world = np.array(rig.matrix_world)
    return (points @ to_world[:3, :3].T + to_world[:3, 3])[..., 2].min(axis=1)


def bake_steps(rig: bpy.types.Object, model: Model, frames: np.ndarray, world: np.ndarray,
               smooth: float = 0.0, bone_map: Any = None, ground: float | None = None,
               keep_signs: bool = False) -> Iterator[tuple[str, int, int]]:
    """Generator: pose ``rig`` at scene ``frames`` from world targets ``(F, J, 3)`` and key it.

    With a ``bone_map`` any armature is driven: its mapped and root bones are keyed,
    the bones between them are set to their rest pose relative to their parents.
    With ``ground`` the whole pose moves up or down, frame by frame, so that the rig's lowest
    bone (a foot or toe at rest, the character's own lengths) touches that height.
    With ``keep_signs`` (keying a window of an existing bake again) each rotation's sign agrees
    with the key it replaces (:func:`core.rigging.posing.align_signs`).
    Yields ``(stage, done, total)``; the scene changes only in the last step.
    Returns the number of keys written.
    """
    if smooth:
        world = smoothing.gaussian(world, frames, smooth)
    bone_map = bone_map if bone_map is not None else rig_io.own_map(rig, model)
    chain = chain_of(rig, model, bone_map)
    if bone_map is not None:
        bonemap_io.use_fk(rig, bone_map)  # a Rigify rig's limbs follow the FK controls keyed here
    inverse = np.array(rig.matrix_world.inverted())
    local = world @ inverse[:3, :3].T + inverse[:3, 3]
    yield "pose", 0, len(frames)
    quats, locs = posing.solve(chain, local)
    if ground is not None:      # translating every target translates the pose: solve once more
        lift = ground - _lowest(rig, chain, quats, locs)
        local = local + (lift[:, None, None] * inverse[:3, 2][None, None, :])
        quats, locs = posing.solve(chain, local)
    quats = posing.continuous(quats)
    if keep_signs:
        quats = posing.align_signs(quats, _keyed_rotations(rig, chain.names, frames))
    yield "pose", len(frames), len(frames)
    curves, columns = [], []
    for b, name in enumerate(chain.names):
        if chain.mode[b] == posing.PASSIVE:
            continue
        path = _path(name)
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


def _path(name: str) -> str:
    return f'pose.bones["{bpy.utils.escape_identifier(name)}"]'


def _keyed_rotations(rig: bpy.types.Object, names: list[str], frames: np.ndarray) -> np.ndarray:
    """The rig's keyed rotation quaternions ``(F, B, 4)`` at ``frames``, NaN where a bone has no key
    there."""
    keyed = anim.keys(rig)
    out = np.full((len(frames), len(names), 4), np.nan)
    for b, name in enumerate(names):
        for i in range(4):
            co = keyed.get((_path(name) + ".rotation_quaternion", i))
            if co is None or not len(co):
                continue
            at = np.clip(np.searchsorted(co[:, 0], frames - 0.25), 0, len(co) - 1)
            hit = np.abs(co[at, 0] - frames) < 0.5
            out[hit, b, i] = co[at[hit], 1]
    return out


def bake(rig: bpy.types.Object, model: Model, frames: np.ndarray, world: np.ndarray,
         smooth: float = 0.0, bone_map: Any = None, ground: float | None = None) -> int:
    """:func:`bake_steps` run to the end."""
    return run(bake_steps(rig, model, frames, world, smooth, bone_map, ground))


# ------------------------------------------------------------------ a hand edit on a baked series
def store_bake(fig: Any, world: np.ndarray, result: Series, stage: Stage, smooth: float,
               frame_start: int, frame_step: int) -> None:
    """Keep on the figure what :func:`rekey` needs to key a frame of this bake again: the world
    targets before smoothing and how they were placed (beside the solved frames' choices)."""
    fig[figure.SOLVED_WORLD] = np.asarray(world, dtype=float).ravel().tolist()
    fig[figure.SOLVED_STAGE] = {
        "depth": float(stage.depth), "photo_distance": float(stage.photo_distance),
        "root_motion": bool(stage.root_motion), "ground": stage.ground is not None, "smooth": float(smooth),
        "frame_start": int(frame_start), "frame_step": int(frame_step),
        "lengths": {seg.name: float(seg.length) for seg in result.model.tree}}


def _stage(fig: Any) -> dict | None:
    stage = fig.get(figure.SOLVED_STAGE)
    if stage is None or figure.SOLVED_WORLD not in fig.keys() or figure.SOLVED_FRAMES not in fig.keys():
        return None
    return stage.to_dict()


def has_bake(fig: Any) -> bool:
    """Whether the figure's series is baked (its photo and camera are placed for its keys)."""
    return _stage(fig) is not None


def baked_number(fig: Any, frame: int) -> int | None:
    """The keypoint frame a baked series shows at scene ``frame`` when a hand edit there can be
    keyed at once (the rig is still in the scene and animated); None otherwise."""
    stage = _stage(fig)
    rig = fig.rig
    if stage is None or rig is None or rig.name not in fig.id_data.objects or not anim.curves(rig):
        return None
    solved = np.array(fig[figure.SOLVED_FRAMES], dtype=np.int64)
    first = int(fig[figure.SERIES_FRAMES][0]) if figure.SERIES_FRAMES in fig.keys() else int(solved[0])
    scene = stage["frame_start"] + (solved - first) * stage["frame_step"]
    i = int(np.searchsorted(scene, frame, side="right")) - 1
    if i < 0 or frame - scene[i] >= stage["frame_step"]:
        return None
    return int(solved[i])


def solved_model(fig: Any, model: Model) -> Model:
    """``model`` with the relative lengths the baked series was solved with (the subject's,
    when estimated): a frame keyed again must be solved as the others were."""
    stage = _stage(fig)
    lengths = stage["lengths"] if stage else {}
    if not lengths or all(abs(lengths.get(seg.name, seg.length) - seg.length) <= 1e-9 * seg.length
                          for seg in model.tree):
        return model
    known = {seg.name for seg in model.tree}
    return figure.with_lengths(model, tuple(sorted((name, round(float(value), 9))
                                                   for name, value in lengths.items() if name in known)))


def edit_frame(fig: Any, number: int, result: Any) -> str:
    """A hand edit on keypoint frame ``number`` of a baked series, ``result`` its reconstruction
    now (from the figure's near ends and ``s``): keep what the user set that differs from the
    series' own choice as an
    override (and forget overrides that equal it), key that frame again -- and its neighbours the
    series' smoothing blends it into -- and show the keys.  Returns what the status line says."""
    model = result.model
    solved = np.array(fig[figure.SOLVED_FRAMES], dtype=np.int64)
    k = int(np.searchsorted(solved, number))
    count = len(model.tree)
    own_near = np.array(fig[figure.SOLVED_NEAR][k * count:(k + 1) * count], dtype=bool)
    # the near ends the user set (the solve may settle a hidden joint's segments otherwise)
    near = figure.near_flags(fig, model)
    for j, seg in enumerate(model.tree):
        if bool(near[j]) != bool(own_near[j]):
            figure.set_override(fig, number, "near", seg.name, float(near[j]))
        else:
            figure.clear_override(fig, number, "near", seg.name)
    # the s the user set (a flip that needs a larger s is not an s set by hand: the bake raises
    # it too), kept never below this frame's s_min (the next bake could not honour it)
    low = float(result.s_min[0])
    own_s, s = max(float(fig[figure.SOLVED_S][k]), low), max(float(fig.get(figure.S_VALUE, result.s[0])), low)
    if abs(s - own_s) > 1e-6 * own_s:
        figure.set_override(fig, number, "s", "", s)
    else:
        figure.clear_override(fig, number, "s", "")
    first, last = rekey(fig, k, result)
    anim.show(fig.rig, fig.id_data.frame_current)
    frames = f"scene frame {first}" if first == last else f"scene frames {first}-{last}"
    hand = sum(1 for o in fig.overrides if o.number == number)
    return (f"keyed again at once: {frames}" + (f" ({hand} set by hand on keypoint frame {number})" if hand
                                                else " (the series' own choice)"))


def rekey(fig: Any, k: int, result: Any) -> tuple[int, int]:
    """Key solved frame ``k`` of the figure's baked series again from ``result`` (one frame's
    reconstruction), placed as the bake placed it; with smoothing, every frame whose smoothed
    targets change with it.  Returns the first and last scene frames keyed."""
    stage = _stage(fig)
    model = result.model
    solved = np.array(fig[figure.SOLVED_FRAMES], dtype=np.int64)
    world = np.array(fig[figure.SOLVED_WORLD], dtype=float).reshape(len(solved), len(model.joints), 3)
    place = Stage(0.0, photo=figure.photo_of(fig), depth=stage["depth"], photo_distance=stage["photo_distance"])
    here = targets(model, result, place)[0]
    root = model.joint_index(model.root)
    if not stage["root_motion"]:
        here -= here[root] - world[0, root]
    if stage["ground"]:
        here[:, 2] -= here[:, 2].min()
    first = int(fig[figure.SERIES_FRAMES][0]) if figure.SERIES_FRAMES in fig.keys() else int(solved[0])
    frames = stage["frame_start"] + (solved - first) * stage["frame_step"]
    before = smoothing.gaussian(world, frames, stage["smooth"])
    world[k] = here
    after = smoothing.gaussian(world, frames, stage["smooth"])
    changed = np.flatnonzero(np.abs(after - before).max(axis=(1, 2)) > 1e-9 * model.figure_height)
    lo, hi = (int(changed.min()), int(changed.max())) if len(changed) else (k, k)
    rig = fig.rig
    run(bake_steps(rig, model, frames[lo:hi + 1], after[lo:hi + 1], 0.0, bonemap_io.map_of(fig, model),
                   0.0 if stage["ground"] else None, keep_signs=True))
    size = here.size                     # only the edited frame's targets changed: write that row
    fig[figure.SOLVED_WORLD][k * size:(k + 1) * size] = world[k].ravel().tolist()
    return int(frames[lo]), int(frames[hi])
