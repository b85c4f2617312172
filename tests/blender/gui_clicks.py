"""Runs in a real Blender window (under Xvfb), driven from outside by ``gui_drive.py`` with
real mouse clicks, drags and keys (xdotool).  ``blender --python gui_clicks.py -- ZIP WORK SAMPLE``

Blender side:
* set up a photo seen through its camera, with the sidebar open on the Photo Pose tab (so its
  panel really draws: a failing ``draw()`` prints a traceback, which the test refuses);
* start ``photo_pose.place_joints`` in the 3D viewport and write where each joint's photo pixel
  is on the window (``targets.json``);
* then serve the driver's requests, one file each (``request-N.json`` -> ``response-N.json``):
  - ``locate``: where a sidebar button is (``gui_locate.py``: Blender's own hit test);
  - ``record``: the scene's state after a step (optionally waiting for the operator that the
    click should have run, or for a property to change), kept in the report under the step's name;
  - ``markers``: the joints marked so far (the driver waits for each click to land);
  - ``rig_point``: where the rig's spine is in the 3D view (to select the rig with a click);
  - ``quit``: print ``RESULT {json}`` and quit.
The pytest side asserts on the report.
"""

from __future__ import annotations

import json
import os
import sys
import time
import traceback

sys.path[:0] = [os.path.dirname(os.path.abspath(__file__)),  # the scripts beside this one
                os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, os.pardir, "bench")]  # harness
import gui_ipc  # noqa: E402
import gui_locate  # noqa: E402
import harness  # noqa: E402

zip_path, work, sample = harness.args()[:3]
import bpy  # noqa: E402
from bpy_extras import view3d_utils  # noqa: E402
from bpy_extras.object_utils import world_to_camera_view  # noqa: E402

out: dict = {"blender": bpy.app.version_string, "install": harness.install(zip_path, os.path.join(work, "user")),
             "steps": {}}
SKIP = "left_elbow"


def view3d():
    window = bpy.context.window_manager.windows[0]
    area = max((a for a in window.screen.areas if a.type == "VIEW_3D"), key=lambda a: a.width * a.height)
    region = next(r for r in area.regions if r.type == "WINDOW")
    return window, area, region


def sidebar():
    window, area, _ = view3d()
    return window, area, next(r for r in area.regions if r.type == "UI")


def figure():
    return bpy.context.scene.photo_pose.figures[0]


def setup():
    try:
        doc = json.load(open(sample))
        bpy.context.preferences.view.smooth_view = 0   # views change at once: no transition to wait out
        # the startup cube stays: Add Photo stands the photo clear of it (#14)
        out["cube_kept"] = bpy.data.objects.get("Cube") is not None
        path = os.path.splitext(sample)[0] + ".png"  # the sample's stand-in photo
        if not os.path.exists(path):
            path = harness.make_photo(os.path.join(work, "photo.png"), *doc["image_size"])
        window, area, region = view3d()
        space = area.spaces.active
        out["view_before_add_photo"] = space.region_3d.view_perspective
        with bpy.context.temp_override(window=window, area=area, region=region):   # as the sidebar calls it
            bpy.ops.photo_pose.add_photo(filepath=path)
        out["view_after_add_photo"] = space.region_3d.view_perspective          # the camera's, by itself
        space.show_region_ui = True  # the sidebar, on the Photo Pose tab: its panel really draws
        bpy.ops.wm.redraw_timer(type="DRAW_WIN_SWAP", iterations=1)
        _, _, ui = sidebar()
        try:  # the tab list exists once the sidebar has drawn
            ui.active_panel_category = "Photo Pose"
            out["tab"] = ui.active_panel_category
        except (AttributeError, TypeError) as exc:  # read-only before Blender 4.2
            out["tab"] = f"not selectable: {exc}"
        ui.tag_redraw()
        bpy.ops.wm.redraw_timer(type="DRAW_WIN_SWAP", iterations=1)
        with bpy.context.temp_override(window=window, area=area, region=region):
            out["invoke"] = sorted(bpy.ops.photo_pose.place_joints("INVOKE_DEFAULT"))   # it frames the photo
        space.region_3d.update()
        photo_io = harness.submodule("bridge.photo")
        photo = figure().photo
        # the framed photo clear of the sidebar (#14: region overlap hid its right side)
        out["frame_px"] = list(photo_io.camera_frame_px(bpy.context.scene, region, space.region_3d, figure().camera))
        out["visible_px"] = list(photo_io.visible_part(area, region))
        out["region_width"] = region.width
        model = harness.submodule("core.model").load_model("taylor_human")
        targets = []
        for joint in model.observed:
            u, v = doc["points"][joint]
            world = photo.matrix_world @ photo_io.pixel_to_local(photo, u, v)
            x, y = view3d_utils.location_3d_to_region_2d(region, space.region_3d, world)
            # window coordinates, origin top-left, as X11 sees them
            targets.append({"joint": joint, "skip": joint == SKIP,
                            "x": region.x + x, "y": window.height - 1 - (region.y + y)})
        out["expected"] = {j: p for j, p in doc["points"].items() if j != SKIP}
        write_json("targets.json", {"targets": targets, "window": [window.width, window.height]})
        bpy.app.timers.register(serve, first_interval=0.2)
    except Exception:  # noqa: BLE001 - reported to the test
        out["error"] = traceback.format_exc()
        print("RESULT " + json.dumps(out), flush=True)
        bpy.ops.wm.quit_blender()


