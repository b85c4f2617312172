# SPDX-License-Identifier: GPL-3.0-or-later
"""The modal joint-marking tool: click each joint on the photo in turn."""

from __future__ import annotations

import bpy
from mathutils import Vector, geometry

from ..bridge import figure, single
from ..bridge import photo as photo_io
from ..core.errors import PhotoPoseError
from .common import figure_ready, reports_errors


class JointPlacer:
    """The tool's state, apart from events and the viewport (so tests can drive it).

    Joints are visited in the model's order.  Every step remembers what the
    joint's marker was before, so Ctrl+Z steps back one joint and Esc restores
    every marker as it was when the tool started.
    """

    def __init__(self, context, photo, joints):
        self.context, self.photo, self.joints = context, photo, list(joints)
        self.index = 0
        self.history: list[tuple[int, Vector | None]] = []
        found = photo_io.markers(photo)
        self.original = {j: (found[j].location.copy() if j in found else None) for j in self.joints}

    @property
    def current(self) -> str | None:
        return self.joints[self.index] if self.index < len(self.joints) else None

    def _remember(self) -> None:
        marker = photo_io.markers(self.photo).get(self.current)
        self.history.append((self.index, marker.location.copy() if marker else None))

    def _restore(self, joint: str, location: Vector | None) -> None:
        if location is None:
            photo_io.remove_marker(self.photo, joint)
        else:
            u, v = photo_io.local_to_pixel(self.photo, location)
            photo_io.set_marker(self.context, self.photo, joint, u, v)

    def place(self, u: float, v: float) -> None:
        self._remember()
        photo_io.set_marker(self.context, self.photo, self.current, u, v)
        self.index += 1

    def skip(self) -> None:
        """The current joint is hidden: no marker (the core infers it)."""
        self._remember()
        photo_io.remove_marker(self.photo, self.current)
        self.index += 1

    def back(self) -> None:
        if self.history:
            self.index, location = self.history.pop()
            self._restore(self.joints[self.index], location)

    def cancel(self) -> None:
        for joint, location in self.original.items():
            self._restore(joint, location)

    def header(self) -> str:
        if self.current is None:
            return "Photo Pose: all joints placed. Enter: accept, Ctrl+Z: back, Esc: cancel"
        side = "  (left = the subject's own left)" if self.current.startswith(("left", "right")) else ""
        return (f"Photo Pose: click {self.current.replace('_', ' ')} ({self.index + 1}/{len(self.joints)}){side}."
                "  Right-click/Backspace: hidden, Ctrl+Z: back, Enter: accept, Esc: cancel")


#: Keys the tool leaves to the viewport: its navigation (Numpad 0 is the camera view).
VIEW_KEYS = frozenset({"MIDDLEMOUSE", "WHEELUPMOUSE", "WHEELDOWNMOUSE", "TRACKPADPAN", "TRACKPADZOOM",
                       "HOME", "NUMPAD_PERIOD", "NUMPAD_PLUS", "NUMPAD_MINUS", "NUMPAD_SLASH"}
                      | {f"NUMPAD_{n}" for n in range(10)})


def handle(placer: JointPlacer, kind: str, value: str, ctrl: bool, pixel) -> str:
    """One event for the tool: ``'RUNNING'``, ``'FINISHED'``, ``'CANCELLED'`` or ``'PASS'``.

    ``pixel`` is the photo pixel under the mouse, or None when the mouse is off the photo.
    """
    if value != "PRESS":
        return "PASS" if kind in VIEW_KEYS or kind == "MOUSEMOVE" else "RUNNING"
    if kind == "ESC":
        placer.cancel()
        return "CANCELLED"
    if kind in ("RET", "NUMPAD_ENTER"):
        return "FINISHED"
    if kind == "Z" and ctrl:
        placer.back()
        return "RUNNING"
    if placer.current is None:
        return "RUNNING" if kind != "LEFTMOUSE" else "FINISHED"
    if kind == "LEFTMOUSE" and pixel is not None:
        placer.place(*pixel)
        return "RUNNING"
    if kind in ("RIGHTMOUSE", "BACK_SPACE"):
        placer.skip()
        return "RUNNING"
    return "PASS" if kind in VIEW_KEYS else "RUNNING"


