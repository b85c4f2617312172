# SPDX-License-Identifier: GPL-3.0-or-later
"""The extension's keys: F flips the selected segment's near end (the one-key toggle between the
two depth choices, judged in the side-view inset), in Object and Pose mode of the 3D view --
where Blender's own keymap leaves F free.  Added to the add-on key configuration (absent under
``blender -b``) and removed again on unregister."""

from __future__ import annotations

import bpy

#: (keymap name, space type, operator, key) for each key the extension adds.
KEYS = (("Object Mode", "EMPTY", "photo_pose.flip_near_end", "F"),
        ("Pose", "EMPTY", "photo_pose.flip_near_end", "F"))
_added: list = []


def register_keymaps() -> None:
    keyconfig = bpy.context.window_manager.keyconfigs.addon
    if keyconfig is None:            # background mode: no key configuration
        return
    for name, space, idname, key in KEYS:
        keymap = keyconfig.keymaps.new(name=name, space_type=space)
        _added.append((keymap, keymap.keymap_items.new(idname, key, "PRESS")))


def unregister_keymaps() -> None:
    while _added:
        keymap, item = _added.pop()
        keymap.keymap_items.remove(item)
