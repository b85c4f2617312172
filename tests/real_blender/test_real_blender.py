"""The extension in real Blender binaries, each in a cached debootstrap root
(``tools/blender_root.sh``), and the binary named by ``$BLENDER`` (``local``) besides them:

* ``trixie``: Debian trixie's Blender 4.3.2 (required: its failure fails the suite);
* ``sid``: Debian sid's Blender 5.2.2 LTS, with numpy 2.x and Python 3.14 (optional: when sid's
  Blender does not install today, the stage says so on stderr and in the test output and goes on
  with trixie alone).

In each:

* Blender's own ``--command extension validate`` and ``build`` on the source;
* the single-photo end to end, headless (``blender -b``), with the same checks as bpy's: once
  installed by the harness, once installed as a user does (``--command extension install-file -r
  user_default``) and found enabled as ``bl_ext.user_default.photo_pose`` by the next Blender;
* the headless batch command on that install: ``blender -b -c photo_pose batch`` (``--help``; the
  bundled walk, 48 OpenPose frames, to .blend + BVH + FBX, the .blend then opened by a second
  Blender and its rig, action, keys and frame rate checked; a missing folder exits 2), with the
  batch's wall time printed per binary;
* undo in a real window under Xvfb (bpy as a module has no window, so no undo);
* the real UI driven with xdotool: joints placed with clicks through the camera view (one
  skipped with a right click), the sidebar's own buttons clicked (Auto Near Ends, Create Rig),
  the view turned to the side with Numpad 3 and framed on the rig (clicked to select it), a row
  of the segment list clicked and its flip arrow clicked, and the ``s / s_min`` slider dragged 20 px with the
  mouse, with a screenshot after each step (kept in ``out/screenshots/<binary>/``);
* the photo-series workflow through the real UI (``gui_series.py`` inside Blender,
  ``gui_series_drive.py`` with xdotool): the walk's 48 photos and OpenPose folder set up by script,
  *Solve & Bake Series* clicked (rig keyed, flags listed), a long series' modal bake clicked,
  caught running (screenshot of its status text) and cancelled with Esc (nothing changed), the
  timeline scrubbed with the arrow keys (markers on each frame's keypoints, the photo swapped),
  *Go to Flagged Frame* clicked, the *BVH* button's file browser opened (the export itself is
  called from inside Blender), with the stage's wall time printed per binary.

Every Blender runs in its own session (process group); whatever is left of it (Blender, Xvfb,
the driver) is killed by id when the run ends, and the root's mounts are undone, even when a
step fails.  Without root (for the debootstrap roots) the Debian targets are skipped, saying so
loudly; under ``CI=true`` that skip is a failure (``tests/conftest.py``), as is a window test
skipped for want of a virtual screen.
"""

from __future__ import annotations

import json
import os
import random
import re
import shutil
import signal
import subprocess
import sys
import time
import uuid
import warnings
from pathlib import Path

import numpy as np
import pytest

from blender_checks import (HUMANOID_BONES, HUMANOID_CURVES, check_bone_maps, check_detect, check_single_photo,
                            detect_inputs)
from helpers import ROOT, repeated_walk

SAMPLE = ROOT / "samples" / "taylor_pose.json"
WALK = ROOT / "samples" / "walk"                    # 48 OpenPose BODY_25 frames
LOCAL = os.environ.get("BLENDER")
# $BLENDER adds a local binary; the Debian roots always run too (trixie is required: under CI=true
# its skip -- not root -- is a failure, tests/conftest.py)
TARGETS = (["local"] if LOCAL else []) + ["trixie", "sid"]
OPTIONAL = {"sid"}          # may be uninstallable on a given day; trixie may not
SCRIPTS = ("e2e_single_photo.py", "e2e_installed.py", "e2e_bonemap.py", "gui_undo.py", "fake_layout.py",
           "gui_clicks.py", "gui_locate.py", "gui_drive.py", "gui_clicks.sh", "check_batch_blend.py",
           "gui_series.py", "gui_series_drive.py", "gui_ipc.py", "e2e_detect.py", "gui_detect.py")
RUN_TIMEOUT = 300           # seconds for one Blender run (a loaded 2-core machine)


def say(request, message: str) -> None:
    """Say it on stderr, past pytest's capture (so it shows in the test output, pass or fail)."""
    capture = request.config.pluginmanager.getplugin("capturemanager")
    if capture is not None:
        with capture.global_and_fixture_disabled():
            sys.stderr.write(f"\n*** {message}\n")
            sys.stderr.flush()
    else:
        sys.stderr.write(f"\n*** {message}\n")


def loud(request, message: str) -> None:
    """Say it past pytest's capture, and again in the warnings summary."""
    say(request, message)
    warnings.warn(message, UserWarning, stacklevel=2)


def _session_members(sid: int) -> list[int]:
    """The processes of session ``sid`` (every process one run started, unless it left it)."""
    members = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2:].split()
        if int(fields[3]) == sid:
            members.append(int(entry.name))
    return members


def _run(command: list[str], timeout: int) -> subprocess.CompletedProcess:
    """Run ``command`` in a new session; on return, kill whatever of that session is left."""
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        try:
            stdout, stderr = proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            for pid in _session_members(proc.pid):
                os.kill(pid, signal.SIGKILL)
            stdout, stderr = proc.communicate()
            stderr += f"\nTIMED OUT after {timeout} s: {command}"
        return subprocess.CompletedProcess(command, proc.returncode, stdout, stderr)
    finally:
        for pid in _session_members(proc.pid):  # e.g. an Xvfb whose xvfb-run was killed
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        if proc.poll() is None:
            proc.kill()
            proc.wait()


