"""Hidden joints at the default scale: s = "min" leaves room for the hidden joint to reach."""

from __future__ import annotations

import numpy as np
import pytest

import core
from core.solve import occlusion, solver
from core.errors import InferenceError
from core.solve.reconstruct import reconstruct

HUMAN = core.load_model("taylor_human")


def _stretched_arm() -> np.ndarray:
    """Shoulder and hand far apart in the image: only a large s lets the hidden elbow reach."""
    pixels = np.array([[300.0, 100], [0, 0], [300 + 280.0, 100],   # left arm: elbow hidden
                       [200, 100], [180, 180], [170, 250],
                       [280, 250], [285, 350], [290, 450],
                       [220, 250], [215, 350], [210, 450]])
    pixels[1] = np.nan
    return pixels


def test_reach_s_min_is_the_gap_over_the_two_segments():
    pixels = _stretched_arm()
    plane = solver.image_plane(HUMAN, pixels[None])
    assert occlusion.reach_s_min(HUMAN, plane)[0] == pytest.approx(280.0 / (15 + 14))
    assert solver.s_min(HUMAN, plane)[0][0] < 280.0 / 29  # the seen segments alone allow less


def test_default_scale_places_a_hidden_elbow_across_a_wide_gap():
    r = reconstruct(HUMAN, _stretched_arm())
    assert r.s[0] == pytest.approx(280.0 / 29)
    assert r.inferred[0, HUMAN.joint_index("left_elbow")]
    P = r.joints[0]
    lengths = np.linalg.norm(P[HUMAN.seg_b] - P[HUMAN.seg_a], axis=-1)
    np.testing.assert_allclose(lengths, HUMAN.lengths, rtol=1e-9)


def test_explicit_scale_too_small_for_the_gap_names_both_neighbours():
    with pytest.raises(InferenceError, match="'left_shoulder' and 'left_hand'.*raise s"):
        reconstruct(HUMAN, _stretched_arm(), s=0.9 * 280.0 / 29)
