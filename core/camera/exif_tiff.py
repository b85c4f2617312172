"""The TIFF structure of a photo's EXIF read into an :class:`ExifLens` (part of :mod:`.exif`).

:func:`_parse_tiff` reads the byte order, IFD0 and the Exif IFD it points to, and the lens tags
(values converted and range-checked as :mod:`.exif` describes).  Every read goes through a
:class:`_Blob`, random access to a photo's bytes checked against their size (a file read lazily,
or bytes in memory); the container walkers of :mod:`.exif_containers` read through it too, and
every error is an :class:`ExifError` naming the source.  A leaf of the reader: imports only the
standard library and ``core.errors``.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from typing import BinaryIO

from ..errors import InputError


class ExifError(InputError):
    """A photo's EXIF (or its container) is malformed; the message names the file and what is wrong."""


@dataclass(frozen=True)
class ExifLens:
    """The focal-length facts of one photo's EXIF; ``None`` where the photo does not say."""

    focal_mm: float | None = None              # FocalLength (0x920A)
    focal_35mm: float | None = None            # FocalLengthIn35mmFilm (0xA405)
    plane_x_resolution: float | None = None    # FocalPlaneXResolution (0xA20E), pixels per unit
    plane_resolution_unit: int | None = None   # FocalPlaneResolutionUnit (0xA210): 2 inch, 3 cm, 4 mm, 5 um
    pixel_x_dimension: int | None = None       # PixelXDimension (0xA002): the width the resolution refers to
    make: str | None = None                    # Make (0x010F, IFD0)
    model: str | None = None                   # Model (0x0110, IFD0)


MAX_IFD_ENTRIES = 1000
MAX_TEXT = 64
MAX_FOCAL_MM = 10_000.0
MAX_FOCAL_35MM = 10_000.0
MAX_PIXELS = 1_000_000

# TIFF field types: name, struct format of one value, size in bytes (13 IFD: a LONG offset).
_TYPES = {1: ("BYTE", "B", 1), 2: ("ASCII", "s", 1), 3: ("SHORT", "H", 2), 4: ("LONG", "I", 4),
          5: ("RATIONAL", "II", 8), 6: ("SBYTE", "b", 1), 7: ("UNDEFINED", "s", 1),
          8: ("SSHORT", "h", 2), 9: ("SLONG", "i", 4), 10: ("SRATIONAL", "ii", 8),
          11: ("FLOAT", "f", 4), 12: ("DOUBLE", "d", 8), 13: ("IFD", "I", 4)}
_INTEGER_TYPES = frozenset({1, 3, 4, 6, 8, 9, 13})
_NUMERIC_TYPES = _INTEGER_TYPES | {5, 10, 11, 12}
_TEXT_TYPES = frozenset({1, 2, 7})

EXIF_IFD_POINTER = 0x8769
MAKE, MODEL = 0x010F, 0x0110
FOCAL_LENGTH, FOCAL_35MM = 0x920A, 0xA405
PLANE_X_RESOLUTION, PLANE_UNIT = (0xA20E, 0x920E), (0xA210, 0x9210)   # EXIF, then TIFF/EP
PIXEL_X_DIMENSION = 0xA002
_TAG_NAMES = {EXIF_IFD_POINTER: "ExifIFDPointer", MAKE: "Make", MODEL: "Model",
              FOCAL_LENGTH: "FocalLength", FOCAL_35MM: "FocalLengthIn35mmFilm",
              0xA20E: "FocalPlaneXResolution", 0x920E: "FocalPlaneXResolution",
              0xA210: "FocalPlaneResolutionUnit", 0x9210: "FocalPlaneResolutionUnit",
              PIXEL_X_DIMENSION: "PixelXDimension"}
_WANTED = frozenset(_TAG_NAMES)


# ====================================================================== random access
class _Blob:
    """Random access to a photo's bytes; every read is checked against the size first."""

    def __init__(self, size: int, source: str, kind: str):
        self.size = size
        self.source = source
        self.kind = kind

    def fail(self, message: str) -> ExifError:
        return ExifError(f"{self.source}: {message}")

    def _raw(self, offset: int, n: int) -> bytes:
        raise NotImplementedError

    def read(self, offset: int, n: int, what: str) -> bytes:
        """Exactly ``n`` bytes at ``offset``, or :class:`ExifError` naming ``what``."""
        if offset < 0 or n < 0 or offset + n > self.size:
            raise self.fail(f"{what} at offset {offset} ({n} bytes) runs past the end of the "
                            f"{self.kind} ({self.size} bytes)")
        data = self._raw(offset, n)
        if len(data) != n:
            raise self.fail(f"{what} at offset {offset}: the file ended early (did it change?)")
        return data

    def peek(self, offset: int, n: int) -> bytes:
        """Up to ``n`` bytes at ``offset`` (fewer at the end)."""
        n = max(0, min(n, self.size - offset))
        return self._raw(offset, n) if n else b""


class _BytesBlob(_Blob):
    def __init__(self, data: bytes, source: str, kind: str):
        self.view = memoryview(data).cast("B")
        super().__init__(len(self.view), source, kind)

    def _raw(self, offset: int, n: int) -> bytes:
        return bytes(self.view[offset:offset + n])


class _FileBlob(_Blob):
    def __init__(self, handle: BinaryIO, size: int, source: str):
        self.handle = handle
        super().__init__(size, source, "file")

    def _raw(self, offset: int, n: int) -> bytes:
        try:
            self.handle.seek(offset)
            return self.handle.read(n)
        except OSError as exc:
            raise self.fail(f"cannot read at offset {offset} ({exc.strerror or exc})") from None


# ====================================================================== TIFF
@dataclass(frozen=True)
class _Entry:
    tag: int
    type: int
    count: int
    field: bytes    # the 4-byte value/offset field
    ifd: str


