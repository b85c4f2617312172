"""The learned near-end prior: a small network that reads a photo's 12 body keypoints.

Taylor's reconstruction fixes every segment's depth step up to its sign; this
module gives, per segment, the probability that its ``b`` joint is the nearer
one.  It was fitted to real motion capture (``bench/train_prior.py``; the data
file and where it came from sit in ``core/rank/data/``) and runs in plain numpy.

The network works on a *canonical body*, the 12 points every human layout has
(shoulders, elbows, wrists, hips, knees, ankles) named as in ``taylor_human``,
plus the two girdle midpoints.  A model opts in with ``"learned"`` in its
prior block (the network's name and, where its joint names differ, which of
its joints is which canonical one).  Any of the model's tree segments whose
two ends are canonical joints (or a girdle midpoint and one of its joints) is
then scored; the others keep the hand-made prior alone.

Features (per frame, from image-plane points only, so they are the same for
every ``s``): the canonical points relative to the hip centre divided by the
canonical ``s_min`` and the canonical height, and per canonical segment its
image direction over ``s_min x length`` with Taylor's ``|dZ| / length`` at
``s_min``.  Mirror images (x negated, left and right swapped) were in the
training data, so the network knows left from right only through the labels.
"""

from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Iterator

import numpy as np

from ..errors import ModelError
from ..model import LEARNED_JOINTS, Model

DATA = Path(__file__).with_name("data")
#: The canonical body: joints (``taylor_human`` names; the last two are midpoints) ...
CANONICAL_JOINTS = LEARNED_JOINTS
#: ... and segments ``(name, a, b, relative length)`` (Taylor's Table 2).
CANONICAL_SEGMENTS = (
    ("left_forearm", "left_elbow", "left_hand", 14.0),
    ("left_upper_arm", "left_shoulder", "left_elbow", 15.0),
    ("right_forearm", "right_elbow", "right_hand", 14.0),
    ("right_upper_arm", "right_shoulder", "right_elbow", 15.0),
    ("shoulder_girdle", "right_shoulder", "left_shoulder", 18.0),
    ("left_thigh", "left_hip", "left_knee", 19.0),
    ("left_foreleg", "left_knee", "left_foot", 20.0),
    ("right_thigh", "right_hip", "right_knee", 19.0),
    ("right_foreleg", "right_knee", "right_foot", 20.0),
    ("pelvic_girdle", "right_hip", "left_hip", 14.0),
    ("spine", "hip_center", "shoulder_center", 24.0),
)
CANONICAL_HEIGHT = 70.0
MIDPOINTS = {"shoulder_center": ("left_shoulder", "right_shoulder"), "hip_center": ("left_hip", "right_hip")}
#: Index of each canonical joint; each canonical segment's ends and relative length.
JOINT = {name: j for j, name in enumerate(CANONICAL_JOINTS)}
SEG_A = np.array([JOINT[a] for _, a, _, _ in CANONICAL_SEGMENTS])
SEG_B = np.array([JOINT[b] for _, _, b, _ in CANONICAL_SEGMENTS])
SEG_LENGTH = np.array([length for *_, length in CANONICAL_SEGMENTS])
#: Left/right partner of every canonical joint and segment (for mirror images).
MIRROR_JOINTS = np.array([JOINT[n.replace("left_", "@").replace("right_", "left_").replace("@", "right_")]
                          for n in CANONICAL_JOINTS])
_SEG = {name: k for k, (name, *_) in enumerate(CANONICAL_SEGMENTS)}
MIRROR_SEGMENTS = np.array([_SEG[n.replace("left_", "@").replace("right_", "left_").replace("@", "right_")]
                            for n, *_ in CANONICAL_SEGMENTS])
FEATURES = 2 * 12 + 3 * len(CANONICAL_SEGMENTS)
_EPS = 1e-9


def canonical_plane(points12: np.ndarray) -> np.ndarray:
    """The 12 canonical points ``(F, 12, 2)`` (image plane, y up) plus the two midpoints: ``(F, 14, 2)``."""
    shoulders = 0.5 * (points12[:, JOINT["left_shoulder"]] + points12[:, JOINT["right_shoulder"]])
    hips = 0.5 * (points12[:, JOINT["left_hip"]] + points12[:, JOINT["right_hip"]])
    return np.concatenate([points12, shoulders[:, None], hips[:, None]], axis=1)


def features(plane: np.ndarray) -> np.ndarray:
    """Network inputs ``(F, FEATURES)`` from canonical image-plane points ``(F, 14, 2)``."""
    d = plane[:, SEG_B] - plane[:, SEG_A]                                # (F, 11, 2)
    extent = np.sqrt((d ** 2).sum(-1))
    s = np.maximum((extent / SEG_LENGTH).max(-1), _EPS)                  # canonical s_min
    direction = d / (s[:, None, None] * SEG_LENGTH[None, :, None])       # |.| <= 1
    depth = np.sqrt(np.maximum(0.0, 1.0 - (direction ** 2).sum(-1)))
    rel = (plane[:, :12] - plane[:, JOINT["hip_center"]][:, None]) / (s[:, None, None] * CANONICAL_HEIGHT)
    return np.concatenate([rel.reshape(len(plane), -1), direction.reshape(len(plane), -1), depth], axis=1)


