# SPDX-License-Identifier: GPL-3.0-or-later
"""Exporting a rig's animation with Blender's own BVH and FBX exporters.

The BVH carries position channels on its root bone only (``root_transform_only``): the generated
humanoid's root is ``hips`` at the pelvis centre, so the file has the hierarchy retargeting tools
expect (hips -> spine -> neck -> head, clavicles -> arms -> hands, thighs -> shins -> feet -> toes).
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import sys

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
        export_as(context, rig, temp, path, kind, frame_start, frame_end)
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
    printed = io.StringIO()
    try:
        # an exporter that raises (a full disk) has its traceback printed on sys.stderr by Blender:
        # kept here, and only its last error line reported
        with contextlib.redirect_stderr(printed):
            result = _run_exporter(context, scene, rig, path, kind, frame_start, frame_end)
    except RuntimeError as exc:
        raise failure(exc, f"{path}: Blender's {kind} exporter failed", printed.getvalue()) from None
    finally:
        _pass_on(printed.getvalue())
    if "FINISHED" not in result or not os.path.isfile(path):
        raise InputError(f"{path}: Blender's {kind} exporter did not write the file")


def export_as(context: bpy.types.Context, rig: bpy.types.Object, temp: str, path: str, kind: str,
              frame_start: int, frame_end: int) -> None:
    """:func:`export` into the temporary file ``temp``; a failure's message names ``path``, the
    file the user asked for."""
    try:
        export(context, rig, temp, kind, frame_start, frame_end)
    except InputError as exc:
        raise InputError(str(exc).replace(temp, path)) from None


def _pass_on(text: str) -> None:
    """What an exporter printed on stderr, but a traceback (the failure reports its cause)."""
    if text and "Traceback (most recent call last)" not in text:
        sys.stderr.write(text)


def failure(exc: RuntimeError, what: str, printed: str = "") -> InputError:
    """A Blender operator's RuntimeError as one line: ``what`` and the cause -- the last
    ``SomethingError: ...`` line of the exporter's traceback (e.g. ``OSError: [Errno 28] No space
    left on device``), else the error's last line."""
    lines = [line.strip() for line in (str(exc) + "\n" + printed).splitlines() if line.strip()]
    causes = [line for line in lines if re.match(r"^[A-Za-z_.]*(Error|Exception|Interrupt)\b.*:", line)]
    cause = causes[-1] if causes else (lines[-1] if lines else type(exc).__name__)
    return InputError(f"{what}: {cause.removeprefix('Error: ')}"[:400])


def _run_exporter(context, scene, rig, path: str, kind: str, frame_start: int, frame_end: int) -> set[str]:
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
    return result
