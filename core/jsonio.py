"""Reading JSON with errors that name the file, line and column."""

from __future__ import annotations

import json
import math
import os
import re
from typing import Any

from .errors import InputError, JSONFormatError, PhotoPoseError


class _Constant(ValueError):
    pass


def _reject_constant(name: str) -> float:
    raise _Constant(f"{name} is not allowed")


def _position_of_long_number(text: str) -> tuple[int, int]:
    match = re.search(r"\d{1000,}", text)
    offset = match.start() if match else 0
    line = text.count("\n", 0, offset) + 1
    return line, offset - (text.rfind("\n", 0, offset) + 1) + 1


def loads(text: str, source: str = "<string>") -> Any:
    """Parse ``text``; on failure raise :class:`JSONFormatError` with line and column."""
    if not text.strip():
        raise JSONFormatError(f"{source}: empty document, expected JSON", source, 1, 1)
    try:
        return json.loads(text, parse_constant=_reject_constant)
    except json.JSONDecodeError as exc:
        raise JSONFormatError(
            f"{source}: line {exc.lineno}, column {exc.colno}: {exc.msg}",
            source, exc.lineno, exc.colno) from None
    except _Constant as exc:  # NaN / Infinity literals
        raise JSONFormatError(f"{source}: {exc} (JSON has no NaN or Infinity; use null)",
                              source) from None
    except ValueError as exc:  # an integer with more digits than Python converts
        line, column = _position_of_long_number(text)
        raise JSONFormatError(f"{source}: line {line}, column {column}: number too long ({exc})",
                              source, line, column) from None
    except RecursionError:
        raise JSONFormatError(f"{source}: nested too deeply to read", source) from None


def load(path: str | os.PathLike[str]) -> Any:
    """Read and parse the JSON file at ``path`` (a regular file within the input size cap; a UTF-8
    byte-order mark is allowed, as in CSV)."""
    from .readfile import read_text

    name = os.fspath(path)
    try:
        text = read_text(name)
    except InputError as exc:
        if "not UTF-8" in str(exc):
            raise JSONFormatError(str(exc), name) from None
        raise
    return loads(text, name)


def dumps(value: Any) -> str:
    """Serialise ``value`` with sorted-free, stable, readable output."""
    return json.dumps(value, indent=2, allow_nan=False)


def finite_number(value: Any, what: str, error: type[PhotoPoseError] = InputError) -> float:
    """``value`` as a finite float, or ``error`` (default :class:`InputError`) naming ``what``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise error(f"{what} {value!r} is not a number"[:300])
    try:
        number = float(value)
    except OverflowError:
        raise error(f"{what}: the number is far too large") from None
    if not math.isfinite(number):
        raise error(f"{what} {value!r} is not a finite number")
    return number


def confidence_threshold(value: Any, what: str = "min_confidence") -> float | None:
    """A confidence threshold: None, or a finite number from 0 to 1 (confidences are in 0-1)."""
    if value is None:
        return None
    number = finite_number(value, what)
    if not 0.0 <= number <= 1.0:
        raise InputError(f"{what} {number:g}: must be from 0 to 1 (confidences are in 0-1)")
    return number
