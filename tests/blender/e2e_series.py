"""The photo-series workflow inside Blender (bpy as a module or ``blender -b --python``).

``e2e_series.py ZIP USER_DIR SAMPLE_DIR OUT_DIR`` where SAMPLE_DIR is ``samples/walk``
(OpenPose BODY_25 files, rendered photos and ``truth.json``).  Prints one
``RESULT {json}`` line with everything the pytest side asserts on:

* the batch command (``cli.main``) -> .blend, BVH, FBX; keys per curve; bone
  directions against the reconstruction; accuracy against the truth;
* baking again replaces keys instead of duplicating them;
* bad input -> exit 2 with a message naming the file / option, scene unchanged;
* a cancelled batch -> exit 130, nothing written, scene unchanged;
* the UI path: add photo, import the folder of keypoints, scrub (markers follow),
  flip a near end on a frame (an override that survives Solve & Bake), export.
"""

from __future__ import annotations

import contextlib
import glob
import io
import json
import os
import stat
import sys

sys.path[:0] = [os.path.dirname(os.path.abspath(__file__)),  # the scripts beside this one
                os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, os.pardir, "bench")]  # harness
from harness import args, install, isolate, submodule

zip_path, user_dir, sample_dir, out_dir = (os.path.abspath(a) for a in args()[:4])
isolate(user_dir)

import bpy  # noqa: E402
import numpy as np  # noqa: E402

report: dict = {"version": bpy.app.version_string}
report["install"] = install(zip_path, user_dir)
cli = submodule("cli")
anim = submodule("bridge.anim")
bake = submodule("bridge.bake")
series = submodule("bridge.series")
core_model = submodule("core.model")
core_series = submodule("core.series.sequence")
keypoints = submodule("core.keypoints")
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, os.pardir))
from bench import bvh as bvh_io, evaluate  # noqa: E402  (the repository's evaluation code: not in the zip)
posing = submodule("core.rigging.posing")
bonemap_io = submodule("bridge.bonemap")
model = core_model.load_model("taylor_human")
truth = json.load(open(os.path.join(sample_dir, "truth.json")))
files = sorted(glob.glob(os.path.join(sample_dir, "*_keypoints.json")))


def scene_state() -> dict:
    return {"objects": sorted(o.name for o in bpy.data.objects), "actions": sorted(a.name for a in bpy.data.actions)}


def keys_of(rig) -> dict:
    return {f"{path}[{i}]": frames.tolist() for (path, i), frames in anim.keyed_frames(rig).items()}


def bone_direction_error(rig, frames, result, every=6) -> float:
    """Largest angle (degrees) between a posed bone and its reconstructed segment, over frames."""
    worst = 0.0
    stage = bake.Stage(1.75)
    world = bake.targets(model, result, stage)
    for i in range(0, len(frames), every):
        bpy.context.scene.frame_set(int(frames[i]))
        joints = bonemap_io.posed_joints(rig, model)    # read from the humanoid's bones
        for k, seg in enumerate(model.tree):
            got = joints[seg.b] - joints[seg.a]
            want = world[i, model.seg_b[k]] - world[i, model.seg_a[k]]
            c = float(got @ want / np.linalg.norm(got) / np.linalg.norm(want))
            worst = max(worst, float(np.degrees(np.arccos(np.clip(c, -1, 1)))))
    return worst


# ---------------------------------------------------------------- the batch command
before = scene_state()
blend, bvh, fbx = (os.path.join(out_dir, n) for n in ("walk.blend", "walk.bvh", "walk.fbx"))
lines: list = []
summary = io.StringIO()
with contextlib.redirect_stdout(summary):
    code = cli.main(["batch", "--keypoints", sample_dir, "--model", "taylor_human", "--fps", "24",
                     "--out", blend, "--bvh", bvh, "--fbx", fbx, "--quiet"])
sys.stdout.write(summary.getvalue())
report["batch_code"] = code
report["batch_summary"] = next((line for line in summary.getvalue().splitlines() if "photo_pose: done:" in line), "")
report["batch_stdout"] = summary.getvalue()[-2000:]
report["batch_files"] = [os.path.isfile(p) and os.path.getsize(p) > 0 for p in (blend, bvh, fbx)]
rig = bpy.data.objects["PhotoPoseRig"]
keys = keys_of(rig)
report["curves"] = len(keys)
report["keys_per_curve"] = sorted({len(v) for v in keys.values()})
report["key_frames"] = [min(min(v) for v in keys.values()), max(max(v) for v in keys.values())]
report["fps"] = bpy.context.scene.render.fps

# the exported BVH says what the rig does: angles between bone directions (free of the file's axes,
# units and of the translations it leaves out) at a few frames, read back by the project's reader
motion = bvh_io.read_bvh(bvh)
BONES = {"left_thigh": "left_foreleg", "right_thigh": "right_foreleg", "left_foreleg": "left_foot",
         "spine": "neck", "left_upper_arm": "left_forearm", "left_forearm": "left_hand"}
PAIRS = [("left_thigh", "right_thigh"), ("left_thigh", "spine"), ("left_upper_arm", "spine"),
         ("left_thigh", "left_foreleg"), ("left_upper_arm", "left_forearm")]


def angle(a, b):
    return float(np.degrees(np.arctan2(np.linalg.norm(np.cross(a, b)), a @ b)))