def mirror_plane(plane: np.ndarray) -> np.ndarray:
    """``plane`` seen in a mirror: x negated, left and right joints exchanged."""
    out = plane[:, MIRROR_JOINTS].copy()
    out[..., 0] *= -1
    return out


@dataclass(frozen=True)
class Network:
    """A multilayer perceptron: ReLU hidden layers, one logit per canonical segment.

    ``logit > 0`` means the segment's ``b`` joint is more likely nearer.
    ``hand_weight`` scales the hand-made prior's penalty when the two are added
    (chosen by cross-validation over training subjects).
    """

    name: str
    weights: tuple[np.ndarray, ...]
    biases: tuple[np.ndarray, ...]
    mean: np.ndarray
    scale: np.ndarray
    hand_weight: float
    #: Multiplier of the series' continuity weight for models with this prior.
    continuity: float = 1.0

    def logits(self, x: np.ndarray) -> np.ndarray:
        h = (x - self.mean) / self.scale
        for w, b in zip(self.weights[:-1], self.biases[:-1]):
            h = np.maximum(h @ w + b, 0.0)
        return h @ self.weights[-1] + self.biases[-1]

    def to_arrays(self) -> dict[str, np.ndarray]:
        out = {"mean": self.mean, "scale": self.scale, "hand_weight": np.array(self.hand_weight),
               "continuity": np.array(self.continuity)}
        for i, (w, b) in enumerate(zip(self.weights, self.biases)):
            out[f"w{i}"], out[f"b{i}"] = w, b
        return out

    @staticmethod
    def from_arrays(name: str, arrays: dict[str, np.ndarray]) -> "Network":
        layers = sum(1 for key in arrays if key.startswith("w"))
        if layers < 1:
            raise ModelError(f"learned prior '{name}': no layers in its data file")
        weights = tuple(np.asarray(arrays[f"w{i}"], dtype=np.float32) for i in range(layers))
        biases = tuple(np.asarray(arrays[f"b{i}"], dtype=np.float32) for i in range(layers))
        mean = np.asarray(arrays["mean"], dtype=np.float32)
        scale = np.asarray(arrays["scale"], dtype=np.float32)
        shapes_ok = (weights[0].shape[0] == FEATURES == mean.shape[-1] == scale.shape[-1]
                     and weights[-1].shape[1] == len(CANONICAL_SEGMENTS)
                     and all(w.shape[1] == b.shape[0] for w, b in zip(weights, biases))
                     and all(a.shape[1] == b.shape[0] for a, b in zip(weights[:-1], weights[1:])))
        hand, continuity = float(arrays["hand_weight"]), float(arrays.get("continuity", 1.0))
        finite = all(np.isfinite(a).all() for a in weights + biases + (mean, scale)) and \
            np.isfinite([hand, continuity]).all()
        if not shapes_ok or not finite or (scale <= 0).any() or hand < 0 or continuity < 0:
            raise ModelError(f"learned prior '{name}': its data file is malformed (shapes or values)")
        return Network(name, weights, biases, mean, scale, hand, continuity)


_SUBSTITUTES: dict[str, Network] = {}


@contextmanager
def substitute(network: Network) -> Iterator[None]:
    """Use ``network`` instead of the shipped file of the same name (benchmarks of unshipped fits)."""
    _SUBSTITUTES[network.name] = network
    binding.cache_clear()
    try:
        yield
    finally:
        del _SUBSTITUTES[network.name]
        binding.cache_clear()


def load_network(name: str) -> Network:
    """The shipped network ``core/rank/data/<name>.npz`` (or its :func:`substitute`)."""
    if name in _SUBSTITUTES:
        return _SUBSTITUTES[name]
    return _load_file(name)


@lru_cache(maxsize=8)
def _load_file(name: str) -> Network:
    path = DATA / f"{name}.npz"
    if not name.isidentifier() or not path.is_file():
        raise ModelError(f"learned prior '{name}': no data file {path.name} ships with Photo Pose")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {key: data[key] for key in data.files}
    except (OSError, ValueError, KeyError) as exc:
        raise ModelError(f"learned prior '{name}': cannot read {path.name} ({exc})") from None
    return Network.from_arrays(name, arrays)


#: Canonical segments running from right to left: in a mirror image their near end swaps.
_ACROSS = np.array(["girdle" in name for name, *_ in CANONICAL_SEGMENTS])


