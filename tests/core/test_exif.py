"""core.camera.exif: a photo's focal length, 35 mm equivalent, focal-plane resolution, make and
model read from JPEG, PNG, HEIF and TIFF files built here by an independent writer (TIFF 6.0,
JPEG APP1, PNG eXIf, ISO/IEC 23008-12 items); unknown and absurd values are None; every hostile,
truncated or mutated file is an ``ExifError`` naming the file, or reads, and nothing else."""

from __future__ import annotations

import io
import math
import os
import struct
import sys
import zlib

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from helpers import MANY, SOME
from core.camera import exif as exif_module
from core.camera.exif import ExifError, ExifLens, lens_from_bytes, parse_tiff, read_lens, sensor_width_mm
from core.errors import InputError, PhotoPoseError

#: Deterministic fuzzing: the same examples every run, no example database.
FUZZ = settings(MANY, derandomize=True, database=None)
FUZZ_FEW = settings(SOME, derandomize=True, database=None)


# ====================================================================== an independent writer
BYTE, ASCII, SHORT, LONG, RATIONAL, SBYTE, UNDEFINED, SSHORT, SLONG, SRATIONAL, FLOAT, DOUBLE = range(1, 13)
FORMAT = {BYTE: "B", SHORT: "H", LONG: "I", SBYTE: "b", SSHORT: "h", SLONG: "i", FLOAT: "f", DOUBLE: "d"}
LITTLE, BIG = "<", ">"


class Raw:
    """An IFD entry written as given: its count and its 4-byte value/offset field as a LONG."""

    def __init__(self, count: int, field: int):
        self.count, self.field = count, field


def encode(order: str, kind: int, values) -> tuple[int, bytes]:
    """(count, value bytes) of a TIFF field (TIFF 6.0, section 2: Types)."""
    if kind in (ASCII, UNDEFINED):
        return len(values), bytes(values)
    if kind in (RATIONAL, SRATIONAL):
        half = "I" if kind == RATIONAL else "i"
        return len(values), b"".join(struct.pack(order + half * 2, n, d) for n, d in values)
    return len(values), struct.pack(order + FORMAT[kind] * len(values), *values)


def ifd(order: str, entries, at: int, next_ifd: int = 0) -> bytes:
    """An IFD written at offset ``at``, its values over 4 bytes after it (word aligned)."""
    entries = sorted(entries, key=lambda entry: entry[0])
    data_at = at + 2 + 12 * len(entries) + 4
    table, data = struct.pack(order + "H", len(entries)), b""
    for tag, kind, values in entries:
        if isinstance(values, Raw):
            table += struct.pack(order + "HHII", tag, kind, values.count, values.field)
            continue
        count, raw = encode(order, kind, values)
        if len(raw) <= 4:
            field = raw.ljust(4, b"\0")
        else:
            field = struct.pack(order + "I", data_at + len(data))
            data += raw + b"\0" * (len(raw) % 2)
        table += struct.pack(order + "HHI", tag, kind, count) + field
    return table + struct.pack(order + "I", next_ifd) + data


def tiff(order: str = LITTLE, ifd0=(), exif_ifd=None) -> bytes:
    """A TIFF-structured EXIF block: header, IFD0 at 8, then the Exif IFD it points to (0x8769)."""
    head = (b"II" if order == LITTLE else b"MM") + struct.pack(order + "HI", 42, 8)
    ifd0 = list(ifd0)
    if exif_ifd is None:
        return head + ifd(order, ifd0, 8)
    exif_at = 8 + len(ifd(order, ifd0 + [(0x8769, LONG, [0])], 8))
    return head + ifd(order, ifd0 + [(0x8769, LONG, [exif_at])], 8) + ifd(order, list(exif_ifd), exif_at)


PHONE_IFD0 = [(0x010F, ASCII, b"Apple\0"), (0x0110, ASCII, b"iPhone 12 Pro\0"), (0x0112, SHORT, [1]),
              (0x011A, RATIONAL, [(72, 1)]), (0x0131, ASCII, b"16.1\0")]
PHONE_EXIF = [(0x829A, RATIONAL, [(1, 120)]), (0x920A, RATIONAL, [(425, 100)]), (0xA405, SHORT, [26]),
              (0xA20E, RATIONAL, [(7200, 1)]), (0xA210, SHORT, [3]), (0xA002, LONG, [4032]),
              (0xA003, LONG, [3024]), (0x927C, UNDEFINED, b"Apple iOS\0\0\x01MM" + bytes(40))]
EXPECTED = ExifLens(focal_mm=4.25, focal_35mm=26.0, plane_x_resolution=7200.0, plane_resolution_unit=3,
                    pixel_x_dimension=4032, make="Apple", model="iPhone 12 Pro")


def phone(order: str = LITTLE) -> bytes:
    return tiff(order, PHONE_IFD0, PHONE_EXIF)


def lens_block(order: str = LITTLE, ifd0=(), **exif) -> bytes:
    """A block with the given Exif IFD entries by name: focal=(type, values) ..."""
    tags = {"focal": 0x920A, "f35": 0xA405, "res": 0xA20E, "unit": 0xA210, "width": 0xA002}
    return tiff(order, ifd0, [(tags[name], kind, values) for name, (kind, values) in exif.items()])


# ---------------------------------------------------------------- JPEG (ITU T.81, EXIF 2.32 section 4.5.4)
def segment(marker: int, payload: bytes) -> bytes:
    return b"\xff" + bytes([marker]) + struct.pack(">H", len(payload) + 2) + payload


JFIF = segment(0xE0, b"JFIF\0\x01\x02\0\0\x01\0\x01\0\0")
XMP = segment(0xE1, b"http://ns.adobe.com/xap/1.0/\0<x:xmpmeta/>")