worst_bvh = 0.0
for frame in (1, 13, 30):
    p = motion.positions[frame - 1]
    in_file = {k: p[motion.index(v)] - p[motion.index(k)] for k, v in BONES.items()}
    bpy.context.scene.frame_set(frame)
    pb = rig.pose.bones
    in_rig = {k: np.array(rig.matrix_world @ pb[v].head) - np.array(rig.matrix_world @ pb[k].head)
              for k, v in BONES.items()}
    worst_bvh = max(worst_bvh, *(abs(angle(in_file[a], in_file[b]) - angle(in_rig[a], in_rig[b])) for a, b in PAIRS))
report["bvh_frames"] = motion.frames
report["bvh_vs_rig_deg"] = worst_bvh
report["bvh_root"] = motion.names[0]
report["bvh_roots"] = sum(1 for q in motion.parents if q < 0)
report["bvh_position_channels"] = [motion.names[j] for j, ch in enumerate(motion.channels)
                                   if any(c.endswith("position") for c in ch)]
report["bvh_parents"] = {n: (motion.names[q] if q >= 0 else None) for n, q in zip(motion.names, motion.parents)}


def imported_vs_rig(path: str, kind: str) -> float:
    """Read an exported file back with Blender's own importer; the worst difference (degrees) of
    the angles between bone directions, imported armature against the keyed rig."""
    before = set(bpy.data.objects)
    with contextlib.redirect_stdout(io.StringIO()):
        if kind == "BVH":
            bpy.ops.import_anim.bvh(filepath=path, rotate_mode="NATIVE")
        else:
            bpy.ops.import_scene.fbx(filepath=path, anim_offset=0.0)   # its default shifts keys by a frame
    arm = next(o for o in set(bpy.data.objects) - before if o.type == "ARMATURE")
    worst = 0.0
    for frame in (1, 13, 30):
        bpy.context.scene.frame_set(frame)
        heads = {}
        for owner in (arm, rig):
            pb = owner.pose.bones
            heads[owner.name] = {k: np.array(owner.matrix_world @ pb[v].head) - np.array(owner.matrix_world @ pb[k].head)
                                 for k, v in BONES.items()}
        a, b = heads[arm.name], heads[rig.name]
        worst = max(worst, *(abs(angle(a[x], a[y]) - angle(b[x], b[y])) for x, y in PAIRS))
    for obj in set(bpy.data.objects) - before:
        bpy.data.objects.remove(obj)
    return worst


report["bvh_imported_vs_rig_deg"] = imported_vs_rig(bvh, "BVH")
report["fbx_imported_vs_rig_deg"] = imported_vs_rig(fbx, "FBX")

loaded = keypoints.load(sample_dir, model=model, min_confidence=0.1)
# the batch's own pipeline (the subject's lengths estimated from the series, as the batch keys them)
result = submodule("core.series.progress").run(bake.solve_steps(
    bake.SeriesSettings(model, loaded.frames, loaded.points, loaded.confidence)))
frames = 1 + (result.frames - result.frames[0])
report["direction_error_deg"] = bone_direction_error(rig, frames, result)
# quaternion keys are sign-continuous
curves = anim.keys(rig)
worst_dot = 1.0
for path in sorted({p for p, _ in curves if p.endswith(".rotation_quaternion")}):
    q = np.stack([curves[(path, i)][:, 1] for i in range(4)], -1)
    worst_dot = min(worst_dot, float((q[1:] * q[:-1]).sum(-1).min()))
report["worst_quaternion_dot"] = worst_dot


def worst_dot_of(rig) -> float:
    curves = anim.keys(rig)
    worst = 1.0
    for path in sorted({p for p, _ in curves if p.endswith(".rotation_quaternion")}):
        q = np.stack([curves[(path, i)][:, 1] for i in range(4)], -1)
        worst = min(worst, float((q[1:] * q[:-1]).sum(-1).min()))
    return worst


# a solved series with a NaN joint is refused before the rig is made: no NaN ever reaches a key
import dataclasses  # noqa: E402

nan_joints = result.joints.copy()
nan_joints[7, 3, 1] = np.nan
objects_before = sorted(o.name for o in bpy.data.objects)
try:
    bake.bake_solved(bpy.context, bake.SeriesSettings(model, loaded.frames, loaded.points, loaded.confidence,
                                                      rig_name="NaNRig"),
                     dataclasses.replace(result, joints=nan_joints))
    report["nan_refused"] = "baked"
except submodule("core.errors").InputError as exc:
    report["nan_refused"] = str(exc)
report["nan_scene_unchanged"] = sorted(o.name for o in bpy.data.objects) == objects_before
# and a NaN world target is refused by the posing before any key is written
nan_rig = submodule("bridge.rig").create_rig(bpy.context, model, 1.75, "NaNTargets")
nan_world = bake.targets(model, result, bake.Stage(1.75))[:5].copy()
nan_world[2, 4] = np.nan
try:
    bake.bake(nan_rig, model, np.arange(1, 6), nan_world)
    report["nan_targets_refused"] = "baked"
except submodule("core.errors").InputError as exc:
    report["nan_targets_refused"] = str(exc)
report["nan_targets_unkeyed"] = nan_rig.animation_data is None or nan_rig.animation_data.action is None
nan_armature = nan_rig.data
bpy.data.objects.remove(nan_rig)
bpy.data.armatures.remove(nan_armature)

