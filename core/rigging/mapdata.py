"""The bone-map data type: :class:`BoneMap` (part -> bone names, chains, the root drive), its JSON
presets and their validation against a model.

What a map means (which bone follows which segment, what the root drive turns) is told in
:mod:`core.rigging.bonemap`, which re-exports every name here.  Presets are JSON files:
``{"format": "photo_pose.bonemap", "model": ..., "family": ..., "bones": {segment:
bone}, "root": {"bone", "joint", "primary", "secondary"}}``; :meth:`BoneMap.from_dict` and
:func:`load` refuse a bad one naming its source and the culprit.  :func:`default_root` is a
model's root drive for a bone.  Pure Python; imports :mod:`core.errors`, :mod:`core.jsonio`,
:mod:`core.model` and :mod:`.body` only.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

from .. import jsonio
from ..errors import InputError
from ..model import Model
from . import body

FORMAT = "photo_pose.bonemap"


@dataclass(frozen=True)
class RootDrive:
    """A bone outside the segments that follows the pelvis frame (see :mod:`core.rigging.bonemap`)."""

    bone: str
    joint: str
    primary: tuple[str, str]
    secondary: tuple[str, str]


@dataclass(frozen=True)
class BoneMap:
    """Part (a segment, or a human part of :mod:`core.rigging.body`) -> bone names for one model,
    plus the optional root drive.  ``chains`` holds, for a part several bones follow (a spine of
    three bones), the bones after the first, each a child of the one before."""

    model: str
    bones: Mapping[str, str]
    root: RootDrive | None = None
    family: str = "custom"
    chains: Mapping[str, tuple[str, ...]] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        data: dict[str, Any] = {"format": FORMAT, "model": self.model, "family": self.family,
                                "bones": {part: [bone, *self.chains[part]] if self.chains.get(part) else bone
                                          for part, bone in self.bones.items()}}
        if self.root is not None:
            data["root"] = {"bone": self.root.bone, "joint": self.root.joint,
                            "primary": list(self.root.primary), "secondary": list(self.root.secondary)}
        return data

    @classmethod
    def from_dict(cls, data: Any, model: Model, source: str = "<bone map>") -> "BoneMap":
        """Validate ``data`` against ``model``; every error names ``source`` and the culprit."""
        if not isinstance(data, dict):
            raise InputError(f"{source}: a bone map must be a JSON object")
        if data.get("format", FORMAT) != FORMAT:
            raise InputError(f"{source}: 'format' must be '{FORMAT}', not {data.get('format')!r}")
        name = data.get("model", model.name)
        if name != model.name:
            raise InputError(f"{source}: the map is for model '{name}', not '{model.name}'")
        given = data.get("bones")
        if not isinstance(given, dict) or not given:
            raise InputError(f"{source}: 'bones' must map segment or part names to bone names")
        parts = body.body(model).parts
        bones: dict[str, str] = {}
        chains: dict[str, tuple[str, ...]] = {}
        used: dict[str, str] = {}
        for part, value in given.items():
            if part not in parts:
                raise InputError(f"{source}: model '{model.name}' has no segment or part '{part}' "
                                 f"(it has: {', '.join(parts)})")
            names = value if isinstance(value, list) else [value]
            if not names or not all(isinstance(b, str) and b.strip() for b in names):
                raise InputError(f"{source}: '{part}' needs a bone name or a list of bone names, got {value!r}")
            if len(names) > 1 and part not in body.CHAINS:
                raise InputError(f"{source}: only {' and '.join(body.CHAINS)} may be followed by several bones, "
                                 f"not '{part}'")
            for bone in names:
                if bone in used:
                    raise InputError(f"{source}: bone '{bone}' is mapped to both '{used[bone]}' and '{part}'")
                used[bone] = part
            bones[part] = names[0]
            if len(names) > 1:
                chains[part] = tuple(names[1:])
        root = data.get("root")
        drive = None
        if root is not None:
            if not isinstance(root, dict) or not isinstance(root.get("bone"), str) or not root["bone"]:
                raise InputError(f"{source}: 'root' must be an object with a 'bone' name")
            if root["bone"] in used:
                raise InputError(f"{source}: root bone '{root['bone']}' is also mapped to segment "
                                 f"'{used[root['bone']]}'")
            default = default_root(model, root["bone"])
            joint = root.get("joint", default.joint)
            primary = tuple(root.get("primary", default.primary))
            secondary = tuple(root.get("secondary", default.secondary))
            for what, names in (("joint", [joint]), ("primary", primary), ("secondary", secondary)):
                if what != "joint" and len(names) != 2:
                    raise InputError(f"{source}: root '{what}' must name two joints")
                for joint_name in names:
                    if joint_name not in model.joints:
                        raise InputError(f"{source}: root {what} names unknown joint {joint_name!r}")
            drive = RootDrive(root["bone"], joint, primary, secondary)  # type: ignore[arg-type]
        family = data.get("family", "custom")
        return cls(model.name, bones, drive, str(family), chains)

    def save(self, path: str | os.PathLike[str]) -> None:
        with open(path, "w", encoding="utf-8") as f:
            json.dump(self.to_dict(), f, indent=2)
            f.write("\n")

    def all_bones(self) -> list[str]:
        """Every bone the map names (the root first, then each part's bones in chain order)."""
        out = [self.root.bone] if self.root else []
        for part, bone in self.bones.items():
            out += [bone, *self.chains.get(part, ())]
        return out

    def bones_of(self, part: str) -> tuple[str, ...]:
        """The bones following ``part`` (empty when unmapped)."""
        first = self.bones.get(part)
        return () if first is None else (first, *self.chains.get(part, ()))

    def check_bones(self, bone_names: Sequence[str], rig: str) -> None:
        """Refuse a map naming bones the armature does not have, listing every one."""
        have = set(bone_names)
        missing = [b for b in self.all_bones() if b not in have]
        if missing:
            raise InputError(f"armature '{rig}' has no bone {', '.join(repr(b) for b in missing)} "
                             f"named by the bone map")


def load(path: str | os.PathLike[str], model: Model) -> BoneMap:
    """A map from a JSON file (errors name the file)."""
    return BoneMap.from_dict(jsonio.load(path), model, source=str(path))


def default_root(model: Model, bone: str) -> RootDrive:
    """The root drive of ``model``: the root joint, the prior's up direction, and the line through
    the joints the root is the midpoint of, or that hang from it (the pelvic line), ordered
    right -> left."""
    prior = model.prior
    primary = prior.up if prior is not None else (model.tree[0].a, model.tree[0].b)
    pair = model.midpoints.get(model.root)
    if pair is None and prior is not None:
        # a root the layout observes (OpenPose's mid_hip): the left pair hanging from it
        touching = {s.b if s.a == model.root else s.a for s in model.tree if model.root in (s.a, s.b)}
        pair = next((p for p in prior.left if set(p) <= touching), None)
    if pair is None:
        seg = next(s for s in model.tree if model.root in (s.a, s.b))
        pair = (seg.a, seg.b)
    if prior is not None:
        for right, left in prior.left:
            if {right, left} == set(pair):
                pair = (right, left)
    return RootDrive(bone, model.root, tuple(primary), tuple(pair))  # type: ignore[arg-type]
