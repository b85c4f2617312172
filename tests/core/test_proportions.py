"""core.rigging.proportions: a subject's segment lengths, up to scale, from a whole photo series."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from helpers import FEW, HUMAN, SOME, chain_model, project, random_pose, seeds
from core.errors import InputError
from core.model import load_model
from core.rigging import proportions
from core.rigging.proportions import estimate, estimate_series


def poses(model, seed, frames):
    rng = np.random.default_rng(seed)
    return np.stack([random_pose(model, rng, offset=3.0) for _ in range(frames)])


def series(model, seed, frames=800, s=4.0, aspect=1.0):
    """Pixels ``(frames, n_observed, 2)`` of random poses of ``model`` (every orientation is seen)."""
    rng = np.random.default_rng(seed + 1)
    return project(model, poses(model, seed, frames), s, aspect) + rng.uniform(-500, 500, 2)


def _subject(seed, spread=(0.88, 1.12)):
    """The human with other proportions (left and right alike): the subject of the series."""
    rng = np.random.default_rng(seed)
    factors = {}
    for seg in HUMAN.tree:
        key = seg.name.replace("left_", "").replace("right_", "")
        factors.setdefault(key, rng.uniform(*spread))
    return HUMAN.with_lengths({seg.name: seg.length * factors[seg.name.replace("left_", "").replace("right_", "")]
                               for seg in HUMAN.tree})


def _relative(lengths, model):
    names = sorted(lengths)
    got = np.array([lengths[n] for n in names])
    true = np.array([model.segment(n).length for n in names])
    return got / got.sum() / (true / true.sum())


@pytest.mark.slow
@FEW
@given(seed=seeds, s=st.floats(0.5, 20.0))
def test_the_true_proportions_are_recovered_up_to_scale(seed, s):
    subject = _subject(seed)
    found = estimate_series(HUMAN, series(subject, seed, s=s))
    assert set(found.lengths) == {seg.name for seg in HUMAN.tree} and not found.weak
    # random orientations, no noise: each frame's scale is its own s_min, so frames where no segment
    # lies in the image plane read the longer segments long (the short ones short).  Over 120 seeds
    # the worst segment was 9.5 % off and the worst mean 3.3 %; the bounds keep a margin: within 15 %
    # per segment, 5 % on average (the subject differs from the preset by up to 25 %)
    error = np.abs(_relative(found.lengths, subject) - 1)
    assert error.max() < 0.15 and error.mean() < 0.05
    # scaled to the preset's own total over the estimated segments
    assert sum(found.lengths.values()) == pytest.approx(sum(seg.length for seg in HUMAN.tree), rel=1e-12)


def test_a_subject_walking_toward_the_camera_is_measured_at_each_frame_s_own_scale():
    subject = _subject(3)
    joints = poses(subject, 3, 1500)
    s = np.geomspace(2.0, 6.0, len(joints))             # three times nearer at the end: s grows
    pixels = project(subject, joints, s)
    found = estimate_series(HUMAN, pixels)
    np.testing.assert_allclose(_relative(found.lengths, subject), 1.0, atol=0.04)


@SOME
@given(seed=seeds, factor=st.floats(0.01, 100.0), aspect=st.floats(0.5, 2.0))
def test_the_estimate_ignores_the_scale_the_position_and_the_pixel_aspect(seed, factor, aspect):
    pixels = series(HUMAN, seed, frames=60)
    base = estimate(HUMAN, pixels)
    moved = estimate(HUMAN, factor * pixels + np.array([7.0, -3.0]))
    squeezed = estimate(HUMAN, series(HUMAN, seed, frames=60, aspect=aspect), aspect=aspect)
    for name, length in base.items():
        assert moved[name] == pytest.approx(length, rel=1e-9)
        assert squeezed[name] == pytest.approx(length, rel=1e-9)


def test_left_and_right_come_out_alike():
    subject = _subject(4)
    pixels = series(subject, 4, frames=300)
    pixels[::3, HUMAN.observed.index("left_hand")] = np.nan        # one side seen less often
    got = estimate(HUMAN, pixels)
    assert got["left_forearm"] == pytest.approx(got["right_forearm"], rel=1e-12)
    assert got["left_thigh"] == pytest.approx(got["right_thigh"], rel=1e-12)


def test_a_percentile_keeps_a_few_wild_frames_out():
    subject = _subject(1)
    pixels = series(subject, 1)
    wild = pixels.copy()
    wild[:6, HUMAN.observed.index("left_hand")] += 900.0      # 0.5 % mismatched detections
    clean, robust = estimate(HUMAN, pixels), estimate(HUMAN, wild)
    assert robust["left_forearm"] == pytest.approx(clean["left_forearm"], rel=0.02)


def test_weak_segments_keep_the_preset_and_say_why():
    pixels = series(HUMAN, 2, frames=200)
    pixels[:, HUMAN.observed.index("left_hand")] = np.nan          # never seen
    pixels[5:, HUMAN.observed.index("right_hand")] = np.nan        # seen in 5 frames
    found = estimate_series(HUMAN, pixels)
    assert "left_forearm" not in found.lengths and "right_forearm" not in found.lengths
    assert found.weak["left_forearm"] == "seen in 0 frame(s), fewer than 20"
    assert found.weak["right_forearm"] == "seen in 5 frame(s), fewer than 20"
    assert found.model(HUMAN).segment("left_forearm").length == HUMAN.segment("left_forearm").length
    assert sum(found.lengths.values()) == pytest.approx(sum(HUMAN.segment(k).length for k in found.lengths),
                                                        rel=1e-12)


def test_an_implausible_estimate_keeps_the_preset():
    subject = HUMAN.with_lengths({"pelvic_girdle": HUMAN.segment("pelvic_girdle").length * 0.4})
    found = estimate_series(HUMAN, series(subject, 6, frames=600))
    assert "pelvic_girdle" not in found.lengths
    assert found.weak["pelvic_girdle"].startswith("estimated 0.4") and "outside 0.75-1.33" in found.weak["pelvic_girdle"]


def test_segments_that_do_not_set_the_scale_keep_the_preset():
    body25 = load_model("body25")
    rng = np.random.default_rng(7)
    joints = np.stack([random_pose(body25, rng) for _ in range(300)])
    found = estimate_series(body25, project(body25, joints, 3.0))
    estimated = set(found.lengths)
    assert estimated and all(body25.segment(name).scale for name in estimated)
    assert not any(name.startswith("head_") or name.endswith("_toes") for name in estimated)


def test_a_chain_without_midpoints():
    model = chain_model([1.0, 2.0, 3.0, 2.0, 1.0, 2.0, 3.0, 2.0])
    subject = chain_model([1.2, 2.0, 2.6, 2.1, 1.1, 1.8, 3.0, 2.2])
    found = estimate_series(model, series(subject, 5))
    assert not found.weak
    np.testing.assert_allclose(_relative(found.lengths, subject), 1.0, atol=0.10)


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize("shape", [(5, 12), (5, 11, 2), (5, 12, 3), (12, 2)])
def test_keypoints_of_the_wrong_shape_are_an_input_error_naming_the_shape(shape):
    with pytest.raises(InputError, match=r"\(frames, 12, 2\)") as info:
        estimate(HUMAN, np.ones(shape))
    assert str(shape) in str(info.value)


def test_a_series_where_nothing_is_seen_is_an_input_error():
    with pytest.raises(InputError, match="no segment is seen in 20 frames"):
        estimate(HUMAN, np.full((40, len(HUMAN.observed), 2), np.nan))
    with pytest.raises(InputError, match="no segment is seen in 20 frames"):          # every joint on one pixel
        estimate(HUMAN, np.full((40, len(HUMAN.observed), 2), 3.0))
    with pytest.raises(InputError, match="no segment is seen in 20 frames"):          # too short a series
        estimate(HUMAN, series(HUMAN, 1, frames=10))