# a figure turning a whole circle on the spot (the walk's first pose, 10 degrees a frame about the
# vertical through its root): every bone turns past 180 degrees, where raw quaternions (w >= 0)
# change sign; the baked keys must not (Blender would swing the bone back the long way)
rig_io = submodule("bridge.rig")
turned = bake.targets(model, result, bake.Stage(1.75))[:1]
root = turned[0, model.joint_index(model.root)]
angles = np.radians(10.0 * np.arange(37))
spin = np.stack([np.stack([np.cos(angles), -np.sin(angles), 0 * angles], -1),
                 np.stack([np.sin(angles), np.cos(angles), 0 * angles], -1),
                 np.stack([0 * angles, 0 * angles, 1 + 0 * angles], -1)], -2)      # (F, 3, 3) about z
spun = np.einsum("fij,fkj->fki", spin, np.repeat(turned - root, len(angles), 0)) + root
spinner = rig_io.create_rig(bpy.context, model, 1.75, "Spinner")
bake.bake(spinner, model, np.arange(1, len(angles) + 1), spun)
report["spin_worst_quaternion_dot"] = worst_dot_of(spinner)
spin_action, spin_armature = spinner.animation_data.action, spinner.data
bpy.data.objects.remove(spinner)
bpy.data.armatures.remove(spin_armature)
if spin_action is not None and spin_action.users == 0:
    bpy.data.actions.remove(spin_action)
report["inferred"] = [model.joints[j] for j in np.flatnonzero(result.inferred.any(0))]
report["uncertain_frames"] = len({f.frame for f in result.flags if f.kind == "uncertain"})
report["flagged_frames"] = len(result.flagged_frames())

# accuracy against the truth: per frame, similarity-aligned RMS over the observed joints
per_frame = {int(entry["frame"]): entry for entry in truth["per_frame"]}
rms = []
for i, number in enumerate(result.frames):
    cam = per_frame[int(number)]["joints_camera"]
    want = np.array([cam[n] for n in model.observed])
    got = result.joints[i, :len(model.observed)] * truth["metres_per_model_unit"]
    rms.append(float(evaluate.rms(evaluate.align_similarity(got, want), want)))
report["rms_cm"] = 100 * float(np.mean(rms))
true_near = np.array([[per_frame[int(n)]["near"][seg.name] == seg.b for seg in model.tree] for n in result.frames])
report["near_accuracy"] = float((true_near == result.near).mean())

# ---------------------------------------------------------------- root motion, ground, smoothing
def lowest_and_root(rig, frames_):
    low, root = [], []
    for frame in frames_:
        bpy.context.scene.frame_set(int(frame))
        points = [rig.matrix_world @ pb.head for pb in rig.pose.bones] + [rig.matrix_world @ pb.tail for pb in rig.pose.bones]
        low.append(min(p.z for p in points))
        hips = rig.pose.bones["hips"]
        root.append(list(rig.matrix_world @ hips.head))
    return np.array(low), np.array(root)


variants = {}
for name, extra in (("free", []), ("ground", ["--ground"]), ("fixed", ["--no-root-motion"]),
                    ("smooth", ["--smooth", "2"])):
    bpy.ops.wm.read_homefile(use_empty=True)
    code = cli.main(["batch", "--keypoints", sample_dir, "--model", "taylor_human", "--out",
                     os.path.join(out_dir, f"{name}.blend"), "--quiet"] + extra)
    low, root = lowest_and_root(bpy.data.objects["PhotoPoseRig"], range(1, 49, 4))
    variants[name] = {"code": code, "low": low.tolist(), "root": root.tolist()}
report["variants"] = variants
bpy.ops.wm.open_mainfile(filepath=blend)
rig = bpy.data.objects["PhotoPoseRig"]

# ---------------------------------------------------------------- bake again: replaced, not duplicated
code2 = cli.main(["batch", "--keypoints", sample_dir, "--model", "taylor_human", "--rig", "PhotoPoseRig",
                  "--out", blend, "--quiet"])
report["rebake_code"] = code2
report["rebake_keys_per_curve"] = sorted({len(v) for v in keys_of(rig).values()})
report["rebake_rigs"] = sorted(o.name for o in bpy.data.objects if o.type == "ARMATURE")

# ---------------------------------------------------------------- bad input leaves the scene alone
before = scene_state()
keys_before = keys_of(rig)
bad = os.path.join(out_dir, "bad")
os.makedirs(bad, exist_ok=True)
for f in files[:3]:
    with open(f) as src, open(os.path.join(bad, os.path.basename(f)), "w") as dst:
        dst.write(src.read())
with open(os.path.join(bad, os.path.basename(files[1])), "w") as dst:
    dst.write('{"version": 1.3, "people": [{"pose_keypoints_2d": [1, 2, ')  # truncated
import io  # noqa: E402
import contextlib  # noqa: E402

cases = {
    "truncated": ["batch", "--keypoints", bad, "--model", "taylor_human", "--out", blend, "--quiet"],
    "missing": ["batch", "--keypoints", os.path.join(out_dir, "nowhere"), "--out", blend, "--quiet"],
    "bad_model": ["batch", "--keypoints", sample_dir, "--model", "octopus", "--out", blend, "--quiet"],
    "bad_rig": ["batch", "--keypoints", sample_dir, "--rig", "Nope", "--out", blend, "--quiet"],
    "bad_out": ["batch", "--keypoints", sample_dir, "--out", os.path.join(out_dir, "no", "x.blend"), "--quiet"],
    "bad_option": ["batch", "--keypoints", sample_dir, "--out", blend, "--frobnicate"],
    "bad_scale": ["batch", "--keypoints", sample_dir, "--model", "taylor_human", "--scale", "0.001",
                  "--out", blend, "--quiet"],
}
report["bad"] = {}
for name, argv in cases.items():
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        status = cli.main(argv)
    report["bad"][name] = [status, err.getvalue().strip().splitlines()[-1] if err.getvalue().strip() else ""]