def jpeg(block: bytes | None = None, before=(), after=()) -> bytes:
    """SOI, APP0 JFIF, [extra], APP1 Exif, DQT, SOF0, SOS, entropy-coded bytes, EOI."""
    parts = [b"\xff\xd8", JFIF, *before]
    if block is not None:
        parts.append(segment(0xE1, b"Exif\0\0" + block))
    parts += [*after, segment(0xDB, b"\0" + bytes(range(64))),
              segment(0xC0, struct.pack(">BHHB", 8, 16, 16, 1) + b"\x01\x11\x00"),
              segment(0xDA, b"\x01\x01\x00\x00\x3f\x00"), b"\x12\x34\xff\x00\x56\xff\xd0\x78", b"\xff\xd9"]
    return b"".join(parts)


# ---------------------------------------------------------------- PNG (eXIf)
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def chunk(kind: bytes, data: bytes, crc: int | None = None) -> bytes:
    crc = zlib.crc32(kind + data) if crc is None else crc
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", crc)


def png(block: bytes | None = None, exif_after_idat: bool = False) -> bytes:
    ihdr = chunk(b"IHDR", struct.pack(">IIBBBBB", 1, 1, 8, 2, 0, 0, 0))
    idat = chunk(b"IDAT", zlib.compress(b"\0\xff\x00\x00"))
    exif = chunk(b"eXIf", block) if block is not None else b""
    body = ihdr + chunk(b"tEXt", b"Software\0test") + (idat + exif if exif_after_idat else exif + idat)
    return PNG_SIGNATURE + body + chunk(b"IEND", b"")


# ---------------------------------------------------------------- HEIF (ISO/IEC 23008-12 on ISO BMFF)
def uint(size: int, value: int) -> bytes:
    return value.to_bytes(size, "big") if size else b""


def box(kind: bytes, payload: bytes, large: bool = False) -> bytes:
    if large:
        return struct.pack(">I4sQ", 1, kind, len(payload) + 16) + payload
    return struct.pack(">I4s", len(payload) + 8, kind) + payload


def full_box(kind: bytes, version: int, payload: bytes, flags: int = 0) -> bytes:
    return box(kind, struct.pack(">I", version << 24 | flags) + payload)


def infe(version: int, item: int, kind: bytes) -> bytes:
    head = uint(2, item) if version == 2 else uint(4, item)
    return full_box(b"infe", version, head + uint(2, 0) + kind + b"\0")


def iloc(version: int, items, offset_size=4, length_size=4, base_size=0, method=0, reference=0) -> bytes:
    """``items``: (item ID, base offset, [(offset, length)])."""
    out = bytes([offset_size << 4 | length_size, base_size << 4]) + uint(2 if version < 2 else 4, len(items))
    for item, base, extents in items:
        out += uint(2 if version < 2 else 4, item)
        if version in (1, 2):
            out += uint(2, method)
        out += uint(2, reference) + uint(base_size, base) + uint(2, len(extents))
        for offset, length in extents:
            out += uint(offset_size, offset) + uint(length_size, length)
    return full_box(b"iloc", version, out)


def heic(block: bytes | None = None, *, iloc_version=1, infe_version=2, offset_size=4, use_base=False,
         split=False, large_mdat=False, prefix=b"Exif\0\0", brands=(b"heic", b"mif1", b"heic"),
         iloc_first=False, shift=0, method=0, reference=0, skip=None, drop_exif_location=False,
         no_iloc=False, before_meta=b"") -> bytes:
    """ftyp, meta (hdlr, pitm, iinf, iloc), mdat holding a dummy coded image and the Exif item.

    ``shift`` moves the Exif extent, ``skip`` overrides the payload's offset to the TIFF header."""
    ftyp = box(b"ftyp", brands[0] + uint(4, 0) + b"".join(brands[1:]))
    coded = b"\x00\x00\x00\x0c\x26\x01\xaf\x12" + bytes(8)
    payload = b"" if block is None else uint(4, len(prefix) if skip is None else skip) + prefix + block

    def build(mdat_start: int) -> bytes:
        infos = [infe(infe_version, 1, b"hvc1")] + ([infe(infe_version, 2, b"Exif")] if block is not None else [])
        iinf = full_box(b"iinf", 0, uint(2, len(infos)) + b"".join(infos))
        base = mdat_start if use_base else 0
        exif_at = mdat_start + len(coded) - base + shift
        extents = ([(exif_at, 10), (exif_at + 10, len(payload) - 10)] if split
                   else [(exif_at, len(payload))])
        items = [(1, base, [(mdat_start - base, len(coded))])]
        if block is not None and not drop_exif_location:
            items.append((2, base, extents))
        location = iloc(iloc_version, items, offset_size, 4, 4 if use_base else 0, method, reference)
        hdlr = full_box(b"hdlr", 0, uint(4, 0) + b"pict" + bytes(12) + b"\0")
        pitm = full_box(b"pitm", 0, uint(2, 1))
        tables = b"" if no_iloc else location
        return full_box(b"meta", 0, hdlr + pitm + (tables + iinf if iloc_first else iinf + tables))

    header = 16 if large_mdat else 8
    start = len(ftyp) + len(before_meta) + len(build(0)) + header
    return ftyp + before_meta + build(start) + box(b"mdat", coded + payload, large=large_mdat)


CONTAINERS = {"jpeg": jpeg, "png": png, "heic": heic, "tiff": lambda block: block}


