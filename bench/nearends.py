"""Real-mocap benchmark of ranked near-end choices and 3D accuracy (Taylor 2000, §3 and §4).

Run::

    python3 -m bench nearends --bvh /work/shared/data/mocap/cmu_131_01.bvh

Protocol
--------
1. **Skeleton.**  The BVH clip (CMU, metres, Y up) is read with :mod:`core.bvh`.
   ``taylor_human`` joints take CMU joints: ``left_shoulder <- LeftShoulder``,
   ``left_elbow <- LeftElbow``, ``left_hand <- LeftWrist``, ``left_hip <- LeftHip``,
   ``left_knee <- LeftKnee``, ``left_foot <- LeftAnkle`` and the same on the
   right; ``shoulder_center`` / ``hip_center`` are the 3D means of the two
   shoulders / hips.  Every ``frames_step``-th frame is used.
2. **Cameras.**  For every used frame, ``cameras`` random perspective cameras
   5 m from the pelvis (``hip_center``): azimuth uniform over 360°, elevation
   uniform in [-10°, 30°], looking at the pelvis, world up kept up (no roll).
   Image 640 x 480 px, principal point at its centre, square pixels; the focal
   length (fixed per clip) makes the median vertical extent of the 12 keypoints
   400 px at 5 m.  Keypoints are the exact perspective projections of the
   12 observed joints plus independent uniform noise in ``[-noise_px, noise_px]``
   on each coordinate (points are not clipped to the image).  The same images
   are used for both models below.
3. **Truth.**  Joints in that camera's frame (x right, y up, z toward the
   viewer).  Segment ``k``'s true near end is ``b`` when ``z_b > z_a``; it is
   *clearly foreshortened* ("matters") when ``|z_b - z_a| > 0.2 x`` its length.
4. **Models.**  (a) ``true``: ``taylor_human`` with the subject's lengths
   (mean over all frames of each segment's 3D length; fixed per clip).
   (b) ``table2``: the preset's generic Table-2 proportions.  Both keep the
   preset's prior.
5. **Reconstruction.**  Scaled orthography (:mod:`core.solver`) at
   ``s = s_min`` of each image; near ends from ``ranking.rank`` (all 2,048
   combinations ranked by the prior; the top one is "top-1") or the true ones
   ("oracle").  The ranking call is timed per image (median ms).
6. **Measures.**  Near-end accuracy of top-1 over all segments and over
   clearly foreshortened ones; the fraction of images whose full true
   combination is the top-1 / among the top 5 (exact over all 11 segments, and
   "matters": only clearly foreshortened segments must match); RMS 3D error in
   cm over the 12 keypoints after a similarity alignment (rotation,
   translation, scale; :func:`core.evaluate.align_similarity`) onto the true
   camera-frame joints, for top-1, the best of the top 5 and the oracle.
   Diagnostics: per-segment accuracy, where the true combination ranks, how
   many combinations tie for first place (and accuracy averaged over that
   tied set), a no-prior baseline (every segment's ``a`` end nearer, i.e.
   combination row 0, which ``rank``'s stable sort favours among ties), and how often each prior term
   is violated by the *true* 3D pose and by the oracle reconstruction.
"""

from __future__ import annotations

import argparse
import shlex
import time
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from . import evaluate
from core import jsonio
from core.rank import ranking
from core.solve import solver
from .bvh import Motion, read_bvh
from core.model import Model, load_model
from core.rank.prior import penalty

#: taylor_human joint <- CMU BVH joint.
JOINT_MAP = {
    "left_shoulder": "LeftShoulder", "left_elbow": "LeftElbow", "left_hand": "LeftWrist",
    "right_shoulder": "RightShoulder", "right_elbow": "RightElbow", "right_hand": "RightWrist",
    "left_hip": "LeftHip", "left_knee": "LeftKnee", "left_foot": "LeftAnkle",
    "right_hip": "RightHip", "right_knee": "RightKnee", "right_foot": "RightAnkle",
}
DISTANCE_M = 5.0
ELEVATION_DEG = (-10.0, 30.0)
IMAGE_PX = (640, 480)
FIGURE_PX = 400.0
CLEAR = 0.2       # |dz| > CLEAR x length: clearly foreshortened
TOP = 5
#: A prior term counts as violated above this penalty (about 0.06 deg of hinge or limit overshoot),
#: so a knee locked straight in the mocap (flexion ~1e-5 deg) is not counted.
VIOLATED = 1e-3


