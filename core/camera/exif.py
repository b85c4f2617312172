"""A photo's focal-length facts read from its EXIF, in pure Python (Blender has no EXIF reader).

:func:`read_lens` (a file) and :func:`lens_from_bytes` (its bytes) find the EXIF block of a photo
and :func:`parse_tiff` reads it into an :class:`ExifLens`: the focal length, its 35 mm
equivalent, the focal-plane resolution that gives the sensor's width (:func:`sensor_width_mm`),
and the camera's make and model.  The standards followed:

* EXIF 2.32 (CIPA DC-008-2019) on TIFF 6.0: the byte order, IFD0 and its ExifIFD pointer
  (0x8769) to the Exif sub-IFD; the thumbnail's IFD1, GPS and interoperability IFDs are not read.
  The lens tags are taken from the Exif IFD, else from IFD0 (TIFF/EP and DNG write them there,
  FocalPlaneX/ResolutionUnit then as 0x920E/0x9210);
* JPEG (ITU T.81) with EXIF's APP1 ``Exif\\0\\0`` segment;
* PNG's ``eXIf`` chunk (PNG extensions 1.5.0, PNG third edition);
* HEIF (ISO/IEC 23008-12, on the ISO base media file format ISO/IEC 14496-12): heic, avif, ...
  with an ``Exif`` item found through the file-level ``meta`` box's ``iinf`` and ``iloc``;
* a TIFF file itself (``II*\\0`` / ``MM\\0*``: TIFF, DNG and TIFF-based raw files).

The container is sniffed from its first bytes, never from the file name; anything else (GIF,
BMP, WebP, OpenEXR, an MP4, a BigTIFF ...) has no EXIF this reader knows: ``None``.

Values: a tag of an unexpected but numeric TIFF type (FocalLength as SRATIONAL, SHORT, FLOAT ...)
is converted; a rational ``x/0`` (cameras write ``0/0`` for "unknown"), a value <= 0, NaN or
infinity, or an absurd one (a focal length over 10000 mm, a width over a million pixels) is absent
(``None``), and so is a tag of a non-numeric type.  Text (Make, Model) is cut at its first NUL,
stripped of whitespace, decoded as latin-1 and cut to 64 characters.

Hostile input: whatever the bytes, the only error is :class:`ExifError` (an ``InputError``) whose
message names the source and what is wrong.  Every offset, count and size is checked against the
data actually there before anything is read or allocated; an IFD is read once (a visited set
stops loops), holds at most 1000 entries, and only IFD0 -> Exif IFD is followed; nothing
recurses, and every loop advances through the data or is capped (segments, boxes, extents).

Decisions:

* files are read lazily, never whole: only the segment, chunk and box headers on the way to the
  EXIF, then the EXIF block itself (so a 100 MB photo costs a few reads; EXIF may sit anywhere
  in the file).  Nothing over 16 MiB is read into memory (an eXIf chunk, an Exif item, an
  ``iloc`` table of over 4 MiB is refused);
* an empty file (or empty bytes) is an :class:`ExifError` ("empty"), not ``None``: ``None`` means
  a photo without EXIF, and an empty file is no photo;
* PNG: the CRC of the ``eXIf`` chunk is checked (a mismatch is an :class:`ExifError`); the other
  chunks are skipped unread, their CRCs unchecked;
* a JPEG, PNG or HEIF that ends before its EXIF is found and before its end marker (SOS/EOI,
  IEND) is truncated: :class:`ExifError`.  Reading stops at the first EXIF block found, so the
  rest of the file is not checked;
* ``FocalPlaneResolutionUnit`` missing gives ``None`` (EXIF's default is inch, but a guessed
  unit would give a silently wrong sensor width).
"""

from __future__ import annotations

import math
import os
import stat
import struct
import zlib
from dataclasses import dataclass
from typing import BinaryIO, Iterator

from ..errors import InputError

__all__ = ["ExifError", "ExifLens", "read_lens", "lens_from_bytes", "parse_tiff", "sensor_width_mm"]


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


#: mm per FocalPlaneResolutionUnit: 2 inch, 3 cm, 4 mm, 5 micrometre (1 "no unit" is unusable).
MM_PER_UNIT = {2: 25.4, 3: 10.0, 4: 1.0, 5: 0.001}

