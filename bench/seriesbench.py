"""Real-mocap benchmark of a photo series: near ends chosen jointly over frames vs frame by frame.

Run::

    python3 -m bench seriesbench --bvh /work/shared/data/mocap/cmu_131_01.bvh

Protocol: the skeleton and truth of :mod:`core.mocap_bench` (``taylor_human`` on the
CMU joints, the subject's own lengths), but each *sequence* is one fixed camera
filming the whole clip: ``cameras`` cameras at azimuths spread evenly over 360°
(plus a seeded offset), elevation uniform in [-10°, 30°], 5 m from the clip's mean
pelvis, looking at it; every ``frames_step``-th frame; perspective projection plus
uniform ``±noise_px`` noise.  Each sequence is reconstructed at ``s = s_min`` per frame
(:func:`core.series.reconstruct_series`) with the continuity term (``continuity``
weight 1) and without it (every frame alone, as :mod:`core.mocap_bench` does).
Measures: per-segment near-end accuracy (all segments, and segments with
``|dz| > 0.2 l``), near-end changes between consecutive frames (the truth's and
each method's), and the similarity-aligned RMS over the 12 keypoints in cm.
"""

from __future__ import annotations

import argparse
from typing import Any, Sequence

import numpy as np

from . import evaluate
from .bvh import read_bvh
from .nearends import (DISTANCE_M, ELEVATION_DEG, FIGURE_PX, IMAGE_PX, look_at, measured_lengths, model_joints)
from core.model import load_model
from core.series.sequence import reconstruct_series


def run(bvh_path: str, cameras: int = 6, seed: int = 0, noise_px: float = 2.0, frames_step: int = 2) -> dict[str, Any]:
    base = load_model("taylor_human")
    world_all = model_joints(base, read_bvh(bvh_path))
    model = base.with_lengths(measured_lengths(base, world_all)[0])
    world = world_all[::frames_step]
    n = len(model.observed)
    rng = np.random.default_rng(seed)
    centre = world[:, model.joint_index(model.root)].mean(0)
    focal = FIGURE_PX * DISTANCE_M / float(np.median(np.ptp(world[:, :n, 1], axis=1)))
    rows = {"series": [], "frames alone": []}
    changes = {"truth": [], "series": [], "frames alone": []}
    for c in range(cameras):
        azimuth = 2 * np.pi * (c + rng.uniform()) / cameras
        elevation = np.radians(rng.uniform(*ELEVATION_DEG))
        eye = centre + DISTANCE_M * np.array([np.cos(elevation) * np.sin(azimuth), np.sin(elevation),
                                              np.cos(elevation) * np.cos(azimuth)])
        rot = look_at(eye[None], centre[None])[0]
        camera = (world - eye) @ rot.T
        depth = -camera[:, :n, 2]
        pixels = np.stack([IMAGE_PX[0] / 2 + focal * camera[:, :n, 0] / depth,
                           IMAGE_PX[1] / 2 - focal * camera[:, :n, 1] / depth], -1)
        pixels += rng.uniform(-noise_px, noise_px, pixels.shape)
        dz = camera[:, model.seg_b, 2] - camera[:, model.seg_a, 2]
        truth_near = dz > 0
        matters = np.abs(dz) > 0.2 * model.lengths
        changes["truth"].append(float((truth_near[1:] != truth_near[:-1]).mean()))
        for name, weight in (("series", 1.0), ("frames alone", 0.0)):
            result = reconstruct_series(model, pixels, continuity=weight)
            aligned = evaluate.align_similarity(result.joints[:, :n], camera[:, :n])
            rows[name].append((float((result.near == truth_near).mean()), float((result.near == truth_near)[matters].mean()),
                               float(100 * evaluate.rms(aligned, camera[:, :n]).mean())))
            changes[name].append(float((result.near[1:] != result.near[:-1]).mean()))
    return {"bvh": bvh_path, "frames": len(world), "cameras": cameras, "noise_px": noise_px, "seed": seed,
            "methods": {name: {"near_accuracy": float(np.mean([r[0] for r in v])),
                               "near_accuracy_matters": float(np.mean([r[1] for r in v])),
                               "rms_cm": float(np.mean([r[2] for r in v]))} for name, v in rows.items()},
            "changes_per_segment_and_frame": {k: float(np.mean(v)) for k, v in changes.items()}}


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python3 -m bench seriesbench", description=__doc__.split("\n")[0])
    parser.add_argument("--bvh", required=True)
    parser.add_argument("--cameras", type=int, default=6)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--noise", type=float, default=2.0)
    parser.add_argument("--step", type=int, default=2)
    args = parser.parse_args(argv)
    r = run(args.bvh, args.cameras, args.seed, args.noise, args.step)
    print(f"{r['bvh']}: {r['frames']} frames x {r['cameras']} fixed cameras, ±{r['noise_px']:g} px, s = s_min, "
          f"subject's lengths")
    print(f"{'':14s} {'near right':>11s} {'|dz|>0.2l':>10s} {'RMS cm':>7s} {'flips/seg/frame':>16s}")
    for name, m in r["methods"].items():
        print(f"{name:14s} {m['near_accuracy']:11.1%} {m['near_accuracy_matters']:10.1%} {m['rms_cm']:7.2f} "
              f"{r['changes_per_segment_and_frame'][name]:16.3f}")
    print(f"{'truth':14s} {'':11s} {'':10s} {'':7s} {r['changes_per_segment_and_frame']['truth']:16.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