skip_err = io.StringIO()
with contextlib.redirect_stderr(skip_err):
    report["skip_code"] = cli.main(["batch", "--keypoints", bad, "--model", "taylor_human", "--on-error", "skip",
                                    "--out", os.path.join(out_dir, "skip.blend"), "--quiet",
                                    "--rig", "PhotoPoseRig"])
report["skip_stderr"] = skip_err.getvalue()
keys_after_skip = keys_of(rig)
# the skip run re-baked scene frames 1 and 3 (frame 2's file was bad): keys of that range are
# replaced, every key outside it survives
report["rebaked_range"] = sorted({f for v in keys_after_skip.values() for f in v if f <= 3})
report["keys_kept_outside_range"] = all(
    [f for f in keys_before[c] if f > 3] == [f for f in keys_after_skip[c] if f > 3] for c in keys_before)


# ------------------------------------------------- refused options, every output requested: no side effect
def full_state() -> dict:
    """What a refused batch must leave exactly as it was: objects (with their transforms), actions,
    every rig's keys, the scene's frames and rate, and the counts of Blender's data."""
    scene = bpy.context.scene
    return {"objects": {o.name: [round(v, 9) for row in o.matrix_world for v in row] for o in bpy.data.objects},
            "actions": sorted(a.name for a in bpy.data.actions),
            "keys": {o.name: keys_of(o) for o in bpy.data.objects if o.type == "ARMATURE"},
            "scene": [scene.frame_start, scene.frame_end, scene.frame_current, scene.render.fps],
            "data": {name: len(getattr(bpy.data, name)) for name in
                     ("objects", "armatures", "actions", "images", "cameras", "meshes", "collections", "scenes")}}


def folder_state(folder: str) -> dict:
    return {name: open(os.path.join(folder, name), "rb").read() for name in sorted(os.listdir(folder))}


refused_dir = os.path.join(out_dir, "refused")
os.makedirs(refused_dir, exist_ok=True)
outputs = {"--out": os.path.join(refused_dir, "walk.blend"), "--bvh": os.path.join(refused_dir, "walk.bvh"),
           "--fbx": os.path.join(refused_dir, "walk.fbx")}
for flag, path in outputs.items():
    with open(path, "wb") as f:
        f.write(f"the user's earlier {flag} file\n".encode())
every_output = [arg for flag, path in outputs.items() for arg in (flag, path)]
refusals = {   # name -> (extra options, the option the one error line must name)
    "step_zero": (["--step", "0"], "--step"),
    "step_huge": (["--step", "1000000000"], "--step"),
    "frame_start_huge": (["--frame-start", "99999999999"], "--frame-start"),
    "frame_start_negative": (["--frame-start", "-5"], "--frame-start"),
    "height_negative": (["--height", "-1"], "--height"),
    "height_nan": (["--height", "nan"], "--height"),
    "height_huge": (["--height", "1e300"], "--height"),
    "height_tiny": (["--height", "1e-300"], "--height"),
    "smooth_nan": (["--smooth", "nan"], "--smooth"),
    "smooth_negative": (["--smooth", "-1"], "--smooth"),
    "smooth_huge": (["--smooth", "1e300"], "--smooth"),
    "continuity_nan": (["--continuity", "nan"], "--continuity"),
    "fps_zero": (["--fps", "0"], "--fps"),
    "scale_below_s_min": (["--scale", "0.001"], "below s_min"),
    "scale_word": (["--scale", "fast"], "--scale 'fast'"),
    "map_without_rig": (["--map", "auto"], "--map"),
    "box_without_photos": (["--box", "1,2,3,4"], "--box"),
    "lens_unknown": (["--lens", "wide"], "--lens"),
    "focal_zero": (["--focal", "0"], "--focal"),
    "min_confidence_above_1": (["--min-confidence", "2"], "--min-confidence"),
    "min_confidence_negative": (["--min-confidence", "-1"], "--min-confidence"),
    "image_size_zero": (["--image-size", "0x480"], "--image-size"),
}
state_before, files_before = full_state(), folder_state(refused_dir)
report["refused"] = {}
for name, (extra, names) in refusals.items():
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        status = cli.main(["batch", "--keypoints", sample_dir, "--model", "taylor_human", "--quiet"]
                          + every_output + extra)
    lines = err.getvalue().strip().splitlines()
    report["refused"][name] = {
        "code": status, "names": names, "lines": lines[-3:],
        "files_unchanged": folder_state(refused_dir) == files_before,   # byte-identical, nothing new
        "scene_unchanged": full_state() == state_before}

# outputs that are an input, each other, or no plain file: refused before anything is read or written
kp_dir = os.path.join(out_dir, "refused_inputs")
os.makedirs(kp_dir, exist_ok=True)
for f in files[:4]:
    with open(f, "rb") as src, open(os.path.join(kp_dir, os.path.basename(f)), "wb") as dst:
        dst.write(src.read())
kp_file = os.path.join(kp_dir, os.path.basename(files[0]))
os.symlink(outputs["--out"], os.path.join(refused_dir, "link.blend"))
os.mkfifo(os.path.join(refused_dir, "fifo.blend"))
base = ["batch", "--model", "taylor_human", "--quiet"]
mediapipe_file = os.path.join(out_dir, "pose_0001.json")      # normalised landmarks, no image size
with open(mediapipe_file, "w") as f:
    json.dump({"landmarks": [{"x": 0.4 + 0.005 * k, "y": 0.2 + 0.02 * k, "z": 0.0, "visibility": 0.9}
                             for k in range(33)]}, f)
