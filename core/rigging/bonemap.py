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
from . import body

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


# ------------------------------------------------------------------ detection
@dataclass(frozen=True)
class Detection:
    """What :func:`detect` found: the map, its family, and the parts it could not map."""

    map: BoneMap
    family: str
    unmapped: tuple[str, ...]          # parts expected to have a bone but none was found
    references: tuple[str, ...] = ()   # segments used only as directions of others (no bone expected)
    notes: tuple[str, ...] = field(default=())
    at_rest: tuple[str, ...] = ()      # mapped parts without keypoints: their bones stay at rest
    rest_why: str = ""                 # why they have none ("no hand keypoints; ...")

    def message(self) -> str:
        found = len(self.map.all_bones())
        text = f"{self.family}: {found} bone(s) mapped"
        if self.unmapped:
            text += f"; no bone found for {', '.join(self.unmapped)}"
        if self.at_rest:
            text += f"; {', '.join(self.at_rest)} kept at rest ({self.rest_why or 'no keypoints'})"
        for note in self.notes:
            text += f"; {note}"
        if self.references:
            shown = self.references if len(self.references) <= 4 else self.references[:3] + (
                f"{len(self.references) - 3} more",)
            text += f"; {', '.join(shown)} only reference directions"
        return text

    def limbs_mapped(self, model: Model) -> bool:
        """Every limb (and the spine) has a bone: enough to pose a character."""
        return all(p in self.map.bones for p in body.limbs(model))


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
    parts = body.body(model).parts
    mapped: dict[str, str] = {}
    chains: dict[str, tuple[str, ...]] = {}
    taken: set[str] = set()
    root = data.get("root")
    if root and root in stripped:
        taken.add(stripped[root])
    candidates = dict(data.get("bones", {}))
    if data.get("by_name"):
        for part in parts:
            candidates.setdefault(part, [part])
    for part, options in candidates.items():
        if part not in parts:
            continue
        for option in options:
            names = option if isinstance(option, list) else [option]
            found: list[str] = []
            for name in names:          # a chain: the bones present, in order, up to the first missing
                if name not in stripped or stripped[name] in taken:
                    break
                found.append(stripped[name])
            if found:
                mapped[part] = found[0]
                if len(found) > 1 and part in body.CHAINS:
                    chains[part] = tuple(found[1:])
                taken.update(found if part in body.CHAINS else found[:1])
                break
    drive = default_root(model, stripped[root]) if root and root in stripped and model.prior else None
    return BoneMap(model.name, mapped, drive, data["name"], chains)


def family_map(model: Model, name: str, bones: Sequence[str]) -> BoneMap | None:
    """The map rig family ``name`` gives an armature with ``bones`` (None: not that family)."""
    return _from_family(model, family(name), bones)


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
    """Common naming: a side token plus a body-part word (``rigmaps/common.json``); sided parts
    are ``left_<part>`` / ``right_<part>`` of the model, unsided ones its ``spine`` and ``head``
    (a neck bone found too makes the head a neck-and-head chain)."""
    data = family("common")
    helpers = data["helpers"]
    usable = [b for b in bones if not _is_helper(b, helpers)]
    depth = _depths(bones, parents)
    parsed = {b: side_and_word(b) for b in usable}
    parts = body.body(model).parts
    mapped: dict[str, str] = {}
    chains: dict[str, tuple[str, ...]] = {}
    taken: set[str] = set()

    def find(side: str | None, words: Sequence[str]) -> str | None:
        for word in words:
            hits = sorted((depth[b], b) for b, (s, w) in parsed.items() if s == side and w == word and b not in taken)
            if hits:
                taken.add(hits[0][1])
                return hits[0][1]
        return None

    root_bone = find(None, data["root"])
    for part, words in data["parts"].items():
        for side in ("left", "right"):
            if f"{side}_{part}" in parts:
                hit = find(side, words)
                if hit is not None:
                    mapped[f"{side}_{part}"] = hit
    for part in ("spine", "head"):
        if part in parts:
            hit = find(None, data[part])
            if hit is not None:
                mapped[part] = hit
    neck = find(None, data["neck"]) if "head" in mapped else None
    if neck is not None:   # the neck leads the head chain when the head hangs from it
        parent = dict(zip(bones, parents))
        if parent.get(mapped["head"]) == neck:
            mapped["head"], chains["head"] = neck, (mapped["head"],)
    drive = default_root(model, root_bone) if root_bone and model.prior else None
    return BoneMap(model.name, mapped, drive, "common", chains)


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
    parts wins.  Parts expected to have a bone (:func:`core.rigging.body.expected`) that
    none was found for are listed in ``unmapped``.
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
    best = max(candidates, key=lambda m: (len(m.all_bones()), -candidates.index(m)))
    data = family(best.family)
    kept = tuple(p for p in data.get("kept", []) if p in body.body(model).parts)
    expected = tuple(p for p in body.expected(model, data.get("references", [])) if p not in kept)
    references = tuple(p for p in body.body(model).parts
                       if p not in expected and p not in best.bones and body.body(model).parts[p].kind == body.POINT)
    unmapped = tuple(p for p in expected if p not in best.bones)
    parts = body.body(model).parts
    at_rest = tuple(p for p in best.bones if parts[p].kind == body.REST)
    why = "; ".join(sorted({parts[p].why for p in at_rest if parts[p].why}))
    notes = () if best.root is not None or best.family == "generated" else ("no root bone found",)
    if kept:
        notes += (f"{', '.join(kept)} kept at rest: {data.get('kept_why', 'this rig family drives them otherwise')}",)
    return Detection(best, best.family, unmapped, references, notes, at_rest, why)


