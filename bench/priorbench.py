"""Leave-one-subject-out benchmark of the learned near-end prior (and its training choices).

Run (seeded; numpy only; about 15 minutes on two cores)::

    python3 -m bench priorbench --corpus ../shared/data/mocap/cmu_poses.npz \\
        --bvh ../shared/data/mocap/cmu_131_01.bvh

Protocol
--------
For each of the corpus's six subjects: a network is trained on the other five
(:func:`bench.train_prior.train`), its two weights (the hand-made terms beside
it, and the series' continuity) are chosen on the largest of those five held
out (an *inner* fold: :func:`bench.train_prior.fit`), and everything is measured
on the subject left out, whom neither the network nor the weights saw.

Views of the test subject: every ``STEP``-th pose, one perspective camera each
5 m from the pelvis at random yaw, in three elevation bands (above 10..30 deg,
level -5..5 deg, below -30..-10 deg), +-2 px uniform noise, no mirror.  The
reconstruction is ``taylor_human`` at ``s = s_min`` ranked by
:func:`core.rank.ranking.rank` (the code path of ``python3 -m core reconstruct
--near auto``).  A segment counts where it is *clearly foreshortened*
(``|dz| > 0.2 x`` its true length).  Measures: near-end accuracy of the top
choice (overall, per band, per segment); the photos whose every clearly
foreshortened segment is right (top-1) and those where such a choice is among
the top 5; RMS 3D error (cm, after a similarity alignment) with the preset's
lengths and with the corpus skeleton's true lengths; ranking time per photo.

Series: every clip of the test subject filmed by one fixed camera per band
(random yaw, 5 m), reconstructed by :func:`core.series.reconstruct_series`
(prior plus continuity), near-end accuracy over clearly foreshortened segments.

With ``--bvh`` the shipped network (trained on all six subjects) is also
measured the same way on a seventh subject it never saw (a BVH clip).
"""

from __future__ import annotations

import argparse
import contextlib
import shlex
import time
from dataclasses import dataclass, replace
from typing import Any, Sequence

import numpy as np

from core import jsonio
from core.model import Model, load_model
from core.rank import learned, ranking
from core.series import sequence
from core.solve import solver

from . import evaluate
from . import train_prior as tp
from .bvh import read_bvh
from .nearends import JOINT_MAP

from .train_prior import BANDS, STEP, band_views, series_accuracy, truth_of

TOP = 5


def single_photo(model: Model, lengths: dict[str, float], views: tp.Views) -> dict[str, Any]:
    """Every single-photo measure of the protocol on ``views``."""
    truth = truth_of(model, views)
    plane = solver.image_plane(model, tp.pixels_of(model, views.plane))
    s, _ = solver.s_min(model, plane)
    count = len(plane)
    top = np.empty((count, TOP, len(model.tree)), dtype=bool)
    millis = np.empty(count)
    for i in range(count):
        start = time.perf_counter()
        ranked = ranking.rank(model, plane[i], s[i], top=TOP)
        millis[i] = 1e3 * (time.perf_counter() - start)
        top[i] = ranked.near
    right = top[:, 0] == truth.near
    matters = ((top == truth.near[:, None]) | ~truth.clear[:, None]).all(-1)
    exact = (top == truth.near[:, None]).all(-1)
    sure = ranking.confidence(model, plane, s, top[:, 0])
    doubt = truth.clear & (sure < ranking.UNCERTAIN)      # what the sidebar lists under "check first"
    trusted = truth.clear & ~doubt
    out: dict[str, Any] = {
        "accuracy": float(right[truth.clear].mean()), "clear_segments": int(truth.clear.sum()),
        "correct": int(right[truth.clear].sum()),
        "every_clear_right": float(matters[:, 0].mean()), "top5_every_clear_right": float(matters.any(-1).mean()),
        "exact": float(exact[:, 0].mean()), "top5_exact": float(exact.any(-1).mean()),
        "rank_ms_median": float(np.median(millis)),
        "check_first": [int(doubt.sum()), int(right[doubt].sum()), int(right[trusted].sum()), int(trusted.sum())],
        "mean_confidence_clear": float(sure[truth.clear].mean()),
        "segments": {seg.name: [int(right[truth.clear[:, k], k].sum()), int(truth.clear[:, k].sum())]
                     for k, seg in enumerate(model.tree)},
    }
    n = len(model.observed)
    for label, m in (("preset", model), ("true", model.with_lengths(lengths))):
        plane_m = solver.image_plane(m, tp.pixels_of(m, views.plane))
        s_m, _ = solver.s_min(m, plane_m)
        recon = solver.solve(m, plane_m, s_m, top[:, 0])
        aligned = evaluate.align_similarity(recon[:, :n], truth.joints[:, :n])
        out[f"rms_cm_{label}"] = float(100 * evaluate.rms(aligned, truth.joints[:, :n]).mean())
    return out


def true_lengths(model: Model, bodies: np.ndarray) -> dict[str, float]:
    joints = bodies[:, tp.canonical_order(model)]
    d = np.linalg.norm(joints[:, model.seg_b] - joints[:, model.seg_a], axis=-1).mean(0)
    return {seg.name: float(v) for seg, v in zip(model.tree, d)}