@dataclass(frozen=True)
class Images:
    """Synthetic views: noisy ``pixels`` ``(N, 12, 2)``, camera-frame ``truth`` ``(N, J, 3)``."""

    pixels: np.ndarray
    truth: np.ndarray
    frames: np.ndarray   # (N,) source frame of each view
    focal: float


def model_joints(model: Model, motion: Motion) -> np.ndarray:
    """World positions ``(F, J, 3)`` of the model's joints (midpoints as 3D means)."""
    index = {name: j for j, name in enumerate(model.joints)}
    out = np.empty((motion.frames, len(model.joints), 3))
    for name in model.observed:
        out[:, index[name]] = motion.positions[:, motion.index(JOINT_MAP[name])]
    for mid, (p, q) in model.midpoints.items():
        out[:, index[mid]] = 0.5 * (out[:, index[p]] + out[:, index[q]])
    return out


def measured_lengths(model: Model, joints: np.ndarray) -> tuple[dict[str, float], dict[str, float]]:
    """Mean and standard deviation over frames of each tree segment's 3D length."""
    d = np.linalg.norm(joints[:, model.seg_b] - joints[:, model.seg_a], axis=-1)
    names = [s.name for s in model.tree]
    return (dict(zip(names, d.mean(0).tolist())), dict(zip(names, d.std(0).tolist())))


def look_at(eye: np.ndarray, target: np.ndarray) -> np.ndarray:
    """World-to-camera rotations ``(N, 3, 3)`` (rows: camera x right, y up, z toward the viewer)."""
    z = eye - target
    z /= np.linalg.norm(z, axis=-1, keepdims=True)
    x = np.cross(np.array([0.0, 1.0, 0.0]), z)
    x /= np.linalg.norm(x, axis=-1, keepdims=True)
    return np.stack([x, np.cross(z, x), z], axis=1)


def make_images(model: Model, world: np.ndarray, cameras: int, noise_px: float,
                rng: np.random.Generator) -> Images:
    """Random views of every frame of ``world`` ``(F, J, 3)`` (protocol step 2)."""
    n = len(model.observed)
    frames = np.repeat(np.arange(len(world)), cameras)
    points = world[frames]
    pelvis = points[:, model.joint_index(model.root)]
    azimuth = rng.uniform(0.0, 2 * np.pi, len(frames))
    elevation = np.radians(rng.uniform(*ELEVATION_DEG, len(frames)))
    direction = np.stack([np.cos(elevation) * np.sin(azimuth), np.sin(elevation),
                          np.cos(elevation) * np.cos(azimuth)], axis=-1)
    eye = pelvis + DISTANCE_M * direction
    rot = look_at(eye, pelvis)
    camera = np.einsum("nij,nkj->nki", rot, points - eye[:, None])
    extent = np.ptp(world[:, :n, 1], axis=1)
    focal = FIGURE_PX * DISTANCE_M / float(np.median(extent))
    depth = -camera[:, :n, 2]
    pixels = np.stack([IMAGE_PX[0] / 2 + focal * camera[:, :n, 0] / depth,
                       IMAGE_PX[1] / 2 - focal * camera[:, :n, 1] / depth], axis=-1)
    pixels += rng.uniform(-noise_px, noise_px, pixels.shape)
    return Images(pixels, camera, frames, focal)


def _rms_cm(model: Model, recon: np.ndarray, truth: np.ndarray) -> np.ndarray:
    n = len(model.observed)
    aligned = evaluate.align_similarity(recon[..., :n, :], truth[..., :n, :])
    return 100.0 * evaluate.rms(aligned, truth[..., :n, :])