class Runner:
    """Runs commands in a Debian root (chroot) or with a local Blender."""

    def __init__(self, target: str):
        self.target = target
        self.rootfs: Path | None = None
        self.mounts: list[str] = []
        self.outside: Path | None = None

    def start(self, request) -> None:
        if self.target == "local":
            self.inside = Path(os.environ.get("TMPDIR", "/tmp")) / f"photo-pose-{uuid.uuid4().hex[:8]}"
            self.outside = self.inside
        else:
            started = time.monotonic()
            built = subprocess.run([str(ROOT / "tools" / "blender_root.sh"), self.target], capture_output=True,
                                   text=True, timeout=3600)
            self.root_seconds = time.monotonic() - started
            if built.returncode != 0 and self.target in OPTIONAL:
                message = (f"REAL BLENDER '{self.target}' SKIPPED: Debian {self.target}'s Blender does not install "
                           f"today (tools/blender_root.sh {self.target} exited {built.returncode}); going on with "
                           f"the others. Its words:\n{built.stderr[-1500:].strip()}")
                loud(request, message)
                pytest.skip(message)
            if built.returncode != 0:
                pytest.fail(f"tools/blender_root.sh {self.target} failed:\n{built.stderr[-3000:]}")
            self.rootfs = Path(built.stdout.strip().splitlines()[-1])
            for target, args in (("proc", ["-t", "proc", "proc"]), ("dev", ["--bind", "/dev"])):
                path = self.rootfs / target
                subprocess.run(["mount", *args, str(path)], check=True)
                self.mounts.append(str(path))
            self.inside = Path("/tmp") / f"photo-pose-{uuid.uuid4().hex[:8]}"
            self.outside = self.rootfs / str(self.inside).lstrip("/")
        self.outside.mkdir(parents=True)
        for name in SCRIPTS:
            shutil.copy(ROOT / "tests" / "blender" / name, self.outside / name)
        shutil.copy(ROOT / "bench" / "harness.py", self.outside / "harness.py")  # beside the scripts
        shutil.copy(SAMPLE, self.outside / "sample.json")
        shutil.copy(SAMPLE.with_suffix(".png"), self.outside / "sample.png")

    def env(self, user: str) -> list[str]:
        home = self.inside / user
        return ["env", f"HOME={home}", f"BLENDER_USER_CONFIG={home}/config",
                f"BLENDER_USER_SCRIPTS={home}/scripts", f"BLENDER_USER_EXTENSIONS={home}/extensions"]

    def run(self, args: list[str], user: str = "user", timeout: int = RUN_TIMEOUT) -> subprocess.CompletedProcess:
        command = self.env(user) + args
        if self.rootfs is not None:
            command = ["chroot", str(self.rootfs)] + command
        return _run(command, timeout)

    def blender(self) -> str:
        return LOCAL or "blender"

    def display(self) -> int:
        """A display number no X server uses, here or in another root (the sockets are shared)."""
        used = Path("/proc/net/unix").read_text()
        tmp = (self.rootfs or Path("/")) / "tmp"
        for _ in range(200):
            n = random.randint(100, 899)
            if f"/tmp/.X11-unix/X{n}" not in used and not (tmp / f".X{n}-lock").exists():
                return n
        return 99

    def close(self) -> None:
        if self.outside is not None:
            shutil.rmtree(self.outside, ignore_errors=True)
        for path in reversed(self.mounts):
            if subprocess.run(["umount", path], check=False).returncode != 0:
                subprocess.run(["umount", "-l", path], check=False)  # busy: detach now, free when idle


@pytest.fixture(scope="module", params=TARGETS)
def runner(request):
    if request.param != "local" and os.geteuid() != 0:
        message = (f"REAL BLENDER '{request.param}' SKIPPED: not root (the Debian roots need debootstrap "
                   "and chroot)")
        loud(request, message)
        pytest.skip(message)
    r = Runner(request.param)
    try:
        r.start(request)
        yield r
    finally:
        r.close()


@pytest.fixture(scope="module")
def built_zip(runner) -> Path:
    """Validate and build the source with the real Blender's own extension command."""
    source = runner.outside / "source"
    shutil.copytree(ROOT, source, ignore=shutil.ignore_patterns(".git", ".venv*", "__pycache__", "out"))
    inside = runner.inside / "source"
    validate = runner.run([runner.blender(), "--command", "extension", "validate", str(inside)])
    assert validate.returncode == 0, validate.stdout[-2000:] + validate.stderr[-2000:]
    (runner.outside / "dist").mkdir()
    build = runner.run([runner.blender(), "--command", "extension", "build", "--source-dir", str(inside),
                        "--output-dir", str(runner.inside / "dist")])
    assert build.returncode == 0, build.stdout[-2000:] + build.stderr[-2000:]
    (zip_path,) = (runner.outside / "dist").glob("photo_pose-*.zip")
    return runner.inside / "dist" / zip_path.name


def _result(out: subprocess.CompletedProcess) -> dict:
    assert "Traceback" not in out.stdout + out.stderr, (out.stdout + out.stderr)[-4000:]
    lines = [l for l in out.stdout.splitlines() if l.startswith("RESULT ")]
    assert lines, (out.stdout + out.stderr)[-4000:]
    return json.loads(lines[-1][len("RESULT "):])


