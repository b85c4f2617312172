"""Outside Blender, on the same X display: drive the real UI with xdotool as a user would, and
take a screenshot (xwd + ImageMagick; Blender's own screenshot is black under Xvfb) after each
step.  ``python3 gui_drive.py WORK`` (the root's system Python; needs xdotool).

1. click each joint's pixel (``targets.json`` from ``gui_clicks.py``), right-click the one to
   skip, Enter;
2. scroll the sidebar (Page Down over it) until *Create Rig* shows;
3. click *Auto Near Ends*, then *Create Rig*;
4. look from the side (Numpad 3), click the rig to select it, frame it (Numpad .);
5. click a row of the segment list, then that row's flip arrow;
6. drag the scale slider (``s / s_min``) 20 px to the right with the mouse (press, move, release);
7. back in the camera view (Numpad 0), press F over the 3D view: the selected segment flips back
   and the side-view inset in the view's corner redraws (its pixels compared before and after);
8. click the left hand's marker, G, move the mouse, click: the rig follows the marker live;
9. the height ruler: click its button, then two points of the photo (head, feet): s from that height;
10. the Joint Overlay toggle clicked off: the rings and names around a marker are no longer drawn.

Where a button is comes from Blender (``locate``, see ``gui_locate.py``); after each step
Blender records its own state (``record``), which the test asserts on.  Any failure exits
non-zero with the reason; the shell wrapper reports it as "driver failed".
"""

import json
import os
import subprocess
import sys
import time

from gui_ipc import Driver  # the script's own folder is on sys.path

work = sys.argv[1]
drive = Driver(work, seconds=120)
wait_for, ask, xdo, screenshot, at, find = (drive.wait_for, drive.ask, drive.xdo, drive.screenshot,
                                            drive.at, drive.find)

wait_for(os.path.join(work, "targets.json"), 120)
time.sleep(0.5)
doc = json.load(open(os.path.join(work, "targets.json")))
drive.blender_window()


# 1. Place the joints: a click on each one's pixel, a right click to skip one, Enter.  After each
#    click, wait until Blender has marked that joint before moving on: Blender takes a click's
#    position from the pointer when it handles the press, so a press that waits behind a slow
#    redraw while the pointer already moves on would land at the next joint (seen under load).
for k, target in enumerate(doc["targets"]):
    xdo("mousemove", *at(target["x"], target["y"]))
    xdo("click", "3" if target["skip"] else "1")
    deadline = time.time() + 60
    while not target["skip"] and target["joint"] not in ask({"cmd": "markers"})["markers"]:
        if time.time() > deadline:
            sys.exit("the click on %s made no marker" % target["joint"])
        time.sleep(0.1)
    if k == 5:
        screenshot("1-placing-joints.png")
xdo("key", "Return")
ask({"cmd": "record", "step": "placed", "operator": "photo_pose.place_joints"})
screenshot("2-joints-placed.png")


def select_by_click(step, point, name, what):
    """Click ``point()`` in the 3D view until Blender selected object ``name`` (None: the rig), up
    to three times, each attempt logged; only that object is selectable meanwhile (the photo
    fills the view behind it)."""
    ask(dict({"cmd": "only_rig_selectable"}, **({"name": name} if name else {})))
    for attempt in range(1, 4):
        spot = point()
        xdo("mousemove", *at(spot["x"], spot["y"]))
        xdo("click", "1")
        picked = ask({"cmd": "record", "step": step, "operator": "view3d.select", "attempt": attempt})
        if picked["waited"] and (name or picked["rig"]) in picked["selected"]:
            break
        print("%s attempt %d selected %r; again" % (step, attempt, picked["selected"]), flush=True)
    else:
        sys.exit("three clicks on %s did not select it" % what)
    ask({"cmd": "only_rig_selectable", "on": False})


def click(want, step, shot, row=None, **wait):
    button = find(want, row)
    xdo("mousemove", *at(button["x"], button["y"]))
    xdo("click", "1")
    ask(dict({"cmd": "record", "step": step}, **wait))
    screenshot(shot)
    return button


# 2./3. The sidebar's own buttons: Auto Near Ends, Create Rig.
find("bpy.ops.photo_pose.create_rig(")               # scrolls until the whole workflow shows
click("bpy.ops.photo_pose.auto_near_ends(", "auto_near", "3-auto-near-ends.png", operator="photo_pose.auto_near_ends")
click("bpy.ops.photo_pose.create_rig(", "rig", "4-create-rig.png", operator="photo_pose.create_rig")

# 4. Look from the side, where near and far differ: Numpad 3 over the 3D view, a click on the
#    rig to select it, Numpad . to frame it.
#    Each waits for the state it needs (smooth view is off: views change at once), and only the
#    rig is selectable while it is clicked (the photo fills the view behind it); a click that did
#    not select the rig is tried again, up to three times, each attempt logged.
first = doc["targets"][0]
xdo("mousemove", *at(first["x"], first["y"]))
xdo("key", "KP_3")
side = ask({"cmd": "view", "perspective": "ORTHO"})
if side["perspective"] != "ORTHO":
    sys.exit("Numpad 3 did not turn the view to the side: %r" % side)
select_by_click("select_rig", lambda: ask({"cmd": "rig_point"}), None, "the rig")
xdo("key", "KP_Decimal")
ask({"cmd": "view", "moved_from": side["location"]})      # framed on the rig
ask({"cmd": "record", "step": "side"})
screenshot("5-side-view.png")

