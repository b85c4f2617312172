# SPDX-License-Identifier: GPL-3.0-or-later
"""A generated armature for a model, posed from the core's reconstruction.

A human model (one with body roles, :func:`core.rigging.humanoid.is_human`) gets a humanoid rig
(:mod:`core.rigging.humanoid`: hips, spine, neck, head, clavicles, arms, hands, legs, feet,
toes), driven like any character through its own bone map (:func:`own_map`, the family
``generated``).  Any other model gets one bone per tree segment (named after it), head at joint
``a``, tail at joint ``b``.  Both are built in an upright rest pose at the requested real height
(figure facing -Y, its left toward +X, up +Z).  Posing the per-segment rig writes pose-bone
rotations (``matrix_basis``), composed parent-first in armature space from
each bone's rest matrix, with twist from a second reference direction (the
first child bone, else the parent bone), so that children sitting off a
bone's axis (the shoulder girdle on the spine) land where they should.
"""

from __future__ import annotations

import bpy
import numpy as np
from mathutils import Matrix, Vector

from ..core.errors import InputError
from ..core.model import Model
from ..core.rigging import bonemap, humanoid
from ..core.rigging.posing import bone_tree

RIG_KEY = "photo_pose_model"
LENGTHS_KEY = "photo_pose_lengths"
#: ``"humanoid"`` on a generated humanoid rig (absent on a per-segment rig).
LAYOUT_KEY = "photo_pose_layout"
HUMANOID = "humanoid"
_WORLD = {"up": (0, 0, 1), "down": (0, 0, -1), "left": (1, 0, 0), "right": (-1, 0, 0),
          "forward": (0, -1, 0), "backward": (0, 1, 0)}


def _rest_direction(model: Model, k: int) -> Vector:
    seg = model.tree[k]
    prior = model.prior
    if prior is not None:
        if seg.name in prior.rest:
            return Vector(_WORLD[prior.rest[seg.name]])
        if {seg.a, seg.b} == set(prior.up):
            return Vector(_WORLD["up"]) * (1 if seg.b == prior.up[1] else -1)
        for right, left in prior.left:
            if (seg.a, seg.b) == (right, left):
                return Vector(_WORLD["left"])
            if (seg.a, seg.b) == (left, right):
                return Vector(_WORLD["right"])
        for right, left in prior.left:   # half girdles from a centre joint (OpenPose's neck -> shoulder)
            if seg.b == left and seg.a != right:
                return Vector(_WORLD["left"])
            if seg.b == right and seg.a != left:
                return Vector(_WORLD["right"])
    return Vector(_WORLD["down"])


def rest_positions(model: Model, height_m: float) -> dict[str, Vector]:
    """Joint positions of the upright rest pose, feet (lowest joint) on z = 0."""
    unit = height_m / model.figure_height
    placed: dict[str, Vector] = {model.root: Vector((0, 0, 0))}
    segs = list(enumerate(model.tree))
    while len(placed) < len(model.joints):
        progress = False
        for m, (p, q) in model.midpoints.items():
            if m not in placed and p in placed and q in placed:
                placed[m] = (placed[p] + placed[q]) / 2
                progress = True
            elif m in placed and p not in placed and q not in placed:
                for k, seg in segs:
                    if {seg.a, seg.b} == {p, q}:
                        half = _rest_direction(model, k) * (seg.length * unit / 2)
                        placed[seg.a], placed[seg.b] = placed[m] - half, placed[m] + half
                        progress = True
        for k, seg in segs:
            step = _rest_direction(model, k) * (seg.length * unit)
            if seg.a in placed and seg.b not in placed:
                placed[seg.b] = placed[seg.a] + step
                progress = True
            elif seg.b in placed and seg.a not in placed:
                placed[seg.a] = placed[seg.b] - step
                progress = True
        if not progress:
            raise RuntimeError(f"cannot lay out model '{model.name}'")  # validated models always can
    floor = min(v.z for v in placed.values())
    return {name: v - Vector((0, 0, floor)) for name, v in placed.items()}


def is_humanoid(rig: bpy.types.Object) -> bool:
    return rig is not None and rig.type == "ARMATURE" and rig.get(LAYOUT_KEY) == HUMANOID