path_refusals = {   # name -> (argv, what the one error line must say)
    "out_is_the_keypoint_file": (base + ["--keypoints", kp_file, "--out", kp_file], "is an input of this batch"),
    "bvh_is_a_keypoint_file_of_the_folder": (base + ["--keypoints", kp_dir, "--out", outputs["--out"],
                                                     "--bvh", kp_file], "is an input of this batch"),
    "bvh_is_the_out": (base + ["--keypoints", kp_dir, "--out", outputs["--out"], "--bvh", outputs["--out"]],
                       "each output needs its own file"),
    "fbx_is_the_bvh": (base + ["--keypoints", kp_dir] + every_output[:4] + ["--fbx", outputs["--bvh"]],
                       "each output needs its own file"),
    "out_is_a_folder": (base + ["--keypoints", kp_dir, "--out", refused_dir], "is a folder"),
    "out_is_empty": (base + ["--keypoints", kp_dir, "--out", ""], "a file name is needed"),
    "out_is_a_symlink": (base + ["--keypoints", kp_dir, "--out", os.path.join(refused_dir, "link.blend")],
                         "symbolic link"),
    "out_is_a_fifo": (base + ["--keypoints", kp_dir, "--out", os.path.join(refused_dir, "fifo.blend")],
                      "not a regular file"),
    "mediapipe_without_image_size": (["batch", "--quiet", "--keypoints", mediapipe_file, "--out",
                                      outputs["--out"]], "--image-size"),
    "out_claimed_by_another_run": (base + ["--keypoints", kp_dir] + every_output,
                                   "another photo_pose batch is writing it now"),
}


def outputs_state() -> dict:
    """The refused outputs' folder: each file's bytes, a symlink as itself (never followed), the
    FIFO only by its presence (reading it would block)."""
    state = {}
    for name in sorted(os.listdir(refused_dir)):
        path = os.path.join(refused_dir, name)
        state[name] = ("link", os.readlink(path)) if os.path.islink(path) else \
            "fifo" if stat.S_ISFIFO(os.lstat(path).st_mode) else open(path, "rb").read()
    return state


state_before = full_state()
files_before = outputs_state()
inputs_before = folder_state(kp_dir)
for name, (argv, says) in path_refusals.items():
    err = io.StringIO()
    claim = None
    if name == "out_claimed_by_another_run":     # as a concurrent batch holds it (flock is per open file)
        import fcntl
        claim = open(os.path.join(refused_dir, ".walk.bvh.photo-pose.lock"), "w")
        fcntl.flock(claim, fcntl.LOCK_EX | fcntl.LOCK_NB)
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        status = cli.main(argv)
    if claim is not None:
        claim.close()
        os.remove(claim.name)
    lines = err.getvalue().strip().splitlines()
    report["refused"][name] = {
        "code": status, "names": says, "lines": lines[-3:],
        "files_unchanged": outputs_state() == files_before and folder_state(kp_dir) == inputs_before,
        "scene_unchanged": full_state() == state_before}


def cancel(stage, done, total):
    if stage == "near ends":
        raise KeyboardInterrupt


before = scene_state()
keys_before = keys_of(rig)
cancelled = os.path.join(out_dir, "cancelled.blend")
err = io.StringIO()
with contextlib.redirect_stderr(err):
    report["cancel_code"] = cli.main(["batch", "--keypoints", sample_dir, "--model", "taylor_human",
                                      "--rig", "PhotoPoseRig", "--out", cancelled], progress=cancel)
report["cancel_message"] = err.getvalue().strip()
report["cancel_wrote"] = os.path.exists(cancelled)
report["cancel_scene_unchanged"] = scene_state() == before and keys_of(rig) == keys_before
report["help_code"] = cli.main(["batch", "--help"])

# ---------------------------------------------------------------- the UI path
def run(op, **kw):
    import io as _io
    buf = _io.StringIO()
    try:
        with contextlib.redirect_stderr(buf):
            out = op(**kw)
        return [sorted(out), buf.getvalue()]
    except RuntimeError as exc:  # an operator's report of type ERROR
        return [["ERROR"], str(exc)]


bpy.ops.wm.read_homefile(use_empty=True)
scene = bpy.context.scene
ui = {}
first_png = os.path.join(sample_dir, "walk_000000000000.png")
pngs = sorted(os.path.basename(p) for p in glob.glob(os.path.join(sample_dir, "walk_*.png")))
ui["add_photo"] = run(bpy.ops.photo_pose.add_photo, filepath=first_png, directory=sample_dir,
                      files=[{"name": n} for n in pngs])
fig = scene.photo_pose.figures[0]
# a folder: the loader leaves truth.json out (with a warning); a list of all PNGs becomes the photo series
ui["import"] = run(bpy.ops.photo_pose.import_keypoints, directory=sample_dir, format="openpose", frame_start=1)
ui["frame_range"] = [scene.frame_start, scene.frame_end]
photo = fig.photo
photo_io = submodule("bridge.photo")
numbers, pixels, _ = series.stored(fig, model)
scene.frame_set(11)
markers = photo_io.markers(photo)
errors = [np.hypot(*(np.array(photo_io.local_to_pixel(photo, m.location)) - pixels[10, model.observed.index(j)]))
          for j, m in markers.items() if not np.isnan(pixels[10, model.observed.index(j), 0])]
