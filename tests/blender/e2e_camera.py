"""End to end in Blender: the real camera.  A phone-like photo whose EXIF (a PNG ``eXIf`` chunk,
written here to the TIFF/EXIF specs) says 26 mm equivalent -> Add Photo reads the lens -> the
camera is perspective with that lens -> markers of a pinhole projection of a known pose -> auto
near ends -> the generated rig projects onto the markers through Blender's own camera; the lens
setting switched (typed, unknown); a malformed EXIF; the batch with --photo/--lens in perspective.
Prints one ``RESULT {json}`` line; the pytest side asserts.

``python e2e_camera.py EXTENSION.zip WORK_DIR``
"""

from __future__ import annotations

import json
import os
import struct
import sys
import zlib

sys.path[:0] = [os.path.dirname(os.path.abspath(__file__)),
                os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, os.pardir, "bench")]
import harness  # noqa: E402

zip_path, work = harness.args()[:2]
harness.isolate(os.path.join(work, "user"))

import bpy  # noqa: E402
import numpy as np  # noqa: E402
from bpy_extras.object_utils import world_to_camera_view  # noqa: E402
from mathutils import Vector  # noqa: E402

out: dict = {"blender": bpy.app.version_string, "install": harness.install(zip_path, os.path.join(work, "user"))}
core_model = harness.submodule("core.model")
scene = bpy.context.scene
settings = scene.photo_pose
WIDTH, HEIGHT, LENS_35 = 720, 1280, 26.0


# ------------------------------------------------------------------ a photo with EXIF
def tiff_block(focal_35: int) -> bytes:
    """Little-endian TIFF: IFD0 with an ExifIFD pointer; the Exif IFD with FocalLengthIn35mmFilm
    (0xA405, SHORT) and FocalLength (0x920A, RATIONAL 4.25 mm)."""
    header = b"II*\x00" + struct.pack("<I", 8)
    ifd0 = struct.pack("<H", 1) + struct.pack("<HHII", 0x8769, 4, 1, 26) + struct.pack("<I", 0)   # 8..26
    exif_ifd = (struct.pack("<H", 2) + struct.pack("<HHIHH", 0xA405, 3, 1, focal_35, 0)
                + struct.pack("<HHII", 0x920A, 5, 1, 26 + 2 + 24 + 4) + struct.pack("<I", 0))
    return header + ifd0 + exif_ifd + struct.pack("<II", 425, 100)


def chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)


def with_exif(path: str, out_path: str, block: bytes, bad_crc: bool = False) -> str:
    data = open(path, "rb").read()
    ihdr_end = 8 + 8 + 13 + 4
    piece = chunk(b"eXIf", block)
    if bad_crc:
        piece = piece[:-4] + bytes(4)
    open(out_path, "wb").write(data[:ihdr_end] + piece + data[ihdr_end:])
    return out_path


plain = harness.make_photo(os.path.join(work, "plain.png"), WIDTH, HEIGHT)
phone = with_exif(plain, os.path.join(work, "phone.png"), tiff_block(int(LENS_35)))
broken = with_exif(plain, os.path.join(work, "broken.png"), tiff_block(int(LENS_35)), bad_crc=True)

# ------------------------------------------------------------------ a pose seen through a pinhole
model = core_model.load_model("taylor_human")
focal = LENS_35 / float(np.hypot(36.0, 24.0)) * float(np.hypot(WIDTH, HEIGHT))
rng = np.random.default_rng(4)
index = {n: i for i, n in enumerate(model.joints)}
joints = np.zeros((len(model.joints), 3))
# a standing figure, 1.75 m tall in model units of H/100, arms forward and down, one knee bent
place = {"hip_center": (0, 0, 0), "left_hip": (7, 0, 0), "right_hip": (-7, 0, 0),
         "left_knee": (8, -19, 3), "right_knee": (-8, -17, 9), "left_foot": (8, -39, 0),
         "right_foot": (-9, -36, -7), "shoulder_center": (0, 24, 0), "left_shoulder": (9, 24, 0),
         "right_shoulder": (-9, 24, 0), "left_elbow": (12, 11, 6), "right_elbow": (-14, 15, 7),
         "left_hand": (14, 4, 18), "right_hand": (-18, 20, 16)}
for name, p in place.items():
    joints[index[name]] = p
# exact model lengths: rebuild every segment along its drawn direction from the root outwards
for seg in model.tree:
    a, b = index[seg.a], index[seg.b]
    if seg.name in ("pelvic_girdle", "shoulder_girdle"):
        continue
    d = joints[b] - joints[a]
    joints[b] = joints[a] + d / np.linalg.norm(d) * seg.length