# ====================================================================== checks
def outcome(data: bytes, source: str = "fuzz.bin"):
    """The reader's result on ``data``: an ExifLens with sane fields, None, or an ExifError naming
    ``source``; anything else fails the test."""
    try:
        lens = lens_from_bytes(data, source)
    except ExifError as exc:
        assert str(exc).startswith(f"{source}: ") and len(str(exc)) > len(source) + 2
        return exc
    assert lens is None or isinstance(lens, ExifLens)
    if lens is not None:
        sane(lens)
    return lens


def sane(lens: ExifLens) -> None:
    for value, most in ((lens.focal_mm, 10_000), (lens.focal_35mm, 10_000), (lens.plane_x_resolution, math.inf)):
        assert value is None or (type(value) is float and math.isfinite(value) and 0 < value <= most)
    for value in (lens.plane_resolution_unit, lens.pixel_x_dimension):
        assert value is None or (type(value) is int and value > 0)
    for value in (lens.make, lens.model):
        assert value is None or (type(value) is str and 0 < len(value) <= 64 and value == value.strip())
    width = sensor_width_mm(lens, 4000)
    assert width is None or (math.isfinite(width) and width > 0)


def test_exif_error_is_an_input_error():
    assert issubclass(ExifError, InputError) and issubclass(ExifError, PhotoPoseError)


# ====================================================================== values
@pytest.mark.parametrize("order", [LITTLE, BIG], ids=["II", "MM"])
def test_parse_tiff_reads_the_lens(order):
    lens = parse_tiff(phone(order), "photo.jpg")
    assert lens == EXPECTED
    assert lens.focal_mm == 425 / 100 and lens.focal_35mm == 26
    assert sensor_width_mm(lens, 1000) == pytest.approx(5.6, rel=1e-12)   # 4032 px / 7200 px/cm


@pytest.mark.parametrize("order", [LITTLE, BIG], ids=["II", "MM"])
@pytest.mark.parametrize("container", sorted(CONTAINERS))
def test_every_container_gives_the_same_lens(container, order, tmp_path):
    data = CONTAINERS[container](phone(order))
    assert lens_from_bytes(data) == EXPECTED
    assert lens_from_bytes(bytearray(data)) == EXPECTED and lens_from_bytes(memoryview(data)) == EXPECTED
    path = tmp_path / "photo.gif"           # sniffed by its bytes, never by its name
    path.write_bytes(data)
    assert read_lens(path) == EXPECTED and read_lens(str(path)) == EXPECTED
    assert read_lens(os.fsencode(path)) == EXPECTED


@pytest.mark.parametrize("options", [
    dict(iloc_version=0), dict(iloc_version=2), dict(infe_version=3), dict(offset_size=8),
    dict(use_base=True), dict(split=True), dict(large_mdat=True), dict(prefix=b"", skip=0),
    dict(prefix=b"\0\0\0\0Exif\0\0", skip=10), dict(iloc_first=True), dict(brands=(b"avif", b"mif1", b"avif")),
    dict(brands=(b"mif1", b"heic")), dict(brands=(b"isom", b"mif1", b"miaf")),
    dict(before_meta=box(b"free", bytes(30)) + box(b"uuid", bytes(16) + b"x")),
    dict(iloc_version=2, infe_version=3, offset_size=8, use_base=True, split=True, large_mdat=True),
], ids=repr)
def test_heif_variants(options):
    assert lens_from_bytes(heic(phone(BIG), **options)) == EXPECTED


def test_heif_exif_in_an_idat_box_and_an_mdat_to_the_end_of_the_file():
    payload = uint(4, 6) + b"Exif\0\0" + phone()
    infos = infe(2, 7, b"Exif")
    location = iloc(1, [(7, 0, [(0, len(payload))])], method=1)
    meta = full_box(b"meta", 0, full_box(b"iinf", 0, uint(2, 1) + infos) + location + box(b"idat", payload))
    ftyp = box(b"ftyp", b"heic" + uint(4, 0) + b"mif1")
    mdat_to_end = struct.pack(">I4s", 0, b"mdat") + bytes(50)
    assert lens_from_bytes(ftyp + meta + mdat_to_end) == EXPECTED
    # extent length 0: to the end of the idat box
    location = iloc(1, [(7, 0, [(0, 0)])], method=1)
    meta = full_box(b"meta", 0, full_box(b"iinf", 0, uint(2, 1) + infos) + location + box(b"idat", payload))
    assert lens_from_bytes(ftyp + meta) == EXPECTED


def test_jpeg_variants():
    block = phone()
    fill = b"\xff\xff\xff"
    with_fill = jpeg(block).replace(b"\xff\xdb", fill + b"\xff\xdb", 1)
    assert lens_from_bytes(with_fill) == EXPECTED
    standalone = b"\xff\xd8\xff\x01\xff\xd0" + fill + JFIF[1:] + segment(0xE1, b"Exif\0\0" + block) + b"\xff\xd9"
    assert lens_from_bytes(standalone) == EXPECTED
    assert lens_from_bytes(jpeg(block, before=[XMP, segment(0xFE, b"a comment")])) == EXPECTED
    second = tiff(LITTLE, [(0x010F, ASCII, b"Second\0")])
    assert lens_from_bytes(jpeg(block, after=[segment(0xE1, b"Exif\0\0" + second)])).make == "Apple"


def test_png_variants():
    assert lens_from_bytes(png(phone(), exif_after_idat=True)) == EXPECTED
    assert lens_from_bytes(png(b"Exif\0\0" + phone(BIG))) == EXPECTED


