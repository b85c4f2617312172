"""MediaPipe Pose files: CSV or JSON (:mod:`.mediapipe_csv`, :mod:`.mediapipe_json`); the
landmarks' names and the normalised-to-pixel conversion are in :mod:`.mediapipe_landmarks`."""

from __future__ import annotations

from typing import Any

from . import mediapipe_csv, mediapipe_json
from .files import extension, read_text
from .raw import FileResult


def read(path: str, doc: Any, frame: int, image_size: tuple[int, int] | None) -> FileResult:
    """A MediaPipe file: CSV by its ``.csv`` extension (or, without ``.json``, by content), else JSON."""
    if doc is None:
        ext = extension(path)
        if ext == ".csv" or (ext != ".json" and read_text(path).lstrip()[:1] not in ("{", "[")):
            return mediapipe_csv.read(path, image_size)
    return mediapipe_json.read(path, doc, frame, image_size)
