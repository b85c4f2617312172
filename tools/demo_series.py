"""The README's main job: a photo series -> a keyed rig with the batch command, inside Blender.

Run by ``tools/demo.sh`` with the pinned bpy venv's Python:
``demo_series.py ZIP [--sample samples/walk] [--out out/demo]``.  It installs the built
extension into a throw-away user folder, runs ``photo_pose batch`` (the function
``blender -c photo_pose batch`` calls) on the bundled walking mannequin's OpenPose
files (filmed like a phone: 26 mm equivalent from 3 m) with ``--photo`` (the lens from the first
photo's EXIF) and again without a lens, then measures both keyed rigs against the sample's ground
truth and writes:

* ``walk.blend`` (the animated rig, the lens read from the first photo's EXIF) and ``walk.bvh``;
  ``walk_orthographic.blend`` the same without the lens, for the accuracy beside it;
* ``overlay_NNNN.png``: photos with the keyed rig projected back (green) over the
  detected keypoints (red);
* ``novel_view.png``: a Workbench render of the keyed rig from the side.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)  # dev tool: the repository's bench package (bench.harness installs the zip)

from bench.harness import install, isolate, submodule  # noqa: E402

parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
parser.add_argument("zip")
parser.add_argument("--sample", default=os.path.join(ROOT, "samples", "walk"))
parser.add_argument("--out", default=os.path.join(ROOT, "out", "demo"))
args = parser.parse_args(sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:])
out = os.path.abspath(args.out)
os.makedirs(out, exist_ok=True)
isolate(os.path.join(out, "user"))

import bpy  # noqa: E402
import numpy as np  # noqa: E402

install(os.path.abspath(args.zip), os.path.join(out, "user"))
cli = submodule("cli")
from bench import evaluate  # noqa: E402  (the repository's evaluation code: not in the zip)
keypoints = submodule("core.keypoints")
core_series = submodule("core.series.sequence")
bake = submodule("bridge.bake")
bonemap_io = submodule("bridge.bonemap")
model = submodule("core.model").load_model("taylor_human")

# ------------------------------------------------------------------ 1. the batch command
truth = json.load(open(os.path.join(args.sample, "truth.json")))
per_frame = {int(entry["frame"]): entry for entry in truth["per_frame"]}
loaded = keypoints.load(args.sample, model=model, min_confidence=0.1)
first_photo = os.path.join(args.sample, per_frame[int(loaded.frames[0])]["image"])
observed = [model.joint_index(n) for n in model.observed]


def batch(blend: str, extra: list[str], bvh: str | None = None, show: bool = False):
    """The batch command on the sample into a clean scene; returns the batch's own solve and the
    keyed rig's joints per frame (world, metres)."""
    bpy.ops.wm.read_homefile(use_empty=True)  # a clean scene (no startup cube)
    argv = ["batch", "--keypoints", args.sample, "--model", "taylor_human", "--fps", "24", *extra, "--out", blend]
    argv += ["--bvh", bvh] if bvh else []
    if show:
        print("$ blender -b -c photo_pose " + " ".join(os.path.relpath(a) if os.path.isabs(a) else a for a in argv))
    start = time.perf_counter()
    status = cli.main(argv + ([] if show else ["--quiet"]))
    if status != 0:
        raise SystemExit(status)
    if show:
        print(f"(batch finished in {time.perf_counter() - start:.2f} s)\n")
    # the batch's own pipeline, as it solved (the camera, the subject's lengths estimated from the series)
    focal, principal, _ = cli._camera(cli._parser().parse_args(argv), loaded.image_size)
    settings = bake.SeriesSettings(model, loaded.frames, loaded.points, loaded.confidence, focal=focal,
                                   principal=principal)
    result = submodule("core.series.progress").run(bake.solve_steps(settings))
    scene = bpy.context.scene
    rig = bpy.data.objects["PhotoPoseRig"]
    frames = scene.frame_start + (result.frames - result.frames[0])
    keyed = []
    for frame in frames:
        scene.frame_set(int(frame))
        joints = bonemap_io.posed_joints(rig, model)     # read from the humanoid's bones
        keyed.append([joints[name] for name in model.joints])
    return settings, result, frames, np.array(keyed)


def accuracy(result, keyed) -> np.ndarray:
    """Per-frame joint RMS (m) of the keyed rig against the truth, after a similarity alignment."""
    want = np.array([[per_frame[int(n)]["joints"][j] for j in model.observed] for n in result.frames])
    return np.array([float(evaluate.rms(evaluate.align_similarity(keyed[i, observed], want[i]), want[i]))
                     for i in range(len(keyed))])


blend, bvh = os.path.join(out, "walk.blend"), os.path.join(out, "walk.bvh")
settings, result, frames, keyed = batch(blend, ["--photo", first_photo], bvh, show=True)
print("$ ... the same without --photo (no lens: scaled orthography), into walk_orthographic.blend")
_, flat, _, flat_keyed = batch(os.path.join(out, "walk_orthographic.blend"), [])
print()
rig = bpy.data.objects.get("PhotoPoseRig")
bpy.ops.wm.open_mainfile(filepath=blend)          # back to the perspective result
scene = bpy.context.scene
rig = bpy.data.objects["PhotoPoseRig"]
alone = core_series.reconstruct_series(bake.lengths_model(settings)[0], loaded.points, loaded.frames, continuity=0,
                                       focal=settings.focal, principal=settings.principal)

