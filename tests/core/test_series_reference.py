"""The photo series' near ends checked against references that share no code with the series.

:func:`core.series.sequence.choose_near` minimises, over the near flags ``x_f`` of every frame,

    sum_f  prior(x_f)  +  sum_f  sum_k  w_f (1 - cos angle(d_fk(x_f), d_(f+1)k(x_(f+1))))

with ``w_f = CONTINUITY_WEIGHT x continuity x learned.continuity_scale(model) / S /
max(gap_f / median gap, 1)`` and ``d_fk`` the unit 3D direction of tree segment ``k`` in frame ``f``.
The references here take from the core only

* the single-photo prior score of every complete near-end combination of one frame
  (:func:`core.rank.ranking.scores`, a penalty: lower is better, the same ``-log`` convention the
  series adds to; the series reports it as ``Series.scores``, checked), and
* the 3D joints of a frame for given near flags (:func:`core.solve.solver.solve`, the public
  one-photo reconstruction), from which the directions are taken as ``(b - a) / |b - a|``;

the continuity cost (weight, ``1 / S``, the gap scaling, the frame pairing ``f`` with ``f + 1``)
is written out below and the minimum is found by enumerating every combination of every frame,
not by the series' factor tables, its ``_segment_costs``/``_directions`` or its Viterbi.  The data
are ground-truth 3D poses projected orthographically (``helpers.project``), never solver output.

Where the series' block-coordinate DP is exact:

* a model whose every tree segment moves the torso frame (the prior's *hub*): then there are no
  limb groups and the series runs one Viterbi over all ``2^S`` settings, which is exact; the small
  chains with a hand-made prior below are built that way (checked: ``frame_dependencies`` is every
  segment).  Every combination of up to 4,096 is enumerated.
* taylor_human (hub of 3 segments, 4 limbs of 2): the hub/limb sweeps are only a local optimum in
  general -- on unrelated random poses from ``helpers.random_pose`` they miss the minimum in a few
  per cent of 2-3 frame series -- but on plausible, smoothly moving figures
  (``helpers.standing_human``) they reached it in each of 600 series tried.  Those tests therefore
  use plausible motion with derandomized examples (the same series every run), over every one of
  the 2048^2 (2 frames) or, the end frames eliminated exactly, 2048^3 (3 frames) combinations; a
  few pinned unrelated-pose series, where the later sweeps are needed and do reach the minimum,
  guard those sweeps.

The walking test needs no reference at all: a turning figure seen from above whose forearms the
frames alone (``continuity=0``) get wrong in some frames, and the series (continuity on) gets every
near end of every frame right against the truth (``helpers.true_near``).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from helpers import FEW, HUMAN, SOME, chain_dict, project, random_pose, standing_human, true_near
from core import Model
from core.rank import learned, prior, ranking
from core.series import sequence as series
from core.solve import solver


# ------------------------------------------------------------------ the reference objective
def all_rows(count: int) -> np.ndarray:
    """Every near-flag setting of ``count`` segments: row ``c`` has segment ``k``'s flag = bit ``k`` of ``c``."""
    codes = np.arange(1 << count)
    return np.array([[(c >> k) & 1 for k in range(count)] for c in codes], dtype=bool)


def codes_of(near: np.ndarray) -> np.ndarray:
    """The row index in :func:`all_rows` of each frame's near flags ``(F, S)``."""
    return near.astype(np.int64) @ (1 << np.arange(near.shape[-1]))


def unit_directions(model: Model, joints: np.ndarray) -> np.ndarray:
    """Unit 3D direction ``a -> b`` of every tree segment: joints ``(..., J, 3)`` -> ``(..., S, 3)``."""
    a = [model.joint_index(seg.a) for seg in model.tree]
    b = [model.joint_index(seg.b) for seg in model.tree]
    step = joints[..., b, :] - joints[..., a, :]
    return step / np.linalg.norm(step, axis=-1, keepdims=True)


def pair_weights(model: Model, frames: np.ndarray, continuity: float) -> np.ndarray:
    """``w_f`` of each consecutive pair of frames: the weight per segment and unit of ``1 - cos``."""
    gaps = np.diff(np.asarray(frames)).astype(float)
    median_gap = float(np.median(gaps))
    return np.array([prior.CONTINUITY_WEIGHT * continuity * learned.continuity_scale(model)
                     / len(model.tree) / max(gap / median_gap, 1.0) for gap in gaps])