for girdle, (l, r), centre in (("pelvic_girdle", ("left_hip", "right_hip"), "hip_center"),
                               ("shoulder_girdle", ("left_shoulder", "right_shoulder"), "shoulder_center")):
    half = model.segment(girdle).length / 2
    joints[index[l]] = joints[index[centre]] + (half, 0, 0)
    joints[index[r]] = joints[index[centre]] - (half, 0, 0)
for seg in model.tree:   # children again after the girdles moved
    a, b = index[seg.a], index[seg.b]
    if seg.name in ("pelvic_girdle", "shoulder_girdle", "spine"):
        continue
    d = joints[b] - joints[a]
    joints[b] = joints[a] + d / np.linalg.norm(d) * seg.length
distance = 3.0 / 1.75 * model.height          # 3 m from a 1.75 m figure, model units
camera_frame = joints + np.array([0.0, 0.0, -distance])
pixels = np.stack([WIDTH / 2 + focal * camera_frame[:, 0] / -camera_frame[:, 2],
                   HEIGHT / 2 - focal * camera_frame[:, 1] / -camera_frame[:, 2]], -1)
observed = {name: [float(u), float(v)] for name, (u, v) in zip(model.joints, pixels) if name in model.observed}
points_path = os.path.join(work, "pose.json")
json.dump({"model": "taylor_human", "points": observed, "image_size": [WIDTH, HEIGHT]}, open(points_path, "w"))


def call(op, **kwargs):
    try:
        return sorted(op(**kwargs)), ""
    except RuntimeError as exc:
        return ["ERROR"], str(exc)


def reprojection() -> float:
    """Largest pixel distance between a generated rig's joints seen through the figure's camera
    (Blender's own projection) and the markers' pixels."""
    bpy.context.view_layer.update()
    posed = harness.submodule("bridge.bonemap").posed_joints(fig.rig, model)
    worst = 0.0
    for name, (u, v) in observed.items():
        p = world_to_camera_view(scene, fig.camera, Vector(tuple(posed[name])))
        worst = max(worst, abs(p.x * WIDTH - u), abs((1 - p.y) * HEIGHT - v))
    return float(worst)


out["add_photo"] = call(bpy.ops.photo_pose.add_photo, filepath=phone)
fig = settings.figures[settings.figure_index]
camera_io = harness.submodule("bridge.camera")
out["lens_read"] = camera_io.describe(fig)
out["camera_type"] = fig.camera.data.type
out["camera_lens_mm"] = fig.camera.data.lens
out["expected_lens_mm"] = focal * 36.0 / max(WIDTH, HEIGHT)
out["import"] = call(bpy.ops.photo_pose.import_keypoints, filepath=points_path)
out["auto_near"] = call(bpy.ops.photo_pose.auto_near_ends)
out["create_rig"] = call(bpy.ops.photo_pose.create_rig)
out["perspective_px"] = reprojection()
out["s_perspective"] = fig.s
single = harness.submodule("bridge.single")
result = single.solve(fig)
out["reconstruction_focal"] = result.focal
truth_near = camera_frame[model.seg_b, 2] > camera_frame[model.seg_a, 2]
shown_near = np.array([item.near_b for item in fig.segments])
out["near_right"] = int((truth_near == shown_near).sum())
out["segments"] = len(model.tree)
# a flip through the sidebar keeps the rig on the markers (the perspective s_min follows the flip)
out["flip"] = call(bpy.ops.photo_pose.flip_near_end, segment="left_forearm")
out["after_flip_px"] = reprojection()
bpy.ops.photo_pose.flip_near_end(segment="left_forearm")
fig.s = 1.2 * fig.s
out["slider_px"] = reprojection()

fig.lens_mode = "NONE"
out["ortho_camera"] = fig.camera.data.type
out["ortho_px"] = reprojection()          # scaled orthography: still on the markers, through the ortho camera
out["ortho_describe"] = camera_io.describe(fig)
fig.lens_mode = "EQUIVALENT"
fig.lens_35mm = 50.0
out["typed_lens_mm"] = fig.camera.data.lens
out["typed_px"] = reprojection()
fig.lens_mode = "PHOTO"
out["back_to_photo_lens_mm"] = fig.camera.data.lens

