"""Refused calls leave the scene exactly as it was (#15, finding 5), in Blender: a posed figure,
then each refused operator call or property assignment from a table, with the whole state --
objects and their transforms, every pose bone, the keys, every Photo Pose property but the
status line, the files beside the exports -- compared before and after.  Prints one
``RESULT {json}`` line; tests/blender_checks.py ``check_refusals`` asserts.

``python e2e_refusals.py EXTENSION.zip WORK_DIR SAMPLE.json``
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

out: dict = {"blender": bpy.app.version_string, "install": harness.install(zip_path, os.path.join(work, "user"))}
anim = harness.submodule("bridge.anim")
scene = bpy.context.scene
settings = scene.photo_pose
doc = json.load(open(sample))
photo_path = harness.make_photo(os.path.join(work, "photo.png"), *doc["image_size"])
exports = os.path.join(work, "exports")
os.makedirs(exports)
existing = os.path.join(exports, "walk.bvh")
with open(existing, "w") as f:
    f.write("the user's earlier export\n")


def call(op, **kwargs) -> list[str]:
    try:
        return sorted(op("EXEC_DEFAULT", **kwargs))
    except RuntimeError as exc:  # an ERROR report, or poll
        return ["poll" if "poll()" in str(exc) else "ERROR"]


setup = {"add_photo": call(bpy.ops.photo_pose.add_photo, filepath=photo_path)}
fig = settings.figures[settings.figure_index]
setup["import"] = call(bpy.ops.photo_pose.import_keypoints, filepath=sample)
setup["auto"] = call(bpy.ops.photo_pose.auto_near_ends)
setup["rig"] = call(bpy.ops.photo_pose.create_rig)
rig = fig.rig
rig.keyframe_insert("location", frame=1)          # keys: Export Animation is available
out["setup"] = setup


def rna(ptr, depth: int = 0):
    """Every property of a Photo Pose property group, recursively (pointers by name), but the
    status line, which is where a refusal says why."""
    values = {}
    for prop in ptr.bl_rna.properties:
        key = prop.identifier
        if key in ("rna_type", "status"):
            continue
        value = getattr(ptr, key)
        if prop.type == "COLLECTION":
            values[key] = [rna(item, depth + 1) for item in value]
        elif prop.type == "POINTER":
            values[key] = getattr(value, "name", None)
        elif getattr(prop, "is_array", False):
            values[key] = [round(v, 9) if isinstance(v, float) else v for v in value]
        else:
            values[key] = round(value, 9) if isinstance(value, float) else value
    return values


def state() -> dict:
    bpy.context.view_layer.update()        # matrices as evaluated (Blender updates them lazily)
    objects = {}
    for o in bpy.data.objects:
        entry = {"type": o.type, "matrix": [round(v, 9) for row in o.matrix_world for v in row],
                 "parent": o.parent.name if o.parent else None}
        if o.type == "ARMATURE":
            entry["bones"] = {b.name: [round(v, 9) for row in b.matrix for v in row] for b in (o.pose.bones if o.pose else ())}
            entry["keys"] = {path: list(frames) for path, frames in anim.keyed_frames(o).items()}
        objects[o.name] = entry
    return {"objects": objects, "actions": sorted(a.name for a in bpy.data.actions),
            "frames": [scene.frame_start, scene.frame_end, scene.frame_current],
            "figures": [rna(f) for f in settings.figures], "exports": sorted(os.listdir(exports)),
            "existing": open(existing).read(), "cwd_bvh": os.path.exists(os.path.join(os.getcwd(), ".bvh")),
            "folder_bvh": os.path.exists(exports + ".bvh")}


def assign(target, attr, value):
    def run():
        setattr(target, attr, value)
        return ["assigned"]
    return run


def op(name, **kwargs):
    return lambda: call(getattr(bpy.ops.photo_pose, name), **kwargs)


segment = fig.segments[0].name
boneless = bpy.data.objects.new("Boneless", bpy.data.armatures.new("Boneless"))
scene.collection.objects.link(boneless)
mesh = bpy.data.objects.new("Mesh", bpy.data.meshes.new("Mesh"))
scene.collection.objects.link(mesh)


def use_boneless():
    fig.rig = boneless


def use_rig():
    fig.rig = rig


def delete_photo():
    bpy.data.objects.remove(fig.photo)


# name -> (what is done first and belongs to "before", the refused call, what restores)
CASES = {
    "s_nan": (None, assign(fig, "s", float("nan")), None),
    "s_inf": (None, assign(fig, "s", float("inf")), None),
    "s_1e300": (None, assign(fig, "s", 1e300), None),
    "height_nan": (None, assign(fig, "height", float("nan")), None),
    "height_1e300": (None, assign(fig, "height", 1e300), None),
    "smooth_nan": (None, assign(fig, "smooth", float("nan")), None),
    "continuity_inf": (None, assign(fig, "continuity", float("inf")), None),
    "segment_length_nan": (None, assign(fig.segments[0], "length", float("nan")), None),
    "lens_nan": (None, assign(fig, "lens_35mm", float("nan")), None),
    "rig_is_a_mesh": (None, assign(fig, "rig", mesh), None),
    "export_to_a_folder": (None, op("export_animation", filepath=exports), None),
    "export_to_a_folder_slash": (None, op("export_animation", filepath=exports + os.sep), None),
    "export_to_nothing": (None, op("export_animation", filepath=""), None),
    "export_into_proc": (None, op("export_animation", filepath="/proc/walk.bvh"), None),
    "export_into_missing_folder": (None, op("export_animation", filepath=os.path.join(work, "nope", "w.bvh")), None),
    "auto_near_ends_boneless_rig": (use_boneless, op("auto_near_ends"), use_rig),
    "flip_near_end_boneless_rig": (use_boneless, op("flip_near_end", segment=segment), use_rig),
    "ranked_near_ends_boneless_rig": (use_boneless, op("ranked_near_ends", step=1), use_rig),
    "use_minimum_boneless_rig": (use_boneless, op("use_minimum"), use_rig),
    "flip_near_end_unknown_segment": (None, op("flip_near_end", segment="tail"), None),
    # the photo deleted: last, nothing restores it
    "flip_near_end_photo_deleted": (delete_photo, op("flip_near_end", segment=segment), None),
    "auto_near_ends_photo_deleted": (None, op("auto_near_ends"), None),
    "ranked_near_ends_photo_deleted": (None, op("ranked_near_ends", step=1), None),
    "use_minimum_photo_deleted": (None, op("use_minimum"), None),
    "scale_from_height_photo_deleted": (None, op("scale_from_height"), None),
}
results = {}
for name, (before_hook, run, after_hook) in CASES.items():
    if before_hook:
        before_hook()
    before = state()
    try:
        outcome = run()
    except Exception as exc:  # noqa: BLE001 - reported to the test
        outcome = [f"{type(exc).__name__}: {exc}"]
    after = state()
    changed = sorted(k for k in before if before[k] != after[k])
    results[name] = {"outcome": outcome, "changed": changed, "status": fig.status}
    if after_hook:
        after_hook()
out["cases"] = results
# the positive controls: a good export replaces the earlier file, nothing left beside it
fig_photoless = fig
out["export_ok"] = call(bpy.ops.photo_pose.export_animation, filepath=existing)
out["export_ok_files"] = sorted(os.listdir(exports))
out["export_ok_replaced"] = open(existing).read().startswith("HIERARCHY")
print("RESULT " + json.dumps(out))
