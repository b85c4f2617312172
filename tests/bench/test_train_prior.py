"""bench.train_prior: the fit of the learned near-end prior, on a tiny synthetic corpus (no ../shared)."""

from __future__ import annotations

import numpy as np

from bench import train_prior
from helpers import HUMAN, standing_human
from core.rank import learned


def _synthetic_corpus(count: int, rng: np.random.Generator) -> np.ndarray:
    """Canonical bodies ``(N, 14, 3)``, metres, Y up: plausible standing figures turned at random."""
    order = [HUMAN.joints.index(j) for j in learned.CANONICAL_JOINTS]
    out = []
    for _ in range(count):
        joints = standing_human(yaw=rng.uniform(-180, 180), pitch=0.0, thigh=rng.uniform(-10, 60),
                                shin=rng.uniform(-60, -5), upper_arm=rng.uniform(-40, 80),
                                forearm=rng.uniform(0, 100), arm_side=rng.uniform(5, 40),
                                leg_side=rng.uniform(0, 15))
        out.append(joints[order] * (1.75 / 70.0))
    return np.array(out)


def test_training_learns_near_ends_of_unseen_poses_on_a_tiny_corpus():
    rng = np.random.default_rng(0)
    train, test = _synthetic_corpus(300, rng), _synthetic_corpus(100, rng)
    net = train_prior.train(train, seed=1, epochs=80, hidden=(32, 32))
    views = train_prior.band_views(test, np.random.default_rng(2), (-10.0, 20.0))
    near, fore = views.labels()
    p = learned.probabilities(net, views.plane)
    clear = fore > 0.2
    accuracy = ((p > 0.5) == near)[clear].mean()
    assert accuracy > 0.8          # chance is 0.5
    # reproducible: the same seed gives the same weights
    again = train_prior.train(train, seed=1, epochs=80, hidden=(32, 32))
    np.testing.assert_array_equal(again.weights[0], net.weights[0])


def test_views_are_true_perspective_projections_with_labels_from_depth():
    bodies = _synthetic_corpus(5, np.random.default_rng(4))
    v = train_prior.views(bodies, np.random.default_rng(5), noise_px=0.0, mirror=0.0, jitter_m=0.0)
    near, fore = v.labels()
    d = v.truth[:, learned.SEG_B] - v.truth[:, learned.SEG_A]
    np.testing.assert_array_equal(near, d[..., 2] > 0)
    np.testing.assert_allclose(fore, np.abs(d[..., 2]) / np.linalg.norm(d, axis=-1))
    # lengths survive the camera (a rigid motion)
    true = np.linalg.norm(bodies[:, learned.SEG_B] - bodies[:, learned.SEG_A], axis=-1)
    np.testing.assert_allclose(np.linalg.norm(d, axis=-1), true, rtol=1e-9)


def test_reproportioned_bodies_keep_directions_and_midpoints_and_scale_bones_alike_on_both_sides():
    bodies = _synthetic_corpus(20, np.random.default_rng(6))
    out = train_prior.reproportion(bodies, np.random.default_rng(7), 0.1)
    j = learned.CANONICAL_JOINTS.index
    ratios = {}
    for parent, child, kind in train_prior._BONES:
        before = bodies[:, j(child)] - bodies[:, j(parent)]
        after = out[:, j(child)] - out[:, j(parent)]
        unit = lambda v: v / np.linalg.norm(v, axis=-1, keepdims=True)  # noqa: E731
        np.testing.assert_allclose(unit(after), unit(before), atol=1e-9)
        ratio = np.linalg.norm(after, axis=-1) / np.linalg.norm(before, axis=-1)
        if kind in ratios:
            np.testing.assert_allclose(ratio, ratios[kind])       # left and right alike
        ratios[kind] = ratio
    assert np.std(np.log(np.concatenate(list(ratios.values())))) > 0.03   # proportions did change
    for mid, (a, b) in learned.MIDPOINTS.items():
        np.testing.assert_allclose(out[:, j(mid)], 0.5 * (out[:, j(a)] + out[:, j(b)]), atol=1e-12)
    np.testing.assert_array_equal(train_prior.reproportion(bodies, np.random.default_rng(7), 0.0), bodies)


def test_jittered_bodies_keep_every_bone_length_and_the_torso():
    bodies = _synthetic_corpus(20, np.random.default_rng(8))
    out = train_prior.jitter(bodies, np.random.default_rng(9), 10.0)
    length = lambda b: np.linalg.norm(b[:, learned.SEG_B] - b[:, learned.SEG_A], axis=-1)  # noqa: E731
    np.testing.assert_allclose(length(out), length(bodies), rtol=1e-9)
    torso = [learned.CANONICAL_JOINTS.index(n) for n in ("left_shoulder", "right_shoulder", "left_hip",
                                                          "right_hip", "shoulder_center", "hip_center")]
    np.testing.assert_array_equal(out[:, torso], bodies[:, torso])
    turned = np.degrees(np.arccos(np.clip(np.sum(_unit(out[:, learned.SEG_B] - out[:, learned.SEG_A])
                                                  * _unit(bodies[:, learned.SEG_B] - bodies[:, learned.SEG_A]), -1), -1, 1)))
    assert 2 < np.median(turned[:, [0, 1, 5, 6]]) < 30          # limbs turned by about the sigma
    np.testing.assert_array_equal(train_prior.jitter(bodies, np.random.default_rng(9), 0.0), bodies)


def _unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)
