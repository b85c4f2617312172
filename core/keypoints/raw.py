"""What a reader hands to the assembly: frames of people as the file has them, and warnings."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

#: At most this many warnings of one kind are kept; the rest are counted in one summary line.
WARNING_CAP = 50


@dataclass
class RawFrame:
    """One frame of a file: every person's keypoints, flat ``[u, v, c] * K`` in the layout's order.

    Missing keypoints are NaN, except in formats whose reader sets
    :attr:`FileResult.zeros_missing` (OpenPose's ``(0, 0, 0)``), which the
    assembly turns into NaN in one vectorized step.
    """

    frame: int
    source: str                 # for KeypointSeries.sources: "file" or "file:line"
    where: str                  # for messages: the source plus the entry, image or line
    people: list[list[Any]]
    size: tuple[int, int] | None = None


@dataclass
class FileResult:
    """The frames of one file, its layout (None when it holds nobody) and its warnings."""

    path: str
    layout: str | None
    frames: list[RawFrame]
    warnings: list[str] = field(default_factory=list)
    zeros_missing: bool = False
    used_name_frame: bool = False   # the frame number came from the file name (or its index)


class Notes:
    """Warnings in order, at most :data:`WARNING_CAP` per kind, the overflow counted."""

    def __init__(self) -> None:
        self._lines: list[str] = []
        self._kept: dict[str, int] = {}
        self._dropped: dict[str, int] = {}

    def add(self, kind: str, message: str) -> None:
        if self._kept.get(kind, 0) < WARNING_CAP:
            self._kept[kind] = self._kept.get(kind, 0) + 1
            self._lines.append(message)
        else:
            self._dropped[kind] = self._dropped.get(kind, 0) + 1

    def extend(self, kind: str, messages: list[str]) -> None:
        for message in messages:
            self.add(kind, message)

    def room(self, kind: str) -> int:
        """How many more warnings of ``kind`` are kept (callers with many may stop listing)."""
        return WARNING_CAP - self._kept.get(kind, 0)

    def uncounted(self, kind: str, count: int) -> None:
        """``count`` more warnings of ``kind`` that were not listed (over the cap)."""
        if count > 0:
            self._dropped[kind] = self._dropped.get(kind, 0) + count

    def lines(self) -> tuple[str, ...]:
        extra = [f"... and {n} more warning(s) like the {WARNING_CAP} above about {kind}"
                 for kind, n in self._dropped.items()]
        return tuple(self._lines + extra)
