# SPDX-License-Identifier: GPL-3.0-or-later
"""A batch's outputs claimed while it runs: a lock file beside each (:class:`_Claim`), taken
without waiting (``fcntl.flock``, ``msvcrt.locking`` on Windows), so a second batch writing the
same file is refused at its start.

Imports the standard library and :mod:`core.errors`; never :mod:`cli` (which uses :class:`_Claim`)."""

from __future__ import annotations

import os

from .core.errors import InputError


class _Claim:
    """While a batch runs, a lock on ``.NAME.photo-pose.lock`` beside each output: a second batch
    writing the same file is refused at its start instead of both saying "wrote".  The lock
    files are removed at the end; one a killed run left behind is unlocked and taken over."""

    def __init__(self, paths: list[str]):
        self.paths, self.held = paths, []

    @staticmethod
    def _lock_path(path: str) -> str:
        folder, name = os.path.split(path)
        return os.path.join(folder, f".{name}.photo-pose.lock")

    def __enter__(self):
        try:
            for path in self.paths:
                self._take(path)
        except BaseException:
            self.__exit__()
            raise
        return self

    def _take(self, path: str) -> None:
        lock = self._lock_path(path)
        for _ in range(3):          # the holder may remove its lock file between our open and lock
            try:
                fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as exc:
                raise InputError(f"{path}: cannot claim it for this run ({lock}: {exc.strerror or exc})") from None
            if not _lock(fd):
                os.close(fd)
                raise InputError(f"{path}: another photo_pose batch is writing it now; wait for it to "
                                 "finish or choose another output")
            try:
                same = os.stat(lock).st_ino == os.fstat(fd).st_ino
            except OSError:
                same = False
            if same:
                self.held.append((lock, fd))
                return
            os.close(fd)            # locked a file already removed: try the new one
        raise InputError(f"{path}: another photo_pose batch keeps claiming it; choose another output")

    def __exit__(self, *exc) -> None:
        for lock, fd in reversed(self.held):
            try:
                os.remove(lock)
            except OSError:
                pass
            os.close(fd)
        self.held = []


def _lock(fd: int) -> bool:
    """An exclusive lock on the open file ``fd`` without waiting: False when another process holds it."""
    try:
        import fcntl
    except ImportError:                      # Windows
        import msvcrt
        try:
            msvcrt.locking(fd, msvcrt.LK_NBLCK, 1)
            return True
        except OSError:
            return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        return True
    except OSError:
        return False