def test_real_blender_headless_end_to_end(runner, built_zip):
    work = runner.inside / "e2e"
    (runner.outside / "e2e").mkdir()
    out = runner.run([runner.blender(), "-b", "--python-exit-code", "1", "--python",
                      str(runner.inside / "e2e_single_photo.py"), "--", str(built_zip), str(work),
                      str(runner.inside / "sample.json")], user="e2e")
    assert out.returncode == 0, (out.stdout + out.stderr)[-4000:]
    report = _result(out)
    assert report["blender"].startswith(("4.", "5."))
    check_single_photo(report)


def test_real_blender_detects_joints(runner, built_zip):
    """Detect Joints in Debian's Blender (its own numpy, JPEG and movie decoders): the same checks as the
    bpy tier, against the real MediaPipe's landmarks (``e2e_detect.py``)."""
    made = runner.outside / "detect"
    made.mkdir()
    found = detect_inputs(made)
    inputs = {}
    for key, value in found.items():      # every photo copied into the root (read there by path)
        paths = value if isinstance(value, list) else [value]
        copied = []
        for path in paths:
            target = made / Path(path).name
            if not target.exists():
                shutil.copy(path, target)
            copied.append(str(runner.inside / "detect" / target.name))
        inputs[key] = copied if isinstance(value, list) else copied[0]
    (made / "inputs.json").write_text(json.dumps(inputs))
    (runner.outside / "detect_work").mkdir()
    out = runner.run([runner.blender(), "-b", "--python-exit-code", "1", "--python",
                      str(runner.inside / "e2e_detect.py"), "--", str(built_zip), str(runner.inside / "detect_work"),
                      str(runner.inside / "detect" / "inputs.json")], user="detect", timeout=RUN_TIMEOUT * 2)
    assert out.returncode == 0, (out.stdout + out.stderr)[-4000:]
    fixture = json.loads((ROOT / "tests" / "core" / "data" / "blazepose_reference.json").read_text())
    check_detect(_result(out), fixture)


def test_real_blender_drives_every_rig_family(runner, built_zip):
    """Every layout onto the generated humanoid, Rigify's metarig and generated rig and Mixamo-named
    characters of three sizes, single photo and series, in Debian's Blender (``e2e_bonemap.py``)."""
    shutil.copytree(WALK, runner.outside / "bonemap-walk")
    (runner.outside / "bonemap").mkdir()
    out = runner.run([runner.blender(), "-b", "--python-exit-code", "1", "--python",
                      str(runner.inside / "e2e_bonemap.py"), "--", str(built_zip), str(runner.inside / "bonemap"),
                      str(runner.inside / "sample.json"), str(runner.inside / "bonemap-walk")], user="bonemap",
                     timeout=2 * RUN_TIMEOUT)
    assert out.returncode == 0, (out.stdout + out.stderr)[-4000:]
    check_bone_maps(_result(out))


def install_file(runner, built_zip, user: str) -> Path:
    """``blender --command extension install-file -r user_default -e ZIP`` into ``user``'s temporary
    folders (``BLENDER_USER_*``), as a user installs it: the next Blender run with the same folders
    finds it enabled from the saved preferences.  Returns the installed package's folder (outside)."""
    install = runner.run([runner.blender(), "--command", "extension", "install-file", "-r", "user_default",
                          "-e", str(built_zip)], user=user)
    assert install.returncode == 0, install.stdout[-2000:] + install.stderr[-2000:]
    assert "Traceback" not in install.stdout + install.stderr, install.stdout + install.stderr
    package = runner.outside / user / "extensions" / "user_default" / "photo_pose"
    assert (package / "blender_manifest.toml").is_file(), sorted(p.name for p in package.parent.glob("*"))
    return package


def test_real_blender_install_file_then_end_to_end(runner, built_zip):
    """As a user installs it: ``--command extension install-file -r user_default -e ZIP`` into the
    temporary user folders, then a new ``blender -b`` finds it enabled from the saved preferences
    (not ``--factory-startup``, which ignores them) and the end to end passes on that install."""
    user = "installed"
    install_file(runner, built_zip, user)
    work = runner.inside / "installed-e2e"
    (runner.outside / "installed-e2e").mkdir()
    out = runner.run([runner.blender(), "-b", "--python-exit-code", "1", "--python",
                      str(runner.inside / "e2e_installed.py"), "--", "user_default", str(work),
                      str(runner.inside / "sample.json")], user=user)
    assert out.returncode == 0, (out.stdout + out.stderr)[-4000:]
    (line,) = [l for l in out.stdout.splitlines() if l.startswith("INSTALLED ")]
    installed = json.loads(line[len("INSTALLED "):])
    assert installed["module"] == "bl_ext.user_default.photo_pose"
    assert installed["enabled"] and installed["loaded"], installed
    assert installed["file"].startswith(str(runner.inside / user / "extensions" / "user_default")), installed
    report = _result(out)
    assert report["install"] == ["FINISHED"]
    check_single_photo(report)


def _no_traceback(out: subprocess.CompletedProcess) -> None:
    text = out.stdout + out.stderr
    assert "Traceback" not in text, text[-4000:]


