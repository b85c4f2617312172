# SPDX-License-Identifier: GPL-3.0-or-later
"""The depth-ambiguity ghost: a faint drawing, in the 3D viewport, of where the selected
segment's limb would go if its near end were flipped."""

from __future__ import annotations

import bpy

from .bridge import figure, single
from .core.errors import PhotoPoseError

_handle = None
GHOST_COLOR = (1.0, 0.55, 0.1, 0.45)
#: The last ghost drawn, ``(its single.ghost_key, its lines)``: redraws reuse it until something changes.
_last: list = [None, []]


def _draw() -> None:
    scene = bpy.context.scene
    settings = getattr(scene, "photo_pose", None)
    if settings is None or not settings.show_ghost:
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
    import gpu
    from gpu_extras.batch import batch_for_shader

    shader = gpu.shader.from_builtin("UNIFORM_COLOR")
    coords = [tuple(p) for line in lines for p in line]
    batch = batch_for_shader(shader, "LINES", {"pos": coords})
    gpu.state.blend_set("ALPHA")
    gpu.state.line_width_set(3.0)
    shader.bind()
    shader.uniform_float("color", GHOST_COLOR)
    batch.draw(shader)
    gpu.state.line_width_set(1.0)
    gpu.state.blend_set("NONE")


def register_overlay() -> None:
    global _handle
    _handle = bpy.types.SpaceView3D.draw_handler_add(_draw, (), "WINDOW", "POST_VIEW")


def unregister_overlay() -> None:
    global _handle
    if _handle is not None:
        bpy.types.SpaceView3D.draw_handler_remove(_handle, "WINDOW")
        _handle = None
    _last[:] = [None, []]
