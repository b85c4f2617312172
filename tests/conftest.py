"""Shared helpers for the property tests: ground-truth poses, projections, strategies.

Ground truth is built in 3D and projected, never derived from the solver:

* :func:`random_pose` places the joints of any model whose tree the solver
  accepts (chains, branching trees, and Taylor's human whose spine runs
  between the girdle midpoints): from the root, each tree segment gets a
  random unit direction times its model length; a midpoint reached (or used
  as the root) before its two defining joints is placed first and its
  defining joints at +-half the length of the segment joining them (the
  girdle), so the midpoint really is their midpoint.
* :func:`project` is the scaled-orthographic camera of ``core.solver``'s
  docstring: ``u = s X / aspect``, ``v = -s Y``.
* :func:`true_near` reads the near ends off the truth: ``z_b > z_a``.

Hypothesis strategies draw a seed for numpy plus the continuous parameters
(scale, aspect), so failures shrink to a reproducible seed.
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)

from core import Model, load_model  # noqa: E402
from core.solve import solver  # noqa: E402

#: Hypothesis settings for the tests here (no global profile: other test files keep theirs).
_QUIET = [HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much]
#: PHOTO_POSE_SOAK=20 multiplies every example count (a long soak run; the default keeps
#: the property tests of this directory well under a minute).
_SOAK = max(1, int(os.environ.get("PHOTO_POSE_SOAK", "1")))
FEW = settings(max_examples=15 * _SOAK, deadline=None, suppress_health_check=_QUIET)
SOME = settings(max_examples=40 * _SOAK, deadline=None, suppress_health_check=_QUIET)
MANY = settings(max_examples=120 * _SOAK, deadline=None, suppress_health_check=_QUIET)

HUMAN = load_model("taylor_human")

#: The Pythons of the bpy venvs made by tools/setup.sh (Blender as a module), from tools/test.sh.
BPY_PYTHONS = [p for p in os.environ.get("PHOTOPOSE_BPY_PYTHONS", "").split(os.pathsep) if p]


@pytest.fixture(scope="session")
def extension_zip(tmp_path_factory):
    """The extension built from the source tree by Blender's own tool, once per test session."""
    import subprocess
    from pathlib import Path

    tool = os.environ.get("PHOTOPOSE_BLENDER_EXT")
    if not tool:
        pytest.skip("PHOTOPOSE_BLENDER_EXT not set: run the suite with tools/test.sh")
    out = tmp_path_factory.mktemp("zip")
    subprocess.run([sys.executable, tool, "build", "--source-dir", ROOT, "--output-dir", str(out)],
                   check=True, capture_output=True)
    return next(Path(out).glob("photo_pose-*.zip"))


# ------------------------------------------------------------------ models
def chain_dict(lengths, closing_length=None, name="chain", height=None):
    """A model dict for the open chain j0-j1-...-jn (segments ``s1..sn``).

    With ``closing_length`` a closing segment ``close`` joins ``jn`` back to ``j0``.
    """
    joints = [f"j{i}" for i in range(len(lengths) + 1)]
    segments = [{"name": f"s{i + 1}", "joints": [joints[i], joints[i + 1]], "length": float(l)}
                for i, l in enumerate(lengths)]
    if closing_length is not None:
        segments.append({"name": "close", "joints": [joints[-1], joints[0]],
                         "length": float(closing_length), "closing": True})
    data = {"name": name, "joints": joints, "root": "j0", "segments": segments}
    if height is not None:
        data["height"] = float(height)
    return data


def chain_model(lengths, closing_length=None, name="chain", height=None) -> Model:
    return Model.from_dict(chain_dict(lengths, closing_length, name, height))


def tree_dict(parents, lengths, name="tree", flip=()):
    """A branching tree: joint ``i + 1`` hangs from joint ``parents[i]`` (< i + 1).

    Segment ``k`` runs parent -> child unless ``k`` is in ``flip``.
    """
    joints = [f"n{i}" for i in range(len(parents) + 1)]
    segments = []
    for k, (p, l) in enumerate(zip(parents, lengths)):
        ends = [joints[p], joints[k + 1]]
        if k in flip:
            ends.reverse()
        segments.append({"name": f"t{k}", "joints": ends, "length": float(l)})
    return {"name": name, "joints": joints, "root": "n0", "segments": segments}


# ------------------------------------------------------------------ poses
def unit(rng: np.random.Generator, size=3) -> np.ndarray:
    while True:
        v = rng.normal(size=size)
        n = np.linalg.norm(v)
        if n > 1e-6:
            return v / n


