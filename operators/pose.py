# SPDX-License-Identifier: GPL-3.0-or-later
"""Near ends, scale and the rig."""

from __future__ import annotations

import math

import bpy
from bpy.props import FloatProperty, FloatVectorProperty, IntProperty, StringProperty

from ..bridge import figure, series, single
from ..bridge import bonemap as bonemap_io
from ..bridge import rig as rig_io
from ..core.errors import InputError
from .common import NeedsFigure, figure_ready, figure_with, reports_errors
from .place import end_photo_tool, pixel_under_mouse, start_photo_tool


class PHOTOPOSE_OT_auto_near_ends(NeedsFigure, bpy.types.Operator):
    """Choose the most plausible near end of every segment (knees and elbows bend the right way, ...)"""

    bl_idname = "photo_pose.auto_near_ends"
    bl_label = "Auto Near Ends"
    bl_options = {"REGISTER", "UNDO"}

    @reports_errors
    def execute(self, context):
        fig = figure.active(context.scene)
        near, score = single.auto_near(fig)
        single.repose(fig, near=near)           # checks the photo and the rig before it writes
        check = figure.check_first(fig)
        advice = (f"check first: {', '.join(n.replace('_', ' ') for n in check)}" if check
                  else "every clearly foreshortened one is likely right")
        self.report({"INFO"}, f"most plausible near ends chosen (penalty {score:.4f}); {advice}")
        return {"FINISHED"}


class PHOTOPOSE_OT_ranked_near_ends(NeedsFigure, bpy.types.Operator):
    """Step through the near-end choices ranked by plausibility"""

    bl_idname = "photo_pose.ranked_near_ends"
    bl_label = "Ranked Near Ends"
    bl_options = {"REGISTER", "UNDO"}

    step: IntProperty(name="Step", default=1, description="+1: next less plausible choice, -1: previous")

    @reports_errors
    def execute(self, context):
        fig = figure.active(context.scene)
        model = figure.model_of(fig)
        ranked = single.ranked(fig, top=64)
        current = figure.near_flags(fig, model)
        matches = [k for k in range(len(ranked.scores)) if (ranked.near[k] == current).all()]
        here = matches[0] if matches else -1
        target = min(max(here + self.step, 0), len(ranked.scores) - 1)
        single.repose(fig, near=ranked.near[target])
        figure.set_rank(fig, target + 1)
        self.report({"INFO"}, f"choice {target + 1} of {len(ranked.scores)} shown, "
                              f"penalty {ranked.scores[target]:.4f}")
        return {"FINISHED"}


class PHOTOPOSE_OT_flip_near_end(NeedsFigure, bpy.types.Operator):
    """Make the other end of this segment the nearer one (F in the 3D view: the selected segment)"""

    bl_idname = "photo_pose.flip_near_end"
    bl_label = "Flip Near End"
    bl_options = {"REGISTER", "UNDO"}

    segment: StringProperty(name="Segment", description="The segment to flip (empty: the one selected in the list)")

    @reports_errors
    def execute(self, context):
        fig = figure.active(context.scene)
        items = fig.segments
        name = self.segment
        if not name:
            if not 0 <= fig.segment_index < len(items):
                raise InputError("no segment selected in the near-end list: select one to flip")
            name = items[fig.segment_index].name
        if name not in items:
            raise InputError(f"no segment '{name}' in the near-end list")
        near = figure.near_flags(fig, figure.model_of(fig))
        k = items.find(name)
        near[k] = not near[k]
        result = single.repose(fig, near=near)  # checks the photo and the rig before it writes
        series.record_override(fig, "near", name, float(near[k]), context.scene.frame_current)
        why = single.flip_effect(result, k)
        self.report({"INFO"}, f"{name.replace('_', ' ')}: {why}")
        return {"FINISHED"}


class PHOTOPOSE_OT_reset_scale(NeedsFigure, bpy.types.Operator):
    """Set s back to s_min, Taylor's default (the least foreshortened pose)"""

    bl_idname = "photo_pose.reset_scale"
    bl_label = "Reset to s_min"
    bl_options = {"REGISTER", "UNDO"}

    @reports_errors
    def execute(self, context):
        fig = figure.active(context.scene)
        single.set_scale(fig)
        single.repose(fig)  # report what the live update could only put in the status line
        return {"FINISHED"}


