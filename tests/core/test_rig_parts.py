"""Body parts and the humanoid rig driven through its bone map (core.rigging.body, .humanoid,
.posing, .bonemap): ``fraction``; the 20-bone humanoid ``layout`` of every human preset and its
detection; posing it (POINT bones point exactly, a rigid motion moves every bone rigidly, REST
parts stay at rest); a spine chain sharing its turn and ending as its part's frame; chains of
non-children refused; the parts ``body`` gives each preset and ``Body.extend``; ``rig_scale``.

Armatures are built here with numpy: the model laid out upright (facing -Y, left +X, up +Z) as
``bridge/rig.py``'s ``rest_positions`` does, ``humanoid.layout`` on it, random bone rolls.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from helpers import FEW, HUMAN, SOME
from core.errors import InputError
from core.model import load_model
from core.rigging import body, bonemap, humanoid, posing

HUMANS = [load_model(n) for n in ("taylor_human", "body25", "coco17", "mediapipe_pose")]
BODY25 = HUMANS[1]
BY_NAME = {m.name: m for m in HUMANS}
NAMES = st.sampled_from(list(BY_NAME))   # models are drawn by name: short failure reports
SEEDS = st.integers(0, 2**32 - 1)
_WORLD = {"up": (0, 0, 1), "down": (0, 0, -1), "left": (1, 0, 0), "right": (-1, 0, 0)}
X, Z, FORWARD = np.array([1.0, 0, 0]), np.array([0, 0, 1.0]), np.array([0, -1.0, 0])
#: The humanoid's bones and their parents, as documented in core.rigging.humanoid.
PARENTS = {"hips": None, "spine": "hips", "neck": "spine", "head": "neck"} | {
    f"{s}_{bone}": parent if parent in ("spine", "hips") else f"{s}_{parent}" for s in body.SIDES
    for bone, parent in (("clavicle", "spine"), ("upper_arm", "clavicle"), ("forearm", "upper_arm"),
                         ("hand", "forearm"), ("thigh", "hips"), ("foreleg", "thigh"), ("foot", "foreleg"),
                         ("toes", "foot"))}


def _unit(v):
    return np.asarray(v, float) / np.linalg.norm(v, axis=-1, keepdims=True)


def _frame(primary, secondary):
    """Columns x, y, z: y along ``primary``, x toward ``secondary``."""
    y = _unit(primary)
    x = _unit(secondary - (secondary * y).sum(-1, keepdims=True) * y)
    return np.stack([x, y, np.cross(x, y)], -1)


def _rotation(rng, angle=None):
    k = np.cross(np.eye(3), _unit(rng.normal(size=3)))      # the cross-product matrix of the axis
    a = rng.uniform(0, np.pi) if angle is None else angle
    return np.eye(3) + np.sin(a) * k + (1 - np.cos(a)) * k @ k


def _rest(model, height=1.8):
    """The model's joints upright (bridge.rig.rest_positions in numpy), model units * height / H."""
    prior, unit = model.prior, height / model.figure_height

    def direction(seg):
        if seg.name in prior.rest:
            return np.array(_WORLD[prior.rest[seg.name]], float)
        if {seg.a, seg.b} == set(prior.up):
            return Z * (1 if seg.b == prior.up[1] else -1)
        for right, left in prior.left:
            if (seg.a, seg.b) in ((right, left), (left, right)):
                return X if seg.b == left else -X
        for right, left in prior.left:
            if seg.b in (left, right) and seg.a not in (left, right):
                return X if seg.b == left else -X
        return -Z

    placed = {model.root: np.zeros(3)}
    while len(placed) < len(model.joints):
        for m, (p, q) in model.midpoints.items():
            if m in placed and p not in placed and q not in placed:
                seg = next(s for s in model.tree if {s.a, s.b} == {p, q})
                half = direction(seg) * seg.length * unit / 2
                placed[seg.a], placed[seg.b] = placed[m] - half, placed[m] + half
            elif m not in placed and p in placed and q in placed:
                placed[m] = (placed[p] + placed[q]) / 2
        for seg in model.tree:
            if (seg.a in placed) != (seg.b in placed):
                step = direction(seg) * seg.length * unit
                if seg.a in placed:
                    placed[seg.b] = placed[seg.a] + step
                else:
                    placed[seg.a] = placed[seg.b] - step
    return placed


