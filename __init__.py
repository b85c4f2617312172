# SPDX-License-Identifier: GPL-3.0-or-later
"""Photo Pose: pose a 3D rig from photographs (Taylor, CVIU 2000).

Registration lives here and only here: every submodule exposes a ``classes``
tuple; :func:`register` registers them in order, then adds ``Scene.photo_pose`` and
the viewport's ghost and side-view overlay, the F key, the series' frame-change handler and the
``photo_pose`` command-line command (``blender -c photo_pose``);
:func:`unregister` does exactly the reverse.  The solver itself is the
Blender-free ``core`` package; ``bridge`` converts between the two worlds.
"""

from . import keymaps, operators, overlay, panels, properties

_modules = (properties, operators, panels)
_cli_handle = None


def _classes():
    for module in _modules:
        yield from module.classes


def register():
    import bpy

    for cls in _classes():
        bpy.utils.register_class(cls)
    properties.register_properties()
    overlay.register_overlay()
    keymaps.register_keymaps()
    from .bridge import series

    series.register_handlers()
    from . import cli

    global _cli_handle
    _cli_handle = bpy.utils.register_cli_command("photo_pose", cli.cli_command)


def unregister():
    import bpy

    global _cli_handle
    if _cli_handle is not None:
        bpy.utils.unregister_cli_command(_cli_handle)
        _cli_handle = None
    from .bridge import series

    series.unregister_handlers()
    keymaps.unregister_keymaps()
    overlay.unregister_overlay()
    properties.unregister_properties()
    for cls in reversed(list(_classes())):
        bpy.utils.unregister_class(cls)
