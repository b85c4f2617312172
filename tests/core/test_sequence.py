"""Properties of a photo series (core.series.sequence): scale policies, the DP over frames, overrides,
hidden joints, flags, and bad input naming the frame."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from helpers import FEW, HUMAN, SOME, project, standing_human, true_near
from core.rank import learned, prior, ranking
from core.series import sequence as series
from core.solve import solver
from core.series.dynprog import viterbi
from core.errors import InputError, PhotoPoseError


def walking(frames=24, s=3.0, noise=0.0, seed=0, turn=(10.0, 70.0)):
    """A figure turning on the spot, arms and legs swinging: truth joints and pixels."""
    rng = np.random.default_rng(seed)
    joints, pixels = [], []
    for f in range(frames):
        phase = 2 * np.pi * f / frames
        pose = standing_human(yaw=turn[0] + (turn[1] - turn[0]) * f / max(frames - 1, 1), pitch=15.0,
                              thigh=12 + 20 * np.sin(phase), upper_arm=-8 + 25 * np.sin(phase + np.pi))
        joints.append(pose - pose[HUMAN.joint_index(HUMAN.root)])
        pixels.append(project(HUMAN, pose, s) + rng.normal(0, noise, (len(HUMAN.observed), 2)) + 300)
    return np.array(joints), np.array(pixels)


def objective(model, plane, s, frames, near, weight=None):
    if weight is None:   # the series' own weight (a learned prior scales it)
        weight = prior.CONTINUITY_WEIGHT * learned.continuity_scale(model)
    rows = ranking.combinations(len(model.tree))
    unary = ranking.scores(model, plane, s, rows)
    code = near.astype(int) @ (1 << np.arange(len(model.tree)))
    costs = series._segment_costs(model, series._directions(model, plane, s), frames, weight)
    pair = series._chain_pairwise(costs, tuple(range(len(model.tree))))
    return unary, pair, (unary[np.arange(len(near)), code].sum()
                         + pair[np.arange(len(near) - 1), code[:-1], code[1:]].sum())


@pytest.mark.slow
@FEW
@given(seed=st.integers(0, 2**32 - 1), frames=st.integers(2, 4), step=st.integers(0, 6))
def test_the_series_never_scores_worse_than_frames_chosen_alone_nor_better_than_the_exact_dp(
        seed, frames, step):
    rng = np.random.default_rng(seed)
    base = rng.uniform(200, 400, (len(HUMAN.observed), 2))
    pixels = base + np.cumsum(rng.normal(0, step + 0.5, (frames, len(HUMAN.observed), 2)), 0)
    numbers = np.cumsum(rng.integers(1, 3, frames))
    result = series.reconstruct_series(HUMAN, pixels, numbers)
    plane = solver.image_plane(HUMAN, pixels)
    alone, _ = ranking.best_per_frame(HUMAN, plane, result.s)
    unary, pair, ours = objective(HUMAN, plane, result.s, numbers, result.near)
    *_, theirs = objective(HUMAN, plane, result.s, numbers, alone)
    exact = viterbi(unary[:, None], pair[:, None])[1][0]
    assert exact - 1e-9 <= ours <= theirs + 1e-9
    # the reported scores are the prior penalties of the chosen near ends
    code = result.near.astype(int) @ (1 << np.arange(len(HUMAN.tree)))
    np.testing.assert_allclose(result.scores, unary[np.arange(frames), code], atol=1e-9)


@FEW
@given(seed=st.integers(0, 2**32 - 1))
def test_without_continuity_every_frame_is_its_own_best(seed):
    _, pixels = walking(8, noise=1.0, seed=seed)
    result = series.reconstruct_series(HUMAN, pixels, continuity=0)
    best, value = ranking.best_per_frame(HUMAN, solver.image_plane(HUMAN, pixels), result.s)
    np.testing.assert_allclose(result.scores, value, atol=1e-12)


def test_a_turning_walker_is_recovered_where_the_near_end_matters():
    truth, pixels = walking(48, s=3.0, noise=0.5, seed=1)
    result = series.reconstruct_series(HUMAN, pixels, s=3.3)
    want = true_near(HUMAN, truth)
    matters = np.abs(truth[:, HUMAN.seg_b, 2] - truth[:, HUMAN.seg_a, 2]) > 0.2 * HUMAN.lengths
    assert (result.near == want)[matters].mean() > 0.9
    np.testing.assert_allclose(solver.reproject(HUMAN, result.joints, result.s), pixels, atol=1e-6)


@SOME
@given(seed=st.integers(0, 2**32 - 1), policy=st.sampled_from(["min", "constant", "smoothed"]),
       window=st.integers(1, 15))
def test_every_scale_policy_stays_feasible_and_keeps_the_lengths(seed, policy, window):
    rng = np.random.default_rng(seed)
    pixels = walking(10, s=rng.uniform(1, 5), noise=2.0, seed=seed)[1] * rng.uniform(0.8, 1.2, (10, 1, 1))
    # swaps off: the label-swap fixer may move close joints of a noisy frame (seed 25719 puts
    # the hips of frame 9 back the other way); this test is about the scale policies
    result = series.reconstruct_series(HUMAN, pixels, s=policy, window=window, swaps="off")
    assert (result.s >= result.s_min * (1 - 1e-9)).all()
    if policy == "constant":
        assert np.ptp(result.s) == 0 and result.s[0] == pytest.approx(result.s_min.max())
    if policy == "min":
        np.testing.assert_allclose(result.s, result.s_min)
    lengths = np.linalg.norm(result.joints[:, HUMAN.seg_b] - result.joints[:, HUMAN.seg_a], axis=-1)
    np.testing.assert_allclose(lengths, np.broadcast_to(HUMAN.lengths, lengths.shape), rtol=1e-6)
    np.testing.assert_allclose(solver.reproject(HUMAN, result.joints, result.s), pixels, atol=1e-6)


def test_overrides_are_kept_and_flagged():
    _, pixels = walking(12, noise=0.5)
    free = series.reconstruct_series(HUMAN, pixels)
    k = HUMAN.tree_index("left_forearm")
    seg = HUMAN.tree[k]
    forced = seg.a if free.near[5, k] else seg.b
    result = series.reconstruct_series(HUMAN, pixels, near_overrides={5: {"left_forearm": forced}},
                                       s_overrides={3: float(free.s_min[3] * 1.5)})
    assert result.near[5, k] == (forced == seg.b)
    assert result.s[3] == pytest.approx(free.s_min[3] * 1.5)
    assert any(f.frame == 5 and f.kind == "override" and "left_forearm" in f.detail for f in result.flags)


@SOME
@given(seed=st.integers(0, 2**32 - 1), frame=st.integers(0, 7))
def test_an_s_override_at_s_min_as_a_float32_field_holds_it_is_s_min(seed, frame):
    """A frame's s_min read back from Blender's float32 property (a little below it) is that
    s_min, not a refusal; an override clearly below s_min is still refused, naming the frame."""
    _, pixels = walking(8, noise=0.5, seed=seed % 1000)
    free = series.reconstruct_series(HUMAN, pixels)
    low = float(free.s_min[frame])
    rounded = float(np.nextafter(np.float32(low), np.float32(0)))        # float32, just below
    assert rounded < low
    result = series.reconstruct_series(HUMAN, pixels, s_overrides={frame: rounded})
    assert result.s[frame] == low
    with pytest.raises(PhotoPoseError, match=f"frame {frame}: s = .* is below s_min"):
        series.reconstruct_series(HUMAN, pixels, s_overrides={frame: low * (1 - 1e-4)})


def test_hidden_joints_are_inferred_and_flagged_unreachable_frames_are_skipped():
    _, pixels = walking(6, noise=0.0)
    pixels[2, HUMAN.observed.index("left_elbow")] = np.nan
    pixels[4] = np.nan                      # nobody in frame 4
    result = series.reconstruct_series(HUMAN, pixels, np.arange(10, 16))
    assert list(result.frames) == [10, 11, 12, 13, 15]
    assert [f.frame for f in result.skipped] == [14]
    assert result.inferred[2, HUMAN.joint_index("left_elbow")]
    assert any(f.frame == 12 and f.kind == "inferred" and "left_elbow" in f.detail for f in result.flags)
    lengths = np.linalg.norm(result.joints[:, HUMAN.seg_b] - result.joints[:, HUMAN.seg_a], axis=-1)
    np.testing.assert_allclose(lengths, np.broadcast_to(HUMAN.lengths, lengths.shape), rtol=1e-6)


def test_a_flip_between_frames_is_flagged_with_the_segment():
    """Exactly the flips that show are flagged: a segment whose nearer end changes between two
    frames while it is clearly foreshortened (|dz| > MATTERS x its length) in both, read off the
    reconstructed joints -- and a figure turning through facing the camera in 30-degree steps (its
    girdles swing through the image plane) has some."""
    _, pixels = walking(4, s=3.0, noise=0.0, turn=(-45.0, 45.0))
    result = series.reconstruct_series(HUMAN, pixels, s=3.0)
    dz = result.joints[:, HUMAN.seg_b, 2] - result.joints[:, HUMAN.seg_a, 2]
    shows = np.abs(dz) > ranking.MATTERS * HUMAN.lengths
    want = set()
    for f in range(len(result.frames) - 1):
        for k, seg in enumerate(HUMAN.tree):
            if result.near[f, k] != result.near[f + 1, k] and shows[f, k] and shows[f + 1, k]:
                now = seg.b if result.near[f + 1, k] else seg.a
                want.add((int(result.frames[f + 1]), seg.name, now))
    got = {(f.frame, f.detail.split("'")[1], f.detail.rsplit("-> ", 1)[1]) for f in result.flags if f.kind == "flip"}
    assert want, "the turning figure should flip some clearly foreshortened segment"
    assert got == want


def test_confidence_drops_are_flagged():
    _, pixels = walking(10)
    confidence = np.full(pixels.shape[:2], 0.9)
    confidence[7] = 0.3
    result = series.reconstruct_series(HUMAN, pixels, confidence=confidence)
    assert [f.frame for f in result.flags if f.kind == "confidence"] == [7]


def test_the_generator_reports_progress_and_dropping_it_is_harmless():
    _, pixels = walking(20)
    gen = series.steps(HUMAN, pixels)
    stages = [next(gen) for _ in range(2)]
    # named stages, counting up to the series' 20 frames
    assert all(isinstance(stage, str) and stage for stage, _, _ in stages), stages
    assert all(0 <= done <= total == 20 for _, done, total in stages), stages
    gen.close()
    # run to the end: the last report of every stage is complete, and the result is the series'
    steps = []
    gen = series.steps(HUMAN, pixels)
    try:
        while True:
            steps.append(next(gen))
    except StopIteration as stop:
        result = stop.value
    last = {}
    for stage, done, total in steps:
        assert done >= last.get(stage, 0), (stage, steps)          # never backwards within a stage
        last[stage] = done
    assert all(last[stage] == total for stage, _, total in steps), steps
    assert np.array_equal(result.near, series.reconstruct_series(HUMAN, pixels).near)


@pytest.mark.parametrize("kwargs, match", [
    (dict(frames=np.array([0, 1, 1, 2])), "frame 1 follows frame 1"),
    (dict(s=0.01), "frame 0: s = 0.01 is below s_min"),
    (dict(s="fastest"), "scale policy must be one of min, constant, smoothed"),
    (dict(s="smoothed", window=0), "smoothing window"),
    (dict(continuity=-1.0), "continuity weight"),
    (dict(near_overrides={9: {"left_forearm": "left_hand"}}), "override for frame 9"),
    (dict(near_overrides={1: {"left_forearm": "nose"}}), "near end of segment 'left_forearm'"),
    (dict(near_overrides={1: {"tail": "left_hand"}}), "tail"),
    (dict(s_overrides={2: 1e-6}), "frame 2: s = 1e-06 is below s_min"),
])
def test_bad_input_names_the_frame_or_segment(kwargs, match):
    _, pixels = walking(4)
    with pytest.raises(PhotoPoseError, match=match):
        series.reconstruct_series(HUMAN, pixels, **kwargs)


def test_a_series_of_nobody_is_refused():
    with pytest.raises(InputError, match="no frame of the series"):
        series.reconstruct_series(HUMAN, np.full((3, len(HUMAN.observed), 2), np.nan))


def test_frames_with_an_uncertain_clear_near_end_are_flagged_and_none_else():
    truth, pixels = walking(24, s=3.0, noise=1.0, seed=2)
    result = series.reconstruct_series(HUMAN, pixels, s=3.3)
    sure = result.near_confidence
    assert sure.shape == (24, len(HUMAN.tree)) and ((sure >= 0) & (sure <= 1)).all()
    ratio = solver.depth_magnitudes(HUMAN, solver.image_plane(HUMAN, result.pixels), result.s) / HUMAN.lengths
    check = (sure < 0.8) & (ratio > 0.2)
    np.testing.assert_array_equal(result.check_first, check)
    # flagged: a clear near end the series chose against its photo's own evidence
    expect = {int(result.frames[f]) for f in np.flatnonzero((check & (sure < 0.5)).any(-1))}
    flagged = {f.frame for f in result.flags if f.kind == "uncertain"}
    assert flagged == expect and flagged
    # a near end the user sets by hand is never "uncertain": it is theirs
    f, k = next(iter(np.argwhere(check & (sure < 0.5))), (None, None))
    if f is not None:
        seg = HUMAN.tree[int(k)]
        fixed = series.reconstruct_series(HUMAN, pixels, s=3.3,
                                          near_overrides={int(result.frames[f]): {seg.name: seg.a}})
        texts = [str(x) for x in fixed.flags if x.kind == "uncertain" and x.frame == int(result.frames[f])]
        assert not any(seg.name + " (" in t for t in texts)