def pixel_under_mouse(context, photo, event):
    """The photo pixel under the mouse in the 3D viewport, or None off the photo."""
    from bpy_extras import view3d_utils

    region, rv3d = context.region, context.region_data
    if region is None or rv3d is None:
        return None
    coord = (event.mouse_region_x, event.mouse_region_y)
    origin = view3d_utils.region_2d_to_origin_3d(region, rv3d, coord)
    direction = view3d_utils.region_2d_to_vector_3d(region, rv3d, coord)
    matrix = photo.matrix_world
    hit = geometry.intersect_line_plane(origin, origin + direction, matrix.translation,
                                        matrix.to_3x3() @ Vector((0, 0, 1)))
    if hit is None:
        return None
    u, v = photo_io.local_to_pixel(photo, matrix.inverted() @ hit)
    width, height = photo_io.image_size(photo)
    return (u, v) if 0 <= u <= width and 0 <= v <= height else None


def start_photo_tool(op, context, header: str, frame: bool = False) -> set[str]:
    """Start a modal tool that clicks on the active figure's photo (Pick Person, Measure Height):
    ``op._fig`` and ``op._photo`` set, the header says what to do, ``frame`` turns the view to the
    photo's camera.  Outside a 3D viewport ``op.execute`` runs instead; no photo: an error."""
    if context.area is None or context.area.type != "VIEW_3D":
        return op.execute(context)
    try:
        op._fig = figure.active(context.scene)
        op._photo = figure.photo_of(op._fig)
    except PhotoPoseError as exc:
        op.report({"ERROR"}, str(exc))
        return {"CANCELLED"}
    if frame:
        photo_io.look_through_camera(context, op._fig.camera)
    context.area.header_text_set(header)
    context.window_manager.modal_handler_add(op)
    return {"RUNNING_MODAL"}


def end_photo_tool(context) -> None:
    """The tool's header gone and its drawing redrawn."""
    context.area.header_text_set(None)
    context.area.tag_redraw()


class PHOTOPOSE_OT_place_joints(bpy.types.Operator):
    """Click each joint on the photo in turn (right-click: hidden, Ctrl+Z: back, Esc: cancel)"""

    bl_idname = "photo_pose.place_joints"
    bl_label = "Place Joints"
    bl_options = {"REGISTER", "UNDO", "BLOCKING"}

    @classmethod
    def poll(cls, context):
        if context.area is None or context.area.type != "VIEW_3D":
            cls.poll_message_set("Use it in a 3D Viewport")
            return False
        return figure_ready(cls, context)

    def invoke(self, context, event):
        return self._start(context)

    @reports_errors
    def _start(self, context):
        fig = figure.active(context.scene)
        photo = figure.photo_of(fig)
        model = figure.base_model(fig)
        self._placer = JointPlacer(context, photo, model.observed)
        photo_io.look_through_camera(context, fig.camera)          # the photo in view, framed
        context.area.header_text_set(self._placer.header())
        context.window_manager.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        photo = self._placer.photo
        pixel = pixel_under_mouse(context, photo, event) if event.type == "LEFTMOUSE" else None
        if event.type == "LEFTMOUSE" and event.value == "PRESS" and pixel is None and self._placer.current:
            self.report({"WARNING"}, "click on the photo")
        outcome = handle(self._placer, event.type, event.value, event.ctrl, pixel)
        if outcome == "PASS":
            return {"PASS_THROUGH"}
        if outcome == "RUNNING":
            context.area.header_text_set(self._placer.header())
            return {"RUNNING_MODAL"}
        context.area.header_text_set(None)
        if outcome == "CANCELLED":
            return {"CANCELLED"}
        return self._accept(context)

    @reports_errors
    def _accept(self, context):
        fig = figure.active(context.scene)
        single.set_scale(fig)
        placed = len(photo_io.markers(self._placer.photo))
        self.report({"INFO"}, f"{placed} of {len(self._placer.joints)} joints marked")
        return {"FINISHED"}


classes = (PHOTOPOSE_OT_place_joints,)