def probabilities(network: Network, plane: np.ndarray) -> np.ndarray:
    """``P(b nearer)`` per canonical segment ``(F, 11)`` from canonical points ``(F, 14, 2)``.

    The mean of the network's answers for the photo and for its mirror image
    (the network saw both in training; averaging makes it exactly mirror-symmetric).
    """
    both = np.concatenate([plane, mirror_plane(plane)])
    logits = network.logits(features(both).astype(np.float32)).astype(float)
    p = 1.0 / (1.0 + np.exp(-np.clip(logits, -30, 30)))
    direct, mirrored = p[:len(plane)], p[len(plane):][:, MIRROR_SEGMENTS]
    mirrored = np.where(_ACROSS, 1.0 - mirrored, mirrored)
    return 0.5 * (direct + mirrored)


@dataclass(frozen=True)
class Binding:
    """Where a model meets the canonical body: its 12 canonical points and scored segments.

    ``points`` (12,) model joint index of each canonical point; ``segments``
    model tree indices that are scored, ``canonical`` the canonical segment
    each reads, ``sign`` +1 when the model segment's ``b``-nearer is the
    canonical one's, -1 when opposite.
    """

    network: Network
    points: np.ndarray
    segments: np.ndarray
    canonical: np.ndarray
    sign: np.ndarray


def _canonical_step(a: str, b: str) -> tuple[int, int] | None:
    """The canonical segment whose depth step has the sign of ``z_b - z_a``, and that sign."""
    for k, (_, ca, cb, _) in enumerate(CANONICAL_SEGMENTS):
        if (a, b) == (ca, cb):
            return k, 1
        if (a, b) == (cb, ca):
            return k, -1
    # A girdle midpoint and one of its own joints: z_b - z_mid = (z_b - z_other) / 2.
    for mid, pair in MIDPOINTS.items():
        if a == mid and b in pair:
            other = pair[1] if b == pair[0] else pair[0]
            return _canonical_step(other, b)
        if b == mid and a in pair:
            other = pair[1] if a == pair[0] else pair[0]
            return _canonical_step(a, other)
    return None


@lru_cache(maxsize=64)
def binding(model: Model) -> Binding | None:
    """The model's learned prior bound to its joints and segments, or None without one."""
    if model.prior is None or model.prior.learned is None:
        return None
    spec = model.prior.learned
    try:
        network = load_network(spec.network)
    except ModelError as error:
        raise ModelError(f"model '{model.name}': {error}") from None
    canonical_of = {joint: canonical for canonical, joint in spec.joints}
    to_model = dict(spec.joints)
    points = np.array([model.joint_index(to_model[name]) for name in CANONICAL_JOINTS[:12]], dtype=np.intp)
    rows = []
    for k, seg in enumerate(model.tree):
        a, b = canonical_of.get(seg.a), canonical_of.get(seg.b)
        step = _canonical_step(a, b) if a and b else None
        if step is not None:
            rows.append((k, step[0], step[1]))
    if not rows:
        raise ModelError(f"model '{model.name}': its learned prior scores none of its segments")
    k, c, sign = (np.array(col) for col in zip(*rows))
    return Binding(network, points, k.astype(np.intp), c.astype(np.intp), sign.astype(float))


def unary(model: Model, plane: np.ndarray) -> tuple[np.ndarray, float] | None:
    """Per frame and tree segment the cost ``-log P`` of each near flag, ``(F, S, 2)`` (column 1:
    ``b`` nearer), and the weight of the hand-made terms beside it; None without a learned prior.

    ``plane`` ``(F, J, 2)``: the model's image-plane points.  Segments the
    network does not read cost 0 either way; so do frames missing a canonical point.
    Costs are relative to the likelier flag (``-log(P / max P)``), so the likelier costs 0.
    """
    bound = binding(model)
    if bound is None:
        return None
    points = plane[:, bound.points]
    seen = np.isfinite(points).all(axis=(1, 2))
    p = np.full((len(plane), len(CANONICAL_SEGMENTS)), 0.5)
    if seen.any():
        p[seen] = probabilities(bound.network, canonical_plane(points[seen]))
    p_b = np.where(bound.sign > 0, p[:, bound.canonical], 1.0 - p[:, bound.canonical])
    p_b = np.clip(p_b, 1e-6, 1 - 1e-6)
    # -log of each flag's probability over the likelier flag's: >= 0, 0 for the likelier one
    best = np.log(np.maximum(p_b, 1.0 - p_b))
    cost = np.zeros((len(plane), len(model.tree), 2))
    cost[:, bound.segments, 0] = best - np.log1p(-p_b)
    cost[:, bound.segments, 1] = best - np.log(p_b)
    return cost, bound.network.hand_weight


def continuity_scale(model: Model) -> float:
    """How much the series' continuity weighs for this model: its network's ``continuity`` (1 without one)."""
    bound = binding(model)
    return 1.0 if bound is None else bound.network.continuity