MAX_IFD_ENTRIES = 1000
MAX_TEXT = 64
MAX_FOCAL_MM = 10_000.0
MAX_FOCAL_35MM = 10_000.0
MAX_PIXELS = 1_000_000
#: The most bytes read into memory at once (an EXIF block, an Exif item), and an ``iloc`` table.
MAX_BLOCK = 16 * 1024 * 1024
MAX_TABLE = 4 * 1024 * 1024
#: Caps on the walks: JPEG segments before the image data, PNG chunks, boxes in one container.
MAX_SEGMENTS = 10_000
MAX_CHUNKS = 1_000_000
MAX_BOXES = 10_000
#: The most extents of the Exif item (writers use one).
MAX_EXTENTS = 1024

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
HEIF_BRANDS = frozenset({b"heic", b"heix", b"heim", b"heis", b"hevc", b"hevx", b"hevm", b"hevs",
                         b"mif1", b"mif2", b"mif3", b"msf1", b"avif", b"avis", b"avci", b"avcs",
                         b"jpeg", b"jpgs", b"vvic", b"vvis"})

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


# ====================================================================== public API
def read_lens(path: str | os.PathLike) -> ExifLens | None:
    """The lens facts of the photo at ``path``; ``None`` when the file has no EXIF block at all
    (an ordinary PNG, a JPEG without an APP1 Exif segment, a format without EXIF).

    A missing file, a directory, anything but a regular file, an unreadable or empty file and
    a malformed container or EXIF raise :class:`ExifError` naming the path."""
    name = os.fspath(path)
    source = os.fsdecode(name)
    try:
        info = os.stat(name)
        if stat.S_ISDIR(info.st_mode):
            raise ExifError(f"{source}: is a directory, expected a photo")
        if not stat.S_ISREG(info.st_mode):
            raise ExifError(f"{source}: is not a regular file, expected a photo")
        handle = open(name, "rb")
    except FileNotFoundError:
        raise ExifError(f"{source}: no such file") from None
    except ValueError as exc:   # a NUL in the path
        raise ExifError(f"{source!r}: not a usable path ({exc})") from None
    except OSError as exc:
        raise ExifError(f"{source}: cannot read ({exc.strerror or exc})") from None
    with handle:
        try:
            size = os.fstat(handle.fileno()).st_size
        except OSError as exc:
            raise ExifError(f"{source}: cannot read ({exc.strerror or exc})") from None
        return _read(_FileBlob(handle, size, source))


def lens_from_bytes(data: bytes, source: str = "<bytes>") -> ExifLens | None:
    """:func:`read_lens` on a photo's bytes (any bytes-like object); ``source`` names it in errors."""
    return _read(_BytesBlob(data, source, "file"))


def parse_tiff(block: bytes, source: str) -> ExifLens:
    """The lens facts of a TIFF-structured EXIF payload (starting ``II*\\0`` or ``MM\\0*``)."""
    return _parse_tiff(_BytesBlob(block, source, "EXIF block"))


def sensor_width_mm(lens: ExifLens, image_width_px: int) -> float | None:
    """The sensor's width in mm from the focal-plane resolution: ``PixelXDimension`` (else
    ``image_width_px``) pixels over FocalPlaneXResolution pixels per unit, in mm.

    ``None`` when the resolution or its unit is missing, the unit is not an absolute one
    (1, or unknown) or there is no positive width."""
    mm = MM_PER_UNIT.get(lens.plane_resolution_unit) if lens.plane_resolution_unit is not None else None
    if mm is None or lens.plane_x_resolution is None:
        return None
    width = lens.pixel_x_dimension or image_width_px
    if isinstance(width, bool) or not isinstance(width, (int, float)) or not width > 0:
        return None
    try:
        result = width / lens.plane_x_resolution * mm
    except (OverflowError, ZeroDivisionError):
        return None
    return result if math.isfinite(result) and result > 0 else None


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


def _read(blob: _Blob) -> ExifLens | None:
    """Sniff the container by its first bytes and read its EXIF."""
    if blob.size == 0:
        raise blob.fail("empty, expected a photo")
    head = blob.peek(0, 12)
    if head.startswith(b"\xff\xd8"):
        block = _jpeg_exif(blob)
    elif head.startswith(PNG_SIGNATURE):
        block = _png_exif(blob)
    elif head[4:8] == b"ftyp":
        block = _heif_exif(blob)
    elif head[:4] in (b"II*\0", b"MM\0*"):
        return _parse_tiff(blob)
    else:
        return None
    return None if block is None else parse_tiff(_strip_exif_prefix(block), blob.source)