def reference(model: Model, pixels: np.ndarray, frames: np.ndarray, s: np.ndarray, continuity: float):
    """``(unary (F, N), pairwise [(N, N)] * (F - 1), directions (F, N, S, 3))`` over all ``N = 2^S``
    combinations of each frame: the prior penalty of each, and ``sum_k w_f (1 - d . d')`` between
    the combinations of frames ``f`` and ``f + 1``."""
    plane = solver.image_plane(model, pixels)
    rows = all_rows(len(model.tree))
    n = len(rows)
    unary = np.stack([ranking.scores(model, plane[f:f + 1], s[f:f + 1], rows)[0] for f in range(len(plane))])
    directions = np.stack([unit_directions(model, solver.solve(model, np.repeat(plane[f:f + 1], n, 0),
                                                               np.full(n, s[f]), rows))
                           for f in range(len(plane))])                       # (F, N, S, 3)
    flat = directions.reshape(len(plane), n, -1)      # sum over segments of the dot products = one matmul
    segments = len(model.tree)
    weights = pair_weights(model, frames, continuity)
    pairwise = [w * (segments - flat[f] @ flat[f + 1].T) for f, w in enumerate(weights)]
    return unary, pairwise, directions


def objective(unary: np.ndarray, pairwise: list[np.ndarray], codes: np.ndarray) -> float:
    return float(unary[np.arange(len(codes)), codes].sum()
                 + sum(p[codes[f], codes[f + 1]] for f, p in enumerate(pairwise)))


def brute_force_minimum(unary: np.ndarray, pairwise: list[np.ndarray]) -> float:
    """The minimum over every combination of every frame: the full ``N^F`` table."""
    frames, n = unary.shape
    total = np.zeros((n,) * frames)
    for f in range(frames):
        shape = [1] * frames
        shape[f] = n
        total = total + unary[f].reshape(shape)
    for f, p in enumerate(pairwise):
        shape = [1] * frames
        shape[f] = shape[f + 1] = n
        total = total + p.reshape(shape)
    return float(total.min())


def three_frame_minimum(unary: np.ndarray, pairwise: list[np.ndarray]) -> float:
    """The minimum over all ``N^3`` combinations of three frames, the end frames eliminated exactly:
    ``min_x1 [U1(x1) + min_x0 (U0(x0) + P01(x0, x1)) + min_x2 (P12(x1, x2) + U2(x2))]``."""
    first = (unary[0][:, None] + pairwise[0]).min(0)
    last = (pairwise[1] + unary[2][None, :]).min(1)
    return float((first + unary[1] + last).min())


