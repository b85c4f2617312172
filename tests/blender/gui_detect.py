"""Runs in a real Blender with a window (under Xvfb): Detect Joints on a real photo, as a user sees it.

Default startup scene, the startup cube removed (it would stand in front of the photo); Add Photo
(scikit-image's cameraman, a real grey photo of a standing man), the view through the photo's camera with the sidebar on the Photo
Pose tab; *Detect Joints* invoked in that 3D view as its button does; *Create Rig*. Then, once
Blender has drawn the window after the last change (a draw handler counts the redraws, no fixed
sleep), a screenshot of the screen (``xwd | convert``: Blender's own screenshot is black under
Xvfb). Prints ``RESULT {json}`` and quits.

``blender --python gui_detect.py -- EXTENSION.zip WORK_DIR PHOTO``
"""

from __future__ import annotations

import os
import subprocess
import sys
import traceback

sys.path[:0] = [os.path.dirname(os.path.abspath(__file__)),
                os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, os.pardir, "bench")]
import harness  # noqa: E402
from gui_ipc import quit_blender  # noqa: E402

zip_path, work, photo_path = harness.args()[:3]
import bpy  # noqa: E402

bpy.context.preferences.view.show_splash = False   # the first-run splash would cover the view
out: dict = {"blender": bpy.app.version_string, "install": harness.install(zip_path, os.path.join(work, "user"))}
draws = {"n": 0}


def _count() -> None:
    draws["n"] += 1


def view3d():
    window = bpy.context.window_manager.windows[0]
    area = max((a for a in window.screen.areas if a.type == "VIEW_3D"), key=lambda a: a.width * a.height)
    return window, area, next(r for r in area.regions if r.type == "WINDOW")


def steps():
    cube = bpy.data.objects.get("Cube")
    if cube is not None:
        bpy.data.objects.remove(cube)
    out["add_photo"] = sorted(bpy.ops.photo_pose.add_photo(filepath=photo_path))
    window, area, region = view3d()
    space = area.spaces.active
    space.region_3d.view_perspective = "CAMERA"
    space.show_region_ui = True
    with bpy.context.temp_override(window=window, area=area, region=region):
        bpy.ops.view3d.view_center_camera()
    yield 0.2
    ui = next(r for r in area.regions if r.type == "UI")
    try:
        ui.active_panel_category = "Photo Pose"
    except (AttributeError, TypeError):
        pass
    fig = bpy.context.scene.photo_pose.figures[0]
    fig.model = "body25"
    bpy.context.scene.photo_pose.show_ghost = False   # the rig alone over the photo
    with bpy.context.temp_override(window=window, area=area, region=region):
        out["detect"] = sorted(bpy.ops.photo_pose.detect_joints("INVOKE_DEFAULT", scope="PHOTO"))
        out["create_rig"] = sorted(bpy.ops.photo_pose.create_rig())
    photo_io = harness.submodule("bridge.photo")
    out["markers"] = {j: list(photo_io.local_to_pixel(fig.photo, m.location))
                      for j, m in photo_io.markers(fig.photo).items()}
    out["person_box"] = list(harness.submodule("bridge.figure").person_box(fig) or [])
    with bpy.context.temp_override(window=window, area=area, region=region):
        bpy.ops.view3d.view_center_camera()   # again, now that the sidebar has its width
    # wait for two redraws of the 3D view after the last change (the sidebar and overlay drawn)
    area.tag_redraw()
    start = draws["n"]
    for _ in range(200):
        if draws["n"] >= start + 2:
            break
        area.tag_redraw()
        yield 0.05
    out["redraws"] = draws["n"] - start
    shot = os.path.join(work, "detect-joints.png")
    done = subprocess.run(f"xwd -root -silent | convert xwd:- {shot}", shell=True, capture_output=True, text=True)
    out["screenshot"] = shot if done.returncode == 0 and os.path.isfile(shot) else done.stderr[-500:]


def run():
    try:
        job = steps()

        def tick():
            try:
                return next(job)
            except StopIteration:
                quit_blender(out)
                return None
            except Exception:  # noqa: BLE001 - reported to the test
                out["error"] = traceback.format_exc()
                quit_blender(out)
                return None
        bpy.app.timers.register(tick, first_interval=0.5)
    except Exception:  # noqa: BLE001
        out["error"] = traceback.format_exc()
        quit_blender(out)


bpy.types.SpaceView3D.draw_handler_add(_count, (), "WINDOW", "POST_PIXEL")
run()
