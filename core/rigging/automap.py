"""Auto-Map: the :class:`~core.rigging.mapdata.BoneMap` of an armature found from its bone names.

:func:`detect` tries the patterns of the rig families in ``rigmaps/*.json`` (data, not code:
:data:`FAMILIES`, read by :func:`family`), then common naming (a side token plus a body-part
word, :func:`side_and_word`); the family mapping most parts wins, and the :class:`Detection`
lists what it could not map.  Re-exported by :mod:`core.rigging.bonemap`.  Pure Python; imports
:mod:`core.errors`, :mod:`core.jsonio`, :mod:`core.model`, :mod:`.body` and :mod:`.mapdata` only.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources
from typing import Any, Sequence

from .. import jsonio
from ..errors import InputError
from ..model import Model
from . import body
from .mapdata import BoneMap, default_root

RIGMAP_PACKAGE = __package__ + ".rigmaps"
#: Families in the order :func:`detect` tries them; ``common`` is the fallback.
FAMILIES = ("generated", "rigify_generated", "rigify_metarig", "mixamo")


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