# ------------------------------------------------------------------ the rig's rest joints and size
def rest_joints(model: Model, bone_map: BoneMap, heads: Mapping[str, np.ndarray],
                tails: Mapping[str, np.ndarray], at_rest: bool = True) -> dict[str, np.ndarray]:
    """Rest positions of the model's joints read from mapped bones (armature space).

    A segment's bones give its ``a`` joint (the first bone's head) and its ``b`` joint (the
    last bone's tail); then a foot's bones give the ankle (head) and the toe keypoint (the toe
    bone's tail, else the foot bone's); a midpoint is the middle of its pair, and so is a human
    layout's observed hip centre (``mid_hip``: a spine bone starting above the pelvis, as Rigify's
    ``spine.001`` does, does not place it) and, ``at_rest``, its observed shoulder centre
    (``neck``: a rig's spine may end above the shoulders).  Read from a posed rig (not
    ``at_rest``), the root joint is the root bone's head and the shoulder centre where the spine
    ends, as posing put them.  A joint no mapped bone reaches is left out.
    """
    out: dict[str, np.ndarray] = {}
    parts = body.body(model).parts
    segments = {seg.name for seg in model.tree}
    points = [(name, parts[name]) for name in bone_map.bones if name in segments and parts[name].kind == body.POINT]
    for name, part in points:
        if part.a not in model.midpoints and part.b not in model.midpoints:
            out.setdefault(part.a, np.asarray(heads[bone_map.bones[name]], float))
    for name, part in points:
        if part.b not in model.midpoints:
            out.setdefault(part.b, np.asarray(tails[bone_map.bones_of(name)[-1]], float))
    for side in body.SIDES:
        foot = parts.get(f"{side}_foot")
        if foot is None or foot.kind != body.FRAME or f"{side}_foot" not in bone_map.bones:
            continue
        out.setdefault(foot.a, np.asarray(heads[bone_map.bones[f"{side}_foot"]], float))
        tip = bone_map.bones.get(f"{side}_toes", bone_map.bones[f"{side}_foot"])
        out.setdefault(foot.b, np.asarray(tails[tip], float))
    roles = body.body(model).roles
    centres = [("hip_center", ("right_hip", "left_hip"))]
    if at_rest:
        centres.append(("shoulder_center", ("right_shoulder", "left_shoulder")))
    elif bone_map.root is not None and bone_map.root.bone in heads:   # posed: the root bone carries it
        out[bone_map.root.joint] = np.asarray(heads[bone_map.root.bone], float)
        centres = [c for c in centres if roles.get(c[0]) != bone_map.root.joint]
    for centre, (right, left) in centres:
        if centre in roles and roles[centre] not in model.midpoints and roles[right] in out and roles[left] in out:
            out[roles[centre]] = (out[roles[right]] + out[roles[left]]) / 2
    changed = True
    while changed:
        changed = False
        for m, (p, q) in model.midpoints.items():
            if m not in out and p in out and q in out:
                out[m] = (out[p] + out[q]) / 2
                changed = True
    return out


def rig_scale(model: Model, joints: Mapping[str, np.ndarray]) -> float:
    """The rig's units per model unit: the median, over the segments whose two joints the rig
    locates, of the rig's length over the model's.  The reconstruction keeps the model's
    (human) proportions; this only sizes the photo so that the character stands in register:
    a rig with human proportions lands every joint on its marker, one with shorter legs keeps
    its torso and arms there."""
    ratios = [float(np.linalg.norm(joints[seg.b] - joints[seg.a])) / seg.length for seg in model.tree
              if seg.a in joints and seg.b in joints]
    ratios = [r for r in ratios if r > 0]
    if not ratios:
        raise InputError("the bone map locates no segment's two joints: the rig's size cannot be read")
    return float(np.median(ratios))
