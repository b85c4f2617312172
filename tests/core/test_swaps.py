"""core.series.swaps: left/right labels a detector exchanged are found by 2D continuity and put back."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from helpers import FEW, HUMAN, make_truth, standing_human
from core import load_model
from core.errors import InputError
from core.series import sequence, swaps


def walk(frames: int = 60, yaw: float = 70.0) -> np.ndarray:
    """Pixels ``(F, 12, 2)`` of a figure walking on the spot, seen from the side-ish."""
    out = []
    for t in range(frames):
        phase = 2 * np.pi * t / 30
        joints = standing_human(yaw=yaw, pitch=15.0, thigh=25 * np.sin(phase),
                                shin=-10 - 15 * max(0.0, np.sin(phase + 1)), upper_arm=-20 * np.sin(phase),
                                forearm=30, arm_side=10, leg_side=3)
        out.append(make_truth(HUMAN, joints, 5.0).pixels)
    return np.array(out)


def exchange(pixels: np.ndarray, frames: slice, names: tuple[str, ...]) -> np.ndarray:
    out = pixels.copy()
    for name in names:
        left, right = HUMAN.observed.index("left_" + name), HUMAN.observed.index("right_" + name)
        out[frames, left], out[frames, right] = pixels[frames, right], pixels[frames, left]
    return out


def test_pairs_are_every_left_right_twin_of_the_layout():
    assert {name for _, _, name in swaps.pairs_of(HUMAN)} == {"shoulder", "elbow", "hand", "hip", "knee", "foot"}
    body25 = load_model("body25")
    assert {"eye", "ear", "big_toe", "heel", "wrist"} <= {name for _, _, name in swaps.pairs_of(body25)}
    assert swaps.pairs_of(load_model("chain")) == []


@FEW
@given(start=st.integers(1, 40), length=st.integers(1, 15),
       names=st.sampled_from([("knee", "foot"), ("foot",), ("hip", "knee", "foot"), ("elbow", "hand"),
                              ("shoulder", "elbow", "hand", "hip", "knee", "foot")]))
def test_an_injected_swap_is_found_on_every_frame_and_put_back(start, length, names):
    clean = walk()
    stop = min(start + length, len(clean))
    bad = exchange(clean, slice(start, stop), names)
    order, found = swaps.fix_swaps(HUMAN, bad)
    np.testing.assert_array_equal(np.take_along_axis(bad, order[..., None], 1), clean)
    assert [s.f for s in found] == list(range(start, stop))
    assert all(set(s.pairs) == set(names) for s in found)


def test_a_clean_series_has_no_swaps():
    order, found = swaps.fix_swaps(HUMAN, walk())
    assert found == [] and (order == np.arange(12)).all()


def test_missing_points_neither_break_nor_fake_a_swap():
    clean = walk()
    clean[10:13, HUMAN.observed.index("left_knee")] = np.nan
    bad = exchange(clean, slice(20, 25), ("knee", "foot"))
    order, found = swaps.fix_swaps(HUMAN, bad)
    assert [s.f for s in found] == list(range(20, 25))
    fixed = np.take_along_axis(bad, order[..., None], 1)
    np.testing.assert_array_equal(np.isnan(fixed), np.isnan(clean))
    np.testing.assert_array_equal(np.nan_to_num(fixed), np.nan_to_num(clean))


def test_the_series_puts_swaps_back_flags_them_and_can_leave_them():
    clean = walk()
    bad = exchange(clean, slice(20, 30), ("knee", "foot"))
    fixed = sequence.reconstruct_series(HUMAN, bad)
    reference = sequence.reconstruct_series(HUMAN, clean)
    np.testing.assert_allclose(fixed.joints, reference.joints)
    flagged = sorted(f.frame for f in fixed.flags if f.kind == "swap")
    assert flagged == list(range(20, 30))
    assert "knee, foot" in next(str(f) for f in fixed.flags if f.kind == "swap")
    only = sequence.reconstruct_series(HUMAN, bad, swaps="flag")
    assert sorted(f.frame for f in only.flags if f.kind == "swap") == flagged
    assert not np.allclose(only.joints, reference.joints)
    off = sequence.reconstruct_series(HUMAN, bad, swaps="off")
    assert not [f for f in off.flags if f.kind == "swap"]
    with pytest.raises(InputError, match="swaps must be one of"):
        sequence.reconstruct_series(HUMAN, bad, swaps="maybe")


def test_legs_crossing_fast_in_a_side_view_are_not_a_swap():
    # the walk sample: side-on, the legs pass each other within a few frames (a nearest-position
    # rule took those crossings for swaps)
    from helpers import ROOT
    from core import keypoints

    series = keypoints.load(str(ROOT / "samples" / "walk"), model="taylor_human")
    order, found = swaps.fix_swaps(series.model, series.points)
    assert found == []
    fast = walk(frames=40, yaw=90.0)[::3]     # every third frame: big steps between frames
    assert swaps.fix_swaps(HUMAN, fast)[1] == []
    bad = exchange(fast, slice(5, 8), ("knee", "foot"))
    assert [s.f for s in swaps.fix_swaps(HUMAN, bad)[1]] == [5, 6, 7]


def _reference(model, pixels):
    """The rule of core.series.swaps written plainly, frame after frame (an independent reference)."""
    pairs = swaps.pairs_of(model)
    out = pixels.copy()
    flipped = []
    last = out[0].copy()
    velocity = np.zeros_like(last)
    for f in range(1, len(out)):
        seen = ~np.isnan(out[f, :, 0])
        span = np.ptp(out[f, seen], axis=0).max() if seen.sum() > 1 else 0.0
        span = span if span > 0 else 1.0
        found = []
        for k, (l, r, _) in enumerate(pairs):
            a, b = out[f, l].copy(), out[f, r].copy()
            ga, gb = last[l] + velocity[l], last[r] + velocity[r]
            keep = np.linalg.norm(a - ga) + np.linalg.norm(b - gb)
            cross = np.linalg.norm(a - gb) + np.linalg.norm(b - ga)
            if np.isfinite(keep) and np.isfinite(cross) and np.linalg.norm(a - b) > swaps.MIN_APART * span \
                    and cross < swaps.MARGIN * keep:
                out[f, l], out[f, r] = b, a
                found.append(k)
        if found:
            flipped.append((f, tuple(found)))
        for j in range(out.shape[1]):
            if not np.isnan(out[f, j, 0]):
                moved = out[f, j] - last[j]
                velocity[j] = moved if np.isfinite(moved).all() else 0.0
                last[j] = out[f, j]
            else:
                velocity[j] = 0.0
    return out, flipped


@FEW
@given(seed=st.integers(0, 2 ** 31), swaps_at=st.lists(st.integers(1, 39), max_size=4),
       holes=st.lists(st.tuples(st.integers(0, 39), st.integers(0, 11)), max_size=6))
def test_the_fast_pass_decides_exactly_as_the_plain_rule(seed, swaps_at, holes):
    rng = np.random.default_rng(seed)
    pixels = walk(40) + rng.normal(0, 2.0, (40, 12, 2))
    for f in swaps_at:
        names = [("knee", "foot"), ("elbow", "hand"), ("shoulder", "elbow", "hand", "hip", "knee", "foot")][f % 3]
        pixels = exchange(pixels, slice(f, min(40, f + 1 + f % 5)), names)
    for f, j in holes:
        pixels[f, j] = np.nan
    order, found = swaps.fix_swaps(HUMAN, pixels)
    expected, flipped = _reference(HUMAN, pixels)
    fixed = np.take_along_axis(pixels, order[..., None], 1)
    np.testing.assert_array_equal(np.isnan(fixed), np.isnan(expected))
    np.testing.assert_allclose(np.nan_to_num(fixed), np.nan_to_num(expected))
    assert [s.f for s in found] == [f for f, _ in flipped]