# 5. Select a segment in the list (a click on its row), then click the flip arrow in that row.
#    The flip ghost (orange) then shows where the segment was before.
before = ask({"cmd": "record", "step": "before_select"})
click(".figures[0].segment_index", "select", "6-select-segment.png",
      differs={"segment_index": before["segment_index"]})
click("bpy.ops.photo_pose.flip_near_end(", "flip", "7-flip-near-end.png", row="segment_index",
      operator="photo_pose.flip_near_end")

# 6. Drag the scale slider (s / s_min) 20 px: press, move right in small relative steps, release.
#    Relative moves, as a mouse makes them: while a number field is dragged Blender hides the
#    pointer and warps it back into the middle of the window (continuous grab, on by default), so
#    absolute moves would be counted again after every warp.  #14: a 20 px drag is a small change.
DRAG_PX = 20
field = find(".figures[0].s_factor")
s_before = ask({"cmd": "record", "step": "before_drag"})["s"]
xdo("mousemove", *at(field["x"], field["y"]))
xdo("mousedown", "1")
for _ in range(DRAG_PX // 4):
    subprocess.run(["xdotool", "mousemove_relative", "--", "4", "0"], check=True)
    time.sleep(0.03)
time.sleep(0.3)
xdo("mouseup", "1")
ask({"cmd": "record", "step": "drag", "differs": {"s": s_before}, "drag_px": DRAG_PX})
screenshot("8-drag-scale.png")

# 7. The camera view, where the user works (Numpad 0): a flip cannot show there but in the inset.
#    F over the 3D view flips the selected segment; the inset's pixels change, the rest of the
#    view's camera frame hardly (the rig's projection stays on the markers).
xdo("mousemove", *at(first["x"], first["y"]))
xdo("key", "KP_0")
ask({"cmd": "view", "perspective": "CAMERA"})
ask({"cmd": "record", "step": "camera_again"})
screenshot("9-side-view-inset.png")
box = ask({"cmd": "inset"})
xdo("key", "f")
ask({"cmd": "record", "step": "key_flip", "operator": "photo_pose.flip_near_end"})
screenshot("10-flip-key.png")


def changed(region: str) -> int:
    """Pixels of ``region`` (ImageMagick geometry) that differ between the two screenshots."""
    shots = [os.path.join(work, name) + "[%s]" % region for name in ("9-side-view-inset.png", "10-flip-key.png")]
    out = subprocess.run(["compare", "-metric", "AE", "-fuzz", "2%"] + shots + ["null:"], capture_output=True,
                         text=True)
    return int(float(out.stderr.split()[0]))


inset = "%dx%d+%d+%d" % (box["w"], box["h"], drive.left + box["x"], drive.top + box["y"])
beside = "%dx%d+%d+%d" % (box["w"], box["h"], drive.left + box["x"] + box["w"] + 20, drive.top + box["y"])
ask({"cmd": "record", "step": "inset", "inset_px": changed(inset), "outside_px": changed(beside)})

# 8. A marker moved with G (only that marker selectable while it is clicked, as the rig in 4.):
#    the rig is posed again live, onto the marker's new place.
spot = ask({"cmd": "marker_point", "joint": "left_hand"})
select_by_click("select_marker", lambda: spot, spot["name"], "the left hand's marker")
ask({"cmd": "record", "step": "before_move"})
xdo("key", "g")
for _ in range(6):
    subprocess.run(["xdotool", "mousemove_relative", "--", "4", "2"], check=True)
    time.sleep(0.05)
time.sleep(0.3)
xdo("click", "1")
ask({"cmd": "record", "step": "marker_moved", "operator": "transform.translate"})
screenshot("11-marker-moved.png")

# 9. Measure Height: the ruler button, a click on the photo at the head's pixel row, one at the feet's.
HEAD, FEET = (320.0, 60.0), (320.0, 560.0)
ask({"cmd": "record", "step": "before_ruler"})
click("bpy.ops.photo_pose.measure_height(", "ruler_started", "12-ruler.png", row="bpy.ops.photo_pose.scale_from_height(")
for u, v in (HEAD, FEET):
    spot = ask({"cmd": "photo_point", "u": u, "v": v})
    xdo("mousemove", *at(spot["x"], spot["y"]))
    xdo("click", "1")
ask({"cmd": "record", "step": "ruler", "operator": "photo_pose.measure_height"})

# 10. The joint overlay: its pixels around the left shoulder's marker (ring, name, lines), with
#     the overlay and after its toggle is clicked off.
spot = ask({"cmd": "marker_point", "joint": "left_shoulder"})
screenshot("13-overlay-on.png")
click(".show_joints", "overlay_off", "14-overlay-off.png", row=".show_names", setting={"show_joints": False})
around = "%dx%d+%d+%d" % (90, 40, drive.left + spot["x"] - 20, drive.top + spot["y"] - 20)
shots = [os.path.join(work, name) + "[%s]" % around for name in ("13-overlay-on.png", "14-overlay-off.png")]
out = subprocess.run(["compare", "-metric", "AE", "-fuzz", "2%"] + shots + ["null:"], capture_output=True, text=True)
ask({"cmd": "record", "step": "overlay", "inset_px": int(float(out.stderr.split()[0]))})
ask({"cmd": "quit"})
print("driver done", flush=True)
