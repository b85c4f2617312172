# SPDX-License-Identifier: GPL-3.0-or-later
"""A photo series: solve every frame and bake the rig, jump to flagged frames, export."""

from __future__ import annotations

import os
import time

import bpy
from bpy.props import EnumProperty, StringProperty
from bpy_extras.io_utils import ExportHelper

from ..bridge import anim, bake, export, figure, folders, series, single
from ..core.errors import InputError, PhotoPoseError
from .common import TimedSteps, figure_ready, figure_with, reports_errors

def _series_ready(cls, context) -> bool:
    return figure_with(cls, context, series.has_series, "Import keypoints for a series of frames first")


class PHOTOPOSE_OT_bake_series(TimedSteps, bpy.types.Operator):
    """Solve every frame of the series (near ends chosen jointly across frames) and key the rig.
    Esc cancels and leaves the scene as it was"""

    bl_idname = "photo_pose.bake_series"
    bl_label = "Solve & Bake Series"
    bl_options = {"REGISTER", "UNDO"}
    cancelled_message = "series bake cancelled: nothing was changed"

    @classmethod
    def poll(cls, context):
        return _series_ready(cls, context)

    def _summary(self, context, fig, result, baked, seconds):
        frames = len(result.frames)
        inferred = int(result.inferred.any(-1).sum())
        rig = baked.rig
        message = (f"baked {frames} frames onto '{rig.name}' ({baked.keys} keys) in {seconds:.2f} s; "
                   f"{inferred} frames with inferred joints, {len(result.flagged_frames())} flagged, "
                   f"{len(result.skipped)} skipped")
        for warning in figure.rig_warnings(fig):
            self.report({"WARNING"}, f"rig '{rig.name}': {warning}")
        self.report({"WARNING"} if result.skipped else {"INFO"}, message)

    @reports_errors
    def execute(self, context):
        fig = figure.active(context.scene)
        start = time.perf_counter()
        result, baked = bake.solve_and_bake(context, bake.SeriesSettings.from_figure(fig), fig=fig)
        self._summary(context, fig, result, baked, time.perf_counter() - start)
        return {"FINISHED"}

    def invoke(self, context, event):
        if context.window is None:
            return self.execute(context)
        try:
            self._settings = bake.SeriesSettings.from_figure(figure.active(context.scene))
        except PhotoPoseError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        self._start = time.perf_counter()
        return self.run_steps(context, bake.solve_steps(self._settings))

    def steps_done(self, context, result):
        fig = figure.active(context.scene)
        baked = bake.bake_solved(context, self._settings, result, fig=fig)
        self._summary(context, fig, result, baked, time.perf_counter() - self._start)
        return {"FINISHED"}


class PHOTOPOSE_OT_import_tracks(bpy.types.Operator):
    """Use the tracks of a Movie Clip, named after the model's joints, as the figure's keypoint series"""

    bl_idname = "photo_pose.import_tracks"
    bl_label = "Import Tracks"
    bl_options = {"REGISTER", "UNDO"}

    clip: StringProperty(name="Movie Clip", description="The tracked clip (tracks named after joints)")

    @classmethod
    def poll(cls, context):
        if not figure_ready(cls, context):
            return False
        if not len(bpy.data.movieclips):
            cls.poll_message_set("Open and track a movie clip first")
            return False
        return True

    def invoke(self, context, event):
        if not self.clip and len(bpy.data.movieclips):
            self.clip = bpy.data.movieclips[0].name
        return context.window_manager.invoke_props_dialog(self)

    def draw(self, context):
        self.layout.prop_search(self, "clip", bpy.data, "movieclips")

    @reports_errors
    def execute(self, context):
        from ..core import keypoints

        fig = figure.active(context.scene)
        photo = figure.photo_of(fig)
        clip = bpy.data.movieclips.get(self.clip)
        if clip is None:
            raise InputError(f"no movie clip named '{self.clip}'")
        model = figure.model_of(fig)
        tracks, size = series.tracks_of(clip)
        loaded = keypoints.from_tracks(model, tracks, image_size=size)
        width, height = (int(v) for v in photo.data.size)
        if size != (width, height):
            raise InputError(f"movie clip '{clip.name}' is {size[0]} x {size[1]} px, the photo is {width} x {height} px")
        for f, number in enumerate(loaded.frames):
            single.check_on_photo(photo, model, loaded.points[f], f"clip frame {int(number)}: track")
        start = int(loaded.frames[0])
        series.store(fig, loaded, start, 1)   # clip frames are scene frames
        fig.flags.clear()
        figure.sync_segments(fig)
        context.scene.frame_current = start   # its first tracked frame shown, as a keypoint import does
        series.place_markers(context, fig, model)
        single.set_scale(fig)
        for warning in loaded.warnings[:3]:
            self.report({"WARNING"}, warning)
        self.report({"INFO"}, f"{len(loaded)} frames from {len(tracks)} tracks of '{clip.name}'")
        return {"FINISHED"}


