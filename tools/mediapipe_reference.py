"""Make ``tests/core/data/blazepose_reference.json``: what the real MediaPipe 0.10.21 finds on test photos.

Run once in the detector's dev venv (``tools/setup_detector.sh``), with the test venv beside it::

    .venv-mediapipe/bin/python tools/mediapipe_reference.py

The photos are ones that reach the tests legitimately and are read by path, never copied: real
photos shipped as sample data by packages of the test venv (matplotlib's Grace Hopper, scikit-image's
astronaut and cameraman) and the project's own renders (``samples/``). Each is decoded with Pillow
(pinned in both venvs) to 8-bit RGB and given to MediaPipe's own ``pose_landmark_cpu`` graph; the
fixture keeps the detection, the landmark region and the 33 landmarks (pixels, z, visibility,
presence). The walk renders are also run as a video (MediaPipe's tracking: each frame's region from
the previous landmarks, no smoothing), frame by frame. Only numbers are stored, never pixels.
"""

from __future__ import annotations

import glob
import hashlib
import json
import os
import sys

import numpy as np
from PIL import Image
import mediapipe
from mediapipe.python.solution_base import SolutionBase

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
SITE = glob.glob(os.path.join(ROOT, ".venv", "lib", "python3.*", "site-packages"))[0]
GRAPH = os.path.join(os.path.dirname(mediapipe.__file__), "modules", "pose_landmark", "pose_landmark_cpu.binarypb")
PHOTOS = [
    ("site", "matplotlib/mpl-data/sample_data/grace_hopper.jpg"),
    ("site", "skimage/data/astronaut.png"),
    ("site", "skimage/data/camera.png"),
    ("repo", "samples/taylor_pose.png"),
] + [("repo", f"samples/walk/walk_{i:012d}.png") for i in range(0, 12, 3)]
VIDEO = [("repo", f"samples/walk/walk_{i:012d}.png") for i in range(12)]


def path_of(base: str, relative: str) -> str:
    return os.path.join(SITE if base == "site" else ROOT, relative)


def solution(video: bool) -> SolutionBase:
    return SolutionBase(binary_graph_path=GRAPH, side_inputs={
        "model_complexity": 1, "smooth_landmarks": False, "enable_segmentation": False,
        "smooth_segmentation": False, "use_prev_landmarks": video},
        outputs=["pose_landmarks", "pose_detection", "pose_rect_from_detection", "pose_rect_from_landmarks"])


def rect(r, width: int, height: int) -> dict | None:
    if r is None:
        return None
    return {"cx": r.x_center * width, "cy": r.y_center * height, "width": r.width * width,
            "height": r.height * height, "rotation": r.rotation}


def record(result, width: int, height: int) -> dict:
    entry: dict = {"detection": None, "region": rect(result.pose_rect_from_detection, width, height),
                   "next_region": rect(result.pose_rect_from_landmarks, width, height), "landmarks": None}
    if result.pose_detection is not None:
        d = result.pose_detection
        box = d.location_data.relative_bounding_box
        entry["detection"] = {
            "score": d.score[0],
            "box": [box.xmin * width, box.ymin * height, (box.xmin + box.width) * width,
                    (box.ymin + box.height) * height],
            "keypoints": [[k.x * width, k.y * height] for k in d.location_data.relative_keypoints]}
    if result.pose_landmarks is not None:
        entry["landmarks"] = [[p.x * width, p.y * height, p.z * width, p.visibility, p.presence]
                              for p in result.pose_landmarks.landmark]
    return entry


def load(base: str, relative: str) -> tuple[np.ndarray, dict]:
    path = path_of(base, relative)
    with open(path, "rb") as handle:
        digest = hashlib.sha256(handle.read()).hexdigest()
    image = np.asarray(Image.open(path).convert("RGB"))
    return image, {"base": base, "path": relative, "sha256": digest,
                   "size": [int(image.shape[1]), int(image.shape[0])]}


def main() -> int:
    photos = []
    for base, relative in PHOTOS:
        image, meta = load(base, relative)
        with solution(video=False) as pose:
            meta.update(record(pose.process({"image": image}), *meta["size"]))
        photos.append(meta)
        print(relative, "person" if meta["landmarks"] else "no person")
    frames = []
    with solution(video=True) as pose:
        for base, relative in VIDEO:
            image, meta = load(base, relative)
            meta.update(record(pose.process({"image": image}), *meta["size"]))
            frames.append(meta)
    out = os.path.join(ROOT, "tests", "core", "data", "blazepose_reference.json")
    os.makedirs(os.path.dirname(out), exist_ok=True)
    with open(out, "w") as handle:
        json.dump({"mediapipe": mediapipe.__version__, "photos": photos, "video": frames}, handle, indent=1)
    print("wrote", out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
