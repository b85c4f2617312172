"""Tests of the BVH reader on small hand-written files with known answers (no shared data)."""

from __future__ import annotations

import numpy as np
import pytest

from bench.bvh import parse_bvh
from bench.bvh import Motion, forward_kinematics, parse_bvh, read_bvh
from core.errors import InputError, PhotoPoseError


def chain(channels: str, motion: str, frames: int | None = None) -> str:
    """A root at the origin with a child 1 unit up the y axis and an end site 2 units further."""
    lines = motion.strip().splitlines()
    return f"""HIERARCHY
ROOT Hips
{{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition {channels}
  JOINT Knee
  {{
    OFFSET 0 1 0
    CHANNELS 3 {channels}
    End Site
    {{
      OFFSET 0 2 0
    }}
  }}
}}
MOTION
Frames: {len(lines) if frames is None else frames}
Frame Time: 0.1
{motion.strip()}
"""


ZYX = "Zrotation Yrotation Xrotation"


def test_chain_rotated_90_about_z() -> None:
    motion = parse_bvh(chain(ZYX, "0 0 0 90 0 0 0 0 0"))
    assert motion.names == ("Hips", "Knee", "Knee_End")
    assert motion.parents == (-1, 0, 1)
    assert motion.frame_time == pytest.approx(0.1)
    # +90 deg about z takes +y to -x.
    np.testing.assert_allclose(motion.positions[0], [[0, 0, 0], [-1, 0, 0], [-3, 0, 0]], atol=1e-12)


def test_root_translation_and_child_rotation_compose() -> None:
    # root moved to (1, 2, 3); in frame 1 the child joint turns -90 deg about x
    text = chain(ZYX, "1 2 3 0 0 0 0 0 0\n1 2 3 0 0 0 0 0 -90")
    motion = parse_bvh(text)
    assert motion.positions.shape == (2, 3, 3)
    np.testing.assert_allclose(motion.positions[0], [[1, 2, 3], [1, 3, 3], [1, 5, 3]], atol=1e-12)
    # Rx(-90) takes +y to -z
    np.testing.assert_allclose(motion.positions[1], [[1, 2, 3], [1, 3, 3], [1, 3, 1]], atol=1e-12)


def rz(a: float) -> np.ndarray:
    c, s = np.cos(np.radians(a)), np.sin(np.radians(a))
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def rx(a: float) -> np.ndarray:
    c, s = np.cos(np.radians(a)), np.sin(np.radians(a))
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def ry(a: float) -> np.ndarray:
    c, s = np.cos(np.radians(a)), np.sin(np.radians(a))
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


@pytest.mark.parametrize("order", ["Zrotation Yrotation Xrotation", "Zrotation Xrotation Yrotation",
                                   "Xrotation Yrotation Zrotation", "Yrotation Xrotation Zrotation"])
def test_channel_orders_compose_in_listed_order(order: str) -> None:
    angles = {"X": 30.0, "Y": -50.0, "Z": 70.0}
    values = " ".join(str(angles[c[0]]) for c in order.split())
    motion = parse_bvh(chain(order, f"0 0 0 {values} 0 0 0"))
    mats = {"X": rx, "Y": ry, "Z": rz}
    rot = np.eye(3)
    for c in order.split():
        rot = rot @ mats[c[0]](angles[c[0]])
    expected_knee = rot @ [0, 1, 0]
    np.testing.assert_allclose(motion.positions[0, 1], expected_knee, atol=1e-12)
    # the child has zero rotation: the end site continues along the knee's direction
    np.testing.assert_allclose(motion.positions[0, 2], 3 * expected_knee, atol=1e-12)


def test_orders_differ() -> None:
    a = parse_bvh(chain("Zrotation Yrotation Xrotation", "0 0 0 40 30 20 0 0 0"))
    b = parse_bvh(chain("Zrotation Xrotation Yrotation", "0 0 0 40 20 30 0 0 0"))
    assert not np.allclose(a.positions, b.positions)


def test_bone_lengths_constant_and_vectorized() -> None:
    rng = np.random.default_rng(1)
    rows = "\n".join(" ".join(f"{v:.6f}" for v in row) for row in rng.uniform(-180, 180, (50, 9)))
    motion = parse_bvh(chain(ZYX, rows))
    p = motion.positions
    np.testing.assert_allclose(np.linalg.norm(p[:, 1] - p[:, 0], axis=-1), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(p[:, 2] - p[:, 1], axis=-1), 2.0, atol=1e-12)
    again = forward_kinematics(motion.parents, motion.offsets, motion.channels, motion.values)
    np.testing.assert_array_equal(again, p)


def test_zero_channel_joint_and_multiple_end_sites() -> None:
    text = """HIERARCHY
ROOT A
{
  OFFSET 0.5 0 0
  CHANNELS 3 Xposition Yposition Zposition
  JOINT B
  {
    OFFSET 0 0 1
    End Site
    {
      OFFSET 1 0 0
    }
    End Site
    {
      OFFSET 0 1 0
    }
  }
}
MOTION
Frames: 1
Frame Time: 0.0333
1 0 0
"""
    motion = parse_bvh(text)
    assert motion.names == ("A", "B", "B_End", "B_End2")
    # root position = OFFSET + position channels
    np.testing.assert_allclose(motion.positions[0], [[1.5, 0, 0], [1.5, 0, 1], [2.5, 0, 1], [1.5, 1, 1]])
    assert motion.index("B") == 1
    with pytest.raises(InputError, match="no joint 'C'"):
        motion.index("C")


