"""core.rank.ranking: every near-end combination is ranked by the prior; plausible poses come first."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from helpers import (FEW, HAND_HUMAN, HUMAN, SOME, Truth, chain_model, good_pixels, make_truth, random_pose, root_to_zero,
                     standing_human, truths)
from core.errors import InputError
from core.rank import prior, ranking
from core.solve import family, solver


# ======================================================================= 9. ranking
@FEW
@given(truth=truths(model=HAND_HUMAN), factor=st.floats(1.0, 2.0))
def test_rank_returns_every_combination_sorted_by_score(truth: Truth, factor):
    m = truth.model
    s = truth.s_min * factor
    ranked = ranking.rank(m, truth.plane, s)
    assert ranked.near.shape == (2048, 11)
    assert ranked.scores.shape == (2048,)
    assert (np.diff(ranked.scores) >= 0).all()
    assert (ranked.scores >= 0).all()
    assert len(np.unique(ranked.near, axis=0)) == 2048
    # the scores are the prior's penalty of the poses with those near ends
    pick = [0, 1, 777, 2047]
    poses = solver.solve(m, np.repeat(truth.plane[None], 4, 0), np.full(4, s), ranked.near[pick])
    np.testing.assert_allclose(prior.penalty(m, poses), ranked.scores[pick], rtol=1e-9, atol=1e-12)
    top = ranking.rank(m, truth.plane, s, top=5)
    np.testing.assert_array_equal(top.near, ranked.near[:5])


def top_pose(model, truth, s):
    ranked = ranking.rank(model, truth.plane, s)
    return ranked, solver.solve(model, truth.plane[None], np.array([s]), ranked.near[:1])[0]


@SOME
@given(forearm=st.floats(10, 30), thigh=st.floats(3, 15), above=st.floats(5, 15),
       shin=st.floats(-25, -5), upper_arm=st.floats(-15, 5), arm_side=st.floats(5, 20),
       leg_side=st.floats(0, 8), s=st.floats(2.0, 10.0))
def test_plausible_standing_pose_is_the_top_choice(forearm, thigh, above, shin, upper_arm,
                                                   arm_side, leg_side, s):
    """Facing the camera, seen from above (the usual photo): the top-ranked near ends
    of the hand-made prior rebuild the true pose.  (Poses are compared, not near-end
    rows: the girdles are parallel to the image, so their near ends do not matter.)"""
    m = HAND_HUMAN
    joints = standing_human(yaw=0.0, pitch=max(forearm, thigh) + above, thigh=thigh, shin=shin,
                            forearm=forearm, upper_arm=upper_arm, arm_side=arm_side,
                            leg_side=leg_side)
    truth = make_truth(m, joints, s)
    ranked, best = top_pose(m, truth, s)
    np.testing.assert_allclose(best, root_to_zero(m, joints), rtol=0, atol=1e-6 * 70)
    truth_score = prior.penalty(m, joints[None])[0]
    assert ranked.scores[0] == pytest.approx(truth_score, abs=1e-12)
    # the mirror image (every near end reversed: the Necker reversal) is implausible
    mirror = np.flatnonzero((ranked.near == ~truth.near).all(-1))[0]
    assert ranked.scores[mirror] > ranked.scores[0] + 1e-3


def test_turned_standing_pose_is_the_top_choice():
    # seen from above, a level segment's lower image end is its nearer end: the view term
    # must leave the girdles alone (it once reversed both here)
    m = HAND_HUMAN
    joints = standing_human(yaw=25.0, pitch=30.0)
    truth = make_truth(m, joints, 5.0)
    assert (np.abs(truth.dz) > 1.0).all()                     # every near end is clear-cut
    ranked, best = top_pose(m, truth, 5.0)
    np.testing.assert_array_equal(ranked.near[0], truth.near)
    np.testing.assert_allclose(best, root_to_zero(m, joints), atol=1e-6 * 70)


def test_best_per_frame_matches_rank_top_score():
    rng = np.random.default_rng(8)
    frames = [make_truth(HUMAN, random_pose(HUMAN, rng), 4.0) for _ in range(3)]
    plane = np.stack([t.plane for t in frames])
    s = np.array([t.s_min * 1.2 for t in frames])
    best, scores = ranking.best_per_frame(HUMAN, plane, s)
    for f in range(3):
        ranked = ranking.rank(HUMAN, plane[f], s[f])
        assert scores[f] == pytest.approx(ranked.scores[0], abs=1e-12)
    best_c, scores_c = ranking.best_per_frame(HUMAN, plane, s, continuity=True)
    assert scores_c[0] == pytest.approx(scores[0], abs=1e-12)


def test_too_many_segments_to_enumerate():
    with pytest.raises(InputError, match="17 segments"):
        ranking.combinations(17)
    m = chain_model([1.0] * 17)
    pixels = np.column_stack([np.arange(18.0), np.zeros(18)])
    plane = solver.image_plane(m, pixels[None])[0]
    with pytest.raises(InputError, match="17 segments"):
        family.family(m, plane)             # the family is every one of the 2^17 rows
    with pytest.raises(InputError, match="top"):
        ranking.rank(HUMAN, good_pixels()[1].plane, 5.0, top=0)


@FEW
@given(name=st.sampled_from(["taylor_human", "body25", "coco17", "mediapipe_pose", "hand21", "quadruped"]),
       seed=st.integers(0, 2**32 - 1), frames=st.integers(1, 7))
def test_top_choices_are_every_frames_first_ranked_choice(name, seed, frames):
    from core import load_model
    m = load_model(name)
    rng = np.random.default_rng(seed)
    plane = np.stack([solver.image_plane(m, make_truth(m, random_pose(m, rng), 1.0).pixels[None])[0]
                      for _ in range(frames)])
    s = solver.s_min(m, plane)[0] * rng.uniform(1.0, 1.6, frames)
    near, score = ranking.top_choices(m, plane, s)
    assert near.shape == (frames, len(m.tree)) and near.dtype == bool and score.shape == (frames,)
    for f in range(frames):
        one = ranking.rank(m, plane[f], s[f], top=1)
        np.testing.assert_array_equal(near[f], one.near[0])
        assert score[f] == pytest.approx(one.scores[0], rel=1e-9, abs=1e-9)
    # the frame-by-frame best of best_per_frame is the same
    best, value = ranking.best_per_frame(m, plane, s)
    np.testing.assert_array_equal(best, near)
    np.testing.assert_array_equal(value, score)