@pytest.mark.parametrize("data", [
    jpeg(None), jpeg(None, before=[XMP]), png(None), png(None, exif_after_idat=True), heic(None),
    b"GIF89a\x01\x00\x01\x00\x80\x00\x00" + bytes(20) + b";", b"BM" + bytes(60),
    b"v/1\x01\x02\x00\x00\x00" + bytes(40), b"RIFF\x10\x00\x00\x00WEBPVP8 " + bytes(20),
    box(b"ftyp", b"isom" + uint(4, 0) + b"isomavc1") + box(b"mdat", bytes(10)),
    box(b"ftyp", b"crx " + uint(4, 1) + b"crx isom"), b"II+\0\x08\0\0\0" + bytes(16), b"just some text",
    b"\0", b"\xff",
], ids=["jpeg", "jpeg-xmp", "png", "png-after", "heic", "gif", "bmp", "exr", "webp", "mp4", "cr3",
        "bigtiff", "text", "nul", "ff"])
def test_photos_without_exif_give_none(data, tmp_path):
    assert lens_from_bytes(data) is None
    path = tmp_path / "photo.jpg"
    path.write_bytes(data)
    assert read_lens(path) is None


def test_an_exif_block_without_lens_tags_gives_an_empty_lens():
    assert parse_tiff(tiff(), "x") == ExifLens()
    assert lens_from_bytes(jpeg(tiff(BIG, exif_ifd=[]))) == ExifLens()


def test_lens_tags_in_ifd0_are_read_and_the_exif_ifd_wins():
    block = tiff(BIG, [(0x920A, RATIONAL, [(50, 1)]), (0x920E, RATIONAL, [(3000, 1)]), (0x9210, SHORT, [4])])
    lens = parse_tiff(block, "x.dng")
    assert (lens.focal_mm, lens.plane_x_resolution, lens.plane_resolution_unit) == (50.0, 3000.0, 4)
    both = tiff(LITTLE, [(0x920A, RATIONAL, [(50, 1)])], [(0x920A, RATIONAL, [(35, 1)])])
    assert parse_tiff(both, "x").focal_mm == 35.0
    # an Exif IFD's 0/0 ("unknown") is the answer: no fall back on IFD0
    unknown = tiff(LITTLE, [(0x920A, RATIONAL, [(50, 1)])], [(0x920A, RATIONAL, [(0, 0)])])
    assert parse_tiff(unknown, "x").focal_mm is None


@pytest.mark.parametrize("order", [LITTLE, BIG], ids=["II", "MM"])
@pytest.mark.parametrize("kind, values, focal", [
    (RATIONAL, [(425, 100)], 4.25), (SRATIONAL, [(425, 100)], 4.25), (SHORT, [5], 5.0), (LONG, [50], 50.0),
    (FLOAT, [4.25], 4.25), (DOUBLE, [4.25], 4.25), (BYTE, [3], 3.0), (SBYTE, [3], 3.0), (SSHORT, [7], 7.0),
    (SLONG, [70], 70.0), (RATIONAL, [(24, 1), (70, 1)], 24.0), (SHORT, [18, 55], 18.0),
    (RATIONAL, [(10000, 1)], 10000.0),
])
def test_numeric_types_are_converted(order, kind, values, focal):
    lens = parse_tiff(lens_block(order, focal=(kind, values), f35=(kind, values)), "x")
    assert lens.focal_mm == focal and type(lens.focal_mm) is float
    assert lens.focal_35mm == focal


@pytest.mark.parametrize("kind, values", [
    (RATIONAL, [(0, 0)]), (RATIONAL, [(0, 1)]), (RATIONAL, [(5, 0)]), (SRATIONAL, [(-425, 100)]),
    (SRATIONAL, [(425, -100)]), (SSHORT, [-5]), (SLONG, [-1]), (FLOAT, [math.nan]), (FLOAT, [math.inf]),
    (DOUBLE, [-math.inf]), (ASCII, b"4.25\0"),
    (UNDEFINED, b"\x01\x02\x03\x04"), (RATIONAL, []), (SHORT, []),
])
def test_unknown_negative_and_absurd_values_are_none(kind, values):
    lens = parse_tiff(lens_block(BIG, focal=(kind, values), f35=(kind, values), res=(kind, values),
                                 unit=(kind, values), width=(kind, values)), "x")
    assert lens == ExifLens()


@pytest.mark.parametrize("kind, values", [(DOUBLE, [1e300]), (RATIONAL, [(20000, 1)]), (LONG, [10001]),
                                          (RATIONAL, [(0xFFFFFFFF, 1)])])
def test_absurd_focal_lengths_are_none(kind, values):
    lens = parse_tiff(lens_block(LITTLE, focal=(kind, values), f35=(kind, values)), "x")
    assert lens.focal_mm is None and lens.focal_35mm is None


def test_integer_fields():
    def read(**tags):
        return parse_tiff(lens_block(LITTLE, **tags), "x")
    assert read(unit=(RATIONAL, [(3, 1)])).plane_resolution_unit == 3
    assert read(unit=(RATIONAL, [(5, 2)])).plane_resolution_unit is None
    assert read(unit=(SHORT, [0])).plane_resolution_unit is None
    assert read(width=(SHORT, [4032])).pixel_x_dimension == 4032
    assert read(width=(LONG, [8192])).pixel_x_dimension == 8192
    assert read(width=(LONG, [2_000_000])).pixel_x_dimension is None
    assert read(width=(LONG, [0])).pixel_x_dimension is None
    assert read(f35=(SHORT, [65535])).focal_35mm is None
    assert read(f35=(SHORT, [0])).focal_35mm is None


