"""A held-out subject filmed by a phone: what the real camera and the subject's own proportions buy.

Run::

    python3 -m bench phone --bvh ../shared/data/mocap/cmu_131_01.bvh

Protocol: CMU subject 131 (not in the corpus the learned prior and the presets' girdles were fitted
to), every ``--every``-th frame (default 4: 30 fps), BODY_25 keypoints (:mod:`bench.subjects`) seen by
fixed phone cameras (1080 x 1920 px, 26 mm-equivalent lens, principal point at the centre) ``--distance``
m from the mean pelvis, 10 degrees above it, at seven yaws (0, 35, 70, 110, 160, 220, 300 degrees from
the subject's start facing), uniform noise in +-``--noise`` px.  Error: RMS over the 14 body joints
(neck, mid_hip, shoulders, elbows, wrists, hips, knees, ankles) after a per-frame similarity alignment
onto the camera-frame truth, in cm, mean over frames and cameras.

1. *Single photo, true near ends, the subject's true lengths* (mean 3D length over the clip), ``s = s_min``:
   scaled orthography vs the exact pinhole solver with the focal known (its near ends read from the
   truth as it reads them, :func:`core.solve.perspective.near_of`).
2. *Series end to end*: :func:`core.series.sequence.reconstruct_series` with everything automatic
   (near ends, ``s = s_min``) and the lengths of the preset, of the estimate from the series
   (:func:`core.rigging.proportions.estimate_series`, the batch's default) or the truth; orthographic
   vs the focal known.
3. *Lengths*: the series' estimate against the truth (both normalised over the estimated segments),
   mean relative error per segment, beside the preset's.
4. *Cost*: the whole clip (every frame) through one camera, solved orthographically and through the
   pinhole (wall time, one run).
Prints; asserts nothing.
"""

from __future__ import annotations

import argparse
import time
from typing import Sequence

import numpy as np

from core.model import Model, load_model
from core.rigging import proportions
from core.series import sequence
from core.solve import perspective, solver
from . import evaluate, subjects
from .bvh import read_bvh

YAWS = (0, 35, 70, 110, 160, 220, 300)
BODY = ("neck", "mid_hip") + tuple(f"{s}_{p}" for s in ("left", "right")
                                   for p in ("shoulder", "elbow", "wrist", "hip", "knee", "ankle"))


def _rms(model: Model, joints: np.ndarray, truth: np.ndarray) -> float:
    body = [model.joint_index(name) for name in BODY]
    aligned = evaluate.align_similarity(joints[:, body], truth[:, body])
    return float(100.0 * evaluate.rms(aligned, truth[:, body]).mean())


