"""The batch under SIGINT and SIGTERM at random moments (issue #15's fault test), in bpy 5.0.1.

A 10,032-frame series (the walk's 48 OpenPose files, 209 times) is baked to .blend + BVH + FBX over
outputs that already exist.  Each trial starts a fresh Blender (``tests/blender/batch_once.py``),
waits until the batch starts, sends SIGINT or SIGTERM after a random delay (seeded) anywhere from
the first frame to past the end, and checks:

* the status: 0 (finished before the signal counted), 130 for SIGINT, 143 for SIGTERM;
* stderr: no traceback, and a cancel says so in one ``photo_pose: cancelled (...)`` line;
* the outputs: every one byte-identical to before (cancelled), or every one new and whole (a
  .blend, a BVH whose header counts every frame, a binary FBX) -- never a mix;
* no temporary file left beside them.
"""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from helpers import BPY_PYTHONS, ROOT, repeated_walk

REPEATS = 209                # 10,032 frames
TRIALS = 20


def _outputs(folder: Path) -> dict[str, bytes]:
    return {name: (folder / name).read_bytes() for name in ("walk.blend", "walk.bvh", "walk.fbx")}


def _whole(files: dict[str, bytes], frames: int) -> bool:
    blend, bvh, fbx = files["walk.blend"], files["walk.bvh"], files["walk.fbx"]
    # a .blend: plain, or zstd-compressed (Blender 5 compresses by default) around its BLENDER header
    is_blend = blend.startswith(b"BLENDER") or (blend.startswith(b"\x28\xb5\x2f\xfd") and b"BLENDER" in blend[:64])
    return (is_blend and bvh.startswith(b"HIERARCHY")
            and f"Frames: {frames}".encode() in bvh[:20000]
            and len(bvh.decode().strip().splitlines()) > frames        # the header and a line per frame
            and fbx.startswith(b"Kaydara FBX Binary"))


def test_signals_at_random_moments_leave_every_output_old_or_every_output_new(extension_zip, tmp_path):
    python = next((p for p in BPY_PYTHONS if "5.0.1" in p), None)
    assert python, "no bpy 5.0.1 venv configured (PHOTOPOSE_BPY_PYTHONS): run the suite with tools/test.sh"
    keypoints = tmp_path / "long"
    keypoints.mkdir()
    frames = repeated_walk(keypoints, REPEATS)
    out = tmp_path / "out"
    out.mkdir()
    for name in ("walk.blend", "walk.bvh", "walk.fbx"):
        (out / name).write_bytes(f"the user's earlier {name}\n".encode())
    argv = ["batch", "--keypoints", str(keypoints), "--model", "taylor_human", "--quiet",
            "--out", str(out / "walk.blend"), "--bvh", str(out / "walk.bvh"), "--fbx", str(out / "walk.fbx")]

    def trial(signum: int | None, delay: float) -> tuple[int, str, float]:
        proc = subprocess.Popen([python, str(ROOT / "tests" / "blender" / "batch_once.py"), str(extension_zip),
                                 str(tmp_path / "user"), "--", *argv],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        for line in proc.stdout:                                         # Blender's own lines first
            if line.strip() == "READY":
                break
        else:
            raise AssertionError(f"the batch never started: {proc.communicate()[1][-2000:]}")
        started = time.monotonic()
        if signum is not None:
            time.sleep(delay)
            if proc.poll() is None:
                proc.send_signal(signum)
        stdout, stderr = proc.communicate(timeout=600)
        return proc.returncode, stderr, time.monotonic() - started

    # one run to the end: how long the batch takes here (the delays span it)
    code, stderr, seconds = trial(None, 0.0)
    assert code == 0, stderr[-3000:]
    assert _whole(_outputs(out), frames)
    rng = np.random.default_rng(15)
    outcomes = []
    for k in range(TRIALS):
        signum = (signal.SIGINT, signal.SIGTERM)[k % 2]
        # fresh "old" outputs, different from what a run writes, so old and new can be told apart
        for name in ("walk.blend", "walk.bvh", "walk.fbx"):
            (out / name).write_bytes(f"trial {k}: the user's earlier {name}\n".encode())
        before = _outputs(out)
        delay = float(rng.uniform(0.0, 1.1 * seconds))
        code, stderr, _ = trial(signum, delay)
        after = _outputs(out)
        where = (k, signal.Signals(signum).name, round(delay, 2), code, stderr[-1500:])
        assert "Traceback" not in stderr, where
        left = sorted(p.name for p in out.iterdir() if p.name not in after)
        assert left == [], (where, left)                               # no temporary file behind
        if code == 0:
            assert _whole(after, frames), where                        # all new, and whole
            outcomes.append("finished")
        else:
            assert code == {signal.SIGINT: 130, signal.SIGTERM: 143}[signum], where
            name = signal.Signals(signum).name
            assert [l for l in stderr.splitlines() if l.startswith("photo_pose:")] == \
                [f"photo_pose: cancelled ({name}); nothing was written"], where
            assert after == before, where                              # all old, byte for byte
            outcomes.append("cancelled")
        print(f"trial {k:2d}: {signal.Signals(signum).name} after {delay:5.2f} s of {seconds:.2f} -> exit {code} "
              f"({outcomes[-1]})")                                    # (-s shows the trials)
    # the delays really spread over the run: some trials were cancelled
    assert outcomes.count("cancelled") >= TRIALS // 2, outcomes