def test_read_file(tmp_path) -> None:
    path = tmp_path / "walk.bvh"
    path.write_text(chain(ZYX, "0 0 0 90 0 0 0 0 0"))
    motion = read_bvh(path)
    assert isinstance(motion, Motion) and motion.frames == 1
    with pytest.raises(InputError, match="cannot read BVH file"):
        read_bvh(tmp_path / "missing.bvh")


def line_of(text: str, needle: str) -> int:
    return next(n for n, line in enumerate(text.splitlines(), start=1) if needle in line)


def test_truncated_motion_line_names_the_line() -> None:
    text = chain(ZYX, "0 0 0 0 0 0 0 0 0\n0 0 0 0 0 0 0")
    with pytest.raises(InputError) as err:
        parse_bvh(text, "walk.bvh")
    line = len(text.splitlines())
    assert f"walk.bvh, line {line}:" in str(err.value)
    assert "frame 1 has 7 values" in str(err.value) and "9 channels" in str(err.value)


def test_too_many_values_names_the_line() -> None:
    text = chain(ZYX, "0 0 0 0 0 0 0 0 0 0\n0 0 0 0 0 0 0 0 0")
    with pytest.raises(InputError, match=r"walk\.bvh, line 19: frame 0 has 10 values"):
        parse_bvh(text, "walk.bvh")
    assert line_of(text, "0 0 0 0 0 0 0 0 0 0") == 19


def test_fewer_frames_than_announced() -> None:
    text = chain(ZYX, "0 0 0 0 0 0 0 0 0", frames=3)
    with pytest.raises(InputError, match=r"walk\.bvh, line 20: motion is truncated: 'Frames: 3'"):
        parse_bvh(text, "walk.bvh")


def test_more_frames_than_announced() -> None:
    text = chain(ZYX, "0 0 0 0 0 0 0 0 0\n0 0 0 0 0 0 0 0 0", frames=1)
    with pytest.raises(InputError, match=r"line 20: 1 line\(s\) after the 1 frames"):
        parse_bvh(text, "walk.bvh")


def test_missing_motion() -> None:
    text = chain(ZYX, "0 0 0 0 0 0 0 0 0").split("MOTION")[0]
    with pytest.raises(InputError, match=r"walk\.bvh, line \d+: missing 'MOTION'"):
        parse_bvh(text, "walk.bvh")


def test_non_numeric_value() -> None:
    text = chain(ZYX, "0 0 0 0 0 zero 0 0 0")
    with pytest.raises(InputError, match=r"line 19: frame 0 value 'zero' is not a number"):
        parse_bvh(text, "walk.bvh")


@pytest.mark.parametrize("old, new, message", [
    ("CHANNELS 3 Zrotation", "CHANNELS 3 Wrotation", r"line 9: joint 'Knee' has unknown channel 'Wrotation'"),
    ("OFFSET 0 1 0", "OFFSET 0 one 0", r"line 8: OFFSET y of 'Knee' must be a number, got 'one'"),
    ("End Site", "End Zone", r"line 10: expected 'End Site', got 'End Zone'"),
    ("JOINT Knee", "JOINT Hips", r"line 6: duplicate joint name 'Hips'"),
    ("Frames: 1", "Frames: one", r"line 17: 'Frames:' must be a whole number"),
    ("Frame Time: 0.1", "Frame Time: -1", r"line 18: 'Frame Time:' must be positive"),
    ("Frame Time: 0.1", "Time: 0.1", r"line 18: expected 'Frame Time: \.\.\.'"),
    ("HIERARCHY", "HIERARCHIES", r"line 1: a BVH file must start with 'HIERARCHY'"),
    ("  JOINT Knee", "  JIONT Knee", r"line 6: expected 'JOINT', 'End Site' or '}' in joint 'Hips', got 'JIONT'"),
])
def test_malformed_hierarchy_names_the_line(old: str, new: str, message: str) -> None:
    text = chain(ZYX, "0 0 0 0 0 0 0 0 0").replace(old, new, 1)
    with pytest.raises(InputError, match=message):
        parse_bvh(text, "walk.bvh")


def test_unclosed_brace() -> None:
    text = chain(ZYX, "0 0 0 0 0 0 0 0 0")
    lines = text.splitlines()
    del lines[lines.index("}")]  # the root's closing brace, just before MOTION
    with pytest.raises(InputError, match=r"walk\.bvh, line 15: unexpected end of HIERARCHY"):
        parse_bvh("\n".join(lines), "walk.bvh")


def test_errors_are_photo_pose_errors() -> None:
    with pytest.raises(PhotoPoseError):
        parse_bvh("", "empty.bvh")