def own_map(rig: bpy.types.Object, model: Model) -> bonemap.BoneMap | None:
    """The bone map a generated humanoid rig is driven through (None for a per-segment rig)."""
    if not is_humanoid(rig):
        return None
    found = bonemap.family_map(model, "generated", [b.name for b in rig.data.bones])
    if found is None or not found.bones:
        raise InputError(f"rig '{rig.name}' lost the bones of a Photo Pose humanoid: create the rig again")
    return found


def unused_generated(scene: bpy.types.Scene) -> list[bpy.types.Object]:
    """The rigs Photo Pose generated in ``scene`` that no figure drives any more (left behind when
    a figure was mapped onto a character, or given a new rig)."""
    used = {fig.rig.name for fig in scene.photo_pose.figures if fig.rig is not None}
    return [obj for obj in scene.objects
            if obj.type == "ARMATURE" and obj.get(RIG_KEY) is not None and obj.name not in used]


def remove_rigs(rigs: list[bpy.types.Object]) -> list[str]:
    """Remove ``rigs`` with their armature data and actions when nothing else uses them; their names."""
    names = []
    for rig in rigs:
        data = rig.data
        action = rig.animation_data.action if rig.animation_data else None
        names.append(rig.name)
        bpy.data.objects.remove(rig)
        if data is not None and data.users == 0:
            bpy.data.armatures.remove(data)
        if action is not None and action.users == 0:
            bpy.data.actions.remove(action)
    return names


def check_rig(rig: bpy.types.Object, model: Model) -> None:
    """Refuse a per-segment rig that was not generated for ``model`` with its current lengths."""
    if rig.type != "ARMATURE":
        raise InputError(f"object '{rig.name}' is not an armature")
    if rig.get(RIG_KEY) != model.name:
        made = rig.get(RIG_KEY)
        raise InputError(f"rig '{rig.name}' was made for model '{made}', not '{model.name}': create a new rig"
                         if made else f"armature '{rig.name}' is not a Photo Pose rig: create one with Create Rig")
    built = list(rig.get(LENGTHS_KEY, []))
    if len(built) != len(model.lengths) or any(abs(a - b) > 1e-6 * b for a, b in zip(built, model.lengths)):
        raise InputError(f"the segment lengths changed since rig '{rig.name}' was made: create the rig again")
    missing = [seg.name for seg in model.tree if seg.name not in rig.data.bones]
    if missing:
        raise InputError(f"rig '{rig.name}' has no bone {', '.join(repr(m) for m in missing)}")


def _segment_bones(model: Model, rest: dict[str, Vector]) -> list[humanoid.Bone]:
    tree = bone_tree(model)
    out = []
    for k in tree.order:
        seg, parent = model.tree[k], tree.parent[k]
        head, tail = np.array(rest[seg.a]), np.array(rest[seg.b])
        up = model.tree[parent] if parent >= 0 else None
        connected = up is not None and float(np.linalg.norm(head - np.array(rest[up.b]))) < 1e-9
        out.append(humanoid.Bone(seg.name, up.name if up is not None else None, head, tail, connected))
    return out


def create_rig(context: bpy.types.Context, model: Model, height_m: float, name: str) -> bpy.types.Object:
    """A new armature object for ``model`` at ``height_m`` (a humanoid for a human model, else one
    bone per segment); leaves object mode as it was."""
    rest = rest_positions(model, height_m)
    human = humanoid.is_human(model)
    layout = humanoid.layout(model, {k: np.array(v) for k, v in rest.items()}) if human \
        else _segment_bones(model, rest)
    data = bpy.data.armatures.new(name)
    rig = bpy.data.objects.new(name, data)
    context.scene.collection.objects.link(rig)
    rig[RIG_KEY] = model.name
    rig[LENGTHS_KEY] = [float(l) for l in model.lengths]
    if human:
        rig[LAYOUT_KEY] = HUMANOID
    previous_active = context.view_layer.objects.active
    context.view_layer.objects.active = rig
    bpy.ops.object.mode_set(mode="EDIT")
    try:
        bones = {}
        for spec in layout:
            bone = data.edit_bones.new(spec.name)
            bone.head, bone.tail = Vector(spec.head), Vector(spec.tail)
            bone.roll = 0.0
            bones[spec.name] = bone
        for spec in layout:
            if spec.parent is not None:
                bones[spec.name].parent = bones[spec.parent]
                bones[spec.name].use_connect = spec.connected
    finally:
        bpy.ops.object.mode_set(mode="OBJECT")
        context.view_layer.objects.active = previous_active
    for pose_bone in rig.pose.bones:
        pose_bone.rotation_mode = "QUATERNION"
    return rig


