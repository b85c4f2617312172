"""Bone maps: which bone of an armature follows which model segment, and what drives the root.

A :class:`BoneMap` ties a model's tree segments to bone names.  Each mapped bone
points along its segment (its y axis, Blender's bone axis), with its twist from a
second reference segment.  Segments left unmapped are still reconstructed: the
girdles (``shoulder_girdle``, ``pelvic_girdle``) usually have no bone of their
own in character rigs and serve only as twist references (the pelvic line turns
the root, the shoulder line twists the spine).  Bones between mapped ones keep
their rest rotation relative to their parent.

The *root drive* names a bone that belongs to no segment (``Hips``, Rigify's
``torso``): it is turned so that its rest frame built from the ``primary``
direction (the spine, ``hip_center -> shoulder_center``) and the ``secondary``
one (the pelvic line) matches the reconstructed frame, and its head follows
``joint``.  Without one, the first mapped bone of the hierarchy is the root (the
generated rig's ``pelvic_girdle``).

:func:`detect` finds a map from bone names with the patterns of rig families in
``rigmaps/*.json`` (data, not code).  Maps are saved as JSON presets:
``{"format": "photo_pose.bonemap", "model": ..., "family": ..., "bones": {segment:
bone}, "root": {"bone", "joint", "primary", "secondary"}}``.  Pure Python.
"""

from __future__ import annotations

import json
import os
import re
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources
from typing import Any, Mapping, Sequence

import numpy as np

from .. import jsonio
from ..errors import InputError
from ..model import Model

FORMAT = "photo_pose.bonemap"
RIGMAP_PACKAGE = __package__ + ".rigmaps"
#: Families in the order :func:`detect` tries them; ``common`` is the fallback.
FAMILIES = ("generated", "rigify_generated", "rigify_metarig", "mixamo")


@dataclass(frozen=True)
class RootDrive:
    """A bone outside the segments that follows the pelvis frame (see the module docstring)."""

    bone: str
    joint: str
    primary: tuple[str, str]
    secondary: tuple[str, str]


