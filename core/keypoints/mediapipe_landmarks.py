"""MediaPipe Pose landmarks (33, ``x``/``y`` normalised to the image) in JSON or CSV.

Normalised coordinates become pixels with the image size: the file's own
(``image_width``/``image_height`` or ``width``/``height``, per frame or for the
whole file), else the ``image_size`` argument, else an InputError naming the
file.  ``u = x * width``, ``v = y * height``; ``visibility`` is the confidence
(1.0 when absent).  See :mod:`.mediapipe_json` and :mod:`.mediapipe_csv` for
the shapes accepted.
"""

from __future__ import annotations


from ..errors import InputError
from ..solve.solver import MAX_COORDINATE
from .layouts import layout

LAYOUT = "mediapipe_pose33"
COUNT = 33


def landmark_names() -> tuple[str, ...]:
    return layout(LAYOUT).keypoints


def pixel_size(own: tuple[int, int] | None, argument: tuple[int, int] | None, path: str) -> tuple[int, int]:
    """The size that converts normalised coordinates: the file's own, else the argument."""
    size = own or argument
    if size is None:
        raise InputError(f"{path}: MediaPipe landmarks are normalised to the image; its size is needed: "
                         "give image_width and image_height in the file, or the image size (--image-size WIDTHxHEIGHT "
                         "on a command line, the image_size argument in Python)")
    return size


def to_pixels(x: float, y: float, size: tuple[int, int], what: str) -> tuple[float, float]:
    u, v = x * size[0], y * size[1]
    if abs(u) > MAX_COORDINATE or abs(v) > MAX_COORDINATE:
        raise InputError(f"{what}: ({x!r}, {y!r}) of a {size[0]}x{size[1]} image is absurdly far outside it")
    return u, v