class PHOTOPOSE_OT_jump_to_flag(bpy.types.Operator):
    """Go to the frame of the selected flag"""

    bl_idname = "photo_pose.jump_to_flag"
    bl_label = "Go to Flagged Frame"
    bl_options = {"REGISTER"}

    @classmethod
    def poll(cls, context):
        return figure_with(cls, context, lambda fig: len(fig.flags) > 0, "No flagged frames")

    def execute(self, context):
        fig = figure.active(context.scene)
        flag = fig.flags[min(max(fig.flag_index, 0), len(fig.flags) - 1)]
        context.scene.frame_set(flag.frame)
        return {"FINISHED"}


class PHOTOPOSE_OT_clear_overrides(bpy.types.Operator):
    """Forget the near ends and scales set by hand on series frames"""

    bl_idname = "photo_pose.clear_overrides"
    bl_label = "Clear Overrides"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return figure_with(cls, context, lambda fig: len(fig.overrides) > 0, "No overrides")

    def execute(self, context):
        fig = figure.active(context.scene)
        count = len(fig.overrides)
        fig.overrides.clear()
        self.report({"INFO"}, f"cleared {count} overrides; Solve & Bake again to use the automatic choices")
        return {"FINISHED"}


class PHOTOPOSE_OT_export_animation(bpy.types.Operator, ExportHelper):
    """Export the rig's animation with Blender's BVH or FBX exporter"""

    bl_idname = "photo_pose.export_animation"
    bl_label = "Export Animation"
    bl_options = {"REGISTER"}

    filename_ext = ".bvh"
    filter_glob: StringProperty(default="*.bvh;*.fbx", options={"HIDDEN"})
    kind: EnumProperty(name="Format", items=[("BVH", "BVH", "Biovision hierarchy"), ("FBX", "FBX", "Autodesk FBX")],
                       default="BVH")

    @classmethod
    def poll(cls, context):
        return figure_with(cls, context, lambda fig: fig.rig is not None and fig.rig.animation_data is not None,
                           "Bake the series first")

    def check(self, context):
        self.filename_ext = "." + self.kind.lower()
        return super().check(context)

    def invoke(self, context, event):
        blend = os.path.splitext(os.path.basename(context.blend_data.filepath))[0] or "untitled"
        folders.start_in(self, "exports", blend + "." + self.kind.lower())
        return ExportHelper.invoke(self, context, event)

    @reports_errors
    def execute(self, context):
        fig = figure.active(context.scene)
        rig = fig.rig
        if rig.type != "ARMATURE":
            raise InputError(f"rig '{rig.name}' is not an armature: pick the rig in the Rig panel")
        keyed = [frame for frames in anim.keyed_frames(rig).values() for frame in frames]
        if not keyed:
            raise InputError(f"rig '{rig.name}' has no keys to export: bake the series first")
        path = export.export_into_place(context, rig, self.filepath, self.kind, int(min(keyed)), int(max(keyed)))
        folders.remember("exports", path)
        self.report({"INFO"}, f"exported {rig.name} frames {int(min(keyed))}-{int(max(keyed))} to {path}")
        return {"FINISHED"}


classes = (PHOTOPOSE_OT_bake_series, PHOTOPOSE_OT_import_tracks, PHOTOPOSE_OT_jump_to_flag, PHOTOPOSE_OT_clear_overrides,
           PHOTOPOSE_OT_export_animation)
