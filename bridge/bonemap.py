# SPDX-License-Identifier: GPL-3.0-or-later
"""Driving any armature through a bone map: the figure's map <-> core.bonemap, chains, posing.

The map lives on the figure (``fig.bone_map``: one item per part of the model, its segments
then the human parts of :mod:`core.rigging.body`; ``bone`` empty when unmapped, ``chain`` the
further bones of a spine or neck chain, comma-separated; ``fig.map_root``: the root bone, empty
for none).  A generated humanoid rig without a map on the figure is driven through its own map
(:func:`driving_map`).
Rest data come from ``bone.matrix_local`` (roll included), parents and
``use_connect``; poses are written as ``rotation_quaternion``/``location``,
computed in one parent-first pass by :func:`core.posing.solve` (no per-bone
depsgraph update).  :func:`check_pose` evaluates the armature once and reports
bones that constraints move away from the solved pose.
"""

from __future__ import annotations

import math
from typing import Any

import bpy
import numpy as np

from ..core.rigging import body, bonemap, posing
from ..core.errors import InputError, PhotoPoseError
from . import figure
from .figure import base_model
from ..core.model import Model
from . import rig as rig_io

#: Parts several bones may follow (the panel offers a chain field for them).
CHAIN_PARTS = body.CHAINS
#: A mapped bone whose evaluated direction is further than this from the solve is reported.
FIGHT_DEG = 0.01


def has_map(fig: Any) -> bool:
    return any(item.bone for item in fig.bone_map)


def map_of(fig: Any, model: Model) -> bonemap.BoneMap | None:
    """The figure's map as a validated :class:`core.bonemap.BoneMap`, or None without one."""
    if not has_map(fig):
        return None
    bones: dict[str, Any] = {}
    for item in fig.bone_map:
        if item.bone:
            more = [b.strip() for b in item.chain.split(",") if b.strip()]
            bones[item.segment] = [item.bone, *more] if more else item.bone
    data: dict[str, Any] = {"model": model.name, "family": fig.map_family or "custom", "bones": bones}
    if fig.map_root:
        data["root"] = {"bone": fig.map_root}
    return bonemap.BoneMap.from_dict(data, model, source="the figure's bone map")


def driving_map(fig: Any, rig: Any, model: Model) -> bonemap.BoneMap | None:
    """The map ``rig`` is driven through: the figure's, else a generated humanoid's own; None for
    a generated per-segment rig (posed bone by bone)."""
    found = map_of(fig, model) if fig is not None else None
    return found if found is not None else rig_io.own_map(rig, model)


def resting(model: Model, bone_map: bonemap.BoneMap | None = None) -> str:
    """``"at rest: head, left hand, ... (why)"``: the parts without keypoints (of those ``bone_map``
    maps, when given), or ""."""
    parts = body.body(model).parts
    resting_ = [name for name, part in parts.items() if part.kind == body.REST
                and (bone_map is None or name in bone_map.bones)]
    if not resting_:
        return ""
    why = "; ".join(sorted({parts[p].why for p in resting_ if parts[p].why}))
    return f"at rest: {', '.join(p.replace('_', ' ') for p in resting_)} ({why})"


def resting_note(fig: Any) -> str:
    """What a rig keeps at rest for the figure's model (parts without keypoints), for the panel
    ("" when there is none, or no model to read)."""
    try:
        return resting(base_model(fig))
    except PhotoPoseError:
        return ""


def forget_map(fig: Any, model: Model) -> None:
    """Drop the figure's bone map, the warnings about its rig and the rig's size note (the rig
    is then a generated one, driven by itself)."""
    write_map(fig, model, None)
    fig.bone_map.clear()
    figure.set_rig_warnings(fig, [])
    figure.set_rig_size(fig, "")


def write_map(fig: Any, model: Model, bone_map: bonemap.BoneMap | None) -> None:
    """Show ``bone_map`` in the figure's map list (one row per part); None clears it."""
    fig.bone_map.clear()
    for part in body.body(model).parts:
        item = fig.bone_map.add()
        item.segment = part
        item["bone"] = bone_map.bones.get(part, "") if bone_map else ""  # raw: no update callbacks
        item["chain"] = ", ".join(bone_map.chains.get(part, ())) if bone_map else ""
    fig["map_root"] = bone_map.root.bone if bone_map and bone_map.root else ""
    fig["map_family"] = bone_map.family if bone_map else ""


