# SPDX-License-Identifier: GPL-3.0-or-later
"""Detect Joints (the core's BlazePose in numpy) on the photo or the whole series, and Pick Person."""

from __future__ import annotations


import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, FloatVectorProperty

from ..bridge import detection, figure, series, single
from ..bridge import photo as photo_io
from ..core.detect import blazepose, keypoints as detected, tracking
from ..core.errors import InputError, PhotoPoseError
from ..core.series.progress import run
from .common import TimedSteps, figure_ready, reports_errors
from .place import end_photo_tool, pixel_under_mouse, start_photo_tool

def _box(fig, use_box: bool):
    return figure.detect_box(fig) if use_box else None


class PHOTOPOSE_OT_detect_joints(TimedSteps, bpy.types.Operator):
    """Find the person's joints with the built-in detector (BlazePose, offline) and place the
    markers there; joints it is unsure of stay hidden and are inferred. Whole Series tracks the
    person through every photo or movie frame (Esc cancels)"""

    bl_idname = "photo_pose.detect_joints"
    bl_label = "Detect Joints"
    bl_options = {"REGISTER", "UNDO"}
    cancelled_message = "joint detection cancelled: nothing was changed"

    scope: EnumProperty(name="Detect In", default="PHOTO",
                        items=[("PHOTO", "This Photo", "The photo shown now (a movie's current frame)"),
                               ("SERIES", "Whole Series", "Every photo of the series or frame of the movie, "
                                "tracking one person; the result becomes the keypoint series")])
    min_confidence: FloatProperty(name="Minimum Confidence", default=detection.MIN_CONFIDENCE, min=0.0, max=1.0,
                                  description="Joints the detector is less sure of are left hidden (inferred)")
    use_box: BoolProperty(name="Use Person Box", default=True,
                          description="Look for the person inside the box drawn with Pick Person (if any)")
    smooth: BoolProperty(name="Smooth", default=True,
                         description="Whole Series: smooth the tracked 2D joints over time")

    @classmethod
    def poll(cls, context):
        return figure_ready(cls, context)

    @reports_errors
    def execute(self, context):
        fig = figure.active(context.scene)
        if self.scope == "SERIES":
            return self._finish_series(context, fig, *run(self._series_steps(context, fig)))
        return self._photo(context, fig)

    def _photo(self, context, fig):
        photo = figure.photo_of(fig)
        model = figure.model_of(fig)
        pixels, name = detection.current_pixels(context, fig)
        pose = blazepose.detect(pixels, _box(fig, self.use_box), f"the photo '{name}'")
        if pose is None:
            where = "inside the person box" if _box(fig, self.use_box) else "in it"
            raise InputError(f"no person found in '{name}' {where}: draw a box around the person with "
                             "Pick Person, or place the joints by hand")
        placed, hidden = detection.place(context, fig, photo, model, pose, self.min_confidence)
        figure.sync_segments(fig)
        single.set_scale(fig)
        note = f"; hidden (inferred): {', '.join(hidden)}" if hidden else ""
        self.report({"INFO"}, f"{placed} of {len(model.observed)} joints detected in '{name}' "
                              f"(person score {pose.score:.2f}){note}")
        return {"FINISHED"}

    def _series_steps(self, context, fig):
        """Yields (stage, done, total) after each frame; returns (entries, detector runs)."""
        figure.photo_of(fig)
        _, total = detection.series_sources(fig)
        tracker = tracking.Tracker(_box(fig, self.use_box), fps=float(context.scene.render.fps))
        frames, poses = [], []
        for number, name, pixels in detection.series_frames(fig):
            poses.append(tracker.step(pixels, name))
            frames.append((number, name, (pixels.shape[1], pixels.shape[0])))
            yield "detecting joints", len(poses), total
        if self.smooth:
            poses = tracking.smooth(poses, float(context.scene.render.fps))
        entries = [detected.frame_entry(n, name, size, pose) for (n, name, size), pose in zip(frames, poses)]
        return entries, tracker.detections

    def _finish_series(self, context, fig, entries, runs):
        photo = figure.photo_of(fig)
        model = figure.model_of(fig)
        loaded = detection.as_series(fig, model, entries, self.min_confidence)
        # the first frame with a person at the scene's start (as an imported series); photos by number
        series.install(context, fig, photo, model, loaded, context.scene.frame_start, 1, by_number=True)
        nobody = sum(not e["pose_landmarks"] for e in entries)
        for warning in loaded.warnings[:3]:
            self.report({"WARNING"}, warning)
        self.report({"INFO"}, f"joints detected in {len(entries) - nobody} of {len(entries)} frames "
                              f"(person detector run {runs}x, tracked in between); "
                              f"scene frames {context.scene.frame_start}-{context.scene.frame_end}")
        return {"FINISHED"}

    def invoke(self, context, event):
        if self.scope != "SERIES" or context.window is None:
            return self.execute(context)
        try:
            steps = self._series_steps(context, figure.active(context.scene))
        except PhotoPoseError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        return self.run_steps(context, steps)

    def steps_done(self, context, value):
        return self._finish_series(context, figure.active(context.scene), *value)


