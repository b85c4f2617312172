"""The parts of a skeleton model: segments and the plausibility prior's terms (plain frozen data)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

#: The torso-frame directions a prior term may name.
TORSO_DIRECTIONS = ("up", "down", "left", "right", "forward", "backward")
#: The canonical body a learned prior reads (``taylor_human`` names): twelve points every human
#: keypoint layout has, then the two girdle midpoints (optional in a mapping; see :class:`Learned`).
LEARNED_JOINTS = ("left_shoulder", "left_elbow", "left_hand", "right_shoulder", "right_elbow",
                  "right_hand", "left_hip", "left_knee", "left_foot", "right_hip", "right_knee",
                  "right_foot", "shoulder_center", "hip_center")


@dataclass(frozen=True)
class Segment:
    """A rigid segment between joints ``a`` and ``b`` of relative length ``length``."""

    name: str
    a: str
    b: str
    length: float
    closing: bool = False
    #: The segment bounds the scale from below (``s >= |d| / l``, Eq. 3).  False for a short or
    #: uncertain segment (a face or foot keypoint's): its pixel noise or its approximate length
    #: must not raise ``s`` for the whole figure; seen longer than ``s`` times its length it lies
    #: in the image plane (zero depth) instead.
    scale: bool = True


@dataclass(frozen=True)
class Hinge:
    """A hinge joint: ``child`` bends away from ``parent`` only toward ``bend``.

    ``bend`` is a torso direction for the pose where ``parent`` points along
    ``rest`` (e.g. knee: thigh down, shin bends backward); it is carried along
    with the parent segment by the minimal rotation from ``rest``.
    """

    parent: str
    child: str
    bend: str
    rest: str = "down"
    weight: float = 1.0
    tolerance_deg: float = 0.0


@dataclass(frozen=True)
class Limit:
    """``segment`` may lean toward a torso direction by at most ``max_deg``."""

    segment: str
    toward: str
    max_deg: float
    weight: float = 1.0


@dataclass(frozen=True)
class Twist:
    """The lines of two segments, seen along the torso axis, differ by at most ``max_deg``.

    ``lines``, when given, are the two lines as joint pairs instead (the ear line, which is no
    segment, against the shoulder line); ``first`` and ``second`` then only name them.
    """

    first: str
    second: str
    max_deg: float
    weight: float = 1.0
    lines: tuple[tuple[str, str], tuple[str, str]] | None = None


@dataclass(frozen=True)
class Align:
    """``child`` tends to continue ``parent``'s direction: ``weight x (1 - cos) / 2`` of the angle
    between them (a relaxed wrist: the hand goes on along the forearm)."""

    parent: str
    child: str
    weight: float = 1.0


@dataclass(frozen=True)
class Learned:
    """A learned near-end prior (``core/rank/data/<network>.npz``) bound to a model.

    ``joints`` pairs each canonical joint of :data:`LEARNED_JOINTS` with the
    model's joint at that place (the twelve points are required; a girdle
    midpoint may be paired with, say, OpenPose's ``neck`` or ``mid_hip``).
    """

    network: str
    joints: tuple[tuple[str, str], ...]


@dataclass(frozen=True)
class Prior:
    """Plausibility knowledge used to rank near-end choices and infer hidden joints."""

    up: tuple[str, str]
    left: tuple[tuple[str, str], ...]
    hinges: tuple[Hinge, ...] = ()
    limits: tuple[Limit, ...] = ()
    twists: tuple[Twist, ...] = ()
    rest: Mapping[str, str] = field(default_factory=dict)
    #: Weight of the "camera above" view term: a segment's lower end is usually the farther one.
    view: float = 0.0
    #: The learned prior, when the model has one; its network's scores are added to the terms above.
    learned: Learned | None = None
    aligns: tuple[Align, ...] = ()
