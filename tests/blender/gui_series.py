"""The photo-series workflow in a real Blender window (under Xvfb), driven from outside by
``gui_series_drive.py`` with real clicks and keys (xdotool).
``blender --python gui_series.py -- ZIP WORK WALK LONG``

WALK is ``samples/walk`` (48 photos, their OpenPose files); LONG a folder of a few thousand
OpenPose files that the test wrote (the walk's 48 files repeated with new frame numbers).

Blender side:
* set up by script (a file browser cannot be clicked reliably): the walk's 48 photos added as a
  photo series (``add_photo`` with ``directory`` and ``files``), its keypoint folder imported
  (``import_keypoints(format="openpose")``), the camera view, the sidebar open on the Photo Pose
  tab (so its panel really draws: a failing ``draw()`` prints a traceback, which the test
  refuses); then ``ready.json``;
* serve the driver's requests, one file each (``request-N.json`` -> ``response-N.json``):
  - ``locate``: where a sidebar button is (``gui_locate.py``: Blender's own hit test);
  - ``record``: Blender's state after a step, optionally waiting for what the step should do
    (an ``operator`` new in the history, a ``frame``, a property that ``differs``, a ``modal``
    operator running or ``idle``, a ``file`` written, the file browser ``closed``), kept in the
    report under the step's name;
  - ``long``: a second scene, "Long series", with one photo and the LONG keypoints (the series
    long enough for the modal bake to run for seconds), shown in the window; ``walk`` shows the
    walk's scene again;
  - ``viewport``: the 3D view's middle (where keys go to the viewport);
  - ``file_browser``: the file browser the BVH button opened (once open): its window, file
    name and folder; ``browser_buttons``: its file name field and Export button (Blender's hit
    test along its bottom bar);
  - ``reports``: the reports of the Info editor's log (what the status bar showed);
  - ``quit``: print ``RESULT {json}`` and quit.
Everything asserted is read from Blender's own state (objects, actions, F-Curves through the
object's slot on 4.4+, ``window.modal_operators``, the operator history), not the extension's.
"""

from __future__ import annotations

import glob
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

zip_path, work, walk, long_dir = harness.args()[:4]
import bpy  # noqa: E402

out: dict = {"blender": bpy.app.version_string, "install": harness.install(zip_path, os.path.join(work, "user")),
             "steps": {}, "scenes": {}}
BAKE = "photo_pose.bake_series"


def idname(op) -> str:
    """``PHOTOPOSE_OT_bake_series`` (how the history and modal lists name it) -> ``photo_pose.bake_series``."""
    module, sep, name = op.bl_idname.partition("_OT_")
    return f"{module.lower()}.{name}" if sep else op.bl_idname


def window():
    return bpy.context.window_manager.windows[0]


def view3d():
    win = window()
    area = max((a for a in win.screen.areas if a.type == "VIEW_3D"), key=lambda a: a.width * a.height)
    return win, area, next(r for r in area.regions if r.type == "WINDOW")


def sidebar():
    win, area, _ = view3d()
    return win, area, next(r for r in area.regions if r.type == "UI")


def scene():
    return window().scene


def figure(sc=None):
    settings = (sc or scene()).photo_pose
    return settings.figures[settings.figure_index]


def write_json(name: str, data) -> None:
    gui_ipc.write_json(work, name, data)


def show(win, area, region) -> None:
    """The camera view of the scene's photo, the sidebar on the Photo Pose tab."""
    space = area.spaces.active
    space.region_3d.view_perspective = "CAMERA"
    space.show_region_ui = True
    with bpy.context.temp_override(window=win, area=area, region=region):
        bpy.ops.view3d.view_center_camera()
    bpy.ops.wm.redraw_timer(type="DRAW_WIN_SWAP", iterations=1)
    ui = next(r for r in area.regions if r.type == "UI")
    try:  # the tab list exists once the sidebar has drawn
        ui.active_panel_category = "Photo Pose"
        out["tab"] = ui.active_panel_category
    except (AttributeError, TypeError) as exc:  # read-only before Blender 4.2
        out["tab"] = f"not selectable: {exc}"
    ui.tag_redraw()


def run(op, **kwargs) -> list:
    try:
        return sorted(op(**kwargs))
    except RuntimeError as exc:  # an ERROR report
        return ["ERROR", str(exc)]