def _armature(model, rng, split_spine=False):
    """The generated humanoid's bones, shuffled (Blender's order need not be parents first), with
    random rolls; ``split_spine``: its spine cut in thirds spine1..3 (neck, clavicles on spine3).
    Returns names, parents, rest matrices, connected flags, heads and tails."""
    spec = [(b.name, b.parent, b.head, b.tail, b.connected) for b in humanoid.layout(model, _rest(model))]
    if split_spine:
        _, _, head, tail, _ = next(t for t in spec if t[0] == "spine")
        cut = [head + k / 3 * (tail - head) for k in range(4)]
        spec = [(n, "spine3" if p == "spine" else p, h, t, c) for n, p, h, t, c in spec if n != "spine"]
        spec += [(f"spine{k + 1}", f"spine{k}" if k else "hips", cut[k], cut[k + 1], True) for k in range(3)]
    spec = [spec[i] for i in rng.permutation(len(spec))]
    mats = np.zeros((len(spec), 4, 4))
    for i, (_, _, head, tail, _) in enumerate(spec):
        mats[i, :3, :3], mats[i, :3, 3], mats[i, 3, 3] = _frame(tail - head, rng.normal(size=3)), head, 1
    names, parents, _, _, connected = (list(c) for c in zip(*spec))
    return names, parents, mats, connected, {t[0]: t[2] for t in spec}, {t[0]: t[3] for t in spec}


def _rig(model, rng, split_spine=False):
    """The humanoid's map (the detected one; a 3-bone spine chain if ``split_spine``), its chain,
    and the model's joints (J, 3) at rest in armature space, face and toes where the rig has them."""
    names, parents, mats, connected, heads, tails = _armature(model, rng, split_spine)
    rest = _rest(model)
    lift = heads["hips"] - rest[body.body(model).roles["hip_center"]]
    joints = np.array([rest[j] + lift for j in model.joints])
    top = heads["neck"] + 0.118 * tails["head"][2] * Z
    place = {"nose": top + 0.1 * FORWARD}
    for side, sign in (("left", 1), ("right", -1)):
        tip = tails[f"{side}_toes"]
        place.update({f"{side}_ear": top + sign * 0.045 * X, f"{side}_eye": top + sign * 0.02 * X + 0.05 * FORWARD,
                      f"{side}_big_toe": tip, f"{side}_foot_index": tip, f"{side}_small_toe": tip + sign * 0.05 * X,
                      f"{side}_heel": heads[f"{side}_foot"] * [1, 1, 0]})
    for name, where in place.items():
        if name in model.joints:
            joints[model.joint_index(name)] = where
    found = bonemap.detect(model, [n for n in names if not n.startswith("spine")] + ["spine"]).map
    if split_spine:
        found = bonemap.BoneMap(model.name, dict(found.bones, spine="spine1"), found.root, "test",
                                dict(found.chains, spine=("spine2", "spine3")))
    rest_joints = bonemap.rest_joints(model, found, heads, tails)
    return found, posing.mapped_chain(model, found, names, parents, mats, connected, rest_joints), joints


def _targets(model, joints, rng, repoint=True, frames=3):
    """Rigid motions of the rest joints, then (``repoint``) limbs and spine turned about their
    first joint with everything beyond it (every segment keeps its length)."""
    near = {j: set() for j in model.joints}
    for a, b in [(s.a, s.b) for s in model.tree] + [(m, p) for m, pq in model.midpoints.items() for p in pq]:
        near[a].add(b), near[b].add(a)
    out, turns = [], []
    for _ in range(frames):
        R, t = _rotation(rng), rng.normal(size=3)
        pose = joints @ R.T + t
        for seg in (s for s in model.tree if repoint and s.name in body.limbs(model) and rng.random() < 0.7):
            beyond, todo = {seg.b}, [seg.b]
            while todo:
                for n in near[todo.pop()] - beyond - {seg.a}:
                    beyond.add(n), todo.append(n)
            idx, pivot = [model.joint_index(j) for j in beyond], pose[model.joint_index(seg.a)]
            pose[idx] = (pose[idx] - pivot) @ _rotation(rng).T + pivot
        out.append(pose), turns.append((R, t))
    return np.array(out), turns


def _solve(model, chain, targets):
    quats, locs = posing.solve(chain, targets)
    return quats, posing.pose_matrices(chain, quats, locs), body.body(model).extend(targets)


# ------------------------------------------------------------------ fraction
@SOME
@given(seed=SEEDS, n=st.integers(1, 5), angle=st.one_of(st.just(0.0), st.floats(1e-6, 3.1)))
def test_a_fraction_of_a_rotation_repeated_gives_it_back(seed, n, angle):
    R = _rotation(np.random.default_rng(seed), angle)
    step = posing.fraction(R, 1 / n)
    np.testing.assert_allclose(np.linalg.matrix_power(step, n), R, atol=1e-12)
    np.testing.assert_allclose(np.arccos(np.clip((np.trace(step) - 1) / 2, -1, 1)), angle / n, atol=1e-6)
    np.testing.assert_allclose(posing.fraction(R, 0.0), np.eye(3), atol=1e-15)
    np.testing.assert_allclose(posing.fraction(R, 1.0), R, atol=1e-12)


