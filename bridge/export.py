# SPDX-License-Identifier: GPL-3.0-or-later
"""Exporting a rig's animation with Blender's own BVH and FBX exporters.

The BVH carries position channels on its root bone only (``root_transform_only``): the generated
humanoid's root is ``hips`` at the pelvis centre, so the file has the hierarchy retargeting tools
expect (hips -> spine -> neck -> head, clavicles -> arms -> hands, thighs -> shins -> feet -> toes).
"""

from __future__ import annotations

import os

import bpy

from ..core import outputs
from ..core.errors import InputError


def export_into_place(context: bpy.types.Context, rig: bpy.types.Object, filepath: str, kind: str,
                      frame_start: int, frame_end: int) -> str:
    """:func:`export` to the file browser's ``filepath`` (``//`` relative to the .blend, the
    format's extension added): the path checked first (:func:`core.outputs.check`: a file name,
    not a folder, in a writable folder), the file written beside it and renamed into place only
    when complete, so a failed export leaves an existing file byte-identical and nothing new.
    Returns the absolute path written."""
    if not filepath.strip() or filepath.endswith(("/", "\\")) or os.path.isdir(bpy.path.abspath(filepath)):
        raise InputError(f"export to {filepath!r}: choose a file name, not a folder")
    path = outputs.check(bpy.path.ensure_ext(bpy.path.abspath(filepath), "." + kind.lower()), "export to")
    temp = outputs.temporary(path)
    try:
        export(context, rig, temp, kind, frame_start, frame_end)
        os.replace(temp, path)
    finally:
        if os.path.lexists(temp):
            os.remove(temp)
    return path


def export(context: bpy.types.Context, rig: bpy.types.Object, path: str, kind: str,
           frame_start: int, frame_end: int) -> None:
    """Write ``rig``'s animation with Blender's own BVH or FBX exporter."""
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise InputError(f"{path}: folder {folder} does not exist")
    scene = context.scene
    with context.temp_override(active_object=rig, object=rig, selected_objects=[rig],
                               selected_editable_objects=[rig]):
        if kind == "BVH":
            result = bpy.ops.export_anim.bvh(filepath=path, frame_start=frame_start, frame_end=frame_end,
                                             rotate_mode="NATIVE", root_transform_only=True)
        elif kind == "FBX":
            previous = [o for o in scene.objects if o.select_get()]
            for o in previous:
                o.select_set(False)
            rig.select_set(True)
            try:
                # every frame's key as keyed: no curve simplification (its default drops keys and
                # moves bones by a few hundredths of a degree)
                result = bpy.ops.export_scene.fbx(filepath=path, use_selection=True, object_types={"ARMATURE"},
                                                  bake_anim=True, add_leaf_bones=False, bake_anim_simplify_factor=0.0,
                                                  bake_anim_use_all_actions=False, bake_anim_use_nla_strips=False)
            finally:
                rig.select_set(False)
                for o in previous:
                    o.select_set(True)
        else:
            raise InputError(f"unknown export format {kind!r}: BVH or FBX")
    if "FINISHED" not in result or not os.path.isfile(path):
        raise InputError(f"{path}: Blender's {kind} exporter did not write the file")
