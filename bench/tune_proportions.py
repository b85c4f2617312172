"""Choose the proportions estimator's percentile and scale window on the training corpus (never on
the held-out subject the phone benchmark reports).

Run::

    python3 -m bench tune-proportions --corpus ../shared/data/mocap/cmu_poses.npz

Every third clip of the corpus (subjects 1, 2, 3, 5, 6, 7) with its segments rescaled by random
factors in [0.9, 1.1] (left and right alike; the corpus's own skeleton is one character), BODY_25
body keypoints (neck and mid_hip the girdles' midpoints) seen by phone cameras (3 m, 26 mm
equivalent, 1080 x 1920 px) at yaws 20, 140 and 260 degrees with +-2 px noise.  For each
(percentile, window) the mean relative error per estimated segment against the clip's own
lengths, best first.  Prints; the module constants of :mod:`core.rigging.proportions` are set by
hand from it.
"""

from __future__ import annotations

import argparse
from typing import Sequence

import numpy as np

from core.model import load_model
from core.rigging import proportions
from . import subjects

PERCENTILES = (90.0, 95.0, 98.0, 99.5)
WINDOWS = (1, 31, 301)
FACTORS = ("spine", "girdle", "upper_arm", "forearm", "pelvis", "thigh", "shin")


def _body(poses: np.ndarray, names: list[str], k: dict[str, float]) -> dict[str, np.ndarray]:
    def j(name: str) -> np.ndarray:
        return poses[:, names.index(name)].astype(float)

    hips = (j("left_hip") + j("right_hip")) / 2
    shoulders = (j("left_shoulder") + j("right_shoulder")) / 2
    neck = hips + k["spine"] * (shoulders - hips)
    out = {"mid_hip": hips, "neck": neck}
    for side in ("left", "right"):
        shoulder = neck + k["girdle"] * (j(f"{side}_shoulder") - shoulders)
        elbow = shoulder + k["upper_arm"] * (j(f"{side}_elbow") - j(f"{side}_shoulder"))
        hip = hips + k["pelvis"] * (j(f"{side}_hip") - hips)
        knee = hip + k["thigh"] * (j(f"{side}_knee") - j(f"{side}_hip"))
        out.update({f"{side}_shoulder": shoulder, f"{side}_elbow": elbow,
                    f"{side}_wrist": elbow + k["forearm"] * (j(f"{side}_wrist") - j(f"{side}_elbow")),
                    f"{side}_hip": hip, f"{side}_knee": knee,
                    f"{side}_ankle": knee + k["shin"] * (j(f"{side}_ankle") - j(f"{side}_knee"))})
    return out


def run(corpus_path: str, seed: int = 1) -> str:
    model = load_model("body25")
    data = np.load(corpus_path)
    names = [str(n) for n in data["joints"]]
    clips = [k for k in data.files if k.startswith("clip_")][::3]
    rng = np.random.default_rng(seed)
    mask = np.asarray(model.scale_mask)
    errors: dict[tuple[float, int], list[float]] = {(p, w): [] for p in PERCENTILES for w in WINDOWS}
    saved = proportions.PERCENTILE, proportions.WINDOW
    try:
        for clip in clips:
            points = _body(data[clip], names, {f: rng.uniform(0.9, 1.1) for f in FACTORS})
            for name in model.observed:
                points.setdefault(name, np.full_like(points["neck"], np.nan))
            for yaw in (20, 140, 260):
                view = subjects.phone_view(points, 3.0, yaw)
                camera = np.stack([view.camera[j] for j in model.observed], 1)
                pixels = np.stack([view.pixels[j] for j in model.observed], 1)
                pixels = pixels + rng.uniform(-2.0, 2.0, pixels.shape)
                extent = np.linalg.norm(camera[:, model.seg_b] - camera[:, model.seg_a], axis=-1)
                for (p, w) in errors:
                    proportions.PERCENTILE, proportions.WINDOW = p, w
                    found = proportions.estimate_series(model, pixels)
                    used = [k for k, seg in enumerate(model.tree) if mask[k] and seg.name in found.lengths]
                    if not used:
                        continue
                    got = np.array([found.lengths[model.tree[k].name] for k in used])
                    true = extent[:, used].mean(0)
                    errors[(p, w)].append(float(np.abs(got / got.sum() / (true / true.sum()) - 1).mean()))
    finally:
        proportions.PERCENTILE, proportions.WINDOW = saved
    lines = [f"{len(clips)} corpus clips x 3 phone cameras, random proportions +-10 %: mean relative error "
             "per segment (percentile, window in frames), best first"]
    for (p, w), values in sorted(errors.items(), key=lambda kv: np.mean(kv[1]) if kv[1] else np.inf):
        lines.append(f"  P{p:g}, window {w}: {100 * np.mean(values):.2f} % ({len(values)} series)"
                     if values else f"  P{p:g}, window {w}: no estimate")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python3 -m bench tune-proportions", description=__doc__.splitlines()[0])
    parser.add_argument("--corpus", required=True)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args(argv)
    print(run(args.corpus, args.seed))
    return 0