@pytest.mark.parametrize("raw, text", [
    (b"Canon\0\0\0", "Canon"), (b"  NIKON CORPORATION  \0", "NIKON CORPORATION"), (b"EOS\0", "EOS"),
    (b"AB", "AB"), (b"x" * 100 + b"\0", "x" * 64), (b"\0\0\0\0\0\0", None), (b"", None), (b"   \0", None),
    (b"Caf\xe9\0", "Caf\xe9"), (b"first\0second\0", "first"), (b"y" * 63 + b" z" + b"\0", "y" * 63),
])
def test_make_and_model_text(raw, text):
    lens = parse_tiff(tiff(BIG, [(0x010F, ASCII, raw), (0x0110, UNDEFINED, raw)]), "x")
    assert lens.make == text and lens.model == text
    assert parse_tiff(tiff(LITTLE, [(0x010F, BYTE, list(raw))]), "x").make == text
    assert parse_tiff(tiff(LITTLE, [(0x010F, SHORT, [65, 66])]), "x").make is None


@pytest.mark.parametrize("unit, resolution, width", [
    (2, 1524000 / 223, 22.3), (3, 7200.0, 5.6), (4, 6000 / 35.9, 35.9), (5, 1 / 1.4, 8.4),
])
def test_sensor_width_from_the_focal_plane_resolution(unit, resolution, width):
    lens = ExifLens(plane_x_resolution=resolution, plane_resolution_unit=unit,
                    pixel_x_dimension=6000 if unit != 3 else 4032)
    assert sensor_width_mm(lens, 123) == pytest.approx(width, rel=1e-12)


def test_sensor_width_needs_resolution_unit_and_width():
    lens = ExifLens(plane_x_resolution=7200.0, plane_resolution_unit=3)
    assert sensor_width_mm(lens, 4032) == pytest.approx(5.6)      # no PixelXDimension: the image's width
    assert sensor_width_mm(ExifLens(plane_x_resolution=7200.0, plane_resolution_unit=3, pixel_x_dimension=4032),
                           1008) == pytest.approx(5.6)            # PixelXDimension wins (a resized copy)
    assert sensor_width_mm(lens, 0) is None
    assert sensor_width_mm(ExifLens(plane_x_resolution=7200.0, plane_resolution_unit=1), 4032) is None
    assert sensor_width_mm(ExifLens(plane_x_resolution=7200.0, plane_resolution_unit=7), 4032) is None
    assert sensor_width_mm(ExifLens(plane_x_resolution=7200.0), 4032) is None
    assert sensor_width_mm(ExifLens(plane_resolution_unit=3, pixel_x_dimension=4032), 4032) is None
    assert sensor_width_mm(ExifLens(plane_x_resolution=1e-320, plane_resolution_unit=2), 4032) is None


def test_loops_the_reader_does_not_follow_are_harmless():
    # IFD0's next IFD (the thumbnail's) pointing at IFD0 itself, an Exif IFD pointing at itself
    order = LITTLE
    exif_at = 8 + len(ifd(order, PHONE_IFD0 + [(0x8769, LONG, [0])], 8))
    ifd0 = ifd(order, PHONE_IFD0 + [(0x8769, LONG, [exif_at])], 8, next_ifd=8)
    exif_ifd = ifd(order, PHONE_EXIF + [(0x8769, LONG, [exif_at]), (0xA005, LONG, [8])], exif_at, next_ifd=exif_at)
    assert parse_tiff(b"II*\0" + struct.pack("<I", 8) + ifd0 + exif_ifd, "x") == EXPECTED


# ====================================================================== hostile input
def hostile_tiff_cases() -> dict[str, tuple[bytes, str]]:
    """EXIF blocks that must be refused, with a pattern of their message."""
    header = b"MM\0*" + struct.pack(">I", 8)
    return {
        "ifd0-beyond": (b"II*\0" + struct.pack("<I", 1000) + bytes(8),
                        r"IFD0 at offset 1000 runs past the end of the EXIF block \(16 bytes\)"),
        "ifd0-in-header": (b"II*\0" + struct.pack("<I", 4) + bytes(8), "points into the TIFF header"),
        "ifd0-truncated-count": (b"II*\0" + struct.pack("<I", 8) + b"\x01", "runs past the end"),
        "exif-pointer-to-ifd0": (tiff(LITTLE, [(0x8769, LONG, [8])]), "IFD loop"),
        "exif-pointer-beyond": (tiff(BIG, [(0x8769, LONG, [100_000])]), "EXIF IFD at offset 100000 runs past"),
        "exif-pointer-into-header": (tiff(BIG, [(0x8769, SHORT, [2])]), "points into the TIFF header"),
        "count-65535": (header + struct.pack(">H", 65535) + bytes(64), "65535 entries, more than 1000"),
        "count-1001": (header + struct.pack(">H", 1001) + bytes(12 * 1001 + 4), "1001 entries"),
        "entries-truncated": (header + struct.pack(">H", 20) + bytes(12 * 5), r"20 entries\) runs past"),
        "rational-count-overflow": (tiff(BIG, exif_ifd=[(0x920A, RATIONAL, Raw(0x40000000, 8))]),
                                    r"FocalLength.*1073741824 RATIONAL values \(8589934592 bytes\)"),
        "huge-make": (tiff(LITTLE, [(0x010F, ASCII, Raw(0xFFFFFFFF, 0xFFFFFFF0))]), "Make"),
        "value-offset-beyond": (tiff(LITTLE, [(0x0110, ASCII, Raw(20, 5000))]), "at offset 5000 run past"),
        "long-pointer-count": (tiff(LITTLE, [(0x8769, LONG, Raw(0x7FFFFFFF, 8))]), "ExifIFDPointer"),
        "byte-order": (b"XX*\0" + bytes(12), "not a TIFF byte order"),
        "magic-43": (b"II+\0" + struct.pack("<I", 8) + bytes(8), "magic number is 43"),
        "magic-0": (b"MM\0\0" + struct.pack(">I", 8) + bytes(8), "magic number is 0"),
        "short": (b"II*\0\x08", "too short for a TIFF header"),
        "empty": (b"", "too short for a TIFF header"),
    }