# ------------------------------------------------------------------ 2. the keyed rig against the truth
rms, flat_rms = accuracy(result, keyed), accuracy(flat, flat_keyed)
camera = truth["camera"]
true_near = np.array([[per_frame[int(n)]["near"][seg.name] == seg.b for seg in model.tree] for n in result.frames])
print(f"accuracy of the keyed rig against the sample's ground truth ({len(rms)} frames, filmed by a "
      f"{camera['lens_mm']:g} mm-equivalent lens from {camera['distance_m']:g} m, per-frame similarity alignment):")
print(f"  joint RMS with the lens (read from {os.path.basename(first_photo)}'s EXIF): mean {100 * rms.mean():.1f} cm, "
      f"median {100 * np.median(rms):.1f} cm, worst {100 * rms.max():.1f} cm (frame {int(result.frames[rms.argmax()])}) "
      f"for a 1.75 m figure")
print(f"  joint RMS without it (scaled orthography):     mean {100 * flat_rms.mean():.1f} cm, "
      f"median {100 * np.median(flat_rms):.1f} cm, worst {100 * flat_rms.max():.1f} cm")
print(f"  near ends right: {100 * (result.near == true_near).mean():.1f}% with continuity across frames, "
      f"{100 * (alone.near == true_near).mean():.1f}% with every frame on its own")
print(f"  inferred joints: {', '.join(f'{model.joints[j]} (frame {int(result.frames[f])})' for f, j in zip(*np.nonzero(result.inferred)))}")
print(f"  flagged frames: {len(result.flagged_frames())} "
      f"({sum(f.kind == 'flip' for f in result.flags)} near-end flips)")

# ------------------------------------------------------------------ 3. overlays: the keyed rig back on the photos
stage = bake.Stage(1.75)
expected = bake.targets(model, result, stage)
k = 1.75 / model.figure_height
pinhole = result.joints.copy()
pinhole[..., 2] -= result.depth[:, None]            # the pinhole camera's frame
mapped = k * np.stack([pinhole[..., 0], -pinhole[..., 2], pinhole[..., 1]], -1)
offset = (expected - mapped)[0, 0]          # the stage's constant shift
back = (keyed - offset) / k                  # world -> camera frame (model units): x, -z, y
depth = back[..., 1]
centre = np.asarray(result.principal)
pixels = np.stack([centre[0] + result.focal * back[..., 0] / depth, centre[1] - result.focal * back[..., 2] / depth], -1)
reprojection = np.nanmax(np.linalg.norm(pixels[:, observed] - loaded.points, axis=-1))
print(f"  keyed rig seen through the lens onto the detected keypoints: worst {reprojection:.3f} px (float32 keys)")


def draw(image_path: str, lines: list, dots: np.ndarray, target: str) -> None:
    image = bpy.data.images.load(image_path)
    w, h = image.size
    px = np.array(image.pixels[:], dtype=np.float32).reshape(h, w, 4)
    for (a, b) in lines:
        for t in np.linspace(0, 1, 200):
            u, v = a + t * (b - a)
            r, c = int(round(h - 1 - v)), int(round(u))
            px[max(r - 1, 0):r + 2, max(c - 1, 0):c + 2] = (0.1, 0.85, 0.2, 1)
    for u, v in dots[~np.isnan(dots[:, 0])]:
        r, c = int(round(h - 1 - v)), int(round(u))
        px[max(r - 3, 0):r + 4, max(c - 1, 0):c + 2] = (0.9, 0.1, 0.1, 1)
        px[max(r - 1, 0):r + 2, max(c - 3, 0):c + 4] = (0.9, 0.1, 0.1, 1)
    image.pixels[:] = px.ravel()
    image.filepath_raw, image.file_format = target, "PNG"
    image.save()
    bpy.data.images.remove(image)


for i in (0, 12, 20, 36):
    number = int(result.frames[i])
    lines = [(pixels[i, model.joint_index(seg.a)], pixels[i, model.joint_index(seg.b)]) for seg in model.segments]
    target = os.path.join(out, f"overlay_{number:04d}.png")
    draw(os.path.join(args.sample, per_frame[number]["image"]), lines, loaded.points[i], target)
    print(f"wrote {target}")

# ------------------------------------------------------------------ 4. a novel view of the keyed rig (Workbench)
from mathutils import Matrix, Vector  # noqa: E402

shown = int(frames[12])
pose = keyed[12]
for seg in model.segments:   # a tube along every keyed bone (and the girdles), as the rig stands at that frame
    a, b = Vector(pose[model.joint_index(seg.a)]), Vector(pose[model.joint_index(seg.b)])
    bpy.ops.mesh.primitive_cylinder_add(radius=0.03, depth=(b - a).length, vertices=16)
    tube = bpy.context.active_object
    tube.matrix_world = Matrix.Translation((a + b) / 2) @ (b - a).to_track_quat("Z", "Y").to_matrix().to_4x4()
for j in observed:
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.045, location=pose[j], segments=16, ring_count=8)
camera_data = bpy.data.cameras.new("NovelView")
camera_data.type, camera_data.ortho_scale = "ORTHO", 2.6
camera = bpy.data.objects.new("NovelView", camera_data)
scene.collection.objects.link(camera)
centre = Vector(pose.mean(0))
camera.location = centre + Vector((6.0, 1.5, 2.0))
direction = centre - camera.location
camera.rotation_euler = direction.to_track_quat("-Z", "Y").to_euler()
scene.camera = camera
scene.render.engine = "BLENDER_WORKBENCH"
scene.render.resolution_x = scene.render.resolution_y = 480
scene.render.film_transparent = False
light = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", "SUN"))
scene.collection.objects.link(light)
scene.render.filepath = os.path.join(out, "novel_view.png")
bpy.ops.render.render(write_still=True)
print(f"wrote {scene.render.filepath} (the keyed rig at frame {shown}, seen from its side, 76 degrees from the photos' camera)")