def _strip_exif_prefix(block: bytes) -> bytes:
    """A TIFF block some writers prefix with JPEG's ``Exif\\0\\0`` (in eXIf or an Exif item)."""
    return block[6:] if block.startswith(b"Exif\0\0") else block


# ====================================================================== JPEG
_SOS, _EOI, _SOI, _APP1 = 0xDA, 0xD9, 0xD8, 0xE1


def _jpeg_exif(blob: _Blob) -> bytes | None:
    """The TIFF block of the first APP1 ``Exif\\0\\0`` segment before the image data, or None."""
    pos = 2
    for _ in range(MAX_SEGMENTS):
        pos = _jpeg_marker(blob, pos)
        marker = blob.read(pos, 1, "JPEG marker")[0]
        start = pos - 1
        pos += 1
        if marker in (_SOS, _EOI):
            return None
        if marker == 0x01 or 0xD0 <= marker <= 0xD7:   # TEM, RST0-7: no length
            continue
        if marker in (0x00, _SOI):
            raise blob.fail(f"JPEG marker 0xFF{marker:02X} at offset {start} is not allowed before the image data")
        (length,) = struct.unpack(">H", blob.read(pos, 2, f"JPEG segment 0xFF{marker:02X} length"))
        if length < 2:
            raise blob.fail(f"JPEG segment 0xFF{marker:02X} at offset {start} has length {length} (less than 2)")
        if pos + length > blob.size:
            raise blob.fail(f"JPEG segment 0xFF{marker:02X} at offset {start} (length {length}) runs past "
                            f"the end of the file ({blob.size} bytes)")
        if marker == _APP1 and length >= 8 and blob.read(pos + 2, 6, "APP1 segment") == b"Exif\0\0":
            return blob.read(pos + 8, length - 8, "APP1 Exif segment")
        pos += length
    raise blob.fail(f"more than {MAX_SEGMENTS} JPEG segments before the image data")


def _jpeg_marker(blob: _Blob, pos: int) -> int:
    """The offset of the marker code after the 0xFF (and any fill bytes 0xFF) at ``pos``."""
    first = blob.peek(pos, 1)
    if not first:
        raise blob.fail(f"the JPEG ends at offset {pos} before its image data (no SOS or EOI)")
    if first != b"\xff":
        raise blob.fail(f"expected a JPEG marker at offset {pos}, found byte 0x{first[0]:02X}")
    pos += 1
    while True:   # fill bytes, skipped a window at a time
        window = blob.peek(pos, 4096)
        if not window:
            raise blob.fail(f"the JPEG ends at offset {pos} inside a marker")
        rest = window.lstrip(b"\xff")
        pos += len(window) - len(rest)
        if rest:
            return pos


# ====================================================================== PNG
def _png_exif(blob: _Blob) -> bytes | None:
    """The data of the first ``eXIf`` chunk (its CRC checked) before IEND, or None."""
    pos = len(PNG_SIGNATURE)
    for _ in range(MAX_CHUNKS):
        if pos == blob.size:
            raise blob.fail(f"the PNG ends at offset {pos} without an IEND chunk")
        length, kind = struct.unpack(">I4s", blob.read(pos, 8, "PNG chunk header"))
        name = kind.decode("latin-1")
        if length > 0x7FFFFFFF:
            raise blob.fail(f"PNG chunk {name!r} at offset {pos} has length {length} (over 2^31 - 1)")
        if pos + 12 + length > blob.size:
            raise blob.fail(f"PNG chunk {name!r} at offset {pos} (length {length}) runs past the end "
                            f"of the file ({blob.size} bytes)")
        if kind == b"eXIf":
            if length > MAX_BLOCK:
                raise blob.fail(f"PNG eXIf chunk at offset {pos} has {length} bytes, more than "
                                f"the {MAX_BLOCK} this reader accepts")
            data = blob.read(pos + 8, length, "PNG eXIf chunk")
            (crc,) = struct.unpack(">I", blob.read(pos + 8 + length, 4, "PNG eXIf CRC"))
            if zlib.crc32(kind + data) != crc:
                raise blob.fail(f"PNG eXIf chunk at offset {pos} fails its CRC (a damaged file)")
            return data
        if kind == b"IEND":
            return None
        pos += 12 + length
    raise blob.fail(f"more than {MAX_CHUNKS} PNG chunks")


