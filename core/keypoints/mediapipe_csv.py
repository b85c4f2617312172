"""MediaPipe Pose landmarks as CSV with a header line, long or wide:

* long: ``frame,landmark,x,y,z,visibility`` — one row per landmark; ``landmark``
  is the index 0-32 or the name (``left_wrist``);
* wide: ``frame,x0,y0,z0,v0,...,x32,y32,z32,v32`` — one row per frame
  (``x_0``, ``visibility0`` and ``visibility_0`` are accepted too).

Optional columns: ``person`` (several people per frame, default 0) and
``image_width``/``image_height`` (or ``width``/``height``).  Empty ``x``/``y``
cells mark a landmark missing; ``z`` is not used.
"""

from __future__ import annotations

import math
import re

from ..errors import InputError
from . import csvtable, checks
from .mediapipe_landmarks import COUNT, LAYOUT, landmark_names, pixel_size, to_pixels
from .raw import FileResult, RawFrame

_WIDE = re.compile(r"^(x|y|z|v|visibility)_?([0-9]{1,2})$")


class _Frames:
    """Frames being filled row by row: people by person number, the first line, the image size."""

    def __init__(self, path: str, argument: tuple[int, int] | None) -> None:
        self.path, self.argument = path, argument
        self.frames: dict[int, dict] = {}

    def person(self, frame: int, person: int, line: int, size: tuple[int, int] | None) -> list[float]:
        where = f"{self.path}:{line}"
        entry = self.frames.setdefault(frame, {"line": line, "people": {}, "size": size})
        if size != entry["size"]:
            raise InputError(f"{where}: image size {size} differs from {entry['size']} on line "
                             f"{entry['line']} for the same frame {frame}")
        return entry["people"].setdefault(person, [math.nan] * (3 * COUNT))

    def pixels(self, frame: int) -> tuple[int, int]:
        return pixel_size(self.frames[frame]["size"], self.argument, self.path)

    def result(self) -> FileResult:
        if not self.frames:
            raise InputError(f"{self.path}: no data rows after the header")
        out = []
        for frame, entry in self.frames.items():
            where = f"{self.path}:{entry['line']}"
            people = [entry["people"][k] for k in sorted(entry["people"])]
            out.append(RawFrame(frame, where, where, people, entry["size"]))
        return FileResult(self.path, LAYOUT, out)


def _person_number(table: csvtable.Table, cells: list[str], where: str) -> int:
    text = csvtable.cell(cells, table.column("person")).strip()
    if not text:
        return 0
    number = checks.text_integer(text, f"{where}: person")
    if number < 0:
        raise InputError(f"{where}: person {number} is negative")
    return number


def _landmark(text: str, where: str) -> int:
    text = text.strip().lower()
    names = landmark_names()
    if text in names:
        return names.index(text)
    if text.isascii() and text.isdigit() and int(text) < COUNT:
        return int(text)
    raise InputError(f"{where}: landmark {checks.describe(text)} is neither 0-{COUNT - 1} nor a MediaPipe "
                     f"landmark name ({', '.join(names)})")


def _store(values: list[float], k: int, x: float | None, y: float | None, visibility: float | None,
           size: tuple[int, int], where: str) -> None:
    if x is None or y is None:
        return
    u, v = to_pixels(x, y, size, f"{where}: landmark '{landmark_names()[k]}'")
    values[3 * k:3 * k + 3] = [u, v, 1.0 if visibility is None else visibility]


def _long(table: csvtable.Table, argument: tuple[int, int] | None) -> FileResult:
    frame_col, landmark_col, x_col, y_col = table.require("frame", "landmark", "x", "y")
    vis_col = table.column("visibility")
    size_cols = table.size_columns()
    frames = _Frames(table.path, argument)
    seen: dict[tuple[int, int, int], int] = {}
    for line, cells in table.rows:
        where = f"{table.path}:{line}"
        frame = checks.text_frame_number(csvtable.cell(cells, frame_col), f"{where}: frame")
        person = _person_number(table, cells, where)
        k = _landmark(csvtable.cell(cells, landmark_col), where)
        if (frame, person, k) in seen:
            raise InputError(f"{where}: landmark '{landmark_names()[k]}' of frame {frame} person {person} "
                             f"is already given on line {seen[frame, person, k]}")
        seen[frame, person, k] = line
        values = frames.person(frame, person, line, csvtable.row_size(table, line, cells, size_cols))
        _store(values, k, checks.text_number(csvtable.cell(cells, x_col), f"{where}: x"),
               checks.text_number(csvtable.cell(cells, y_col), f"{where}: y"),
               checks.text_number(csvtable.cell(cells, vis_col), f"{where}: visibility"),
               frames.pixels(frame), where)
    return frames.result()


def _wide_columns(table: csvtable.Table) -> dict[str, list[int | None]]:
    columns: dict[str, list[int | None]] = {"x": [None] * COUNT, "y": [None] * COUNT, "v": [None] * COUNT}
    for name, index in table.index.items():
        match = _WIDE.match(name)
        if match and int(match.group(2)) < COUNT and match.group(1) != "z":
            columns[match.group(1)[0]][int(match.group(2))] = index
    missing = [f"{axis}{k}" for axis in "xy" for k in range(COUNT) if columns[axis][k] is None]
    if missing:
        raise InputError(f"{table.path}:{table.header_line}: wide MediaPipe CSV lacks column(s) "
                         f"{', '.join(missing[:8])}{' ...' if len(missing) > 8 else ''}")
    return columns


def _wide(table: csvtable.Table, argument: tuple[int, int] | None) -> FileResult:
    (frame_col,) = table.require("frame")
    columns = _wide_columns(table)
    size_cols = table.size_columns()
    frames = _Frames(table.path, argument)
    seen: dict[tuple[int, int], int] = {}
    for line, cells in table.rows:
        where = f"{table.path}:{line}"
        frame = checks.text_frame_number(csvtable.cell(cells, frame_col), f"{where}: frame")
        person = _person_number(table, cells, where)
        if (frame, person) in seen:
            raise InputError(f"{where}: frame {frame} person {person} is already given on line "
                             f"{seen[frame, person]}")
        seen[frame, person] = line
        values = frames.person(frame, person, line, csvtable.row_size(table, line, cells, size_cols))
        size = frames.pixels(frame)
        for k in range(COUNT):
            x, y, v = (checks.text_number(csvtable.cell(cells, columns[a][k]), f"{where}: {a}{k}")
                       for a in "xyv")
            _store(values, k, x, y, v, size, where)
    return frames.result()


def read(path: str, image_size: tuple[int, int] | None) -> FileResult:
    """The frames of a MediaPipe CSV file (long or wide form, told by its header)."""
    table = csvtable.read(path)
    if "landmark" in table.index:
        return _long(table, image_size)
    if "frame" in table.index and any(_WIDE.match(name) for name in table.header):
        return _wide(table, image_size)
    raise InputError(f"{path}:{table.header_line}: not a MediaPipe CSV header: expected "
                     "frame,landmark,x,y[,z,visibility] or frame,x0,y0,z0,v0,...")

