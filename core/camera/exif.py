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

The reader is three modules: :mod:`.exif_containers` finds the EXIF block in a JPEG, PNG or HEIF;
:mod:`.exif_tiff` holds :class:`ExifError`, :class:`ExifLens`, the bounds-checked random access
every read goes through, and the TIFF IFD and tag parsing; this one sniffs the container and is
the public API (``ExifError`` and ``ExifLens`` are importable from here, as before).
"""

from __future__ import annotations

import math
import os
import stat

from .exif_containers import PNG_SIGNATURE, _heif_exif, _jpeg_exif, _png_exif
from .exif_tiff import ExifError, ExifLens, _Blob, _BytesBlob, _FileBlob, _parse_tiff

__all__ = ["ExifError", "ExifLens", "read_lens", "lens_from_bytes", "parse_tiff", "sensor_width_mm"]

#: mm per FocalPlaneResolutionUnit: 2 inch, 3 cm, 4 mm, 5 micrometre (1 "no unit" is unusable).
MM_PER_UNIT = {2: 25.4, 3: 10.0, 4: 1.0, 5: 0.001}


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


# ====================================================================== sniffing the container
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
