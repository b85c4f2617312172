"""Properties of the vectorized bone solve (core.posing): directions, heads, twist, quaternions."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from conftest import FEW, SOME, HUMAN, random_pose, tree_models
from core import posing
from core.errors import InputError


def _rest_matrices(model, rest_joints, rng):
    """A rest matrix per tree segment: y along the segment, a random roll, head at joint a."""
    out = np.zeros((len(model.tree), 4, 4))
    for k in range(len(model.tree)):
        head, tail = rest_joints[model.seg_a[k]], rest_joints[model.seg_b[k]]
        frame, _ = posing._frames(tail - head, rng.normal(size=3))
        out[k, :3, :3], out[k, :3, 3], out[k, 3, 3] = frame, head, 1
    return out


def _setup(model, seed, frames=4):
    rng = np.random.default_rng(seed)
    rest_joints = random_pose(model, rng)
    chain = posing.model_chain(model, _rest_matrices(model, rest_joints, rng), rest_joints)
    targets = np.stack([random_pose(model, rng) + rng.normal(size=3) for _ in range(frames)])
    return chain, targets


@SOME
@given(seed=st.integers(0, 2**32 - 1), model=st.one_of(st.just(HUMAN), tree_models()))
def test_every_bone_points_at_its_target_and_the_root_reaches_its_head(seed, model):
    chain, targets = _setup(model, seed)
    quats, locs = posing.solve(chain, targets)
    np.testing.assert_allclose(np.linalg.norm(quats, axis=-1), 1.0, atol=1e-12)
    mats = posing.pose_matrices(chain, quats, locs)
    direction = targets[:, chain.tail] - targets[:, chain.head]
    direction /= np.linalg.norm(direction, axis=-1, keepdims=True)
    np.testing.assert_allclose(mats[..., :3, 1], direction, atol=1e-9)
    # unconnected bones (here: all) are moved onto their head targets
    np.testing.assert_allclose(mats[..., :3, 3], targets[:, chain.head], atol=1e-9)


@SOME
@given(seed=st.integers(0, 2**32 - 1))
def test_the_twist_follows_the_reference_direction(seed):
    chain, targets = _setup(HUMAN, seed)
    quats, locs = posing.solve(chain, targets)
    mats = posing.pose_matrices(chain, quats, locs)
    for b in np.flatnonzero(chain.ref_a >= 0):
        rest_frame, ok = posing._frames(chain.rest[b, :3, 1], chain.rest_ref[b])
        ref = targets[:, chain.ref_b[b]] - targets[:, chain.ref_a[b]]
        want, ok_t = posing._frames(targets[:, chain.tail[b]] - targets[:, chain.head[b]], ref)
        # the bone's rest axes expressed in the reference frame are kept in the posed frame
        local = rest_frame.T @ chain.rest[b, :3, :3]
        np.testing.assert_allclose(mats[ok_t, b, :3, :3], want[ok_t] @ local, atol=1e-9)


@FEW
@given(seed=st.integers(0, 2**32 - 1))
def test_the_rest_pose_solves_to_identity(seed):
    rng = np.random.default_rng(seed)
    rest_joints = random_pose(HUMAN, rng)
    chain = posing.model_chain(HUMAN, _rest_matrices(HUMAN, rest_joints, rng), rest_joints)
    quats, locs = posing.solve(chain, rest_joints[None])
    np.testing.assert_allclose(quats[..., 0], 1.0, atol=1e-9)
    np.testing.assert_allclose(locs, 0.0, atol=1e-9)


@SOME
@given(seed=st.integers(0, 2**32 - 1))
def test_quaternions_match_their_matrices(seed):
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(50, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    q = np.where(q[:, :1] < 0, -q, q)
    w, x, y, z = q.T
    m = np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
                  np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
                  np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], -2)
    np.testing.assert_allclose(posing.quaternions(m), q, atol=1e-9)


@SOME
@given(seed=st.integers(0, 2**32 - 1))
def test_continuous_quaternions_never_jump_and_keep_the_rotations(seed):
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(30, 3, 4)) * 0.1 + np.array([1.0, 0, 0, 0])
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    raw = q * rng.choice([-1.0, 1.0], size=(30, 3, 1))
    fixed = posing.continuous(raw)
    assert ((fixed[1:] * fixed[:-1]).sum(-1) >= 0).all()
    np.testing.assert_allclose(np.abs((fixed * raw).sum(-1)), 1.0, atol=1e-12)  # same rotation, +-q


def test_degenerate_targets_are_refused_naming_the_bone():
    chain, targets = _setup(HUMAN, 3, frames=2)
    k = chain.names.index("left_forearm")
    targets[1, chain.tail[k]] = targets[1, chain.head[k]]
    with pytest.raises(InputError, match="frame 1: bone 'left_forearm'"):
        posing.solve(chain, targets)
    with pytest.raises(InputError, match="NaN"):
        posing.solve(chain, np.full_like(targets, np.nan))
