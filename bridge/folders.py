# SPDX-License-Identifier: GPL-3.0-or-later
"""The last folder each kind of file was opened from or saved to (photos, keypoints, models, bone
maps, exports), so a file browser starts there instead of the home folder.  Kept across sessions
in ``folders.json`` in the extension's user folder (``bpy.utils.extension_path_user``), never in
the extension's own folder.
"""

from __future__ import annotations

import json
import os

import bpy

from ..core import outputs

PACKAGE = __package__.rpartition(".")[0]
KINDS = ("photos", "keypoints", "models", "maps", "exports")


def _store() -> str:
    return os.path.join(bpy.utils.extension_path_user(PACKAGE, create=True), "folders.json")


def _read() -> dict[str, str]:
    try:
        with open(_store(), encoding="utf-8") as handle:
            data = json.load(handle)
    except (OSError, ValueError):
        return {}
    return {k: v for k, v in data.items() if k in KINDS and isinstance(v, str)} if isinstance(data, dict) else {}


def last(kind: str) -> str | None:
    """The folder ``kind`` was last used from, when it still exists."""
    folder = _read().get(kind)
    return folder if folder and os.path.isdir(folder) else None


def remember(kind: str, path: str) -> None:
    """``path`` (a file or a folder) was just used for ``kind``: its folder is where the next file
    browser of that kind starts.  A store that cannot be written is left as it is."""
    folder = path if os.path.isdir(path) else os.path.dirname(os.path.abspath(path))
    data = _read()
    if data.get(kind) == folder:
        return
    data[kind] = folder
    store = _store()
    temp = outputs.temporary(store)
    try:
        with open(temp, "w", encoding="utf-8") as handle:
            json.dump(data, handle, indent=1)
        os.replace(temp, store)
    except OSError:
        if os.path.lexists(temp):
            os.remove(temp)


def start_in(operator, kind: str, default_name: str = "") -> None:
    """Point a file browser operator's ``filepath`` at the last folder of ``kind`` (keeping a file
    name it already has, else ``default_name``) before its ``invoke`` opens the browser."""
    folder = last(kind)
    if folder is None:
        return
    name = os.path.basename(operator.filepath) if operator.filepath else default_name
    operator.filepath = os.path.join(folder, name)