def heif_ftyp() -> bytes:
    return box(b"ftyp", b"heic" + uint(4, 0) + b"mif1heic")


def hostile_file_cases() -> dict[str, tuple[bytes, str]]:
    """Whole files (any container) that must be refused, with a pattern of their message."""
    cases = {f"jpeg-{name}": (jpeg(block), pattern) for name, (block, pattern) in hostile_tiff_cases().items()}
    cases["tiff-file-loop"] = (tiff(LITTLE, [(0x8769, LONG, [8])]), "IFD loop")
    cases["tiff-file-short"] = (b"MM\0*\0\0", "the file has 6 bytes, too short")
    soi = b"\xff\xd8"
    cases.update({
        "empty": (b"", "empty"),
        "jpeg-length-0": (soi + b"\xff\xe0\x00\x00" + bytes(20), "has length 0 \\(less than 2\\)"),
        "jpeg-length-1": (soi + b"\xff\xe1\x00\x01" + bytes(20), "has length 1"),
        "jpeg-segment-beyond": (soi + b"\xff\xe1\x40\x00Exif\0\0",
                                r"segment 0xFFE1 at offset 2 \(length 16384\) runs past"),
        "jpeg-garbage": (soi + b"\x00\x00\x00", "expected a JPEG marker at offset 2, found byte 0x00"),
        "jpeg-ff00": (soi + b"\xff\x00\x00", "0xFF00"),
        "jpeg-second-soi": (soi + b"\xff\xd8" + JFIF, "0xFFD8"),
        "jpeg-no-sos": (soi + JFIF, "ends at offset 20 before its image data"),
        "jpeg-only-soi": (soi, "ends at offset 2"),
        "jpeg-lone-ff": (soi + b"\xff", "inside a marker"),
        "jpeg-fill-to-the-end": (soi + b"\xff" * 10_000, "inside a marker"),
        "jpeg-truncated-length": (soi + b"\xff\xe1\x00", "length"),
        "jpeg-empty-exif": (soi + segment(0xE1, b"Exif\0\0") + b"\xff\xd9",
                            "0 bytes, too short for a TIFF header"),
        "jpeg-many-segments": (soi + segment(0xFE, b"") * 20_000 + b"\xff\xd9", "more than 10000 JPEG segments"),
        "png-length-ffffffff": (PNG_SIGNATURE + struct.pack(">I", 0xFFFFFFFF) + b"eXIf" + bytes(20),
                                "length 4294967295"),
        "png-chunk-beyond": (PNG_SIGNATURE + struct.pack(">I", 1000) + b"IDAT" + bytes(20),
                             r"'IDAT' at offset 8 \(length 1000\) runs past"),
        "png-bad-crc": (PNG_SIGNATURE + chunk(b"eXIf", phone(), crc=1234) + chunk(b"IEND", b""), "fails its CRC"),
        "png-no-iend": (PNG_SIGNATURE + chunk(b"IHDR", bytes(13)), "without an IEND chunk"),
        "png-truncated-header": (PNG_SIGNATURE + b"\0\0\0", "PNG chunk header"),
        "png-only-signature": (PNG_SIGNATURE, "without an IEND"),
        "png-empty-exif": (PNG_SIGNATURE + chunk(b"eXIf", b"") + chunk(b"IEND", b""),
                           "too short for a TIFF header"),
        "png-bad-exif": (png(tiff(LITTLE, [(0x8769, LONG, [8])])), "IFD loop"),
        "bmff-largesize-beyond": (heif_ftyp() + struct.pack(">I4sQ", 1, b"meta", 1 << 40) + bytes(8),
                                  r"'meta' at offset 24 \(size 1099511627776\) runs past"),
        "bmff-largesize-small": (heif_ftyp() + struct.pack(">I4sQ", 1, b"free", 8) + bytes(8),
                                 "size 8, smaller than its 16-byte header"),
        "bmff-largesize-truncated": (heif_ftyp() + struct.pack(">I4s", 1, b"free") + b"\0\0",
                                     "truncated 64-bit box size"),
        "bmff-size-3": (heif_ftyp() + struct.pack(">I4s", 3, b"free") + bytes(8),
                        "size 3, smaller than its 8-byte header"),
        "bmff-size-beyond": (heif_ftyp() + struct.pack(">I4s", 5000, b"meta") + bytes(8),
                             "runs past the end of the file"),
        "bmff-truncated-header": (heif_ftyp() + b"\0\0\0", "truncated box header"),
        "bmff-uuid-short": (heif_ftyp() + struct.pack(">I4s", 12, b"uuid") + bytes(4),
                            "smaller than its 24-byte header"),
        "bmff-ftyp-short": (box(b"ftyp", b"heic") + box(b"meta", bytes(4)), "ftyp box has 4 bytes"),
        "bmff-meta-short": (heif_ftyp() + box(b"meta", b"\0\0"), "too short for its version"),
        "bmff-meta-child-beyond": (heif_ftyp() + full_box(b"meta", 0, struct.pack(">I4s", 99, b"iinf")),
                                   "runs past the end of the meta box"),
        "bmff-iinf-short": (heif_ftyp() + full_box(b"meta", 0, box(b"iinf", b"\0\0")), "iinf box"),
        "bmff-iinf-no-count": (heif_ftyp() + full_box(b"meta", 0, full_box(b"iinf", 1, b"\0\0")), "entry count"),
        "bmff-infe-short": (heif_ftyp() + full_box(b"meta", 0, full_box(b"iinf", 0, uint(2, 1)
                                                                        + full_box(b"infe", 2, b"\0\x02"))),
                            "infe box .* too short"),
        "heic-extent-beyond": (heic(phone(), shift=10_000), "lies outside the file"),
        "heic-iloc-version-3": (heic(phone(), iloc_version=3), "iloc version 3"),
        "heic-offset-size-3": (heic(phone(), offset_size=3), "iloc offset size 3"),
        "heic-method-2": (heic(phone(), method=2), "construction method 2"),
        "heic-method-1-no-idat": (heic(phone(), method=1), "idat"),
        "heic-data-reference": (heic(phone(), reference=1), "another file"),
        "heic-skip-beyond": (heic(phone(), skip=1_000_000), "past its"),
        "heic-no-location": (heic(phone(), drop_exif_location=True), "not in the iloc box"),
        "heic-no-iloc": (heic(phone(), no_iloc=True), "no iloc box"),
        "heic-bad-tiff": (heic(tiff(BIG, [(0x8769, LONG, [8])])), "IFD loop"),
        "heic-many-boxes": (heif_ftyp() + box(b"free", b"") * 20_000, "more than 10000 boxes in the file"),
    })
    return cases


