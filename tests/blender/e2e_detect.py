"""End to end in Blender: Detect Joints with the built-in BlazePose.

A real photo (matplotlib's Grace Hopper, a JPEG decoded by Blender) -> markers where the real
MediaPipe put the landmarks (the fixture); a grey photo (scikit-image's cameraman); the same render
as RGBA and as 16-bit (Blender's float, linear pixels); refused input that leaves the scene as it
was (no person, a tiny photo, a box away from the person, a too small box, a truncated and a CMYK
JPEG); Pick Person; a photo series tracked through 12 renders (MediaPipe's own video-mode fixture);
a movie made here by Blender and decoded by its sequencer; the batch with --photos DIR|MOVIE.
Prints one ``RESULT {json}`` line; the pytest side asserts.

``python e2e_detect.py EXTENSION.zip WORK_DIR INPUTS.json``  (INPUTS: paths of the photos used)
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import shutil
import struct
import sys
import zlib

sys.path[:0] = [os.path.dirname(os.path.abspath(__file__)),
                os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, os.pardir, "bench")]
import harness  # noqa: E402

zip_path, work, inputs_path = harness.args()[:3]
harness.isolate(os.path.join(work, "user"))

import bpy  # noqa: E402
import numpy as np  # noqa: E402

inputs = json.load(open(inputs_path))
out: dict = {"blender": bpy.app.version_string, "install": harness.install(zip_path, os.path.join(work, "user"))}
photo_io = harness.submodule("bridge.photo")
figure = harness.submodule("bridge.figure")
series_io = harness.submodule("bridge.series")
MP_MODEL = "mediapipe_pose"


def call(op, **kwargs):
    try:
        return sorted(op(**kwargs)), ""
    except RuntimeError as exc:
        return ["ERROR"], str(exc)


def fig():
    settings = bpy.context.scene.photo_pose  # a new scene after every read_homefile
    return settings.figures[settings.figure_index]


def marker_pixels() -> dict[str, list[float]]:
    f = fig()
    return {j: list(photo_io.local_to_pixel(f.photo, m.location)) for j, m in photo_io.markers(f.photo).items()}


def scene_state() -> str:
    """Every object with its transform and custom properties, and the figure's properties."""
    rows = []
    for ob in sorted(bpy.data.objects, key=lambda o: o.name):
        rows.append((ob.name, [round(v, 9) for v in ob.location], [round(v, 9) for v in ob.scale],
                     sorted((k, str(ob[k])) for k in ob.keys())))
    f = fig()
    props = sorted((k, str(f[k]) if not hasattr(f[k], "to_list") else str(f[k].to_list())) for k in f.keys())
    return json.dumps([rows, props, [(s.name, s.near_b) for s in f.segments]], default=str)


def add(path: str, model: str = MP_MODEL):
    result = call(bpy.ops.photo_pose.add_photo, filepath=path)
    if result[0] == ["FINISHED"]:
        fig().model = model
    return result


def write_png(path: str, pixels: np.ndarray, bits: int = 8) -> str:
    """A PNG of ``pixels`` (H, W, C) written with zlib (colour type 2 or 6; 8 or 16 bits)."""
    height, width, channels = pixels.shape
    kind = {3: 2, 4: 6}[channels]
    data = pixels.astype(">u2" if bits == 16 else np.uint8).tobytes()
    stride = width * channels * bits // 8
    raw = b"".join(b"\x00" + data[r * stride:(r + 1) * stride] for r in range(height))

    def chunk(tag: bytes, body: bytes) -> bytes:
        return struct.pack(">I", len(body)) + tag + body + struct.pack(">I", zlib.crc32(tag + body) & 0xFFFFFFFF)

    blob = (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, bits, kind, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))
    open(path, "wb").write(blob)
    return path