def run(bvh_path: str, distance: float = 3.0, noise: float = 2.0, every: int = 4, seed: int = 0) -> str:
    motion = read_bvh(bvh_path)
    points = subjects.body25_points(motion, every)
    model = load_model("body25")
    n = len(model.observed)
    mask = np.asarray(model.scale_mask, bool)
    rng = np.random.default_rng(seed)
    rows: dict[str, list[float]] = {}
    length_errors, preset_errors, weak_counts, timing = [], [], [], []
    for yaw in YAWS:
        view = subjects.phone_view(points, distance, yaw)
        truth = np.stack([view.camera[name] for name in model.observed], 1)
        pixels = np.stack([view.pixels[name] for name in model.observed], 1)
        pixels = pixels + rng.uniform(-noise, noise, pixels.shape)
        centre = np.array(view.image, float) / 2
        true_lengths = np.linalg.norm(truth[:, model.seg_b] - truth[:, model.seg_a], axis=-1).mean(0)
        own = model.with_lengths(dict(zip((seg.name for seg in model.tree), true_lengths.tolist())))
        near = truth[:, model.seg_b, 2] > truth[:, model.seg_a, 2]
        plane = solver.image_plane(own, pixels)
        ortho = solver.solve(own, plane, solver.s_min(own, plane)[0], near)
        rows.setdefault("single photo, true near ends and lengths: orthographic", []).append(_rms(own, ortho, truth))
        pinhole_near = perspective.near_of(own, truth)     # the same truth, as the pinhole solver reads near ends
        low = perspective.s_min(own, pixels, view.focal, centre, pinhole_near)
        camera, _ = perspective.solve(own, pixels, view.focal, centre, low, pinhole_near, strict=False)
        rows.setdefault("single photo, true near ends and lengths: focal known", []).append(_rms(own, camera, truth))
        started = time.perf_counter()
        estimate = proportions.estimate_series(model, pixels)
        timing.append(time.perf_counter() - started)
        estimated = estimate.model(model)
        weak_counts.append(len(estimate.weak))
        used = np.array([seg.name in estimate.lengths for seg in model.tree]) & mask
        t = true_lengths[used] / true_lengths[used].sum()
        length_errors.append(np.abs(estimated.lengths[used] / estimated.lengths[used].sum() / t - 1).mean())
        preset_errors.append(np.abs(model.lengths[used] / model.lengths[used].sum() / t - 1).mean())
        frames = np.arange(len(pixels))
        for label, lengths in (("preset", model), ("estimated from the series", estimated), ("true", own)):
            for camera_label, focal in (("orthographic", None), ("focal known", view.focal)):
                result = sequence.reconstruct_series(lengths, pixels, frames, focal=focal,
                                                     principal=centre if focal else None)
                rows.setdefault(f"series end to end, {label} lengths: {camera_label}", []).append(
                    _rms(lengths, result.joints, truth[result.frames]))
    # the pinhole's cost: the whole clip (every frame) through one camera, orthographic and perspective
    whole = subjects.body25_points(motion, 1)
    view = subjects.phone_view(whole, distance, YAWS[1])
    pixels = np.stack([view.pixels[name] for name in model.observed], 1)
    pixels = pixels + rng.uniform(-noise, noise, pixels.shape)
    seconds = {}
    for label, focal in (("orthographic", None), ("through the pinhole", view.focal)):
        started = time.perf_counter()
        sequence.reconstruct_series(model, pixels, np.arange(len(pixels)), focal=focal,
                                    principal=np.array(view.image, float) / 2 if focal else None)
        seconds[label] = time.perf_counter() - started
    out = [f"{bvh_path.rsplit('/', 1)[-1]}: {len(points['neck'])} frames (every {every}th) x {len(YAWS)} phone "
           f"cameras at {distance:g} m, 26 mm equiv., 1080 x 1920 px, +-{noise:g} px; BODY_25; "
           "RMS over 14 body joints after similarity alignment"]
    width = max(len(k) for k in rows)
    for label, values in rows.items():
        out.append(f"  {label:<{width}}  {np.mean(values):5.2f} cm  (per camera {min(values):.2f}-{max(values):.2f})")
    out.append(f"  lengths estimated from the series vs the subject's: mean relative error per segment "
               f"{100 * np.mean(length_errors):.1f}% (the preset: {100 * np.mean(preset_errors):.1f}%); "
               f"segments kept at the preset as weak: {np.mean(weak_counts):.1f} of {int(mask.sum())} per camera; "
               f"estimate {1000 * np.mean(timing):.1f} ms per series")
    out.append(f"  a {len(pixels)}-frame series (every frame of the clip, one camera): "
               + ", ".join(f"{label} {value:.2f} s" for label, value in seconds.items()))
    return "\n".join(out)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python3 -m bench phone", description=__doc__.splitlines()[0])
    parser.add_argument("--bvh", required=True, help="a CMU BVH clip in metres (cmu_131_01.bvh)")
    parser.add_argument("--distance", type=float, default=3.0)
    parser.add_argument("--noise", type=float, default=2.0)
    parser.add_argument("--every", type=int, default=4)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    print(run(args.bvh, args.distance, args.noise, args.every, args.seed))
    return 0
