"""The first hour in the sidebar (#14), as state in Blender: on the factory startup scene (the
default cube at the origin) Add Photo puts the photo where nothing stands between it and its
camera; the rig's name; the scale as a factor of s_min; names typed as the panel shows them;
ranked choices with a hidden joint; what a flip did; a model switch clearing what no longer
fits; the joint tool leaving Numpad keys to the viewport.  Prints one ``RESULT {json}`` line;
tests/blender_checks.py ``check_first_hour`` asserts.

``python e2e_first_hour.py EXTENSION.zip WORK_DIR SAMPLE.json``
"""

from __future__ import annotations

import json
import os
import sys

sys.path[:0] = [os.path.dirname(os.path.abspath(__file__)),  # the scripts beside this one
                os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, os.pardir, "bench")]  # harness
import harness  # noqa: E402

zip_path, work, sample = harness.args()[:3]
harness.isolate(os.path.join(work, "user"))

import bpy  # noqa: E402
from mathutils import Vector  # noqa: E402

bpy.ops.wm.read_factory_settings(use_empty=False)          # the default cube, camera and light
out: dict = {"blender": bpy.app.version_string, "install": harness.install(zip_path, os.path.join(work, "user"))}
out["factory_objects"] = sorted(o.name for o in bpy.data.objects)
single = harness.submodule("bridge.single")
figure_io = harness.submodule("bridge.figure")
photo_io = harness.submodule("bridge.photo")
place = harness.submodule("operators.place")
scene = bpy.context.scene
settings = scene.photo_pose
doc = json.load(open(sample))
photo_path = harness.make_photo(os.path.join(work, "photo.png"), *doc["image_size"])


def call(op, **kwargs) -> list[str]:
    try:
        return sorted(op("EXEC_DEFAULT", **kwargs))
    except RuntimeError as exc:
        return ["ERROR: " + str(exc).strip().splitlines()[-1]]


out["add_photo"] = call(bpy.ops.photo_pose.add_photo, filepath=photo_path)
fig = settings.figures[settings.figure_index]
out["import"] = call(bpy.ops.photo_pose.import_keypoints, filepath=sample)
out["auto"] = call(bpy.ops.photo_pose.auto_near_ends)
bpy.context.view_layer.update()


def first_hits(fig) -> list:
    """From the camera toward the photo's centre and corners: what the first ray hit is (None:
    nothing solid before the photo; image empties are not hit, so the photo itself is None)."""
    camera, photo = fig.camera, fig.photo
    origin = camera.matrix_world.translation
    found = []
    for x, y in ((0, 0), (-0.49, -0.49), (0.49, -0.49), (-0.49, 0.49), (0.49, 0.49)):
        target = photo.matrix_world @ Vector((x, y, 0.0))
        direction = (target - origin).normalized()
        hit, where, _, _, obj, _ = scene.ray_cast(bpy.context.evaluated_depsgraph_get(), origin, direction,
                                                  distance=(target - origin).length)
        found.append(obj.name if hit else None)
    return found


out["scene_camera_is_the_photos"] = scene.camera == fig.camera
out["rays_hit"] = first_hits(fig)
out["cube_in_the_way_at_origin"] = None
cube = bpy.data.objects.get("Cube")
if cube is not None:                      # the check itself can fail: with the photo at the origin
    saved = fig.photo.location.copy()
    fig.photo.location = (0.0, 0.0, 0.0)
    photo_io.fit_camera(scene, fig.photo, fig.camera)
    bpy.context.view_layer.update()
    out["cube_in_the_way_at_origin"] = first_hits(fig)
    fig.photo.location = saved
    photo_io.fit_camera(scene, fig.photo, fig.camera)
    single.repose(fig)
    bpy.context.view_layer.update()

out["rig"] = call(bpy.ops.photo_pose.create_rig)
out["rig_name"] = fig.rig.name if fig.rig else None

