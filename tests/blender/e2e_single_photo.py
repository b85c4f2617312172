"""End to end in Blender, on a generated photo with a known pose:
add photo -> import keypoints -> auto near ends -> create rig -> s slider -> save/reload,
plus bad input.  Prints one ``RESULT {json}`` line; the pytest side asserts.

``python e2e_single_photo.py EXTENSION.zip WORK_DIR SAMPLE.json``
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
import numpy as np  # noqa: E402
from bpy_extras.object_utils import world_to_camera_view  # noqa: E402
from mathutils import Vector  # noqa: E402

out: dict = {"blender": bpy.app.version_string, "install": harness.install(zip_path, os.path.join(work, "user"))}
core_model = harness.submodule("core.model")
core_rec = harness.submodule("core.solve.reconstruct")
scene = bpy.context.scene
settings = scene.photo_pose

# A 640 x 640 photo (the sample's keypoints are in its pixels).
doc = json.load(open(sample))
width, height = doc["image_size"]
photo_path = harness.make_photo(os.path.join(work, "photo.png"), width, height)


def call(op, **kwargs):
    try:
        return sorted(op(**kwargs)), ""
    except RuntimeError as exc:  # an operator's ERROR report
        return ["ERROR"], str(exc)


objects_before = len(bpy.data.objects)
not_image = os.path.join(work, "notes.txt")
open(not_image, "w").write("not an image")
out["bad_photo"] = call(bpy.ops.photo_pose.add_photo, filepath=not_image)
out["bad_photo_objects_unchanged"] = len(bpy.data.objects) == objects_before
out["add_photo"] = call(bpy.ops.photo_pose.add_photo, filepath=photo_path)
fig = settings.figures[settings.figure_index]  # the figure the new photo made
out["photo_is_image_empty"] = fig.photo is not None and fig.photo.empty_display_type == "IMAGE"
out["scene_camera"] = scene.camera == fig.camera and fig.camera.data.type == "ORTHO"
out["import"] = call(bpy.ops.photo_pose.import_keypoints, filepath=sample)

photo_io = harness.submodule("bridge.photo")
single = harness.submodule("bridge.single")
markers = photo_io.markers(fig.photo)
model = core_model.load_model("taylor_human")
pixels = core_rec.parse_points(model, doc["points"])
out["markers"] = sorted(markers)
out["marker_pixel_error"] = max(
    float(np.abs(np.array(photo_io.local_to_pixel(fig.photo, markers[j].location)) - pixels[k]).max())
    for k, j in enumerate(model.observed))

# The place_joints tool's event handling, driven with synthetic events.
place = harness.submodule("operators.place")
before_tool = {j: tuple(m.location) for j, m in photo_io.markers(fig.photo).items()}
placer = place.JointPlacer(bpy.context, fig.photo, model.observed)
steps = [place.handle(placer, "LEFTMOUSE", "PRESS", False, (10.0, 20.0)),
         place.handle(placer, "LEFTMOUSE", "RELEASE", False, None),
         place.handle(placer, "RIGHTMOUSE", "PRESS", False, None),
         place.handle(placer, "MIDDLEMOUSE", "PRESS", False, None),
         place.handle(placer, "Z", "PRESS", True, None)]
tool = {"steps": steps, "index_after_back": placer.index,
        "first_moved": photo_io.local_to_pixel(fig.photo, photo_io.markers(fig.photo)[model.observed[0]].location),
        "second_restored": model.observed[1] in photo_io.markers(fig.photo),
        "header": placer.header()}
tool["esc"] = place.handle(placer, "ESC", "PRESS", False, None)
tool["esc_restored"] = {j: tuple(m.location) for j, m in photo_io.markers(fig.photo).items()} == before_tool
placer = place.JointPlacer(bpy.context, fig.photo, model.observed)
clicks = {}
for k, joint in enumerate(model.observed):
    if joint == "left_elbow":
        place.handle(placer, "BACK_SPACE", "PRESS", False, None)
    else:
        clicks[joint] = tuple(float(c) for c in pixels[k])
        place.handle(placer, "LEFTMOUSE", "PRESS", False, clicks[joint])
tool["enter"] = place.handle(placer, "RET", "PRESS", False, None)
now = photo_io.markers(fig.photo)
tool["skipped_has_no_marker"] = "left_elbow" not in now
tool["click_error_px"] = max(float(np.abs(np.array(photo_io.local_to_pixel(fig.photo, now[j].location)) - p).max())
                             for j, p in clicks.items())
out["tool"] = tool
out["hidden_elbow_solve"] = call(bpy.ops.photo_pose.auto_near_ends)  # the core infers the elbow
# The joint overlay (#14): a ring per marker in its side's colour, lines between marked joints, the
# hidden elbow drawn where the solve puts it (on the photo, between shoulder and hand), named
overlay = harness.submodule("overlay")
drawn = overlay.joint_drawing(fig)
labels = {text: world for world, text, _ in drawn["labels"]}
elbow_px = photo_io.local_to_pixel(fig.photo, fig.photo.matrix_world.inverted() @ Vector(labels["left elbow (hidden)"]))
out["joint_overlay"] = {
    "labels": sorted(labels), "colours": sorted({tuple(c) for c, _, _ in drawn["lines"]}),
    "widths": sorted({w for _, w, _ in drawn["lines"]}),
    "rings": sum(len(lines) for c, w, lines in drawn["lines"] if w == 2.0 and c != overlay.HIDDEN_JOINT_COLOR),
    "elbow_px": list(elbow_px), "hand_px": list(clicks["left_hand"]), "shoulder_px": list(clicks["left_shoulder"]),
    "left": list(overlay.side_color("left_elbow")), "right": list(overlay.side_color("right_knee")),
    "middle": list(overlay.side_color("neck"))}
bpy.ops.photo_pose.import_keypoints(filepath=sample)  # back to the full set of markers

bad_keypoints = os.path.join(work, "bad.json")
json.dump({"model": "taylor_human", "points": {"left_tail": [1, 2]}}, open(bad_keypoints, "w"))
locations = {j: tuple(m.location) for j, m in photo_io.markers(fig.photo).items()}
out["bad_import"] = call(bpy.ops.photo_pose.import_keypoints, filepath=bad_keypoints)
out["bad_import_unchanged"] = {j: tuple(m.location) for j, m in photo_io.markers(fig.photo).items()} == locations

bad_near = dict(doc, near={"left_forearm": "left_knee"})
bad_near_path = os.path.join(work, "bad_near.json")
json.dump(bad_near, open(bad_near_path, "w"))
out["bad_near_import"] = call(bpy.ops.photo_pose.import_keypoints, filepath=bad_near_path)
out["bad_near_unchanged"] = {j: tuple(m.location) for j, m in photo_io.markers(fig.photo).items()} == locations
off_photo = dict(doc, points=dict(doc["points"], left_hand=[-50.0, 100.0]))
off_path = os.path.join(work, "off_photo.json")
json.dump(off_photo, open(off_path, "w"))
out["off_photo_import"] = call(bpy.ops.photo_pose.import_keypoints, filepath=off_path)
out["off_photo_unchanged"] = {j: tuple(m.location) for j, m in photo_io.markers(fig.photo).items()} == locations
hand = photo_io.markers(fig.photo)["left_hand"]
hand.location.x += 2.0  # the user drags it far off the photo
out["off_photo_marker"] = call(bpy.ops.photo_pose.auto_near_ends)
hand.location.x -= 2.0

out["auto_near"] = call(bpy.ops.photo_pose.auto_near_ends)
figure_io = harness.submodule("bridge.figure")
shown_near = np.array([item.near_b for item in fig.segments])
from_core = core_rec.reconstruct(model, pixels, s=fig.s, near=shown_near)
out["confidence"] = {"shown": figure_io.near_confidence(fig), "check_first": figure_io.check_first(fig),
                     "core": dict(zip([seg.name for seg in model.tree], from_core.confidence[0].tolist())),
                     "core_check_first": from_core.uncertain(0)}
out["create_rig"] = call(bpy.ops.photo_pose.create_rig)
rig = fig.rig


def rig_joints():
    bpy.context.view_layer.update()
    return {k: Vector(v) for k, v in harness.submodule("bridge.bonemap").posed_joints(rig, model).items()}


def compare(s: float):
    """Rig joints vs the core's reconstruction at s (same near ends), as the bridge never sees it:
    core frame (x right, y up, z to the viewer) -> world (X, Z, -Y), model units -> metres."""
    near = np.array([item.near_b for item in fig.segments])
    result = core_rec.reconstruct(model, pixels, s=s, near=near)
    got = rig_joints()
    names = [n for n in model.joints if n in got]
    J = np.array([result.joints[0, model.joint_index(n)] for n in names])
    R = np.array([tuple(got[n]) for n in names])
    expected = (fig.height / model.height) * np.column_stack([J[:, 0], -J[:, 2], J[:, 1]])
    shape_error = np.abs((R - R[0]) - (expected - expected[0])).max() / fig.height
    cam = fig.camera
    reproj = []
    for n in names:
        if n in model.observed:
            p = world_to_camera_view(scene, cam, got[n])
            u, v = p.x * width, (1 - p.y) * height
            reproj.append(float(np.abs(np.array([u, v]) - pixels[model.observed.index(n)]).max()))
    return float(shape_error), max(reproj)


s_min = fig.s
out["s_min"] = s_min
out["at_s_min"] = compare(s_min)
before = rig_joints()
fig.s = 1.3 * s_min
out["at_1.3"] = compare(1.3 * s_min)
out["slider_moved_rig"] = max((rig_joints()[n] - before[n]).length for n in before)
fig.s = 0.5 * s_min
out["clamped_s"] = fig.s
out["clamp_status"] = fig.status
out["ranked_next"] = call(bpy.ops.photo_pose.ranked_near_ends, step=1)
out["flip"] = call(bpy.ops.photo_pose.flip_near_end, segment="left_forearm")
out["after_flip"] = compare(fig.s)

out["from_height"] = call(bpy.ops.photo_pose.scale_from_height, pixels=900.0)
out["s_from_height"] = fig.s
out["too_short"] = call(bpy.ops.photo_pose.scale_from_height, pixels=10.0)
out["s_after_too_short"] = fig.s
fig.s = 1.3 * s_min  # away from s_min, where float32 marker positions are amplified by the sqrt
item = fig.segments["left_forearm"]
item.length = 16.0
out["edited_status"] = fig.status
core_edited = model.with_lengths({"left_forearm": 16.0})
in_scene = single.solve(fig)
result = core_rec.reconstruct(core_edited, pixels, s=float(in_scene.s[0]),  # s just above s_min: same s
                              near=np.array([i.near_b for i in fig.segments]))
out["edited_solve_matches"] = bool(np.allclose(in_scene.joints, result.joints, atol=1e-3))  # float32 markers
# the rig keeps its bone lengths and is posed by direction: the edited forearm points as solved
_, targets = single.world_targets(fig)
posed = rig_joints()
want, got = np.array(targets["left_hand"] - targets["left_elbow"]), np.array(posed["left_hand"] - posed["left_elbow"])
out["edited_direction_deg"] = float(np.degrees(np.arctan2(np.linalg.norm(np.cross(want, got)), want @ got)))
out["edited_bone_length"] = float(np.linalg.norm(got))
item.length = 14.0
out["restored_status"] = fig.status

# The sidebar's draw code, against Blender's registry (bpy as a module never draws panels).
import fake_layout  # noqa: E402

fig.minima.add().s = fig.s
for kind in ("closure", "angle", "perpendicular"):  # every branch of the constraint list's rows
    fig.constraints.add().kind = kind
panel = getattr(bpy.types, "PHOTOPOSE_PT_main")
try:
    drawn = fake_layout.draw_panel(panel)
    out["panel"] = {"ok": True, "operators": sorted({c[1] for c in drawn if c[0] == "operator"}),
                    "lists": sorted({c[1] for c in drawn if c[0] == "list"}),
                    "labels": [c[1] for c in drawn if c[0] == "label"]}
except Exception as exc:  # noqa: BLE001 - reported to the test
    out["panel"] = {"ok": False, "error": f"{type(exc).__name__}: {exc}"}
fig.minima.clear()
fig.constraints.clear()

# The flip ghost: only the flipped forearm (elbow -> hand) would move.
fig.segment_index = [item.name for item in fig.segments].index("left_forearm")
ghost = single.ghost_lines(fig)
hand_now = rig_joints()["left_hand"]
out["ghost"] = {"lines": len(ghost),
                "hand_moves": min((p1 - hand_now).length for _, p1 in ghost) > 1e-4 if ghost else False,
                "elbow_stays": all((p0 - rig_joints()["left_elbow"]).length < 1e-4 for p0, _ in ghost)}
fig.segment_index = [item.name for item in fig.segments].index("spine")
out["ghost_spine_lines"] = len(single.ghost_lines(fig))

# The side-view inset (#14): the forearm's flip drawn in it, every point inside the inset; F (the
# operator with no segment) flips the selected segment, and the inset's drawing changes with it.
overlay = harness.submodule("overlay")
fig.segment_index = [item.name for item in fig.segments].index("left_forearm")
rect = (30.0, 20.0, 190.0, 220.0)


def inset() -> dict:
    drawing = overlay.inset_drawing(single.flip_view(fig), rect)
    points = [p for _, _, lines in drawing["lines"] for line in lines for p in line]
    return {"colours": [list(c) for c, _, _ in drawing["lines"]], "texts": [t for _, _, t in drawing["texts"]],
            "points": [[round(x, 3), round(y, 3)] for x, y in points],
            "inside": all(rect[0] <= x <= rect[0] + rect[2] and rect[1] <= y <= rect[1] + rect[3] for x, y in points)}


before_f = inset()
near_before_f = {item.name: item.near_b for item in fig.segments}
out["flip_selected"] = call(bpy.ops.photo_pose.flip_near_end)           # F: segment "" = the selected one
after_f = inset()
out["inset"] = {"before": before_f, "after": after_f,
                "ghost_colour": list(overlay.GHOST_COLOR), "selected_colour": list(overlay.SELECTED_COLOR),
                "flipped": [n for n, b in near_before_f.items() if fig.segments[n].near_b != b]}
call(bpy.ops.photo_pose.flip_near_end)                                  # and back
out["inset_back"] = inset()["points"] == before_f["points"]
fig.segment_index = -1
out["flip_nothing_selected"] = call(bpy.ops.photo_pose.flip_near_end)
out["inset_nothing_selected"] = single.flip_view(fig) is None
fig.segment_index = [item.name for item in fig.segments].index("left_forearm")

# A marker moved by hand (as G does: the selected marker's location changes) re-poses the rig
# live: the rig's hand follows it onto the new pixel; an unselected marker moved by a script
# does not (scrubbing a series moves markers too).
hand = markers["left_hand"]
for obj in bpy.context.selected_objects:
    obj.select_set(False)
hand.select_set(True)
u0, v0 = photo_io.local_to_pixel(fig.photo, hand.location)
target = photo_io.pixel_to_local(fig.photo, u0 + 12.0, v0 - 9.0)
hand.location.x, hand.location.y = target.x, target.y
bpy.context.view_layer.update()


def hand_px():
    bpy.context.view_layer.update()
    posed = harness.submodule("bridge.bonemap").posed_joints(rig, model)
    p = world_to_camera_view(scene, fig.camera, Vector(posed["left_hand"]))
    return [p.x * width, (1 - p.y) * height]


out["marker_moved"] = {"hand_px": hand_px(), "want": [u0 + 12.0, v0 - 9.0], "status": fig.status}
hand.select_set(False)
back = photo_io.pixel_to_local(fig.photo, u0, v0)
hand.location.x, hand.location.y = back.x, back.y
bpy.context.view_layer.update()
out["marker_moved"]["unselected_ignored"] = hand_px()
hand.select_set(True)
hand.location.x = back.x + 1e-9                       # nudged while selected: posed from the marker again
bpy.context.view_layer.update()
out["marker_moved"]["back_px"] = hand_px()
hand.select_set(False)

# The height ruler (#14): head and feet clicked on the photo -> the figure's height in pixels -> s
s_kept = fig.s
out["ruler_refused"] = call(bpy.ops.photo_pose.measure_height, top=(300.0, 100.0), bottom=(300.0, 100.2))
out["ruler_refused_kept_s"] = fig.s == s_kept
tall = 0.0 + max(p[1] for p in pixels if p[1] == p[1]) - min(p[1] for p in pixels if p[1] == p[1])
out["ruler"] = call(bpy.ops.photo_pose.measure_height, top=(320.0, 40.0), bottom=(320.0 + 0.0, 40.0 + 1.25 * tall))
out["ruler_height_px"], out["ruler_want_px"] = fig.height_px, 1.25 * tall
out["ruler_s"] = [fig.s, core_rec.scale_from_height(model, 1.25 * tall)]
out["ruler_left_behind"] = fig.get("height_ruler") is not None
bpy.ops.photo_pose.reset_scale()

# A second photo is a second figure; the first keeps its markers, scale and pose.
first_pose = {n: p.copy() for n, p in rig_joints().items()}
first_s = fig.s
out["second_photo"] = call(bpy.ops.photo_pose.add_photo, filepath=photo_path)
second = settings.figures[settings.figure_index]
out["second_import"] = call(bpy.ops.photo_pose.import_keypoints, filepath=sample)
out["figures"] = {"count": len(settings.figures), "active": settings.figure_index,
                  "second_has_own_photo": second.photo != fig.photo and len(photo_io.markers(second.photo)) == 12,
                  "first_untouched": fig.s == first_s and max((rig_joints()[n] - p).length
                                                               for n, p in first_pose.items()) < 1e-9}
settings.figure_index = 0

blend = os.path.join(work, "scene.blend")
near_saved = [item.near_b for item in fig.segments]
s_saved = fig.s
bpy.ops.wm.save_as_mainfile(filepath=blend)
bpy.ops.wm.open_mainfile(filepath=blend)
scene = bpy.context.scene
fig = scene.photo_pose.figures[scene.photo_pose.figure_index]
out["reload"] = {
    "photo": fig.photo is not None and fig.photo.data is not None,
    "markers": sorted(photo_io.markers(fig.photo)) if fig.photo else [],
    "near": [item.near_b for item in fig.segments] == near_saved,
    "s": abs(fig.s - s_saved) < 1e-12,
    "rig": fig.rig is not None and "hips" in fig.rig.pose.bones and fig.rig.get("photo_pose_layout") == "humanoid",
}
rig = fig.rig
out["after_reload"] = compare(fig.s)

# Constraints pin s: the sample's spine is perpendicular to its shoulder line, seen at 6 px per unit
# (pixels rounded to 0.1 px).
out["reimport"] = call(bpy.ops.photo_pose.import_keypoints, filepath=sample)  # the file's true near ends
out["add_constraint"] = call(bpy.ops.photo_pose.add_constraint)
constraint = fig.constraints[0]
constraint.kind = "perpendicular"
constraint.segments = "spine, shoulder_girdle"
out["solve_scale"] = call(bpy.ops.photo_pose.solve_scale)
out["solved_s"] = fig.s
out["minima"] = [(m.s, m.residual) for m in fig.minima]
out["use_last"] = call(bpy.ops.photo_pose.use_minimum, index=len(fig.minima) - 1)
bpy.ops.photo_pose.add_constraint()
out["remove_constraint"] = call(bpy.ops.photo_pose.remove_constraint)
out["constraints_left"] = len(fig.constraints)
out["s_after_use_last"] = fig.s
constraint.kind = "coplanar"
constraint.joints = "left_shoulder, right_shoulder, left_hip, left_tail"
out["bad_constraint"] = call(bpy.ops.photo_pose.solve_scale)

# A JSON model: bad files are refused and change nothing; a good one is kept in the scene.
bad_model = os.path.join(work, "bad_model.json")
open(bad_model, "w").write('{"name": "x", "joints": ["a", "b"], "segments": [{"name": "s", "joints": ["a", "c"], "length": 1}]}')
model_before = fig.model
out["bad_model"] = call(bpy.ops.photo_pose.load_model, filepath=bad_model)
out["bad_model_unchanged"] = fig.model == model_before
good_model = os.path.join(work, "long_arms.json")
custom = model.with_lengths({"left_forearm": 17.0, "right_forearm": 17.0}).to_dict()
custom["name"] = "long_arms"
json.dump(custom, open(good_model, "w"))
out["load_model"] = call(bpy.ops.photo_pose.load_model, filepath=good_model)
out["custom_lengths"] = [round(item.length, 6) for item in fig.segments][:3]
keypoints = json.load(open(sample))
keypoints["model"] = "long_arms"
custom_keypoints = os.path.join(work, "long_arms_points.json")
json.dump(keypoints, open(custom_keypoints, "w"))
out["import_custom"] = call(bpy.ops.photo_pose.import_keypoints, filepath=custom_keypoints)
out["custom_rig_status"] = fig.status
# the humanoid made for taylor_human follows any human model by direction (its lengths stay its own)
_, targets = single.world_targets(fig)
posed = rig_joints()
worst = 0.0
for a, b in (("left_elbow", "left_hand"), ("right_shoulder", "right_elbow"), ("left_hip", "left_knee")):
    want, got = np.array(targets[b] - targets[a]), np.array(posed[b] - posed[a])
    worst = max(worst, float(np.degrees(np.arctan2(np.linalg.norm(np.cross(want, got)), want @ got))))
out["custom_direction_deg"] = worst

# The user deletes the rig: everything else keeps working.
bpy.data.objects.remove(fig.rig)
out["rig_deleted"] = {"pointer_cleared": fig.rig is None, "solve": call(bpy.ops.photo_pose.auto_near_ends)[0]}

# The photo missing from disk on reopen: a clear message naming it, nothing changed.
bpy.ops.wm.save_as_mainfile(filepath=blend)
os.remove(photo_path)
bpy.ops.wm.open_mainfile(filepath=blend)
fig = bpy.context.scene.photo_pose.figures[0]
near_before = [item.near_b for item in fig.segments]
out["missing_photo"] = call(bpy.ops.photo_pose.auto_near_ends)
out["missing_photo_unchanged"] = [item.near_b for item in fig.segments] == near_before
# A model without body roles (the quadruped) gets one bone per segment, posed onto its markers.
quadruped = core_model.load_model("quadruped")
rest = {k: np.array(v) for k, v in harness.submodule("bridge.rig").rest_positions(quadruped, 1.0).items()}
turn = np.array([[np.cos(0.5), -np.sin(0.5), 0], [np.sin(0.5), np.cos(0.5), 0], [0, 0, 1.0]])   # about up
points = {}
for name in quadruped.observed:
    x, _, z = turn @ rest[name]
    points[name] = [320 + 400 * x, 560 - 400 * z]
animal = os.path.join(work, "animal.json")
json.dump({"model": "quadruped", "image_size": [640, 640], "points": points}, open(animal, "w"))
animal_photo = harness.make_photo(os.path.join(work, "animal.png"), 640, 640)
out["animal"] = {"add_photo": call(bpy.ops.photo_pose.add_photo, filepath=animal_photo)[0]}
fig = bpy.context.scene.photo_pose.figures[bpy.context.scene.photo_pose.figure_index]
fig.model = "quadruped"
out["animal"]["import"] = call(bpy.ops.photo_pose.import_keypoints, filepath=animal)[0]
out["animal"]["auto_near"] = call(bpy.ops.photo_pose.auto_near_ends)[0]
out["animal"]["create_rig"] = call(bpy.ops.photo_pose.create_rig)
bpy.context.view_layer.update()
rig = fig.rig
out["animal"]["bones"] = sorted(b.name for b in rig.data.bones) == sorted(seg.name for seg in quadruped.tree)
out["animal"]["humanoid"] = rig.get("photo_pose_layout") == "humanoid"
posed = harness.submodule("bridge.bonemap").posed_joints(rig, quadruped)
worst = 0.0
for name, (u, v) in points.items():
    p = world_to_camera_view(bpy.context.scene, fig.camera, Vector(posed[name]))
    worst = max(worst, abs(p.x * 640 - u), abs((1 - p.y) * 640 - v))
out["animal"]["reprojection_px"] = worst
print("RESULT " + json.dumps(out))