def measure(model: Model, network: learned.Network | None, bodies: np.ndarray, clips: list[np.ndarray],
            seed: int) -> dict[str, Any]:
    """Single-photo measures per band and series accuracy per band for one held-out subject
    (``network`` None: ``model`` as it is, e.g. the hand-made prior)."""
    rng = np.random.default_rng(seed)
    lengths = true_lengths(model, bodies)
    out: dict[str, Any] = {"bands": {}}
    if network is not None:
        out.update(hand_weight=network.hand_weight, continuity=network.continuity)
    with learned.substitute(network) if network is not None else contextlib.nullcontext():
        for name, band in BANDS.items():
            result = single_photo(model, lengths, band_views(bodies[::STEP], rng, band))
            result["series"] = series_accuracy(model, clips, rng, band, 1.0, alone=True)
            out["bands"][name] = result
    return out


def hand_made(model: Model | None = None) -> Model:
    """``model`` (default ``taylor_human``) ranked as the presets were before the learned prior:
    the hand-made terms and the view term."""
    data = (model or load_model("taylor_human")).to_dict()
    data["prior"].pop("learned", None)
    data["prior"]["view"] = {"lower_end_farther": 0.02}
    return Model.from_dict(dict(data, name=f"{data['name']}_hand_made"), source="bench")


def run_baseline(corpus_path: str, seed: int = 0) -> dict[str, Any]:
    """The hand-made prior on exactly the views :func:`run` judges (it learns nothing, so every
    subject is unseen)."""
    corpus = tp.load_corpus(corpus_path)
    model = hand_made()
    folds = []
    for test in tp.subjects_of(corpus):
        result = measure(model, None, corpus.bodies[corpus.subjects == test], tp.clips_of(corpus, test), seed + 7)
        result["subject"] = test
        folds.append(result)
    return {"corpus": corpus_path, "seed": seed, "folds": folds, "pooled": pooled(folds)}


def pooled(results: list[dict[str, Any]]) -> dict[str, Any]:
    """Accuracy pooled over held-out subjects (every clear segment counts once)."""
    out: dict[str, Any] = {}
    for band in list(BANDS) + ["all"]:
        parts = [r["bands"][b] for r in results for b in (BANDS if band == "all" else [band])]
        right, total = sum(p["correct"] for p in parts), sum(p["clear_segments"] for p in parts)
        sr, st = sum(p["series"][0] for p in parts), sum(p["series"][1] for p in parts)
        sa = sum(p["series"][2] for p in parts)
        out[band] = {"accuracy": right / total, "series": sr / st, "series_frames_alone": sa / st,
                     "every_clear_right": float(np.mean([p["every_clear_right"] for p in parts])),
                     "top5_every_clear_right": float(np.mean([p["top5_every_clear_right"] for p in parts])),
                     "exact": float(np.mean([p["exact"] for p in parts])),
                     "top5_exact": float(np.mean([p["top5_exact"] for p in parts])),
                     "rms_cm_preset": float(np.mean([p["rms_cm_preset"] for p in parts])),
                     "rms_cm_true": float(np.mean([p["rms_cm_true"] for p in parts])),
                     "rank_ms_median": float(np.median([p["rank_ms_median"] for p in parts])),
                     "mean_confidence": float(np.average([p["mean_confidence_clear"] for p in parts],
                                                         weights=[p["clear_segments"] for p in parts]))}
        doubt, doubt_right, trusted_right, trusted = (sum(p["check_first"][i] for p in parts) for i in range(4))
        out[band].update(check_first_share=doubt / total, check_first_right=doubt_right / max(doubt, 1),
                         trusted_right=trusted_right / max(trusted, 1))
    segments: dict[str, list[int]] = {}
    for r in results:
        for b in BANDS:
            for name, (right, total) in r["bands"][b]["segments"].items():
                acc = segments.setdefault(name, [0, 0])
                acc[0] += right
                acc[1] += total
    out["segments"] = {name: right / max(total, 1) for name, (right, total) in segments.items()}
    return out


def run(corpus_path: str, seed: int = 0, epochs: int = tp.EPOCHS, subjects: Sequence[str] | None = None,
        log: bool = True) -> dict[str, Any]:
    corpus = tp.load_corpus(corpus_path)
    model = load_model("taylor_human")
    folds = []
    for test in subjects or tp.subjects_of(corpus):
        start = time.perf_counter()
        net, inner = tp.fit(corpus, [s for s in tp.subjects_of(corpus) if s != test], seed, epochs)
        result = measure(model, net, corpus.bodies[corpus.subjects == test], tp.clips_of(corpus, test), seed + 7)
        result["subject"], result["validation_subject"] = test, inner
        result["seconds"] = time.perf_counter() - start
        folds.append(result)
        if log:
            b = result["bands"]
            print(f"  subject {test} (weights on {inner}: hand {net.hand_weight:g}, continuity {net.continuity:g}): "
                  + ", ".join(f"{k} {v['correct'] / v['clear_segments']:.1%} series "
                              f"{v['series'][0] / max(v['series'][1], 1):.1%}" for k, v in b.items())
                  + f"  ({result['seconds']:.0f} s)", flush=True)
    return {"corpus": corpus_path, "seed": seed, "epochs": epochs, "folds": folds, "pooled": pooled(folds)}


