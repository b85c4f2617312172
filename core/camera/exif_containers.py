"""Finding the EXIF block of a photo in its container (part of :mod:`.exif`): JPEG's APP1
``Exif\\0\\0`` segment, PNG's ``eXIf`` chunk, HEIF's ``Exif`` item (through the file-level ``meta``
box's ``iinf`` and ``iloc``).

Each walker takes a :class:`~.exif_tiff._Blob` and returns the block's bytes (``None`` when the
container has none); :mod:`.exif` turns them into the lens facts with :mod:`.exif_tiff`.  The caps
below bound every walk and every read into memory.  Imports only the standard library and
:mod:`.exif_tiff` (for the random access).
"""

from __future__ import annotations

import struct
import zlib
from typing import Iterator

from .exif_tiff import _Blob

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