def _frame(primary: Vector, secondary: Vector) -> Matrix | None:
    y = primary.normalized()
    x = secondary - secondary.dot(y) * y
    if x.length < 1e-9 * max(secondary.length, 1e-300):
        return None
    x.normalize()
    z = x.cross(y)
    return Matrix((x, y, z)).transposed()  # columns x, y, z


def pose_rig(rig: bpy.types.Object, model: Model, targets: dict[str, Vector]) -> None:
    """Pose ``rig`` so that every bone runs from its segment's ``a`` target to its ``b`` target.

    ``targets`` are world positions of the model's joints.  Directions are exact;
    lengths stay the rest lengths (the rig is built to the model's proportions).
    """
    tree = bone_tree(model)
    to_rig = rig.matrix_world.inverted()
    local = {name: to_rig @ p for name, p in targets.items()}
    bones = rig.data.bones
    posed: dict[int, Matrix] = {}
    for k in tree.order:
        seg = model.tree[k]
        bone = bones[seg.name]
        rest = bone.matrix_local
        rest_rot = rest.to_3x3()
        head, tail = local[seg.a], local[seg.b]
        direction = tail - head
        other = tree.secondary[k]
        rotation = None
        if other >= 0:
            o = model.tree[other]
            rest_other = bones[o.name]
            rest_frame = _frame(rest_rot.col[1], rest_other.tail_local - rest_other.head_local)
            target_frame = _frame(direction, local[o.b] - local[o.a])
            if rest_frame is not None and target_frame is not None:
                rotation = target_frame @ rest_frame.transposed() @ rest_rot
        if rotation is None:  # straight or isolated: swing only, from the parent's carried frame
            parent = tree.parent[k]
            carried = rest_rot if parent < 0 else \
                (posed[parent].to_3x3() @ bones[model.tree[parent].name].matrix_local.to_3x3().inverted()
                 @ rest_rot)
            swing = carried.col[1].rotation_difference(direction).to_matrix()
            rotation = swing @ carried
        pose = rotation.normalized().to_4x4()
        pose.translation = head
        posed[k] = pose
        parent = tree.parent[k]
        if parent < 0:
            basis = rest.inverted() @ pose
        else:
            parent_rest = bones[model.tree[parent].name].matrix_local
            basis = (parent_rest.inverted() @ rest).inverted() @ (posed[parent].inverted() @ pose)
        pose_bone = rig.pose.bones[seg.name]
        pose_bone.rotation_mode = "QUATERNION"
        location, quaternion, _ = basis.decompose()
        pose_bone.rotation_quaternion = quaternion
        pose_bone.location = location if not bone.use_connect else Vector()
        pose_bone.scale = (1.0, 1.0, 1.0)


def targets_from_reconstruction(photo: bpy.types.Object, model: Model, joints: np.ndarray, s: float,
                                depth: float) -> dict[str, Vector]:
    """World positions of reconstructed joints ``(J, 3)`` (core camera frame, model units).

    Each joint projects orthographically (along photo-local z) onto the pixel it
    came from; ``depth`` (photo-local units) puts the root in front of the photo.
    """
    from .photo import image_size

    width, height = image_size(photo)
    longer = float(max(width, height))
    matrix = photo.matrix_basis
    out = {}
    for j, name in enumerate(model.joints):
        x, y, z = (float(c) for c in joints[j])
        local = Vector(((s * x - width / 2) / longer, (s * y + height / 2) / longer, s * z / longer + depth))
        out[name] = matrix @ local
    return out
