"""Keypoint layouts (``core/keypoints/formats/*.json``) and their maps onto models.

A layout file names a detector's keypoints in its order, the format that
writes them, the native preset, and per target preset a map
``{model joint: layout keypoint}``.  Optional ``derived`` keypoints are the
midpoints of others (``{"neck": ["left_shoulder", "right_shoulder"]}``; their
confidence is the lowest of theirs) and may be named by the maps like any
keypoint.  Mapping is data: to support another model, add a map to the
layout's file.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from typing import Any, Mapping

import numpy as np

from .. import jsonio
from ..errors import InputError, PhotoPoseError
from ..model import Model, load_model, preset_names

_PACKAGE = __package__


@dataclass(frozen=True)
class Layout:
    """A detector's keypoints in order and its maps onto presets."""

    name: str
    title: str
    format: str
    native: str
    keypoints: tuple[str, ...]
    maps: Mapping[str, Mapping[str, str]]
    derived: Mapping[str, tuple[str, ...]] = None  # type: ignore[assignment]

    @property
    def columns(self) -> tuple[str, ...]:
        """The keypoints then the derived ones: the columns :func:`with_derived` gives."""
        return self.keypoints + tuple(self.derived or ())


def with_derived(layout: Layout, raw: np.ndarray) -> np.ndarray:
    """``(F, K, 3)`` keypoints with the layout's derived midpoints appended as columns (NaN if any part is)."""
    if not layout.derived:
        return raw
    where = {k: i for i, k in enumerate(layout.keypoints)}
    extra = [np.concatenate([raw[:, [where[p] for p in parts], :2].mean(axis=1),
                             raw[:, [where[p] for p in parts], 2].min(axis=1)[:, None]], axis=1)
             for parts in layout.derived.values()]
    return np.concatenate([raw, np.stack(extra, axis=1)], axis=1)


def _parse(data: Any, source: str) -> Layout:
    if not isinstance(data, dict):
        raise InputError(f"{source}: a layout must be a JSON object")
    keypoints = data.get("keypoints")
    if not isinstance(keypoints, list) or not all(isinstance(k, str) for k in keypoints) \
            or len(set(keypoints)) != len(keypoints) or not keypoints:
        raise InputError(f"{source}: 'keypoints' must be a list of distinct names")
    derived = data.get("derived", {})
    if not isinstance(derived, dict) or not all(
            isinstance(parts, list) and len(parts) >= 2 and all(p in keypoints for p in parts)
            and name not in keypoints for name, parts in derived.items()):
        raise InputError(f"{source}: 'derived' must map new names to lists of two or more of its keypoints")
    columns = list(keypoints) + list(derived)
    maps = data.get("maps")
    if not isinstance(maps, dict):
        raise InputError(f"{source}: 'maps' must be an object {{preset: {{joint: keypoint}}}}")
    for target, joint_map in maps.items():
        if not isinstance(joint_map, dict):
            raise InputError(f"{source}: map '{target}' must be an object {{joint: keypoint}}")
        for joint, keypoint in joint_map.items():
            if keypoint not in columns:
                raise InputError(f"{source}: map '{target}': joint '{joint}' names unknown keypoint {keypoint!r}")
    for key in ("name", "title", "format", "native"):
        if not isinstance(data.get(key), str):
            raise InputError(f"{source}: '{key}' must be a string")
    return Layout(data["name"], data["title"], data["format"], data["native"], tuple(keypoints),
                  {t: dict(m) for t, m in maps.items()}, {n: tuple(p) for n, p in derived.items()})


@lru_cache(maxsize=None)
def layout(name: str) -> Layout:
    """The bundled layout ``core/keypoints/formats/<name>.json`` (read once)."""
    resource = resources.files(_PACKAGE) / "formats" / f"{name}.json"
    return _parse(jsonio.loads(resource.read_text(encoding="utf-8"), f"formats/{name}.json"),
                  f"formats/{name}.json")


@lru_cache(maxsize=1)
def layout_names() -> tuple[str, ...]:
    folder = resources.files(_PACKAGE) / "formats"
    return tuple(sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".json")))


def model_layout(model: Model) -> Layout:
    """A layout whose keypoints are ``model``'s observed joints (plain CSV, tracks)."""
    identity = {j: j for j in model.observed}
    return Layout(f"joints of '{model.name}'", f"joints of model '{model.name}'", "csv", model.name,
                  tuple(model.observed), {model.name: identity})


def resolve_model(model: Model | str | os.PathLike | None, native: str) -> Model:
    """The target model: ``None`` -> ``native``, a preset name or model file, or a Model."""
    if model is None:
        return load_model(native)
    if isinstance(model, Model):
        return model
    if isinstance(model, (str, os.PathLike)):
        return load_model(model)
    raise InputError(f"model must be a preset name, a model file or a Model, got {model!r}"[:200])


def _is_preset(model: Model) -> bool:
    """A preset, or a copy of one with the same observed joints (lengths may differ)."""
    if model.name not in preset_names():
        return False
    try:
        return set(load_model(model.name).observed) == set(model.observed)
    except PhotoPoseError:
        return False


def joint_map(layout: Layout, model: Model) -> dict[str, str]:
    """``{model joint: layout keypoint}``: the layout's map for a preset, identical names otherwise."""
    if _is_preset(model):
        if model.name not in layout.maps:
            raise InputError(f"{layout.title} keypoints have no map onto model '{model.name}' "
                             f"(maps: {', '.join(sorted(layout.maps))}); add one to "
                             f"core/keypoints/formats/{layout.name}.json or use one of those models")
        return dict(layout.maps[model.name])
    matched = {j: j for j in model.observed if j in layout.keypoints}
    if not matched:
        raise InputError(f"model '{model.name}' shares no joint name with the {layout.title} keypoints "
                         f"({', '.join(layout.keypoints)})")
    return matched


def map_indices(layout: Layout, model: Model) -> np.ndarray:
    """Per observed joint of ``model``, the layout keypoint index it takes, -1 for none."""
    mapping = joint_map(layout, model)
    where = {k: i for i, k in enumerate(layout.columns)}
    return np.array([where[mapping[j]] if j in mapping else -1 for j in model.observed], dtype=np.intp)
