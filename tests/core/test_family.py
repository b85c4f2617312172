"""core.solve.family: every pose of the one-parameter family reprojects and keeps the lengths."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from helpers import (FEW, HUMAN, Truth, assert_lengths, assert_reprojects, good_pixels, make_truth,
                     random_pose, size_of, truths)
from core.errors import InputError
from core.solve import family, solver


@FEW
@given(truth=truths(), samples=st.integers(1, 6), data=st.data())
def test_family_poses_reproject_and_keep_lengths(truth: Truth, samples, data):
    m = truth.model
    fam = family.family(m, truth.plane, samples=samples)
    count = len(m.tree)
    assert fam.near.shape == (2 ** count, count)
    assert len({tuple(row) for row in fam.near}) == 2 ** count        # every choice, once
    assert fam.poses.shape == (samples, 2 ** count, len(m.joints), 3)
    assert math.isclose(fam.s_min, truth.s_min, rel_tol=1e-9)
    assert fam.s[0] == pytest.approx(fam.s_min, rel=1e-12)
    if samples > 1:
        assert fam.s[-1] == pytest.approx(3 * fam.s_min, rel=1e-12)
        assert (np.diff(fam.s) > 0).all()
    assert_lengths(m, fam.poses)
    for i, s in enumerate(fam.s):
        pix = np.broadcast_to(truth.pixels, (2 ** count,) + truth.pixels.shape)
        assert_reprojects(m, fam.poses[i], pix, np.full(2 ** count, s), 1.0)
    # near rows are honoured: fam.poses[i, c] is solver.solve at (s[i], near[c])
    c = data.draw(st.integers(0, 2 ** count - 1))
    i = data.draw(st.integers(0, samples - 1))
    alone = solver.solve(m, truth.plane[None], fam.s[i:i + 1], fam.near[c][None])[0]
    np.testing.assert_allclose(fam.poses[i, c], alone, rtol=0, atol=1e-12 * size_of(m))


def test_human_family_has_2048_near_rows():
    rng = np.random.default_rng(7)
    truth = make_truth(HUMAN, random_pose(HUMAN, rng), 4.0)
    fam = family.family(HUMAN, truth.plane, samples=3)
    assert fam.near.shape == (2048, 11)
    assert len(np.unique(fam.near, axis=0)) == 2048
    assert_lengths(HUMAN, fam.poses)


def test_family_with_given_near_rows_and_s_max():
    rng = np.random.default_rng(3)
    truth = make_truth(HUMAN, random_pose(HUMAN, rng), 4.0)
    fam = family.family(HUMAN, truth.plane, samples=4, s_max=2 * truth.s_min, near=truth.near)
    assert fam.near.shape == (1, 11)
    assert fam.s[-1] == pytest.approx(2 * truth.s_min)
    assert_lengths(HUMAN, fam.poses)


def test_family_s_max_below_s_min():
    _, truth = good_pixels()
    with pytest.raises(InputError, match="below s_min"):
        family.family(HUMAN, truth.plane, s_max=0.5 * truth.s_min)
    with pytest.raises(InputError, match="at least one sample"):
        family.family(HUMAN, truth.plane, samples=0)
