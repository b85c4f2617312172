"""Properties of the vectorized bone solve (core.posing): directions, heads, twist, quaternions."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from helpers import FEW, HUMAN, SOME, random_pose, tree_models
from core.rigging import posing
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


def _smooth_track(rng, frames: int, bones: int) -> np.ndarray:
    """A slowly turning rotation per bone, unit quaternions (F, B, 4), signs continuous."""
    steps = rng.normal(size=(frames, bones, 4)) * 0.05
    q = np.cumsum(steps, axis=0) + np.array([1.0, 0, 0, 0])
    return posing.continuous(q / np.linalg.norm(q, axis=-1, keepdims=True))


@SOME
@given(seed=st.integers(0, 2**32 - 1), lo=st.integers(0, 20), width=st.integers(1, 9))
def test_a_window_keyed_again_joins_its_neighbours_without_a_sign_jump(seed, lo, width):
    """A window of keys solved again (signs as the solve gives them) and aligned to the keys it
    replaces: every rotation kept, and the whole track has no sign jump at either edge."""
    rng = np.random.default_rng(seed)
    track = _smooth_track(rng, 30, 3)
    window = slice(lo, lo + width)
    new = track[window] * rng.choice([-1.0, 1.0], size=(len(track[window]), 3, 1))   # the solve's signs
    aligned = posing.align_signs(new, track[window])
    np.testing.assert_allclose(np.abs((aligned * new).sum(-1)), 1.0, atol=1e-12)       # same rotations
    joined = track.copy()
    joined[window] = aligned
    assert ((joined[1:] * joined[:-1]).sum(-1) >= 0).all()


@SOME
@given(seed=st.integers(0, 2**32 - 1))
def test_a_changed_rotation_follows_the_frame_before_where_no_key_matches(seed):
    """Where the edited frame's rotation is unlike the key it replaces (a flipped limb), its sign
    continues from the frame before; unknown keys (NaN) count as no match."""
    rng = np.random.default_rng(seed)
    track = _smooth_track(rng, 5, 2)
    new = track.copy()
    turned = np.array([0.0, 1.0, 0.0, 0.0])               # 180 degrees away: |dot| with the old key < 0.3
    new[2, 0] = -(turned + 0.05 * track[1, 0]) / np.linalg.norm(turned + 0.05 * track[1, 0])
    reference = track.copy()
    reference[3] = np.nan
    aligned = posing.align_signs(new, reference)
    assert (aligned[2, 0] * aligned[1, 0]).sum() >= 0
    assert ((aligned[1:] * aligned[:-1]).sum(-1)[:, 1] >= 0).all()
    np.testing.assert_allclose(np.abs((aligned * new).sum(-1)), 1.0, atol=1e-12)


def test_degenerate_targets_are_refused_naming_the_bone():
    chain, targets = _setup(HUMAN, 3, frames=2)
    k = chain.names.index("left_forearm")
    targets[1, chain.tail[k]] = targets[1, chain.head[k]]
    with pytest.raises(InputError, match="frame 1: bone 'left_forearm'"):
        posing.solve(chain, targets)
    with pytest.raises(InputError, match="NaN"):
        posing.solve(chain, np.full_like(targets, np.nan))


# ------------------------------------------------------------------ mapped armatures
from core.rigging import bonemap  # noqa: E402

_ARM_MAP = bonemap.BoneMap("taylor_human", {
    "left_upper_arm": "arm.L", "left_forearm": "forearm.L", "right_upper_arm": "arm.R", "right_forearm": "forearm.R",
    "left_thigh": "thigh.L", "left_foreleg": "shin.L", "right_thigh": "thigh.R", "right_foreleg": "shin.R",
    "spine": "back"}, bonemap.default_root(HUMAN, "hips"), "test")


def _bone(head, tail, rng):
    m = np.eye(4)
    m[:3, :3], _ = posing._frames(np.asarray(tail) - head, rng.normal(size=3))  # random roll
    m[:3, 3] = head
    return m


def _armature(rest_joints, rng):
    """A character-like armature around rest joints: a root 'hips' bone off the joints in a random
    direction, passive bones between mapped ones (chest, clavicles, pelvis halves), random rolls."""
    j = {name: rest_joints[HUMAN.joint_index(name)] for name in HUMAN.joints}
    hip, top = j["hip_center"], j["shoulder_center"]
    spec = [  # name, parent, head, tail, connected
        ("hips", None, hip + 0.1 * rng.normal(size=3), hip + rng.normal(size=3), False),
        ("back", "hips", hip, top, False),
        ("chest", "back", top, top + rng.normal(size=3), True),
        ("clavicle.L", "chest", top, j["left_shoulder"], False),
        ("clavicle.R", "chest", top, j["right_shoulder"], False),
        ("arm.L", "clavicle.L", j["left_shoulder"], j["left_elbow"], False),
        ("forearm.L", "arm.L", j["left_elbow"], j["left_hand"], True),
        ("arm.R", "clavicle.R", j["right_shoulder"], j["right_elbow"], False),
        ("forearm.R", "arm.R", j["right_elbow"], j["right_hand"], True),
        ("pelvis.L", "hips", hip, j["left_hip"], False),
        ("thigh.L", "pelvis.L", j["left_hip"], j["left_knee"], False),
        ("shin.L", "thigh.L", j["left_knee"], j["left_foot"], True),
        ("thigh.R", "hips", j["right_hip"], j["right_knee"], False),
        ("shin.R", "thigh.R", j["right_knee"], j["right_foot"], True),
        ("hand.L", "forearm.L", j["left_hand"], j["left_hand"] + rng.normal(size=3), True),
    ]
    names = [s[0] for s in spec]
    order = rng.permutation(len(spec))  # Blender's bone order need not be parents first
    names = [spec[i][0] for i in order]
    parents = [spec[i][1] for i in order]
    rest = np.array([_bone(spec[i][2], spec[i][3], rng) for i in order])
    connected = [spec[i][4] for i in order]
    heads = {n: r[:3, 3] for n, r in zip(names, rest)}
    tails = {spec[i][0]: np.asarray(spec[i][3]) for i in order}
    return names, parents, rest, connected, bonemap.rest_joints(HUMAN, _ARM_MAP, heads, tails)


def _mapped(seed, other_lengths):
    rng = np.random.default_rng(seed)
    rest_joints = random_pose(HUMAN, rng)
    names, parents, rest, connected, joints = _armature(rest_joints, rng)
    chain = posing.mapped_chain(HUMAN, _ARM_MAP, names, parents, rest, connected, joints)
    model = HUMAN
    if other_lengths:
        model = HUMAN.with_lengths({s.name: s.length * rng.uniform(0.6, 1.5) for s in HUMAN.tree})
    targets = np.stack([random_pose(model, rng) + rng.normal(size=3) for _ in range(3)])
    return chain, targets, rest_joints


@SOME
@given(seed=st.integers(0, 2**32 - 1), other=st.booleans())
def test_mapped_bones_point_along_their_segments_whatever_the_proportions(seed, other):
    chain, targets, _ = _mapped(seed, other)
    quats, locs = posing.solve(chain, targets)
    mats = posing.pose_matrices(chain, quats, locs)
    point = np.flatnonzero(chain.mode == posing.POINT)
    assert len(point) == 9
    want = targets[:, chain.tail[point]] - targets[:, chain.head[point]]
    want /= np.linalg.norm(want, axis=-1, keepdims=True)
    np.testing.assert_allclose(mats[:, point][..., :3, 1], want, atol=1e-9)
    # the root bone turns its rest spine/pelvis frame onto the reconstructed one
    r = chain.names.index("hips")
    rest_frame, _ = posing._frames(chain.rest_dir[r], chain.rest_ref[r])
    frame, _ = posing._frames(targets[:, chain.tail[r]] - targets[:, chain.head[r]],
                              targets[:, chain.ref_b[r]] - targets[:, chain.ref_a[r]])
    np.testing.assert_allclose(mats[:, r, :3, :3], frame @ rest_frame.T @ chain.rest[r, :3, :3], atol=1e-9)


@SOME
@given(seed=st.integers(0, 2**32 - 1), other=st.booleans())
def test_passive_bones_keep_their_rest_pose_relative_to_their_parent(seed, other):
    chain, targets, _ = _mapped(seed, other)
    quats, locs = posing.solve(chain, targets)
    mats = posing.pose_matrices(chain, quats, locs)
    passive = np.flatnonzero(chain.mode == posing.PASSIVE)
    assert {chain.names[b] for b in passive} == {"chest", "clavicle.L", "clavicle.R", "pelvis.L"}
    for b in passive:
        p = chain.parent[b]
        want = np.linalg.inv(chain.rest[p]) @ chain.rest[b]
        np.testing.assert_allclose(np.linalg.inv(mats[:, p]) @ mats[:, b], np.broadcast_to(want, mats[:, b].shape),
                                   atol=1e-9)
        np.testing.assert_allclose(quats[:, b], np.broadcast_to([1.0, 0, 0, 0], quats[:, b].shape), atol=0)
    # connected bones never get a location (Blender would ignore it)
    assert not locs[:, chain.connected].any()


@SOME
@given(seed=st.integers(0, 2**32 - 1))
def test_heads_and_tails_reach_the_targets_when_the_rig_has_the_model_proportions(seed):
    chain, targets, _ = _mapped(seed, other_lengths=False)
    quats, locs = posing.solve(chain, targets)
    mats = posing.pose_matrices(chain, quats, locs)
    for b in np.flatnonzero(chain.mode == posing.POINT):
        length = np.linalg.norm(targets[0, chain.tail[b]] - targets[0, chain.head[b]])
        np.testing.assert_allclose(mats[:, b, :3, 3], targets[:, chain.head[b]], atol=1e-9)
        np.testing.assert_allclose(mats[:, b, :3, 3] + length * mats[:, b, :3, 1], targets[:, chain.tail[b]],
                                   atol=1e-9)


@FEW
@given(seed=st.integers(0, 2**32 - 1))
def test_the_rest_pose_of_a_mapped_armature_solves_to_identity(seed):
    chain, _, rest_joints = _mapped(seed, other_lengths=False)
    quats, locs = posing.solve(chain, rest_joints[None])
    np.testing.assert_allclose(np.abs(quats[..., 0]), 1.0, atol=1e-9)
    np.testing.assert_allclose(locs, 0.0, atol=1e-9)


def test_a_mapped_chain_needs_the_joints_of_its_root_drive():
    rng = np.random.default_rng(1)
    names, parents, rest, connected, joints = _armature(random_pose(HUMAN, rng), rng)
    del joints["right_hip"], joints["hip_center"]
    with pytest.raises(InputError, match="root bone 'hips' needs joint"):
        posing.mapped_chain(HUMAN, _ARM_MAP, names, parents, rest, connected, joints)
    with pytest.raises(InputError, match="'nope'"):
        posing.mapped_chain(HUMAN, bonemap.BoneMap("taylor_human", {"spine": "nope"}), names, parents, rest,
                            connected, joints)
