"""Performance figures for the core (``python3 -m bench perf``).  Prints; never asserts."""

from __future__ import annotations

import time

import numpy as np

from core.model import Model, load_model
from core.rank.ranking import best_per_frame, rank
from core.series import sequence
from core.solve import solver
from core.solve.constraints import Constraint, search

from . import priorbench


def loop_solve(model: Model, pixels: np.ndarray, s: np.ndarray, near: np.ndarray,
               aspect: float = 1.0) -> np.ndarray:
    """A straightforward per-frame, per-segment Python loop (the benchmark's baseline).

    Same results as :func:`solve` on fully observed frames.
    """
    out = np.empty((len(pixels), len(model.joints), 3))
    for f in range(len(pixels)):
        plane = solver.image_plane(model, pixels[f:f + 1], aspect)[0]
        dz = []
        for k, seg in enumerate(model.tree):
            du, dv = plane[model.seg_b[k]] - plane[model.seg_a[k]]
            step = max(seg.length ** 2 - (du * du + dv * dv) / s[f] ** 2, 0.0) ** 0.5
            dz.append(step if near[f, k] else -step)
        z = model.depth_matrix @ np.array(dz)
        for j in range(len(model.joints)):
            out[f, j] = (plane[j, 0] / s[f], plane[j, 1] / s[f], z[j])
    return out


def _drain(steps):
    """Run a generator to its end; its return value."""
    while True:
        try:
            next(steps)
        except StopIteration as stop:
            return stop.value


def _random_frames(model, frames: int, rng: np.random.Generator) -> np.ndarray:
    """Plausible-looking pixels: a random jitter around a standing figure's joints."""
    base = rng.uniform(100, 400, (len(model.observed), 2))
    return base + rng.normal(0, 20, (frames, len(model.observed), 2))


def _timed(fn, repeat: int = 1) -> tuple[float, object]:
    best, out = np.inf, None
    for _ in range(repeat):
        start = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - start)
    return best, out


def run(frames: int = 10_000, seed: int = 0) -> str:
    rng = np.random.default_rng(seed)
    model = load_model("taylor_human")
    pixels = _random_frames(model, frames, rng)
    near = rng.random((frames, len(model.tree))) < 0.5
    lines = [f"python3 -m bench perf --frames {frames}", ""]

    def vectorized():
        plane = solver.image_plane(model, pixels)
        s = solver.s_min(model, plane)[0] * 1.1
        return solver.solve(model, plane, s, near), s

    t_vec, (poses, s) = _timed(vectorized, repeat=5)
    t_loop, looped = _timed(lambda: loop_solve(model, pixels, s, near))
    agree = float(np.abs(poses - looped).max())
    lines += [f"reconstruct {frames} frames x {len(model.observed)} joints:",
              f"  vectorized {t_vec * 1e3:9.2f} ms   per-frame Python loop {t_loop * 1e3:9.1f} ms   "
              f"speed-up {t_loop / t_vec:6.1f}x   (max difference {agree:.1e})"]

    plane = solver.image_plane(model, pixels[:1])
    low = solver.s_min(model, plane)[0]
    times = []
    for _ in range(200):
        start = time.perf_counter()
        rank(model, plane[0], float(low[0]))
        times.append(time.perf_counter() - start)
    series = min(1000, frames)
    plane_series = solver.image_plane(model, pixels[:series])
    s_series = solver.s_min(model, plane_series)[0]
    t_series, _ = _timed(lambda: best_per_frame(model, plane_series, s_series), repeat=3)
    t_cont, _ = _timed(lambda: best_per_frame(model, plane_series, s_series, continuity=True))
    lines += [f"rank all {1 << len(model.tree)} near-end combinations of one frame: "
              f"median {np.median(times) * 1e3:.3f} ms (min {min(times) * 1e3:.3f} ms, 200 runs)",
              f"best near ends of a {series}-frame series: {t_series:.3f} s independent, "
              f"{t_cont:.3f} s with the continuity term"]

    # a 10,000-frame series' near ends (prior and continuity), the learned prior beside the hand-made one
    hand_made = priorbench.hand_made(model)
    numbers = np.arange(frames)
    plane_all = solver.image_plane(model, pixels)
    s_all = solver.s_min(model, plane_all)[0]
    rows = []
    for label, m in (("hand-made prior (before human12)", hand_made), ("learned prior human12", model)):
        t_near, _ = _timed(lambda: _drain(sequence.choose_near(m, plane_all, s_all, numbers)))
        t_rank = []
        for _ in range(200):
            start = time.perf_counter()
            rank(m, plane[0], float(low[0]))
            t_rank.append(time.perf_counter() - start)
        rows.append(f"  {label:<34} series {t_near:6.3f} s   one photo's ranking median "
                    f"{np.median(t_rank) * 1e3:.3f} ms")
    lines += [f"near ends of a {frames}-frame series (prior and continuity) and one photo's ranking:"] + rows

    constraint = [Constraint("coplanar", ("left_shoulder", "right_shoulder", "left_hip", "right_hip"))]
    times = []
    for f in range(50):
        plane_f = solver.image_plane(model, pixels[f:f + 1])[0]
        start = time.perf_counter()
        search(model, plane_f, near[f], constraint)
        times.append(time.perf_counter() - start)
    lines.append(f"constraint search (coplanar torso, {len(times)} frames): median "
                 f"{np.median(times) * 1e3:.3f} ms per frame")
    return "\n".join(lines)


def _write_openpose_files(folder: str, count: int, rng: np.random.Generator) -> None:
    """``count`` one-person BODY_25 OpenPose files, as OpenPose names and writes them."""
    import json
    import os

    base = rng.uniform(100, 400, (25, 2))
    for frame in range(count):
        xy = base + rng.normal(0, 5, (25, 2))
        values = np.column_stack([xy, rng.uniform(0.3, 1.0, 25)]).round(3).ravel().tolist()
        doc = {"version": 1.3, "people": [{"person_id": [-1], "pose_keypoints_2d": values,
                                            "face_keypoints_2d": [], "hand_left_keypoints_2d": [],
                                            "hand_right_keypoints_2d": []}]}
        with open(os.path.join(folder, f"video_{frame:012d}_keypoints.json"), "w", encoding="utf-8") as handle:
            json.dump(doc, handle)


def bench_import(count: int = 10_000, seed: int = 0) -> str:
    """Time ``keypoints.load`` on ``count`` OpenPose BODY_25 files (1 person each) in a temp directory."""
    import tempfile

    from core import keypoints

    rng = np.random.default_rng(seed)
    with tempfile.TemporaryDirectory(prefix="photo_pose_import_") as folder:
        start = time.perf_counter()
        _write_openpose_files(folder, count, rng)
        t_write = time.perf_counter() - start
        t_load, series = _timed(lambda: keypoints.load(folder))
        t_taylor, _ = _timed(lambda: keypoints.load(folder, model="taylor_human", min_confidence=0.5))
    return "\n".join([
        f"python3 -m bench perf --import --files {count}", "",
        f"import {count} OpenPose BODY_25 JSON files (1 person each; writing them took {t_write:.2f} s):",
        f"  keypoints.load -> body25        {t_load:7.3f} s   {count / t_load:9.0f} files/s   "
        f"({len(series)} frames x {series.points.shape[1]} joints)",
        f"  keypoints.load -> taylor_human  {t_taylor:7.3f} s   {count / t_taylor:9.0f} files/s   "
        "(with min_confidence 0.5)"])