def write_json(name: str, data) -> None:
    gui_ipc.write_json(work, name, data)


# ----------------------------------------------------------------------------- the scene's state

def last_operator() -> dict | None:
    """The newest operator in Blender's own history (what a click really ran), with its properties."""
    ops = bpy.context.window_manager.operators
    if not len(ops):
        return None
    op = ops[-1]
    module, _, name = op.bl_idname.partition("_OT_")
    props = {key: getattr(op.properties, key) for key in op.properties.bl_rna.properties.keys() if key != "rna_type"}
    return {"idname": f"{module.lower()}.{name}", "pointer": op.as_pointer(),
            "properties": {k: v for k, v in props.items() if isinstance(v, (str, int, float, bool))}}


def rig_pixels(fig) -> dict:
    """Each joint of the rig, through the figure's camera, in photo pixels (origin top left)."""
    if fig.rig is None:
        return {}
    bpy.context.view_layer.update()
    model = harness.submodule("core.model").load_model(fig.model)
    width, height = fig.photo.data.size
    joints = {}
    for seg in model.tree:
        bone = fig.rig.pose.bones.get(seg.name)
        if bone is None:
            continue
        for joint, point in ((seg.a, bone.head), (seg.b, bone.tail)):
            p = world_to_camera_view(bpy.context.scene, fig.camera, fig.rig.matrix_world @ point)
            joints[joint] = [p.x * width, (1 - p.y) * height]
    return joints


def state() -> dict:
    fig = figure()
    photo_io = harness.submodule("bridge.photo")
    markers = {j: list(photo_io.local_to_pixel(fig.photo, m.location)) for j, m in photo_io.markers(fig.photo).items()}
    rig = rig_pixels(fig)
    reprojection = [max(abs(a - b) for a, b in zip(rig[j], p)) for j, p in markers.items() if j in rig]
    return {
        "markers": markers,
        "near": {item.name: item.near_b for item in fig.segments},
        "s": fig.s,
        "s_min": fig.get("s_min_value", 0.0),
        "status": fig.status,
        "rig": fig.rig.name if fig.rig is not None else None,
        "bones": len(fig.rig.pose.bones) if fig.rig is not None else 0,
        "pose": [list(b.rotation_quaternion) for b in fig.rig.pose.bones] if fig.rig is not None else [],
        "rig_reprojection_px": max(reprojection) if reprojection else None,
        "segment_index": fig.segment_index,
        "height_px": fig.height_px,
        "show_joints": bpy.context.scene.photo_pose.show_joints,
        "s_from_height": harness.submodule("core.solve.reconstruct").scale_from_height(
            harness.submodule("bridge.figure").model_of(fig), fig.height_px),       # Taylor 3.3, no s_min check
        "view": view3d()[1].spaces.active.region_3d.view_perspective,
        "selected": sorted(o.name for o in bpy.context.selected_objects),
        "operator": last_operator(),
    }


seen = {"pointer": None}  # the newest operator in the history at the last record


def arrived(request) -> bool:
    if "operator" in request:  # the click ran this operator (a new entry in the history)
        op = last_operator()
        return op is not None and op["idname"] == request["operator"] and op["pointer"] != seen["pointer"]
    if "setting" in request:   # a toggle of the scene's settings took these values
        return all(getattr(bpy.context.scene.photo_pose, k) == v for k, v in request["setting"].items())
    if "differs" in request:   # the figure's property moved (the s drag, a row selected)
        return any(getattr(figure(), key) != value for key, value in request["differs"].items())
    return True