class PHOTOPOSE_OT_pick_person(bpy.types.Operator):
    """Drag a box around the person to detect (for photos with several people); Esc or
    right-click cancels, Clear removes the box"""

    bl_idname = "photo_pose.pick_person"
    bl_label = "Pick Person"
    bl_options = {"REGISTER", "UNDO"}

    box: FloatVectorProperty(name="Box", size=4, default=(0.0, 0.0, 0.0, 0.0),
                             description="x0, y0, x1, y1 in photo pixels (top-left origin)")
    clear: BoolProperty(name="Clear", default=False, description="Remove the person box")

    @classmethod
    def poll(cls, context):
        return figure_ready(cls, context)

    @reports_errors
    def execute(self, context):
        fig = figure.active(context.scene)
        if self.clear:
            figure.set_detect_box(fig, None)
            self.report({"INFO"}, "person box removed: Detect Joints looks at the whole photo")
            return {"FINISHED"}
        photo = figure.photo_of(fig)
        width, height = photo_io.image_size(photo)
        x0, y0, x1, y1 = (float(v) for v in self.box)
        x0, x1 = sorted((max(0.0, min(x0, width)), max(0.0, min(x1, width))))
        y0, y1 = sorted((max(0.0, min(y0, height)), max(0.0, min(y1, height))))
        if x1 - x0 < blazepose.MIN_SIDE or y1 - y0 < blazepose.MIN_SIDE:
            raise InputError(f"the person box ({x0:.0f}, {y0:.0f})-({x1:.0f}, {y1:.0f}) is too small: drag a "
                             f"box of at least {blazepose.MIN_SIDE} x {blazepose.MIN_SIDE} px around the person")
        figure.set_detect_box(fig, (x0, y0, x1, y1))
        self.report({"INFO"}, f"person box {x1 - x0:.0f} x {y1 - y0:.0f} px: Detect Joints looks inside it")
        return {"FINISHED"}

    def invoke(self, context, event):
        if self.clear:
            return self.execute(context)
        self._start = None
        started = start_photo_tool(self, context, "Pick Person: drag a box around the person — Esc/right-click: cancel")
        if started == {"RUNNING_MODAL"}:
            self._old = figure.detect_box(self._fig)
        return started

    def modal(self, context, event):
        if event.type in {"ESC", "RIGHTMOUSE"}:
            figure.set_detect_box(self._fig, self._old)
            end_photo_tool(context)
            return {"CANCELLED"}
        if event.type not in {"LEFTMOUSE", "MOUSEMOVE"}:
            return {"PASS_THROUGH"}
        pixel = pixel_under_mouse(context, self._photo, event)
        if event.type == "LEFTMOUSE" and event.value == "PRESS":
            self._start = pixel
            return {"RUNNING_MODAL"}
        if self._start is None or pixel is None:
            return {"RUNNING_MODAL"}
        self.box = (*self._start, *pixel)
        if event.type == "MOUSEMOVE":
            figure.set_detect_box(self._fig, (*self._start, *pixel))  # drawn live by the overlay
            context.area.tag_redraw()
            return {"RUNNING_MODAL"}
        context.area.header_text_set(None)
        figure.set_detect_box(self._fig, self._old)
        return self.execute(context)


classes = (PHOTOPOSE_OT_detect_joints, PHOTOPOSE_OT_pick_person)
