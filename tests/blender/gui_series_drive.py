"""Outside Blender, on the same X display: drive the photo-series workflow with xdotool as a user
would, and take a screenshot (xwd + ImageMagick; Blender's own screenshot is black under Xvfb)
after each step.  ``python3 gui_series_drive.py WORK`` (the root's system Python; needs xdotool).
Blender's side is ``gui_series.py``, which set the walk up (48 photos, OpenPose folder).

1. screenshot of the set-up series;
2. click *Solve & Bake Series*; wait until Blender has it in its operator history (finished);
   find the flags list in the sidebar (scrolling a page at a time);
3. a second scene with a long series (thousands of frames): click *Solve & Bake Series*, wait
   until Blender runs it as a modal operator, screenshot (the status text), press Esc;
4. back in the walk's scene: Right Arrow three times, Shift+Right, Left Arrow over the 3D view
   (scrubbing);
5. *Go to Flagged Frame* (the first flag), then a click on the last row of the flags list and
   *Go to Flagged Frame* again;
6. click the *BVH* button: in Blender's file browser, click the file name field, type a name,
   Enter (and click *Export Animation* if Enter only confirmed the name).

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
BAKE = "photo_pose.bake_series"


drive = Driver(work, seconds=180, stamp=True)
wait_for, ask, xdo, screenshot, at, find = (drive.wait_for, drive.ask, drive.xdo, drive.screenshot,
                                            drive.at, drive.find)

wait_for(os.path.join(work, "ready.json"), 180)
time.sleep(0.5)
height = json.load(open(os.path.join(work, "ready.json")))["window"][1]
window_id, left, top = drive.blender_window()


def click_at(x, y):
    xdo("mousemove", *at(x, y))
    xdo("click", "1")


# 1. The series as set up (48 photos, their keypoints; frame 1).
ask({"cmd": "record", "step": "setup"})
screenshot("series-1-setup.png")

# 2. Solve & Bake Series with a click; Blender has it in its history once it has finished.
button = find("bpy.ops.photo_pose.bake_series(")
click_at(button["x"], button["y"])
ask({"cmd": "record", "step": "baked", "operator": BAKE, "wait": 120})
flags = find(".figures[0].flag_index")             # the flags list is drawn (scrolled into view)
ask({"cmd": "record", "step": "flags_drawn"})
screenshot("series-2-baked.png")

# 3. Cancelling: a long series in a second scene; click, wait until it runs, screenshot, Esc.
ask({"cmd": "long"})
ask({"cmd": "record", "step": "long_before", "all_keys": True})
button = find("bpy.ops.photo_pose.bake_series(")
click_at(button["x"], button["y"])
# (the Blender side holds this bake after its first step until Esc: gui_series.hold_next_bake)
ask({"cmd": "record", "step": "running", "modal": BAKE, "wait": 60})   # running; its status drawn
screenshot("series-3-progress.png")
xdo("key", "Escape")
ask({"cmd": "record", "step": "cancelled", "idle": BAKE, "wait": 60, "all_keys": True})
screenshot("series-4-cancelled.png")
ask({"cmd": "reports", "step": "cancelled"})       # what the status bar said, from the Info log

# 4. Scrubbing the walk over the 3D view: Right Arrow three times (a frame on each), Shift+Right
#    (the last frame), Left Arrow (one back).
ask({"cmd": "walk"})
middle = ask({"cmd": "viewport"})
xdo("mousemove", *at(middle["x"], middle["y"]))
start = ask({"cmd": "record", "step": "scrub_start"})["frame"]
for k in range(1, 4):
    xdo("key", "Right")
    ask({"cmd": "record", "step": "right_%d" % k, "frame": start + k, "wait": 30})
xdo("key", "shift+Right")
end = ask({"cmd": "record", "step": "end", "differs": {"frame": start + 3}, "wait": 30})["frame"]
xdo("key", "Left")
ask({"cmd": "record", "step": "left", "frame": end - 1, "wait": 30})
screenshot("series-5-scrub.png")
# Back to the first frame, then 20 frames on (each key press moves one frame, in order): frame 21,
# where the walk's left elbow was not detected, so its marker must hide.
xdo("key", "shift+Left")
ask({"cmd": "record", "step": "home", "frame": 1, "wait": 30})
xdo("key", "--repeat", "20", "--delay", "60", "Right")
ask({"cmd": "record", "step": "hidden", "frame": 21, "wait": 30})

# 5. Go to Flagged Frame with the first flag selected; then a click on the last flag shown (near
#    the bottom of the list's rows) and Go to Flagged Frame again.
find(".figures[0].flag_index")
button = find("bpy.ops.photo_pose.jump_to_flag(")
click_at(button["x"], button["y"])
ask({"cmd": "record", "step": "jumped_first", "operator": "photo_pose.jump_to_flag"})
flags = find(".figures[0].flag_index")
before = ask({"cmd": "record", "step": "before_flag"})["flag_index"]
low = min(flags["span"])                           # Blender's y (bottom up) of the lowest row probed
# a click just inside the lowest row; if the selection did not move (the click fell on the row's
# edge), again a little higher, up to three tries, each logged
for lift in (6, 12, 18):
    click_at(flags["x"], height - 1 - (low + lift))
    picked = ask({"cmd": "record", "step": "flag_selected", "differs": {"flag_index": before}, "wait": 10})
    if picked["waited"]:
        break
    print("flag row click %d px above the list's bottom did not select a row; again" % lift, flush=True)
button = find("bpy.ops.photo_pose.jump_to_flag(")
click_at(button["x"], button["y"])
ask({"cmd": "record", "step": "jumped", "operator": "photo_pose.jump_to_flag"})
screenshot("series-6-flagged.png")

# 6. The BVH button: Blender's file browser; a click on its file name field, the name typed,
#    Enter; the export runs (or a click on its Export button runs it).
button = find("bpy.ops.photo_pose.export_animation(kind='BVH'", row="bpy.ops.photo_pose.export_animation(")
click_at(button["x"], button["y"])
opened = ask({"cmd": "file_browser"})
if not opened["open"]:
    sys.exit("the BVH button opened no file browser")
origin, browser_id = (left, top), window_id
if opened["own_window"]:                           # a window of its own: where X put it
    for other in subprocess.run(["xdotool", "search", "--onlyvisible", "--class", "blender"],
                                capture_output=True, text=True).stdout.split():
        if other == window_id:
            continue
        shape = dict(line.split("=") for line in subprocess.run(
            ["xdotool", "getwindowgeometry", "--shell", other], capture_output=True, text=True).stdout.split()
            if "=" in line)
        if [int(shape["WIDTH"]), int(shape["HEIGHT"])] == opened["size"]:
            origin, browser_id = (int(shape["X"]), int(shape["Y"])), other
# The pointer into the new window, with the keyboard focus (no window manager gives it): Blender
# makes the window under the pointer its active one, where buttons light up and take keys.
xdo("windowfocus", "--sync", browser_id)
xdo("mousemove", origin[0] + opened["size"][0] // 2, origin[1] + opened["size"][1] // 2)
time.sleep(0.3)
row = ask({"cmd": "browser_buttons"})
if "field" not in row or "execute" not in row:
    sys.exit("no file name field or Export button in the file browser; seen: %r" % row["seen"])
xdo("mousemove", origin[0] + row["field"][0], origin[1] + row["field"][1])
xdo("click", "1")
time.sleep(0.3)
xdo("key", "ctrl+a")
xdo("type", "--delay", "30", "series-ui.bvh")
time.sleep(0.3)
screenshot("series-7-bvh-browser.png")
xdo("key", "Return")
bvh = os.path.join(opened["directory"], "series-ui.bvh")
# (a file browser runs its operator without adding it to the history: wait for the file instead)
done = ask({"cmd": "record", "step": "export", "file": bvh, "closed": True, "wait": 3})
if not done["waited"]:                             # Enter only confirmed the name: click Export
    named = ask({"cmd": "file_browser"})
    if named["filename"] != "series-ui.bvh":
        sys.exit("typing into the file name field did not set it: %r" % named)
    xdo("mousemove", origin[0] + row["execute"][0], origin[1] + row["execute"][1])
    xdo("click", "1")
    ask({"cmd": "record", "step": "export", "file": bvh, "closed": True, "wait": 60})
ask({"cmd": "reports", "step": "end"})
ask({"cmd": "quit"})
print("driver done", flush=True)