def test_real_blender_batch_command(runner, built_zip, request):
    """The headless batch command as a user runs it, after ``install-file`` (not
    ``--factory-startup``, which ignores the preferences that enable the extension):
    ``blender -b -c photo_pose batch --help``; the bundled walk (48 OpenPose frames) to a .blend,
    BVH and FBX; the .blend opened by a second Blender and checked from Blender's own state
    (``check_batch_blend.py``); a missing keypoint folder exits 2 with one error line.  The
    batch run's wall time is printed per binary, never asserted."""
    user = "batch"
    install_file(runner, built_zip, user)
    shutil.copytree(WALK, runner.outside / "walk")
    (runner.outside / "batch-out").mkdir()
    walk, work = runner.inside / "walk", runner.inside / "batch-out"
    command = [runner.blender(), "-b", "-c", "photo_pose", "batch"]

    helped = runner.run(command + ["--help"], user=user)
    assert helped.returncode == 0, (helped.stdout + helped.stderr)[-4000:]
    _no_traceback(helped)
    for option in ("--keypoints", "--out", "--bvh", "--fbx", "--model"):
        assert option in helped.stdout, (option, helped.stdout[-4000:])

    blend, bvh, fbx = (work / f"walk.{ext}" for ext in ("blend", "bvh", "fbx"))
    started = time.monotonic()
    batch = runner.run(command + ["--keypoints", str(walk), "--model", "taylor_human", "--fps", "24",
                                  "--out", str(blend), "--bvh", str(bvh), "--fbx", str(fbx)], user=user)
    wall = time.monotonic() - started
    # the summary, not the solver's own "done" stage (``photo_pose: done: 48/48 frames, ...``)
    done = [l for l in batch.stdout.splitlines() if re.match(r"photo_pose: done: \d+ frames \(", l)]
    say(request, f"REAL BLENDER '{runner.target}': photo_pose batch on samples/walk (48 frames, .blend + BVH + "
                 f"FBX) took {wall:.1f} s wall time, Blender's start and exit included; its own summary: "
                 f"{done[-1] if done else '(none)'}")
    print(f"batch wall time on {runner.target}: {wall:.2f} s")
    assert batch.returncode == 0, (batch.stdout + batch.stderr)[-4000:]
    _no_traceback(batch)
    progress = [l for l in batch.stdout.splitlines() if l.startswith("photo_pose: near ends: ")]
    assert progress and all(" frames/s, ETA " in l for l in progress), batch.stdout[-4000:]
    assert done and done[-1].startswith("photo_pose: done: 48 frames"), batch.stdout[-4000:]
    for path in (blend, bvh, fbx):
        outside = runner.outside / "batch-out" / path.name
        assert outside.is_file() and outside.stat().st_size > 0, (path, batch.stdout[-3000:])
        assert f"photo_pose: wrote {path}" in batch.stdout, batch.stdout[-3000:]
    bvh_text = (runner.outside / "batch-out" / bvh.name).read_text()
    assert "\nFrames: 48\n" in bvh_text, bvh_text[bvh_text.find("MOTION"):][:200]

    check = runner.run([runner.blender(), "-b", str(blend), "--python-exit-code", "1", "--python",
                        str(runner.inside / "check_batch_blend.py"), "--", "user_default"], user=user)
    assert check.returncode == 0, (check.stdout + check.stderr)[-4000:]
    saved = _result(check)                                   # no traceback either
    assert saved["file"] == str(blend), saved
    assert saved["enabled"] and saved["loaded"], saved       # the same user folders: still enabled
    assert saved["rig_type"] == "ARMATURE" and saved["rig_in_scene"], saved
    assert saved["armatures"] == ["PhotoPoseRig"], saved
    assert saved["slotted"] == (tuple(int(v) for v in saved["blender"].split(".")[:2]) >= (4, 4)), saved
    assert saved["curves"] == HUMANOID_CURVES, saved
    assert saved["keys_per_curve"] == [48], saved
    assert saved["key_frames"] == [1.0, 48.0] and saved["integer_frames"], saved
    assert saved["distinct_key_frames"] == 48, saved
    assert saved["fps"] == 24 and saved["fps_base"] == 1.0, saved
    assert saved["scene_range"] == [1, 48], saved

    missing = runner.inside / "nonexistent"
    bad_out = work / "x.blend"
    bad = runner.run(command + ["--keypoints", str(missing), "--out", str(bad_out)], user=user)
    assert bad.returncode == 2, (bad.stdout + bad.stderr)[-4000:]
    _no_traceback(bad)
    last = bad.stderr.strip().splitlines()[-1] if bad.stderr.strip() else ""
    assert last.startswith("photo_pose: error:") and str(missing) in last, bad.stderr[-2000:]
    assert [l for l in bad.stderr.splitlines() if l.startswith("photo_pose: error:")] == [last], bad.stderr
    assert not (runner.outside / "batch-out" / bad_out.name).exists()


LOGS = ROOT / "out" / "logs"


def keep_logs(runner, name: str, out: subprocess.CompletedProcess, work: Path | None = None) -> None:
    """Keep a real-UI run's logs as artifacts in ``out/logs/<binary>/<name>/``, pass or fail: the
    run's stdout and stderr, and the logs it left in ``work`` (Blender's log, the driver's log with
    every request and answer)."""
    folder = LOGS / runner.target / name
    shutil.rmtree(folder, ignore_errors=True)
    folder.mkdir(parents=True)
    (folder / "stdout.log").write_text(out.stdout)
    (folder / "stderr.log").write_text(out.stderr)
    if work is not None and work.is_dir():
        for path in sorted(work.iterdir()):
            if path.is_file() and path.suffix == ".log" and path.stat().st_size < 5_000_000:   # (the driver's
                # log has every request and answer; the IPC files themselves are not kept)
                shutil.copy(path, folder / path.name)


def _xvfb(runner) -> list[str]:
    if LOCAL and not (shutil.which("xvfb-run") and shutil.which("xdotool")):
        pytest.skip("xvfb-run or xdotool not found next to $BLENDER: window tests need a virtual screen")
    return ["xvfb-run", "-a", "-n", str(runner.display()), "-s", "-screen 0 1280x800x24"]


