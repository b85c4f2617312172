"""Which files make a series: a file, a directory or a list; natural order; frame numbers from names."""

from __future__ import annotations

import errno
import os
import re
from typing import Sequence

from .. import readfile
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


def _entry_kind(entry: os.DirEntry) -> str | None:
    """None for a regular file (or a link to one); else what the entry is, for the skip warning."""
    try:
        if entry.is_file():
            return None
        if entry.is_dir():
            return "a directory"
        if entry.is_symlink() and not os.path.exists(entry.path):
            return "a symbolic link to nothing"
        return readfile.kind_of(entry.stat().st_mode)
    except OSError as exc:
        return ("a symbolic link that loops" if exc.errno == errno.ELOOP
                else f"unreadable ({exc.strerror or exc})")


def _directory(name: str, extensions: Sequence[str], skipped: list[str] | None) -> list[str]:
    try:
        entries = sorted(os.scandir(name), key=lambda e: natural_key(e.name))
    except OSError as exc:
        raise InputError(f"{name}: cannot list the directory ({exc.strerror})") from None
    found = []
    for entry in entries:
        if entry.name.startswith(".") or extension(entry.name) not in extensions:
            continue
        kind = _entry_kind(entry)
        if kind is None:
            found.append(os.path.join(name, entry.name))
        elif skipped is not None:
            skipped.append(f"{os.path.join(name, entry.name)}: skipped: {kind}, not a keypoint file")
    if not found:
        raise InputError(f"{name}: empty directory: no {' or '.join(extensions)} keypoint files in it")
    return found


def expand(path: str | os.PathLike | Sequence[str | os.PathLike], extensions: Sequence[str],
           skipped: list[str] | None = None) -> list[str]:
    """The files of ``path`` in natural order: itself, a directory's files with ``extensions``, or a list.
    A directory's entries with those extensions that are not regular files (folders, FIFOs,
    devices, dangling or looping symbolic links) are left out and, with ``skipped``, reported
    there one line each."""
    if isinstance(path, (str, os.PathLike)):
        name = os.fspath(path)
        if os.path.isdir(name):
            return _directory(name, extensions, skipped)
        if not os.path.exists(name):
            if os.path.islink(name):
                raise InputError(f"{name}: a symbolic link that loops or points to nothing")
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
    """A text file's contents (UTF-8, a BOM allowed); InputError naming the file otherwise
    (:func:`core.readfile.read_text`: regular files within the size cap only)."""
    return readfile.read_text(path)


def header_line(path: str, limit: int = 1000) -> str:
    """The first line that is neither blank nor a ``#`` comment (within ``limit`` lines and the first
    64 KiB per line), for detection."""
    text = readfile.read_text(path, limit=1 << 20)
    for line in text.splitlines(keepends=True)[:limit]:
        if line.strip() and not line.lstrip().startswith("#"):
            return line[:65536]
    return ""