def random_pose(model: Model, rng: np.random.Generator, offset: float = 0.0) -> np.ndarray:
    """Random joints ``(J, 3)`` (model.joints order) satisfying every tree segment length.

    ``offset``: scale of a random translation of the whole pose.
    """
    index = {name: i for i, name in enumerate(model.joints)}
    pos: dict[str, np.ndarray] = {}
    lengths = {s.name: s.length for s in model.tree}

    def girdle(p, q):
        for seg in model.tree:
            if {seg.a, seg.b} == {p, q}:
                return seg.length
        return None

    def place_mid(m, centre):
        p, q = model.midpoints[m]
        g = girdle(p, q)
        if g is None:
            raise ValueError(f"cannot place midpoint {m} of unplaced {p}, {q}")
        pos[m] = centre
        half = 0.5 * g * unit(rng)
        for end, sign in ((p, 1.0), (q, -1.0)):
            if end in model.midpoints:
                raise ValueError("nested midpoints unsupported by the generator")
            pos[end] = centre + sign * half

    start = offset * rng.normal(size=3)
    if model.root in model.midpoints:
        place_mid(model.root, start)
    else:
        pos[model.root] = start
    while len(pos) < len(model.joints):
        progress = False
        for m, (p, q) in model.midpoints.items():
            if m not in pos and p in pos and q in pos:
                pos[m] = 0.5 * (pos[p] + pos[q])
                progress = True
        for seg in model.tree:
            for have, want in ((seg.a, seg.b), (seg.b, seg.a)):
                if have in pos and want not in pos:
                    target = pos[have] + lengths[seg.name] * unit(rng)
                    if want in model.midpoints:
                        place_mid(want, target)
                    else:
                        pos[want] = target
                    progress = True
        if not progress:
            raise ValueError("generator cannot place every joint")
    out = np.empty((len(model.joints), 3))
    for name, p in pos.items():
        out[index[name]] = p
    return out


def project(model: Model, joints: np.ndarray, s, aspect: float = 1.0) -> np.ndarray:
    """Scaled orthographic pixels ``(..., n_observed, 2)`` of joints ``(..., J, 3)``."""
    n = len(model.observed)
    s = np.asarray(s, dtype=float)[..., None]
    return np.stack([s * joints[..., :n, 0] / aspect, -s * joints[..., :n, 1]], axis=-1)


def true_near(model: Model, joints: np.ndarray) -> np.ndarray:
    return joints[..., model.seg_b, 2] > joints[..., model.seg_a, 2]


def segment_lengths(model: Model, joints: np.ndarray) -> np.ndarray:
    return np.linalg.norm(joints[..., model.seg_b, :] - joints[..., model.seg_a, :], axis=-1)


def root_to_zero(model: Model, joints: np.ndarray) -> np.ndarray:
    """Shift joints along z so the root has z = 0 (the solver's convention)."""
    r = model.joint_index(model.root)
    out = np.array(joints, dtype=float, copy=True)
    out[..., 2] -= out[..., r:r + 1, 2]
    return out


def size_of(model: Model) -> float:
    """The length unit for tolerances 'of height': the model height or total length."""
    return float(model.height) if model.height else float(model.lengths.sum())


@dataclass
class Truth:
    model: Model
    joints: np.ndarray   # (J, 3) ground truth, camera frame
    s: float
    aspect: float
    pixels: np.ndarray   # (n_observed, 2)
    near: np.ndarray     # (S,) bool
    seed: int = 0

    @property
    def plane(self) -> np.ndarray:
        return solver.image_plane(self.model, self.pixels[None], self.aspect)[0]

    @property
    def s_min(self) -> float:
        """Eq. 3 from the truth: ``s * max_k |d XY_k| / l_k``."""
        d = self.joints[self.model.seg_b, :2] - self.joints[self.model.seg_a, :2]
        return float(self.s * (np.linalg.norm(d, axis=-1) / self.model.lengths).max())

    @property
    def dz(self) -> np.ndarray:
        return self.joints[self.model.seg_b, 2] - self.joints[self.model.seg_a, 2]


def make_truth(model, joints, s, aspect=1.0, seed=0) -> Truth:
    return Truth(model, joints, float(s), float(aspect), project(model, joints, s, aspect),
                 true_near(model, joints), seed)


# ------------------------------------------------------------------ strategies
seeds = st.integers(0, 2 ** 32 - 1)
scales = st.floats(0.3, 40.0)
aspects = st.sampled_from([1.0, 0.5, 0.9, 4 / 3, 2.0]) | st.floats(0.4, 2.5)


