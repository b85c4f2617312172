"""Driving other armatures through bone maps, in Blender (bpy as a module or ``blender -b --python``).

``e2e_bonemap.py ZIP WORK_DIR SAMPLE.json WALK_DIR``.  Rigs: Rigify's human metarig, a rig
generated from it by Rigify, a Mixamo-named armature built here (the model's proportions,
random bone rolls, a clavicle between spine and arm, a turned, scaled and moved object), and the
extension's own generated rig.  Prints one ``RESULT {json}`` line: what auto-map found, the
worst bone direction error (degrees) and joint position error (fraction of the height) after
posing from a photo, map presets round-tripping, a map naming missing bones refused, warnings
for constraints and non-uniform scale, and a series baked by the batch command with ``--map``.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import sys

sys.path[:0] = [os.path.dirname(os.path.abspath(__file__)),  # the scripts beside this one
                os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, os.pardir, "bench")]  # harness
import harness  # noqa: E402

zip_path, work, sample, walk = harness.args()[:4]
harness.isolate(os.path.join(work, "user"))

import bpy  # noqa: E402
import addon_utils  # noqa: E402
import numpy as np  # noqa: E402
from mathutils import Vector  # noqa: E402

out: dict = {"blender": bpy.app.version_string, "install": harness.install(zip_path, os.path.join(work, "user"))}
rig_io = harness.submodule("bridge.rig")
bonemap_io = harness.submodule("bridge.bonemap")
core_model = harness.submodule("core.model")
core_series = harness.submodule("core.series.sequence")
keypoints = harness.submodule("core.keypoints")
bake = harness.submodule("bridge.bake")
single = harness.submodule("bridge.single")
cli = harness.submodule("cli")
model = core_model.load_model("taylor_human")
scene = bpy.context.scene
settings = scene.photo_pose
rng = np.random.default_rng(5)


def call(op, **kwargs):
    try:
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            return sorted(op(**kwargs)), ""
    except RuntimeError as exc:  # an operator's ERROR report
        return ["ERROR"], str(exc)


# ---------------------------------------------------------------- the rigs
addon_utils.enable("rigify", default_set=True)
out["rigify_enabled"] = bool(addon_utils.check("rigify")[1])
with contextlib.redirect_stdout(io.StringIO()):
    bpy.ops.object.armature_human_metarig_add()
metarig = bpy.context.active_object
metarig.location = (3.0, 0.0, 0.0)
try:
    with contextlib.redirect_stdout(io.StringIO()):
        generated = bpy.ops.pose.rigify_generate()
    rigify_rig = bpy.context.active_object
    out["rigify_generate"] = sorted(generated)
except RuntimeError as exc:
    rigify_rig = None
    out["rigify_generate"] = [str(exc)]
bpy.ops.object.mode_set(mode="OBJECT")


def build_mixamo(name: str):
    """A Mixamo-named armature with the model's proportions (built from its rest joints)."""
    joints = rig_io.rest_positions(model, 1.0)
    up = Vector((0, 0, 1))
    hc, sc = joints["hip_center"], joints["shoulder_center"]
    spine = sc - hc
    p = "mixamorig:"
    spec = [("Hips", None, hc, hc + 0.15 * spine, False), ("Spine", "Hips", hc + 0.15 * spine, hc + 0.5 * spine, True),
            ("Spine1", "Spine", hc + 0.5 * spine, hc + 0.8 * spine, True), ("Spine2", "Spine1", hc + 0.8 * spine, sc, True),
            ("Neck", "Spine2", sc, sc + 0.05 * up, True), ("Head", "Neck", sc + 0.05 * up, sc + 0.15 * up, True)]
    for side, s in (("Left", "left"), ("Right", "right")):
        spec += [(f"{side}Shoulder", "Spine2", sc + Vector((0, -0.01, -0.02)), joints[f"{s}_shoulder"], False),
                 (f"{side}Arm", f"{side}Shoulder", joints[f"{s}_shoulder"], joints[f"{s}_elbow"], False),
                 (f"{side}ForeArm", f"{side}Arm", joints[f"{s}_elbow"], joints[f"{s}_hand"], True),
                 (f"{side}Hand", f"{side}ForeArm", joints[f"{s}_hand"], joints[f"{s}_hand"] - 0.08 * up, True),
                 (f"{side}UpLeg", "Hips", joints[f"{s}_hip"], joints[f"{s}_knee"], False),
                 (f"{side}Leg", f"{side}UpLeg", joints[f"{s}_knee"], joints[f"{s}_foot"], True),
                 (f"{side}Foot", f"{side}Leg", joints[f"{s}_foot"], joints[f"{s}_foot"] + Vector((0, -0.1, -0.03)), True)]
    data = bpy.data.armatures.new(name)
    obj = bpy.data.objects.new(name, data)
    scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    bpy.ops.object.mode_set(mode="EDIT")
    made = {}
    for bone, parent, head, tail, connected in spec:
        eb = data.edit_bones.new(p + bone)
        eb.head, eb.tail = head, tail
        eb.roll = float(rng.uniform(-math.pi, math.pi))
        if parent:
            eb.parent = made[parent]
            eb.use_connect = connected
        made[bone] = eb
    bpy.ops.object.mode_set(mode="OBJECT")
    obj.location, obj.rotation_euler, obj.scale = (-2.0, 1.0, 0.3), (0.0, 0.0, 0.6), (1.8, 1.8, 1.8)
    return obj


