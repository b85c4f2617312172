"""Skeleton models: named joints, segments with relative lengths, a kinematic tree.

A model has *observed* joints (the ones located in the photo), optional
*midpoint* joints defined as the midpoint of two other joints (Taylor's spine
runs between the midpoints of the shoulder and pelvic girdles), and segments
between joints.  The non-closing segments, together with the midpoint
definitions and the root, must determine every joint's depth exactly once: a
kinematic tree.  Extra segments that close a loop must be declared
``"closing": true``; the solver does not use them to build the pose but
constraints can (the closed chain of the paper's Figure 10).

Models load from and save to JSON (:mod:`.schema`); presets by name come from :mod:`.library`.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np

from .. import jsonio
from ..errors import ModelError
from . import schema
from .parts import Prior, Segment


@dataclass(frozen=True, eq=False)
class Model:
    """A validated skeleton model.  Build with :meth:`from_dict` or :func:`load_model`."""

    name: str
    observed: tuple[str, ...]
    midpoints: Mapping[str, tuple[str, str]]
    segments: tuple[Segment, ...]
    root: str
    height: float | None = None
    source: str = ""
    description: str = ""
    prior: Prior | None = None

    # Derived arrays, filled in by __post_init__.
    joints: tuple[str, ...] = field(init=False)
    tree: tuple[Segment, ...] = field(init=False)
    closing: tuple[Segment, ...] = field(init=False)
    seg_a: np.ndarray = field(init=False, repr=False)
    seg_b: np.ndarray = field(init=False, repr=False)
    lengths: np.ndarray = field(init=False, repr=False)
    scale_mask: np.ndarray = field(init=False, repr=False)
    image_matrix: np.ndarray = field(init=False, repr=False)
    depth_matrix: np.ndarray = field(init=False, repr=False)
    incidence: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        joints = tuple(self.observed) + tuple(self.midpoints)
        tree = tuple(s for s in self.segments if not s.closing)
        index = {name: i for i, name in enumerate(joints)}
        setter = object.__setattr__
        setter(self, "joints", joints)
        setter(self, "tree", tree)
        setter(self, "closing", tuple(s for s in self.segments if s.closing))
        setter(self, "seg_a", np.array([index[s.a] for s in tree], dtype=np.intp))
        setter(self, "seg_b", np.array([index[s.b] for s in tree], dtype=np.intp))
        setter(self, "lengths", np.array([s.length for s in tree], dtype=float))
        setter(self, "scale_mask", np.array([s.scale for s in tree], dtype=bool))
        setter(self, "image_matrix", _image_matrix(self.observed, self.midpoints))
        setter(self, "depth_matrix", _depth_matrix(joints, self.midpoints, tree, self.root))
        incidence = np.zeros((len(tree), len(joints)))
        incidence[np.arange(len(tree)), self.seg_b] += 1.0
        incidence[np.arange(len(tree)), self.seg_a] -= 1.0
        setter(self, "incidence", incidence)  # (S, J): segment vectors b - a
        for array in (self.seg_a, self.seg_b, self.lengths, self.scale_mask, self.image_matrix, self.depth_matrix,
                      self.incidence):
            array.flags.writeable = False

    # ----------------------------------------------------------------- lookups
    @property
    def figure_height(self) -> float:
        """The relative height, or the sum of the segment lengths for a model without one."""
        return self.height if self.height is not None else float(sum(s.length for s in self.segments))

    def joint_index(self, name: str) -> int:
        try:
            return self.joints.index(name)
        except ValueError:
            raise ModelError(f"model '{self.name}' has no joint '{name}'") from None

    def segment(self, name: str) -> Segment:
        for seg in self.segments:
            if seg.name == name:
                return seg
        raise ModelError(f"model '{self.name}' has no segment '{name}'")

    def tree_index(self, name: str) -> int:
        for i, seg in enumerate(self.tree):
            if seg.name == name:
                return i
        self.segment(name)  # raises for unknown names
        raise ModelError(f"segment '{name}' closes a loop; it has no near end of its own")

    def with_lengths(self, lengths: Mapping[str, float]) -> "Model":
        """A copy with some segment lengths replaced (names checked)."""
        data = self.to_dict()
        known = {s["name"] for s in data["segments"]}
        unknown = sorted(set(lengths) - known)
        if unknown:
            raise ModelError(f"model '{self.name}' has no segment {', '.join(map(repr, unknown))}")
        for seg in data["segments"]:
            if seg["name"] in lengths:
                seg["length"] = lengths[seg["name"]]
        return Model.from_dict(data, source=f"{self.name} (lengths changed)")

    # --------------------------------------------------------------- JSON I/O
    def to_dict(self) -> dict[str, Any]:
        return schema.to_dict(self)

    @classmethod
    def from_dict(cls, data: Any, source: str = "<model>") -> "Model":
        return cls(**schema.parse_fields(data, source))

    def save(self, path: str | os.PathLike[str]) -> None:
        with open(path, "w", encoding="utf-8") as handle:
            handle.write(jsonio.dumps(self.to_dict()) + "\n")


# ---------------------------------------------------------------- matrices
def _image_matrix(observed: Sequence[str], midpoints: Mapping[str, tuple[str, str]]) -> np.ndarray:
    """(J, n_observed) matrix taking observed image points to every joint's image point."""
    n = len(observed)
    rows: dict[str, np.ndarray] = {}
    for i, name in enumerate(observed):
        row = np.zeros(n)
        row[i] = 1.0
        rows[name] = row

    def resolve(name: str) -> np.ndarray:
        if name not in rows:
            p, q = midpoints[name]
            rows[name] = 0.5 * (resolve(p) + resolve(q))
        return rows[name]

    return np.array([rows[j] if j in rows else resolve(j) for j in list(observed) + list(midpoints)])


def _depth_matrix(joints: Sequence[str], midpoints: Mapping[str, tuple[str, str]],
                  tree: Sequence[Segment], root: str) -> np.ndarray:
    """(J, S) matrix taking per-segment depth differences ``z_b - z_a`` to joint depths.

    Rows of the square system: ``z_root = 0``, ``z_m = (z_p + z_q) / 2`` for each
    midpoint, and ``z_b - z_a = dz`` for each tree segment.
    """
    index = {name: i for i, name in enumerate(joints)}
    n = len(joints)
    system = np.zeros((n, n))
    system[0, index[root]] = 1.0
    for k, (m, (p, q)) in enumerate(midpoints.items(), start=1):
        system[k, index[m]] += 1.0
        system[k, index[p]] -= 0.5
        system[k, index[q]] -= 0.5
    first = 1 + len(midpoints)
    for k, seg in enumerate(tree):
        system[first + k, index[seg.b]] += 1.0
        system[first + k, index[seg.a]] -= 1.0
    inverse = np.linalg.inv(system)
    return np.ascontiguousarray(inverse[:, first:])