def evaluate_model(model: Model, images: Images) -> dict[str, Any]:
    """Every measure of protocol step 6 for one model on ``images``."""
    plane = solver.image_plane(model, images.pixels)
    s, _ = solver.s_min(model, plane)
    truth = images.truth
    dz = truth[:, model.seg_b, 2] - truth[:, model.seg_a, 2]
    length = np.linalg.norm(truth[:, model.seg_b] - truth[:, model.seg_a], axis=-1)
    true_near = dz > 0
    clear = np.abs(dz) > CLEAR * length
    count = len(images.pixels)
    top = np.empty((count, TOP, len(model.tree)), dtype=bool)
    truth_rank = np.empty(count, dtype=int)
    ties = np.empty(count, dtype=int)
    millis = np.empty(count)
    tied_agree = np.empty((count, len(model.tree)))   # share of the tied-first set agreeing with truth
    decided = np.empty((count, len(model.tree)), dtype=bool)  # the tied-first set agrees on the segment
    codes = 1 << np.arange(len(model.tree))
    for i in range(count):
        start = time.perf_counter()
        ranked = ranking.rank(model, plane[i], s[i])
        millis[i] = 1e3 * (time.perf_counter() - start)
        top[i] = ranked.near[:TOP]
        position = np.flatnonzero(ranked.near @ codes == true_near[i] @ codes)[0]
        # ties count as a win for the truth: rank = 1 + number of strictly better scores
        truth_rank[i] = 1 + int((ranked.scores < ranked.scores[position] - 1e-12).sum())
        ties[i] = int((ranked.scores <= ranked.scores[0] + 1e-12).sum())
        tied = ranked.near[:ties[i]]
        tied_agree[i] = (tied == true_near[i]).mean(0)
        decided[i] = tied.all(0) | ~tied.any(0)
    first = top[:, 0]
    right = first == true_near
    exact = (top == true_near[:, None]).all(-1)
    matters = ((top == true_near[:, None]) | ~clear[:, None]).all(-1)
    poses_top = solver.solve(model, plane[:, None].repeat(TOP, 1).reshape(-1, *plane.shape[1:]),
                             s.repeat(TOP), top.reshape(-1, top.shape[-1]))
    rms_top = _rms_cm(model, poses_top.reshape(count, TOP, -1, 3), truth[:, None].repeat(TOP, 1))
    oracle = solver.solve(model, plane, s, true_near)
    rms_oracle = _rms_cm(model, oracle, truth)
    segments = {}
    for k, seg in enumerate(model.tree):
        c = clear[:, k]
        d = decided[:, k]
        segments[seg.name] = {"accuracy": float(right[:, k].mean()),
                              "accuracy_clear": float(right[c, k].mean()) if c.any() else float("nan"),
                              "clear_fraction": float(c.mean()),
                              "decided": float(d.mean()),
                              "accuracy_decided": float(right[d, k].mean()) if d.any() else float("nan")}
    return {
        "near_accuracy": float(right.mean()),
        "baseline_all_a_accuracy": float((~true_near).mean()),
        "baseline_all_a_accuracy_clear": float((~true_near)[clear].mean()),
        "near_accuracy_clear": float(right[clear].mean()),
        "clear_fraction": float(clear.mean()),
        "top1_exact": float(exact[:, 0].mean()),
        "top5_exact": float(exact.any(-1).mean()),
        "top1_matters": float(matters[:, 0].mean()),
        "top5_matters": float(matters.any(-1).mean()),
        "rms_top1_cm": _stats(rms_top[:, 0]),
        "rms_best_of_top5_cm": _stats(rms_top.min(-1)),
        "rms_oracle_cm": _stats(rms_oracle),
        "truth_rank": {"median": float(np.median(truth_rank)), "top1": float((truth_rank == 1).mean()),
                       "beyond_100": float((truth_rank > 100).mean())},
        "tie_aware_accuracy": float(tied_agree.mean()),
        "tie_aware_accuracy_clear": float(tied_agree[clear].mean()),
        "truth_tied_first": float((truth_rank == 1).mean()),
        "top1_exact_random_tiebreak": float(((truth_rank == 1) / ties).mean()),
        "tied_first_median": float(np.median(ties)),
        "tied_first_over_1": float((ties > 1).mean()),
        "rank_ms_median": float(np.median(millis)),
        "segments": segments,
        "_oracle": oracle,
    }


def _stats(values: np.ndarray) -> dict[str, float]:
    return {"mean": float(values.mean()), "median": float(np.median(values)),
            "p90": float(np.percentile(values, 90))}


