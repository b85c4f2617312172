"""Fit the learned near-end prior (:mod:`core.rank.learned`) to a motion-capture corpus.

Run (seeded, reproducible; numpy only)::

    python3 -m bench train-prior --corpus ../shared/data/mocap/cmu_poses.npz --out core/rank/data/human12.npz

Data
----
Every pose of the corpus (``(frames, 21, 3)`` per clip, metres, Y up, CMU
joint names as in its README) becomes the canonical body of
:mod:`core.rank.learned`.  Each epoch sees every training pose through fresh
random cameras: yaw all round, elevation uniform in ``ELEVATION_DEG``, distance
uniform in ``DISTANCE_M``, aimed at the pelvis with a little jitter, a true
*perspective* projection with the figure ``FIGURE_PX`` tall, uniform pixel
noise ``+-NOISE_PX``; half of the views are mirror images (x negated, left
and right exchanged), and each epoch the bodies get other proportions
(:func:`reproportion`) and slightly turned limbs (:func:`jitter`).  The label of a segment is the sign of its true depth
step in that camera; its weight grows with how foreshortened it is (a segment
parallel to the image has no near end worth getting right).

Model and fit
-------------
A multilayer perceptron (``HIDDEN`` ReLU units per layer) with one logit per
canonical segment, weighted logistic loss, Adam.  ``hand_weight`` (how much
the hand-made prior's hinge, limit and twist terms add to the network's
negative log-likelihood when near ends are ranked) is chosen by
leave-one-subject-out cross-validation over the *training* subjects only.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from core.model import Model, load_model
from core.rank import learned, ranking
from core.series import sequence
from core.solve import solver

from .nearends import look_at

#: canonical joint <- corpus joint
CORPUS_JOINTS = {
    "left_shoulder": "left_shoulder", "left_elbow": "left_elbow", "left_hand": "left_wrist",
    "right_shoulder": "right_shoulder", "right_elbow": "right_elbow", "right_hand": "right_wrist",
    "left_hip": "left_hip", "left_knee": "left_knee", "left_foot": "left_ankle",
    "right_hip": "right_hip", "right_knee": "right_knee", "right_foot": "right_ankle",
}
ELEVATION_DEG = (-35.0, 35.0)
DISTANCE_M = (3.5, 12.0)
FIGURE_PX = (250.0, 600.0)
NOISE_PX = 2.0
HIDDEN = (256, 256)
EPOCHS = 200
BATCH = 256
LEARNING_RATE = 1e-3
CLEAR = 0.2
#: Bone proportions vary by this (log-normal sigma per bone kind) from epoch to epoch: the corpus is one
#: skeleton.  0.06 did best of 0, 0.06 and 0.12 on held-out subjects 1 and 5 judged both as captured
#: and with their proportions changed by 0.12 (the mean of the two).
PROPORTION_SPREAD = 0.06
#: Limb bones turn by this (degrees, sigma) from epoch to epoch.  10 beat 0 on held-out subjects 1 and 5
#: (92.1% against 90.9% and 88.5% against 88.0%, mean of as captured and reproportioned); 20 did as 10.
TURN_DEG = 10.0
HAND_WEIGHTS = (0.0, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0)
CONTINUITY_CHOICES = (2.0, 4.0, 8.0, 16.0, 32.0, 64.0, 128.0, 256.0)
#: How the weights are judged: views 5 m away in three elevation bands, every STEP-th pose.
BANDS = {"above": (10.0, 30.0), "level": (-5.0, 5.0), "below": (-30.0, -10.0)}
DISTANCE = 5.0
STEP = 2


@dataclass(frozen=True)
class Corpus:
    """Canonical 3D bodies ``(N, 14, 3)`` (metres, Y up) and the subject of each."""

    bodies: np.ndarray
    subjects: np.ndarray    # (N,) subject labels, e.g. "005"
    clips: np.ndarray       # (N,) clip names


def canonical_bodies(joints: Sequence[str], poses: np.ndarray) -> np.ndarray:
    """Corpus poses ``(F, 21, 3)`` -> canonical bodies ``(F, 14, 3)`` (midpoints as 3D means)."""
    index = {name: j for j, name in enumerate(joints)}
    out = np.empty((len(poses), len(learned.CANONICAL_JOINTS), 3))
    for j, name in enumerate(learned.CANONICAL_JOINTS[:12]):
        out[:, j] = poses[:, index[CORPUS_JOINTS[name]]]
    for j, name in enumerate(learned.CANONICAL_JOINTS[12:], start=12):
        p, q = learned.MIDPOINTS[name]
        out[:, j] = 0.5 * (out[:, learned.CANONICAL_JOINTS.index(p)] + out[:, learned.CANONICAL_JOINTS.index(q)])
    return out


def load_corpus(path: str | Path) -> Corpus:
    with np.load(path, allow_pickle=False) as data:
        joints = [str(j) for j in data["joints"]]
        clips = [str(c) for c in data["clips"]]
        bodies, subjects, names = [], [], []
        for clip in clips:
            poses = np.asarray(data[f"clip_{clip}"], dtype=float)
            bodies.append(canonical_bodies(joints, poses))
            subjects += [clip.split("_")[0]] * len(poses)
            names += [clip] * len(poses)
    return Corpus(np.concatenate(bodies), np.array(subjects), np.array(names))


@dataclass(frozen=True)
class Views:
    """Camera views of bodies: image-plane points ``(N, 14, 2)`` (y up), camera-frame truth ``(N, 14, 3)``."""

    plane: np.ndarray
    truth: np.ndarray
    elevation_deg: np.ndarray

    def labels(self) -> tuple[np.ndarray, np.ndarray]:
        """``(near (N, 11), foreshortening |dz|/length (N, 11))`` from the truth."""
        d = self.truth[:, learned.SEG_B] - self.truth[:, learned.SEG_A]
        length = np.maximum(np.linalg.norm(d, axis=-1), 1e-9)
        return d[..., 2] > 0, np.abs(d[..., 2]) / length


#: Bones of the canonical body from the hip centre outwards: (parent joint, child joint, kind);
#: left and right bones of one kind share their proportion change.
_BONES = (("hip_center", "left_hip", "pelvis"), ("hip_center", "right_hip", "pelvis"),
          ("left_hip", "left_knee", "thigh"), ("right_hip", "right_knee", "thigh"),
          ("left_knee", "left_foot", "shin"), ("right_knee", "right_foot", "shin"),
          ("hip_center", "shoulder_center", "spine"),
          ("shoulder_center", "left_shoulder", "shoulders"), ("shoulder_center", "right_shoulder", "shoulders"),
          ("left_shoulder", "left_elbow", "upper_arm"), ("right_shoulder", "right_elbow", "upper_arm"),
          ("left_elbow", "left_hand", "forearm"), ("right_elbow", "right_hand", "forearm"))
_KINDS = sorted({kind for *_, kind in _BONES})


def reproportion(bodies: np.ndarray, rng: np.random.Generator, spread: float) -> np.ndarray:
    """``bodies`` ``(N, 14, 3)`` with every bone kind rescaled by ``exp(normal(0, spread))`` (one draw
    per body and kind; left and right alike, so the girdle midpoints stay midpoints), directions
    kept: the same motion by people of other proportions."""
    if spread <= 0:
        return bodies
    j = learned.CANONICAL_JOINTS.index
    factor = np.exp(rng.normal(0, spread, (len(bodies), len(_KINDS))))
    out = bodies.copy()
    for parent, child, kind in _BONES:   # parents come first, so out[parent] has already moved
        scale = factor[:, _KINDS.index(kind)][:, None]
        out[:, j(child)] = out[:, j(parent)] + scale * (bodies[:, j(child)] - bodies[:, j(parent)])
    return out


#: Limb bones turned by :func:`jitter`: (pivot joint, the joints that turn with it), shoulder/hip first.
_LIMBS = (("left_shoulder", ("left_elbow", "left_hand")), ("left_elbow", ("left_hand",)),
          ("right_shoulder", ("right_elbow", "right_hand")), ("right_elbow", ("right_hand",)),
          ("left_hip", ("left_knee", "left_foot")), ("left_knee", ("left_foot",)),
          ("right_hip", ("right_knee", "right_foot")), ("right_knee", ("right_foot",)))


def _rotations(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(N, 3, 3)`` about unit-normalized ``axis`` ``(N, 3)`` by ``angle`` ``(N,)`` (Rodrigues)."""
    axis = axis / np.maximum(np.linalg.norm(axis, axis=-1, keepdims=True), 1e-12)
    k = np.zeros(axis.shape[:-1] + (3, 3))
    k[..., 0, 1], k[..., 0, 2], k[..., 1, 2] = -axis[..., 2], axis[..., 1], -axis[..., 0]
    k = k - np.swapaxes(k, -1, -2)
    a = angle[..., None, None]
    return np.eye(3) + np.sin(a) * k + (1 - np.cos(a)) * (k @ k)


