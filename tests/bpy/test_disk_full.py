"""The batch on a full disk (issue #15), in bpy 5.0.1: a small tmpfs (mounted here; needs root)
holds the outputs, which already exist, and a ballast file leaves room for only part of what the
batch writes -- the disk fills during the .blend, during the BVH, during the FBX.  Each time the
batch must exit 2 with one ``photo_pose: error:`` line naming the output (never a traceback),
every earlier output byte-identical and no temporary file left behind.
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

from helpers import BPY_PYTHONS, ROOT, repeated_walk

NAMES = ("walk.blend", "walk.bvh", "walk.fbx")
OPTIONS = ("--out", "--bvh", "--fbx")


def _batch(python: str, zip_path: Path, user: Path, keypoints: Path, out: Path) -> subprocess.CompletedProcess:
    argv = ["batch", "--keypoints", str(keypoints), "--model", "taylor_human", "--quiet"]
    for option, name in zip(OPTIONS, NAMES):
        argv += [option, str(out / name)]
    return subprocess.run([python, str(ROOT / "tests" / "blender" / "batch_once.py"), str(zip_path), str(user),
                           "--", *argv], capture_output=True, text=True, timeout=600)


def test_a_full_disk_at_each_output_leaves_every_output_as_it_was(extension_zip, tmp_path):
    python = next((p for p in BPY_PYTHONS if "5.0.1" in p), None)
    assert python, "no bpy 5.0.1 venv configured (PHOTOPOSE_BPY_PYTHONS): run the suite with tools/test.sh"
    if os.geteuid() != 0:
        pytest.skip("the disk-full test mounts a small tmpfs: run it as root (CI does)")
    keypoints = tmp_path / "series"
    keypoints.mkdir()
    repeated_walk(keypoints, 10)                       # 480 frames
    roomy = tmp_path / "roomy"
    roomy.mkdir()
    done = _batch(python, extension_zip, tmp_path / "user", keypoints, roomy)
    assert done.returncode == 0, done.stderr[-3000:]
    sizes = [(roomy / name).stat().st_size for name in NAMES]

    disk = tmp_path / "disk"
    disk.mkdir()
    subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={sum(sizes) * 2 + (8 << 20)}", "tmpfs", str(disk)],
                   check=True)
    try:
        out = disk / "out"
        out.mkdir()
        outcomes = {}
        for stage, name in enumerate(NAMES):
            for other in NAMES:
                (out / other).write_bytes(f"the user's earlier {other}\n".encode())
            before = {n: (out / n).read_bytes() for n in NAMES}
            ballast = disk / "ballast"
            ballast.unlink(missing_ok=True)
            info = os.statvfs(disk)
            free = info.f_bavail * info.f_frsize
            room = sum(sizes[:stage]) + sizes[stage] // 2          # the earlier files fit, this one does not
            ballast.write_bytes(b"\0" * (free - room))
            run = _batch(python, extension_zip, tmp_path / "user", keypoints, out)
            errors = [line for line in run.stderr.splitlines() if line.startswith("photo_pose:")]
            outcomes[name] = (run.returncode, errors)
            where = (name, run.returncode, run.stderr[-2000:])
            assert run.returncode == 2, where
            assert "Traceback" not in run.stderr, where
            assert len(errors) == 1 and errors[0].startswith("photo_pose: error:"), where
            assert str(out / name) in errors[0], where                 # the output the disk filled on
            assert {n: (out / n).read_bytes() for n in NAMES} == before, where
            assert sorted(p.name for p in out.iterdir()) == sorted(NAMES), where   # no temporary file
        print(outcomes)             # (-s shows each stage's one line)
    finally:
        subprocess.run(["umount", str(disk)], check=True)