# ------------------------------------------------------------------ a real photo (JPEG)
out["hopper_add"] = add(inputs["hopper"])
out["hopper_detect"] = call(bpy.ops.photo_pose.detect_joints, min_confidence=0.5)
out["hopper_markers"] = marker_pixels()
out["hopper_confidence"] = {j: m.get(photo_io.CONFIDENCE_KEY) for j, m in photo_io.markers(fig().photo).items()}
out["hopper_box"] = list(figure.person_box(fig()) or [])
out["detect_undo_flag"] = "UNDO" in harness.submodule("operators.detect").PHOTOPOSE_OT_detect_joints.bl_options
# a box away from the person: refused, nothing changes
before = scene_state()
out["box_small"] = call(bpy.ops.photo_pose.pick_person, box=(0, 0, 10, 10))
out["box_small_unchanged"] = scene_state() == before
out["box_far"] = call(bpy.ops.photo_pose.pick_person, box=(0, 0, 120, 120))
before = scene_state()
out["detect_in_far_box"] = call(bpy.ops.photo_pose.detect_joints)
out["detect_in_far_box_unchanged"] = scene_state() == before
out["box_around"] = call(bpy.ops.photo_pose.pick_person, box=(40, 60, 480, 600))
out["detect_in_box"] = call(bpy.ops.photo_pose.detect_joints, min_confidence=0.5)
out["box_markers"] = marker_pixels()
overlay = harness.submodule("overlay")
from mathutils import Vector  # noqa: E402
out["box_person"] = list(figure.person_box(fig()))
out["box_lines"] = [[colour, [list(photo_io.local_to_pixel(fig().photo, fig().photo.matrix_world.inverted() @ Vector(a)))
                              for a, _ in lines]] for colour, lines in overlay.box_lines(fig())]
out["box_clear"] = call(bpy.ops.photo_pose.pick_person, clear=True)
out["box_after_clear"] = figure.detect_box(fig())

# ------------------------------------------------------------------ refused photos leave the scene as it was
for key in ("nobody", "tiny", "truncated", "cmyk"):
    bpy.ops.wm.read_homefile(use_empty=True)
    added = add(inputs[key])
    out[f"{key}_add"] = added
    if added[0] != ["FINISHED"]:
        continue
    before = scene_state()
    out[f"{key}_detect"] = call(bpy.ops.photo_pose.detect_joints)
    out[f"{key}_unchanged"] = scene_state() == before
    if out[f"{key}_detect"][0] == ["FINISHED"]:
        out[f"{key}_markers"] = marker_pixels()

# ------------------------------------------------------------------ grey, RGBA and 16-bit photos
bpy.ops.wm.read_homefile(use_empty=True)
out["grey_add"] = add(inputs["camera"])
out["grey_detect"] = call(bpy.ops.photo_pose.detect_joints, min_confidence=0.0)
out["grey_markers"] = marker_pixels()
frame = bpy.data.images.load(inputs["walk"][3])
rgba = np.empty(frame.size[0] * frame.size[1] * 4, np.float32)
frame.pixels.foreach_get(rgba)
rgba = np.rint(rgba.reshape(frame.size[1], frame.size[0], 4)[::-1] * 255)
variants = {"rgb8": write_png(os.path.join(work, "walk_rgb8.png"), rgba[:, :, :3]),
            "rgba8": write_png(os.path.join(work, "walk_rgba8.png"), np.concatenate(
                [rgba[:, :, :3], np.full(rgba.shape[:2] + (1,), 128.0)], axis=2)),
            "rgb16": write_png(os.path.join(work, "walk_rgb16.png"), rgba[:, :, :3] * 257, bits=16)}
for key, path in variants.items():
    bpy.ops.wm.read_homefile(use_empty=True)
    add(path)
    out[f"{key}_float"] = bool(fig().photo.data.is_float)
    out[f"{key}_detect"] = call(bpy.ops.photo_pose.detect_joints, min_confidence=0.0)
    out[f"{key}_markers"] = marker_pixels()

# ------------------------------------------------------------------ a photo series, tracked
bpy.ops.wm.read_homefile(use_empty=True)
folder = os.path.dirname(inputs["walk"][0])
out["series_add"] = call(bpy.ops.photo_pose.add_photo, directory=folder + os.sep,
                         files=[{"name": os.path.basename(p)} for p in inputs["walk"]])
fig().model = MP_MODEL
bpy.context.scene.render.fps = 30   # the frame rate MediaPipe's video-mode fixture assumed (its region filter)
out["series_detect"] = call(bpy.ops.photo_pose.detect_joints, scope="SERIES", smooth=False, min_confidence=0.0)
model = harness.submodule("core.model").load_model(MP_MODEL)
numbers, pixels, _ = series_io.stored(fig(), model)
out["series_frames"] = numbers.tolist()
out["series_joints"] = list(model.observed)
out["series_pixels"] = np.nan_to_num(pixels, nan=-1.0).tolist()
out["series_bake"] = call(bpy.ops.photo_pose.bake_series)

# a series with nobody in one photo: that frame is a gap, the others keep their photos
gap_dir = os.path.join(work, "gap")
os.makedirs(gap_dir, exist_ok=True)
for k, path in enumerate(inputs["walk"][:4]):
    target = os.path.join(gap_dir, f"shot_{k}.png")
    if k == 1:
        write_png(target, np.zeros((480, 480, 3)))
    else:
        shutil.copy(path, target)