HOSTILE = hostile_file_cases()


@pytest.mark.parametrize("name", sorted(hostile_tiff_cases()))
def test_hostile_exif_blocks(name):
    block, pattern = hostile_tiff_cases()[name]
    with pytest.raises(ExifError, match=pattern) as info:
        parse_tiff(block, "photo.jpg")
    assert str(info.value).startswith("photo.jpg: ")


@pytest.mark.parametrize("name", sorted(HOSTILE))
def test_hostile_files(name, tmp_path):
    data, pattern = HOSTILE[name]
    with pytest.raises(ExifError, match=pattern) as info:
        lens_from_bytes(data, "hostile.bin")
    assert str(info.value).startswith("hostile.bin: ")
    path = tmp_path / "hostile.bin"
    path.write_bytes(data)
    with pytest.raises(ExifError) as from_file:
        read_lens(path)
    # the file is read lazily, the bytes at once: the same answer either way
    assert str(from_file.value).replace(str(path), "hostile.bin") == str(info.value)


@pytest.mark.parametrize("extents, pattern", [(65535, "65535 extents, more than 1024"),
                                               (1024, "over 16777216 bytes")])
def test_extents_without_fields_are_capped(extents, pattern):
    # iloc offset and length sizes 0: every extent is "the whole file", 17 kB each
    location = iloc(1, [(2, 0, [(0, 0)] * extents)], offset_size=0, length_size=0)
    meta = full_box(b"meta", 0, full_box(b"iinf", 0, uint(2, 1) + infe(2, 2, b"Exif")) + location)
    data = heif_ftyp() + meta + box(b"mdat", bytes(17_000))
    with pytest.raises(ExifError, match=pattern):
        lens_from_bytes(data)
    few = heif_ftyp() + full_box(b"meta", 0, full_box(b"iinf", 0, uint(2, 1) + infe(2, 2, b"Exif"))
                                 + iloc(1, [(2, 0, [(0, 0)] * 3)], offset_size=0, length_size=0))
    assert isinstance(outcome(few), ExifError)   # the file three times over is no TIFF block


@pytest.mark.parametrize("kind", [b"meta", b"free", b"iinf"])
def test_deep_nesting(kind):
    inner = full_box(b"iinf", 0, uint(2, 0))
    for _ in range(5000):
        inner = full_box(kind, 0, inner) if kind != b"free" else box(kind, inner)
    data = heif_ftyp() + full_box(b"meta", 0, inner)
    assert outcome(data) is None or isinstance(outcome(data), ExifError)


# ====================================================================== fuzz
VALID = {f"{name}-{'II' if order == LITTLE else 'MM'}": wrap(phone(order))
         for name, wrap in sorted(CONTAINERS.items()) for order in (LITTLE, BIG)}
VALID["heic-v2"] = heic(phone(BIG), iloc_version=2, infe_version=3, offset_size=8, use_base=True, split=True)
MAGIC = [b"\xff\xd8", b"\xff\xd8\xff\xe1", PNG_SIGNATURE, PNG_SIGNATURE + b"\0\0\0", b"\0\0\0\x18ftypheic",
         b"\0\0\0\x10ftypmif1\0\0\0\0", b"II*\0", b"MM\0*", b"II*\0\x08\0\0\0",
         b"\xff\xd8\xff\xe1\xff\xffExif\0\0II*\0"]


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(VALID))
def test_every_truncation(name):
    data = VALID[name]
    for n in range(len(data)):
        result = outcome(data[:n], "cut.jpg")
        assert result is None or isinstance(result, (ExifError, ExifLens))
    block = phone(BIG)
    for n in range(len(block)):
        try:
            sane(parse_tiff(block[:n], "cut"))
        except ExifError as exc:
            assert str(exc).startswith("cut: ")


@FUZZ
@given(data=st.binary(max_size=3000))
def test_fuzz_random_bytes(data):
    outcome(data)


@FUZZ
@given(magic=st.sampled_from(MAGIC), rest=st.binary(max_size=600))
def test_fuzz_random_bytes_after_a_magic(magic, rest):
    outcome(magic + rest)
    try:
        sane(parse_tiff(magic[-8:] + rest, "fuzz"))
    except ExifError:
        pass