def setup():
    try:
        cube = bpy.data.objects.get("Cube")  # the startup cube would stand in front of the photo
        if cube is not None:
            bpy.data.objects.remove(cube)
        win, area, region = view3d()
        pngs = sorted(os.path.basename(p) for p in glob.glob(os.path.join(walk, "walk_*.png")))
        with bpy.context.temp_override(window=win, area=area, region=region):
            out["add_photo"] = run(bpy.ops.photo_pose.add_photo, filepath=os.path.join(walk, pngs[0]),
                                   directory=walk, files=[{"name": n} for n in pngs])
            out["import"] = run(bpy.ops.photo_pose.import_keypoints, directory=walk, format="openpose")
        out["scenes"]["walk"] = scene().name
        show(win, area, region)
        out["setup"] = state()
        write_json("ready.json", {"window": [win.width, win.height]})
        bpy.app.timers.register(serve, first_interval=0.2)
    except Exception:  # noqa: BLE001 - reported to the test
        out["error"] = traceback.format_exc()
        print("RESULT " + json.dumps(out), flush=True)
        bpy.ops.wm.quit_blender()


# ----------------------------------------------------------------------------- Blender's state

def last_operator() -> dict | None:
    """The newest operator in Blender's own history (what a click really ran)."""
    ops = bpy.context.window_manager.operators
    if not len(ops):
        return None
    op = ops[-1]
    props = {key: getattr(op.properties, key) for key in op.properties.bl_rna.properties.keys() if key != "rna_type"}
    return {"idname": idname(op), "pointer": op.as_pointer(),
            "properties": {k: v for k, v in props.items() if isinstance(v, (str, int, float, bool))}}


def modal() -> list[str]:
    """The modal operators running in the window now."""
    return sorted(idname(op) for op in window().modal_operators)


def fcurves(ob) -> list:
    """An object's F-Curves from Blender's own data: through the object's slot on 4.4+ (slotted
    actions; ``Action.fcurves`` is gone in 5.0), ``action.fcurves`` on 4.3."""
    anim = ob.animation_data
    action = anim.action if anim is not None else None
    if action is None:
        return []
    if hasattr(bpy.types, "ActionSlot"):
        slot = anim.action_slot
        if slot is None:
            return []
        curves = []
        for layer in action.layers:
            for strip in layer.strips:
                bag = strip.channelbag(slot)
                if bag is not None:
                    curves += list(bag.fcurves)
        return curves
    return list(action.fcurves)


def keys() -> dict:
    """Every key of every object in the file: ``{object: {curve: [[frame, value], ...]}}``."""
    return {ob.name: {f"{fc.data_path}[{fc.array_index}]": [list(k.co) for k in fc.keyframe_points]
                      for fc in fcurves(ob)}
            for ob in bpy.data.objects if ob.animation_data is not None}


def markers(photo) -> dict:
    """The photo's markers (children tagged with a joint): local position, hidden or not."""
    found = {}
    for child in photo.children:
        joint = child.get("photo_pose_joint")
        if joint is not None:
            found[str(joint)] = {"location": list(child.location)[:2], "hidden": child.hide_viewport}
    return found


def state() -> dict:
    sc = scene()
    settings = sc.photo_pose
    fig = figure(sc)
    photo, rig = fig.photo, fig.rig
    curves = fcurves(rig) if rig is not None else []
    image = photo.data if photo is not None else None
    return {
        "scene": sc.name,
        "frame": sc.frame_current,
        "frame_range": [sc.frame_start, sc.frame_end],
        "figures": len(settings.figures),
        "figure_index": settings.figure_index,
        "photos": len(fig.photos),
        "series_frames": len(fig["series_frames"]) if "series_frames" in fig.keys() else 0,
        "solved": "series_solved" in fig.keys(),
        "image": os.path.basename(bpy.path.abspath(image.filepath)) if image is not None else None,
        "image_size": list(image.size) if image is not None else None,
        "markers": markers(photo) if photo is not None else {},
        "rig": rig.name if rig is not None else None,
        "rig_type": rig.type if rig is not None else None,
        "rig_in_scene": rig is not None and rig.name in sc.objects,
        "slotted": hasattr(bpy.types, "ActionSlot"),
        "curves": len(curves),
        "keys_per_curve": sorted({len(fc.keyframe_points) for fc in curves}),
        "key_frames": sorted({round(k.co[0], 3) for fc in curves for k in fc.keyframe_points}),
        "flags": [[f.frame, f.kind, f.detail] for f in fig.flags],
        "flag_index": fig.flag_index,
        "objects": sorted(o.name for o in bpy.data.objects),
        "active": sc.view_layers[0].objects.active.name if sc.view_layers[0].objects.active else None,
        "selected": sorted(o.name for o in sc.objects if o.select_get(view_layer=sc.view_layers[0])),
        "actions": sorted(a.name for a in bpy.data.actions),
        "modal": modal(),
        "file_browser": bool(file_browsers()),
        "windows": len(bpy.context.window_manager.windows),
        "operator": last_operator(),
    }


