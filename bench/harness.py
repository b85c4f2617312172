"""Shared by the in-Blender test scripts (``tests/blender``) and the in-Blender tools
(``tools/bench_blender.py``, ``tools/bench_series.py``, ``tools/demo_series.py``):
isolate the user folders, build, install and enable the extension, reach its modules.

Runs inside Blender's Python (a bpy venv or a real binary); importable as ``bench.harness`` from the
repository root, or as ``harness`` where a real-Blender test copies it beside the scripts."""

from __future__ import annotations

import os
import sys

REPO = "photo_pose_test"
MODULE = f"bl_ext.{REPO}.photo_pose"


def args() -> list[str]:
    """The script's own arguments: after ``--`` in a real Blender, else ``sys.argv[1:]``."""
    return sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]


def isolate(user_dir: str) -> None:
    """Point Blender's user folders at ``user_dir`` (call before ``import bpy``)."""
    for kind in ("CONFIG", "SCRIPTS", "EXTENSIONS"):
        os.environ[f"BLENDER_USER_{kind}"] = os.path.join(user_dir, kind.lower())


def install(zip_path: str, user_dir: str) -> list[str]:
    """Install the built extension into a temporary user repository and enable it."""
    import bpy

    repo_dir = os.path.join(user_dir, "repo")
    os.makedirs(repo_dir, exist_ok=True)
    bpy.context.preferences.extensions.repos.new(name=REPO, module=REPO, custom_directory=repo_dir,
                                                 source="USER")
    return sorted(bpy.ops.extensions.package_install_files(filepath=zip_path, repo=REPO,
                                                           enable_on_install=True))


def install_from_source(root: str, work: str) -> list[str]:
    """Build the extension from the source tree ``root`` with Blender's own tool (in this bpy)
    into ``work`` and install it into ``work/user`` (the benchmarks' set-up)."""
    import glob
    import subprocess

    import bpy

    tool = os.environ.get("PHOTOPOSE_BLENDER_EXT") or os.path.join(
        bpy.utils.system_resource("SCRIPTS"), "addons_core", "bl_pkg", "cli", "blender_ext.py")
    subprocess.run([sys.executable, tool, "build", "--source-dir", root, "--output-dir", work], check=True,
                   capture_output=True)
    return install(glob.glob(os.path.join(work, "photo_pose-*.zip"))[0], os.path.join(work, "user"))


def make_photo(path: str, width: int, height: int) -> str:
    """Write a plain ``width x height`` PNG at ``path`` (a stand-in photo) and return the path."""
    import bpy

    image = bpy.data.images.new("generated photo", width, height)
    image.filepath_raw, image.file_format = path, "PNG"
    image.save()
    bpy.data.images.remove(image)
    return path


def submodule(name: str):
    import importlib

    return importlib.import_module(f"{MODULE}.{name}")