@FUZZ
@given(name=st.sampled_from(sorted(VALID)),
       flips=st.lists(st.tuples(st.integers(0, 10 ** 6), st.integers(0, 255)), min_size=1, max_size=6))
def test_fuzz_byte_flips(name, flips):
    data = bytearray(VALID[name])
    for where, value in flips:
        data[where % len(data)] = value
    outcome(bytes(data))


@FUZZ
@given(name=st.sampled_from(sorted(VALID)),
       edits=st.lists(st.tuples(st.integers(0, 10 ** 6), st.integers(0, 12), st.binary(max_size=12)),
                      min_size=1, max_size=4))
def test_fuzz_insertions_and_deletions(name, edits):
    data = VALID[name]
    for where, cut, inserted in edits:
        where %= len(data) + 1
        data = data[:where] + inserted + data[where + cut:]
    outcome(data)


@FUZZ_FEW
@given(order=st.sampled_from([LITTLE, BIG]),
       words=st.lists(st.tuples(st.integers(0, 400), st.sampled_from([0, 1, 2, 3, 4, 7, 8, 12, 0xFFFF, 0xFFFFFFFF,
                                                                      0x40000000, 0x80000000]),
                                st.sampled_from([2, 4])), min_size=1, max_size=6))
def test_fuzz_tiff_fields(order, words):
    # overwrite counts, offsets and types with the interesting integers
    block = bytearray(phone(order))
    for where, value, size in words:
        where %= len(block) - size
        word = value & (256 ** size - 1)
        block[where:where + size] = word.to_bytes(size, "little" if order == LITTLE else "big")
    try:
        sane(parse_tiff(bytes(block), "fuzz"))
    except ExifError as exc:
        assert str(exc).startswith("fuzz: ")


# ====================================================================== files
def test_missing_files_directories_and_empty_files(tmp_path):
    with pytest.raises(ExifError, match=r"absent\.jpg: no such file"):
        read_lens(tmp_path / "absent.jpg")
    with pytest.raises(ExifError, match="is a directory"):
        read_lens(tmp_path)
    empty = tmp_path / "empty.jpg"
    empty.write_bytes(b"")
    with pytest.raises(ExifError, match=r"empty\.jpg: empty, expected a photo"):
        read_lens(empty)
    with pytest.raises(ExifError, match="<bytes>: empty"):
        lens_from_bytes(b"")
    with pytest.raises(ExifError, match="not a usable path"):
        read_lens("bad\0name.jpg")


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no named pipes here")
def test_a_named_pipe_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "pipe.jpg"
    os.mkfifo(fifo)
    with pytest.raises(ExifError, match=r"pipe\.jpg: is not a regular file"):
        read_lens(fifo)


def test_an_unreadable_file_is_named(tmp_path, monkeypatch):
    path = tmp_path / "locked.jpg"
    path.write_bytes(jpeg(phone()))

    def refused(name, *args, **kwargs):      # what open() does on a file without read permission
        raise PermissionError(13, "Permission denied", str(name))

    monkeypatch.setattr(exif_module, "open", refused, raising=False)   # root reads any file: simulate
    with pytest.raises(ExifError, match=r"locked\.jpg: cannot read"):
        read_lens(path)


def test_the_exif_after_a_large_image_is_found(tmp_path):
    idat = chunk(b"IDAT", bytes(3_000_000))
    data = PNG_SIGNATURE + chunk(b"IHDR", bytes(13)) + idat * 3 + chunk(b"eXIf", phone()) + chunk(b"IEND", b"")
    path = tmp_path / "big.png"
    path.write_bytes(data)
    assert read_lens(path) == EXPECTED


# ====================================================================== Pillow, when installed
def test_pillow_written_photos():
    image_module = pytest.importorskip("PIL.Image")
    tiff_plugin = pytest.importorskip("PIL.TiffImagePlugin")
    exif = image_module.Exif()
    exif[0x010F] = "NIKON CORPORATION"
    exif[0x0110] = "NIKON D750"
    sub = exif.get_ifd(0x8769)
    sub[0x920A] = tiff_plugin.IFDRational(850, 10)
    sub[0xA405] = 85
    sub[0xA20E] = tiff_plugin.IFDRational(6016 * 254, 359)
    sub[0xA210] = 2
    sub[0xA002] = 6016
    image = image_module.new("RGB", (64, 48), (120, 30, 200))
    for fmt in ("JPEG", "PNG", "TIFF"):
        buffer = io.BytesIO()
        image.save(buffer, fmt, exif=exif.tobytes())
        data = buffer.getvalue()
        lens = lens_from_bytes(data, fmt)
        assert lens is not None, fmt
        theirs = image_module.open(io.BytesIO(data)).getexif()
        assert lens.make == theirs[0x010F] == "NIKON CORPORATION"
        assert lens.model == theirs[0x0110]
        assert lens.focal_mm == float(theirs.get_ifd(0x8769)[0x920A]) == 85.0
        assert lens.focal_35mm == 85.0 and lens.plane_resolution_unit == 2 and lens.pixel_x_dimension == 6016
        assert sensor_width_mm(lens, 64) == pytest.approx(35.9, rel=1e-12)
    for fmt, extra in (("GIF", {}), ("BMP", {}), ("WEBP", {"exif": exif.tobytes()})):   # WebP's EXIF is not read
        buffer = io.BytesIO()
        image.save(buffer, fmt, **extra)
        assert lens_from_bytes(buffer.getvalue()) is None
    buffer = io.BytesIO()
    image.save(buffer, "JPEG")
    assert lens_from_bytes(buffer.getvalue()) is None
    buffer = io.BytesIO()
    image.save(buffer, "PNG")
    assert lens_from_bytes(buffer.getvalue()) is None
