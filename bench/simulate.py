"""The simulation experiment of §3.1 (Table 1), orthographic and perspective.

Protocol (the paper leaves the marked choices open; ours are stated here):

* A chain of 10 segments: 11 vertices drawn uniformly in the cube [-1, 1]^3
  (*open*: uniform, independent vertices; the segment lengths follow).
* A pinhole camera on the cube's axis at distance ``Z0`` from its centre,
  looking at the centre; ``u = f X / depth``.  ``f`` is set per trial so the
  projected chain just fills the 480-pixel image: the largest |u| or |v| is
  240 px (*open*: per trial, not per Z0).
* Uniform noise in ``[-n, n]`` pixels added to each coordinate independently
  (*open*: the paper says "uniformly distributed" with "levels" 0-10).
* Reconstruction with the true relative lengths and the true near end of
  every segment (the paper: "the directions of each of the segments are
  assumed to be known").  With noise a segment can look longer than its
  length allows at small ``s``; ``s`` starts at the noisy ``s_min``.
* Error: the minimum over ``s`` in ``[s_min, 5 s_min]`` of the RMS distance
  after the best translation and scaling (no rotation), found by a 96-point geometric
  scan refined by golden section.  Table entries are means over trials.
* The perspective variant gives the solver the true focal length and
  principal point and minimises over its one free depth (as ``s = f / depth``
  from the perspective ``s_min`` up to ``5 s_min``) the same way; where noise leaves a segment
  unable to reach its joint's ray the nearest point on the ray is used
  (the radicand is clipped at zero, ``strict=False``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.errors import ScaleError
from .evaluate import align_translation_scale, rms
from core.model import Model
from core.solve.search1d import minima
from core.solve import perspective, solver

Z0_VALUES = (10, 20, 50, 100, 150)
NOISE_VALUES = (0, 1, 2, 5, 10)
IMAGE = 480
SEGMENTS = 10

#: Taylor 2000, Table 1: rows noise 0, 1, 2, 5, 10 px; columns Z0 10, 20, 50, 100, 150.
PAPER_TABLE1 = np.array([
    [0.1176, 0.0775, 0.0632, 0.0501, 0.0448],
    [0.1188, 0.0772, 0.0625, 0.0520, 0.0475],
    [0.1177, 0.0852, 0.0598, 0.0565, 0.0528],
    [0.1174, 0.0843, 0.0608, 0.0576, 0.0680],
    [0.1195, 0.0884, 0.0732, 0.0811, 0.0736],
])


def chain_model(lengths: np.ndarray) -> Model:
    names = [f"v{i}" for i in range(len(lengths) + 1)]
    return Model.from_dict({
        "name": "simulated_chain", "joints": names,
        "segments": [{"name": f"s{i}", "joints": [names[i], names[i + 1]], "length": float(l)}
                     for i, l in enumerate(lengths)]})


@dataclass(frozen=True)
class Trial:
    truth: np.ndarray     # (11, 3) camera frame, z toward the viewer
    pixels: np.ndarray    # (11, 2) noisy, top-left origin
    focal: float
    near: np.ndarray      # (10,) true near ends
    model: Model


def make_trial(rng: np.random.Generator, z0: float, noise: float) -> Trial:
    world = rng.uniform(-1.0, 1.0, (SEGMENTS + 1, 3))
    camera = world - np.array([0.0, 0.0, z0])          # camera at the origin, looking down -z
    depth = -camera[:, 2]
    ratio = camera[:, :2] / depth[:, None]
    focal = (IMAGE / 2) / np.abs(ratio).max()
    u = IMAGE / 2 + focal * ratio[:, 0]
    v = IMAGE / 2 - focal * ratio[:, 1]
    pixels = np.column_stack([u, v]) + rng.uniform(-noise, noise, (SEGMENTS + 1, 2))
    lengths = np.linalg.norm(np.diff(world, axis=0), axis=1)
    model = chain_model(lengths)
    near = camera[model.seg_b, 2] > camera[model.seg_a, 2]
    return Trial(camera, pixels, focal, near, model)


def _best(errors_at, low: float, high: float) -> float:
    grid = np.geomspace(low, high, 96)
    found = minima(errors_at, grid, iterations=60)
    return min(f for _, f in found) if found else float("inf")


def orthographic_error(trial: Trial) -> float:
    m = trial.model
    plane = solver.image_plane(m, trial.pixels[None])
    low = float(solver.s_min(m, plane)[0][0])

    def error(s: np.ndarray) -> np.ndarray:
        s = np.maximum(s, low)
        planes = np.broadcast_to(plane[0], (len(s),) + plane.shape[1:])
        poses = solver.solve(m, planes, s, np.broadcast_to(trial.near, (len(s), len(trial.near))))
        return rms(align_translation_scale(poses, np.broadcast_to(trial.truth, poses.shape)), trial.truth)

    return _best(error, low, 5 * low)


def perspective_error(trial: Trial) -> float:
    m = trial.model
    centre = np.array([IMAGE / 2, IMAGE / 2])
    plane = solver.image_plane(m, trial.pixels[None])
    low = float(solver.s_min(m, plane)[0][0])

    def error(s: np.ndarray) -> np.ndarray:
        pixels = np.broadcast_to(trial.pixels, (len(s),) + trial.pixels.shape)
        near = np.broadcast_to(trial.near, (len(s), len(trial.near)))
        poses, _ = perspective.solve(m, pixels, trial.focal, centre, s, near, strict=False)
        return rms(align_translation_scale(poses, np.broadcast_to(trial.truth, poses.shape)), trial.truth)

    try:
        start = float(perspective.s_min(m, trial.pixels[None], trial.focal, centre, trial.near[None])[0])
    except ScaleError:  # noise left no depth where every segment reaches its ray
        start = 0.5 * low
    return _best(error, start, 5 * low)


def cell(i: int, j: int, trials: int = 100, seed: int = 0, perspective_solver: bool = False) -> float:
    """One cell of :func:`table1`: noise ``NOISE_VALUES[i]``, ``Z0_VALUES[j]``.  Each cell draws its
    trials from its own generator (seeded by ``seed`` and the cell), so any cell can be recomputed
    alone and equals the table's."""
    rng = np.random.default_rng([seed, i, j])
    measure = perspective_error if perspective_solver else orthographic_error
    return float(np.mean([measure(make_trial(rng, Z0_VALUES[j], NOISE_VALUES[i])) for _ in range(trials)]))


def table1(trials: int = 100, seed: int = 0, perspective_solver: bool = False) -> np.ndarray:
    """Mean error per cell, rows = noise levels, columns = Z0 values."""
    return np.array([[cell(i, j, trials, seed, perspective_solver) for j in range(len(Z0_VALUES))]
                     for i in range(len(NOISE_VALUES))])


def format_table(ours: np.ndarray, title: str) -> str:
    head = "noise px | " + " | ".join(f"Z0={z:<3d} ours / paper (ratio)" for z in Z0_VALUES)
    lines = [title, head, "-" * len(head)]
    for i, noise in enumerate(NOISE_VALUES):
        cells = [f"{ours[i, j]:.4f} / {PAPER_TABLE1[i, j]:.4f} ({ours[i, j] / PAPER_TABLE1[i, j]:.2f})"
                 for j in range(len(Z0_VALUES))]
        lines.append(f"{noise:8d} | " + " | ".join(f"{c:<29s}" for c in cells))
    return "\n".join(lines)