def armature(rig: bpy.types.Object) -> tuple[list[str], list[str | None], np.ndarray, list[bool]]:
    """``(names, parent names, rest matrices (N, 4, 4), connected)`` of an armature object."""
    if rig is None or rig.type != "ARMATURE":
        raise InputError(f"object '{getattr(rig, 'name', '?')}' is not an armature")
    bones = rig.data.bones
    names = [b.name for b in bones]
    parents = [b.parent.name if b.parent else None for b in bones]
    rest = np.array([np.array(b.matrix_local) for b in bones]).reshape(len(names), 4, 4)
    connected = [bool(b.use_connect) for b in bones]
    return names, parents, rest, connected


def rest_joints(rig: bpy.types.Object, model: Model, bone_map: bonemap.BoneMap) -> dict[str, np.ndarray]:
    """The model's joints at rest, in armature space, read from the mapped bones."""
    bones = rig.data.bones
    bone_map.check_bones([b.name for b in bones], rig.name)
    names = bone_map.all_bones()
    heads = {name: np.array(bones[name].head_local) for name in names}
    tails = {name: np.array(bones[name].tail_local) for name in names}
    return bonemap.rest_joints(model, bone_map, heads, tails)


def chain(rig: bpy.types.Object, model: Model, bone_map: bonemap.BoneMap) -> posing.Chain:
    """The :class:`core.posing.Chain` of ``rig`` driven through ``bone_map``."""
    names, parents, rest, connected = armature(rig)
    bone_map.check_bones(names, rig.name)
    return posing.mapped_chain(model, bone_map, names, parents, rest, connected, rest_joints(rig, model, bone_map))


def posed_joints(rig: bpy.types.Object, model: Model, bone_map: bonemap.BoneMap | None = None
                 ) -> dict[str, np.ndarray]:
    """World positions of the model's joints on the posed (evaluated) ``rig``, read from its bones
    as :func:`core.rigging.bonemap.rest_joints` reads the rest pose: through ``bone_map`` (default:
    the rig's own map, for a generated humanoid), or one bone per segment for a per-segment rig."""
    bone_map = bone_map if bone_map is not None else rig_io.own_map(rig, model)
    to_world = rig.matrix_world
    pose_bones = rig.pose.bones
    if bone_map is None:
        out: dict[str, np.ndarray] = {}
        for seg in model.tree:
            pb = pose_bones[seg.name]
            out[seg.a], out[seg.b] = np.array(to_world @ pb.head), np.array(to_world @ pb.tail)
        return out
    names = bone_map.all_bones()
    heads = {n: np.array(to_world @ pose_bones[n].head) for n in names}
    tails = {n: np.array(to_world @ pose_bones[n].tail) for n in names}
    return bonemap.rest_joints(model, bone_map, heads, tails, at_rest=False)


def rig_height(rig: bpy.types.Object, model: Model, bone_map: bonemap.BoneMap) -> float:
    """The character's height in metres for the model (object scale included): the model's height
    times the rig's size per model unit (:func:`core.rigging.bonemap.rig_scale`).  It sizes the
    photo so that the character stands in register; the reconstruction keeps the model's lengths."""
    per_unit = bonemap.rig_scale(model, rest_joints(rig, model, bone_map))
    scale = float(np.mean(np.abs(np.array(rig.matrix_world.to_scale()))))
    return model.figure_height * per_unit * scale


def warnings(rig: bpy.types.Object, bone_map: bonemap.BoneMap) -> list[str]:
    """What will keep the pose from showing as solved: non-uniform object scale, constraints on
    mapped bones."""
    out = []
    scale = np.abs(np.array(rig.matrix_world.to_scale()))
    if scale.max() - scale.min() > 1e-6 * scale.max():
        out.append(f"armature '{rig.name}' has non-uniform scale ({', '.join(f'{v:.4g}' for v in scale)}): "
                   f"directions are kept but lengths and twist are sheared; apply the scale (Ctrl+A)")
    for bone in bone_map.all_bones():
        active = [c for c in rig.pose.bones[bone].constraints if c.enabled and c.influence > 0]
        if active:
            out.append(f"bone '{bone}' has constraints ({', '.join(c.type for c in active)}) that may override "
                       f"the pose")
    return out


def local_targets(rig: bpy.types.Object, model: Model, world: dict[str, Any]) -> np.ndarray:
    """World joint positions (name -> Vector) as armature-space targets ``(1, J, 3)``."""
    inverse = np.array(rig.matrix_world.inverted())
    points = np.array([tuple(world[name]) for name in model.joints], dtype=float)
    return (points @ inverse[:3, :3].T + inverse[:3, 3])[None]


