# SPDX-License-Identifier: GPL-3.0-or-later
"""Viewport drawings: the joint overlay (markers ringed in their side's colour, lines between
joints, hidden joints where the solve puts them, names), the depth-ambiguity ghost (a magenta drawing of where the selected segment's
limb would go if its near end were flipped), the side-view inset (the pose and that ghost seen
from the side, in the corner of every 3D view: depth is what a flip changes, and the camera view
where the user works cannot show it), and the person boxes of Detect Joints (the box the user
drew, white; the detected person's, green)."""

from __future__ import annotations

import bpy

from .bridge import figure, single
from .core.errors import PhotoPoseError

_handles: list = []
GHOST_COLOR = (1.0, 0.25, 0.85, 0.85)      # magenta: unlike Blender's selection orange
POSE_COLOR = (0.55, 0.8, 1.0, 0.95)
HIDDEN_COLOR = (0.55, 0.8, 1.0, 0.35)      # a segment ending in an inferred (hidden) joint
SELECTED_COLOR = (1.0, 0.85, 0.2, 1.0)
PICK_COLOR = (1.0, 1.0, 1.0, 0.9)
PERSON_COLOR = (0.2, 0.9, 0.35, 0.8)
INSET_BACK = (0.08, 0.08, 0.09, 0.82)
INSET_TEXT = (0.9, 0.9, 0.9, 1.0)
#: The inset's size and margin in pixels at a UI scale of 1.
INSET_SIZE = (190, 220)
INSET_MARGIN = 12
#: The joint overlay: markers ringed by side (the subject's left blue, right red, the middle
#: white), lines between marked joints, hidden joints where the solve puts them, grey.
LEFT_COLOR = (0.35, 0.65, 1.0, 1.0)
RIGHT_COLOR = (1.0, 0.42, 0.3, 1.0)
MIDDLE_COLOR = (1.0, 1.0, 1.0, 1.0)
LINK_COLOR = (1.0, 1.0, 1.0, 0.55)
HIDDEN_JOINT_COLOR = (0.75, 0.75, 0.75, 0.85)
RING_POINTS = 20
#: The last flip drawn, ``(its single.ghost_key, its single.FlipView, its world lines)``: redraws
#: reuse it until something changes.
_last: list = [None, None, []]
#: The last joint overlay drawn, ``(its key, its drawing)``.
_joints: list = [None, None]
def box_lines(fig) -> list[tuple[tuple[float, float, float, float], list]]:
    """(colour, world-space line segments) of the figure's person boxes and height ruler on its photo."""
    from .bridge import photo as photo_io

    photo = fig.photo
    if photo is None or photo.data is None or not photo.visible_get():
        return []
    out = []
    for colour, box in ((PICK_COLOR, figure.detect_box(fig)), (PERSON_COLOR, figure.person_box(fig))):
        if box is None:
            continue
        x0, y0, x1, y1 = box[:4]
        corners = [photo.matrix_world @ photo_io.pixel_to_local(photo, u, v)
                   for u, v in ((x0, y0), (x1, y0), (x1, y1), (x0, y1))]
        out.append((colour, [(tuple(corners[k]), tuple(corners[(k + 1) % 4])) for k in range(4)]))
    ruler = figure.ruler(fig)
    if ruler is not None:               # Measure Height: head to feet
        ends = [tuple(photo.matrix_world @ photo_io.pixel_to_local(photo, u, v)) for u, v in (ruler[:2], ruler[2:])]
        out.append((PICK_COLOR, [tuple(ends)]))
    return out


def side_color(joint: str) -> tuple[float, float, float, float]:
    """A joint's colour by the subject's side (its name says which)."""
    words = joint.lower().replace("-", "_").split("_")
    if "left" in words or words[0] == "l":
        return LEFT_COLOR
    if "right" in words or words[0] == "r":
        return RIGHT_COLOR
    return MIDDLE_COLOR


def _on_photo(photo, camera, world):
    """Where the camera's ray through world point ``world`` meets the photo, world space."""
    from mathutils import Vector

    inverse = photo.matrix_world.inverted()
    local = inverse @ Vector(world)
    if camera is not None and camera.data is not None and camera.data.type == "PERSP":
        eye = inverse @ camera.matrix_world.translation
        if abs(local.z - eye.z) < 1e-12:
            return None
        t = eye.z / (eye.z - local.z)
        local = eye + (local - eye) * t
    return photo.matrix_world @ Vector((local.x, local.y, 0.0))


