"""``python3 -m core`` fuzzed (issue #15): 10,000 random command lines and input files --
mutated reconstruct documents, OpenPose/COCO/MediaPipe/CSV keypoint files, model files, and
options with extreme, malformed or hostile values -- run through :func:`core.cli.main` in this
process.  Every one must end in exit 0 (JSON on stdout, finite) or exit 2 (one message on
stderr, nothing on stdout): never an exception (a traceback), never a RuntimeWarning.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import tempfile
import warnings

from hypothesis import event, given, settings
from hypothesis import strategies as st

from helpers import MEDIAPIPE_LANDMARKS, QUIET, ROOT, _SOAK as SOAK, mutated
from core import cli

SAMPLE = json.loads((ROOT / "samples" / "taylor_pose.json").read_text())
OPENPOSE = json.loads((ROOT / "samples" / "walk" / "walk_000000000000_keypoints.json").read_text())
MODEL = json.loads((ROOT / "core" / "model" / "presets" / "chain.json").read_text())
MEDIAPIPE = {"image_width": 640, "image_height": 480,
             "landmarks": [{"x": 0.4 + 0.005 * k, "y": 0.2 + 0.02 * k, "z": 0.0, "visibility": 0.9}
                           for k in range(len(MEDIAPIPE_LANDMARKS))]}
COCO = {"images": [{"id": 1, "file_name": "a.png", "width": 640, "height": 480}],
        "annotations": [{"image_id": 1, "category_id": 1, "num_keypoints": 17,
                         "keypoints": [v for k in range(17) for v in (100 + 9 * k, 50 + 20 * k, 2)]}],
        "categories": [{"id": 1, "name": "person", "keypoints": [f"k{k}" for k in range(17)]}]}
EXAMPLES = 10_000

NUMBERS = st.sampled_from(["0", "-1", "1e300", "-1e300", "1e-300", "nan", "inf", "-inf", "2", "0.5", "7.5",
                           "1e6", "99999999999999999999", "", "x", "0x10", "1_000"]) | \
    st.floats(allow_nan=True, allow_infinity=True).map(repr)
SCALES = NUMBERS | st.sampled_from(["min", "height:400", "height:0", "height:-5", "height:1e300", "height:",
                                    "parallel:spine", "parallel:", "parallel:tail", "constant", "height:nan"])
SIZES = st.sampled_from(["640x480", "0x480", "-5x5", "1x1", "99999999999x2", "640", "axb", "640x480x3", ""])
TEXT = st.text(st.characters(codec="utf-8", exclude_categories=("Cs",)), max_size=40)


KINDS = ["reconstruct", "openpose", "mediapipe", "coco", "model", "csv", "junk"]


@st.composite
def contents(draw, kind: str | None = None) -> tuple[str, bytes]:
    """An input file: (file name, bytes); of ``kind`` or any."""
    kind = kind or draw(st.sampled_from(KINDS))
    if kind == "junk":
        return draw(st.sampled_from(["in.json", "in.csv", "x_0001_keypoints.json"])), draw(st.binary(max_size=200))
    if kind == "csv":
        rows = draw(st.lists(st.lists(st.sampled_from(["0", "1", "left_hand", "joint_0", "nan", "", "1e300",
                                                         "-4", "x", "3.5", '"a,b"']), max_size=6), max_size=6))
        header = draw(st.sampled_from(["frame,joint,u,v", "frame,joint,u,v,confidence", "frame,person",
                                       "a,b", ""]))
        text = header + "\n" + "\n".join(",".join(r) for r in rows)
        return "points.csv", text.encode("utf-8-sig" if draw(st.booleans()) else "utf-8")
    base = {"reconstruct": SAMPLE, "openpose": OPENPOSE, "mediapipe": MEDIAPIPE, "coco": COCO,
            "model": MODEL}[kind]
    doc = draw(mutated(base)) if draw(st.integers(0, 2)) == 0 else base      # a third edited
    try:
        text = json.dumps(doc)
    except (ValueError, TypeError):
        text = "{"
    name = {"openpose": "walk_000000000007_keypoints.json", "model": "model.json"}.get(kind, "in.json")
    return name, text.encode("utf-8-sig" if draw(st.booleans()) else "utf-8")


@st.composite
def command_lines(draw) -> tuple[list[tuple[str, bytes]], list[str]]:
    """Files to write and the argv, with the file names as ``{NAME}`` placeholders."""
    command = draw(st.sampled_from(["reconstruct", "reconstruct", "keypoints", "keypoints", "models", "junk"]))
    fitting = {"reconstruct": "reconstruct", "keypoints": draw(st.sampled_from(KINDS[1:4] + ["csv"]))}.get(command)
    first = draw(contents(fitting if draw(st.integers(0, 3)) else None))     # mostly a file the command reads
    files = [first] + [f for f in draw(st.lists(contents(), max_size=2)) if f[0] != first[0]]
    target = first[0] if draw(st.integers(0, 4)) else draw(st.sampled_from([f[0] for f in files] + ["."]))
    if command == "junk":
        return files, ["junk"] + draw(st.lists(TEXT, max_size=4))
    if command == "models":
        return files, ["models"]
    argv = [command, "{" + target + "}"]
    options = (["--s", "--focal", "--min-confidence", "--alternatives", "--near", "--clamp"]
               if command == "reconstruct" else
               ["--format", "--model", "--min-confidence", "--person", "--on-error", "--image-size"])
    for option in draw(st.lists(st.sampled_from(options), max_size=3, unique=True)):
        if option == "--clamp":
            argv.append(option)
            continue
        value = {"--s": SCALES, "--focal": NUMBERS, "--min-confidence": NUMBERS,
                 "--alternatives": st.sampled_from(["1", "3", "0", "-1", "1001", "x", "1e3"]),
                 "--near": st.sampled_from(["auto", "given", "far"]),
                 "--format": st.sampled_from(["auto", "openpose", "coco", "mediapipe", "csv", "bvh"]),
                 "--model": st.sampled_from(["taylor_human", "body25", "chain", "octopus", "{model.json}", ""]),
                 "--person": st.sampled_from(["largest", "confident", "0", "3", "-1", "tallest"]),
                 "--on-error": st.sampled_from(["stop", "skip", "ignore"]),
                 "--image-size": SIZES}[option]
        argv += [option, draw(value)]
    return files, argv


def _run(files: list[tuple[str, bytes]], argv: list[str]) -> tuple[int, str, str]:
    with tempfile.TemporaryDirectory() as folder:
        for name, data in files:
            with open(os.path.join(folder, name), "wb") as handle:
                handle.write(data)
        names = {"{" + name + "}": os.path.join(folder, name) for name, _ in files}
        names["{.}"] = folder
        names.setdefault("{model.json}", os.path.join(folder, "model.json"))
        real = [names.get(arg, arg) for arg in argv]
        real = real[1:] if real[0] == "junk" else real
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), \
                warnings.catch_warnings():
            warnings.simplefilter("error")           # a warning would be printed beside the message
            code = cli.main(real)
    return code, out.getvalue(), err.getvalue()


@settings(max_examples=EXAMPLES * SOAK, deadline=None, suppress_health_check=QUIET)
@given(case=command_lines())
def test_the_core_command_line_never_raises(case):
    files, argv = case
    code, out, err = _run(files, argv)
    event(f"{argv[0]} exit {code}")     # --hypothesis-show-statistics: the mix of commands and outcomes
    assert code in (0, 2), (argv, code, err[-500:])
    if code == 2:
        assert not out and err.strip(), (argv, out[-300:], err[-300:])
    elif argv[0] in ("reconstruct", "keypoints"):
        json.loads(out, parse_constant=lambda name: (_ for _ in ()).throw(AssertionError(f"{name} in {argv}")))
