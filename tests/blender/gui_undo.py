"""Runs in a real Blender with a window (under Xvfb): undo restores what an operator changed.

bpy as a module has no window, so ``ed.undo`` cannot run there.  Prints ``RESULT {json}``
and quits.  ``blender --python gui_undo.py -- EXTENSION.zip WORK_DIR SAMPLE.json``

Every operator is called the way a button or menu calls it: ``op('EXEC_DEFAULT', True, ...)``,
whose second argument is Blender's ``undo`` (a plain script call ``op()`` suppresses undo steps).
Blender then pushes an undo step only for an operator whose ``bl_options`` has ``UNDO``; the test
never pushes one itself, so an operator that lost its flag makes Ctrl+Z undo the step before.
The *s* field is changed the way the sidebar changes it: a property set through the UI pushes a
step; here ``ed.undo_push`` stands in for that (a property has no flag of its own to test).
"""

from __future__ import annotations

import json
import os
import sys
import traceback

sys.path[:0] = [os.path.dirname(os.path.abspath(__file__)),  # the scripts beside this one
                os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, os.pardir, "bench")]  # harness
import harness  # noqa: E402

zip_path, work, sample = harness.args()[:3]
import bpy  # noqa: E402

out: dict = {"blender": bpy.app.version_string, "install": harness.install(zip_path, os.path.join(work, "user"))}


def figure():
    return bpy.context.scene.photo_pose.figures[0]


def pose():
    return [tuple(round(c, 9) for c in b.rotation_quaternion) for b in figure().rig.pose.bones]


def call(op, **kwargs) -> list[str]:
    """Run ``op`` as the UI does: EXEC_DEFAULT with undo (Blender pushes the step if it has UNDO)."""
    return sorted(op("EXEC_DEFAULT", True, **kwargs))


def steps():
    try:
        doc = json.load(open(sample))
        path = harness.make_photo(os.path.join(work, "photo.png"), *doc["image_size"])
        out["setup"] = [call(bpy.ops.photo_pose.add_photo, filepath=path),
                        call(bpy.ops.photo_pose.import_keypoints, filepath=sample),
                        call(bpy.ops.photo_pose.create_rig)]
        near, rotations = [i.near_b for i in figure().segments], pose()
        out["flip"] = call(bpy.ops.photo_pose.flip_near_end, segment="left_forearm")
        out["flip_changed"] = [i.near_b for i in figure().segments] != near and pose() != rotations
        bpy.ops.ed.undo()                             # Ctrl+Z: the flip's own step, not the rig's
        out["undo_restored"] = ([i.near_b for i in figure().segments] == near and figure().rig is not None
                                and pose() == rotations)
        bpy.ops.ed.redo()                             # Shift+Ctrl+Z: the flip again
        out["redo_flipped"] = [i.near_b for i in figure().segments] != near and pose() != rotations
        bpy.ops.ed.undo()
        s = figure().s
        figure().s = 1.5 * s
        bpy.ops.ed.undo_push(message="s")             # what the sidebar does after a field edit
        bpy.ops.ed.undo()
        out["undo_s"] = abs(figure().s - s) < 1e-9 and pose() == rotations
        # Auto Near Ends after a flip puts the flip back; Ctrl+Z undoes the auto choice only
        call(bpy.ops.photo_pose.flip_near_end, segment="left_foreleg")
        flipped = [i.near_b for i in figure().segments]
        out["auto_near"] = call(bpy.ops.photo_pose.auto_near_ends)
        out["auto_changed"] = [i.near_b for i in figure().segments] != flipped
        bpy.ops.ed.undo()
        out["auto_undone"] = [i.near_b for i in figure().segments] == flipped
        bpy.ops.ed.undo()                             # and the flip before it
        out["auto_flip_undone"] = [i.near_b for i in figure().segments] == near
        # a bone map: auto-map, then a flip through the map; undo restores the pose, then the map
        out["auto_map"] = call(bpy.ops.photo_pose.auto_map)
        mapped = [(i.segment, i.bone) for i in figure().bone_map]
        # every part has a bone on the humanoid but the girdles (only reference directions)
        out["auto_mapped"] = bool(mapped) and all(bone for part, bone in mapped if not part.endswith("_girdle"))
        mapped_pose = pose()
        call(bpy.ops.photo_pose.flip_near_end, segment="left_forearm")
        out["mapped_flip_changed"] = pose() != mapped_pose
        bpy.ops.ed.undo()
        out["mapped_undo_restored"] = pose() == mapped_pose and [(i.segment, i.bone) for i in figure().bone_map] == mapped
        bpy.ops.ed.undo()
        out["map_undone"] = not any(i.bone for i in figure().bone_map) and figure().rig is not None
    except Exception:  # noqa: BLE001 - reported to the test
        out["error"] = traceback.format_exc()
    print("RESULT " + json.dumps(out), flush=True)
    bpy.ops.wm.quit_blender()


bpy.app.timers.register(steps, first_interval=1.0)
