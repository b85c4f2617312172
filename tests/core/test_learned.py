"""core.rank.learned: the shipped network file, its binding to each human preset, mirror symmetry,
exact marginals (the training code is tested in tests/bench/test_train_prior.py)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from helpers import FEW, HAND_HUMAN, HUMAN, make_truth, random_pose, standing_human
from core import Model, load_model
from core.errors import ModelError
from core.rank import learned, prior, ranking
from core.solve import solver

HUMAN_PRESETS = ("taylor_human", "body25", "coco17", "mediapipe_pose")


# ------------------------------------------------------------------ the shipped file
def test_shipped_network_has_the_documented_shape_and_finite_values():
    path = learned.DATA / "human12.npz"
    assert path.stat().st_size <= 1_000_000
    assert (learned.DATA / "human12.md").read_text().count("mocap.cs.cmu.edu") >= 1
    net = learned.load_network("human12")
    assert net.weights[0].shape[0] == learned.FEATURES
    assert net.weights[-1].shape[1] == len(learned.CANONICAL_SEGMENTS)
    assert all(np.isfinite(w).all() for w in net.weights + net.biases)
    assert net.hand_weight >= 0 and net.continuity >= 0
    assert (net.scale > 0).all()


def test_a_damaged_network_file_is_a_model_error(tmp_path):
    net = learned.load_network("human12")
    arrays = net.to_arrays()
    np.testing.assert_array_equal(learned.Network.from_arrays("x", arrays).weights[1], net.weights[1])
    for key, bad in (("w1", arrays["w1"][:3]), ("b0", np.full_like(arrays["b0"], np.nan)),
                     ("scale", -arrays["scale"]), ("hand_weight", np.array(-1.0))):
        with pytest.raises(ModelError, match="malformed"):
            learned.Network.from_arrays("x", dict(arrays, **{key: bad}))
    with pytest.raises(ModelError, match="no data file"):
        learned.load_network("no_such_network")


@pytest.mark.parametrize("name", HUMAN_PRESETS)
def test_every_human_preset_uses_the_learned_prior_on_its_limbs(name):
    model = load_model(name)
    bound = learned.binding(model)
    assert bound is not None
    scored = {model.tree[k].name for k in bound.segments}
    for limb in ("left_upper_arm", "left_forearm", "right_upper_arm", "right_forearm",
                 "left_thigh", "left_foreleg", "right_thigh", "right_foreleg", "spine"):
        assert limb in scored, (name, limb)
    assert model.prior.view == 0.0          # the old view term is gone where the network decides


@pytest.mark.parametrize("name", ["hand21", "quadruped", "chain"])
def test_models_without_a_learned_prior_keep_the_hand_made_one(name):
    model = load_model(name)
    assert learned.binding(model) is None
    assert learned.unary(model, np.zeros((1, len(model.joints), 2))) is None
    assert learned.continuity_scale(model) == 1.0


def test_body25s_half_girdles_read_the_girdle_with_the_right_sign(monkeypatch):
    # neck -> left shoulder has the sign of right -> left shoulder; neck -> right shoulder the opposite
    p = np.linspace(0.1, 0.9, len(learned.CANONICAL_SEGMENTS))
    monkeypatch.setattr(learned, "probabilities", lambda network, plane: np.tile(p, (len(plane), 1)))
    model = load_model("body25")
    girdle = [n for n, *_ in learned.CANONICAL_SEGMENTS].index("shoulder_girdle")
    pelvis = [n for n, *_ in learned.CANONICAL_SEGMENTS].index("pelvic_girdle")
    cost, _ = learned.unary(model, np.random.default_rng(0).normal(size=(1, len(model.joints), 2)))
    p_b = np.exp(-cost[0, :, 1]) / (np.exp(-cost[0, :, 0]) + np.exp(-cost[0, :, 1]))
    k = model.tree_index
    assert p_b[k("left_shoulder_girdle")] == pytest.approx(p[girdle])
    assert p_b[k("right_shoulder_girdle")] == pytest.approx(1 - p[girdle])
    assert p_b[k("left_pelvic_girdle")] == pytest.approx(p[pelvis])
    assert p_b[k("right_pelvic_girdle")] == pytest.approx(1 - p[pelvis])
    assert p_b[k("left_forearm")] == pytest.approx(p[0])
    assert p_b[k("head_nose")] == pytest.approx(0.5)      # not read by the network


@FEW
@given(seed=st.integers(0, 2 ** 31))
def test_the_prior_is_mirror_symmetric(seed):
    rng = np.random.default_rng(seed)
    plane = learned.canonical_plane(rng.normal(0, 50, (3, 12, 2)))
    net = learned.load_network("human12")
    p = learned.probabilities(net, plane)
    q = learned.probabilities(net, learned.mirror_plane(plane))[:, learned.MIRROR_SEGMENTS]
    across = np.array(["girdle" in n for n, *_ in learned.CANONICAL_SEGMENTS])
    np.testing.assert_allclose(p, np.where(across, 1 - q, q), atol=1e-6)
    assert ((p > 0) & (p < 1)).all()


# ------------------------------------------------------------------ scores and marginals
def test_learned_scores_are_the_networks_cost_plus_the_weighted_hand_made_terms():
    rng = np.random.default_rng(3)
    truth = make_truth(HUMAN, random_pose(HUMAN, rng), 4.0)
    ranked = ranking.rank(HUMAN, truth.plane, 4.0)
    cost, hand = learned.unary(HUMAN, truth.plane[None])
    poses = solver.solve(HUMAN, np.repeat(truth.plane[None], len(ranked.near), 0),
                         np.full(len(ranked.near), 4.0), ranked.near)
    expected = (cost[0, np.arange(11), ranked.near.astype(int)].sum(-1)
                + hand * prior.penalty(_no_learned(HUMAN), poses))
    np.testing.assert_allclose(ranked.scores, expected, rtol=1e-9, atol=1e-9)


def _no_learned(model: Model) -> Model:
    data = model.to_dict()
    data["prior"].pop("learned")
    return Model.from_dict(data, source="tests")


@FEW
@given(seed=st.integers(0, 2 ** 31), s_factor=st.floats(1.0, 1.5),
       which=st.sampled_from(["taylor_human", "coco17", "hand"]))
def test_marginals_equal_brute_force_over_every_combination(seed, s_factor, which):
    model = HAND_HUMAN if which == "hand" else load_model(which)
    rng = np.random.default_rng(seed)
    truth = make_truth(model, random_pose(model, rng), 4.0)
    s = truth.s_min * s_factor
    rows = ranking.combinations(len(model.tree))
    values = ranking.scores(model, truth.plane[None], np.array([s]), rows)[0]
    w = np.exp(-(values - values.min()))
    brute = (w[:, None] * rows).sum(0) / w.sum()
    np.testing.assert_allclose(ranking.marginals(model, truth.plane[None], np.array([s]))[0], brute, atol=1e-9)
    log_z = ranking.log_partition(model, truth.plane[None], np.array([s]))[0]
    assert log_z == pytest.approx(values.min() * -1 + np.log(w.sum()), abs=1e-9)


def test_confident_on_a_plain_standing_pose_and_right():
    joints = standing_human(yaw=20.0, pitch=15.0)
    truth = make_truth(HUMAN, joints, 5.0)
    ranked = ranking.rank(HUMAN, truth.plane, 5.0, top=1)
    sure = ranking.confidence(HUMAN, truth.plane[None], np.array([5.0]), ranked.near)[0]
    clear = np.abs(truth.dz) > 0.2 * HUMAN.lengths
    assert (ranked.near[0] == truth.near)[clear].all()
    assert (sure[clear] > 0.6).all()


def _with_learned(block) -> dict:
    data = load_model("taylor_human").to_dict()
    data["prior"]["learned"] = block
    return data


@pytest.mark.parametrize("block, message", [
    ("human12", "must be"),
    ({"network": "human12", "extra": 1}, "must be"),
    ({"network": "../etc/passwd"}, "plain name"),
    ({"network": "human12", "joints": {"left_wrist": "left_hand"}}, "'left_wrist' is not a canonical joint"),
    ({"network": "human12", "joints": {"left_hand": "left_thumb"}}, "names unknown joint 'left_thumb'"),
    ({"network": "human12", "joints": {"left_hand": "left_elbow"}}, "stands for two canonical joints"),
])
def test_a_bad_learned_block_is_a_model_error_naming_what_is_wrong(block, message):
    with pytest.raises(ModelError, match=message):
        Model.from_dict(_with_learned(block), source="m.json")


def test_a_model_lacking_a_canonical_joint_cannot_bind_a_learned_prior():
    data = load_model("chain").to_dict()
    data["prior"] = {"torso": {"up": [data["joints"][0], data["joints"][1]],
                               "left": [[data["joints"][0], data["joints"][2]]]},
                     "learned": {"network": "human12"}}
    with pytest.raises(ModelError, match="canonical joint 'left_shoulder' has no joint of the model"):
        Model.from_dict(data, source="m.json")


def test_an_unknown_network_is_reported_when_the_model_is_used():
    model = Model.from_dict(_with_learned({"network": "human99"}), source="m.json")
    with pytest.raises(ModelError, match="model 'taylor_human'.*human99"):
        learned.binding(model)


def test_the_learned_block_round_trips_through_json():
    for name in HUMAN_PRESETS:
        model = load_model(name)
        again = Model.from_dict(model.to_dict(), source="again")
        assert again.prior.learned == model.prior.learned
