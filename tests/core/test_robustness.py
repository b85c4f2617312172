"""Bad input and hostile files against ``python3 -m core``, one table: each case names the finding
of the robustness issue it covers (#15), builds its files, runs the command in a fresh process
and checks the exit status and the one message -- never a traceback, a RuntimeWarning, a hang or
anything on stdout when refused.

``python3 tests/core/test_robustness.py [--root DIR]`` runs the same table against the project
at ``DIR`` (default: this one) and prints it as a Markdown table with what each case did there;
the closing note's before/after table came from it.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE.parent), str(HERE.parent.parent)]   # helpers and core, when run as a script

import pytest  # noqa: E402

from helpers import MEDIAPIPE_LANDMARKS, ROOT  # noqa: E402

SAMPLE = ROOT / "samples" / "taylor_pose.json"
WALK = ROOT / "samples" / "walk"
TIMEOUT = 60          # a FIFO that blocks fails the case instead of hanging the suite


def _sample(tmp: Path, edit: Callable[[dict], None] | None = None, name: str = "in.json",
            encoding: str = "utf-8") -> str:
    doc = json.loads(SAMPLE.read_text())
    if edit:
        edit(doc)
    path = tmp / name
    path.write_text(json.dumps(doc), encoding=encoding)
    return str(path)


def _model(tmp: Path, edit: Callable[[dict], None], encoding: str = "utf-8") -> str:
    doc = json.loads((ROOT / "core" / "model" / "presets" / "taylor_human.json").read_text())
    doc["name"] = "edited"
    edit(doc)
    path = tmp / "model.json"
    path.write_text(json.dumps(doc), encoding=encoding)
    return str(path)


def _with_model(tmp: Path, edit: Callable[[dict], None], missing: str | None = None) -> str:
    model = _model(tmp, edit)

    def change(doc: dict) -> None:
        doc["model"] = model
        if missing:
            doc["points"][missing] = None
    return _sample(tmp, change)


def _length(value: float) -> Callable[[dict], None]:
    def edit(doc: dict) -> None:
        doc["segments"][0]["length"] = value
    return edit


def _chain(joints: int) -> Callable[[dict], None]:
    def edit(doc: dict) -> None:
        doc.clear()
        doc.update(name="big", joints=[f"j{i}" for i in range(joints)], root="j0",
                   segments=[{"name": f"l{i}", "joints": [f"j{i}", f"j{i + 1}"], "length": 1}
                             for i in range(joints - 1)])
    return edit


def _big_chain(tmp: Path, joints: int) -> str:
    """A ``joints``-joint chain zig-zagging across the photo, its fifth joint hidden."""
    model = _model(tmp, _chain(joints))
    points = {f"j{i}": [100.0 + 7.0 * i, 300.0 + 40.0 * (i % 2)] for i in range(joints)}
    points["j5"] = None
    path = tmp / "in.json"
    path.write_text(json.dumps({"model": model, "points": points}))
    return str(path)


def _walk(tmp: Path, count: int = 3) -> Path:
    folder = tmp / "walk"
    folder.mkdir()
    for k in range(count):
        name = f"walk_{k:012d}_keypoints.json"
        (folder / name).write_bytes((WALK / name).read_bytes())
    return folder


def _odd_entries(tmp: Path) -> str:
    folder = _walk(tmp)
    os.mkfifo(folder / "walk_000000000003_keypoints.json")
    (folder / "walk_000000000004_keypoints.json").mkdir()
    os.symlink("nowhere", folder / "walk_000000000005_keypoints.json")
    os.symlink("walk_000000000007_keypoints.json", folder / "walk_000000000006_keypoints.json")
    os.symlink("walk_000000000006_keypoints.json", folder / "walk_000000000007_keypoints.json")
    return str(folder)


def _fifo(tmp: Path, name: str = "in.json") -> str:
    path = tmp / name
    os.mkfifo(path)
    return str(path)


def _loop(tmp: Path) -> str:
    os.symlink(tmp / "b.json", tmp / "a.json")
    os.symlink(tmp / "a.json", tmp / "b.json")
    return str(tmp / "a.json")


def _mediapipe(tmp: Path, sized: bool) -> str:
    doc: dict = {"landmarks": [{"x": 0.4 + 0.005 * k, "y": 0.2 + 0.02 * k, "z": 0.0, "visibility": 0.9}
                               for k, _ in enumerate(MEDIAPIPE_LANDMARKS)]}
    if sized:
        doc.update(image_width=640, image_height=480)
    path = tmp / "pose_0001.json"
    path.write_text(json.dumps(doc), encoding="utf-8-sig")
    return str(path)


def _csv(tmp: Path, rows: str) -> str:
    path = tmp / "points.csv"
    path.write_text("frame,joint,u,v\n" + rows)
    return str(path)


def _big_file(tmp: Path) -> str:
    path = tmp / "big.json"
    path.write_text(json.dumps({"model": "taylor_human", "points": {}, "pad": "x" * 5000}))
    return str(path)


def _bom_openpose(tmp: Path) -> str:
    folder = _walk(tmp, 1)
    path = folder / "walk_000000000000_keypoints.json"
    path.write_text(path.read_text(), encoding="utf-8-sig")
    return str(path)


@dataclass
class Case:
    """One row: ``finding`` is the issue's numbered finding (or "new"); ``argv`` builds the
    files in a temporary folder and returns the command line; ``status`` and ``message`` (a
    substring of stderr) are what must happen."""

    name: str
    finding: str
    argv: Callable[[Path], list[str]]
    status: int
    message: str = ""
    env: dict = field(default_factory=dict)


CASES = [
    Case("segment length 1e300", "4", lambda t: ["reconstruct", _with_model(t, _length(1e300))], 2,
         "length 1e+300 is outside"),
    Case("segment length 1e-300", "4", lambda t: ["reconstruct", _with_model(t, _length(1e-300))], 2,
         "length 1e-300 is outside"),
    Case("missing joint with --s 1e300", "4",
         lambda t: ["reconstruct", _sample(t, lambda d: d["points"].update(left_hand=None)), "--s", "1e300"], 2,
         "more than 1e+06 x s_min"),
    Case("--s 1e300", "new", lambda t: ["reconstruct", str(SAMPLE), "--s", "1e300"], 2, "more than 1e+06 x s_min"),
    Case("--s height:1e300", "new", lambda t: ["reconstruct", str(SAMPLE), "--s", "height:1e300"], 2,
         "more than 1e+06 x s_min"),
    Case("--focal 1e-300", "new", lambda t: ["reconstruct", str(SAMPLE), "--focal", "1e-300"], 2,
         "focal length must be from"),
    Case("1,001-joint model", "6", lambda t: ["reconstruct", _with_model(t, _chain(1001))], 2,
         "at most 1,000"),
    Case("1,000-joint model, a joint to infer", "6", lambda t: ["reconstruct", _big_chain(t, 1000)], 0),
    Case("keypoint folder with a symlink loop, a FIFO, a folder, a dangling link", "4, 7",
         lambda t: ["keypoints", _odd_entries(t)], 0, "walk_000000000006_keypoints.json: skipped: a symbolic link "
         "that loops"),
    Case("a symlink loop as the keypoint file", "4", lambda t: ["keypoints", _loop(t)], 2,
         "loops or points to nothing"),
    Case("FIFO as the reconstruct input", "6", lambda t: ["reconstruct", _fifo(t)], 2, "is a FIFO"),
    Case("FIFO as the keypoint file", "6", lambda t: ["keypoints", _fifo(t)], 2, "is a FIFO"),
    Case("FIFO as the model file", "6",
         lambda t: ["keypoints", _csv(t, "0,left_hand,1,2\n"), "--model", _fifo(t, "model.json")], 2, "is a FIFO"),
    Case("/dev/zero as the keypoint file", "6", lambda t: ["keypoints", "/dev/zero"], 2, "is a device"),
    Case("/dev/zero as the reconstruct input", "6", lambda t: ["reconstruct", "/dev/zero"], 2, "is a device"),
    Case("a file over the size cap", "6", lambda t: ["reconstruct", _big_file(t)], 2,
         "more than the 1,000 an input may have", {"PHOTO_POSE_MAX_INPUT_MB": "0.001"}),
    Case("a size cap that is not a number", "6", lambda t: ["reconstruct", str(SAMPLE)], 2,
         "PHOTO_POSE_MAX_INPUT_MB='lots'", {"PHOTO_POSE_MAX_INPUT_MB": "lots"}),
    Case("truncated CSV row", "7", lambda t: ["keypoints", _csv(t, "0,left_hand,1,2\n1,right_hand,2\n")], 2,
         "points.csv:3: 3 cells but the header has 4 (a truncated row?)"),
    Case("reconstruct JSON with a UTF-8 BOM", "8",
         lambda t: ["reconstruct", _sample(t, encoding="utf-8-sig")], 0),
    Case("OpenPose JSON with a UTF-8 BOM", "8", lambda t: ["keypoints", _bom_openpose(t)], 0),
    Case("model JSON with a UTF-8 BOM", "8",
         lambda t: ["keypoints", _csv(t, "0,left_hand,1,2\n"), "--model",
                    _model(t, lambda d: None, "utf-8-sig")], 0),
    Case("MediaPipe JSON without an image size", "8", lambda t: ["keypoints", _mediapipe(t, False)], 2,
         "--image-size WIDTHxHEIGHT"),
    Case("MediaPipe JSON with --image-size", "8",
         lambda t: ["keypoints", _mediapipe(t, False), "--image-size", "640x480"], 0),
    Case("MediaPipe JSON (BOM) with its own size", "8", lambda t: ["keypoints", _mediapipe(t, True)], 0),
    Case("--image-size 0x480", "8", lambda t: ["keypoints", _mediapipe(t, False), "--image-size", "0x480"], 2,
         "image width 0 is not a positive whole number"),
    Case("--min-confidence 2 (reconstruct)", "8",
         lambda t: ["reconstruct", str(SAMPLE), "--min-confidence", "2"], 2, "--min-confidence 2: must be from 0 to 1"),
    Case("--min-confidence -1 (keypoints)", "8",
         lambda t: ["keypoints", str(WALK), "--min-confidence", "-1"], 2, "--min-confidence -1: must be from 0 to 1"),
    Case("image_size [0, 640]", "8",
         lambda t: ["reconstruct", _sample(t, lambda d: d.update(image_size=[0, 640]))], 2,
         "image width 0 is not a positive whole number"),
    Case("image_size [-640, 640]", "8",
         lambda t: ["reconstruct", _sample(t, lambda d: d.update(image_size=[-640, 640]))], 2,
         "image width -640 is not a positive whole number"),
]


def run_case(case: Case, tmp: Path, root: Path = ROOT) -> subprocess.CompletedProcess:
    argv = case.argv(tmp)
    env = dict(os.environ, **case.env)
    env.pop("PYTHONWARNINGS", None)
    return subprocess.run([sys.executable, "-m", "core", *argv], cwd=root, env=env, capture_output=True,
                          text=True, timeout=TIMEOUT)


def verdict(case: Case, out: subprocess.CompletedProcess) -> str:
    """'' when the case behaved; else what went wrong, in a few words."""
    problems = []
    if "Traceback" in out.stderr:
        problems.append("traceback")
    if "Warning" in out.stderr:
        problems.append("RuntimeWarning printed")
    if out.returncode != case.status:
        problems.append(f"exit {out.returncode}, wanted {case.status}")
    if case.message and case.message not in out.stderr + out.stdout:
        problems.append(f"message {case.message!r} missing")
    if case.status == 2 and (out.stdout or len(out.stderr.strip().splitlines()) != 1):
        problems.append("not one line on stderr alone")
    return "; ".join(problems)


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_each_case_exits_as_stated_with_one_message(case, tmp_path):
    out = run_case(case, tmp_path)
    assert verdict(case, out) == "", f"stdout: {out.stdout[-500:]}\nstderr: {out.stderr[-2000:]}"


def test_every_finding_of_the_core_command_line_has_a_case():
    covered = {f.strip() for case in CASES for f in case.finding.split(",")}
    assert {"4", "6", "7", "8"} <= covered


def _table(root: Path) -> None:
    import tempfile

    print("| case | finding | wanted | here |")
    print("|---|---|---|---|")
    for case in CASES:
        with tempfile.TemporaryDirectory() as tmp:
            try:
                out = run_case(case, Path(tmp), root)
                problem = verdict(case, out)
                first = (out.stderr.strip().splitlines() or [""])[-1][:90].replace("|", "/")
                here = (f"exit {out.returncode}: " + (problem if problem else "as wanted")
                        + (f" (`{first}`)" if problem and first else ""))
            except subprocess.TimeoutExpired:
                here = f"hung (killed after {TIMEOUT} s)"
        print(f"| {case.name} | {case.finding} | exit {case.status} | {here} |", flush=True)


if __name__ == "__main__":
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--root", type=Path, default=ROOT, help="the project to run the table against")
    _table(parser.parse_args().root.resolve())
