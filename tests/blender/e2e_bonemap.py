"""Driving characters through bone maps, in Blender (bpy as a module or ``blender -b --python``).

``e2e_bonemap.py ZIP WORK_DIR SAMPLE.json WALK_DIR``.  Layouts: ``taylor_human`` (the sample),
``body25`` (one photo of the walk, with face and feet), and ``coco17`` / ``mediapipe_pose`` (the
same photo in their joints).  Rigs: the extension's generated humanoid, Rigify's human metarig, a
rig Rigify generates from it, and Mixamo-named armatures built here (human proportions at 0.5x, 1x
and 3x a human's size, one with 0.6x legs; random bone rolls, a clavicle, spine and neck chains,
hands, feet and toes, a turned, scaled and moved object).  Prints one ``RESULT {json}`` line.

Each posed bone is checked on its own terms, against the reconstruction's world targets
(:func:`bridge.single.world_targets`): a bone of a segment points along it; the last bone of a
frame part (head, clavicle, foot) or of a chain (spine, neck and head) carries the part's rest
directions (the rig's own rest joints, or upright for the head) onto the reconstructed ones; a
part without keypoints keeps its rest pose (identity basis).  Joints read from the posed bones are
projected through the matched camera onto the markers.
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
from bpy_extras.object_utils import world_to_camera_view  # noqa: E402
from mathutils import Vector  # noqa: E402

out: dict = {"blender": bpy.app.version_string, "install": harness.install(zip_path, os.path.join(work, "user"))}
rig_io = harness.submodule("bridge.rig")
bonemap_io = harness.submodule("bridge.bonemap")
core_model = harness.submodule("core.model")
core_body = harness.submodule("core.rigging.body")
core_series = harness.submodule("core.series.sequence")
keypoints = harness.submodule("core.keypoints")
proportions = harness.submodule("core.rigging.proportions")
bake = harness.submodule("bridge.bake")
single = harness.submodule("bridge.single")
cli = harness.submodule("cli")
scene = bpy.context.scene
settings = scene.photo_pose
rng = np.random.default_rng(5)
LAYOUTS = ("taylor_human", "body25", "coco17", "mediapipe_pose")


def call(op, **kwargs):
    try:
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            return sorted(op(**kwargs)), ""
    except RuntimeError as exc:  # an operator's ERROR report
        return ["ERROR"], str(exc)


def angle(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return math.degrees(math.atan2(float(np.linalg.norm(np.cross(a, b))), float(a @ b)))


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
HUMAN = core_model.load_model("taylor_human")


def build_mixamo(name: str, size: float = 1.0, legs: float = 1.0):
    """A Mixamo-named armature: human proportions (taylor_human's rest joints) ``size`` times a
    1 m figure, its legs ``legs`` times as long; spine and neck chains, clavicles, hands, feet."""
    joints = {k: Vector(v) * size for k, v in rig_io.rest_positions(HUMAN, 1.0).items()}
    for side in ("left", "right"):     # shorter legs: knees and feet move up toward the hips
        hip, knee, foot = (joints[f"{side}_{j}"] for j in ("hip", "knee", "foot"))
        joints[f"{side}_knee"] = hip + (knee - hip) * legs
        joints[f"{side}_foot"] = joints[f"{side}_knee"] + (foot - knee) * legs
    up, fwd = Vector((0, 0, 1)), Vector((0, -1, 0))
    hc, sc = joints["hip_center"], joints["shoulder_center"]
    spine = sc - hc
    p = "mixamorig:"
    spec = [("Hips", None, hc, hc + 0.15 * spine, False), ("Spine", "Hips", hc + 0.15 * spine, hc + 0.5 * spine, True),
            ("Spine1", "Spine", hc + 0.5 * spine, hc + 0.8 * spine + 0.01 * size * fwd, True),
            ("Spine2", "Spine1", hc + 0.8 * spine + 0.01 * size * fwd, sc, True),
            ("Neck", "Spine2", sc, sc + 0.05 * size * up + 0.01 * size * fwd, True),
            ("Head", "Neck", sc + 0.05 * size * up + 0.01 * size * fwd, sc + 0.16 * size * up, True)]
    for side, s in (("Left", "left"), ("Right", "right")):
        spec += [(f"{side}Shoulder", "Spine2", sc + size * Vector((0, -0.01, -0.02)), joints[f"{s}_shoulder"], False),
                 (f"{side}Arm", f"{side}Shoulder", joints[f"{s}_shoulder"], joints[f"{s}_elbow"], False),
                 (f"{side}ForeArm", f"{side}Arm", joints[f"{s}_elbow"], joints[f"{s}_hand"], True),
                 (f"{side}Hand", f"{side}ForeArm", joints[f"{s}_hand"], joints[f"{s}_hand"] - 0.08 * size * up, True),
                 (f"{side}UpLeg", "Hips", joints[f"{s}_hip"], joints[f"{s}_knee"], False),
                 (f"{side}Leg", f"{side}UpLeg", joints[f"{s}_knee"], joints[f"{s}_foot"], True),
                 (f"{side}Foot", f"{side}Leg", joints[f"{s}_foot"], joints[f"{s}_foot"] + size * Vector((0, -0.1, -0.03)), True),
                 (f"{side}ToeBase", f"{side}Foot", joints[f"{s}_foot"] + size * Vector((0, -0.1, -0.03)),
                  joints[f"{s}_foot"] + size * Vector((0, -0.15, -0.03)), True)]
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
sized = {"0.5x": build_mixamo("Small", 0.5), "3x": build_mixamo("Giant", 3.0), "0.6x legs": build_mixamo("Stubby", 1.0, 0.6)}

# ---------------------------------------------------------------- keypoints of every layout
frame = sorted(f for f in os.listdir(walk) if f.endswith("_keypoints.json"))[12]
body25 = core_model.load_model("body25")
loaded = keypoints.load(os.path.join(walk, frame), model=body25, min_confidence=0.1)
walk_points = {name: [float(u), float(v)] for name, (u, v) in zip(body25.observed, loaded.points[0])
               if u == u}
RENAME = {"taylor_human": {"left_hand": "left_wrist", "right_hand": "right_wrist", "left_foot": "left_ankle",
                           "right_foot": "right_ankle"},
          "mediapipe_pose": {"left_foot_index": "left_big_toe", "right_foot_index": "right_big_toe"}}


def hand_points(at: dict) -> dict:
    """MediaPipe's pinky, index and thumb points for OpenPose pixels ``at`` (which have none): on
    from each forearm in the image."""
    out = {}
    for side in ("left", "right"):
        wrist, elbow = np.asarray(at[f"{side}_wrist"], float), np.asarray(at[f"{side}_elbow"], float)
        along = wrist - elbow
        across = np.array([-along[1], along[0]])
        for part, (a, b) in (("index", (0.33, 0.06)), ("pinky", (0.28, -0.06)), ("thumb", (0.30, 0.16))):
            out[f"{side}_{part}"] = wrist + a * along + b * across
    return out


def layout_file(name: str) -> str:
    """The walk's frame 12 in layout ``name`` (reconstruct-input JSON); taylor_human: the sample."""
    if name == "taylor_human":
        return sample
    model = core_model.load_model(name)
    rename = RENAME.get(name, {})
    points = {j: walk_points.get(rename.get(j, j)) for j in model.observed}
    if "left_index" in points:
        points.update({k: v.tolist() for k, v in hand_points(walk_points).items()})
    path = os.path.join(work, f"{name}.json")
    json.dump({"model": name, "image_size": [480, 480], "points": points}, open(path, "w"))
    return path


def world_rotation(rig, matrix):
    return np.array((rig.matrix_world @ matrix).to_quaternion().to_matrix())


def part_errors(rig, model, bone_map, world: dict) -> dict:
    """The posed ``rig`` against world joint targets ``world`` (name -> position), part by part."""
    bpy.context.view_layer.update()
    parts = core_body.body(model)
    targets = {k: np.array(v, dtype=float) for k, v in world.items()}
    for name, (p, q) in parts.derived.items():
        targets[name] = (targets[p] + targets[q]) / 2
    rest = {k: np.array(rig.matrix_world.to_3x3() @ Vector(v)) for k, v in bonemap_io.rest_joints(rig, model, bone_map).items()}
    roles = parts.roles
    words = core_body.body_frame(rest[roles["shoulder_center"]] - rest[roles["hip_center"]],
                                 rest[roles["left_hip"]] - rest[roles["right_hip"]])
    report = {"point_deg": 0.0, "frame_deg": 0.0, "rest_ok": True, "driven": [], "at_rest": []}
    for part_name in bone_map.bones:
        part = parts.parts[part_name]
        bones = bone_map.bones_of(part_name)
        last = rig.pose.bones[bones[-1]]
        if part.kind == core_body.REST:
            report["at_rest"].append(part_name)
            report["rest_ok"] &= all(np.allclose(tuple(rig.pose.bones[b].rotation_quaternion), (1, 0, 0, 0), atol=1e-6)
                                     for b in bones)
            continue
        report["driven"].append(part_name)
        want = targets[part.b] - targets[part.a]
        if part.kind == core_body.POINT and len(bones) == 1:
            got = np.array(rig.matrix_world @ last.tail) - np.array(rig.matrix_world @ last.head)
            report["point_deg"] = max(report["point_deg"], angle(got, want))
            continue
        delta = world_rotation(rig, last.matrix) @ world_rotation(rig, last.bone.matrix_local).T
        first_rest = world_rotation(rig, rig.data.bones[bones[0]].matrix_local)
        rest_dir = (first_rest[:, 1] if part.rest == "bone" else
                    words[part.rest] if part.rest != "rig" else rest[part.b] - rest[part.a])
        report["frame_deg"] = max(report["frame_deg"], angle(delta @ rest_dir, want))
        if part.ref is not None:
            rest_ref = words[part.rest_ref] if part.rest_ref != "rig" else rest[part.ref[1]] - rest[part.ref[0]]
            got_ref, want_ref = delta @ rest_ref, targets[part.ref[1]] - targets[part.ref[0]]
            axis = want / np.linalg.norm(want)
            flat = want_ref - (want_ref @ axis) * axis
            if np.linalg.norm(flat) > 1e-6 * max(np.linalg.norm(want_ref), 1e-12):   # else no twist to follow
                report["frame_deg"] = max(report["frame_deg"], angle(got_ref - (got_ref @ axis) * axis, flat))
    return report


def check(fig, rig) -> dict:
    """Per kind of part, the worst error of the posed rig against the reconstruction (see the module
    docstring), and the joints' reprojection onto the markers (px)."""
    model, world = single.world_targets(fig)
    bone_map = bonemap_io.driving_map(fig, rig, model)
    report = part_errors(rig, model, bone_map, world)
    width, height = fig.photo.data.size
    posed = bonemap_io.posed_joints(rig, model, bone_map)
    markers = {name: single.photo_io.local_to_pixel(fig.photo, m.location)
               for name, m in single.photo_io.markers(fig.photo).items()}
    errors = {}
    for name, point in posed.items():
        if name in markers:
            p = world_to_camera_view(scene, fig.camera, Vector(point))
            errors[name] = float(np.abs(np.array([p.x * width, (1 - p.y) * height]) - np.array(markers[name])).max())
    report["reprojection_px"] = max(errors.values())
    report["upper_body_px"] = max(v for k, v in errors.items() if not any(w in k for w in ("knee", "foot", "ankle")))
    report["legs_px"] = max((v for k, v in errors.items() if any(w in k for w in ("knee", "foot", "ankle"))), default=0.0)
    return report


# ---------------------------------------------------------------- every layout onto every rig
photo_path = harness.make_photo(os.path.join(work, "photo.png"), 640, 640)
walk_photo = harness.make_photo(os.path.join(work, "walk.png"), 480, 480)
rigs = {"rigify_metarig": metarig, "rigify_generated": rigify_rig, "mixamo": mixamo}
out["layouts"] = {}
for index, name in enumerate(LAYOUTS):
    entry = {"add_photo": call(bpy.ops.photo_pose.add_photo, filepath=photo_path if name == "taylor_human" else walk_photo)}
    fig = settings.figures[settings.figure_index]
    fig.model = name
    entry["import"] = call(bpy.ops.photo_pose.import_keypoints, filepath=layout_file(name))
    entry["auto_near"] = call(bpy.ops.photo_pose.auto_near_ends)
    entry["create_rig"] = call(bpy.ops.photo_pose.create_rig)
    own = fig.rig
    for key, rig in [("generated", own)] + list(rigs.items()):
        if rig is None:
            continue
        fig.rig = rig
        got = {"auto_map": call(bpy.ops.photo_pose.auto_map)}
        got["family"] = fig.map_family
        got["bones"] = {item.segment: item.bone for item in fig.bone_map if item.bone}
        got["chains"] = {item.segment: item.chain for item in fig.bone_map if item.chain}
        got["root"] = fig.map_root
        got["warnings"] = list(fig.get("rig_warnings", []))
        got["status"] = fig.status
        got.update(check(fig, rig))
        s0 = fig.s
        fig.s = 1.2 * s0       # the live slider re-poses the mapped rig too
        slider = check(fig, rig)
        got["slider_deg"] = max(slider["point_deg"], slider["frame_deg"])
        fig.s = s0
        entry[key] = got
    if name == "taylor_human":
        pose_before = {k: {b.name: tuple(b.rotation_quaternion) for b in r.pose.bones} for k, r in rigs.items() if r}
    out["layouts"][name] = entry

# characters of other sizes and proportions stay in register (taylor_human's photo)
settings.figure_index = 0
fig = settings.figures[0]
out["sizes"] = {}
for key, rig in [("1x", mixamo)] + list(sized.items()):
    fig.rig = rig
    got = {"auto_map": call(bpy.ops.photo_pose.auto_map), "height": fig.height, "rig_size": fig.get("rig_size", "")}
    got.update(check(fig, rig))
    out["sizes"][key] = got

# ---------------------------------------------------------------- presets
fig.rig = mixamo
call(bpy.ops.photo_pose.auto_map)
saved = {item.segment: (item.bone, item.chain) for item in fig.bone_map}
out["save_map"] = call(bpy.ops.photo_pose.save_map, name="knight")
folder = bpy.utils.extension_path_user(harness.MODULE, path="maps")
preset = os.path.join(folder, "knight.json")
out["preset_in_user_folder"] = os.path.isfile(preset) and os.path.realpath(folder).startswith(
    os.path.realpath(os.path.join(work, "user")))
out["preset_spine"] = json.load(open(preset))["bones"].get("spine")
out["bad_name"] = call(bpy.ops.photo_pose.save_map, name="../escape")
out["clear_map"] = call(bpy.ops.photo_pose.clear_map)
out["cleared"] = not bonemap_io.has_map(fig)
out["load_map"] = call(bpy.ops.photo_pose.load_map, filepath=preset)
out["round_trip"] = {item.segment: (item.bone, item.chain) for item in fig.bone_map} == saved \
    and fig.map_root == "mixamorig:Hips"
data = json.load(open(preset))
data["bones"]["left_forearm"] = "mixamorig:LeftElbow"
data["bones"]["right_thigh"] = "mixamorig:RightThigh"
bad = os.path.join(work, "bad_map.json")
json.dump(data, open(bad, "w"))
pose_before = [tuple(pb.rotation_quaternion) for pb in mixamo.pose.bones]
out["missing_bones"] = call(bpy.ops.photo_pose.load_map, filepath=bad)
out["missing_unchanged"] = ({item.segment: (item.bone, item.chain) for item in fig.bone_map} == saved
                            and [tuple(pb.rotation_quaternion) for pb in mixamo.pose.bones] == pose_before)
# a chain whose bones are not parent and child is refused, naming them
spine_item = next(item for item in fig.bone_map if item.segment == "spine")
spine_item.chain = "mixamorig:Spine2, mixamorig:Spine1"
out["bad_chain_status"] = fig.status
spine_item.chain = "mixamorig:Spine1, mixamorig:Spine2"
out["good_chain_status"] = fig.status

# ---------------------------------------------------------------- warnings
fig.rig = mixamo
con = mixamo.pose.bones["mixamorig:LeftForeArm"].constraints.new("COPY_ROTATION")
con.target = metarig
con.subtarget = "spine"
mixamo.scale = (1.8, 1.8, 1.0)
out["warn_map"] = call(bpy.ops.photo_pose.auto_map)
out["warnings"] = list(fig.get("rig_warnings", []))
mixamo.pose.bones["mixamorig:LeftForeArm"].constraints.remove(con)
mixamo.scale = (1.8, 1.8, 1.8)
call(bpy.ops.photo_pose.auto_map)

# Create Rig on a figure mapped to a character: the new humanoid drives itself, the old map goes
out["recreate"] = call(bpy.ops.photo_pose.create_rig)
out["recreated"] = {"map_cleared": not len(fig.bone_map), "status": fig.status,
                    "humanoid": fig.rig.get("photo_pose_layout") == "humanoid", "in_register": check(fig, fig.rig)["reprojection_px"]}
fig.rig = mixamo
call(bpy.ops.photo_pose.auto_map)

# the panel's draw code with a map (bpy as a module never draws)
import fake_layout  # noqa: E402

try:
    drawn = fake_layout.draw_panel(getattr(bpy.types, "PHOTOPOSE_PT_main"))
    out["panel"] = {"ok": True, "searches": sum(1 for c in drawn if c[0] == "search"),
                    "labels": [c[1] for c in drawn if c[0] == "label"],
                    "operators": sorted({c[1] for c in drawn if c[0] == "operator"})}
except Exception as exc:  # noqa: BLE001 - reported to the test
    out["panel"] = {"ok": False, "error": f"{type(exc).__name__}: {exc}"}


# ---------------------------------------------------------------- a series through --map
def series_errors(rig, model, bone_map, height, source) -> dict:
    """Worst part errors over the keyed frames of a batch run (every 5th frame)."""
    loaded = keypoints.load(source, model=model, min_confidence=0.1)
    # the batch's default: the subject's lengths estimated from the series (the preset where weak)
    estimated = proportions.estimate_series(model, loaded.points).model(model)
    result = core_series.reconstruct_series(estimated, loaded.points, loaded.frames)
    world = bake.targets(model, result, bake.Stage(height))
    frames = 1 + (result.frames - result.frames[0])
    worst = {"point_deg": 0.0, "frame_deg": 0.0, "rest_ok": True}
    for i in range(0, len(frames), 5):
        scene.frame_set(int(frames[i]))
        got = part_errors(rig, model, bone_map, dict(zip(model.joints, world[i])))
        worst = {"point_deg": max(worst["point_deg"], got["point_deg"]),
                 "frame_deg": max(worst["frame_deg"], got["frame_deg"]), "rest_ok": worst["rest_ok"] and got["rest_ok"]}
    return worst


def mediapipe_csv() -> str:
    """The walk as a plain CSV in mediapipe_pose's joints (OpenPose has no hand points: they are
    put on from the forearm in the image, as for the single photo)."""
    model = core_model.load_model("mediapipe_pose")
    seq = keypoints.load(walk, model=body25, min_confidence=0.1)
    rename = RENAME["mediapipe_pose"]
    rows = ["frame,joint,u,v"]
    for f, frame in enumerate(seq.frames):
        at = {n: seq.points[f, i] for i, n in enumerate(body25.observed)}
        at.update(hand_points(at))
        for name in model.observed:
            u, v = at[rename.get(name, name)]
            rows.append(f"{int(frame)},{name},{'' if u != u else f'{u:.3f}'},{'' if v != v else f'{v:.3f}'}")
    path = os.path.join(work, "walk_mediapipe.csv")
    open(path, "w").write("\n".join(rows) + "\n")
    return path


blend = os.path.join(work, "walk_mapped.blend")
series = {}
walk_csv = mediapipe_csv()
for key, rig, source, model_name in (("mixamo", mixamo, preset, "taylor_human"),
                                     ("rigify_generated", rigify_rig, "auto", "taylor_human"),
                                     ("metarig_body25", metarig, "auto", "body25"),
                                     ("mixamo_body25", mixamo, "auto", "body25"),
                                     ("rigify_generated_coco17", rigify_rig, "auto", "coco17"),
                                     ("metarig_mediapipe", metarig, "auto", "mediapipe_pose")):
    if rig is None:
        continue
    err = io.StringIO()
    frames_in = walk_csv if model_name == "mediapipe_pose" else walk
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = cli.main(["batch", "--keypoints", frames_in, "--model", model_name, "--rig", rig.name,
                         "--map", source, "--out", blend, "--quiet"])
    entry = {"code": code, "stderr": err.getvalue()[-800:]}
    if code == 0:
        model = core_model.load_model(model_name)
        bone_map = bonemap_io.detect(rig, model).map if source == "auto" else \
            harness.submodule("core.rigging.bonemap").load(source, model)
        keyed = harness.submodule("bridge.anim").keyed_frames(rig)
        entry.update(series_errors(rig, model, bone_map, bonemap_io.rig_height(rig, model, bone_map), frames_in),
                     keyed=sorted({path.split('"')[1] for path, _ in keyed}),
                     keys_per_curve=sorted({len(v) for v in keyed.values()}))
    series[key] = entry
# a constraint that fights the pose is reported by the batch too
con = mixamo.pose.bones["mixamorig:LeftForeArm"].constraints.new("COPY_ROTATION")
con.target = metarig
con.subtarget = "spine"
err = io.StringIO()
with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
    series["constraint_code"] = cli.main(["batch", "--keypoints", walk, "--model", "taylor_human", "--rig", mixamo.name,
                                          "--map", preset, "--out", blend, "--quiet"])
series["constraint_stderr"] = err.getvalue()
mixamo.pose.bones["mixamorig:LeftForeArm"].constraints.remove(con)
# --map auto: a rig missing only its head goes on, warned; one missing a forearm is refused
for key, missing in (("headless", ("Head", "Neck")), ("armless", ("RightForeArm", "RightHand"))):
    rig = build_mixamo(key.title())
    bpy.context.view_layer.objects.active = rig
    bpy.ops.object.mode_set(mode="EDIT")
    for bone in missing:
        rig.data.edit_bones.remove(rig.data.edit_bones["mixamorig:" + bone])
    bpy.ops.object.mode_set(mode="OBJECT")
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = cli.main(["batch", "--keypoints", walk, "--model", "body25", "--rig", rig.name,
                         "--map", "auto", "--out", blend, "--quiet"])
    series[key] = {"code": code, "stderr": err.getvalue()[-800:]}
out["series"] = series
print("RESULT " + json.dumps(out))
sys.stdout.flush()
# bpy 4.2.0 crashes (SIGSEGV) while tearing Python down after a Rigify generation; everything
# above has run and been reported, so leave without the teardown.
os._exit(0)