def prior_terms(model: Model) -> list[tuple[str, Model]]:
    """One single-term copy of ``model`` per prior term, labelled."""
    data = model.to_dict()
    prior = data.get("prior")
    if prior is None:
        return []
    out = []
    for kind in ("hinges", "limits", "twists"):
        for item in prior.get(kind, []):
            single = dict(data, prior={"torso": prior["torso"], kind: [item]})
            if kind == "hinges":
                label = f"hinge {item['parent']}>{item['child']} bends {item['bend']}"
            elif kind == "limits":
                label = f"limit {item['segment']} {item['toward']} <= {item['max_deg']:g} deg"
            else:
                label = f"twist {'/'.join(item['segments'])} <= {item['max_deg']:g} deg"
            out.append((label, Model.from_dict(single, source=label)))
    return out


def prior_violations(model: Model, poses: dict[str, np.ndarray]) -> list[dict[str, Any]]:
    """Per prior term, the fraction of each pose set ``(N, J, 3)`` that violates it."""
    rows = []
    for label, single in prior_terms(model):
        row: dict[str, Any] = {"term": label}
        for name, p in poses.items():
            row[name] = float((penalty(single, p) > VIOLATED).mean())
        rows.append(row)
    return rows


def run(bvh_path: str, cameras: int = 5, seed: int = 0, noise_px: float = 2.0,
        frames_step: int = 5) -> dict[str, Any]:
    """Run the benchmark (protocol in the module docstring); a JSON-ready dict of results."""
    base = load_model("taylor_human")
    motion = read_bvh(bvh_path)
    world_all = model_joints(base, motion)
    lengths, spread = measured_lengths(base, world_all)
    world = world_all[::frames_step]
    rng = np.random.default_rng(seed)
    images = make_images(base, world, cameras, noise_px, rng)
    models = {"true": base.with_lengths(lengths), "table2": base}
    results = {name: evaluate_model(m, images) for name, m in models.items()}
    violations = prior_violations(base, {
        "truth": images.truth,
        "oracle_true": results["true"].pop("_oracle"),
        "oracle_table2": results["table2"].pop("_oracle"),
    })
    return {
        "bvh": bvh_path, "frames_in_clip": motion.frames, "frames_step": frames_step,
        "frames_used": len(world), "cameras_per_frame": cameras, "views": len(images.pixels),
        "seed": seed, "noise_px": noise_px, "focal_px": images.focal, "distance_m": DISTANCE_M,
        "lengths_m": lengths, "length_std_m": spread, "models": results, "prior_violations": violations,
    }