def _ring(photo, centre, radius: float, dashed: bool = False) -> list:
    """A circle of ``radius`` (world units) around ``centre`` in the photo's plane, as lines."""
    import math

    x = photo.matrix_world.to_3x3().col[0].normalized() * radius
    y = photo.matrix_world.to_3x3().col[1].normalized() * radius
    points = [centre + x * math.cos(2 * math.pi * k / RING_POINTS) + y * math.sin(2 * math.pi * k / RING_POINTS)
              for k in range(RING_POINTS + 1)]
    lines = [(tuple(points[k]), tuple(points[k + 1])) for k in range(RING_POINTS)]
    return lines[::2] if dashed else lines


def joint_drawing(fig) -> dict:
    """The figure's joint overlay in world space: ``{"lines": [(colour, width, lines)], "labels":
    [(world point, text, colour)]}`` -- a ring per marker in its side's colour (its size follows
    the photo), a line between the markers of each segment, and each hidden joint (no marker, or
    hidden on this frame) where the solve puts it on the photo: a dashed grey ring, grey lines to
    its neighbours and its name with "(hidden)".  Empty when there is no photo."""
    from .bridge import photo as photo_io

    photo = fig.photo
    if photo is None or photo.data is None or not photo.visible_get():
        return {"lines": [], "labels": []}
    model = figure.model_of(fig)
    shown = {joint: m.matrix_world.translation.copy() for joint, m in photo_io.markers(photo).items()
             if not m.hide_viewport and joint in model.joints}
    radius = 0.012 * photo.scale[0] * max(photo.empty_display_size, 1e-9)
    hidden: dict = {}
    if shown and len(shown) < len(model.observed):
        try:
            _, world = single.world_targets(fig)
            hidden = {j: p for j, p in ((j, _on_photo(photo, fig.camera, world[j])) for j in model.observed
                                        if j not in shown) if p is not None}
        except PhotoPoseError:
            hidden = {}
    by_colour: dict = {}
    for joint, centre in shown.items():
        by_colour.setdefault(side_color(joint), []).extend(_ring(photo, centre, radius))
    links, faint = [], []
    for seg in model.segments:
        ends = [shown.get(seg.a, hidden.get(seg.a)), shown.get(seg.b, hidden.get(seg.b))]
        if ends[0] is None or ends[1] is None:
            continue
        (links if seg.a in shown and seg.b in shown else faint).append((tuple(ends[0]), tuple(ends[1])))
    dashed = [line for centre in hidden.values() for line in _ring(photo, centre, radius, dashed=True)]
    lines = [(LINK_COLOR, 1.5, links), (HIDDEN_JOINT_COLOR, 1.0, faint), (HIDDEN_JOINT_COLOR, 2.0, dashed)]
    lines += [(colour, 2.0, ring) for colour, ring in by_colour.items()]
    labels = [(tuple(p), joint.replace("_", " "), side_color(joint)) for joint, p in shown.items()]
    labels += [(tuple(p), joint.replace("_", " ") + " (hidden)", HIDDEN_JOINT_COLOR) for joint, p in hidden.items()]
    return {"lines": [item for item in lines if item[2]], "labels": labels}


def _ui_scale() -> float:
    return bpy.context.preferences.system.ui_scale


def inset_rect(area, region) -> tuple[float, float, float, float]:
    """The side-view inset's ``(x, y, width, height)`` in ``region`` pixels (origin bottom left):
    the bottom-left corner, clear of the toolbar, an asset shelf and the last operator's panel
    (Adjust Last Operation) when they overlap the view."""
    scale = _ui_scale()
    margin = INSET_MARGIN * scale
    left = bottom = margin
    for other in area.regions:
        if other.width <= 1 or other.height <= 1:
            continue
        if other.type == "TOOLS" and other.x <= region.x + 1:
            left += other.width
        elif other.type in ("ASSET_SHELF", "ASSET_SHELF_HEADER") and other.y <= region.y + 1:
            bottom += other.height
        elif other.type == "HUD":
            bottom = max(bottom, other.y - region.y + other.height + margin)
    return left, bottom, INSET_SIZE[0] * scale, INSET_SIZE[1] * scale