def test_real_blender_window_undo(runner, built_zip):
    xvfb = _xvfb(runner)
    work = runner.inside / "gui"
    (runner.outside / "gui").mkdir()
    out = runner.run(xvfb + [runner.blender(), "--python", str(runner.inside / "gui_undo.py"),
                             "--", str(built_zip), str(work), str(runner.inside / "sample.json")], user="gui")
    keep_logs(runner, "window_undo", out)
    report = _result(out)
    assert "error" not in report, report.get("error")
    assert report["install"] == ["FINISHED"]
    # operators called as the UI calls them, no undo step pushed by the test: each Ctrl+Z undoes
    # exactly that operator's step, so an operator without UNDO fails here
    assert report["setup"] == [["FINISHED"]] * 3 and report["flip"] == ["FINISHED"]
    assert report["flip_changed"] and report["undo_restored"] and report["redo_flipped"] and report["undo_s"]
    assert report["auto_near"] == ["FINISHED"] and report["auto_changed"]
    assert report["auto_undone"] and report["auto_flip_undone"]
    assert report["auto_map"] == ["FINISHED"]
    # a bone map (auto-map on the generated rig), a flip through it, undone step by step
    assert report["auto_mapped"] and report["mapped_flip_changed"]
    assert report["mapped_undo_restored"] and report["map_undone"]


def test_real_blender_detect_joints_in_a_window(runner, built_zip):
    """Detect Joints on a real photo in a real window (``gui_detect.py``): the markers where MediaPipe
    puts the landmarks, and a screenshot of what the user sees (kept in ``out/screenshots/``)."""
    from PIL import Image

    xvfb = _xvfb(runner)
    (runner.outside / "gui_detect").mkdir()
    photo = Path(detect_inputs(runner.outside / "gui_detect")["camera"])
    shutil.copy(photo, runner.outside / "gui_detect" / photo.name)
    out = runner.run(xvfb + [runner.blender(), "--python", str(runner.inside / "gui_detect.py"), "--", str(built_zip),
                             str(runner.inside / "gui_detect"), str(runner.inside / "gui_detect" / photo.name)],
                     user="gui_detect")
    keep_logs(runner, "detect_window", out)
    report = _result(out)
    assert "error" not in report, report.get("error")
    assert report["install"] == ["FINISHED"] and report["add_photo"] == ["FINISHED"]
    assert report["detect"] == ["FINISHED"] and report["create_rig"] == ["FINISHED"]
    fixture = json.loads((ROOT / "tests" / "core" / "data" / "blazepose_reference.json").read_text())
    names = __import__("core.keypoints.layouts", fromlist=["layout"]).layout("mediapipe_pose33").keypoints
    (entry,) = [p for p in fixture["photos"] if p["path"].endswith("camera.png")]
    landmarks = dict(zip(names, entry["landmarks"]))
    for joint in ("left_shoulder", "right_shoulder", "left_hip", "right_hip", "nose"):
        marker = report["markers"][joint]
        assert abs(marker[0] - landmarks[joint][0]) < 0.5 and abs(marker[1] - landmarks[joint][1]) < 0.5, joint
    assert report["redraws"] >= 2                          # drawn after the last change, not slept on
    shot = runner.outside / "gui_detect" / "detect-joints.png"
    assert report["screenshot"].endswith("detect-joints.png"), report["screenshot"]
    shots = ROOT / "out" / "screenshots" / runner.target
    shots.mkdir(parents=True, exist_ok=True)
    shutil.copy(shot, shots / "detect-joints.png")         # kept for tools/docs_screenshots.sh
    image = np.asarray(Image.open(shot).convert("RGB"))
    assert image.shape == (800, 1280, 3) and image.std() > 20


SHOTS = ("1-placing-joints.png", "2-joints-placed.png", "3-auto-near-ends.png", "4-create-rig.png",
         "5-side-view.png", "6-select-segment.png", "7-flip-near-end.png", "8-drag-scale.png",
         "9-side-view-inset.png", "10-flip-key.png", "11-marker-moved.png", "12-ruler.png",
         "13-overlay-on.png", "14-overlay-off.png")