@dataclass(frozen=True)
class BoneMap:
    """Segment -> bone names for one model, plus the optional root drive."""

    model: str
    bones: Mapping[str, str]
    root: RootDrive | None = None
    family: str = "custom"

    def to_dict(self) -> dict[str, Any]:
        data: dict[str, Any] = {"format": FORMAT, "model": self.model, "family": self.family,
                                "bones": dict(self.bones)}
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
        bones = data.get("bones")
        if not isinstance(bones, dict) or not bones:
            raise InputError(f"{source}: 'bones' must map segment names to bone names")
        segments = {seg.name for seg in model.tree}
        for segment, bone in bones.items():
            if segment not in segments:
                raise InputError(f"{source}: model '{model.name}' has no segment '{segment}' "
                                 f"(segments: {', '.join(seg.name for seg in model.tree)})")
            if not isinstance(bone, str) or not bone.strip():
                raise InputError(f"{source}: segment '{segment}' needs a bone name, got {bone!r}")
        used: dict[str, str] = {}
        for segment, bone in bones.items():
            if bone in used:
                raise InputError(f"{source}: bone '{bone}' is mapped to both '{used[bone]}' and '{segment}'")
            used[bone] = segment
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
        return cls(model.name, dict(bones), drive, str(family))

    def save(self, path: str | os.PathLike[str]) -> None:
        with open(path, "w", encoding="utf-8") as f:
            json.dump(self.to_dict(), f, indent=2)
            f.write("\n")

    def all_bones(self) -> list[str]:
        """Every bone the map names (the root first)."""
        return ([self.root.bone] if self.root else []) + list(self.bones.values())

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
    the joints the root is the midpoint of (the pelvic line), ordered right -> left."""
    prior = model.prior
    primary = prior.up if prior is not None else (model.tree[0].a, model.tree[0].b)
    pair = model.midpoints.get(model.root)
    if pair is None:
        seg = next(s for s in model.tree if model.root in (s.a, s.b))
        pair = (seg.a, seg.b)
    if prior is not None:
        for right, left in prior.left:
            if {right, left} == set(pair):
                pair = (right, left)
    return RootDrive(bone, model.root, tuple(primary), tuple(pair))  # type: ignore[arg-type]


# ------------------------------------------------------------------ detection
@dataclass(frozen=True)
class Detection:
    """What :func:`detect` found: the map, its family, and segments it could not map."""

    map: BoneMap
    family: str
    unmapped: tuple[str, ...]          # segments expected to have a bone but none was found
    references: tuple[str, ...] = ()   # segments used only as twist references (no bone expected)
    notes: tuple[str, ...] = field(default=())

    def message(self) -> str:
        found = len(self.map.bones) + (1 if self.map.root else 0)
        text = f"{self.family}: {found} bone(s) mapped"
        if self.unmapped:
            text += f"; no bone found for {', '.join(self.unmapped)}"
        if self.references:
            text += f"; {', '.join(self.references)} only twist references"
        return text


@lru_cache(maxsize=None)
def family(name: str) -> dict[str, Any]:
    """The pattern data of rig family ``name`` (``rigmaps/<name>.json``)."""
    try:
        text = resources.files(RIGMAP_PACKAGE).joinpath(f"{name}.json").read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(f"no rig family '{name}'") from None
    return jsonio.loads(text, f"rigmaps/{name}.json")


def _strip(name: str, prefix: str | None) -> str:
    return re.sub(prefix, "", name) if prefix else name


def _from_family(model: Model, data: dict[str, Any], bones: Sequence[str]) -> BoneMap | None:
    prefix = data.get("prefix")
    stripped = {}
    for bone in bones:
        stripped.setdefault(_strip(bone, prefix), bone)
    if not all(sig in stripped for sig in data["signature"]):
        return None
    segments = {seg.name for seg in model.tree}
    mapped = {}
    for segment, candidates in data["bones"].items():
        if segment not in segments:
            continue
        hit = next((stripped[c] for c in candidates if c in stripped), None)
        if hit is not None:
            mapped[segment] = hit
    root = data.get("root")
    drive = default_root(model, stripped[root]) if root and root in stripped and model.prior else None
    return BoneMap(model.name, mapped, drive, data["name"])


_SIDES = (("left", re.compile(r"(?:^|(?<=[._\-\s:]))(left|l)(?=[._\-\s]|$)|left", re.I)),
          ("right", re.compile(r"(?:^|(?<=[._\-\s:]))(right|r)(?=[._\-\s]|$)|right", re.I)))


def side_and_word(name: str) -> tuple[str | None, str]:
    """``('left'|'right'|None, the rest in lower case without separators or digits)``:
    ``upper_arm.L``, ``UpperArm_L``, ``LeftUpperArm``, ``left_upper_arm``, ``L_UpperArm`` ..."""
    base = name.split(":")[-1]
    for side, pattern in _SIDES:
        match = pattern.search(base)
        if match:
            rest = base[:match.start()] + " " + base[match.end():]
            return side, re.sub(r"[^a-z]", "", rest.lower())
    return None, re.sub(r"[^a-z]", "", base.lower())


def _is_helper(name: str, helpers: Sequence[str]) -> bool:
    words = re.findall(r"[a-z]+", re.sub(r"([a-z])([A-Z])", r"\1 \2", name.split(":")[-1]).lower())
    return any(w in helpers for w in words)


def _common(model: Model, bones: Sequence[str], parents: Sequence[str | None]) -> BoneMap:
    data = family("common")
    helpers = data["helpers"]
    usable = [b for b in bones if not _is_helper(b, helpers)]
    depth = _depths(bones, parents)
    parsed = {b: side_and_word(b) for b in usable}
    segments = {seg.name for seg in model.tree}
    mapped: dict[str, str] = {}
    taken: set[str] = set()
    for part, words in data["parts"].items():
        for side in ("left", "right"):
            segment = f"{side}_{part}" if f"{side}_{part}" in segments else None
            if segment is None:
                segment = next((s for s in segments if s.startswith(side) and s.endswith(
                    {"upper_arm": "upper_arm", "forearm": "forearm", "thigh": "thigh", "foreleg": "foreleg"}[part])),
                    None)
            if segment is None:
                continue
            for word in words:
                hits = sorted((depth[b], b) for b, (s, w) in parsed.items() if s == side and w == word
                              and b not in taken)
                if hits:
                    mapped[segment] = hits[0][1]
                    taken.add(hits[0][1])
                    break
    root_bone = None
    for word in data["root"]:
        hits = sorted((depth[b], b) for b, (s, w) in parsed.items() if s is None and w == word and b not in taken)
        if hits:
            root_bone = hits[0][1]
            taken.add(root_bone)
            break
    if "spine" in segments:
        for word in data["spine"]:
            hits = sorted((depth[b], b) for b, (s, w) in parsed.items() if s is None and w == word
                          and b not in taken)
            if hits:
                mapped["spine"] = hits[0][1]
                break
    drive = default_root(model, root_bone) if root_bone and model.prior else None
    return BoneMap(model.name, mapped, drive, "common")


def _depths(bones: Sequence[str], parents: Sequence[str | None]) -> dict[str, int]:
    parent = dict(zip(bones, parents))
    out: dict[str, int] = {}
    for bone in bones:
        d, p, seen = 0, parent.get(bone), set()
        while p is not None and p not in seen:
            seen.add(p)
            d, p = d + 1, parent.get(p)
        out[bone] = d
    return out


def detect(model: Model, bones: Sequence[str], parents: Sequence[str | None] | None = None) -> Detection:
    """The bone map of an armature with bones ``bones`` (and their ``parents``' names).

    Tries the known families (the generated rig, a generated Rigify rig, the Rigify
    / Blender human metarig, Mixamo), then common naming; the family mapping most
    segments wins.  Segments a family expects a bone for but that none was found
    for are listed in ``unmapped``.
    """
    parents = list(parents) if parents is not None else [None] * len(bones)
    if len(parents) != len(bones):
        raise InputError("detect: one parent per bone")
    candidates = []
    for name in FAMILIES:
        found = _from_family(model, family(name), bones)
        if found is not None:
            candidates.append(found)
    candidates.append(_common(model, bones, parents))
    best = max(candidates, key=lambda m: (len(m.bones) + (m.root is not None), -candidates.index(m)))
    data = family(best.family)
    references = tuple(r for r in data.get("references", []) if any(s.name == r for s in model.tree))
    expected = [seg.name for seg in model.tree if seg.name not in references]
    unmapped = tuple(s for s in expected if s not in best.bones)
    notes = () if best.root is not None or best.family == "generated" else ("no root bone found",)
    return Detection(best, best.family, unmapped, references, notes)


# ------------------------------------------------------------------ lengths from a rig
def rest_joints(model: Model, bone_map: BoneMap, heads: Mapping[str, np.ndarray],
                tails: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Rest positions of the model's joints read from mapped bones (armature space).

    A segment's bone gives its ``a`` joint (head) and its ``b`` joint (tail); a
    midpoint is the middle of its pair; a joint no mapped bone reaches is left out.
    """
    out: dict[str, np.ndarray] = {}
    for seg in model.tree:
        bone = bone_map.bones.get(seg.name)
        if bone is None or seg.a in model.midpoints or seg.b in model.midpoints:
            continue
        out.setdefault(seg.a, np.asarray(heads[bone], float))
    for seg in model.tree:
        bone = bone_map.bones.get(seg.name)
        if bone is None or seg.b in model.midpoints:
            continue
        out.setdefault(seg.b, np.asarray(tails[bone], float))
    changed = True
    while changed:
        changed = False
        for m, (p, q) in model.midpoints.items():
            if m not in out and p in out and q in out:
                out[m] = (out[p] + out[q]) / 2
                changed = True
    return out


def rig_lengths(model: Model, joints: Mapping[str, np.ndarray]) -> tuple[dict[str, float], float]:
    """Relative lengths of the tree segments whose joints the rig locates, in the model's units,
    and the rig units per model unit.

    The rig's lengths are scaled so that, over the segments measured, they sum to
    the model's own: the model keeps its units and height, the proportions become
    the rig's.  Segments the rig does not locate keep the model's length.
    """
    measured = {seg.name: float(np.linalg.norm(joints[seg.b] - joints[seg.a])) for seg in model.tree
                if seg.a in joints and seg.b in joints}
    measured = {k: v for k, v in measured.items() if v > 0}
    if not measured:
        raise InputError("the bone map locates no segment's two joints: lengths cannot be read from the rig")
    preset = {seg.name: seg.length for seg in model.tree}
    rig_per_unit = sum(measured.values()) / sum(preset[k] for k in measured)
    return {k: v / rig_per_unit for k, v in measured.items()}, rig_per_unit