def write_pose(rig: bpy.types.Object, chain_: posing.Chain, quats: np.ndarray, locs: np.ndarray) -> None:
    """Set the chain's bones to the bases of one frame (``quats (B, 4)``, ``locs (B, 3)``)."""
    pose_bones = rig.pose.bones
    for b, name in enumerate(chain_.names):
        pb = pose_bones[name]
        pb.rotation_mode = "QUATERNION"
        pb.rotation_quaternion = tuple(float(v) for v in quats[b])
        pb.location = tuple(float(v) for v in locs[b]) if not chain_.connected[b] else (0.0, 0.0, 0.0)
        pb.scale = (1.0, 1.0, 1.0)


def use_fk(rig: bpy.types.Object, bone_map: bonemap.BoneMap) -> list[str]:
    """A generated Rigify rig's controls follow their parents only when Rigify's switches say so:
    a limb follows its FK controls with ``IK_FK`` = 1 on the limb's ``*_parent`` bone (Rigify's
    default is 0, IK); the head and neck turn with the spine with the torso's ``head_follow``
    and ``neck_follow`` = 1 (defaults 0 and 0.5: the head keeps the torso's rotation whatever
    the spine does).  Set them where the bones they govern are driven.  Returns the switches
    set."""
    switched = []
    pose_bones = rig.pose.bones

    def switch(bone: Any, key: str) -> None:
        if bone is not None and key in bone.keys() and bone[key] != 1.0:
            bone[key] = 1.0
            switched.append(f"{bone.name}[{key}]")

    for bone in bone_map.all_bones():
        if "_fk." not in bone:
            continue
        base, side = bone.rsplit("_fk.", 1)
        switch(pose_bones.get(f"{base}_parent.{side}"), "IK_FK")
    if bone_map.root is not None and "head" in bone_map.all_bones():
        torso = pose_bones.get(bone_map.root.bone)
        switch(torso, "head_follow")
        switch(torso, "neck_follow")
    if switched:
        rig.update_tag()
    return switched


def pose(rig: bpy.types.Object, model: Model, bone_map: bonemap.BoneMap, world: dict[str, Any]) -> posing.Chain:
    """Pose ``rig`` through ``bone_map`` onto world joint targets (name -> position)."""
    use_fk(rig, bone_map)
    chain_ = chain(rig, model, bone_map)
    quats, locs = posing.solve(chain_, local_targets(rig, model, world))
    write_pose(rig, chain_, quats[0], locs[0])
    return chain_


def check_pose(context: bpy.types.Context, rig: bpy.types.Object, model: Model, bone_map: bonemap.BoneMap,
               world: dict[str, Any]) -> list[str]:
    """Evaluate the armature once and name every driven bone whose axis ends up more than
    :data:`FIGHT_DEG` from the solved pose (constraints, drivers, locks...)."""
    chain_ = chain(rig, model, bone_map)
    quats, locs = posing.solve(chain_, local_targets(rig, model, world))
    solved = posing.pose_matrices(chain_, quats, locs)[0]
    context.view_layer.update()
    part_of = {bone: part for part in bone_map.bones for bone in bone_map.bones_of(part)}
    out = []
    for b, bone in enumerate(chain_.names):
        if chain_.mode[b] == posing.PASSIVE or bone not in part_of:
            continue
        pb = rig.pose.bones[bone]
        got = np.array(pb.matrix, dtype=float)[:3, 1]
        angle = angle_deg(got, solved[b, :3, 1])
        if angle > FIGHT_DEG:
            names = [c.type for c in pb.constraints if c.enabled and c.influence > 0]
            why = f"constraints {', '.join(names)}" if names else "constraints or drivers on its parents"
            out.append(f"bone '{bone}' ({part_of[bone]}) is {angle:.3g} deg off its segment: {why} fight the pose")
    return out


def angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    """The angle between two vectors in degrees, accurate near 0 (``atan2`` of the cross and dot
    products in float64: ``acos`` of a float32-rounded dot product cannot resolve below ~0.02 deg)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return math.degrees(math.atan2(float(np.linalg.norm(np.cross(a, b))), float(a @ b)))


def detect(rig: bpy.types.Object, model: Model) -> bonemap.Detection:
    names, parents, _, _ = armature(rig)
    return bonemap.detect(model, names, parents)