def test_real_blender_drives_the_ui(runner, built_zip):
    """The real UI, as a user drives it (``gui_drive.py``: xdotool clicks, wheel and a drag;
    ``gui_clicks.py``: Blender's side, which finds the buttons with its own hit test and
    records its state after each step).  Asserted from Blender's state after each step."""
    xvfb = _xvfb(runner)
    work = runner.inside / "clicks"
    (runner.outside / "clicks").mkdir()
    out = runner.run(xvfb + ["sh", str(runner.inside / "gui_clicks.sh"), runner.blender(), str(runner.inside),
                             str(built_zip), str(work), str(runner.inside / "sample.json")], user="clicks")
    keep_logs(runner, "drives_the_ui", out, runner.outside / "clicks")
    shots = ROOT / "out" / "screenshots" / runner.target
    shutil.rmtree(shots, ignore_errors=True)                     # this run's screenshots only
    shots.mkdir(parents=True)
    for name in SHOTS:                                            # kept as test artifacts, even on failure
        if (runner.outside / "clicks" / name).exists():
            shutil.copy(runner.outside / "clicks" / name, shots / name)
    assert "driver failed" not in out.stdout, out.stdout[-3000:]
    report = _result(out)                 # no traceback: the sidebar drew at every step without one
    assert "error" not in report, report.get("error")
    assert report["invoke"] == ["RUNNING_MODAL"] and report["tab"] == "Photo Pose"
    # Add Photo on the startup scene: the cube kept, the viewport looking through the photo's camera
    assert report["cube_kept"] and report["view_before_add_photo"] == "PERSP"
    assert report["view_after_add_photo"] == "CAMERA"
    # Place Joints frames the whole photo in the part of the view the sidebar does not cover
    (fx0, fy0, fx1, fy1), (vx0, vy0, vx1, vy1) = report["frame_px"], report["visible_px"]
    assert vx1 < report["region_width"] - 100 and vx1 - vx0 > 300, report       # the sidebar overlaps the view
    assert vx0 <= fx0 and fx1 <= vx1 and vy0 <= fy0 and fy1 <= vy1, (report["frame_px"], report["visible_px"])
    assert max(fx1 - fx0, fy1 - fy0) > 0.6 * min(vx1 - vx0, vy1 - vy0)     # and large, not a speck
    steps = report["steps"]

    placed = steps["placed"]
    assert placed["waited"] and placed["operator"]["idname"] == "photo_pose.place_joints"
    assert "left_elbow" not in placed["markers"]                  # right-clicked: hidden
    assert set(placed["markers"]) == set(report["expected"])
    worst = max(max(abs(a - b) for a, b in zip(placed["markers"][j], p)) for j, p in report["expected"].items())
    assert worst < 1.0, worst                                     # within 1 px of the pixel clicked
    assert placed["rig"] is None

    auto = steps["auto_near"]
    assert auto["waited"] and auto["operator"]["idname"] == "photo_pose.auto_near_ends"

    rig = steps["rig"]
    assert rig["waited"] and rig["operator"]["idname"] == "photo_pose.create_rig"
    assert rig["rig"] is not None and rig["bones"] == HUMANOID_BONES and len(rig["near"]) == 11
    assert rig["rig_reprojection_px"] < 0.5                       # posed: every joint on its marker

    # a click on the rig, waited for (Blender ran view3d.select), that selected it (within 3 tries)
    assert steps["select_rig"]["waited"] and steps["select_rig"]["operator"]["idname"] == "view3d.select"
    assert rig["rig"] in steps["select_rig"]["selected"] and 1 <= steps["select_rig"]["attempt"] <= 3
    assert rig["view"] == "CAMERA" and steps["side"]["view"] == "ORTHO"      # Numpad 3: from the side

    select = steps["select"]                                     # a click on a row of the list
    assert select["waited"] and select["segment_index"] != steps["before_select"]["segment_index"]
    flip = steps["flip"]
    assert flip["waited"] and flip["operator"]["idname"] == "photo_pose.flip_near_end"
    segment = flip["operator"]["properties"]["segment"]
    assert segment == list(select["near"])[select["segment_index"]]      # the arrow in that row
    located = report["located"]["bpy.ops.photo_pose.flip_near_end("]["id"]
    assert f'"{segment}"' in located or f"'{segment}'" in located  # the arrow clicked is the one found
    assert flip["near"][segment] != select["near"][segment]      # that segment's near end flipped
    assert {k: v for k, v in flip["near"].items() if k != segment} == \
           {k: v for k, v in select["near"].items() if k != segment}
    assert flip["pose"] != select["pose"] and flip["rig_reprojection_px"] < 0.5

    before, drag = steps["before_drag"], steps["drag"]
    assert drag["waited"] and drag["s"] > before["s"] > 0         # dragged right: s grew
    assert before["s"] == pytest.approx(before["s_min"], rel=1e-6)  # from s_min (float32 in the UI)
    assert drag["drag_px"] == 20 and drag["s"] / drag["s_min"] < 1.25   # a 20 px drag: under 25 % (#14)
    assert drag["pose"] != before["pose"]                         # the rig re-posed live
    assert drag["rig_reprojection_px"] < 0.5                      # and still lies on the markers
    assert drag["near"] == before["near"] and drag["markers"] == before["markers"]

    # F in the camera view (#14): the selected segment flips back, and the side-view inset shows it
    again, key = steps["camera_again"], steps["key_flip"]
    assert again["view"] == "CAMERA" and key["waited"] and key["operator"]["idname"] == "photo_pose.flip_near_end"
    assert key["near"][segment] == select["near"][segment] and key["near"] != again["near"]
    assert key["rig_reprojection_px"] < 0.5
    assert steps["inset"]["inset_px"] > 100, steps["inset"]           # the inset redrew the flip
    assert steps["inset"]["outside_px"] < steps["inset"]["inset_px"] / 4, steps["inset"]
    # a marker moved with G (#14): the rig follows it live, still on every marker
    moved, was = steps["marker_moved"], steps["before_move"]
    assert steps["select_marker"]["waited"] and 1 <= steps["select_marker"]["attempt"] <= 3
    assert moved["waited"] and moved["operator"]["idname"] == "transform.translate"
    shift = [a - b for a, b in zip(moved["markers"]["left_hand"], was["markers"]["left_hand"])]
    assert abs(shift[0]) > 3, shift                              # the marker moved with the mouse
    assert {j: p for j, p in moved["markers"].items() if j != "left_hand"} == \
           {j: p for j, p in was["markers"].items() if j != "left_hand"}
    assert moved["pose"] != was["pose"] and moved["rig_reprojection_px"] < 0.5, moved
    assert moved["status"].startswith("left hand moved: posed again"), moved["status"]
    # the height ruler (#14): two clicks on the photo, 500 px apart, set s from that height
    ruler = steps["ruler"]
    assert ruler["waited"] and ruler["operator"]["idname"] == "photo_pose.measure_height"
    assert ruler["height_px"] == pytest.approx(500.0, abs=2.0), ruler["height_px"]   # a click is +-1 px
    assert ruler["s"] == pytest.approx(ruler["s_from_height"], rel=1e-5) and ruler["s"] != steps["before_ruler"]["s"]
    assert ruler["rig_reprojection_px"] < 0.5
    # the joint overlay is drawn (#14): clicking its toggle off changes the pixels around a marker
    assert steps["ruler"]["show_joints"] and steps["overlay_off"]["waited"] and not steps["overlay_off"]["show_joints"]
    assert steps["overlay"]["inset_px"] > 60, steps["overlay"]

    for name in SHOTS:
        assert (shots / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name


SERIES_SHOTS = ("series-1-setup.png", "series-2-baked.png", "series-3-progress.png", "series-4-cancelled.png",
                "series-5-scrub.png", "series-6-flagged.png", "series-7-bvh-browser.png")
LONG_REPEATS = 30           # the walk's 48 OpenPose files, 30 times: a 1,440-frame series
# taylor_human joint -> BODY_25 keypoint index (samples/walk/README.md: hand = wrist, foot = ankle)
BODY25 = {"right_shoulder": 2, "right_elbow": 3, "right_hand": 4, "left_shoulder": 5, "left_elbow": 6,
          "left_hand": 7, "right_hip": 9, "right_knee": 10, "right_foot": 11, "left_hip": 12, "left_knee": 13,
          "left_foot": 14}


def _walk_keypoints(frame: int) -> dict:
    """The walk's OpenPose keypoints shown at scene ``frame`` (frame 1 is file 0), read from the file:
    ``{joint: (u, v) or None}`` (None: not detected, ``0, 0, 0``)."""
    doc = json.loads((WALK / f"walk_{frame - 1:012d}_keypoints.json").read_text())
    flat = doc["people"][0]["pose_keypoints_2d"]
    points = {}
    for joint, k in BODY25.items():
        u, v, c = flat[3 * k:3 * k + 3]
        points[joint] = None if c == 0 else (u, v)
    return points


def _check_frame(step: dict, name: str) -> float:
    """At the frame ``step`` shows: the photo is that frame's PNG, every marker sits on that frame's
    keypoint (pixels from the marker's local position: ``u = x * longer + w / 2``,
    ``v = h / 2 - y * longer``, bridge/photo.py's local_to_pixel) and undetected joints are hidden.
    Returns the worst distance in pixels."""
    frame = step["frame"]
    assert step["image"] == f"walk_{frame - 1:012d}.png", (name, frame, step["image"])
    width, height = step["image_size"]
    longer = max(width, height)
    want = _walk_keypoints(frame)
    assert set(step["markers"]) == set(want), (name, sorted(step["markers"]))
    worst = 0.0
    for joint, marker in step["markers"].items():
        if want[joint] is None:
            assert marker["hidden"], (name, frame, joint)
            continue
        assert not marker["hidden"], (name, frame, joint)
        x, y = marker["location"]
        u, v = x * longer + width / 2, height / 2 - y * longer
        worst = max(worst, abs(u - want[joint][0]), abs(v - want[joint][1]))
    assert worst < 1e-3, (name, frame, worst)
    return worst


def test_real_blender_series_ui(runner, built_zip, request):
    """The photo-series workflow as a user drives it through the real UI (``gui_series_drive.py``:
    xdotool clicks and keys; ``gui_series.py``: Blender's side, which sets the series up by script,
    finds the buttons with Blender's own hit test and records Blender's state after each step).
    The stage's wall time is printed, never asserted."""
    xvfb = _xvfb(runner)
    work = runner.outside / "series"
    work.mkdir()
    shutil.copytree(WALK, work / "walk")
    long_dir = work / "long"
    long_dir.mkdir()
    long_frames = repeated_walk(long_dir, LONG_REPEATS)
    inside = runner.inside / "series"
    started = time.monotonic()
    out = runner.run(xvfb + ["sh", str(runner.inside / "gui_clicks.sh"), runner.blender(), str(runner.inside),
                             str(built_zip), str(inside), str(inside / "walk"), "gui_series.py",
                             "gui_series_drive.py", str(inside / "long")], user="series")
    wall = time.monotonic() - started
    keep_logs(runner, "series_ui", out, work)
    say(request, f"REAL BLENDER '{runner.target}': the series UI stage (Blender with a window, bake, a "
                 f"{long_frames}-frame bake cancelled, scrubbing, flags, export) took "
                 f"{wall:.1f} s wall time")
    shots = ROOT / "out" / "screenshots" / runner.target
    shots.mkdir(parents=True, exist_ok=True)
    for old in shots.glob("series-*"):                       # this run's screenshots only
        old.unlink()
    for name in SERIES_SHOTS + ("drive.log", "blender.log"):     # kept as test artifacts, even on failure
        if (work / name).exists():
            shutil.copy(work / name, shots / f"series-{name}" if name.endswith(".log") else shots / name)
    assert "driver failed" not in out.stdout, out.stdout[-3000:]
    report = _result(out)                 # no traceback: the sidebar drew at every step without one
    assert "error" not in report, report.get("error")
    assert report["install"] == ["FINISHED"] and report["tab"] == "Photo Pose"
    steps = report["steps"]
    version = tuple(int(v) for v in report["blender"].split(".")[:2])

    # 1. Set up by script: 48 photos as a series, the OpenPose folder on it.
    assert report["add_photo"] == ["FINISHED"] and report["import"] == ["FINISHED"], report
    setup = steps["setup"]
    assert setup["photos"] == 48 and setup["series_frames"] == 48 and setup["frame_range"] == [1, 48]
    assert setup["frame"] == 1 and setup["rig"] is None and setup["flags"] == []
    _check_frame(setup, "setup")

    # 2. Solve & Bake Series clicked: the rig, 48 keys per F-Curve, the flags listed and drawn.
    baked = steps["baked"]
    assert baked["waited"] and baked["operator"]["idname"] == "photo_pose.bake_series", baked["operator"]
    assert baked["rig"] is not None and baked["rig_type"] == "ARMATURE" and baked["rig_in_scene"]
    assert baked["slotted"] == (version >= (4, 4))
    assert baked["curves"] == HUMANOID_CURVES, baked["curves"]
    assert baked["keys_per_curve"] == [48], baked["keys_per_curve"]
    assert baked["key_frames"] == [float(f) for f in range(1, 49)]
    assert len(baked["flags"]) >= 1 and baked["modal"] == []
    assert report["located"][".figures[0].flag_index"]["found"]          # the flags list is drawn
    assert steps["flags_drawn"]["flags"] == baked["flags"]

    # 3. A long series' bake caught running, then Esc: cancelled, nothing changed.
    assert report["long_add_photo"] == ["FINISHED"] and report["long_import"] == ["FINISHED"], report
    before, running, cancelled = steps["long_before"], steps["running"], steps["cancelled"]
    assert before["scene"] == report["scenes"]["long"] != report["scenes"]["walk"]
    assert before["series_frames"] == LONG_REPEATS * 48 and before["rig"] is None and before["modal"] == []
    assert running["waited"] and "photo_pose.bake_series" in running["modal"], running["modal"]  # the click started it
    # held after its first real step until Esc (gui_series.hold_next_bake), then closed by Esc
    stage, done, total = report["held_at"]
    assert stage and 0 < done <= total and report["held_closed"], report["held_at"]
    assert running["objects"] == before["objects"] and running["rig"] is None  # nothing written while it runs
    assert cancelled["waited"] and "photo_pose.bake_series" not in cancelled["modal"], cancelled["modal"]
    assert cancelled["operator"] == before["operator"]   # not in the history: it did not finish
    said = report["reports"]["cancelled"]                 # the Info log: what the status bar showed
    assert any("series bake cancelled: nothing was changed" in line for line in said), said
    assert not any("baked 7200" in line or f"baked {LONG_REPEATS * 48}" in line for line in said), said
    for key in ("objects", "actions", "all_keys", "rig", "flags", "solved", "markers", "frame", "image"):
        assert cancelled[key] == before[key], key
    assert cancelled["rig"] is None and cancelled["flags"] == [] and not cancelled["solved"]

    # 4. Scrubbing with the arrow keys: the markers on each frame's keypoints, the photo swapped.
    start = steps["scrub_start"]
    assert start["scene"] == report["scenes"]["walk"] and start["frame_range"] == [1, 48]
    frames = [start["frame"]]
    for name in ("right_1", "right_2", "right_3", "end", "left"):
        step = steps[name]
        assert step["waited"], (name, step["frame"])
        frames.append(step["frame"])
        _check_frame(step, name)
    first = frames[0]
    assert frames == [first, first + 1, first + 2, first + 3, 48, 47], frames   # Right, Shift+Right, Left

    # 5. Go to Flagged Frame: the selected flag's frame, first the first flag, then the last row clicked.
    flags = baked["flags"]
    jumped_first = steps["jumped_first"]
    assert jumped_first["waited"] and jumped_first["operator"]["idname"] == "photo_pose.jump_to_flag"
    assert jumped_first["flag_index"] == 0 and jumped_first["frame"] == flags[0][0], (jumped_first["frame"], flags)
    _check_frame(jumped_first, "jumped_first")
    selected, jumped = steps["flag_selected"], steps["jumped"]
    assert selected["waited"] and selected["flag_index"] != steps["before_flag"]["flag_index"]
    assert jumped["waited"] and jumped["operator"]["idname"] == "photo_pose.jump_to_flag"
    assert jumped["frame"] == flags[selected["flag_index"]][0] != flags[0][0], (jumped["frame"], flags)
    _check_frame(jumped, "jumped")
    # Shift+Left, then Right 20 times: frame 21, where the left elbow was not detected: its marker hid
    hidden = [frame for frame in range(1, 49) if None in _walk_keypoints(frame).values()]
    assert steps["home"]["waited"] and steps["home"]["frame"] == 1
    assert steps["hidden"]["waited"] and steps["hidden"]["frame"] == 21 and 21 in hidden, hidden
    _check_frame(steps["hidden"], "hidden")

    # 6. The BVH button clicked: Blender's file browser, a name typed, Export: the file, 48 frames.
    browser = report["file_browser"][0]
    assert browser["open"] and "photo_pose.export_animation" in browser["modal"], browser
    assert browser["filename"].lower() == "untitled.bvh", browser
    export = steps["export"]
    assert export["waited"] and not export["file_browser"] and export["modal"] == [], export   # closed
    written = Path(browser["directory"]) / "series-ui.bvh"
    text = (runner.outside / written.relative_to(runner.inside)).read_text()
    assert "\nFrames: 48\n" in text, text[text.find("MOTION"):][:200]
    said = report["reports"]["end"]
    assert any(line.startswith("bpy.ops.photo_pose.export_animation(") and str(written) in line and "BVH" in line
               for line in said), said[-5:]
    assert any(line.startswith("exported ") and f"frames 1-48 to {written}" in line for line in said), said[-5:]

    for name in SERIES_SHOTS:
        assert (shots / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