def format_report(result: dict[str, Any]) -> str:
    """The results as readable tables."""
    a, b = result["models"]["true"], result["models"]["table2"]
    lines = [f"Photo Pose mocap benchmark: {result['bvh']}",
             f"  {result['frames_used']} of {result['frames_in_clip']} frames (every {result['frames_step']}th) "
             f"x {result['cameras_per_frame']} cameras = {result['views']} views; {result['distance_m']:g} m, "
             f"focal {result['focal_px']:.0f} px, noise ±{result['noise_px']:g} px, seed {result['seed']}",
             "", f"{'measure':<44}{'(a) true lengths':>18}{'(b) Table 2':>14}"]

    def row(label: str, key: Any, fmt: str = "{:.1%}") -> None:
        va, vb = (key(m) for m in (a, b))
        lines.append(f"{label:<44}{fmt.format(va):>18}{fmt.format(vb):>14}")

    row("near-end accuracy, top-1, all segments", lambda m: m["near_accuracy"])
    row(f"near-end accuracy, top-1, |dz| > {CLEAR:g} length", lambda m: m["near_accuracy_clear"])
    row(f"  (segments with |dz| > {CLEAR:g} length)", lambda m: m["clear_fraction"])
    row("  baseline: every segment's a end nearer", lambda m: m["baseline_all_a_accuracy"])
    row(f"  baseline, |dz| > {CLEAR:g} length", lambda m: m["baseline_all_a_accuracy_clear"])
    row("true combination is top-1 (exact)", lambda m: m["top1_exact"])
    row("true combination in top 5 (exact)", lambda m: m["top5_exact"])
    row("true combination is top-1 (matters)", lambda m: m["top1_matters"])
    row("true combination in top 5 (matters)", lambda m: m["top5_matters"])
    for key, label in (("rms_top1_cm", "top-1"), ("rms_best_of_top5_cm", "best of top 5"),
                       ("rms_oracle_cm", "oracle (true near ends)")):
        row(f"RMS cm, {label}: mean", lambda m: m[key]["mean"], "{:.2f}")
        row(f"RMS cm, {label}: median", lambda m: m[key]["median"], "{:.2f}")
    row("rank of the true combination, median", lambda m: m["truth_rank"]["median"], "{:.0f}")
    row("true combination ranked beyond 100", lambda m: m["truth_rank"]["beyond_100"])
    row("true combination tied for first", lambda m: m["truth_tied_first"])
    row("combinations tied for first, median", lambda m: m["tied_first_median"], "{:.0f}")
    row("views with a tie for first", lambda m: m["tied_first_over_1"])
    row("near-end accuracy over the tied-first set", lambda m: m["tie_aware_accuracy"])
    row(f"  same, |dz| > {CLEAR:g} length", lambda m: m["tie_aware_accuracy_clear"])
    row("true top-1 (exact) with random tie-break", lambda m: m["top1_exact_random_tiebreak"])
    row("ranking time per view, median ms", lambda m: m["rank_ms_median"], "{:.2f}")

    lines += ["", "Per segment: top-1 near-end accuracy (all / clearly foreshortened), share of views where "
              "the prior decides it", "(every tied-first combination agrees) and the accuracy then; "
              "clear share; measured length",
              f"{'segment':<17}{'(a) all':>8}{'clear':>7}{'decid.':>7}{'acc.':>7}"
              f"{'(b) all':>9}{'clear':>7}{'decid.':>7}{'acc.':>7}{'clear':>8}{'len m':>7}{'std':>7}"]
    for name, sa in a["segments"].items():
        sb = b["segments"][name]
        cells = "".join(f"{sx['accuracy']:>{w}.0%}{sx['accuracy_clear']:>7.0%}{sx['decided']:>7.0%}"
                        f"{sx['accuracy_decided']:>7.0%}" for sx, w in ((sa, 8), (sb, 9)))
        lines.append(f"{name:<17}{cells}{sa['clear_fraction']:>8.0%}"
                     f"{result['lengths_m'][name]:>7.3f}{result['length_std_m'][name]:>7.3f}")
    lines += ["", f"Prior terms violated (penalty > {VIOLATED:g}; share of views) by the true 3D pose and by the "
              "oracle reconstruction",
              f"{'term':<52}{'truth':>8}{'(a) oracle':>12}{'(b) oracle':>12}"]
    for v in result["prior_violations"]:
        lines.append(f"{v['term']:<52}{v['truth']:>8.1%}{v['oracle_true']:>12.1%}{v['oracle_table2']:>12.1%}")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: run the benchmark, print the tables (or JSON) and the exact command."""
    parser = argparse.ArgumentParser(prog="python3 -m bench nearends", description=__doc__.splitlines()[0])
    parser.add_argument("--bvh", required=True, help="BVH clip (CMU, metres, Y up)")
    parser.add_argument("--cameras", type=int, default=5, help="random cameras per frame (default 5)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--noise", type=float, default=2.0, help="uniform pixel noise ± this (default 2)")
    parser.add_argument("--step", type=int, default=5, help="use every STEP-th frame (default 5)")
    parser.add_argument("--json", action="store_true", help="print the results as JSON")
    args = parser.parse_args(argv)
    if args.cameras < 1 or args.step < 1 or args.noise < 0:
        parser.error("--cameras and --step must be >= 1 and --noise >= 0")
    start = time.perf_counter()
    result = run(args.bvh, cameras=args.cameras, seed=args.seed, noise_px=args.noise, frames_step=args.step)
    command = (f"python3 -m bench nearends --bvh {shlex.quote(args.bvh)} --cameras {args.cameras} "
               f"--seed {args.seed} --noise {args.noise:g} --step {args.step}")
    result["command"] = command
    result["seconds"] = time.perf_counter() - start
    if args.json:
        print(jsonio.dumps(result))
    else:
        print(format_report(result))
        print(f"\n{result['seconds']:.1f} s.  Command: {command}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
