"""Which files make a series: a file, a directory or a list; natural order; frame numbers from names."""

from __future__ import annotations

import os
import re
from typing import Sequence

from ..errors import InputError
from .checks import INT64_MAX

_DIGITS = re.compile(r"([0-9]+)")
_TRAILING = re.compile(r"([0-9]+)(?!.*[0-9])")


def natural_key(path: str) -> tuple:
    """Sort key putting ``frame_2`` before ``frame_10`` (digit runs compare as numbers)."""
    parts = _DIGITS.split(os.path.basename(path).lower())
    # split() alternates text and digit runs, so position k always holds the same type
    return tuple(int(p) if k % 2 else p for k, p in enumerate(parts)), path


def trailing_number(path: str) -> int | None:
    """The last run of digits in the file name without its extension (``a_0012_keypoints.json`` -> 12)."""
    stem = os.path.splitext(os.path.basename(path))[0]
    match = _TRAILING.search(stem)
    if match is None or len(match.group(1)) > 18:
        return None
    number = int(match.group(1))
    return number if number <= INT64_MAX else None


def extension(path: str) -> str:
    return os.path.splitext(path)[1].lower()


def _directory(name: str, extensions: Sequence[str]) -> list[str]:
    try:
        entries = sorted(os.scandir(name), key=lambda e: natural_key(e.name))
    except OSError as exc:
        raise InputError(f"{name}: cannot list the directory ({exc.strerror})") from None
    found = [os.path.join(name, e.name) for e in entries
             if not e.name.startswith(".") and extension(e.name) in extensions and e.is_file()]
    if not found:
        raise InputError(f"{name}: empty directory: no {' or '.join(extensions)} keypoint files in it")
    return found


def expand(path: str | os.PathLike | Sequence[str | os.PathLike], extensions: Sequence[str]) -> list[str]:
    """The files of ``path`` in natural order: itself, a directory's files with ``extensions``, or a list."""
    if isinstance(path, (str, os.PathLike)):
        name = os.fspath(path)
        if os.path.isdir(name):
            return _directory(name, extensions)
        if not os.path.exists(name):
            raise InputError(f"{name}: no such file or directory")
        return [name]
    if not isinstance(path, (list, tuple)):
        raise InputError(f"keypoints path must be a file, a directory or a list of files, got {path!r}"[:200])
    if not path:
        raise InputError("no keypoint files given: the list is empty")
    names = []
    for item in path:
        if not isinstance(item, (str, os.PathLike)):
            raise InputError(f"keypoint file list: {item!r} is not a path"[:200])
        name = os.fspath(item)
        if not os.path.isfile(name):
            raise InputError(f"{name}: no such file" + (" (a directory; give files)" if os.path.isdir(name) else ""))
        names.append(name)
    return sorted(names, key=natural_key)


def frame_numbers(paths: Sequence[str]) -> tuple[list[int], bool]:
    """Per file, the trailing number of its name; the file's index when any name has none.

    Returns the numbers and whether the index fallback was used.
    """
    numbers = [trailing_number(p) for p in paths]
    if all(n is not None for n in numbers):
        return [int(n) for n in numbers], False  # type: ignore[arg-type]
    return list(range(len(paths))), True


def read_text(path: str) -> str:
    """A text file's contents (UTF-8, a BOM allowed); InputError naming the file otherwise."""
    try:
        with open(path, encoding="utf-8-sig", newline="") as handle:
            return handle.read()
    except FileNotFoundError:
        raise InputError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise InputError(f"{path}: is a directory, expected a file") from None
    except UnicodeDecodeError as exc:
        raise InputError(f"{path}: not UTF-8 text (byte {exc.start})") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot read ({exc.strerror})") from None


def header_line(path: str, limit: int = 1000) -> str:
    """The first line that is neither blank nor a ``#`` comment (within ``limit`` lines), for detection."""
    try:
        with open(path, encoding="utf-8-sig", errors="replace", newline="") as handle:
            for _ in range(limit):
                line = handle.readline(65536)
                if not line:
                    break
                if line.strip() and not line.lstrip().startswith("#"):
                    return line
    except OSError as exc:
        raise InputError(f"{path}: cannot read ({exc.strerror})") from None
    return ""