def run_bvh(bvh_path: str, seed: int = 0) -> dict[str, Any]:
    """The shipped network on a BVH clip of a subject outside the corpus."""
    motion = read_bvh(bvh_path)
    bodies = np.empty((motion.frames, 14, 3))
    for j, name in enumerate(learned.CANONICAL_JOINTS[:12]):
        bodies[:, j] = motion.positions[:, motion.index(JOINT_MAP[name])]
    bodies[:, 12] = 0.5 * (bodies[:, 0] + bodies[:, 3])
    bodies[:, 13] = 0.5 * (bodies[:, 6] + bodies[:, 9])
    bodies = bodies[::4]   # 120 Hz -> 30 Hz
    model = load_model("taylor_human")
    network = learned.load_network("human12")
    result = measure(model, network, bodies, [bodies], seed)
    result["subject"] = bvh_path
    return {"bvh": bvh_path, "frames": len(bodies), "folds": [result], "pooled": pooled([result])}


def format_report(title: str, result: dict[str, Any]) -> str:
    p = result["pooled"]
    lines = [title, f"{'':<34}{'above':>9}{'level':>9}{'below':>9}{'all':>9}"]
    for key, label, fmt in (("accuracy", "near ends right, clear segments", "{:.1%}"),
                            ("every_clear_right", "photos with every clear one right", "{:.1%}"),
                            ("top5_every_clear_right", "  ... such a choice in the top 5", "{:.1%}"),
                            ("exact", "photos with every near end right", "{:.1%}"),
                            ("top5_exact", "  ... the true combination in the top 5", "{:.1%}"),
                            ("series", "series (continuity), clear segments", "{:.1%}"),
                            ("series_frames_alone", "  same views, frame by frame", "{:.1%}"),
                            ("rms_cm_preset", "RMS cm, preset lengths", "{:.2f}"),
                            ("rms_cm_true", "RMS cm, true lengths", "{:.2f}"),
                            ("mean_confidence", "mean confidence, clear segments", "{:.1%}"),
                            ("check_first_share", "clear segments listed 'check first'", "{:.1%}"),
                            ("check_first_right", "  ... of which right", "{:.1%}"),
                            ("trusted_right", "  the others (>= 80%) right", "{:.1%}"),
                            ("rank_ms_median", "ranking ms per photo (median)", "{:.2f}")):
        lines.append(f"{label:<34}" + "".join(f"{fmt.format(p[b][key]):>9}" for b in list(BANDS) + ["all"]))
    lines.append("per segment (all bands): " + ", ".join(f"{k} {v:.0%}" for k, v in p["segments"].items()))
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python3 -m bench priorbench", description=__doc__.splitlines()[0])
    parser.add_argument("--corpus", help="the pose corpus (cmu_poses.npz): leave-one-subject-out")
    parser.add_argument("--bvh", help="a BVH clip of another subject: the shipped network on it")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--epochs", type=int, default=tp.EPOCHS)
    parser.add_argument("--subjects", help="comma-separated subjects to leave out (default: all)")
    parser.add_argument("--baseline", action="store_true",
                        help="also the hand-made prior (as before human12) on the same corpus views")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    if not args.corpus and not args.bvh:
        parser.error("give --corpus, --bvh or both")
    start = time.perf_counter()
    out: dict[str, Any] = {}
    if args.corpus:
        subjects = args.subjects.split(",") if args.subjects else None
        out["loso"] = run(args.corpus, args.seed, args.epochs, subjects, log=not args.json)
    if args.baseline:
        if not args.corpus:
            parser.error("--baseline needs --corpus")
        out["baseline"] = run_baseline(args.corpus, args.seed)
    if args.bvh:
        out["bvh"] = run_bvh(args.bvh, args.seed)
    parts = [("--corpus", args.corpus), ("--bvh", args.bvh), ("--seed", args.seed),
             ("--epochs", args.epochs if args.corpus else None), ("--subjects", args.subjects)]
    command = "python3 -m bench priorbench" + "".join(f" {k} {shlex.quote(str(v))}" for k, v in parts
                                                      if v is not None)
    command += " --baseline" if args.baseline else ""
    if args.json:
        print(jsonio.dumps(dict(out, command=command)))
        return 0
    if "loso" in out:
        print(format_report("Leave one subject out (6 folds; networks and weights never saw the subject):", out["loso"]))
    if "baseline" in out:
        print(format_report("The hand-made prior (before human12) on the same views:", out["baseline"]))
    if "bvh" in out:
        print(format_report(f"The shipped network on {args.bvh} (a subject outside the corpus):", out["bvh"]))
    print(f"\n{time.perf_counter() - start:.0f} s.  Command: {command}")
    return 0
