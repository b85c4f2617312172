"""Headless Blender benchmark of the live s slider: one update = solve + re-pose of the rig.

Run with a bpy venv (tools/setup.sh makes them):
  .venv-bpy-5.0.1/bin/python tools/bench_blender.py
It builds the extension zip, installs it into a temporary repository, sets up the bundled
sample (photo, markers, near ends, rig) and times 200 slider updates against the core's
solve alone.  Prints; asserts nothing.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)  # dev tool: the repository's bench package (bench.harness installs the zip)
from bench import harness  # noqa: E402

work = tempfile.mkdtemp(prefix="photo-pose-bench-")
harness.isolate(os.path.join(work, "user"))
import bpy  # noqa: E402
import numpy as np  # noqa: E402

harness.install_from_source(ROOT, work)
core_model = harness.submodule("core.model")
core_rec = harness.submodule("core.solve.reconstruct")

sample = os.path.join(ROOT, "samples", "taylor_pose.json")
doc = json.load(open(sample))
path = harness.make_photo(os.path.join(work, "photo.png"), *doc["image_size"])
bpy.ops.photo_pose.add_photo(filepath=path)
bpy.ops.photo_pose.import_keypoints(filepath=sample)
bpy.ops.photo_pose.auto_near_ends()
bpy.ops.photo_pose.create_rig()
conf = bpy.context.scene.photo_pose.figures[0]
low = conf.s
values = low * np.linspace(1.0, 2.0, 200)

update = []
for value in values:
    start = time.perf_counter()
    conf.s = float(value)
    update.append(time.perf_counter() - start)

model = core_model.load_model("taylor_human")
pixels = core_rec.parse_points(model, doc["points"])
near = np.array([item.near_b for item in conf.segments])
solve = []
for value in values:
    start = time.perf_counter()
    core_rec.reconstruct(model, pixels, s=float(value), near=near)
    solve.append(time.perf_counter() - start)

rig = bpy.context.scene.photo_pose.figures[0].rig
print(f"Blender {bpy.app.version_string}, {len(values)} slider updates of the generated {len(rig.data.bones)}-bone "
      f"humanoid ({len(model.tree)} segments):")
print(f"  one update (solve + re-pose): median {np.median(update) * 1e3:.3f} ms")
print(f"  core solve alone:             median {np.median(solve) * 1e3:.3f} ms")
print(f"  command: {os.path.basename(sys.executable)} tools/bench_blender.py")