def jitter(bodies: np.ndarray, rng: np.random.Generator, sigma_deg: float) -> np.ndarray:
    """``bodies`` with every limb bone turned about its root joint by a random small rotation (random
    axis, angle ``normal(0, sigma_deg)``), the joints below it carried along, lengths kept: poses
    near the corpus's that no subject struck."""
    if sigma_deg <= 0:
        return bodies
    j = learned.CANONICAL_JOINTS.index
    out = bodies.copy()
    for pivot, moved in _LIMBS:
        turn = _rotations(rng.normal(size=(len(bodies), 3)), rng.normal(0, np.radians(sigma_deg), len(bodies)))
        centre = out[:, j(pivot)][:, None]
        idx = [j(m) for m in moved]
        out[:, idx] = centre + np.einsum("nij,nkj->nki", turn, out[:, idx] - centre)
    return out


def views(bodies: np.ndarray, rng: np.random.Generator, elevation_deg: tuple[float, float] = ELEVATION_DEG,
          distance_m: tuple[float, float] = DISTANCE_M, noise_px: float = NOISE_PX,
          mirror: float = 0.5, jitter_m: float = 0.15) -> Views:
    """One random perspective view of each body (module docstring)."""
    n = len(bodies)
    pelvis = bodies[:, learned.JOINT["hip_center"]]
    yaw = rng.uniform(0, 2 * np.pi, n)
    elevation = rng.uniform(*elevation_deg, n)
    distance = rng.uniform(*distance_m, n)
    target = pelvis + rng.normal(0, jitter_m, (n, 3))
    eye = target + distance[:, None] * _direction(yaw, np.radians(elevation))
    rot = look_at(eye, target)
    camera = np.einsum("nij,nkj->nki", rot, bodies - eye[:, None])
    flip = rng.random(n) < mirror
    camera[flip] = camera[flip][:, learned.MIRROR_JOINTS] * np.array([-1.0, 1.0, 1.0])
    focal = rng.uniform(*FIGURE_PX, n) * distance / 1.7
    return _photograph(camera, focal, rng, noise_px, elevation)