def inset_drawing(view: single.FlipView, rect: tuple[float, float, float, float]) -> dict:
    """What the inset draws for ``view`` in ``rect``, in region pixels: ``{"lines": [(colour,
    width, [(p, q), ...]), ...], "texts": [(x, y, text), ...], "camera": triangle}``.  The
    pose's segments (those ending in a hidden joint fainter), the selected segment in yellow,
    what its flip would move in magenta; depth runs left to right away from the camera, which
    sits at the left edge; both poses share one scale that fits them."""
    x, y, w, h = rect
    scale = _ui_scale()
    pad, title = 10 * scale, 18 * scale
    box = (x + pad + 14 * scale, y + pad + title, x + w - pad, y + h - pad - title)   # room for the camera
    now, alt = view.side()
    model = view.now.model
    points = [now] + ([alt[view.moved]] if view.moved.any() else [])
    import numpy as np

    stacked = np.concatenate(points)
    low, high = stacked.min(axis=0), stacked.max(axis=0)
    span = np.maximum(high - low, 0.2 * model.figure_height)
    unit = min((box[2] - box[0]) / span[0], (box[3] - box[1]) / span[1])
    centre = (low + high) / 2
    middle = ((box[0] + box[2]) / 2, (box[1] + box[3]) / 2)

    def at(p):
        return (middle[0] + (p[0] - centre[0]) * unit, middle[1] + (p[1] - centre[1]) * unit)

    hidden = view.now.inferred[0]
    chosen = model.tree[view.segment]
    pose, faint, ghost, selected = [], [], [], []
    for seg in model.segments:
        a, b = model.joint_index(seg.a), model.joint_index(seg.b)
        line = (at(now[a]), at(now[b]))
        if {seg.a, seg.b} == {chosen.a, chosen.b}:
            selected.append(line)
        else:
            (faint if hidden[a] or hidden[b] else pose).append(line)
        if view.moved[a] or view.moved[b]:
            ghost.append((at(alt[a]), at(alt[b])))
    change = view.depth_change()
    name = chosen.name.replace("_", " ")
    hint = f"F flips {name}" if change >= 0.04 else f"{name}: in the photo plane"
    cam_x, cam_y = x + pad, middle[1]
    return {"lines": [(faint_c, 2.0 * scale, lines) for faint_c, lines in
                      ((HIDDEN_COLOR, faint), (POSE_COLOR, pose), (GHOST_COLOR, ghost), (SELECTED_COLOR, selected))
                      if lines],
            "texts": [(x + pad, y + h - pad - 11 * scale, "Side view  (camera left)"),
                      (x + pad, y + pad, hint)],
            "camera": [(cam_x, cam_y - 6 * scale), (cam_x, cam_y + 6 * scale), (cam_x + 10 * scale, cam_y)]}


def _shader(name: str):
    import gpu

    return gpu.shader.from_builtin(name)


def _draw_lines(colour, lines, width: float, viewport: tuple[float, float]) -> None:
    """Lines ``width`` pixels wide (the polyline shader: wide lines on every GPU backend)."""
    import gpu
    from gpu_extras.batch import batch_for_shader

    shader = _shader("POLYLINE_UNIFORM_COLOR")
    batch = batch_for_shader(shader, "LINES", {"pos": [tuple(p) for line in lines for p in line]})
    gpu.state.blend_set("ALPHA")
    shader.bind()
    shader.uniform_float("viewportSize", viewport)
    shader.uniform_float("lineWidth", width)
    shader.uniform_float("color", colour)
    batch.draw(shader)
    gpu.state.blend_set("NONE")


def _draw_tris(colour, tris) -> None:
    import gpu
    from gpu_extras.batch import batch_for_shader

    shader = _shader("UNIFORM_COLOR")
    batch = batch_for_shader(shader, "TRIS", {"pos": [p for tri in tris for p in tri]})
    gpu.state.blend_set("ALPHA")
    shader.bind()
    shader.uniform_float("color", colour)
    batch.draw(shader)
    gpu.state.blend_set("NONE")