ui["scrub_marker_error_px"] = float(max(errors))
ui["photos"] = len(fig.photos)
ui["photo_at_11"] = os.path.basename(photo.data.filepath)
scene.frame_set(21)   # keypoint frame 20: the left elbow was not detected
ui["hidden_marker_hidden"] = markers["left_elbow"].hide_viewport
# posed on that frame, the elbow is inferred, not read from its hidden marker's last spot
ui["hidden_marker_inferred"] = "left_elbow" in submodule("bridge.single").solve(fig).frame(0)["inferred"]
scene.frame_set(11)
ui["shown_again"] = not markers["left_elbow"].hide_viewport
ui["bake"] = run(bpy.ops.photo_pose.bake_series)
rig = fig.rig
ui["rig_keys"] = sorted({len(v) for v in keys_of(rig).values()})
# the sample's photos carry their lens in EXIF (26 mm equivalent): the baked rig through that camera
from bpy_extras.object_utils import world_to_camera_view  # noqa: E402
from mathutils import Vector  # noqa: E402

ui["lens"] = submodule("bridge.camera").describe(fig)
ui["camera_type"] = fig.camera.data.type
width_px, height_px = photo_io.image_size(photo)
worst = 0.0
for frame in (11, 31):
    scene.frame_set(frame)
    bpy.context.view_layer.update()
    posed = submodule("bridge.bonemap").posed_joints(rig, model)
    for j, name in enumerate(model.observed):
        u, v = pixels[frame - 1, j]
        if not np.isnan(u):
            p = world_to_camera_view(scene, fig.camera, Vector(tuple(posed[name])))
            worst = max(worst, abs(p.x * width_px - u), abs((1 - p.y) * height_px - v))
ui["baked_through_lens_px"] = float(worst)
ui["flags"] = len(fig.flags)
# scrubbing a baked series shows each frame's own near-end confidence and what to check first
figure_io = submodule("bridge.figure")
names = [seg.name for seg in model.tree]
sure_all = np.array(fig["series_near_confidence"]).reshape(-1, len(names))
check_all = np.array(fig["series_check_first"]).reshape(-1, len(names)).astype(bool)
shown = {}
for frame in (11, 31):
    scene.frame_set(frame)
    shown[frame] = (figure_io.near_confidence(fig), figure_io.check_first(fig))
ui["scrub_confidence"] = all(
    np.allclose([shown[f][0][n] for n in names], sure_all[f - 1]) and
    shown[f][1] == [n for n, c in zip(names, check_all[f - 1]) if c] for f in shown)
ui["scrub_confidence_differs"] = shown[11][0] != shown[31][0]
# flip a near end on frame 11 by hand: an override, kept when baking again
scene.frame_set(11)
single_io = submodule("bridge.single")


def most_foreshortened() -> str:
    """The segment of the frame shown whose flip moves it most in depth (a flip that shows)."""
    joints = single_io.solve(fig).joints[0]
    return max(model.tree, key=lambda seg: abs(joints[model.joint_index(seg.b), 2]
                                               - joints[model.joint_index(seg.a), 2]) / seg.length).name


flipped = most_foreshortened()
ui["flipped_segment"] = flipped
k = [seg.name for seg in model.tree].index(flipped)
before_flip = bool(fig.segments[k].near_b)


def key_values() -> dict:
    """Every curve's key values, by curve."""
    return {f"{path}[{i}]": co[:, 1].copy() for (path, i), co in anim.keys(rig).items()}


def frames_changed(old: dict, new: dict) -> list[int]:
    """The scene frames (1-based rows) where any curve's key changed."""
    rows = set()
    for name, values in new.items():
        rows |= {int(f) + 1 for f in np.flatnonzero(np.abs(values - old[name]) > 1e-6)}
    return sorted(rows)


def sign_jumps() -> int:
    """Consecutive rotation keys of one bone with a negative dot product (a sign jump: the
    interpolation would turn the long way round)."""
    keyed = anim.keys(rig)
    jumps = 0
    for bone in rig.pose.bones:
        path = f'pose.bones["{bone.name}"].rotation_quaternion'
        if (path, 0) in keyed:
            q = np.stack([keyed[(path, i)][:, 1] for i in range(4)], -1)
            jumps += int(((q[1:] * q[:-1]).sum(-1) < 0).sum())
    return jumps


photo_scale = tuple(photo.scale)
keys_before_flip = key_values()
ui["flip"] = run(bpy.ops.photo_pose.flip_near_end, segment=flipped)
ui["overrides"] = [(o.number, o.kind, o.segment, o.value) for o in fig.overrides]
ui["flip_hint"] = fig.status
keys_after_flip = key_values()
ui["flip_keyed_frames"] = frames_changed(keys_before_flip, keys_after_flip)   # keyed at once (#14)
bpy.context.view_layer.update()
shown_after_flip = submodule("bridge.bonemap").posed_joints(rig, model)
scene.frame_set(21)                       # scrub away and back: the hand edit stays on its frame (#14)
ui["flip_on_21"] = bool(fig.segments[k].near_b)
scene.frame_set(11)
bpy.context.view_layer.update()
ui["flip_kept_on_scrub"] = bool(fig.segments[k].near_b) == (not before_flip)
played = submodule("bridge.bonemap").posed_joints(rig, model)
ui["flip_pose_is_the_keys"] = max(float(np.linalg.norm(np.array(played[n]) - np.array(shown_after_flip[n])))
                                  for n in played)