mixamo = build_mixamo("Knight")

# ---------------------------------------------------------------- a photo with markers
photo_path = harness.make_photo(os.path.join(work, "photo.png"), 640, 640)
out["add_photo"] = call(bpy.ops.photo_pose.add_photo, filepath=photo_path)
out["import"] = call(bpy.ops.photo_pose.import_keypoints, filepath=sample)
fig = settings.figures[settings.figure_index]
out["auto_near"] = call(bpy.ops.photo_pose.auto_near_ends)
out["create_rig"] = call(bpy.ops.photo_pose.create_rig)
own_rig = fig.rig


def errors(rig) -> tuple[float, float]:
    """Worst direction error (degrees) of the mapped bones and worst joint position error of
    their heads/tails (fraction of the figure's height), against the reconstruction."""
    bpy.context.view_layer.update()
    m, world = single.world_targets(fig)
    worst_deg, worst_pos = 0.0, 0.0
    for item in fig.bone_map:
        if not item.bone:
            continue
        seg = m.segment(item.segment)
        pb = rig.pose.bones[item.bone]
        head = np.array(rig.matrix_world @ pb.head, dtype=float)
        tail = np.array(rig.matrix_world @ pb.tail, dtype=float)
        want_a, want_b = np.array(world[seg.a], dtype=float), np.array(world[seg.b], dtype=float)
        worst_deg = max(worst_deg, bonemap_io.angle_deg(tail - head, want_b - want_a))
        if seg.a not in m.midpoints and seg.b not in m.midpoints:  # limb bones run joint to joint
            worst_pos = max(worst_pos, float(np.linalg.norm(head - want_a)), float(np.linalg.norm(tail - want_b)))
    return worst_deg, worst_pos / fig.height


rigs = {"generated": own_rig, "rigify_metarig": metarig, "rigify_generated": rigify_rig, "mixamo": mixamo}
out["rigs"] = {}
for key, rig in rigs.items():
    if rig is None:
        continue
    fig.rig = rig
    entry = {"auto_map": call(bpy.ops.photo_pose.auto_map)}
    entry["family"] = fig.map_family
    entry["bones"] = {item.segment: item.bone for item in fig.bone_map if item.bone}
    entry["root"] = fig.map_root
    entry["lengths_source"] = fig.get("lengths_source", "")
    entry["warnings"] = list(fig.get("rig_warnings", []))
    entry["direction_deg"], entry["position"] = errors(rig)
    entry["status"] = fig.status
    if key == "rigify_generated":  # the deform bones (what moves the mesh) follow the FK controls
        bpy.context.view_layer.update()
        worst = 0.0
        for fk, deform in (("upper_arm_fk.L", "DEF-upper_arm.L"), ("forearm_fk.R", "DEF-forearm.R"),
                           ("thigh_fk.L", "DEF-thigh.L"), ("shin_fk.R", "DEF-shin.R")):
            a, b = rig.pose.bones[fk], rig.pose.bones[deform]
            worst = max(worst, bonemap_io.angle_deg(np.array(a.tail - a.head, dtype=float), np.array(b.tail - b.head, dtype=float)))
        entry["deform_follows_fk_deg"] = worst
    conf_s = fig.s
    fig.s = 1.2 * conf_s   # the live slider re-poses the mapped rig too
    entry["slider_direction_deg"], entry["slider_position"] = errors(rig)
    fig.s = conf_s
    fig.lengths_from_rig = False
    entry["preset_lengths_source"] = fig.get("lengths_source", "")
    entry["preset_direction_deg"], _ = errors(rig)
    fig.lengths_from_rig = True
    out["rigs"][key] = entry

# ---------------------------------------------------------------- presets
fig.rig = mixamo
call(bpy.ops.photo_pose.auto_map)
saved = {item.segment: item.bone for item in fig.bone_map}
out["save_map"] = call(bpy.ops.photo_pose.save_map, name="knight")
folder = bpy.utils.extension_path_user(harness.MODULE, path="maps")
preset = os.path.join(folder, "knight.json")
out["preset_in_user_folder"] = os.path.isfile(preset) and os.path.realpath(folder).startswith(
    os.path.realpath(os.path.join(work, "user")))
