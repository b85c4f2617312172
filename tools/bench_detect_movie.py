"""Headless Blender benchmark: a 1,000-frame movie -> a keyed rig with the built-in detector.

Run with a bpy venv (tools/setup.sh makes them):
  .venv-bpy-5.0.1/bin/python tools/bench_detect_movie.py [--frames 1000]
The movie is made here by Blender (the 48 walk renders of samples/walk cycled, H.264, 480 x 480,
30 fps), then ``batch --photos MOVIE`` runs on it: every frame decoded by Blender's sequencer, the
person tracked (the detector on the first frame only), the series solved and keyed. It times the
decoding alone (every frame once) and the whole batch. Prints; asserts nothing.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)  # dev tool: the repository's bench package (bench.harness installs the zip)
from bench import harness  # noqa: E402

parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
parser.add_argument("--frames", type=int, default=1000)
args = parser.parse_args(harness.args())

work = tempfile.mkdtemp(prefix="photo-pose-bench-")
harness.isolate(os.path.join(work, "user"))
import bpy  # noqa: E402

harness.install_from_source(ROOT, work)
walk = sorted(os.path.join(ROOT, "samples", "walk", n) for n in os.listdir(os.path.join(ROOT, "samples", "walk"))
              if n.endswith(".png"))
scene = bpy.context.scene
editor = scene.sequence_editor_create()
strips = editor.strips if hasattr(editor, "strips") else editor.sequences
for k in range(args.frames):
    strips.new_image(f"f{k}", walk[k % len(walk)], channel=1 + k % 2, frame_start=k + 1)
render = scene.render
render.resolution_x = render.resolution_y = 480
render.resolution_percentage, render.fps = 100, 30
if hasattr(render.image_settings, "media_type"):
    render.image_settings.media_type = "VIDEO"
render.image_settings.file_format = "FFMPEG"
render.ffmpeg.format, render.ffmpeg.codec, render.ffmpeg.constant_rate_factor = "MPEG4", "H264", "HIGH"
scene.view_settings.view_transform = "Standard"
scene.frame_start, scene.frame_end = 1, args.frames
movie = os.path.join(work, "walk.mp4")
render.filepath = movie
started = time.perf_counter()
with contextlib.redirect_stdout(io.StringIO()):
    bpy.ops.render.render(animation=True)
made = time.perf_counter() - started
bpy.ops.wm.read_homefile(use_empty=True)

detection = harness.submodule("bridge.detection")
image = bpy.data.images.load(movie)
started = time.perf_counter()
with contextlib.redirect_stdout(io.StringIO()), detection.MovieReader(image) as reader:
    for number in range(reader.frames):
        reader.frame(number)
decoded = time.perf_counter() - started
frames = image.frame_duration
bpy.data.images.remove(image)

cli = harness.submodule("cli")
text = io.StringIO()
stages: dict[str, list[float]] = {}   # stage -> [first report, last report] (seconds from the start)


def progress(stage: str, done: int, total: int) -> None:
    now = time.perf_counter() - started
    stages.setdefault(stage, [now, now])[1] = now


started = time.perf_counter()
with contextlib.redirect_stdout(text), contextlib.redirect_stderr(text):
    code = cli.main(["batch", "--photos", movie, "--model", "body25", "--fps", "30", "--quiet",
                     "--out", os.path.join(work, "walk.blend")], progress=progress)
whole = time.perf_counter() - started
print(f"Blender {bpy.app.version_string}: a {frames}-frame 480 x 480 H.264 movie (made in {made:.1f} s)")
print(f"  decoding every frame with the sequencer: {decoded:.1f} s ({1000 * decoded / frames:.1f} ms per frame)")
print(f"  batch --photos MOVIE (decode, track, solve, key, save): exit {code} in {whole:.1f} s "
      f"({frames / whole:.1f} frames/s; target <= 60 s for 1,000 frames)")
previous = 0.0
for stage, (first, last) in stages.items():   # each stage from the end of the one before
    print(f"    {stage:<10} {last - previous:5.1f} s (reports {first:5.1f}-{last:5.1f} s)")
    previous = last
print(f"    {'the rest':<10} {whole - previous:5.1f} s (after the last report: saving)")
for line in text.getvalue().splitlines():
    if line.startswith("photo_pose: done") or line.startswith("photo_pose: detected"):
        print("  " + line)
