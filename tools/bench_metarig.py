"""Held-out style benchmark: motion capture -> OpenPose BODY_25 files (with toes) -> the batch
command onto Rigify's human metarig -> the keyed bones' directions against the motion's own.

Run with a bpy venv (tools/setup.sh makes them):
  .venv-bpy-5.0.1/bin/python tools/bench_metarig.py --bvh ../shared/data/mocap/cmu_131_01.bvh
Subject 131 is not in the corpus the learned prior was fitted to.  Every ``--every``-th frame of
the clip is seen by a scaled-orthographic camera (Taylor's model: the camera is not what this
measures), ``--yaw`` degrees from the subject's start facing, ``--elevation`` degrees above, the
figure about 400 px tall, with +-``--noise`` px uniform noise.  BODY_25's points are the clip's
joints: shoulders, elbows, wrists, hips, knees, ankles; neck and mid_hip the shoulders' and hips'
midpoints; big toe the toe's end site; the others ride rigidly on their bones (virtual end sites
in the rest pose: small toe 4 cm outward of 70 % along the toes; heel 6 cm behind and 5 cm below
the ankle; on the head, nose 10 cm forward, eyes 8 cm forward and 3.2 cm aside, ears 7.5 cm
aside).  The batch
runs as a pipeline TD runs it (``--model body25 --rig metarig --map auto``), near ends and ``s``
automatic.  Prints the mean and median angle between each keyed bone and the truth, per group
(upper arms, forearms, thighs, shins, feet), and between the keyed rig and the core's own
reconstruction (the pipeline's own error).  Asserts nothing.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)  # dev tool: the repository's bench package (bench.harness installs the zip)
from bench import harness  # noqa: E402
from bench import bvh as bvh_io, subjects  # noqa: E402

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--bvh", required=True, help="a CMU BVH clip in metres (cmu_131_01.bvh)")
parser.add_argument("--every", type=int, default=10, help="take every N-th frame (default 10: 12 fps)")
parser.add_argument("--yaw", type=float, default=35.0, help="camera yaw from the subject's facing, degrees")
parser.add_argument("--elevation", type=float, default=10.0, help="camera elevation, degrees")
parser.add_argument("--noise", type=float, default=2.0, help="keypoint noise, +- pixels (uniform)")
parser.add_argument("--seed", type=int, default=0)
args = parser.parse_args(harness.args())

work = tempfile.mkdtemp(prefix="photo-pose-metarig-")
harness.isolate(os.path.join(work, "user"))
import bpy  # noqa: E402
import addon_utils  # noqa: E402
import numpy as np  # noqa: E402

harness.install_from_source(ROOT, work)
cli = harness.submodule("cli")
core_model = harness.submodule("core.model")
bonemap_io = harness.submodule("bridge.bonemap")
keypoints = harness.submodule("core.keypoints")
bake = harness.submodule("bridge.bake")
progress = harness.submodule("core.series.progress")

motion = bvh_io.read_bvh(args.bvh)
# BODY_25's points from the clip (bench.subjects: joint centres, and virtual end sites riding rigidly
# on their bones for the points that are not joints)
points = subjects.body25_points(motion, args.every)
stature_points = points.pop("head_top")
F = len(points["neck"])


def unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


neck, mid_hip = points["neck"], points["mid_hip"]
left = unit(points["left_shoulder"] - points["right_shoulder"])
forward = unit(np.cross(left, unit(neck - mid_hip)))     # the torso's facing (left x up)

# a scaled-orthographic camera: yaw from the start facing, elevation above
start = np.arctan2(forward[0, 0], forward[0, 2])
yaw, pitch = start + np.radians(args.yaw), np.radians(args.elevation)
towards = np.array([np.sin(yaw) * np.cos(pitch), np.sin(pitch), np.cos(yaw) * np.cos(pitch)])   # to the camera
cam_x = unit(np.cross(np.array([0.0, 1.0, 0.0]), towards))
cam_y = np.cross(towards, cam_x)
centre = mid_hip.mean(0)
camera = {name: np.stack([((p - centre) * cam_x).sum(-1), ((p - centre) * cam_y).sum(-1),
                          ((p - centre) * towards).sum(-1)], -1) for name, p in points.items()}
height = float(np.percentile(np.linalg.norm(stature_points - (points["left_ankle"] + points["right_ankle"]) / 2,
                                            axis=-1), 90))
s = 400.0 / height                                                        # pixels per metre (head to ankles)                                                        # pixels per metre
rng = np.random.default_rng(args.seed)
order = json.load(open(os.path.join(ROOT, "core", "keypoints", "formats", "openpose_body25.json")))["keypoints"]
kp_dir = os.path.join(work, "keypoints")
os.makedirs(kp_dir)
for f in range(F):
    flat = []
    for name in order:
        x, y = camera[name][f, 0], camera[name][f, 1]
        u, v = 320 + s * x + rng.uniform(-args.noise, args.noise), 320 - s * y + rng.uniform(-args.noise, args.noise)
        flat += [float(u), float(v), 0.9]
    json.dump({"version": 1.3, "people": [{"pose_keypoints_2d": flat}]},
              open(os.path.join(kp_dir, f"clip_{f:012d}_keypoints.json"), "w"))

# the batch onto Rigify's metarig, as a pipeline TD runs it
addon_utils.enable("rigify", default_set=True)
with contextlib.redirect_stdout(io.StringIO()):
    bpy.ops.object.armature_human_metarig_add()
metarig = bpy.context.active_object
blend = os.path.join(work, "clip.blend")
model = core_model.load_model("body25")
# the subject's own lengths (mean 3D length over the clip, in the preset's units of H / 100)
own = model.with_lengths({seg.name: float(np.linalg.norm(camera[seg.b] - camera[seg.a], axis=-1).mean() / height
                                          * model.figure_height) for seg in model.tree})
own_path = os.path.join(work, "subject_131.json")
data = own.to_dict()
data["name"] = "body25"       # the same layout and bone map, the subject's lengths
json.dump(data, open(own_path, "w"))


def world(camera_dirs: np.ndarray) -> np.ndarray:
    """Camera frame (x right, y up, z toward the viewer) -> the batch's world (see bake.Stage)."""
    return np.stack([camera_dirs[..., 0], -camera_dirs[..., 2], camera_dirs[..., 1]], -1)


def angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.degrees(np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), (a * b).sum(-1)))


GROUPS = {"upper arms": [("left_shoulder", "left_elbow"), ("right_shoulder", "right_elbow")],
          "forearms": [("left_elbow", "left_wrist"), ("right_elbow", "right_wrist")],
          "thighs": [("left_hip", "left_knee"), ("right_hip", "right_knee")],
          "shins": [("left_knee", "left_ankle"), ("right_knee", "right_ankle")],
          "feet": [("left_ankle", "left_big_toe"), ("right_ankle", "right_big_toe")]}


def run(model_arg: str, used, lengths: str) -> tuple[dict, float]:
    """The batch onto the metarig with ``--model model_arg``; the keyed bones against the truth."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = cli.main(["batch", "--keypoints", kp_dir, "--model", model_arg, "--lengths", lengths,
                         "--rig", metarig.name, "--map", "auto",
                         "--out", blend, "--quiet"])
    if code != 0:
        print(err.getvalue())
        raise SystemExit(code)
    bone_map = bonemap_io.detect(metarig, used).map
    loaded = keypoints.load(kp_dir, model=used, min_confidence=0.1)
    # the batch's own solve (its lengths: the subject's estimated from the series, or the model's)
    result = progress.run(bake.solve_steps(bake.SeriesSettings(used, loaded.frames, loaded.points, loaded.confidence,
                                                               lengths=lengths)))
    errors = {g: [] for g in GROUPS}
    errors["head (ear line)"] = []
    pipeline = []
    index = {n: i for i, n in enumerate(used.joints)}
    for i, frame in enumerate(1 + (result.frames - result.frames[0])):
        bpy.context.scene.frame_set(int(frame))
        posed = bonemap_io.posed_joints(metarig, used, bone_map)
        for group, pairs in GROUPS.items():
            for a, b in pairs:
                keyed = posed[b] - posed[a]
                errors[group].append(float(angle(keyed, world(camera[b][i] - camera[a][i]))))
                pipeline.append(float(angle(keyed, world(result.joints[i, index[b]] - result.joints[i, index[a]]))))
        # the head bone turns exactly with the reconstructed ear line (checked by the tests): read it there
        ears = result.joints[i, index["left_ear"]] - result.joints[i, index["right_ear"]]
        errors["head (ear line)"].append(float(angle(ears, camera["left_ear"][i] - camera["right_ear"][i])))
    return errors, max(pipeline)


runs = {"the subject's proportions estimated from the series (the default)": run("body25", model, "estimated"),
        "the preset's proportions (--lengths preset)": run("body25", model, "preset"),
        "the subject's own proportions (--model FILE --lengths preset)": run(own_path, own, "preset")}
print(f"{os.path.basename(args.bvh)}: {F} frames (every {args.every}th), BODY_25 with toes, scaled-orthographic camera "
      f"{args.yaw:g} deg from the start facing, {args.elevation:g} deg above, +-{args.noise:g} px; "
      f"batch --model body25 --rig metarig --map auto")
for label, (errors, worst) in runs.items():
    every = np.concatenate([errors[g] for g in GROUPS if g != "feet"])
    print(f"  with {label}:")
    print(f"    limb bones (upper arms, forearms, thighs, shins): mean {every.mean():.1f} deg, "
          f"median {np.median(every):.1f} deg")
    for group, values in errors.items():
        values = np.array(values)
        print(f"    {group:15s} mean {values.mean():5.1f} deg, median {np.median(values):5.1f} deg, "
              f"90th percentile {np.percentile(values, 90):5.1f} deg")
    print(f"    keyed metarig vs the core's reconstruction: worst {worst:.2g} deg (the pipeline's own error)")
print(f"  command: {os.path.basename(sys.executable)} tools/bench_metarig.py --bvh {args.bvh} --every {args.every} "
      f"--yaw {args.yaw:g} --elevation {args.elevation:g} --noise {args.noise:g} --seed {args.seed}")
sys.stdout.flush()
os._exit(0)