def _parse_tiff(blob: _Blob) -> ExifLens:
    if blob.size < 8:
        raise blob.fail(f"the {blob.kind} has {blob.size} bytes, too short for a TIFF header")
    header = blob.read(0, 8, "TIFF header")
    order = {b"II": "<", b"MM": ">"}.get(header[:2])
    if order is None:
        raise blob.fail(f"the {blob.kind} starts {header[:2]!r}, not a TIFF byte order (II or MM)")
    magic, first = struct.unpack(order + "HI", header[2:])
    if magic != 42:
        raise blob.fail(f"the {blob.kind}'s TIFF magic number is {magic}, not 42")
    visited: set[int] = set()
    ifd0 = _read_ifd(blob, order, first, "IFD0", visited)
    exif: dict[int, _Entry] = {}
    pointer = ifd0.get(EXIF_IFD_POINTER)
    if pointer is not None and pointer.type in _INTEGER_TYPES and pointer.count >= 1:
        offset = _first_number(blob, order, pointer)
        if offset:
            exif = _read_ifd(blob, order, int(offset), "EXIF IFD", visited)

    def number(*tags: int) -> float | None:
        for table in (exif, ifd0):
            for tag in tags:
                if tag in table:
                    return _first_number(blob, order, table[tag])
        return None

    return ExifLens(
        focal_mm=_positive(number(FOCAL_LENGTH), MAX_FOCAL_MM),
        focal_35mm=_positive(number(FOCAL_35MM), MAX_FOCAL_35MM),
        plane_x_resolution=_positive(number(*PLANE_X_RESOLUTION), math.inf),
        plane_resolution_unit=_positive_int(number(*PLANE_UNIT), 0xFFFF),
        pixel_x_dimension=_positive_int(number(PIXEL_X_DIMENSION), MAX_PIXELS),
        make=_text(blob, order, ifd0.get(MAKE)),
        model=_text(blob, order, ifd0.get(MODEL)))


def _read_ifd(blob: _Blob, order: str, offset: int, name: str, visited: set[int]) -> dict[int, _Entry]:
    """The wanted entries (first of each tag) of the IFD at ``offset``."""
    if offset in visited:
        raise blob.fail(f"{name} at offset {offset} was already read (an IFD loop)")
    visited.add(offset)
    if offset < 8:
        raise blob.fail(f"{name} at offset {offset} points into the TIFF header")
    if offset + 2 > blob.size:
        raise blob.fail(f"{name} at offset {offset} runs past the end of the {blob.kind} ({blob.size} bytes)")
    (count,) = struct.unpack(order + "H", blob.read(offset, 2, name))
    if count > MAX_IFD_ENTRIES:
        raise blob.fail(f"{name} at offset {offset} has {count} entries, more than {MAX_IFD_ENTRIES}")
    if offset + 2 + 12 * count > blob.size:
        raise blob.fail(f"{name} at offset {offset} ({count} entries) runs past the end of the "
                        f"{blob.kind} ({blob.size} bytes)")
    raw = blob.read(offset + 2, 12 * count, f"{name} entries")
    entries: dict[int, _Entry] = {}
    for i in range(0, 12 * count, 12):
        tag, kind, n = struct.unpack(order + "HHI", raw[i:i + 8])
        if tag in _WANTED and tag not in entries:
            entries[tag] = _Entry(tag, kind, n, raw[i + 8:i + 12], name)
    return entries


def _value_bytes(blob: _Blob, order: str, entry: _Entry, most: int) -> bytes:
    """The first ``most`` bytes of an entry's values, the whole declared span checked."""
    _, _, size = _TYPES[entry.type]
    total = size * entry.count
    if total <= 4:
        return entry.field[:min(total, most)]
    (offset,) = struct.unpack(order + "I", entry.field)
    if offset + total > blob.size:
        type_name = _TYPES[entry.type][0]
        raise blob.fail(f"tag 0x{entry.tag:04X} ({_TAG_NAMES[entry.tag]}) in {entry.ifd}: {entry.count} "
                        f"{type_name} values ({total} bytes) at offset {offset} run past the end of the "
                        f"{blob.kind} ({blob.size} bytes)")
    return blob.read(offset, min(total, most), f"tag 0x{entry.tag:04X} values")


def _first_number(blob: _Blob, order: str, entry: _Entry) -> float | None:
    """The entry's first value as a number; None for a non-numeric type, no value or ``x/0``."""
    if entry.type not in _NUMERIC_TYPES or entry.count == 0:
        return None
    _, fmt, size = _TYPES[entry.type]
    values = struct.unpack(order + fmt, _value_bytes(blob, order, entry, size))
    if len(values) == 2:
        numerator, denominator = values
        return numerator / denominator if denominator else None
    return values[0]


def _positive(value: float | None, most: float) -> float | None:
    """``value`` as a float when finite and in ``(0, most]``, else None."""
    if value is None or not math.isfinite(value) or not 0 < value <= most:
        return None
    return float(value)


def _positive_int(value: float | None, most: int) -> int | None:
    """``value`` as an int when a whole number in ``[1, most]``, else None."""
    number = _positive(value, most)
    return int(number) if number is not None and number == int(number) else None


def _text(blob: _Blob, order: str, entry: _Entry | None) -> str | None:
    """An ASCII tag (BYTE and UNDEFINED accepted) cut at its first NUL, stripped, at most 64 characters."""
    if entry is None or entry.type not in _TEXT_TYPES or entry.count == 0:
        return None
    raw = _value_bytes(blob, order, entry, 4 * MAX_TEXT).split(b"\0", 1)[0]
    text = raw.decode("latin-1").strip()[:MAX_TEXT].rstrip()
    return text or None
