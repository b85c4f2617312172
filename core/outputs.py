"""Output files: checked before any work, written beside their target and renamed into place.

:func:`check` refuses a path that cannot be written as a new or replaced regular file, naming
the option or field it came from; :func:`temporary` is the name a writer uses beside the target
until everything is written (hidden, with the target's extension, which Blender's savers keep).
"""

from __future__ import annotations

import os

from .errors import InputError
from .readfile import kind_of


def check(path: str | None, what: str) -> str | None:
    """``path`` made absolute, or :class:`InputError` naming ``what`` unless it can be written as a
    new or replaced regular file: not empty, its folder there and writable (a file is really
    created there and removed: permissions alone do not tell for ``/proc`` or a read-only mount),
    and no existing folder, symlink, device, FIFO or socket in its place (a writer would replace
    or block on those)."""
    if path is None:
        return None
    if not path.strip():
        raise InputError(f"{what} {path!r}: a file name is needed")
    if "\0" in path:
        raise InputError(f"{what} {path!r}: not a usable path (a NUL character)")
    path = os.path.abspath(path)
    folder = os.path.dirname(path)
    if not os.path.isdir(folder):
        raise InputError(f"{what} {path}: folder {folder} does not exist")
    if os.path.islink(path):
        raise InputError(f"{what} {path}: is a symbolic link; name the file itself")
    if os.path.lexists(path) and not os.path.isfile(path):
        kind = kind_of(os.lstat(path).st_mode)
        kind = "a folder" if kind == "a directory" else f"{kind}, not a regular file"
        raise InputError(f"{what} {path}: is {kind}; outputs must be files")
    probe = os.path.join(folder, f".photo-pose-probe-{os.getpid()}")
    try:
        os.close(os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600))
        os.remove(probe)
    except OSError as exc:
        raise InputError(f"{what} {path}: folder {folder} is not writable ({exc.strerror or exc})") from None
    return path


def temporary(path: str) -> str:
    """A temporary name beside ``path``, with its extension (Blender's savers keep it)."""
    folder, name = os.path.split(path)
    stem, ext = os.path.splitext(name)
    return os.path.join(folder, f".{stem}.photo-pose-{os.getpid()}{ext}")