# ------------------------------------------------------------------ the humanoid layout
@pytest.mark.parametrize("model", HUMANS, ids=lambda m: m.name)
def test_the_humanoid_has_its_twenty_bones_between_the_rest_joints(model):
    rest = _rest(model)
    bones = {b.name: b for b in humanoid.layout(model, rest)}
    assert len(bones) == 20 and {n: b.parent for n, b in bones.items()} == PARENTS
    for b in bones.values():   # connected bones (all but the hips and thighs) start on their parent's tail
        assert b.connected == (b.name not in ("hips", "left_thigh", "right_thigh"))
        if b.connected:
            np.testing.assert_array_equal(b.head, bones[b.parent].tail)
    assert min(min(b.head[2], b.tail[2]) for b in bones.values()) == 0.0
    r = {role: rest[j] for role, j in body.body(model).roles.items()}
    lift = bones["hips"].head - r["hip_center"]
    assert lift[0] == lift[1] == 0.0
    ends = [("hips", "head", "hip_center"), ("spine", "tail", "shoulder_center")] + [
        (f"{s}_{bone}", end, role if role == "shoulder_center" else f"{s}_{role}") for s in body.SIDES
        for bone, joints in (("clavicle", ("shoulder_center", "shoulder")), ("upper_arm", ("shoulder", "elbow")),
                             ("forearm", ("elbow", "hand")), ("thigh", ("hip", "knee")), ("foreleg", ("knee", "foot")))
        for end, role in zip(("head", "tail"), joints)]
    for bone, end, role in ends:   # the limbs, spine and clavicles run between the rest joints
        np.testing.assert_allclose(getattr(bones[bone], end), r[role] + lift, atol=1e-12, err_msg=bone)
    # Winter's head: the top at the stature H = (shoulders - ankles) / (0.818 - 0.039) above the sole
    stature = (r["shoulder_center"][2] - (r["left_foot"][2] + r["right_foot"][2]) / 2) / (0.818 - 0.039)
    assert bones["head"].tail[2] == pytest.approx(stature, rel=1e-12)
    found = bonemap.detect(model, list(bones), [b.parent for b in bones.values()])
    assert found.family == "generated" and found.map.root.bone == "hips" and found.unmapped == ()
    assert found.limbs_mapped(model) and all(found.map.bones[p] == p for p in body.limbs(model))
    assert bonemap.family_map(model, "generated", list(bones)) == found.map


def test_a_hand_gets_no_humanoid():
    hand = load_model("hand21")
    assert not humanoid.is_human(hand) and all(humanoid.is_human(m) for m in HUMANS)
    with pytest.raises(InputError, match="hand21"):
        humanoid.layout(hand, {j: np.zeros(3) for j in hand.joints})


# ------------------------------------------------------------------ posing the humanoid
@SOME
@given(seed=SEEDS, name=NAMES)
def test_point_bones_point_along_their_segments_and_rest_parts_stay_at_rest(seed, name):
    model = BY_NAME[name]
    rng = np.random.default_rng(seed)
    found, chain, joints = _rig(model, rng)
    targets, _ = _targets(model, joints, rng)
    quats, mats, ext = _solve(model, chain, targets)
    point = np.flatnonzero(chain.mode == posing.POINT)
    assert {chain.names[b] for b in point} == set(body.limbs(model))
    want = _unit(ext[:, chain.tail[point]] - ext[:, chain.head[point]])
    got = mats[:, point][..., :3, 1]
    angle = np.degrees(np.arctan2(np.linalg.norm(np.cross(got, want), axis=-1), (got * want).sum(-1)))
    assert angle.max() < 1e-6
    # FRAME bones turn their rest direction onto the part's (the neck: half of it)
    for b in np.flatnonzero((chain.mode == posing.FRAME) & (chain.share == 1)):
        turned = mats[:, b, :3, :3] @ chain.rest[b, :3, :3].T @ _unit(chain.rest_dir[b])
        np.testing.assert_allclose(turned, _unit(ext[:, chain.tail[b]] - ext[:, chain.head[b]]), atol=1e-9)
    parts = body.body(model).parts
    at_rest = {bone for p in found.bones if parts[p].kind == body.REST for bone in found.bones_of(p)}
    hands = "left_index" in model.joints            # MediaPipe Pose's knuckles drive the hands
    assert {"left_toes", "right_toes"} <= at_rest and ("left_hand" in at_rest) != hands
    assert at_rest == {chain.names[b] for b in np.flatnonzero(chain.mode == posing.PASSIVE)}
    for bone in at_rest:
        assert (quats[:, chain.names.index(bone)] == [1.0, 0.0, 0.0, 0.0]).all(), bone