# flipping back: the series' own choice again, its override forgotten, the old keys back
run(bpy.ops.photo_pose.flip_near_end, segment=flipped)
ui["flip_back_overrides"] = len(fig.overrides)
ui["flip_back_keys"] = frames_changed(keys_before_flip, key_values())
ui["flip_back_hint"] = fig.status
run(bpy.ops.photo_pose.flip_near_end, segment=flipped)
# a scale change on a baked frame (Solve Scale, the slider): keyed at once, the photo keeps its size,
# and the other frames stay in register with their markers (#14: register was lost)
s_before = fig.s
fig.s = 1.3 * s_before
ui["s_edit"] = {"photo_kept": tuple(photo.scale) == photo_scale, "hint": fig.status,
                "overrides": sorted((o.number, o.kind) for o in fig.overrides)}


def through_camera_px(frame: int) -> float:
    scene.frame_set(frame)
    bpy.context.view_layer.update()
    posed = submodule("bridge.bonemap").posed_joints(rig, model)
    worst = 0.0
    for j, name in enumerate(model.observed):
        u, v = pixels[frame - 1, j]
        if not np.isnan(u):
            p = world_to_camera_view(scene, fig.camera, Vector(tuple(posed[name])))
            worst = max(worst, abs(p.x * width_px - u), abs((1 - p.y) * height_px - v))
    return float(worst)


ui["s_edit"]["frame_31_px"] = through_camera_px(31)
ui["s_edit"]["frame_11_px"] = through_camera_px(11)
ui["s_edit"]["photo_kept_after_scrub"] = tuple(photo.scale) == photo_scale
scene.frame_set(11)
fig.s = s_before                                   # back to the series' own s: that override goes
ui["s_back_overrides"] = sorted((o.number, o.kind) for o in fig.overrides)
# Reset to s_min on a baked frame (s_min of the preset's lengths, the series solved with the
# subject's): an override the next bake can honour, never one below that frame's s_min
ui["reset_on_baked"] = run(bpy.ops.photo_pose.reset_scale)
s_over = [o.value for o in fig.overrides if o.kind == "s"]
ui["reset_override_ok"] = all(v >= fig["series_s_min"][10] * (1 - 1e-6) for v in s_over)
ui["sign_jumps_after_edits"] = sign_jumps()
ui["rebake"] = run(bpy.ops.photo_pose.bake_series)
solved = np.array(fig["series_near"]).reshape(-1, len(model.tree))
ui["override_kept"] = bool(solved[10, k]) == (not before_flip)
ui["override_flag_frames"] = [item.frame for item in fig.flags if item.kind == "override"]
ui["rebake_keys"] = sorted({len(v) for v in keys_of(rig).values()})
# smoothed: a hand edit keys its frame and the neighbours the smoothing blends it into
fig.smooth = 2.0
run(bpy.ops.photo_pose.bake_series)
scene.frame_set(21)
before_smooth_edit = key_values()
run(bpy.ops.photo_pose.flip_near_end, segment=most_foreshortened())
ui["smooth_edit"] = {"frames": frames_changed(before_smooth_edit, key_values()), "hint": fig.status,
                     "sign_jumps": sign_jumps()}
fig.smooth = 0.0
ui["rebake_after_smooth"] = run(bpy.ops.photo_pose.bake_series)
# a marker moved by hand on a baked frame: the corrected point becomes that frame's keypoint
# and the frame is keyed again at once (live, as G moves it)
scene.frame_set(31)
hand = photo_io.markers(photo)["left_hand"]
for obj in bpy.context.selected_objects:
    obj.select_set(False)
hand.select_set(True)
u0, v0 = photo_io.local_to_pixel(photo, hand.location)
before_move = key_values()
spot = photo_io.pixel_to_local(photo, u0 + 8.0, v0)
hand.location.x = spot.x
bpy.context.view_layer.update()
hand.select_set(False)
stored_after = series.stored(fig, model)[1]
ui["marker_move"] = {"stored_px": [float(c) for c in stored_after[30, model.observed.index("left_hand")]],
                     "want_px": [u0 + 8.0, v0], "keyed": frames_changed(before_move, key_values()),
                     "status": fig.status, "hand_px": through_camera_px(31)}
scene.frame_set(1)
scene.frame_set(31)                        # scrubbed away and back: the corrected point stays
ui["marker_move"]["kept_px"] = list(photo_io.local_to_pixel(photo, hand.location))
ui["export_bvh"] = run(bpy.ops.photo_pose.export_animation, filepath=os.path.join(out_dir, "ui.bvh"), kind="BVH")
ui["export_fbx"] = run(bpy.ops.photo_pose.export_animation, filepath=os.path.join(out_dir, "ui.fbx"), kind="FBX")
ui["exported"] = [os.path.isfile(os.path.join(out_dir, n)) for n in ("ui.bvh", "ui.fbx")]
# bad series input leaves the scene alone
before = scene_state()
ui["bad_import"] = run(bpy.ops.photo_pose.import_keypoints, directory=bad, format="openpose")
ui["bad_import_unchanged"] = scene_state() == before and len(series.stored(fig, model)[0]) == len(numbers)
ui["jump"] = run(bpy.ops.photo_pose.jump_to_flag)
# a gap in the keypoint numbering: scene frames without keypoints hide the markers
gap = os.path.join(out_dir, "gap")
os.makedirs(gap, exist_ok=True)
for f in files[:3] + files[8:10]:
    with open(f) as src, open(os.path.join(gap, os.path.basename(f)), "w") as dst:
        dst.write(src.read())
