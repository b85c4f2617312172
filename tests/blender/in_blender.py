"""Runs inside Blender's Python (a bpy venv): install the built extension the way users do,
enable it, use its core, disable and enable again, and report JSON on one ``RESULT`` line.

``python in_blender.py EXTENSION.zip USER_DIR INPUT.json``
"""

from __future__ import annotations

import json
import os
import sys

sys.path[:0] = [os.path.dirname(os.path.abspath(__file__)),  # the scripts beside this one
                os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, os.pardir, "bench")]  # harness
import harness  # noqa: E402

zip_path, user_dir, input_path = harness.args()[:3]
harness.isolate(user_dir)  # never touch the real home folder

import bpy  # noqa: E402  (after the environment is set)
import addon_utils  # noqa: E402

MODULE = harness.MODULE


def type_names() -> set[str]:
    return {name for name in dir(bpy.types)}


report: dict = {"blender": bpy.app.version_string}
before = type_names()
report["scene_props_before"] = hasattr(bpy.types.Scene, "photo_pose")
report["install"] = harness.install(zip_path, user_dir)
report["scene_props"] = hasattr(bpy.types.Scene, "photo_pose")
report["enabled"] = list(addon_utils.check(MODULE))

# The core, as Blender's Python (and Blender's numpy) sees it inside the installed extension.
import importlib  # noqa: E402

core = importlib.import_module(MODULE + ".core")
reconstruct = importlib.import_module(MODULE + ".core.solve.reconstruct")
doc = json.load(open(input_path))
model = core.load_model(doc["model"])
result = reconstruct.reconstruct(model, reconstruct.parse_points(model, doc["points"]),
                                 s="min", near="auto")
report["numpy"] = sys.modules["numpy"].__version__
report["frame"] = result.frame(0)
try:
    reconstruct.reconstruct(model, reconstruct.parse_points(model, doc["points"]), s=0.5 * float(result.s[0]))
except core.PhotoPoseError as exc:
    report["typed_error"] = type(exc).__name__

# Every operator on an empty scene: unavailable (poll) or a reported error, never a traceback.
import io  # noqa: E402
import contextlib  # noqa: E402

def scene_state() -> dict:
    """What a refused operator must leave as it was: every data-block list's names, the scene's
    frames, and the extension's own settings."""
    scene = bpy.context.scene
    lists = {attr: sorted(item.name for item in getattr(bpy.data, attr))
             for attr in ("objects", "meshes", "armatures", "actions", "images", "cameras", "collections",
                          "scenes", "texts", "materials")}
    settings = scene.photo_pose
    return {"data": lists, "frames": [scene.frame_start, scene.frame_end, scene.frame_current],
            "figures": len(settings.figures), "figure_index": settings.figure_index,
            "settings": sorted(settings.keys())}


empty = {}
empty_unchanged = {}
for name in dir(bpy.ops.photo_pose):
    op = getattr(bpy.ops.photo_pose, name)
    before_op = scene_state()
    captured = io.StringIO()
    with contextlib.redirect_stderr(captured):
        try:
            outcome = sorted(op())
        except RuntimeError as exc:  # poll failed, or an ERROR report
            outcome = ["poll" if "poll()" in str(exc) else "ERROR"]
        except Exception as exc:  # noqa: BLE001 - a bug: reported to the test
            outcome = [f"{type(exc).__name__}: {exc}"]
    empty[name] = outcome
    empty_unchanged[name] = scene_state() == before_op
report["empty_scene"] = empty
report["empty_scene_unchanged"] = empty_unchanged   # each refused call left the scene as it was
# Each operator's bl_options, from the classes the extension registers: the test checks that every
# operator that changes the scene has UNDO (Blender pushes an undo step only for those).
operator_classes = importlib.import_module(MODULE + ".operators").classes
report["operator_options"] = {cls.bl_idname: sorted(getattr(cls, "bl_options", ())) for cls in operator_classes}

# Disable, enable, disable: nothing may stay behind.
overlay = importlib.import_module(MODULE + ".overlay")
draw_handles = list(overlay._handles)
had_handler = len(draw_handles) == 2          # the ghost (3D) and the side-view inset (pixels)


def our_app_handlers() -> list[str]:
    """The extension's functions in any of bpy.app.handlers' lists (frame change, load, ...)."""
    found = []
    for name in dir(bpy.app.handlers):
        handlers = getattr(bpy.app.handlers, name)
        if isinstance(handlers, list):
            found += [f"{name}: {getattr(f, '__qualname__', f)}" for f in handlers
                      if getattr(f, "__module__", "").startswith(MODULE)]
    return found


def our_keys() -> list[str]:
    """The extension's keys in the add-on key configuration ("keymap: operator key")."""
    keyconfig = bpy.context.window_manager.keyconfigs.addon
    return sorted(f"{km.name}: {kmi.idname} {kmi.type}" for km in (keyconfig.keymaps if keyconfig else ())
                  for kmi in km.keymap_items if kmi.idname.startswith("photo_pose."))


report["app_handlers_enabled"] = our_app_handlers()
report["keys_enabled"] = our_keys()
addon_utils.disable(MODULE, default_set=True)
report["draw_handlers_removed"] = had_handler and not overlay._handles
report["draw_handler_left_behind"] = False
for handle in draw_handles:   # the viewport's handlers themselves are gone: removing one again is refused
    try:
        bpy.types.SpaceView3D.draw_handler_remove(handle, "WINDOW")
        report["draw_handler_left_behind"] = True
    except ValueError:
        pass
report["app_handlers_after_disable"] = our_app_handlers()
report["keys_after_disable"] = our_keys()
report["after_disable"] = sorted(type_names() - before)
report["scene_props_after_disable"] = hasattr(bpy.types.Scene, "photo_pose")
addon_utils.enable(MODULE, default_set=True)
report["reenabled"] = list(addon_utils.check(MODULE))
addon_utils.disable(MODULE, default_set=True)
report["after_second_disable"] = sorted(type_names() - before)
print("RESULT " + json.dumps(report))