class PHOTOPOSE_OT_scale_from_height(NeedsFigure, bpy.types.Operator):
    """Set s from the figure's height in the photo (Taylor §3.3: pixels over relative height)"""

    bl_idname = "photo_pose.scale_from_height"
    bl_label = "Scale from Height"
    bl_options = {"REGISTER", "UNDO"}

    pixels: FloatProperty(name="Height in pixels", min=1.0, default=500.0,
                          description="How tall the figure stands in the photo, in pixels")

    def invoke(self, context, event):
        fig = figure.active_or_none(context.scene)
        if fig is not None:
            self.pixels = fig.height_px           # the last measured (Measure Height) or typed height
        return context.window_manager.invoke_props_dialog(self)

    @reports_errors
    def execute(self, context):
        fig = figure.active(context.scene)
        single.set_scale(fig, single.scale_from_height(fig, self.pixels))
        fig.height_px = self.pixels
        single.repose(fig)
        return {"FINISHED"}


class PHOTOPOSE_OT_measure_height(bpy.types.Operator):
    """Measure the figure's height on the photo: click the top of the head, then the feet; s is
    set from it (Scale from Height) and a series' From Height scale uses it"""

    bl_idname = "photo_pose.measure_height"
    bl_label = "Measure Height"
    bl_options = {"REGISTER", "UNDO"}

    top: FloatVectorProperty(name="Top", size=2, description="The top of the head, photo pixels (top-left origin)")
    bottom: FloatVectorProperty(name="Bottom", size=2, description="The soles of the feet, photo pixels")

    @classmethod
    def poll(cls, context):
        return figure_ready(cls, context)

    @reports_errors
    def execute(self, context):
        fig = figure.active(context.scene)
        figure.set_ruler(fig, None)
        pixels = math.dist(self.top, self.bottom)
        if not pixels >= 1.0:
            raise InputError(f"the head ({self.top[0]:.0f}, {self.top[1]:.0f}) and the feet ({self.bottom[0]:.0f}, "
                             f"{self.bottom[1]:.0f}) are {pixels:.1f} px apart: click two points at least 1 px apart")
        s = single.scale_from_height(fig, pixels)      # refuses before anything changes
        fig.height_px = pixels
        single.set_scale(fig, s)
        self.report({"INFO"}, f"the figure is {pixels:.0f} px tall on the photo: s = {fig.s:.4g}")
        return {"FINISHED"}

    def invoke(self, context, event):
        if context.area is None or context.area.type != "VIEW_3D":
            self.report({"ERROR"}, "Measure Height works in a 3D Viewport, on the photo")
            return {"CANCELLED"}
        self._start = None
        return start_photo_tool(self, context, "Measure Height: click the top of the head — Esc/right-click: cancel",
                                frame=True)

    def modal(self, context, event):
        if event.type in {"ESC", "RIGHTMOUSE"}:
            figure.set_ruler(self._fig, None)
            end_photo_tool(context)
            return {"CANCELLED"}
        if event.type not in {"LEFTMOUSE", "MOUSEMOVE"}:
            return {"PASS_THROUGH"}
        pixel = pixel_under_mouse(context, self._photo, event)
        if pixel is None:
            return {"RUNNING_MODAL"}
        if self._start is None:
            if event.type == "LEFTMOUSE" and event.value == "PRESS":
                self._start = pixel
            return {"RUNNING_MODAL"}
        figure.set_ruler(self._fig, (*self._start, *pixel))      # drawn live by the overlay
        context.area.header_text_set(f"Measure Height: {math.dist(self._start, pixel):.0f} px — click the feet "
                                     "— Esc/right-click: cancel")
        context.area.tag_redraw()
        if event.type == "LEFTMOUSE" and event.value == "PRESS":
            context.area.header_text_set(None)
            self.top, self.bottom = self._start, pixel
            return self.execute(context)
        return {"RUNNING_MODAL"}


class PHOTOPOSE_OT_add_constraint(NeedsFigure, bpy.types.Operator):
    """Add a constraint that can pin s: closure, coplanar or colinear joints, perpendicular segments"""

    bl_idname = "photo_pose.add_constraint"
    bl_label = "Add Constraint"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        fig = figure.active(context.scene)
        fig.constraints.add()
        fig.constraint_index = len(fig.constraints) - 1
        return {"FINISHED"}


