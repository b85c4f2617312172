"""CSV files with a header line, read with line numbers for the messages."""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass

from ..errors import InputError
from . import checks
from .files import read_text

#: Column pairs that carry a row's image size, in order of preference.
SIZE_COLUMNS = (("image_width", "image_height"), ("width", "height"))


@dataclass
class Table:
    """A CSV file: lower-cased header names, and the data rows with their line numbers."""

    path: str
    header: list[str]
    header_line: int
    rows: list[tuple[int, list[str]]]

    def __post_init__(self) -> None:
        self.index = {name: i for i, name in enumerate(self.header)}

    def column(self, name: str) -> int | None:
        return self.index.get(name)

    def require(self, *names: str) -> list[int]:
        missing = [n for n in names if n not in self.index]
        if missing:
            raise InputError(f"{self.path}:{self.header_line}: the header has no column "
                             f"{', '.join(map(repr, missing))} (it has {', '.join(self.header)})"[:400])
        return [self.index[n] for n in names]

    def size_columns(self) -> tuple[int, int] | None:
        for width, height in SIZE_COLUMNS:
            if width in self.index or height in self.index:
                w, h = self.require(width, height)
                return w, h
        return None


def cell(cells: list[str], index: int | None) -> str:
    """The cell at ``index``; empty when the column is absent or the row is short."""
    if index is None or index >= len(cells):
        return ""
    return cells[index]


def row_size(table: Table, line: int, cells: list[str], columns: tuple[int, int] | None) -> tuple[int, int] | None:
    """A row's image size from its size columns, None when it has none."""
    if columns is None:
        return None
    width, height = (cell(cells, k).strip() for k in columns)
    if not width and not height:
        return None
    where = f"{table.path}:{line}"
    return checks.image_size(checks.text_integer(width, f"{where}: image width"),
                              checks.text_integer(height, f"{where}: image height"), where)


def read(path: str) -> Table:
    """The header and data rows of ``path``; blank lines and ``#`` comment lines skipped."""
    reader = csv.reader(io.StringIO(read_text(path)))
    header: list[str] | None = None
    header_line = 0
    rows: list[tuple[int, list[str]]] = []
    try:
        for cells in reader:
            if not any(c.strip() for c in cells) or cells[0].lstrip().startswith("#"):
                continue
            if header is None:
                header, header_line = [c.strip().lower() for c in cells], reader.line_num
                continue
            if len(cells) != len(header):
                cut = " (a truncated row?)" if len(cells) < len(header) else ""
                raise InputError(f"{path}:{reader.line_num}: {len(cells)} cells but the header has "
                                 f"{len(header)}{cut}")
            rows.append((reader.line_num, cells))
    except csv.Error as exc:
        raise InputError(f"{path}:{reader.line_num}: not valid CSV ({exc})") from None
    if header is None:
        raise InputError(f"{path}: empty CSV file: expected a header line")
    duplicate = sorted({n for n in header if header.count(n) > 1})
    if duplicate:
        raise InputError(f"{path}:{header_line}: column {', '.join(map(repr, duplicate))} appears twice"[:300])
    return Table(path, header, header_line, rows)