out["bad_name"] = call(bpy.ops.photo_pose.save_map, name="../escape")
out["clear_map"] = call(bpy.ops.photo_pose.clear_map)
out["cleared"] = not bonemap_io.has_map(fig)
out["load_map"] = call(bpy.ops.photo_pose.load_map, filepath=preset)
out["round_trip"] = {item.segment: item.bone for item in fig.bone_map} == saved and fig.map_root == "mixamorig:Hips"
data = json.load(open(preset))
data["bones"]["left_forearm"] = "mixamorig:LeftElbow"
data["bones"]["right_thigh"] = "mixamorig:RightThigh"
bad = os.path.join(work, "bad_map.json")
json.dump(data, open(bad, "w"))
pose_before = [tuple(pb.rotation_quaternion) for pb in mixamo.pose.bones]
out["missing_bones"] = call(bpy.ops.photo_pose.load_map, filepath=bad)
out["missing_unchanged"] = ({item.segment: item.bone for item in fig.bone_map} == saved
                            and [tuple(pb.rotation_quaternion) for pb in mixamo.pose.bones] == pose_before)

# ---------------------------------------------------------------- warnings
fig.rig = mixamo
con = mixamo.pose.bones["mixamorig:LeftForeArm"].constraints.new("COPY_ROTATION")
con.target = own_rig
con.subtarget = "spine"
mixamo.scale = (1.8, 1.8, 1.0)
out["warn_map"] = call(bpy.ops.photo_pose.auto_map)
out["warnings"] = list(fig.get("rig_warnings", []))
mixamo.pose.bones["mixamorig:LeftForeArm"].constraints.remove(con)
mixamo.scale = (1.8, 1.8, 1.8)
call(bpy.ops.photo_pose.auto_map)

# the panel's draw code with a map (bpy as a module never draws)
import fake_layout  # noqa: E402

try:
    drawn = fake_layout.draw_panel(getattr(bpy.types, "PHOTOPOSE_PT_main"))
    out["panel"] = {"ok": True, "searches": sum(1 for c in drawn if c[0] == "search"),
                    "operators": sorted({c[1] for c in drawn if c[0] == "operator"})}
except Exception as exc:  # noqa: BLE001 - reported to the test
    out["panel"] = {"ok": False, "error": f"{type(exc).__name__}: {exc}"}

# ---------------------------------------------------------------- a series through --map
blend = os.path.join(work, "walk_mapped.blend")
series = {}
for key, rig, source in (("mixamo", mixamo, preset), ("rigify_generated", rigify_rig, "auto")):
    if rig is None:
        continue
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = cli.main(["batch", "--keypoints", walk, "--model", "taylor_human", "--rig", rig.name,
                         "--map", source, "--out", blend, "--quiet"])
    entry = {"code": code, "stderr": err.getvalue()[-500:]}
    if code == 0:
        if source == "auto":
            bone_map = bonemap_io.detect(rig, model).map
        else:
            bone_map = harness.submodule("core.rigging.bonemap").load(source, model)
        lengths, height = bonemap_io.rig_lengths(rig, model, bone_map)
        m = model.with_lengths(lengths)
        loaded = keypoints.load(walk, model=m, min_confidence=0.1)
        result = core_series.reconstruct_series(m, loaded.points, loaded.frames)
        world = bake.targets(m, result, bake.Stage(height))
        frames = 1 + (result.frames - result.frames[0])
        worst_deg, worst_pos = 0.0, 0.0
        for i in range(0, len(frames), 5):
            scene.frame_set(int(frames[i]))
            for seg_name, bone in bone_map.bones.items():
                k = m.tree_index(seg_name)
                pb = rig.pose.bones[bone]
                head = np.array(rig.matrix_world @ pb.head, dtype=float)
                tail = np.array(rig.matrix_world @ pb.tail, dtype=float)
                want = world[i, m.seg_b[k]] - world[i, m.seg_a[k]]
                worst_deg = max(worst_deg, bonemap_io.angle_deg(tail - head, want))
                if m.tree[k].a not in m.midpoints and m.tree[k].b not in m.midpoints:
                    worst_pos = max(worst_pos, float(np.linalg.norm(head - world[i, m.seg_a[k]])) / height,
                                    float(np.linalg.norm(tail - world[i, m.seg_b[k]])) / height)
        keyed = harness.submodule("bridge.anim").keyed_frames(rig)
        entry.update(direction_deg=worst_deg, position=worst_pos,
                     keyed=sorted({path.split('"')[1] for path, _ in keyed}),
                     keys_per_curve=sorted({len(v) for v in keyed.values()}))
    series[key] = entry
# a constraint that fights the pose is reported by the batch too
con = mixamo.pose.bones["mixamorig:LeftForeArm"].constraints.new("COPY_ROTATION")
con.target = own_rig
con.subtarget = "spine"
err = io.StringIO()
with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
    series["constraint_code"] = cli.main(["batch", "--keypoints", walk, "--model", "taylor_human", "--rig", mixamo.name,
                                          "--map", preset, "--out", blend, "--quiet"])
series["constraint_stderr"] = err.getvalue()
mixamo.pose.bones["mixamorig:LeftForeArm"].constraints.remove(con)
out["series"] = series
print("RESULT " + json.dumps(out))
sys.stdout.flush()
# bpy 4.2.0 crashes (SIGSEGV) while tearing Python down after a Rigify generation; everything
# above has run and been reported, so leave without the teardown.
os._exit(0)