bpy.ops.wm.read_homefile(use_empty=True)
call(bpy.ops.photo_pose.add_photo, directory=gap_dir + os.sep,
     files=[{"name": f"shot_{k}.png"} for k in range(4)])
fig().model = MP_MODEL
out["gap_detect"] = call(bpy.ops.photo_pose.detect_joints, scope="SERIES", smooth=False, min_confidence=0.0)
numbers, _, _ = series_io.stored(fig(), model)
out["gap_frames"] = numbers.tolist()
shown = {}
for frame in range(1, 5):
    bpy.context.scene.frame_set(frame)
    markers = photo_io.markers(fig().photo)
    shown[frame] = [fig().photo.data.name, all(m.hide_viewport for m in markers.values())]
out["gap_shown"] = shown
out["gap_scene_range"] = [bpy.context.scene.frame_start, bpy.context.scene.frame_end]
out["gap_detect_again"] = call(bpy.ops.photo_pose.detect_joints, scope="SERIES", smooth=False, min_confidence=0.0)
out["gap_scene_range_again"] = [bpy.context.scene.frame_start, bpy.context.scene.frame_end]

# ------------------------------------------------------------------ a movie (made here by Blender)
bpy.ops.wm.read_homefile(use_empty=True)
movie_scene = bpy.context.scene
editor = movie_scene.sequence_editor_create()
strips = editor.strips if hasattr(editor, "strips") else editor.sequences
for k, path in enumerate(inputs["walk"]):
    strip = strips.new_image(f"f{k}", path, channel=1, frame_start=k + 1)
render = movie_scene.render
render.resolution_x = render.resolution_y = 480
render.resolution_percentage = 100
if hasattr(render.image_settings, "media_type"):
    render.image_settings.media_type = "VIDEO"
render.image_settings.file_format = "FFMPEG"
render.ffmpeg.format, render.ffmpeg.codec = "MPEG4", "H264"
render.ffmpeg.constant_rate_factor = "LOSSLESS"
movie_scene.view_settings.view_transform = "Standard"
movie_scene.frame_start, movie_scene.frame_end = 1, len(inputs["walk"])
movie = os.path.join(work, "walk.mp4")
render.filepath = movie
with contextlib.redirect_stdout(io.StringIO()):
    bpy.ops.render.render(animation=True)
out["movie_written"] = os.path.isfile(movie)
bpy.ops.wm.read_homefile(use_empty=True)
out["movie_add"] = add(movie)
out["movie_source"] = fig().photo.data.source
out["movie_scenes_before"] = len(bpy.data.scenes)
with contextlib.redirect_stdout(io.StringIO()):
    out["movie_detect"] = call(bpy.ops.photo_pose.detect_joints, scope="SERIES", smooth=False, min_confidence=0.0)
out["movie_scenes_after"] = len(bpy.data.scenes)
numbers, pixels, _ = series_io.stored(fig(), model)
out["movie_frames"] = numbers.tolist()
out["movie_pixels"] = np.nan_to_num(pixels, nan=-1.0).tolist()
bpy.context.scene.frame_set(4)
with contextlib.redirect_stdout(io.StringIO()):
    out["movie_frame_detect"] = call(bpy.ops.photo_pose.detect_joints, min_confidence=0.0)
out["movie_frame_markers"] = marker_pixels()

# ------------------------------------------------------------------ the batch: photos -> keyed rig
cli = harness.submodule("cli")
few = os.path.join(work, "few")
os.makedirs(few, exist_ok=True)
for path in inputs["walk"][:6]:
    shutil.copy(path, few)


def batch(*extra):
    text = io.StringIO()
    with contextlib.redirect_stdout(text), contextlib.redirect_stderr(text):
        code = cli.main(["batch", "--out", os.path.join(work, "detected.blend"), "--quiet", *extra])
    return code, text.getvalue()


bpy.ops.wm.read_homefile(use_empty=True)
out["batch_dir"] = batch("--photos", few, "--model", "body25")
out["batch_dir_written"] = os.path.isfile(os.path.join(work, "detected.blend"))
bpy.ops.wm.read_homefile(use_empty=True)
out["batch_movie"] = batch("--photos", movie, "--bvh", os.path.join(work, "detected.bvh"))
bpy.ops.wm.read_homefile(use_empty=True)
out["batch_single_image"] = batch("--photos", inputs["walk"][0])
out["batch_box_with_keypoints"] = batch("--keypoints", few, "--box", "0,0,10,10")
out["batch_bad_box"] = batch("--photos", few, "--box", "1,2,3")
out["batch_format_with_photos"] = batch("--photos", few, "--format", "openpose")
print("RESULT " + json.dumps(out))