class PHOTOPOSE_OT_remove_constraint(bpy.types.Operator):
    """Remove the selected constraint"""

    bl_idname = "photo_pose.remove_constraint"
    bl_label = "Remove Constraint"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        fig = figure.active_or_none(context.scene)
        if fig is None or not 0 <= fig.constraint_index < len(fig.constraints):
            cls.poll_message_set("Select a constraint")
            return False
        return True

    def execute(self, context):
        fig = figure.active(context.scene)
        fig.constraints.remove(fig.constraint_index)
        fig.constraint_index = min(fig.constraint_index, len(fig.constraints) - 1)
        return {"FINISHED"}


class PHOTOPOSE_OT_solve_scale(bpy.types.Operator):
    """Find every s where the constraints hold best (a 1-D search); use the best, list all"""

    bl_idname = "photo_pose.solve_scale"
    bl_label = "Solve Scale"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return figure_with(cls, context, lambda fig: len(fig.constraints) > 0, "Add a constraint first")

    @reports_errors
    def execute(self, context):
        fig = figure.active(context.scene)
        found = single.scale_from_constraints(fig)
        if not found:
            raise InputError("the constraints have no minimum between s_min and 3 s_min")
        fig.minima.clear()
        for minimum in found:
            item = fig.minima.add()
            item.s, item.residual = minimum.s, minimum.residual
        fig.s = found[0].s
        single.repose(fig)
        self.report({"INFO"}, f"{len(found)} minimum(s); using s = {found[0].s:.5g} "
                              f"(residual {found[0].residual:.3g})")
        return {"FINISHED"}


class PHOTOPOSE_OT_use_minimum(NeedsFigure, bpy.types.Operator):
    """Use this minimum of the constraint search as s"""

    bl_idname = "photo_pose.use_minimum"
    bl_label = "Use Minimum"
    bl_options = {"REGISTER", "UNDO"}

    index: IntProperty(name="Index", min=0)

    @reports_errors
    def execute(self, context):
        fig = figure.active(context.scene)
        if not 0 <= self.index < len(fig.minima):
            raise InputError(f"no minimum #{self.index + 1}: run Solve Scale first")
        fig.s = fig.minima[self.index].s
        single.repose(fig)
        return {"FINISHED"}


class PHOTOPOSE_OT_create_rig(bpy.types.Operator):
    """Generate an armature for the model at the given height and pose it from the photo"""

    bl_idname = "photo_pose.create_rig"
    bl_label = "Create Rig"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        if context.mode != "OBJECT":
            cls.poll_message_set("Switch to Object Mode")
            return False
        return figure_ready(cls, context)

    @reports_errors
    def execute(self, context):
        fig = figure.active(context.scene)
        model = figure.model_of(fig)
        single.solve(fig)  # refuse before creating anything when the markers can't be solved
        rig = rig_io.create_rig(context, model, fig.height, figure.rig_name(fig))
        fig.rig = rig
        if len(fig.bone_map):     # a map for another character: the generated rig drives itself
            bonemap_io.forget_map(fig, figure.base_model(fig))
        single.repose(fig)
        note = bonemap_io.resting_note(fig)
        self.report({"INFO"}, f"created and posed '{rig.name}' ({len(rig.data.bones)} bones)"
                    + (f"; {note}" if note else ""))
        return {"FINISHED"}


class PHOTOPOSE_OT_remove_unused_rigs(bpy.types.Operator):
    """Remove the rigs Photo Pose generated that no figure drives any more (after mapping a figure onto
    your character, or creating a new rig)"""

    bl_idname = "photo_pose.remove_unused_rigs"
    bl_label = "Remove Unused Rigs"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        if not rig_io.unused_generated(context.scene):
            cls.poll_message_set("Every generated rig is in use")
            return False
        return True

    def execute(self, context):
        names = rig_io.remove_rigs(rig_io.unused_generated(context.scene))
        self.report({"INFO"}, f"removed {', '.join(repr(n) for n in names)}")
        return {"FINISHED"}


classes = (PHOTOPOSE_OT_auto_near_ends, PHOTOPOSE_OT_ranked_near_ends, PHOTOPOSE_OT_flip_near_end,
           PHOTOPOSE_OT_reset_scale, PHOTOPOSE_OT_scale_from_height, PHOTOPOSE_OT_measure_height,
           PHOTOPOSE_OT_add_constraint,
           PHOTOPOSE_OT_remove_constraint, PHOTOPOSE_OT_solve_scale, PHOTOPOSE_OT_use_minimum,
           PHOTOPOSE_OT_create_rig, PHOTOPOSE_OT_remove_unused_rigs)
