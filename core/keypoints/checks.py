"""Checking the numbers of keypoint files: coordinates, confidences, frame numbers, image sizes."""

from __future__ import annotations

import math
import operator
from typing import Any, Sequence

from ..errors import InputError
from ..solve.solver import MAX_COORDINATE

INT64_MAX = 2 ** 63 - 1
_NUMBER_TYPES = frozenset((int, float))
_COMPONENTS = ("x", "y", "confidence")


def describe(value: Any) -> str:
    """A short, safe description of a value for a message (no deep repr, no 5000-digit ints)."""
    if isinstance(value, bool) or value is None:
        return repr(value)
    if isinstance(value, int):
        return repr(value) if abs(value) < 10 ** 30 else "a huge integer"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, str):
        return repr(value[:40]) + ("..." if len(value) > 40 else "")
    if isinstance(value, list):
        return f"a list of {len(value)}"
    if isinstance(value, dict):
        return "an object"
    return f"a {type(value).__name__}"


def _describe(index: int, names: Sequence[str]) -> str:
    point, component = divmod(index, 3)
    name = names[point] if point < len(names) else f"#{point}"
    return f"keypoint '{name}' {_COMPONENTS[component]}"


def check_triples(values: list, where: str, names: Sequence[str]) -> None:
    """``values`` (flat ``[x, y, c] * K`` from JSON) are all finite numbers within range.

    Fast when they are (a type set and a min/max in C); otherwise names the
    first bad value by keypoint.
    """
    if set(map(type, values)) <= _NUMBER_TYPES and values:
        if -MAX_COORDINATE <= min(values) and max(values) <= MAX_COORDINATE:
            return
    for i, value in enumerate(values):
        what = f"{where}: {_describe(i, names)}"
        number(value, what)


def number(value: Any, what: str) -> float:
    """One finite number within range, or InputError naming ``what``."""
    if type(value) not in _NUMBER_TYPES:
        raise InputError(f"{what} is {describe(value)}, not a number")
    if isinstance(value, float) and not math.isfinite(value):  # JSON's 1e999 reads as inf
        raise InputError(f"{what} is {value!r}, not a finite number")
    if abs(value) > MAX_COORDINATE:
        raise InputError(f"{what} is absurdly large (|value| > {MAX_COORDINATE:g})")
    return float(value)


def text_number(text: str, what: str) -> float | None:
    """A CSV cell as a number; ``None`` for an empty cell (missing)."""
    text = text.strip()
    if not text:
        return None
    try:
        value = float(text)
    except ValueError:
        raise InputError(f"{what} is {text[:40]!r}, not a number") from None
    if not math.isfinite(value):
        raise InputError(f"{what} is {text[:40]!r}, not a finite number")
    if abs(value) > MAX_COORDINATE:
        raise InputError(f"{what} is absurdly large (|value| > {MAX_COORDINATE:g})")
    return value


def whole(value: Any) -> int | None:
    """``value`` as an int when it is an integer (any integer type, or an integral float), else None."""
    if isinstance(value, bool):
        return None
    if isinstance(value, float):
        return int(value) if math.isfinite(value) and value == int(value) else None
    try:
        return operator.index(value)
    except TypeError:
        return None


def frame_number(value: Any, what: str) -> int:
    """A frame number: an integer (or an integral float) that fits int64."""
    number = whole(value)
    if number is None:
        raise InputError(f"{what} is {describe(value)}, not an integer frame number")
    if abs(number) > INT64_MAX:
        raise InputError(f"{what} is too large for a frame number")
    return number


def text_integer(text: str, what: str) -> int:
    """A CSV cell as a whole number that fits int64 (a frame, a person, an image size)."""
    text = text.strip()
    try:
        value = int(text) if len(text) <= 20 else None
    except ValueError:
        value = None
    if value is None or abs(value) > INT64_MAX:
        raise InputError(f"{what} is {describe(text)}, not a whole number")
    return value


def text_frame_number(text: str, what: str) -> int:
    """A CSV cell as a frame number."""
    return frame_number(text_integer(text, what), what)


def image_size(width: Any, height: Any, what: str) -> tuple[int, int]:
    """``(width, height)`` in whole pixels, both positive."""
    out = []
    for value, name in ((width, "width"), (height, "height")):
        number = whole(value)
        if number is None or not 0 < number <= MAX_COORDINATE:
            raise InputError(f"{what}: image {name} {describe(value)} is not a positive whole number of pixels")
        out.append(number)
    return out[0], out[1]


def parse_image_size(text: str, option: str = "--image-size") -> tuple[int, int]:
    """A command line's ``WIDTHxHEIGHT`` (e.g. ``1920x1080``), both positive whole pixels."""
    parts = text.lower().replace(",", "x").split("x")
    if len(parts) != 2 or not all(p.strip().isdigit() for p in parts):
        raise InputError(f"{option} {text!r}: give WIDTHxHEIGHT in pixels, e.g. 1920x1080")
    return image_size(int(parts[0]), int(parts[1]), f"{option} {text}")


def image_size_argument(value: Any) -> tuple[int, int] | None:
    """The ``image_size`` argument: ``None`` or ``(width, height)``."""
    if value is None:
        return None
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) != 2:
        raise InputError(f"image_size must be (width, height), got {describe(value)}")
    return image_size(value[0], value[1], "image_size argument")
