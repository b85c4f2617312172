"""The bundled presets (``presets/*.json``) by name, and models from JSON files by path."""

from __future__ import annotations

import os
from functools import lru_cache
from importlib import resources

from .. import jsonio
from ..errors import ModelError
from .skeleton import Model

PRESET_PACKAGE = __package__ + ".presets"


@lru_cache(maxsize=1)
def _preset_tuple() -> tuple[str, ...]:
    folder = resources.files(PRESET_PACKAGE)
    return tuple(sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".json")))


def preset_names() -> list[str]:
    """Names of the bundled presets."""
    return list(_preset_tuple())


@lru_cache(maxsize=None)
def _preset(name: str) -> Model:
    """A bundled preset, parsed once (models are immutable)."""
    resource = resources.files(PRESET_PACKAGE) / f"{name}.json"
    return Model.from_dict(jsonio.loads(resource.read_text(encoding="utf-8"), f"preset {name}"), source=name)


def load_model(name_or_path: str | os.PathLike[str]) -> Model:
    """A bundled preset by name, or a model JSON file by path."""
    text_name = os.fspath(name_or_path)
    if text_name in preset_names():
        return _preset(text_name)
    if not os.path.exists(text_name):
        raise ModelError(f"unknown model '{text_name}': not a preset ({', '.join(preset_names())}) "
                         "and no such file")
    return Model.from_dict(jsonio.load(text_name), source=text_name)