# ====================================================================== HEIF (ISO BMFF)
def _boxes(blob: _Blob, start: int, end: int, where: str) -> Iterator[tuple[bytes, int, int]]:
    """``(type, payload start, box end)`` of the boxes in ``[start, end)``; ``where`` names the range."""
    pos = start
    count = 0
    while pos < end:
        count += 1
        if count > MAX_BOXES:
            raise blob.fail(f"more than {MAX_BOXES} boxes in {where}")
        if end - pos < 8:
            raise blob.fail(f"truncated box header at offset {pos} in {where} ({end - pos} bytes left)")
        size, kind = struct.unpack(">I4s", blob.read(pos, 8, "box header"))
        header = 8
        if size == 1:
            if end - pos < 16:
                raise blob.fail(f"truncated 64-bit box size at offset {pos} in {where}")
            (size,) = struct.unpack(">Q", blob.read(pos + 8, 8, "box size"))
            header = 16
        elif size == 0:
            size = end - pos
        if kind == b"uuid":
            header += 16
        name = kind.decode("latin-1")
        if size < header:
            raise blob.fail(f"box {name!r} at offset {pos} has size {size}, smaller than its {header}-byte header")
        if size > end - pos:
            raise blob.fail(f"box {name!r} at offset {pos} (size {size}) runs past the end of {where} "
                            f"(at offset {end})")
        yield kind, pos + header, pos + size
        pos += size


def _heif_exif(blob: _Blob) -> bytes | None:
    """The TIFF payload of the Exif item of a HEIF file; None for other ISO BMFF files (MP4, ...)."""
    boxes = _boxes(blob, 0, blob.size, "the file")
    kind, start, end = next(boxes)
    if end - start < 8:
        raise blob.fail(f"the ftyp box has {end - start} bytes of brands, too short for the major brand "
                        f"and minor version")
    brands = blob.read(start, min(end - start, 4096), "ftyp box")   # major, minor version, compatible
    names = {brands[:4]} | {brands[i:i + 4] for i in range(8, len(brands) - 3, 4)}
    if not names & HEIF_BRANDS:
        return None
    for kind, start, end in boxes:
        if kind == b"meta":
            return _meta_exif(blob, start, end)
    return None


def _meta_exif(blob: _Blob, start: int, end: int) -> bytes | None:
    """The Exif item of the file-level ``meta`` box (a FullBox), or None when it has none."""
    if end - start < 4:
        raise blob.fail(f"the meta box at offset {start - 8} is too short for its version and flags")
    children: dict[bytes, tuple[int, int]] = {}
    for kind, s, e in _boxes(blob, start + 4, end, "the meta box"):
        if kind in (b"iinf", b"iloc", b"idat"):
            children.setdefault(kind, (s, e))
    if b"iinf" not in children:
        return None
    item = _exif_item_id(blob, *children[b"iinf"])
    if item is None:
        return None
    if b"iloc" not in children:
        raise blob.fail(f"the Exif item {item} has no location (no iloc box)")
    s, e = children[b"iloc"]
    if e - s > MAX_TABLE:
        raise blob.fail(f"the iloc box has {e - s} bytes, more than the {MAX_TABLE} this reader accepts")
    method, extents = _item_extents(_Cursor(blob.read(s, e - s, "iloc box"), blob, "iloc box"), item)
    if method == 0:
        base, limit = 0, blob.size
    elif method == 1:
        if b"idat" not in children:
            raise blob.fail(f"the Exif item {item} is in an idat box but the meta box has none")
        base, limit = children[b"idat"]
    else:
        raise blob.fail(f"the Exif item {item} uses construction method {method}, which this reader does not read")
    return _exif_payload(blob, _item_bytes(blob, item, extents, base, limit), item)


def _exif_item_id(blob: _Blob, start: int, end: int) -> int | None:
    """The item ID of the first ``infe`` (version 2 or 3) of type ``Exif`` in ``iinf``."""
    if end - start < 4:
        raise blob.fail(f"the iinf box at offset {start - 8} is too short for its version and flags")
    version = blob.read(start, 1, "iinf version")[0]
    first = start + 4 + (2 if version == 0 else 4)
    if first > end:
        raise blob.fail(f"the iinf box at offset {start - 8} is too short for its entry count")
    for kind, s, e in _boxes(blob, first, end, "the iinf box"):
        if kind != b"infe" or e - s < 4:
            continue
        head = blob.read(s, min(e - s, 16), "infe box")
        if head[0] not in (2, 3):
            continue
        need = 12 if head[0] == 2 else 14
        if len(head) < need:
            raise blob.fail(f"the infe box at offset {s - 8} is too short ({e - s} bytes) for version {head[0]}")
        id_size = 2 if head[0] == 2 else 4     # item_ID, item_protection_index (2), item_type
        if head[id_size + 6:id_size + 10] == b"Exif":
            return int.from_bytes(head[4:4 + id_size], "big")
    return None


