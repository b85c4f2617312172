"""core.rigging.proportions: a subject's segment lengths, up to scale, from a whole photo series."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from helpers import FEW, HUMAN, SOME, chain_model, project, random_pose, seeds
from core.errors import InputError
from core.rigging.proportions import estimate


def series(model, seed, frames=2000, s=4.0, aspect=1.0):
    """Pixels ``(frames, n_observed, 2)`` of random poses of ``model`` (every orientation is seen)."""
    rng = np.random.default_rng(seed)
    joints = np.stack([random_pose(model, rng, offset=3.0) for _ in range(frames)])
    return project(model, joints, s, aspect) + rng.uniform(-500, 500, 2)


def _subject(seed):
    """The human with other proportions: the subject of the series."""
    rng = np.random.default_rng(seed)
    return HUMAN.with_lengths({seg.name: seg.length * rng.uniform(0.7, 1.4) for seg in HUMAN.tree})


@pytest.mark.slow
@FEW
@given(seed=seeds, s=st.floats(0.5, 20.0))
def test_the_true_proportions_are_recovered_up_to_scale(seed, s):
    subject = _subject(seed)
    got = estimate(HUMAN, series(subject, seed, s=s), percentile=100.0)
    assert set(got) == {seg.name for seg in HUMAN.tree}
    ratio = np.array([got[seg.name] / subject.segment(seg.name).length for seg in HUMAN.tree])
    np.testing.assert_allclose(ratio, ratio.mean(), rtol=3e-3)
    # scaled to the model's own total length
    assert sum(got.values()) == pytest.approx(sum(seg.length for seg in HUMAN.tree), rel=1e-12)


@SOME
@given(seed=seeds, factor=st.floats(0.01, 100.0), aspect=st.floats(0.5, 2.0))
def test_the_estimate_ignores_the_scale_the_position_and_the_pixel_aspect(seed, factor, aspect):
    pixels = series(HUMAN, seed, frames=50)
    base = estimate(HUMAN, pixels)
    moved = estimate(HUMAN, factor * pixels + np.array([7.0, -3.0]))
    squeezed = estimate(HUMAN, series(HUMAN, seed, frames=50, aspect=aspect), aspect=aspect)
    for name, length in base.items():
        assert moved[name] == pytest.approx(length, rel=1e-9)
        assert squeezed[name] == pytest.approx(length, rel=1e-9)


def test_a_percentile_keeps_a_few_wild_frames_out():
    subject = _subject(1)
    pixels = series(subject, 1)
    wild = pixels.copy()
    wild[:10, HUMAN.observed.index("left_hand")] += 900.0      # 0.5 % mismatched detections
    clean = estimate(HUMAN, pixels, percentile=95.0)
    robust = estimate(HUMAN, wild, percentile=95.0)
    assert robust["left_forearm"] == pytest.approx(clean["left_forearm"], rel=0.02)
    assert estimate(HUMAN, wild, percentile=100.0)["left_forearm"] > 1.5 * clean["left_forearm"]


def test_a_segment_never_seen_is_left_out_and_one_seen_sometimes_is_estimated():
    pixels = series(HUMAN, 2, frames=200)
    pixels[:, HUMAN.observed.index("left_hand")] = np.nan          # never seen
    pixels[::2, HUMAN.observed.index("right_hand")] = np.nan       # seen in half the frames
    got = estimate(HUMAN, pixels)
    assert "left_forearm" not in got and "right_forearm" in got
    assert sum(got.values()) == pytest.approx(sum(HUMAN.segment(k).length for k in got), rel=1e-12)


def test_a_chain_without_midpoints():
    model = chain_model([1.0, 2.0, 3.0])
    subject = chain_model([2.0, 2.0, 2.0])
    got = estimate(model, series(subject, 5), percentile=100.0)
    np.testing.assert_allclose([got["s1"], got["s2"], got["s3"]], [2.0, 2.0, 2.0], rtol=3e-3)


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize("shape", [(5, 12), (5, 11, 2), (5, 12, 3), (12, 2)])
def test_keypoints_of_the_wrong_shape_are_an_input_error_naming_the_shape(shape):
    with pytest.raises(InputError, match=r"\(frames, 12, 2\)") as info:
        estimate(HUMAN, np.ones(shape))
    assert str(shape) in str(info.value)


def test_a_series_where_nothing_is_seen_is_an_input_error():
    with pytest.raises(InputError, match="no segment is seen"):
        estimate(HUMAN, np.full((4, len(HUMAN.observed), 2), np.nan))
    with pytest.raises(InputError, match="no segment is seen"):          # every joint on one pixel
        estimate(HUMAN, np.full((4, len(HUMAN.observed), 2), 3.0))
