# SPDX-License-Identifier: GPL-3.0-or-later
"""Driving any armature through a bone map: the figure's map <-> core.bonemap, chains, posing.

The map lives on the figure (``fig.bone_map``: one item per model tree segment,
``bone`` empty when unmapped; ``fig.map_root``: the root bone, empty for none).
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

from ..core.rigging import bonemap, posing
from ..core.errors import InputError
from ..core.model import Model

#: A mapped bone whose evaluated direction is further than this from the solve is reported.
FIGHT_DEG = 0.01


def has_map(fig: Any) -> bool:
    return any(item.bone for item in fig.bone_map)


def map_of(fig: Any, model: Model) -> bonemap.BoneMap | None:
    """The figure's map as a validated :class:`core.bonemap.BoneMap`, or None without one."""
    if not has_map(fig):
        return None
    data: dict[str, Any] = {"model": model.name, "family": fig.map_family or "custom",
                            "bones": {item.segment: item.bone for item in fig.bone_map if item.bone}}
    if fig.map_root:
        data["root"] = {"bone": fig.map_root}
    return bonemap.BoneMap.from_dict(data, model, source="the figure's bone map")


def write_map(fig: Any, model: Model, bone_map: bonemap.BoneMap | None) -> None:
    """Show ``bone_map`` in the figure's map list (one row per tree segment); None clears it."""
    fig.bone_map.clear()
    for seg in model.tree:
        item = fig.bone_map.add()
        item.segment = seg.name
        item["bone"] = bone_map.bones.get(seg.name, "") if bone_map else ""  # raw: no update callbacks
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
    heads = {name: np.array(bones[name].head_local) for name in bone_map.bones.values()}
    tails = {name: np.array(bones[name].tail_local) for name in bone_map.bones.values()}
    return bonemap.rest_joints(model, bone_map, heads, tails)


def chain(rig: bpy.types.Object, model: Model, bone_map: bonemap.BoneMap) -> posing.Chain:
    """The :class:`core.posing.Chain` of ``rig`` driven through ``bone_map``."""
    names, parents, rest, connected = armature(rig)
    bone_map.check_bones(names, rig.name)
    return posing.mapped_chain(model, bone_map, names, parents, rest, connected, rest_joints(rig, model, bone_map))


def rig_lengths(rig: bpy.types.Object, model: Model, bone_map: bonemap.BoneMap) -> tuple[dict[str, float], float]:
    """The model's relative lengths read from the rig, and the rig's world height for the model
    (the model's height in metres once its units are the rig's, object scale included)."""
    lengths, per_unit = bonemap.rig_lengths(model, rest_joints(rig, model, bone_map))
    scale = float(np.mean(np.abs(np.array(rig.matrix_world.to_scale()))))
    return lengths, model.figure_height * per_unit * scale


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
    """A generated Rigify rig's limbs follow their FK controls only with ``IK_FK`` = 1 on the
    limb's ``*_parent`` bone (Rigify's default is 0, IK): set it where an FK control is mapped.
    Returns the bones switched."""
    switched = []
    pose_bones = rig.pose.bones
    for bone in bone_map.bones.values():
        if not bone or "_fk." not in bone:
            continue
        base, side = bone.rsplit("_fk.", 1)
        parent = pose_bones.get(f"{base}_parent.{side}")
        if parent is not None and "IK_FK" in parent.keys() and parent["IK_FK"] != 1.0:
            parent["IK_FK"] = 1.0
            switched.append(parent.name)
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
    """Evaluate the armature once and name every mapped bone that ends up more than
    :data:`FIGHT_DEG` from its reconstructed segment (constraints, drivers, locks...)."""
    context.view_layer.update()
    out = []
    to_world = rig.matrix_world
    for segment, bone in bone_map.bones.items():
        seg = model.segment(segment)
        pb = rig.pose.bones[bone]
        got = np.array(to_world @ pb.tail, dtype=float) - np.array(to_world @ pb.head, dtype=float)
        want = np.array(tuple(world[seg.b]), dtype=float) - np.array(tuple(world[seg.a]), dtype=float)
        angle = angle_deg(got, want)
        if angle > FIGHT_DEG:
            names = [c.type for c in pb.constraints if c.enabled and c.influence > 0]
            why = f"constraints {', '.join(names)}" if names else "constraints or drivers on its parents"
            out.append(f"bone '{bone}' ({segment}) is {angle:.3g} deg off its segment: {why} fight the pose")
    return out


def angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    """The angle between two vectors in degrees, accurate near 0 (``atan2`` of the cross and dot
    products in float64: ``acos`` of a float32-rounded dot product cannot resolve below ~0.02 deg)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return math.degrees(math.atan2(float(np.linalg.norm(np.cross(a, b))), float(a @ b)))


def detect(rig: bpy.types.Object, model: Model) -> bonemap.Detection:
    names, parents, _, _ = armature(rig)
    return bonemap.detect(model, names, parents)
