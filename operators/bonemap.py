# SPDX-License-Identifier: GPL-3.0-or-later
"""Bone maps: auto-detect, save and load presets, clear; proportions of a series' subject."""

from __future__ import annotations

import os

import bpy
from bpy.props import StringProperty
from bpy_extras.io_utils import ImportHelper

from ..bridge import figure, series, single
from ..bridge import bonemap as bonemap_io
from ..core.rigging import bonemap
from ..core.errors import InputError
from .common import figure_with, reports_errors

PACKAGE = __package__.rpartition(".")[0]


def maps_folder() -> str:
    """The user's bone-map presets: ``<extension user folder>/maps`` (created when missing)."""
    return bpy.utils.extension_path_user(PACKAGE, path="maps", create=True)


def _armature_ready(cls, context) -> bool:
    return figure_with(cls, context, lambda fig: fig.rig is not None and fig.rig.type == "ARMATURE",
                       "Choose the armature to drive in the Rig field first")


def _apply(self, context, fig, model, bone_map) -> None:
    """Put ``bone_map`` on the figure, size the photo to the rig, re-pose and report what fights
    the pose."""
    size = single.fit_rig(fig, bone_map)      # reads the rig first: a refusal leaves the scene as it was
    bonemap_io.write_map(fig, model, bone_map)
    problems = bonemap_io.warnings(fig.rig, bone_map)
    try:
        single.repose(fig)
        problems += _fights(context, fig, bone_map)
    except InputError as exc:  # no markers yet: the map is kept, posing waits for them
        fig.status = str(exc)
    for line in problems:
        self.report({"WARNING"}, line)
    figure.set_rig_warnings(fig, problems)
    self.report({"INFO"}, f"reconstruction lengths: {single.lengths_in_use(fig)}; {size}")


def _fights(context, fig, bone_map) -> list[str]:
    model, world = single.world_targets(fig)
    return bonemap_io.check_pose(context, fig.rig, model, bone_map, world)


class PHOTOPOSE_OT_auto_map(bpy.types.Operator):
    """Map the model's segments and body parts (head, clavicles, hands, feet, toes) to the rig's
    bones from their names (the generated rig, Rigify metarig or generated rig, Mixamo, common
    .L/_L/Left naming) and size the photo to the rig; reports what it could not map"""

    bl_idname = "photo_pose.auto_map"
    bl_label = "Auto-Map Bones"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return _armature_ready(cls, context)

    @reports_errors
    def execute(self, context):
        fig = figure.active(context.scene)
        model = figure.base_model(fig)
        found = bonemap_io.detect(fig.rig, model)
        if not found.map.bones:
            raise InputError(f"no bone of '{fig.rig.name}' matches a segment of '{model.name}': map them by hand")
        _apply(self, context, fig, model, found.map)
        self.report({"WARNING"} if found.unmapped else {"INFO"}, found.message())
        return {"FINISHED"}


class PHOTOPOSE_OT_save_map(bpy.types.Operator):
    """Save the bone map as a preset (JSON in the user's extension folder, shareable)"""

    bl_idname = "photo_pose.save_map"
    bl_label = "Save Bone Map"
    bl_options = {"REGISTER"}           # writes a preset file; the scene is unchanged (nothing to undo)

    name: StringProperty(name="Name", default="my_rig", description="Preset name (the file is NAME.json)")

    @classmethod
    def poll(cls, context):
        return figure_with(cls, context, bonemap_io.has_map, "Map some bones first")

    def invoke(self, context, event):
        return context.window_manager.invoke_props_dialog(self)

    @reports_errors
    def execute(self, context):
        fig = figure.active(context.scene)
        name = self.name.strip()
        if not name or any(c in name for c in '/\\:*?"<>|') or name.startswith("."):
            raise InputError(f"preset name {self.name!r} is not a plain file name")
        bone_map = bonemap_io.map_of(fig, figure.base_model(fig))
        path = os.path.join(maps_folder(), name + ".json")
        bone_map.save(path)
        self.report({"INFO"}, f"saved bone map to {path}")
        return {"FINISHED"}


class PHOTOPOSE_OT_load_map(bpy.types.Operator, ImportHelper):
    """Load a bone-map preset (JSON); refused, naming them, when the rig lacks bones it names"""

    bl_idname = "photo_pose.load_map"
    bl_label = "Load Bone Map"
    bl_options = {"REGISTER", "UNDO"}

    filename_ext = ".json"
    filter_glob: StringProperty(default="*.json", options={"HIDDEN"})

    @classmethod
    def poll(cls, context):
        return _armature_ready(cls, context)

    def invoke(self, context, event):
        self.filepath = maps_folder() + os.sep
        return super().invoke(context, event)

    @reports_errors
    def execute(self, context):
        fig = figure.active(context.scene)
        model = figure.base_model(fig)
        bone_map = bonemap.load(self.filepath, model)
        bone_map.check_bones([b.name for b in fig.rig.data.bones], fig.rig.name)
        _apply(self, context, fig, model, bone_map)
        return {"FINISHED"}


class PHOTOPOSE_OT_clear_map(bpy.types.Operator):
    """Forget the bone map (the rig must then be one Photo Pose generated)"""

    bl_idname = "photo_pose.clear_map"
    bl_label = "Clear Bone Map"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return figure_with(cls, context, lambda fig: len(fig.bone_map) > 0, "There is no bone map")

    def execute(self, context):
        fig = figure.active(context.scene)
        bonemap_io.forget_map(fig, figure.base_model(fig))
        return {"FINISHED"}


class PHOTOPOSE_OT_estimate_proportions(bpy.types.Operator):
    """Estimate the subject's relative lengths from every frame of the series together (one person;
    what a bake with Lengths: Estimated solves with) and show them beside the preset's"""

    bl_idname = "photo_pose.estimate_proportions"
    bl_label = "Estimate Subject's Proportions"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return figure_with(cls, context, series.has_series, "Import keypoints for a series of frames first")

    @reports_errors
    def execute(self, context):
        from ..core.rigging import proportions

        fig = figure.active(context.scene)
        model = figure.base_model(fig)
        _, pixels, _ = series.stored(fig, model)
        found = proportions.estimate_series(model, pixels)
        figure.set_estimated_lengths(fig, found.lengths)
        weak = f"; the preset's for {', '.join(found.weak)}" if found.weak else ""
        self.report({"INFO"}, f"subject's proportions from {found.frames} frames: "
                    + ", ".join(f"{k} {v:.3g}" for k, v in found.lengths.items()) + weak)
        return {"FINISHED"}


classes = (PHOTOPOSE_OT_auto_map, PHOTOPOSE_OT_save_map, PHOTOPOSE_OT_load_map, PHOTOPOSE_OT_clear_map,
           PHOTOPOSE_OT_estimate_proportions)