def _cached(scene, joints: bool, flip: bool) -> tuple[dict | None, single.FlipView | None]:
    """The active figure's joint overlay (``joints``) and :class:`single.FlipView` with its ghost
    lines (``flip``), each cached by one ``single.ghost_key`` a draw: the viewport redraws often
    and both change only with it.  None for what cannot be drawn or solved (the panel says why)."""
    fig = figure.active_or_none(scene)
    if fig is None:
        return None, None
    try:
        key = single.ghost_key(fig)
    except PhotoPoseError:
        return None, None
    drawing = view = None
    if joints:
        try:
            if key != _joints[0]:
                _joints[:] = [None, None]
                _joints[:] = [key, joint_drawing(fig)]
            drawing = _joints[1]
        except PhotoPoseError:
            pass
    if flip:
        try:
            if key != _last[0]:
                _last[:] = [None, None, []]
                found = single.flip_view(fig)
                _last[:] = [key, found, single.ghost_lines(fig, found) if found is not None else []]
            view = _last[1]
        except PhotoPoseError:
            pass
    return drawing, view


def _draw_view() -> None:
    scene = bpy.context.scene
    settings = getattr(scene, "photo_pose", None)
    if settings is None:
        return
    region = bpy.context.region
    viewport = (region.width, region.height)
    fig = figure.active_or_none(scene)
    if fig is not None:
        for colour, lines in box_lines(fig):
            _draw_lines(colour, lines, 2.0, viewport)
    drawing, view = _cached(scene, settings.show_joints, settings.show_ghost)
    for colour, width, lines in (drawing or {}).get("lines", ()):
        _draw_lines(colour, lines, width, viewport)
    if view is not None and _last[2]:
        _draw_lines(GHOST_COLOR, _last[2], 3.0, viewport)


def _draw_names(drawing: dict | None) -> None:
    """The joints' names beside their markers (region pixels)."""
    import blf
    from bpy_extras import view3d_utils

    if not drawing or not drawing["labels"]:
        return
    region, view = bpy.context.region, bpy.context.region_data
    scale = _ui_scale()
    blf.size(0, 10 * scale)
    blf.enable(0, blf.SHADOW)                 # readable on a light photo and on a dark one
    blf.shadow(0, 3, 0.0, 0.0, 0.0, 0.9)
    blf.shadow_offset(0, 1, -1)
    for world, text, colour in drawing["labels"]:
        at = view3d_utils.location_3d_to_region_2d(region, view, world)
        if at is None:
            continue
        blf.color(0, *colour)
        blf.position(0, at.x + 7 * scale, at.y + 4 * scale, 0)
        blf.draw(0, text)
    blf.disable(0, blf.SHADOW)


def _draw_pixels() -> None:
    settings = getattr(bpy.context.scene, "photo_pose", None)
    if settings is None:
        return
    drawing, view = _cached(bpy.context.scene, settings.show_joints and settings.show_names, settings.show_inset)
    _draw_names(drawing)
    if view is not None:
        _draw_inset(view)


def _draw_inset(view: single.FlipView) -> None:
    import blf

    area, region = bpy.context.area, bpy.context.region
    x, y, w, h = rect = inset_rect(area, region)
    drawing = inset_drawing(view, rect)
    _draw_tris(INSET_BACK, [((x, y), (x + w, y), (x + w, y + h)), ((x, y), (x + w, y + h), (x, y + h))])
    _draw_tris(INSET_TEXT, [drawing["camera"]])
    for colour, width, lines in drawing["lines"]:
        _draw_lines(colour, lines, width, (region.width, region.height))
    blf.size(0, 11 * _ui_scale())
    blf.color(0, *INSET_TEXT)
    for tx, ty, text in drawing["texts"]:
        blf.position(0, tx, ty, 0)
        blf.draw(0, text)


def register_overlay() -> None:
    _handles.append(bpy.types.SpaceView3D.draw_handler_add(_draw_view, (), "WINDOW", "POST_VIEW"))
    _handles.append(bpy.types.SpaceView3D.draw_handler_add(_draw_pixels, (), "WINDOW", "POST_PIXEL"))


def unregister_overlay() -> None:
    while _handles:
        bpy.types.SpaceView3D.draw_handler_remove(_handles.pop(), "WINDOW")
    _last[:] = [None, None, []]
    _joints[:] = [None, None]
