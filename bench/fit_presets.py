"""Fit the human presets' girdles and spine to joint centres (where detectors put their keypoints).

Run::

    python3 -m bench fit-presets --corpus ../shared/data/mocap/cmu_poses.npz [--write]

Winter's table (the presets' source) gives the limbs between joint centres (upper arm 0.186H,
forearm 0.146H, thigh 0.245H, leg 0.246H), but its shoulder width (0.259H, bi-acromial) and hip
width (0.191H) are outer breadths: BODY_25, COCO and MediaPipe put their shoulder and hip keypoints
near the joint centres, narrower than that, hips about half as wide.  This fits the shoulder width
(shoulder joint centre to shoulder joint centre), the hip width (hip joint centre to hip joint
centre) and the spine (hip centres' midpoint to shoulder centres' midpoint) to the mean over the
corpus (CMU motion capture, retargeted onto one character), expressed in the presets' units of
H/100 through the four limbs: the corpus's mean upper arm + forearm + thigh + leg is set equal to
Winter's 82.3.  ``--write`` puts the fitted lengths into ``body25``, ``coco17`` and ``mediapipe_pose``
(``body25``'s girdles are halves: its neck and mid_hip are the girdles' midpoints).
"""

from __future__ import annotations

import argparse
import json
import os
from typing import Sequence

import numpy as np

PRESETS = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "core", "model", "presets")
WINTER_LIMBS = 18.6 + 14.6 + 24.5 + 24.6
#: preset -> {segment: (measure, fraction of it)}
TARGETS = {
    "body25": {"left_shoulder_girdle": ("shoulder_width", 0.5), "right_shoulder_girdle": ("shoulder_width", 0.5),
               "left_pelvic_girdle": ("hip_width", 0.5), "right_pelvic_girdle": ("hip_width", 0.5),
               "spine": ("spine", 1.0)},
    "coco17": {"shoulder_girdle": ("shoulder_width", 1.0), "pelvic_girdle": ("hip_width", 1.0), "spine": ("spine", 1.0)},
    "mediapipe_pose": {"shoulder_girdle": ("shoulder_width", 1.0), "pelvic_girdle": ("hip_width", 1.0),
                       "spine": ("spine", 1.0)},
}
NOTE = ("Girdles and spine fitted to joint centres (python3 -m bench fit-presets): the mean over the CMU "
        "motion-capture corpus cmu_poses.npz (subjects 1, 2, 3, 5, 6, 7, retargeted onto one character; "
        "mocap.cs.cmu.edu, funded by NSF EIA-0196217) of the shoulder-centre and hip-centre distances and "
        "of the hip-midpoint to shoulder-midpoint spine, in H/100 through the limbs (the corpus's upper "
        "arm + forearm + thigh + leg = Winter's 82.3): shoulder width {shoulder_width:.2f}, hip width "
        "{hip_width:.2f}, spine {spine:.2f} (Winter's outer breadths 25.9 and 19.1 are wider than the "
        "keypoints detectors place).")


def measure(corpus_path: str) -> dict[str, float]:
    data = np.load(corpus_path)
    names = [str(n) for n in data["joints"]]
    poses = np.concatenate([data[k] for k in data.files if k.startswith("clip_")]).astype(float)

    def j(name: str) -> np.ndarray:
        return poses[:, names.index(name)]

    def length(a: np.ndarray, b: np.ndarray) -> float:
        return float(np.linalg.norm(a - b, axis=-1).mean())

    limbs = sum(length(j(f"{side}_{p}"), j(f"{side}_{q}")) for side in ("left", "right")
                for p, q in (("shoulder", "elbow"), ("elbow", "wrist"), ("hip", "knee"), ("knee", "ankle"))) / 2
    unit = WINTER_LIMBS / limbs
    shoulders = (j("left_shoulder") + j("right_shoulder")) / 2
    hips = (j("left_hip") + j("right_hip")) / 2
    return {"shoulder_width": unit * length(j("left_shoulder"), j("right_shoulder")),
            "hip_width": unit * length(j("left_hip"), j("right_hip")),
            "spine": unit * length(shoulders, hips), "poses": float(len(poses))}


def write(fitted: dict[str, float]) -> list[str]:
    out = []
    for preset, targets in TARGETS.items():
        path = os.path.join(PRESETS, f"{preset}.json")
        with open(path, encoding="utf-8") as handle:
            doc = json.load(handle)
        for seg in doc["segments"]:
            if seg["name"] in targets:
                what, part = targets[seg["name"]]
                seg["length"] = round(fitted[what] * part, 2)
        note = NOTE.format(**fitted)
        source = doc["source"].split(" Girdles and spine fitted to joint centres")[0]
        doc["source"] = source + " " + note
        with open(path + ".tmp", "w", encoding="utf-8") as handle:
            json.dump(doc, handle, indent=2, ensure_ascii=False)
            handle.write("\n")
        out.append(path)
    for path in out:
        os.replace(path + ".tmp", path)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python3 -m bench fit-presets", description=__doc__.splitlines()[0])
    parser.add_argument("--corpus", required=True, help="cmu_poses.npz")
    parser.add_argument("--write", action="store_true", help="write the fitted lengths into the presets")
    args = parser.parse_args(argv)
    fitted = measure(args.corpus)
    print(f"{int(fitted['poses'])} poses; in H/100: shoulder width {fitted['shoulder_width']:.2f} (Winter 25.9), "
          f"hip width {fitted['hip_width']:.2f} (Winter 19.1), spine {fitted['spine']:.2f} (Winter 28.8)")
    if args.write:
        for path in write(fitted):
            print(f"wrote {path}")
    return 0
