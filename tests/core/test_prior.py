"""core.rank.prior: the anatomical penalty accepts plausible figures of the presets and rejects
reversed joints."""

from __future__ import annotations

import numpy as np
import pytest

from helpers import HAND_HUMAN, HUMAN, make_truth, segment_lengths, standing_human
from core import Model, load_model
from core.rank import prior, ranking


def test_knee_bent_forward_scores_worse_than_bent_backward():
    m = HAND_HUMAN
    backward = standing_human()
    forward = standing_human(left_knee_forward=True)
    # same everything but the left shin
    same = [j for j in range(len(m.joints)) if m.joints[j] != "left_foot"]
    np.testing.assert_allclose(forward[same], backward[same])
    np.testing.assert_allclose(segment_lengths(m, forward), m.lengths)
    p_back, p_fwd = prior.penalty(m, np.stack([backward, forward]))
    assert p_fwd > p_back + 0.1
    # and through rank(): the combination reproducing the forward knee scores higher
    for joints, expected in ((backward, p_back), (forward, p_fwd)):
        truth = make_truth(m, joints, 5.0)
        ranked = ranking.rank(m, truth.plane, 5.0)
        row = np.flatnonzero((ranked.near == truth.near).all(-1))[0]
        assert ranked.scores[row] == pytest.approx(expected, abs=1e-9)


# ------------------------------------------------------------------ prior directions
def _pose(model: Model, points: dict) -> np.ndarray:
    pose = np.zeros((len(model.joints), 3))
    for name, p in points.items():
        pose[model.joint_index(name)] = p
    for m, (a, b) in model.midpoints.items():
        pose[model.joint_index(m)] = 0.5 * (pose[model.joint_index(a)] + pose[model.joint_index(b)])
    return pose


def _penalty():
    prior = pytest.importorskip("core.rank.prior")
    if not hasattr(prior, "penalty"):
        pytest.skip("core.prior has no penalty()")
    return prior.penalty


def _anatomy_only(model):
    """The model without its camera 'view' term (these figures are in a z-up world frame)."""
    data = model.to_dict()
    data["prior"].pop("view", None)
    return Model.from_dict(data)


def test_prior_accepts_a_standing_human_and_rejects_reversed_knees():
    penalty = _penalty()
    model = _anatomy_only(load_model("coco17"))

    def figure(knee_back: bool) -> np.ndarray:
        # faces +y, up +z, figure's left = -x
        pts = {"nose": (0, 6, 92)}
        for side, x in (("left", -1), ("right", 1)):
            pts.update({f"{side}_shoulder": (12.95 * x, 0, 81.8), f"{side}_elbow": (14 * x, 0, 63.2),
                        f"{side}_wrist": (14 * x, 5, 48.7), f"{side}_hip": (9.55 * x, 0, 53),
                        f"{side}_knee": (9.55 * x, 2, 28.5), f"{side}_ankle": (9.55 * x, -2 if knee_back else 6, 4),
                        f"{side}_eye": (1.9 * x, 3, 93.6), f"{side}_ear": (4.5 * x, 0, 93.6)})
        return _pose(model, pts)

    assert penalty(model, figure(knee_back=True)) == pytest.approx(0.0)
    assert penalty(model, figure(knee_back=False)) > 0


def test_prior_accepts_a_standing_dog_and_rejects_reversed_joints():
    penalty = _penalty()
    model = load_model("quadruped")
    # faces +y (cranial), world up +z, the animal's left = -x
    pts = {"withers": (0, 0, 60), "tail_base": (0, -62, 55), "poll": (0, 15, 75), "nose": (0, 35, 72)}
    for side, x in (("left", -1), ("right", 1)):
        pts.update({f"{side}_shoulder": (8 * x, 8, 45), f"{side}_elbow": (8 * x, -5, 27),
                    f"{side}_carpus": (8 * x, -5, 4), f"{side}_front_paw": (8 * x, -3, 0),
                    f"{side}_hip": (7 * x, -58, 48), f"{side}_stifle": (7 * x, -50, 28),
                    f"{side}_hock": (7 * x, -62, 12), f"{side}_hind_paw": (7 * x, -61, 0)})
    assert penalty(model, _pose(model, pts)) == pytest.approx(0.0)
    for joint, wrong in (("left_carpus", (-8, -22, 15)),    # elbow bent caudally
                         ("left_hock", (-7, -42, 12))):     # stifle bent cranially
        bad = dict(pts, **{joint: wrong})
        assert penalty(model, _pose(model, bad)) > 0, joint


def test_prior_accepts_a_right_hand_curling_toward_the_palm():
    penalty = _penalty()
    model = load_model("hand21")
    # right hand raised palm forward (+y), fingers up (+z): the thumb is on the figure's left (-x)
    pts = {"wrist": (0, 0, 0), "thumb_cmc": (-2, 0, 2), "thumb_mcp": (-5, 1, 5), "thumb_ip": (-7, 1, 8),
           "thumb_tip": (-8, 1, 10)}
    for finger, x in (("index_finger", -3), ("middle_finger", -1), ("ring_finger", 1), ("pinky", 3)):
        pts.update({f"{finger}_mcp": (x, 0, 9), f"{finger}_pip": (x, 1.5, 13), f"{finger}_dip": (x, 3, 15),
                    f"{finger}_tip": (x, 4.5, 16)})
    assert penalty(model, _pose(model, pts)) == pytest.approx(0.0)
    bent_back = dict(pts, index_finger_pip=(-3, -3.5, 12), index_finger_dip=(-3, -5, 13),
                     index_finger_tip=(-3, -6, 14))
    assert penalty(model, _pose(model, bent_back)) > 0