class _Cursor:
    """Big-endian integers read in order from an in-memory table, bounds checked."""

    def __init__(self, data: bytes, blob: _Blob, what: str):
        self.data, self.pos, self.blob, self.what = data, 0, blob, what

    def skip(self, n: int) -> None:
        if n > len(self.data) - self.pos:
            raise self.blob.fail(f"the {self.what} is truncated: {n} more bytes needed at byte {self.pos} "
                                 f"of {len(self.data)}")
        self.pos += n

    def uint(self, n: int) -> int:
        """An unsigned integer of ``n`` (0, 1, 2, 4 or 8) bytes; 0 for ``n == 0``."""
        start = self.pos
        self.skip(n)
        return int.from_bytes(self.data[start:start + n], "big")


def _item_extents(table: _Cursor, wanted: int) -> tuple[int, list[tuple[int, int]]]:
    """``(construction method, [(offset, length)])`` of item ``wanted`` in an ``iloc`` payload
    (versions 0, 1, 2), base offsets added."""
    fail = table.blob.fail
    version = table.uint(1)
    table.skip(3)
    if version > 2:
        raise fail(f"iloc version {version} is unknown (0, 1 or 2)")
    sizes = table.uint(1)
    offset_size, length_size = sizes >> 4, sizes & 15
    sizes = table.uint(1)
    base_size, index_size = sizes >> 4, (sizes & 15 if version in (1, 2) else 0)
    for name, value in (("offset", offset_size), ("length", length_size), ("base offset", base_size),
                        ("index", index_size)):
        if value not in (0, 4, 8):
            raise fail(f"iloc {name} size {value} is not 0, 4 or 8")
    count = table.uint(2 if version < 2 else 4)
    per_extent = index_size + offset_size + length_size
    for _ in range(count):
        item = table.uint(2 if version < 2 else 4)
        method = table.uint(2) & 15 if version in (1, 2) else 0
        reference = table.uint(2)
        base = table.uint(base_size)
        extents = table.uint(2)
        if item != wanted:
            table.skip(extents * per_extent)
            continue
        if reference != 0:
            raise fail(f"the Exif item {item} is in another file (data reference {reference})")
        if extents > MAX_EXTENTS:
            raise fail(f"the Exif item {item} has {extents} extents, more than {MAX_EXTENTS}")
        if per_extent == 0:   # no fields: every extent is the base offset, to the end
            return method, [(base, 0)] * extents
        found = []
        for _ in range(extents):
            table.skip(index_size)
            found.append((base + table.uint(offset_size), table.uint(length_size)))
        return method, found
    raise fail(f"the Exif item {wanted} is not in the iloc box")


def _item_bytes(blob: _Blob, item: int, extents: list[tuple[int, int]], base: int, limit: int) -> bytes:
    """The item's extents, checked to lie in ``[base, limit)``, concatenated."""
    if not extents:
        raise blob.fail(f"the Exif item {item} has no extents")
    spans = []
    total = 0
    for offset, length in extents:
        start = base + offset
        length = length or limit - start   # length 0: to the end of the data
        if start < base or length <= 0 or start + length > limit:
            raise blob.fail(f"an extent of the Exif item {item} at offset {start} (length {length}) lies "
                            f"outside the {'file' if base == 0 else 'idat box'} (offsets {base} to {limit})")
        total += length
        if total > MAX_BLOCK:
            raise blob.fail(f"the Exif item {item} has over {MAX_BLOCK} bytes, more than this reader accepts")
        spans.append((start, length))
    return b"".join(blob.read(start, length, "Exif item extent") for start, length in spans)


def _exif_payload(blob: _Blob, data: bytes, item: int) -> bytes:
    """The TIFF block of an Exif item: after a 4-byte offset to the TIFF header, that many bytes on."""
    if len(data) < 4:
        raise blob.fail(f"the Exif item {item} has {len(data)} bytes, too short for its header offset")
    (skip,) = struct.unpack(">I", data[:4])
    if skip > len(data) - 4:
        raise blob.fail(f"the Exif item {item} points its TIFF header {skip} bytes on, past its "
                        f"{len(data)} bytes")
    return data[4 + skip:]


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