@st.composite
def chain_models(draw, min_segments=1, max_segments=7):
    lengths = draw(st.lists(st.floats(0.2, 10.0), min_size=min_segments, max_size=max_segments))
    return chain_model(lengths)


@st.composite
def tree_models(draw, max_segments=8):
    """Random branching trees with random segment orientations (a -> b or b -> a)."""
    count = draw(st.integers(1, max_segments))
    parents = [draw(st.integers(0, k)) for k in range(count)]
    lengths = draw(st.lists(st.floats(0.2, 10.0), min_size=count, max_size=count))
    flip = draw(st.sets(st.integers(0, count - 1)))
    return Model.from_dict(tree_dict(parents, lengths, flip=flip))


models = st.just(HUMAN) | chain_models() | tree_models()


@st.composite
def truths(draw, model=None, with_aspect=False, offset=5.0):
    """A random ground-truth pose of ``model`` (default: human or a random chain/tree)."""
    m = draw(models) if model is None else model
    seed = draw(seeds)
    rng = np.random.default_rng(seed)
    joints = random_pose(m, rng, offset=offset)
    s = draw(scales)
    aspect = draw(aspects) if with_aspect else 1.0
    return make_truth(m, joints, s, aspect, seed)


human_truths = truths(model=HUMAN)


# ------------------------------------------------------------------ plausible human
def _rot_y(deg):
    a = np.radians(deg)
    return np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])


def _rot_x(deg):
    a = np.radians(deg)
    return np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])


def _lean(forward_deg, side_deg=0.0):
    """Unit direction 'down', leaned forward (+z) and to the figure's left (+x), degrees."""
    f, s = np.radians(forward_deg), np.radians(side_deg)
    v = np.array([np.sin(s), -np.cos(f) * np.cos(s), np.sin(f) * np.cos(s)])
    return v / np.linalg.norm(v)


def standing_human(model: Model = HUMAN, yaw=0.0, pitch=30.0,
                   thigh=12.0, shin=-14.0, upper_arm=-8.0, forearm=20.0,
                   arm_side=12.0, leg_side=3.0, left_knee_forward=False) -> np.ndarray:
    """A plausible standing figure facing the camera (+z): knees slightly bent backward
    (thigh leans forward, shin back), arms hanging, elbows bent forward.  Angles in degrees.

    ``yaw`` turns the figure about its vertical (+: its left side away from the camera);
    ``pitch`` is the camera's elevation (+: camera above, the figure's up tilts toward it).

    ``left_knee_forward`` mirrors the left shin about the thigh's forward plane, so
    the left knee bends forward (hyper-extension) with the rest unchanged.
    """
    L = {s.name: s.length for s in model.segments}
    P = {}
    # Figure frame: left = +x, up = +y, forward = +z (facing the viewer).
    P["left_hip"] = np.array([L["pelvic_girdle"] / 2, 0.0, 0.0])
    P["right_hip"] = -P["left_hip"]
    hc = np.zeros(3)
    sc = hc + L["spine"] * np.array([0.0, 1.0, 0.0])
    P["left_shoulder"] = sc + np.array([L["shoulder_girdle"] / 2, 0, 0])
    P["right_shoulder"] = sc - np.array([L["shoulder_girdle"] / 2, 0, 0])
    for side, sign in (("left", 1.0), ("right", -1.0)):
        P[f"{side}_elbow"] = P[f"{side}_shoulder"] + L[f"{side}_upper_arm"] * _lean(upper_arm, sign * arm_side)
        P[f"{side}_hand"] = P[f"{side}_elbow"] + L[f"{side}_forearm"] * _lean(forearm, sign * arm_side)
        P[f"{side}_knee"] = P[f"{side}_hip"] + L[f"{side}_thigh"] * _lean(thigh, sign * leg_side)
        shin_deg = shin
        if side == "left" and left_knee_forward:
            shin_deg = 2 * thigh - shin  # reflect the shin to the other side of the thigh
        P[f"{side}_foot"] = P[f"{side}_knee"] + L[f"{side}_foreleg"] * _lean(shin_deg, sign * leg_side)
    P["hip_center"] = hc
    P["shoulder_center"] = sc
    R = _rot_x(pitch) @ _rot_y(yaw)
    return np.array([R @ P[name] for name in model.joints])


# ------------------------------------------------------------------ fixtures
@pytest.fixture(scope="session")
def human() -> Model:
    return HUMAN