gap_png = first_png
run(bpy.ops.photo_pose.add_photo, filepath=gap_png)
fig_gap = scene.photo_pose.figures[scene.photo_pose.figure_index]
ui["gap_import"] = run(bpy.ops.photo_pose.import_keypoints, directory=gap, format="openpose", frame_start=1)
gap_markers = photo_io.markers(fig_gap.photo)
shown = {}
for frame in (3, 5, 9):
    scene.frame_set(frame)
    shown[frame] = sum(not m.hide_viewport for m in gap_markers.values())
ui["gap_shown"] = shown
ui["gap_bake"] = run(bpy.ops.photo_pose.bake_series)
ui["gap_keys"] = sorted({f for v in keys_of(fig_gap.rig).values() for f in v})
scene.photo_pose.figure_index = 0
# three keypoint files for a 48-photo series: refused, naming both counts
few = os.path.join(out_dir, "few")
os.makedirs(few, exist_ok=True)
for f in files[:3]:
    with open(f) as src, open(os.path.join(few, os.path.basename(f)), "w") as dst:
        dst.write(src.read())
before = scene_state()
ui["count_mismatch"] = run(bpy.ops.photo_pose.import_keypoints, directory=few, format="openpose")
ui["count_mismatch_unchanged"] = scene_state() == before and len(series.stored(fig, model)[0]) == len(numbers)
# Movie Clip tracks named after joints become the series (a second figure on a single photo)
clip = bpy.data.movieclips.load(first_png)
for j, joint in enumerate(model.observed):
    track = clip.tracking.tracks.new(name=joint, frame=1)
    for f in range(5):
        u, v = pixels[f, j]
        if u == u:
            track.markers.insert_frame(f + 1, co=(u / clip.size[0], 1 - v / clip.size[1]))
track = clip.tracking.tracks.new(name="tail_tip", frame=1)   # not a joint: a warning, not an error
run(bpy.ops.photo_pose.add_photo, filepath=first_png)
fig2 = scene.photo_pose.figures[scene.photo_pose.figure_index]
ui["tracks"] = run(bpy.ops.photo_pose.import_tracks, clip=clip.name)
n2, p2, _ = series.stored(fig2, model)
ui["tracks_frames"] = n2.tolist()
ui["tracks_pixel_error"] = float(np.nanmax(np.abs(p2 - pixels[:5])))
ui["no_clip"] = run(bpy.ops.photo_pose.import_tracks, clip="Nope")
# a movie as the photo series: its frame follows the keypoint frame shown
movie_scene = bpy.data.scenes.new("movie")
movie_scene.sequence_editor_create()
editor = movie_scene.sequence_editor
strips = editor.strips if hasattr(editor, "strips") else editor.sequences
strip = strips.new_image("walk", os.path.join(sample_dir, pngs[0]), 1, 1)
for name in pngs[1:]:
    strip.elements.append(name)
movie_scene.frame_start, movie_scene.frame_end = 1, len(pngs)
movie_scene.render.resolution_x = movie_scene.render.resolution_y = 480
movie_scene.render.resolution_percentage = 100
if hasattr(movie_scene.render.image_settings, "media_type"):
    movie_scene.render.image_settings.media_type = "VIDEO"
movie_scene.render.image_settings.file_format = "FFMPEG"
movie_scene.render.ffmpeg.format, movie_scene.render.ffmpeg.codec = "MPEG4", "H264"
movie = os.path.join(out_dir, "walk.mp4")
movie_scene.render.filepath = movie
bpy.ops.render.render(animation=True, scene=movie_scene.name)
ui["movie_photo"] = run(bpy.ops.photo_pose.add_photo, filepath=movie)
fig3 = scene.photo_pose.figures[scene.photo_pose.figure_index]
ui["movie_source"] = [fig3.photo.data.source, fig3.photo.data.frame_duration]
ui["movie_import"] = run(bpy.ops.photo_pose.import_keypoints, directory=sample_dir, format="openpose", frame_start=1)
scene.frame_set(11)
ui["movie_user"] = [fig3.photo.image_user.frame_start, fig3.photo.image_user.frame_offset,
                    fig3.photo.image_user.use_auto_refresh]
long_dir = os.path.join(out_dir, "long")
os.makedirs(long_dir, exist_ok=True)
for f in files[:2]:
    with open(f) as src, open(os.path.join(long_dir, os.path.basename(f).replace("000000000001", "000000000060")), "w") as dst:
        dst.write(src.read())
ui["movie_too_long"] = run(bpy.ops.photo_pose.import_keypoints, directory=long_dir, format="openpose")
scene.photo_pose.figure_index = 0
fig = scene.photo_pose.figures[0]
# save and reload: the series, its choices and the scrubbing survive
path = os.path.join(out_dir, "ui.blend")
bpy.ops.wm.save_as_mainfile(filepath=path)
bpy.ops.wm.open_mainfile(filepath=path)
scene = bpy.context.scene
fig = scene.photo_pose.figures[0]
scene.frame_set(31)
markers = photo_io.markers(fig.photo)
errors = [np.hypot(*(np.array(photo_io.local_to_pixel(fig.photo, m.location))     # the hand as corrected
                     - stored_after[30, model.observed.index(j)])) for j, m in markers.items()]
ui["reload"] = {"frames": len(series.stored(fig, model)[0]), "marker_error_px": float(max(errors)),
                "overrides": len(fig.overrides), "keys": sorted({len(v) for v in keys_of(fig.rig).values()})}
report["ui"] = ui

print("RESULT " + json.dumps(report))
sys.stdout.flush()