seen = {"pointer": None}  # the newest operator in the history at the last record


def arrived(request) -> bool:
    if "operator" in request:  # the click ran this operator (a new entry in the history)
        op = last_operator()
        if op is None or op["idname"] != request["operator"] or op["pointer"] == seen["pointer"]:
            return False
    if "frame" in request and scene().frame_current != request["frame"]:
        return False
    if "differs" in request and all(state()[k] == v for k, v in request["differs"].items()):
        return False
    if "modal" in request and request["modal"] not in modal():
        return False
    if "idle" in request and request["idle"] in modal():
        return False
    if "file" in request and not os.path.isfile(request["file"]):
        return False
    if request.get("closed") and file_browsers():
        return False
    return True


def record(request):
    """Wait (up to ``wait`` s, 60 by default) for what the step should have done, then keep
    Blender's state under the step's name (``waited`` says whether it arrived)."""
    deadline = time.time() + request.get("wait", 60)
    while not arrived(request) and time.time() < deadline:
        yield 0.05
    waited = arrived(request)
    if request.get("settle", True):
        yield 0.3                                   # let the viewport and the sidebar redraw
        bpy.ops.wm.redraw_timer(type="DRAW_WIN_SWAP", iterations=1)
    now = dict(state(), waited=waited)
    if request.get("all_keys"):
        now["all_keys"] = keys()
    if now["operator"]:
        seen["pointer"] = now["operator"]["pointer"]
    out["steps"][request["step"]] = now
    return {k: now[k] for k in ("waited", "frame", "modal", "operator", "flag_index", "figures")} | \
        {"step": request["step"]}


def long_series():
    """A second scene with one photo and the LONG keypoints, shown in the window."""
    long_scene = bpy.data.scenes.new("Long series")
    out["scenes"]["long"] = long_scene.name
    win, area, region = view3d()
    win.scene = long_scene
    yield 0.2
    first = sorted(glob.glob(os.path.join(walk, "walk_*.png")))[0]
    with bpy.context.temp_override(window=win, area=area, region=region):
        out["long_add_photo"] = run(bpy.ops.photo_pose.add_photo, filepath=first)
        started = time.perf_counter()
        out["long_import"] = run(bpy.ops.photo_pose.import_keypoints, directory=long_dir, format="openpose")
        out["long_import_s"] = time.perf_counter() - started
    show(win, area, region)
    hold_next_bake()
    yield 0.3
    return {"frames": len(figure()["series_frames"]) if "series_frames" in figure().keys() else 0,
            "import": out["long_import"]}


def hold_next_bake() -> None:
    """Make the next Solve & Bake wait after its first step until it is cancelled, however fast
    this machine solves: the operator runs the real solve's generator (``bridge.bake.solve_steps``),
    here wrapped so that after the first real step it reports that step again on every tick.  The
    modal operator, its status text, its progress bar and Esc are the product's own; closing the
    wrapper (Esc) closes the real generator.  One bake is held; the wrapper then removes itself."""
    bake = harness.submodule("bridge.bake")
    real = bake.solve_steps

    def held(settings):
        inner = real(settings)
        try:
            step = next(inner)
            out["held_at"] = list(step)
            while True:
                yield step
        finally:
            inner.close()
            out["held_closed"] = True
            bake.solve_steps = real

    bake.solve_steps = held


def file_browsers() -> list:
    return [(win, area) for win in bpy.context.window_manager.windows for area in win.screen.areas
            if area.type == "FILE_BROWSER"]


def browser() -> dict:
    """The open file browser (its window, file name and folder), if any."""
    found = file_browsers()
    answer = {"open": bool(found), "windows": len(bpy.context.window_manager.windows), "modal": modal()}
    if found:
        win, area = found[0]
        params = area.spaces.active.params
        answer.update(own_window=win != window(), size=[win.width, win.height], filename=params.filename,
                      directory=bpy.path.abspath(params.directory.decode() if isinstance(params.directory, bytes)
                                                 else params.directory))
    return answer


