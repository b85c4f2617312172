"""MediaPipe Pose landmarks (33, ``x``/``y`` normalised to the image) in JSON or CSV.

Normalised coordinates become pixels with the image size: the file's own
(``image_width``/``image_height`` or ``width``/``height``, per frame or for the
whole file), else the ``image_size`` argument, else an InputError naming the
file.  ``u = x * width``, ``v = y * height``; ``visibility`` is the confidence
(1.0 when absent).  See :mod:`.mediapipe_json` and :mod:`.mediapipe_csv` for
the shapes accepted.
"""

from __future__ import annotations

from typing import Any

from ..errors import InputError
from ..solver import MAX_COORDINATE
from .files import extension, read_text
from .layouts import layout
from .raw import FileResult

LAYOUT = "mediapipe_pose33"
COUNT = 33


def landmark_names() -> tuple[str, ...]:
    return layout(LAYOUT).keypoints


def pixel_size(own: tuple[int, int] | None, argument: tuple[int, int] | None, path: str) -> tuple[int, int]:
    """The size that converts normalised coordinates: the file's own, else the argument."""
    size = own or argument
    if size is None:
        raise InputError(f"{path}: MediaPipe landmarks are normalised to the image; its size is needed: "
                         "give image_width and image_height in the file or the image_size argument")
    return size


def to_pixels(x: float, y: float, size: tuple[int, int], what: str) -> tuple[float, float]:
    u, v = x * size[0], y * size[1]
    if abs(u) > MAX_COORDINATE or abs(v) > MAX_COORDINATE:
        raise InputError(f"{what}: ({x!r}, {y!r}) of a {size[0]}x{size[1]} image is absurdly far outside it")
    return u, v


def read(path: str, doc: Any, frame: int, image_size: tuple[int, int] | None) -> FileResult:
    """A MediaPipe file: CSV by its ``.csv`` extension (or, without ``.json``, by content), else JSON."""
    from . import mediapipe_csv, mediapipe_json

    if doc is None:
        ext = extension(path)
        if ext == ".csv" or (ext != ".json" and read_text(path).lstrip()[:1] not in ("{", "[")):
            return mediapipe_csv.read(path, image_size)
    return mediapipe_json.read(path, doc, frame, image_size)