def _rigid(model, seed):
    rng = np.random.default_rng(seed)
    _, chain, joints = _rig(model, rng)
    targets, turns = _targets(model, joints, rng, repoint=False)
    _, mats, _ = _solve(model, chain, targets)
    for f, (R, t) in enumerate(turns):
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R, t
        for b, bone in enumerate(chain.names):   # the hips, clavicles, feet, head chain, hands, toes...
            np.testing.assert_allclose(mats[f, b], T @ chain.rest[b], atol=1e-9, err_msg=f"{model.name}: {bone}")


@SOME
@given(seed=SEEDS, name=st.sampled_from(list(BY_NAME)))
def test_a_rigid_motion_of_the_rest_pose_moves_every_bone_rigidly(seed, name):
    # body25 included: its root mid_hip is an observed joint, and the root drive still takes the
    # pelvic line from the hips hanging from it (it once fell back to the spine and lost the twist)
    _rigid(BY_NAME[name], seed)


def test_an_observed_root_takes_the_pelvic_line_from_the_hips_hanging_from_it():
    drive = bonemap.default_root(BODY25, "hips")
    assert drive.joint == "mid_hip" and drive.primary == ("mid_hip", "neck")
    assert drive.secondary == ("right_hip", "left_hip")


# ------------------------------------------------------------------ chains
@SOME
@given(seed=SEEDS, name=NAMES, repoint=st.booleans())
def test_a_spine_chain_shares_its_turn_and_ends_as_the_spine_frame(seed, name, repoint):
    model = BY_NAME[name]
    rng = np.random.default_rng(seed)
    _, chain, joints = _rig(model, rng, split_spine=True)
    targets, turns = _targets(model, joints, rng, repoint=repoint)
    _, mats, ext = _solve(model, chain, targets)
    idx = [chain.names.index(n) for n in ("hips", "spine1", "spine2", "spine3")]
    assert list(chain.mode[idx[1:]]) == [posing.FRAME, posing.FOLLOW, posing.FOLLOW]
    delta = [mats[:, b, :3, :3] @ chain.rest[b, :3, :3].T for b in idx]   # each bone's turn from rest
    steps = [d @ np.swapaxes(prev, -1, -2) for prev, d in zip(delta, delta[1:])]
    np.testing.assert_allclose(steps[1], steps[0], atol=1e-9)
    np.testing.assert_allclose(steps[2], steps[0], atol=1e-9)
    s = chain.names.index("spine1")
    rest_frame = _frame(chain.rest_dir[s], chain.rest_ref[s])
    frame = _frame(ext[:, chain.tail[s]] - ext[:, chain.head[s]], ext[:, chain.ref_b[s]] - ext[:, chain.ref_a[s]])
    np.testing.assert_allclose(delta[3], frame @ rest_frame.T, atol=1e-9)
    if not repoint:
        np.testing.assert_allclose(delta[3], np.array([R for R, _ in turns]), atol=1e-9)


@pytest.mark.parametrize("spine, culprit", [(("spine3", "spine2"), ("spine3", "spine1")),
                                            (("spine2", "neck"), ("neck", "spine2"))])
def test_a_chain_of_bones_that_are_not_parent_and_child_is_refused(spine, culprit):
    names, parents, mats, connected, _, _ = _armature(HUMAN, np.random.default_rng(0), split_spine=True)
    found = bonemap.detect(HUMAN, names).map
    bad = bonemap.BoneMap(HUMAN.name, dict(found.bones, spine="spine1"), found.root, "test", {"spine": spine})
    with pytest.raises(InputError, match=re.escape(f"'{culprit[0]}' is not a child of '{culprit[1]}'")):
        posing.mapped_chain(HUMAN, bad, names, parents, mats, connected, {})