# the scale as a factor of s_min
low = figure_io.s_min(fig)
out["factor_at_min"] = round(fig.s_factor, 6)
fig.s_factor = 1.5
out["s_at_factor_1_5"] = [fig.s, 1.5 * low]
fig.s_factor = 0.2                        # below s_min: s_min
out["factor_after_0_2"] = round(fig.s_factor, 6)
fig.s_factor = 1.0

# what a flip did: the limiting segment lies in the photo plane at s = s_min
limiting = figure_io.limiting(fig)
k = fig.segments.find(limiting)
result = single.solve(fig)
out["flip_effect_limiting"] = single.flip_effect(result, k)
foreshortened = max(range(len(fig.segments)), key=lambda i: abs(result.joints[0, result.model.joint_index(
    result.model.tree[i].b), 2] - result.joints[0, result.model.joint_index(result.model.tree[i].a), 2]))
out["flip_effect_foreshortened"] = single.flip_effect(result, foreshortened)

# names typed as the panel shows them
item = fig.constraints.add()
item.kind, item.joints = "coplanar", "left shoulder, Right Shoulder, left_hip, right hip"
out["solve_scale_typed_names"] = call(bpy.ops.photo_pose.solve_scale)
fig.constraints.clear()
fig.minima.clear()

# ranked choices with a hidden joint (inferred, as Auto Near Ends infers it)
photo_io.remove_marker(fig.photo, "left_hand")
out["ranked_hidden"] = call(bpy.ops.photo_pose.ranked_near_ends, step=1)
out["auto_hidden"] = call(bpy.ops.photo_pose.auto_near_ends)

# a model switch clears what was made for the old model, and says so
override = fig.overrides.add()
override.kind, override.segment, override.number = "near", "left_forearm", 0
flag = fig.flags.add()
flag.frame, flag.kind = 1, "flip"
item = fig.constraints.add()
item.kind, item.joints = "coplanar", "left_shoulder, right_shoulder, left_hip, right_hip"
fig.model = "chain"
out["switch_status"] = fig.status
out["after_switch"] = {"overrides": len(fig.overrides), "flags": len(fig.flags), "constraints": len(fig.constraints),
                       "segments": [s.name for s in fig.segments][:2]}
fig.model = "chain"                       # the same model again: nothing to clear, nothing said
out["same_model_status"] = fig.status

# the joint tool: Numpad keys go to the viewport (Numpad 0: the camera view); the subject's left
placer = place.JointPlacer(bpy.context, fig.photo, ["left_shoulder", "nose"])
out["tool_numpad"] = [place.handle(placer, key, "PRESS", False, None) for key in ("NUMPAD_0", "NUMPAD_5", "HOME")]
out["tool_header_left"] = placer.header()
placer.index = 1
out["tool_header_nose"] = placer.header()
# file browsers start in the folder last used for their kind (kept in the extension's user folder)
folders = harness.submodule("bridge.folders")
out["last_folders"] = {kind: folders.last(kind) for kind in ("photos", "keypoints", "models", "exports")}
out["expected_folders"] = {"photos": os.path.dirname(os.path.abspath(photo_path)),
                           "keypoints": os.path.dirname(os.path.abspath(sample))}

# a generated rig left behind (the figure now drives another armature) is offered for removal
generated = fig.rig.name
character = bpy.data.objects.new("Character", bpy.data.armatures.new("Character"))
scene.collection.objects.link(character)
out["remove_unused_before"] = call(bpy.ops.photo_pose.remove_unused_rigs)     # all in use: poll says so
fig.rig = character
rig_io = harness.submodule("bridge.rig")
out["unused"] = [o.name for o in rig_io.unused_generated(scene)]
out["remove_unused"] = call(bpy.ops.photo_pose.remove_unused_rigs)
out["generated_left"] = generated in bpy.data.objects or generated in bpy.data.armatures
out["character_kept"] = fig.rig == character and "Character" in bpy.data.objects
print("RESULT " + json.dumps(out))