def browser_buttons():
    """Blender's hit test along the middle of the file browser's bottom bar (the EXECUTE region):
    the Export button (``file.execute``) and the file name field.  4.3 names the field
    (``...params.filename``); 5.2's copy operators name no text field there, so there it is the
    stretch left of the first operator button of the row (``file.filenum``, Cancel, Export).
    Points in the browser window's pixels, origin top left."""
    win, area = file_browsers()[0]
    region = next(r for r in area.regions if r.type == "EXECUTE")
    y = region.y + region.height // 2
    line = yield from gui_locate.sweep(win, area, region,
                                       [(x, y) for x in range(region.x + 1, region.x + region.width - 1, 2)])
    along = gui_locate.runs(line, 0)
    top_down = win.height - 1 - y
    answer = {"seen": [found for found, _, _ in along], "window": [win.width, win.height]}
    execute = next(((a + b) // 2 for found, a, b in along if found.startswith("bpy.ops.file.execute(")), None)
    if execute is not None:
        answer["execute"] = [execute, top_down]
    named = next(((a + b) // 2 for found, a, b in along if found.endswith(".params.filename")), None)
    first_op = next((a for found, a, b in along if found.startswith("bpy.ops.")), None)
    if named is not None:
        answer["field"], answer["field_named"] = [named, top_down], True
    elif first_op is not None:
        answer["field"], answer["field_named"] = [(region.x + first_op) // 2, top_down], False
    out["browser_buttons"] = answer
    return answer


def reports(step: str):
    """Every report in the Info editor's log, as text: the timeline shows the Info editor for a
    moment (``info.report_copy`` needs one), then the timeline again."""
    win = window()
    area = next(a for a in win.screen.areas if a.type == "DOPESHEET_EDITOR")
    before = area.ui_type
    area.ui_type = "INFO"
    yield 0.3
    wm = bpy.context.window_manager
    wm.clipboard = ""
    region = next(r for r in area.regions if r.type == "WINDOW")
    with bpy.context.temp_override(window=win, area=area, region=region):
        bpy.ops.info.select_all(action="SELECT")
        bpy.ops.info.report_copy()
    text = wm.clipboard
    area.ui_type = before
    yield 0.2
    # (less the hit test's own copy operators, hundreds of them)
    out.setdefault("reports", {})[step] = [line for line in text.splitlines()
                                           if not line.startswith("bpy.ops.ui.copy_")]
    return {"reports": out["reports"][step], "restored": area.ui_type}


# ----------------------------------------------------------------------------- the request loop

def handle(request):
    cmd = request["cmd"]
    if cmd == "locate":
        win, area, ui = sidebar()
        answer = yield from gui_locate.locate(win, area, ui, request["want"], request.get("row"))
        out.setdefault("located", {})[request["want"]] = answer
        return answer
    if cmd == "record":
        return (yield from record(request))
    if cmd == "modal":        # what runs now (the driver polls it while the bake runs)
        return {"modal": modal(), "frame": scene().frame_current}
    if cmd == "viewport":
        win, _, region = view3d()
        return {"x": region.x + region.width // 2, "y": win.height - 1 - (region.y + region.height // 2)}
    if cmd == "long":
        return (yield from long_series())
    if cmd == "walk":         # the walk's scene in the window again
        win, area, region = view3d()
        win.scene = bpy.data.scenes[out["scenes"]["walk"]]
        yield 0.2
        show(win, area, region)
        yield 0.3
        return {"scene": scene().name}
    if cmd == "file_browser":  # the export button's file browser, once it has opened
        deadline = time.time() + request.get("wait", 30)
        while not file_browsers() and time.time() < deadline:
            yield 0.1
        yield 0.3
        found = browser()
        out.setdefault("file_browser", []).append(found)
        return found
    if cmd == "browser_buttons":  # the file browser's bottom row: its file name field, Export
        return (yield from browser_buttons())
    if cmd == "reports":      # the reports a user sees in the Info editor (and the status bar)
        return (yield from reports(request["step"]))
    raise ValueError(f"unknown request {request!r}")


serve = gui_ipc.server(work, out, handle)
bpy.app.timers.register(setup, first_interval=2.0)
