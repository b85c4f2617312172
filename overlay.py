# SPDX-License-Identifier: GPL-3.0-or-later
"""Viewport drawings: the depth-ambiguity ghost (a faint drawing of where the selected segment's
limb would go if its near end were flipped), and the person boxes of Detect Joints (the box the
user drew, white; the detected person's, green)."""

from __future__ import annotations

import bpy

from .bridge import figure, single
from .core.errors import PhotoPoseError

_handle = None
GHOST_COLOR = (1.0, 0.55, 0.1, 0.45)
PICK_COLOR = (1.0, 1.0, 1.0, 0.9)
PERSON_COLOR = (0.2, 0.9, 0.35, 0.8)
#: The last ghost drawn, ``(its single.ghost_key, its lines)``: redraws reuse it until something changes.
_last: list = [None, []]


def box_lines(fig) -> list[tuple[tuple[float, float, float, float], list]]:
    """(colour, world-space line segments) of the figure's person boxes on its photo."""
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
    return out


def _draw_lines(colour, lines, width: float) -> None:
    import gpu
    from gpu_extras.batch import batch_for_shader

    shader = gpu.shader.from_builtin("UNIFORM_COLOR")
    batch = batch_for_shader(shader, "LINES", {"pos": [tuple(p) for line in lines for p in line]})
    gpu.state.blend_set("ALPHA")
    gpu.state.line_width_set(width)
    shader.bind()
    shader.uniform_float("color", colour)
    batch.draw(shader)
    gpu.state.line_width_set(1.0)
    gpu.state.blend_set("NONE")


def _draw() -> None:
    scene = bpy.context.scene
    settings = getattr(scene, "photo_pose", None)
    if settings is None:
        return
    fig = figure.active_or_none(scene)
    if fig is not None:
        for colour, lines in box_lines(fig):
            _draw_lines(colour, lines, 2.0)
    if not settings.show_ghost:
        return
    try:
        fig = figure.active(scene)
        key = single.ghost_key(fig)
        if key != _last[0]:
            _last[:] = [None, []]
            _last[:] = [key, single.ghost_lines(fig)]
        lines = _last[1]
    except PhotoPoseError:
        return
    if not lines:
        return
    _draw_lines(GHOST_COLOR, lines, 3.0)


def register_overlay() -> None:
    global _handle
    _handle = bpy.types.SpaceView3D.draw_handler_add(_draw, (), "WINDOW", "POST_VIEW")


def unregister_overlay() -> None:
    global _handle
    if _handle is not None:
        bpy.types.SpaceView3D.draw_handler_remove(_handle, "WINDOW")
        _handle = None
    _last[:] = [None, []]
