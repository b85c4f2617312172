"""Reading an input file: a regular file only, never more than the size cap.

Every file the core reads as input (keypoints, models, bone maps, photos' EXIF, PNGs) goes
through :func:`read_bytes` or :func:`read_text`, so a FIFO never blocks, ``/dev/zero`` is never
read, a symlink loop is an :class:`~core.errors.InputError` and a huge file is refused before it
is read.  The cap is :data:`DEFAULT_MAX_MB` megabytes unless the environment variable
``PHOTO_POSE_MAX_INPUT_MB`` sets another (a positive number).
"""

from __future__ import annotations

import errno
import os
import stat

from .errors import InputError

#: The size cap, in MB (10**6 bytes), when ``PHOTO_POSE_MAX_INPUT_MB`` is not set.
DEFAULT_MAX_MB = 1000.0
ENVIRONMENT = "PHOTO_POSE_MAX_INPUT_MB"


def max_bytes() -> int:
    """The size cap in bytes (``PHOTO_POSE_MAX_INPUT_MB`` or :data:`DEFAULT_MAX_MB`)."""
    text = os.environ.get(ENVIRONMENT, "").strip()
    if not text:
        return int(DEFAULT_MAX_MB * 1e6)
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not 0 < value < 1e12:                       # also refuses nan and inf
        raise InputError(f"{ENVIRONMENT}={text!r}: must be a positive number of megabytes")
    return max(1, int(value * 1e6))


def kind_of(mode: int) -> str:
    """What a file that is not regular is, in words."""
    if stat.S_ISDIR(mode):
        return "a directory"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def _failure(path: str, exc: OSError) -> InputError:
    if exc.errno == errno.ENOENT:
        return InputError(f"{path}: no such file")
    if exc.errno == errno.ELOOP:
        return InputError(f"{path}: a symbolic link that loops (or too many links in a row)")
    return InputError(f"{path}: cannot read ({exc.strerror or exc})")


def read_bytes(path: str | os.PathLike[str], limit: int | None = None, cap: int | None = None) -> bytes:
    """The bytes of the regular file at ``path``; :class:`InputError` naming it when it is missing,
    not a regular file (a folder, FIFO, device or socket), larger than the cap (``cap`` bytes, or
    :func:`max_bytes`, whichever is smaller) or unreadable.  ``limit`` reads only the first
    ``limit`` bytes (a header) and skips the size cap."""
    name = os.fspath(path)
    try:
        # O_NONBLOCK: opening a FIFO must not wait for a writer; it is refused just below
        fd = os.open(name, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0))
    except ValueError as exc:                     # a NUL in the name
        raise InputError(f"{name!r}: not a usable path ({exc})") from None
    except IsADirectoryError:
        raise InputError(f"{name}: is a directory, expected a file") from None
    except OSError as exc:
        raise _failure(name, exc) from None
    capped = limit is None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise InputError(f"{name}: is {kind_of(info.st_mode)}; inputs must be regular files")
        if limit is None:
            cap = max_bytes() if cap is None else min(cap, max_bytes())
            if info.st_size > cap:
                raise InputError(f"{name}: {info.st_size:,} bytes is more than the {cap:,} an input may have "
                                 f"(set {ENVIRONMENT} to raise the cap)")
            limit = cap + 1
        chunks, total = [], 0
        while total < limit:                      # a file still growing stops at the cap
            chunk = os.read(fd, min(1 << 24, limit - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
    except OSError as exc:
        raise _failure(name, exc) from None
    finally:
        os.close(fd)
    data = b"".join(chunks)
    if capped and len(data) >= limit:
        raise InputError(f"{name}: grew past the {limit - 1:,} bytes an input may have while it was read")
    return data


def read_text(path: str | os.PathLike[str], limit: int | None = None) -> str:
    """:func:`read_bytes` decoded as UTF-8, a byte-order mark allowed (and dropped); with ``limit``,
    a partial last character is dropped instead of refused."""
    name = os.fspath(path)
    data = read_bytes(name, limit)
    try:
        return data.decode("utf-8-sig", errors="strict" if limit is None else "replace")
    except UnicodeDecodeError as exc:
        raise InputError(f"{name}: not UTF-8 text (byte {exc.start})") from None
