"""Shared helpers of the tests (imported as ``helpers``; ``conftest.py`` keeps only fixtures and hooks):
ground-truth poses, projections, strategies, the hypothesis settings, fuzzing strategies and
the paths of the repository.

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

import copy
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

#: The repository root (the folder holding core/, bench/, tests/).
ROOT = Path(__file__).resolve().parent.parent
#: This folder, and the data files of the tests.
TESTS = ROOT / "tests"
DATA = TESTS / "data"

from core import Model, load_model  # noqa: E402
from core.errors import PhotoPoseError  # noqa: E402
from core.solve import solver  # noqa: E402


#: Hypothesis settings for the tests here (no global profile: other test files keep theirs).
QUIET = [HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much]

#: Hypothesis profiles, loaded before any test module builds its settings (conftest imports this
#: module first), so every ``@given`` inherits them:
#:
#: * ``ci`` (under ``CI=true``): derandomized -- each test draws the same examples on every run
#:   (a seed from the test's own source), no example database -- so a CI failure reproduces
#:   with the same command; the falsifying example is printed with its ``@reproduce_failure``
#:   blob;
#: * ``dev`` (otherwise): random examples, the local example database (``.hypothesis/``, ignored
#:   by git) replays past failures first; failures print the same blob.
#:
#: ``HYPOTHESIS_PROFILE=ci`` reproduces CI's examples locally.
settings.register_profile("ci", derandomize=True, database=None, print_blob=True)
settings.register_profile("dev", print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE")
                      or ("ci" if os.environ.get("CI", "").strip().lower() in ("1", "true", "yes") else "dev"))


#: PHOTO_POSE_SOAK=20 multiplies every example count (a long soak run; the default keeps
#: the property tests of this directory well under a minute).
_SOAK = max(1, int(os.environ.get("PHOTO_POSE_SOAK", "1")))


FEW = settings(max_examples=15 * _SOAK, deadline=None, suppress_health_check=QUIET)

SOME = settings(max_examples=40 * _SOAK, deadline=None, suppress_health_check=QUIET)

MANY = settings(max_examples=120 * _SOAK, deadline=None, suppress_health_check=QUIET)

HUMAN = load_model("taylor_human")


def _hand_made(model: Model) -> Model:
    data = model.to_dict()
    data["prior"].pop("learned", None)
    data["prior"]["view"] = {"lower_end_farther": 0.02}   # the presets' hand-made prior before human12
    return Model.from_dict(dict(data, name=f"{model.name}_hand_made"), source="tests")


#: taylor_human ranked by the hand-made prior alone (no learned network): tests of that prior.
HAND_HUMAN = _hand_made(HUMAN)


#: MediaPipe Pose's 33 landmarks in its output order, written out from the Pose Landmarker guide
#: (an independent reference for the layout files and the detector's output).
MEDIAPIPE_LANDMARKS = ["nose", "left_eye_inner", "left_eye", "left_eye_outer", "right_eye_inner", "right_eye",
                       "right_eye_outer", "left_ear", "right_ear", "mouth_left", "mouth_right", "left_shoulder",
                       "right_shoulder", "left_elbow", "right_elbow", "left_wrist", "right_wrist", "left_pinky",
                       "right_pinky", "left_index", "right_index", "left_thumb", "right_thumb", "left_hip",
                       "right_hip", "left_knee", "right_knee", "left_ankle", "right_ankle", "left_heel",
                       "right_heel", "left_foot_index", "right_foot_index"]


def repeated_walk(folder: Path, repeats: int) -> int:
    """A long OpenPose series in ``folder``: the walk sample's 48 keypoint files ``repeats`` times,
    numbered on (``long_000000000000_keypoints.json`` ...).  Returns the number of frames."""
    import shutil

    sources = sorted((ROOT / "samples" / "walk").glob("walk_*_keypoints.json"))
    for r in range(repeats):
        for i, path in enumerate(sources):
            shutil.copyfile(path, folder / f"long_{r * len(sources) + i:012d}_keypoints.json")
    return repeats * len(sources)


#: The Pythons of the bpy venvs made by tools/setup.sh (Blender as a module), from tools/test.sh.
BPY_PYTHONS = [p for p in os.environ.get("PHOTOPOSE_BPY_PYTHONS", "").split(os.pathsep) if p]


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


# ------------------------------------------------------------------ solver checks (property tests)
def near_rows(data, model, frames=None):
    """Random near-end booleans ``(S,)`` (or ``(frames, S)``)."""
    count = len(model.tree)
    shape = count if frames is None else frames * count
    flags = data.draw(st.lists(st.booleans(), min_size=shape, max_size=shape))
    array = np.array(flags, dtype=bool)
    return array if frames is None else array.reshape(frames, count)


def assert_reprojects(model, joints, pixels, s, aspect):
    got = solver.reproject(model, joints, s, aspect)
    scale = max(1.0, float(np.abs(pixels).max()))
    np.testing.assert_allclose(got.reshape(pixels.shape), pixels, rtol=0, atol=1e-9 * scale)
    # and by the documented formula, independently of solver.reproject
    n = len(model.observed)
    s = np.asarray(s, dtype=float).reshape(-1, 1)
    u = s * joints[..., :n, 0] / aspect
    v = -s * joints[..., :n, 1]
    np.testing.assert_allclose(np.stack([u, v], -1).reshape(pixels.shape), pixels,
                               rtol=0, atol=1e-9 * scale)


def assert_lengths(model, joints, rtol=1e-9):
    got = segment_lengths(model, joints)
    np.testing.assert_allclose(got, np.broadcast_to(model.lengths, got.shape), rtol=rtol, atol=0)


@st.composite
def frame_stacks(draw, model=None):
    m = draw(models) if model is None else model
    frames = draw(st.integers(1, 6))
    out = []
    for _ in range(frames):
        rng = np.random.default_rng(draw(seeds))
        out.append(make_truth(m, random_pose(m, rng, offset=4.0), draw(st.floats(0.3, 30.0))))
    return m, out


# ------------------------------------------------------------------ bad input
def good_pixels(seed=0, s=5.0):
    truth = make_truth(HUMAN, random_pose(HUMAN, np.random.default_rng(seed)), s)
    return truth.pixels.copy(), truth


# ------------------------------------------------------------------ fuzzing (bad input)
SAFE_INT = st.integers(-10 ** 12, 10 ** 12)   # huge ints: see test_huge_integer_in_model_json


NAMES = st.sampled_from(list(HUMAN.joints) + [s.name for s in HUMAN.segments]
                        + ["j0", "j1", "j2", "s1", "s2", "close", "x", ""])

KEYS = st.sampled_from(["name", "joints", "midpoints", "root", "segments", "length", "closing",
                        "height", "description", "source", "units", "prior", "a", "b"])

leaves = (st.none() | st.booleans() | SAFE_INT | st.floats(allow_nan=True, allow_infinity=True)
          | st.text(max_size=6) | NAMES)

json_values = st.recursive(
    leaves, lambda inner: st.lists(inner, max_size=4) | st.dictionaries(KEYS | st.text(max_size=5),
                                                                         inner, max_size=4),
    max_leaves=12)


def _paths(value, prefix=()):
    yield prefix
    if isinstance(value, dict):
        for k, v in value.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield from _paths(v, prefix + (i,))


@st.composite
def mutated(draw, base, where=()):
    """``base`` with a few random edits (replace, delete, insert) under the path ``where``."""
    data = copy.deepcopy(base)
    for _ in range(draw(st.integers(1, 3))):
        node = data
        for key in where:
            node = node[key]
        paths = [p for p in _paths(node) if p]
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent = node
        for key in path[:-1]:
            parent = parent[key]
        op = draw(st.sampled_from(["replace", "replace", "delete", "insert"]))
        if op == "replace":
            parent[path[-1]] = draw(json_values)
        elif op == "delete":
            del parent[path[-1]]
        elif isinstance(parent, dict):
            parent[draw(KEYS)] = draw(json_values)
        else:
            parent.insert(draw(st.integers(0, len(parent))), draw(json_values))
    return data


def only_typed_errors(fn, *args):
    try:
        return fn(*args)
    except PhotoPoseError as exc:
        assert str(exc), "an error without a message"
        return exc


# ------------------------------------------------------------------ BVH clips (bench)
def cmu_like_clip(frames: int, seed: int = 3) -> str:
    """A tiny BVH with the CMU joint names the benchmark maps (metres, Y up), random moderate motion."""
    joints = []  # (name, parent index, offset, channel order)
    zyx, zxy = "Zrotation Yrotation Xrotation", "Zrotation Xrotation Yrotation"

    def add(name: str, parent: int, offset: tuple[float, float, float], order: str = zyx) -> int:
        joints.append((name, parent, offset, order))
        return len(joints) - 1

    hips = add("Hips", -1, (0, 0, 0))
    for side, x in (("Left", 1), ("Right", -1)):
        hip = add(f"{side}Hip", hips, (0.07 * x, -0.09, 0.0))
        knee = add(f"{side}Knee", hip, (0.0, -0.42, 0.0))
        ankle = add(f"{side}Ankle", knee, (0.0, -0.40, 0.0))
        add(f"{side}Toe", ankle, (0.0, -0.05, 0.12))          # its end site: <side>Toe_End
    chest = add("Chest", hips, (0.0, 0.40, 0.0))
    add("Head", chest, (0.0, 0.20, 0.0))                       # its end site: Head_End
    for side, x in (("Left", 1), ("Right", -1)):
        shoulder = add(f"{side}Shoulder", chest, (0.17 * x, 0.05, 0.0), zxy)
        elbow = add(f"{side}Elbow", shoulder, (0.0, -0.25, 0.0), zxy)
        add(f"{side}Wrist", elbow, (0.0, -0.20, 0.0), zxy)
    children = {j: [k for k, item in enumerate(joints) if item[1] == j] for j in range(len(joints))}

    def block(j: int, depth: int) -> list[str]:
        name, parent, offset, order = joints[j]
        pad = "  " * depth
        head = "ROOT" if parent < 0 else "JOINT"
        chans = f"6 Xposition Yposition Zposition {order}" if parent < 0 else f"3 {order}"
        out = [f"{pad}{head} {name}", f"{pad}{{", f"{pad}  OFFSET {offset[0]} {offset[1]} {offset[2]}",
               f"{pad}  CHANNELS {chans}"]
        for k in children[j]:
            out += block(k, depth + 1)
        if not children[j]:
            out += [f"{pad}  End Site", f"{pad}  {{", f"{pad}    OFFSET 0 -0.05 0", f"{pad}  }}"]
        return out + [f"{pad}}}"]

    rng = np.random.default_rng(seed)
    rows = []
    for _ in range(frames):
        values = [0.1, 0.95, 0.0] + list(rng.uniform(-30, 30, 3 * len(joints)))
        rows.append(" ".join(f"{v:.5f}" for v in values))
    return "\n".join(["HIERARCHY"] + block(0, 0) + ["MOTION", f"Frames: {frames}", "Frame Time: 0.0083333"]
                     + rows) + "\n"
