"""Headless Blender benchmark of a photo series: keypoints -> the keyed generated humanoid.

Run with a bpy venv (tools/setup.sh makes them):
  .venv-bpy-5.0.1/bin/python tools/bench_series.py [--frames 10000]
The keypoints are the bundled walk (samples/walk, 48 frames) repeated to the frame
count.  It times the series solve (near ends jointly over the frames), the bone
solve and the bulk F-Curve write, end to end, and the per-frame
``keyframe_insert`` approach on 1,000 frames beside the bulk write of the same
frames, and a hand edit on a baked series (a figure with a photo: a flip keyed again at once,
without and with smoothing).  Prints; asserts nothing.
"""

from __future__ import annotations

import argparse
import os
import resource
import sys
import tempfile
import time
import tracemalloc

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)  # dev tool: the repository's bench package (bench.harness installs the zip)
from bench import harness  # noqa: E402

parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
parser.add_argument("--frames", type=int, default=10_000)
parser.add_argument("--insert-frames", type=int, default=1_000)
parser.add_argument("--edit-frames", type=int, default=1_440, help="frames of the baked series a flip edits")
args = parser.parse_args(harness.args())

work = tempfile.mkdtemp(prefix="photo-pose-bench-")
harness.isolate(os.path.join(work, "user"))
import bpy  # noqa: E402
import numpy as np  # noqa: E402

harness.install_from_source(ROOT, work)
keypoints = harness.submodule("core.keypoints")
core_series = harness.submodule("core.series.sequence")
bake = harness.submodule("bridge.bake")
rig_io = harness.submodule("bridge.rig")
model = harness.submodule("core.model").load_model("taylor_human")

walk = keypoints.load(os.path.join(ROOT, "samples", "walk"), model=model, min_confidence=0.1)
complete = ~np.isnan(walk.points).any(axis=(1, 2))
cycle = walk.points[complete]
pixels = np.concatenate([cycle] * (args.frames // len(cycle) + 1))[:args.frames]
numbers = np.arange(args.frames)
bpy.ops.wm.read_homefile(use_empty=True)
rig = rig_io.create_rig(bpy.context, model, 1.75, "BenchRig")


def timed(fn):
    start = time.perf_counter()
    out = fn()
    return time.perf_counter() - start, out


t_solve, result = timed(lambda: core_series.reconstruct_series(model, pixels, numbers))
t_targets, world = timed(lambda: bake.targets(model, result, bake.Stage(1.75)))
frames = 1 + numbers
t_bake, keys = timed(lambda: bake.bake(rig, model, frames, world))
total = t_solve + t_targets + t_bake
# memory on a second pass (tracemalloc slows numpy down, so it stays out of the timings)
tracemalloc.start()
again = core_series.reconstruct_series(model, pixels, numbers)
bake.bake(rig, model, frames, bake.targets(model, again, bake.Stage(1.75)))
_, peak = tracemalloc.get_traced_memory()
tracemalloc.stop()
print(f"Blender {bpy.app.version_string}: {args.frames} frames -> keyed {len(rig.data.bones)}-bone humanoid "
      f"({keys} keys)")
print(f"  series solve (near ends jointly over frames, {result.sweeps} sweeps): {t_solve:.3f} s")
print(f"  world targets:                                     {t_targets:.3f} s")
print(f"  bone solve + bulk F-Curve write:                   {t_bake:.3f} s")
print(f"  end to end:                                        {total:.3f} s")
print(f"  peak Python/numpy memory (tracemalloc, second pass): {peak / 2**20:.0f} MiB; "
      f"process max RSS {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MiB")

# keyframe_insert per frame vs the bulk write, on the same first frames
n = min(args.insert_frames, args.frames)
chain = bake.chain_of(rig, model)
posing = harness.submodule("core.rigging.posing")
inverse = np.array(rig.matrix_world.inverted())
local = world[:n] @ inverse[:3, :3].T + inverse[:3, 3]
quats, locs = posing.solve(chain, local)
quats = posing.continuous(quats)
slow_rig = rig_io.create_rig(bpy.context, model, 1.75, "InsertRig")
start = time.perf_counter()
for f in range(n):
    for b, name in enumerate(chain.names):
        pb = slow_rig.pose.bones[name]
        pb.rotation_quaternion = quats[f, b]
        pb.keyframe_insert("rotation_quaternion", frame=f + 1, group=name)
        if not chain.connected[b]:
            pb.location = locs[f, b]
            pb.keyframe_insert("location", frame=f + 1, group=name)
t_insert = time.perf_counter() - start
fast_rig = rig_io.create_rig(bpy.context, model, 1.75, "BulkRig")
t_bulk, _ = timed(lambda: bake.bake(fast_rig, model, frames[:n], world[:n]))
print(f"{n} frames: keyframe_insert per frame {t_insert:.3f} s, bulk bake {t_bulk:.3f} s "
      f"(ratio {t_insert / t_bulk:.0f}x)")

# A hand edit on a baked series (#14): a figure's photo, its series baked, then a flip on one frame
# keyed again at once -- the repose, the override, the re-key of that frame (and with smoothing 2,
# of the 13 frames it blends into) and the keys shown.
edit = min(args.edit_frames, args.frames)
photo_path = harness.make_photo(os.path.join(work, "walk.png"), 480, 480)
bpy.ops.photo_pose.add_photo(filepath=photo_path)
fig = bpy.context.scene.photo_pose.figures[0]
loaded = keypoints.KeypointSeries(model, numbers[:edit], pixels[:edit], np.ones(pixels[:edit].shape[:2]),
                                  (480, 480), tuple("bench" for _ in range(edit)), "openpose", ())
harness.submodule("bridge.series").install(bpy.context, fig, fig.photo, model, loaded, 1, 1)
fig.series_lengths = "PRESET"
flip_at = edit // 2
for smooth in (0.0, 2.0):
    fig.smooth = smooth
    t_bake_fig, _ = timed(lambda: bpy.ops.photo_pose.bake_series())
    bpy.context.scene.frame_set(flip_at)
    t_edit, _ = timed(lambda: bpy.ops.photo_pose.flip_near_end(segment="left_forearm"))
    print(f"hand edit on a baked {edit}-frame series (smoothing {smooth:g}): Solve & Bake {t_bake_fig:.3f} s; "
          f"a flip keyed again at once {t_edit * 1000:.0f} ms ({fig.status})")
print(f"  command: {os.path.basename(sys.executable)} tools/bench_series.py --frames {args.frames}")