def check_the_series_reaches(model, result, pixels, frames, continuity, minimum_of):
    """The series' total, by the reference objective, is the enumerated minimum; its joints and
    reported scores are those of its near ends."""
    unary, pairwise, _ = reference(model, pixels, frames, result.s, continuity)
    codes = codes_of(result.near)
    ours = objective(unary, pairwise, codes)
    # the same total from the joints the series returns (its own 3D reconstruction of each frame)
    d = unit_directions(model, result.joints)
    weights = pair_weights(model, frames, continuity)
    from_joints = unary[np.arange(len(codes)), codes].sum() + sum(
        w * (1.0 - (d[f] * d[f + 1]).sum(-1)).sum() for f, w in enumerate(weights))
    np.testing.assert_allclose(from_joints, ours, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(result.scores, unary[np.arange(len(codes)), codes], rtol=1e-9, atol=1e-12)
    best = minimum_of(unary, pairwise)
    assert ours <= best + 1e-9 * max(1.0, abs(best)), (ours, best)
    return ours, best, unary, pairwise


# ------------------------------------------------------------------ data
def hub_chain(lengths, view: float, hinge: float) -> Model:
    """A chain ``j0 - ... - jn`` with a hand-made prior whose torso frame (up ``j0 -> j(n-1)``, left
    ``j(n-1) -> jn``) depends on every segment: all of them are the prior's hub, so the series'
    DP is one exact Viterbi over all ``2^S`` settings."""
    n = len(lengths)
    data = chain_dict(lengths, name=f"hub_chain_{n}")
    data["prior"] = {
        "torso": {"up": ["j0", f"j{n - 1}"], "left": [[f"j{n - 1}", f"j{n}"]]},
        "hinges": [{"parent": f"s{i}", "child": f"s{i + 1}", "bend": ("forward", "backward")[i % 2],
                    "rest": "down", "weight": hinge} for i in range(1, n)],
        "limits": [{"segment": "s1", "toward": "backward", "max_deg": 30}],
        "rest": {f"s{i}": "down" for i in range(1, n + 1)},
        "view": {"lower_end_farther": view},
    }
    model = Model.from_dict(data, source="tests")
    assert sorted(prior.frame_dependencies(model).tolist()) == list(range(n)), "not an all-hub model"
    return model


def chain_motion(model: Model, rng: np.random.Generator, frames: int, wobble: float) -> np.ndarray:
    """Truth joints ``(F, J, 3)`` of a chain: a random pose, then every segment's direction turned
    a little (``wobble``: the noise added to its unit vector) from frame to frame."""
    first = random_pose(model, rng)
    lengths = np.array([seg.length for seg in model.tree])
    directions = np.diff(first, axis=0) / lengths[:, None]       # chain_dict: segment k joins j(k) -> j(k+1)
    out = []
    for _ in range(frames):
        out.append(np.vstack([first[:1], first[:1] + np.cumsum(lengths[:, None] * directions, axis=0)]))
        directions = directions + wobble * rng.normal(size=directions.shape)
        directions /= np.linalg.norm(directions, axis=-1, keepdims=True)
    return np.array(out)


def human_motion(rng: np.random.Generator, frames: int) -> np.ndarray:
    """Truth joints of a plausible figure (``helpers.standing_human``) whose view and limb angles
    change by a random step per frame."""
    start = dict(yaw=rng.uniform(-180, 180), pitch=rng.uniform(-20, 50), thigh=rng.uniform(-30, 50),
                 shin=rng.uniform(-40, 10), upper_arm=rng.uniform(-40, 60), forearm=rng.uniform(-10, 90))
    step = {k: rng.normal(0, 15) for k in start}
    return np.array([standing_human(**{k: start[k] + f * step[k] for k in start}) for f in range(frames)])


def numbers(rng: np.random.Generator, frames: int, max_gap: int) -> np.ndarray:
    """Increasing frame numbers ``(frames,)``, gaps of 1 to ``max_gap``."""
    gaps = rng.integers(1, max_gap + 1, frames - 1)
    return int(rng.integers(0, 5)) + np.concatenate([[0], np.cumsum(gaps)])


# ------------------------------------------------------------------ the tests
@SOME
@given(seed=st.integers(0, 2**32 - 1), segments=st.integers(2, 4), data=st.data(),
       wobble=st.sampled_from([0.05, 0.3, 1.0]), continuity=st.floats(0.05, 5.0),
       view=st.floats(0.0, 2.0), hinge=st.floats(0.1, 3.0))
def test_an_all_hub_chain_series_reaches_the_minimum_over_every_combination(
        seed, segments, data, wobble, continuity, view, hinge):
    frames = data.draw(st.integers(2, 12 // segments), label="frames")      # at most 4,096 combinations
    rng = np.random.default_rng(seed)
    model = hub_chain(rng.uniform(0.5, 4.0, segments), view, hinge)
    truth = chain_motion(model, rng, frames, wobble)
    s = rng.uniform(0.5, 8.0)
    pixels = project(model, truth, s) + rng.uniform(-50, 50, 2)
    number = numbers(rng, frames, 4)
    result = series.reconstruct_series(model, pixels, number, s=s, continuity=continuity, swaps="off")
    check_the_series_reaches(model, result, pixels, number, continuity, brute_force_minimum)


@settings(FEW, derandomize=True)
@given(seed=st.integers(0, 2**32 - 1), frames=st.integers(2, 3), max_gap=st.integers(1, 3),
       continuity=st.sampled_from([0.05, 0.3, 1.0, 3.0, 10.0]))
def test_a_human_series_reaches_the_minimum_over_every_combination(seed, frames, max_gap, continuity):
    rng = np.random.default_rng(seed)
    truth = human_motion(rng, frames)
    s = rng.uniform(1.0, 5.0)
    pixels = project(HUMAN, truth, s) + 300
    number = numbers(rng, frames, max_gap)
    result = series.reconstruct_series(HUMAN, pixels, number, s=s, continuity=continuity, swaps="off")
    minimum = brute_force_minimum if frames == 2 else three_frame_minimum
    check_the_series_reaches(HUMAN, result, pixels, number, continuity, minimum)


def test_a_human_series_trades_its_photos_against_continuity():
    """Not a tie: in these series the frames' own best near ends are not jointly best, so a
    continuity cost the series got wrong would show in the minimum above."""
    traded = 0
    for seed in range(6):
        rng = np.random.default_rng(seed)
        truth = human_motion(rng, 3)
        s = rng.uniform(1.0, 5.0)
        pixels = project(HUMAN, truth, s) + 300
        number = np.array([0, 1, 3])
        result = series.reconstruct_series(HUMAN, pixels, number, s=s, swaps="off")
        ours, best, unary, pairwise = check_the_series_reaches(HUMAN, result, pixels, number, 1.0,
                                                               three_frame_minimum)
        alone = objective(unary, pairwise, unary.argmin(-1))
        traded += alone > best + 1e-6 * max(1.0, best)
    assert traded >= 3


def test_each_pair_is_weighed_by_its_own_gap_over_a_range_of_continuity():
    """Frames 0, 1, 2, 7: the last pair is 5 median gaps apart (the mean gap is 7/3), so it weighs a
    fifth of the others.  As ``continuity`` grows the optimum passes through several settings; at
    every step the series must be at the enumerated minimum (a wrong weight of one pair moves the
    points where the optimum changes, and some step of the sweep lands between)."""
    number = np.array([0, 1, 2, 7])
    optima = set()
    for seed in (1, 3, 8):       # series whose optimum changes often along the sweep
        rng = np.random.default_rng(seed)
        model = hub_chain([2.0, 3.0, 2.5], view=1.0, hinge=1.0)
        truth = chain_motion(model, rng, len(number), 1.0)
        pixels = project(model, truth, 2.0)
        for continuity in np.geomspace(0.01, 100.0, 25):
            result = series.reconstruct_series(model, pixels, number, s=2.0, continuity=float(continuity),
                                               swaps="off")
            check_the_series_reaches(model, result, pixels, number, float(continuity), brute_force_minimum)
            optima.add((seed, tuple(codes_of(result.near))))
    assert len(optima) >= 12, "the sweep should pass through several optima of each series"


@pytest.mark.parametrize("seed, frames, continuity",
                         [(30, 2, 0.05), (140, 2, 0.05), (127, 3, 1.0), (135, 3, 0.05)])
def test_the_later_sweeps_reach_the_minimum_on_these_unrelated_human_poses(seed, frames, continuity):
    """Unrelated random poses (``helpers.random_pose``), where the hub/limb sweeps are only a local
    optimum in general: in these series the first sweep stops short of the minimum and the later
    ones (the limbs' neighbours folded into the hub's Viterbi) reach it.  Pinned examples, a
    regression test of those sweeps."""
    rng = np.random.default_rng(seed)
    truth = np.array([random_pose(HUMAN, rng) for _ in range(frames)])
    s = rng.uniform(1.0, 5.0)
    pixels = project(HUMAN, truth, s) + 300
    number = np.concatenate([[0], np.cumsum(rng.integers(1, 4, frames - 1))])
    result = series.reconstruct_series(HUMAN, pixels, number, s=s, continuity=continuity, swaps="off")
    minimum = brute_force_minimum if frames == 2 else three_frame_minimum
    check_the_series_reaches(HUMAN, result, pixels, number, continuity, minimum)


def walking(frames: int, s: float, turn: tuple[float, float], pitch: float):
    """A figure turning on the spot (yaw ``turn``), arms and legs swinging, seen from ``pitch``
    above: truth joints (root at z = 0) and pixels."""
    joints, pixels = [], []
    for f in range(frames):
        phase = 2 * np.pi * f / frames
        pose = standing_human(yaw=turn[0] + (turn[1] - turn[0]) * f / (frames - 1), pitch=pitch,
                              thigh=12 + 20 * np.sin(phase), upper_arm=-8 + 25 * np.sin(phase + np.pi))
        joints.append(pose - pose[HUMAN.joint_index(HUMAN.root)])
        pixels.append(project(HUMAN, pose, s) + 300)
    return np.array(joints), np.array(pixels)


def test_continuity_puts_right_the_near_ends_a_frame_alone_gets_wrong():
    """Seen from 40 degrees above, the hanging forearms of a figure turning from 10 to 70 degrees
    point down and away from the camera (the hand farther, ``|dz|`` 0.3 of the length or more); on
    the photos of frames 0, 1, 5 and 6 alone the prior prefers the hand nearer, while neighbouring
    frames read it right.  The series must get every near end of every frame right; the frames
    alone must not."""
    truth, pixels = walking(8, 3.0, (10.0, 70.0), 40.0)
    want = true_near(HUMAN, truth)
    clear = np.abs(unit_directions(HUMAN, truth)[..., 2]) > 0.25       # |dz| / length
    alone = series.reconstruct_series(HUMAN, pixels, s=3.0, continuity=0.0, swaps="off")
    together = series.reconstruct_series(HUMAN, pixels, s=3.0, swaps="off")
    wrong_alone = (alone.near != want) & clear
    forearms = [HUMAN.tree_index("left_forearm"), HUMAN.tree_index("right_forearm")]
    assert wrong_alone[:, forearms].any(), "the frames alone should get some forearm wrong"
    assert wrong_alone.any(-1).sum() >= 2
    np.testing.assert_array_equal(together.near, want)
    # and it is the continuity that did it: the photos alone still prefer the wrong end there
    f, k = np.argwhere(wrong_alone)[0]
    assert together.near_confidence[f, k] < 0.5