# a hidden joint in perspective: inferred, and the rig still meets every marker it has
hand = harness.submodule("bridge.photo").markers(fig.photo)["right_hand"]
bpy.data.objects.remove(hand)
out["hidden_hand"] = call(bpy.ops.photo_pose.auto_near_ends)
hidden = dict(observed)
observed.pop("right_hand")
out["hidden_px"] = reprojection()
observed.clear()
observed.update(hidden)

# a photo whose EXIF is malformed: added, said, orthographic
before = len(bpy.data.objects)
out["broken_photo"] = call(bpy.ops.photo_pose.add_photo, filepath=broken)
fig2 = settings.figures[settings.figure_index]
out["broken_objects_added"] = len(bpy.data.objects) - before
out["broken_describe"] = camera_io.describe(fig2)
out["broken_camera"] = fig2.camera.data.type
# a plain photo: no EXIF at all
out["plain_photo"] = call(bpy.ops.photo_pose.add_photo, filepath=plain)
out["plain_describe"] = camera_io.describe(settings.figures[settings.figure_index])

# ------------------------------------------------------------------ the batch in perspective
series_dir = os.path.join(work, "series")
os.makedirs(series_dir)
frames = 30
body25 = core_model.load_model("body25")
order = json.load(open(os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, os.pardir,
                                    "core", "keypoints", "formats", "openpose_body25.json")))["keypoints"]
root_depths = []
for f in range(frames):      # a figure walking toward the camera: 4.5 m -> 2.5 m
    depth_m = 4.5 - 2.0 * f / (frames - 1)
    pose = np.zeros((len(body25.joints), 3))
    b_index = {n: i for i, n in enumerate(body25.joints)}
    for seg in body25.tree:            # a T-ish pose, turning slowly: every segment at its length
        a, b = b_index[seg.a], b_index[seg.b]
        direction = {"spine": (0, 1, 0)}.get(seg.name)
        if direction is None:
            side = 1.0 if "left" in seg.name else -1.0
            if "girdle" in seg.name:
                direction = (side, 0.0, 0.0)
            elif "arm" in seg.name:
                direction = (side * 0.7, -0.7, 0.1 * np.sin(f / 5))
            elif seg.name.startswith("head"):
                direction = (0.2 * side if "ear" in seg.name or "eye" in seg.name else 0.0, 1.0, 0.3)
            elif "thigh" in seg.name or "foreleg" in seg.name:
                direction = (0.05 * side, -1.0, 0.3 * np.sin(f / 4 + side))
            else:
                direction = (0.0, -0.3, 1.0)
        direction = np.asarray(direction, float) / np.linalg.norm(direction)
        pose[b] = pose[a] + seg.length * direction
    metres = 1.75 / body25.height
    cam = pose * metres + np.array([0.0, 0.0, -depth_m])
    root_depths.append(depth_m)
    px = np.stack([WIDTH / 2 + focal * cam[:, 0] / -cam[:, 2], HEIGHT / 2 - focal * cam[:, 1] / -cam[:, 2]], -1)
    flat = []
    for name in order:
        u, v = px[b_index[name]]
        flat += [float(u), float(v), 0.9]
    json.dump({"version": 1.3, "people": [{"pose_keypoints_2d": flat}]},
              open(os.path.join(series_dir, f"walk_{f:012d}_keypoints.json"), "w"))
cli = harness.submodule("cli")
import contextlib  # noqa: E402
import io  # noqa: E402


def batch(*extra):
    text = io.StringIO()
    with contextlib.redirect_stdout(text), contextlib.redirect_stderr(text):
        code = cli.main(["batch", "--keypoints", series_dir, "--out", os.path.join(work, "walk.blend"), "--quiet",
                         *extra])
    return code, text.getvalue()


bpy.ops.wm.read_homefile(use_empty=True)
out["batch_photo"] = batch("--photo", phone)
rig = bpy.data.objects["PhotoPoseRig"]
root = []
for frame in (1, frames):
    bpy.context.scene.frame_set(frame)
    bpy.context.view_layer.update()
    root.append(list(rig.matrix_world @ rig.pose.bones[0].head))
out["batch_root_first_last"] = root
bpy.ops.wm.read_homefile(use_empty=True)
out["batch_ortho"] = batch()
bpy.ops.wm.read_homefile(use_empty=True)
out["batch_lens_no_size"] = batch("--lens", "26")
out["batch_bad_lens"] = batch("--lens", "26:abc")
out["batch_bad_focal"] = batch("--focal", "-5")
out["batch_both"] = batch("--focal", "900", "--lens", "26")
print("RESULT " + json.dumps(out))