# ------------------------------------------------------------------ the parts of each preset
@pytest.mark.parametrize("model", HUMANS, ids=lambda m: m.name)
def test_each_preset_has_its_parts(model):
    b = body.body(model)
    parts, kinds = b.parts, {n: p.kind for n, p in b.parts.items()}
    faces, toes = "left_ear" in model.joints, "left_big_toe" in model.joints or "left_foot_index" in model.joints
    assert kinds["head"] == (body.FRAME if faces else body.REST)
    assert all(kinds[f"{s}_foot"] == (body.FRAME if toes else body.REST) for s in body.SIDES)
    assert all(kinds[f"{s}_toes"] == body.REST for s in body.SIDES)
    assert all(kinds[f"{s}_hand"] == (body.FRAME if "left_index" in model.joints else body.REST)
               for s in body.SIDES)
    knuckles = {f"{s}_knuckles": (f"{s}_index", f"{s}_pinky") for s in body.SIDES} if "left_index" in model.joints else {}
    assert b.derived == ({"ears_center": ("left_ear", "right_ear")} if faces else {}) | knuckles
    if faces:
        assert (parts["head"].a, parts["head"].b, parts["head"].ref) == (b.roles["shoulder_center"], "ears_center",
                                                                        ("right_ear", "left_ear"))
    for s in body.SIDES:
        clavicle = parts[f"{s}_clavicle"]
        assert clavicle.kind == body.FRAME and (clavicle.a, clavicle.b) == (b.roles["shoulder_center"],
                                                                            b.roles[f"{s}_shoulder"])
        if toes:
            foot = parts[f"{s}_foot"]
            assert (foot.a, foot.b) == (f"{s}_ankle", f"{s}_big_toe" if model is BODY25 else f"{s}_foot_index")
    for seg in model.tree:
        if seg.name not in body.EXTRA_PARTS:
            assert (parts[seg.name].kind, parts[seg.name].a, parts[seg.name].b) == (body.POINT, seg.a, seg.b)
    frames = tuple(n for n, k in kinds.items() if k == body.FRAME)
    assert body.expected(model) == body.limbs(model) + frames
    assert b.driven() == [n for n, k in kinds.items() if k != body.REST]


@FEW
@given(seed=SEEDS, name=NAMES)
def test_extend_appends_the_midpoints(seed, name):
    model = BY_NAME[name]
    b = body.body(model)
    positions = np.random.default_rng(seed).normal(size=(2, 3, len(model.joints), 3)) * 10
    out = b.extend(positions)
    assert out.shape == (2, 3, len(b.joints), 3) and b.joints[:len(model.joints)] == tuple(model.joints)
    np.testing.assert_array_equal(out[..., :len(model.joints), :], positions)
    for joint, (p, q) in b.derived.items():
        want = (positions[..., model.joint_index(p), :] + positions[..., model.joint_index(q), :]) / 2
        np.testing.assert_allclose(out[..., b.joint_index(joint), :], want, atol=1e-12)


# ------------------------------------------------------------------ the rig's size
@FEW
@given(k=st.floats(1e-3, 1e3), name=NAMES, seed=SEEDS)
def test_a_uniformly_scaled_rig_has_that_scale(k, name, seed):
    model = BY_NAME[name]
    rest = _rest(model, height=model.figure_height)     # model units
    joints = {j: k * p for j, p in rest.items()}
    assert bonemap.rig_scale(model, joints) == pytest.approx(k, rel=1e-12)
    leaf = next(s for s in model.tree if s.name == "left_forearm")   # one odd segment leaves the median
    joints[leaf.b] = joints[leaf.a] + 3 * (joints[leaf.b] - joints[leaf.a])
    assert bonemap.rig_scale(model, joints) == pytest.approx(k, rel=1e-12)
    # the generated humanoid is built at 1.8 m: its bones read back that size per model unit
    names, _, _, _, heads, tails = _armature(model, np.random.default_rng(seed))
    read = bonemap.rest_joints(model, bonemap.detect(model, names).map, heads, tails)
    assert bonemap.rig_scale(model, read) == pytest.approx(1.8 / model.figure_height, rel=1e-12)


@FEW
@given(ratios=st.lists(st.floats(0.01, 100), min_size=4, max_size=4), seed=SEEDS)
def test_the_rig_scale_is_the_median_ratio(ratios, seed):
    rng = np.random.default_rng(seed)
    joints = {}
    for name, r in zip(("left_forearm", "right_forearm", "left_foreleg", "right_foreleg"), ratios):
        seg = next(s for s in HUMAN.tree if s.name == name)    # four separate pairs: no other segment
        joints[seg.a] = rng.normal(size=3)
        joints[seg.b] = joints[seg.a] + r * seg.length * _unit(rng.normal(size=3))
    assert bonemap.rig_scale(HUMAN, joints) == pytest.approx(float(np.median(ratios)), rel=1e-9)
