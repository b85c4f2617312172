"""core.series.smoothing: Gaussian smoothing of trajectories within runs of neighbouring frames."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from helpers import SOME, seeds
from core.errors import InputError
from core.series.smoothing import gaussian, runs

sigmas = st.floats(0.1, 6.0)
shapes = st.tuples(st.integers(2, 40), st.integers(1, 4), st.integers(1, 3))


def _signal(seed, shape):
    return np.random.default_rng(seed).normal(0.0, 10.0, shape)


# ------------------------------------------------------------------ runs
def test_runs_split_where_a_gap_exceeds_twice_the_median():
    assert runs(np.array([0, 1, 2, 10, 11])) == [slice(0, 3), slice(3, 5)]
    assert runs(np.array([0, 2, 4, 6])) == [slice(0, 4)]                 # steady step 2: one run
    assert runs(np.array([0, 1, 2, 3, 10]), max_gap=10) == [slice(0, 5)]
    assert runs(np.array([0, 1, 5, 6]), max_gap=0.5) == [slice(0, 1), slice(1, 2), slice(2, 3), slice(3, 4)]
    assert runs(np.array([7])) == [slice(0, 1)] and runs(np.array([])) == [slice(0, 0)]


# ------------------------------------------------------------------ properties
@SOME
@given(seed=seeds, shape=shapes)
def test_sigma_zero_is_the_identity_and_a_copy(seed, shape):
    points = _signal(seed, shape)
    out = gaussian(points, np.arange(shape[0]), 0)
    np.testing.assert_array_equal(out, points)
    out[...] = 0.0
    assert not (points == 0).all()          # a copy: the input is untouched


@SOME
@given(value=st.floats(-1e3, 1e3), shape=shapes, sigma=sigmas, start=st.integers(-50, 50))
def test_a_constant_signal_stays_constant(value, shape, sigma, start):
    points = np.full(shape, value)
    out = gaussian(points, start + np.arange(shape[0]), sigma)
    np.testing.assert_allclose(out, value, rtol=1e-12, atol=1e-12)


@SOME
@given(seed=seeds, shape=shapes, sigma=sigmas)
def test_the_shape_is_kept_and_every_value_stays_within_the_range_of_its_run(seed, shape, sigma):
    points = _signal(seed, shape)
    out = gaussian(points, np.arange(shape[0]), sigma)
    assert out.shape == points.shape and np.isfinite(out).all()
    # a normalised positive kernel: every output is a weighted mean of the inputs
    assert (out <= points.max(axis=0) + 1e-9).all() and (out >= points.min(axis=0) - 1e-9).all()


@SOME
@given(slope=st.floats(-5, 5), offset=st.floats(-100, 100), sigma=sigmas, extra=st.integers(1, 10))
def test_a_straight_line_is_kept_away_from_the_ends(slope, offset, sigma, extra):
    radius = max(1, int(np.ceil(3 * sigma)))
    frames = np.arange(2 * radius + extra)
    points = (offset + slope * frames)[:, None]
    out = gaussian(points, frames, sigma)
    inner = slice(radius, len(frames) - radius)     # the symmetric kernel fits: a line is its own mean
    np.testing.assert_allclose(out[inner], points[inner], rtol=0, atol=1e-9 * (1 + abs(offset) + abs(slope) * len(frames)))


@SOME
@given(seed=seeds, first=st.integers(2, 15), second=st.integers(2, 15), sigma=sigmas, gap=st.integers(3, 50))
def test_a_gap_in_the_frames_is_never_blended_across(seed, first, second, sigma, gap):
    frames = np.concatenate([np.arange(first), first - 1 + gap + np.arange(second)])
    points = _signal(seed, (first + second, 3, 2))
    out = gaussian(points, frames, sigma)
    alone = np.concatenate([gaussian(points[:first], frames[:first], sigma),
                            gaussian(points[first:], frames[first:], sigma)])
    np.testing.assert_allclose(out, alone, rtol=1e-12, atol=1e-12)
    # two constant takes stay two constants
    steps = np.concatenate([np.zeros(first), np.full(second, 10.0)])[:, None]
    np.testing.assert_allclose(gaussian(steps, frames, sigma), steps, rtol=1e-12, atol=1e-12)


def test_smoothing_reduces_noise_about_a_smooth_motion():
    rng = np.random.default_rng(4)
    frames = np.arange(200)
    truth = np.sin(frames / 20.0)[:, None]
    noisy = truth + rng.normal(0, 0.1, truth.shape)
    out = gaussian(noisy, frames, 3.0)
    assert np.sqrt(np.mean((out - truth) ** 2)) < 0.5 * np.sqrt(np.mean((noisy - truth) ** 2))


def test_a_run_of_one_frame_is_left_as_it_is():
    frames = np.array([0, 1, 2, 3, 40])
    points = np.array([0.0, 1.0, 2.0, 3.0, 99.0])[:, None]
    assert gaussian(points, frames, 2.0)[-1, 0] == 99.0


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize("sigma", [-1, -0.1, float("nan"), float("inf"), True, "2", None, [1.0]])
def test_a_bad_sigma_is_an_input_error_naming_it(sigma):
    with pytest.raises(InputError, match="smoothing strength") as info:
        gaussian(np.zeros((4, 2)), np.arange(4), sigma)
    assert repr(sigma) in str(info.value)