def record(request):
    """Wait (up to 60 s) for what the step should have done, then keep the scene's state under
    the step's name (``waited`` says whether it arrived)."""
    deadline = time.time() + 60
    while not arrived(request) and time.time() < deadline:
        yield 0.1
    waited = arrived(request)
    yield 0.3                                   # let the viewport and the sidebar redraw
    bpy.ops.wm.redraw_timer(type="DRAW_WIN_SWAP", iterations=1)
    now = dict(state(), waited=waited, **{k: v for k, v in request.items() if k in ("drag_px", "attempt", "inset_px", "outside_px")})
    seen["pointer"] = now["operator"]["pointer"] if now["operator"] else None
    out["steps"][request["step"]] = now
    return {"step": request["step"], "waited": waited, "operator": now["operator"], "s": now["s"],
            "segment_index": now["segment_index"], "selected": now["selected"], "rig": now["rig"]}


# ----------------------------------------------------------------------------- the request loop

def handle(request):
    cmd = request["cmd"]
    if cmd == "locate":
        window, area, ui = sidebar()
        answer = yield from gui_locate.locate(window, area, ui, request["want"], request.get("row"))
        out.setdefault("located", {})[request["want"]] = answer
        return answer
    if cmd == "markers":      # the joints marked so far (while place_joints runs)
        photo_io = harness.submodule("bridge.photo")
        return {"markers": sorted(photo_io.markers(figure().photo))}
    if cmd == "rig_point":    # where the rig's spine is in the 3D view now (to click it)
        window, area, region = view3d()
        rig = figure().rig
        bone = rig.pose.bones["spine"]
        point = rig.matrix_world @ ((bone.head + bone.tail) / 2)
        x, y = view3d_utils.location_3d_to_region_2d(region, area.spaces.active.region_3d, point)
        return {"x": region.x + x, "y": window.height - 1 - (region.y + y)}
    if cmd == "record":
        return (yield from record(request))
    if cmd == "view":         # the 3D view's state; with "perspective", first wait (60 s) until it is that
        _, area, _ = view3d()
        r3d = area.spaces.active.region_3d
        deadline = time.time() + 60
        while "perspective" in request and r3d.view_perspective != request["perspective"] \
                and time.time() < deadline:
            yield 0.05
        if "moved_from" in request:
            while [round(v, 6) for v in r3d.view_location] == request["moved_from"] and time.time() < deadline:
                yield 0.05
        return {"perspective": r3d.view_perspective, "location": [round(v, 6) for v in r3d.view_location],
                "smooth_view": bpy.context.preferences.view.smooth_view}
    if cmd == "inset":        # where the side-view inset is, window pixels (origin top left)
        window, area, region = view3d()
        x, y, w, h = harness.submodule("overlay").inset_rect(area, region)
        return {"x": round(region.x + x), "y": round(window.height - (region.y + y + h)), "w": round(w),
                "h": round(h)}
    if cmd == "photo_point":   # where a photo pixel is in the 3D view now (to click it)
        window, area, region = view3d()
        photo_io = harness.submodule("bridge.photo")
        photo = figure().photo
        world = photo.matrix_world @ photo_io.pixel_to_local(photo, request["u"], request["v"])
        x, y = view3d_utils.location_3d_to_region_2d(region, area.spaces.active.region_3d, world)
        return {"x": region.x + x, "y": window.height - 1 - (region.y + y)}
    if cmd == "marker_point":  # where a joint's marker is in the 3D view now (to click it)
        window, area, region = view3d()
        photo_io = harness.submodule("bridge.photo")
        marker = photo_io.markers(figure().photo)[request["joint"]]
        x, y = view3d_utils.location_3d_to_region_2d(region, area.spaces.active.region_3d,
                                                     marker.matrix_world.translation)
        return {"x": region.x + x, "y": window.height - 1 - (region.y + y), "name": marker.name}
    if cmd == "only_rig_selectable":   # a click meant for the rig (or "name") cannot select anything else
        rig = bpy.data.objects[request["name"]] if "name" in request else figure().rig
        if request.get("on", True):
            held = {o.name: o.hide_select for o in bpy.context.scene.objects if o != rig}
            out.setdefault("unselectable", held)
            for name in held:
                bpy.data.objects[name].hide_select = True
        else:
            for name, value in out.pop("unselectable", {}).items():
                bpy.data.objects[name].hide_select = value
        yield 0.1
        return {"selectable": sorted(o.name for o in bpy.context.scene.objects if not o.hide_select)}
    raise ValueError(f"unknown request {request!r}")


serve = gui_ipc.server(work, out, handle)
bpy.app.timers.register(setup, first_interval=2.0)