def _direction(yaw: np.ndarray, elevation: np.ndarray) -> np.ndarray:
    """Unit vectors ``(..., 3)`` from the target toward a camera at ``yaw`` and ``elevation`` (radians)."""
    return np.stack([np.cos(elevation) * np.sin(yaw), np.sin(elevation), np.cos(elevation) * np.cos(yaw)], -1)


def _photograph(camera: np.ndarray, focal: np.ndarray | float, rng: np.random.Generator, noise_px: float,
                elevation_deg: np.ndarray) -> Views:
    """Camera-frame bodies ``(N, 14, 3)`` through a perspective camera of ``focal`` px, with uniform
    pixel noise on the 12 points: the :class:`Views`."""
    focal = np.broadcast_to(np.asarray(focal, float), (len(camera),))
    plane = focal[:, None, None] * camera[..., :2] / -camera[..., 2:3]
    plane[:, :12] += rng.uniform(-noise_px, noise_px, (len(camera), 12, 2))
    plane = learned.canonical_plane(plane[:, :12])
    truth = camera - camera[:, learned.JOINT["hip_center"]][:, None]
    return Views(plane, truth, elevation_deg)


class MLP:
    """Training-side twin of :class:`core.rank.learned.Network` (float32, Adam)."""

    def __init__(self, sizes: Sequence[int], rng: np.random.Generator):
        self.w = [rng.normal(0, np.sqrt(2.0 / a), (a, b)).astype(np.float32) for a, b in zip(sizes[:-1], sizes[1:])]
        self.b = [np.zeros(b, np.float32) for b in sizes[1:]]
        self.m = [np.zeros_like(p) for p in self.w + self.b]
        self.v = [np.zeros_like(p) for p in self.w + self.b]
        self.t = 0

    def forward(self, x: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
        hs = [x]
        for w, b in zip(self.w[:-1], self.b[:-1]):
            hs.append(np.maximum(hs[-1] @ w + b, 0.0))
        return hs[-1] @ self.w[-1] + self.b[-1], hs

    def step(self, x: np.ndarray, y: np.ndarray, weight: np.ndarray, lr: float) -> float:
        logits, hs = self.forward(x)
        p = 1.0 / (1.0 + np.exp(-np.clip(logits, -30, 30)))
        loss = float((weight * (np.logaddexp(0, logits) - y * logits)).sum() / len(x))
        grad = (weight * (p - y) / len(x)).astype(np.float32)
        gw, gb = [], []
        for layer in range(len(self.w) - 1, -1, -1):
            gw.append(hs[layer].T @ grad)
            gb.append(grad.sum(0))
            if layer:
                grad = (grad @ self.w[layer].T) * (hs[layer] > 0)
        grads = gw[::-1] + gb[::-1]
        self.t += 1
        params = self.w + self.b
        for i, (param, g) in enumerate(zip(params, grads)):
            self.m[i] = 0.9 * self.m[i] + 0.1 * g
            self.v[i] = 0.999 * self.v[i] + 0.001 * g * g
            mh = self.m[i] / (1 - 0.9 ** self.t)
            vh = self.v[i] / (1 - 0.999 ** self.t)
            param -= (lr * mh / (np.sqrt(vh) + 1e-8)).astype(np.float32)
        return loss


def train(bodies: np.ndarray, seed: int, epochs: int = EPOCHS, hidden: Sequence[int] = HIDDEN,
          log: bool = False, spread: float = PROPORTION_SPREAD, turn_deg: float = TURN_DEG) -> learned.Network:
    """Fit the network to ``bodies`` ``(N, 14, 3)``, seen with other proportions (``spread``, see
    :func:`reproportion`) and limbs turned a little (``turn_deg``, see :func:`jitter`) each epoch;
    ``hand_weight`` is left at 0."""
    rng = np.random.default_rng(seed)
    probe = views(bodies, rng)
    x0 = learned.features(probe.plane)
    mean, scale = x0.mean(0).astype(np.float32), (x0.std(0) + 1e-3).astype(np.float32)
    net = MLP([learned.FEATURES, *hidden, len(learned.CANONICAL_SEGMENTS)], rng)
    for epoch in range(epochs):
        v = views(jitter(reproportion(bodies, rng, spread), rng, turn_deg), rng)
        x = ((learned.features(v.plane) - mean) / scale).astype(np.float32)
        near, fore = v.labels()
        y = near.astype(np.float32)
        weight = np.clip(fore / CLEAR, 0.05, 1.0).astype(np.float32)
        lr = LEARNING_RATE * 0.5 * (1 + np.cos(np.pi * epoch / epochs))
        order = rng.permutation(len(x))
        total = 0.0
        for start in range(0, len(x), BATCH):
            batch = order[start:start + BATCH]
            total += net.step(x[batch], y[batch], weight[batch], lr) * len(batch)
        if log and ((epoch + 1) % 20 == 0 or epoch + 1 == epochs):
            print(f"  epoch {epoch + 1:>3}/{epochs}: loss {total / len(x):.4f}", flush=True)
    return learned.Network("human12", tuple(net.w), tuple(net.b), mean, scale, 0.0)


def canonical_order(model: Model) -> np.ndarray:
    """Canonical index of each of ``taylor_human``'s joints."""
    return np.array([learned.CANONICAL_JOINTS.index(j) for j in model.joints])


def pixels_of(model: Model, plane14: np.ndarray) -> np.ndarray:
    """Observed pixels ``(N, 12, 2)`` (v down) of the model from canonical image-plane points."""
    idx = [learned.CANONICAL_JOINTS.index(j) for j in model.observed]
    return plane14[:, idx] * np.array([1.0, -1.0])


@dataclass(frozen=True)
class Truth:
    near: np.ndarray     # (N, S)
    clear: np.ndarray    # (N, S)
    joints: np.ndarray   # (N, J, 3) camera frame, metres, in the model's joint order


def truth_of(model: Model, views: Views) -> Truth:
    joints = views.truth[:, canonical_order(model)]
    d = joints[:, model.seg_b] - joints[:, model.seg_a]
    length = np.linalg.norm(d, axis=-1)
    return Truth(d[..., 2] > 0, np.abs(d[..., 2]) > CLEAR * length, joints)


def top1(model: Model, views: Views) -> np.ndarray:
    """The top choice of every view, vectorized (:func:`core.rank.ranking.best_per_frame`)."""
    plane = solver.image_plane(model, pixels_of(model, views.plane))
    s, _ = solver.s_min(model, plane)
    return ranking.best_per_frame(model, plane, s)[0]


def accuracy(near: np.ndarray, truth: Truth) -> float:
    return float((near == truth.near)[truth.clear].mean())


def series_accuracy(model: Model, clips: list[np.ndarray], rng: np.random.Generator,
                    band: tuple[float, float], continuity: float = 1.0,
                    alone: bool = False) -> tuple[int, ...]:
    """``(right, counted)`` clearly foreshortened segments over clips, each filmed by one fixed camera;
    with ``alone``, ``(right, counted, right frame by frame)``: the same views without continuity."""
    right = counted = by_frame = 0
    for bodies in clips:
        v = fixed_camera_views(bodies, rng, band)
        truth = truth_of(model, v)
        pixels = pixels_of(model, v.plane)
        result = sequence.reconstruct_series(model, pixels, continuity=continuity)   # swaps fixed, as by default
        right += int((result.near == truth.near)[truth.clear].sum())
        counted += int(truth.clear.sum())
        if alone:
            single = sequence.reconstruct_series(model, pixels, continuity=0.0, swaps="off")
            by_frame += int((single.near == truth.near)[truth.clear].sum())
    return (right, counted, by_frame) if alone else (right, counted)


def fixed_camera_views(bodies: np.ndarray, rng: np.random.Generator, band: tuple[float, float]) -> Views:
    """One camera for a whole clip: aimed at the clip's mean pelvis, random yaw, elevation in ``band``."""
    pelvis = bodies[:, learned.JOINT["hip_center"]].mean(0)
    yaw, el = rng.uniform(0, 2 * np.pi), np.radians(rng.uniform(*band))
    eye = pelvis + DISTANCE * _direction(yaw, el)
    rot = look_at(eye[None], pelvis[None])[0]
    camera = (bodies - eye) @ rot.T
    return _photograph(camera, 400.0 * DISTANCE / 1.7, rng, NOISE_PX, np.full(len(bodies), np.degrees(el)))


def band_views(bodies: np.ndarray, rng: np.random.Generator, band: tuple[float, float]) -> Views:
    """One random view per body 5 m away with an elevation in ``band`` (no mirror, no jitter)."""
    return views(bodies, rng, elevation_deg=band, distance_m=(DISTANCE, DISTANCE), noise_px=NOISE_PX,
                 mirror=0.0, jitter_m=0.0)


def choose_weights(network: learned.Network, model: Model, bodies: np.ndarray, clips: list[np.ndarray],
                   seed: int) -> learned.Network:
    """``hand_weight`` then ``continuity`` with the best accuracy on a validation subject's
    ``bodies`` (single photos, every band) and ``clips`` (series)."""
    rng = np.random.default_rng(seed)
    sample = bodies[::STEP]
    seen = [band_views(sample, rng, band) for band in BANDS.values()]
    best = (-1.0, 0.0)
    for hand in HAND_WEIGHTS:
        with learned.substitute(replace(network, hand_weight=hand)):
            score = np.mean([accuracy(top1(model, v), truth_of(model, v)) for v in seen])
        best = max(best, (score, hand))
    network = replace(network, hand_weight=best[1])
    best = (-1.0, 0.0)
    with learned.substitute(network):
        for continuity in CONTINUITY_CHOICES:
            rng = np.random.default_rng(seed + 1)
            counts = [series_accuracy(model, clips, rng, band, continuity) for band in BANDS.values()]
            score = sum(r for r, _ in counts) / max(1, sum(c for _, c in counts))
            best = max(best, (score, continuity))
    return replace(network, continuity=best[1])


def subjects_of(corpus: Corpus) -> list[str]:
    return sorted(set(corpus.subjects.tolist()))


def clips_of(corpus: Corpus, subject: str) -> list[np.ndarray]:
    """The subject's clips as separate body arrays (series are judged clip by clip)."""
    mask = corpus.subjects == subject
    return [corpus.bodies[mask & (corpus.clips == c)] for c in sorted(set(corpus.clips[mask].tolist()))]


def fit(corpus: Corpus, subjects: Sequence[str], seed: int, epochs: int = EPOCHS,
        log: bool = False) -> tuple[learned.Network, str]:
    """A network trained on ``subjects`` with its weights chosen on the largest of them held out
    (a network fitted to the rest is judged on it).  Returns the network and that subject."""
    inner = max(subjects, key=lambda s: int((corpus.subjects == s).sum()))
    rest = np.isin(corpus.subjects, [s for s in subjects if s != inner])
    model = load_model("taylor_human")
    chosen = choose_weights(train(corpus.bodies[rest], seed, epochs), model,
                            corpus.bodies[corpus.subjects == inner], clips_of(corpus, inner), seed)
    if log:
        print(f"  weights chosen on subject {inner}: hand {chosen.hand_weight:g}, continuity {chosen.continuity:g}",
              flush=True)
    network = train(corpus.bodies[np.isin(corpus.subjects, list(subjects))], seed, epochs, log=log)
    return replace(network, hand_weight=chosen.hand_weight, continuity=chosen.continuity), inner


def main(argv: Iterable[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python3 -m bench train-prior", description=__doc__.splitlines()[0])
    parser.add_argument("--corpus", required=True, help="the pose corpus (cmu_poses.npz)")
    parser.add_argument("--out", required=True, help="where to write the network (.npz)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--epochs", type=int, default=EPOCHS)
    args = parser.parse_args(list(argv) if argv is not None else None)
    start = time.perf_counter()
    corpus = load_corpus(args.corpus)
    network, _ = fit(corpus, subjects_of(corpus), args.seed, args.epochs, log=True)
    np.savez_compressed(args.out, **network.to_arrays())
    print(f"wrote {args.out} in {time.perf_counter() - start:.0f} s")
    return 0
