"""Photos as the detector wants them: 8-bit sRGB, (height, width, 3), top row first.

:func:`to_rgb8` normalises what a caller has (grey, grey + alpha, RGB, RGBA; 8-bit, 16-bit or float
in [0, 1]); alpha is dropped (a photo's pixels are what they are under it). :func:`read_png` decodes
PNG files in plain numpy and zlib, so ``python3 -m core detect`` needs nothing else; inside Blender
every format Blender reads (JPEG, WebP, TIFF, EXR, movies) comes through its own decoder instead.
"""

from __future__ import annotations

import os
import struct
import zlib

import numpy as np

from .. import readfile
from ..errors import InputError
from ..keypoints import files

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
#: Largest photo accepted, in pixels (a 100-megapixel frame; the detector only sees 224 and 256 squares).
MAX_PIXELS = 100_000_000
#: Largest image file read, in bytes.
MAX_BYTES = 512 * 1024 * 1024
_CHANNELS = {0: 1, 2: 3, 3: 1, 4: 2, 6: 4}
#: The bit depths the PNG specification allows per colour type.
_DEPTHS = {0: (1, 2, 4, 8, 16), 2: (8, 16), 3: (1, 2, 4, 8), 4: (8, 16), 6: (8, 16)}


def to_rgb8(pixels: np.ndarray, what: str = "the photo") -> np.ndarray:
    """``pixels`` (H, W[, C]) of any common layout as (H, W, 3) uint8."""
    pixels = np.asarray(pixels)
    if pixels.ndim == 2:
        pixels = pixels[:, :, None]
    if pixels.ndim != 3 or pixels.shape[2] not in (1, 2, 3, 4) or 0 in pixels.shape:
        raise InputError(f"{what}: not an image: array of shape {pixels.shape}")
    if pixels.dtype == np.uint8:
        values = pixels
    elif pixels.dtype == np.uint16:
        values = ((pixels.astype(np.uint32) * 255 + 32767) // 65535).astype(np.uint8)
    elif np.issubdtype(pixels.dtype, np.floating):
        if not np.all(np.isfinite(pixels)):
            raise InputError(f"{what}: the pixels hold NaN or infinite values")
        wide = pixels if pixels.dtype.itemsize >= 4 else pixels.astype(np.float32)  # half floats scaled exactly
        values = np.rint(np.clip(wide, 0.0, 1.0) * 255.0).astype(np.uint8)
    else:
        raise InputError(f"{what}: pixels of type {pixels.dtype} are not supported (8-bit, 16-bit or float)")
    colour = values[:, :, :1] if values.shape[2] <= 2 else values[:, :, :3]  # alpha dropped
    return np.ascontiguousarray(np.repeat(colour, 3, axis=2) if colour.shape[2] == 1 else colour)


def linear_to_srgb(values: np.ndarray) -> np.ndarray:
    """Linear light in [0, 1] to sRGB-encoded values (Blender's float images are linear)."""
    values = np.clip(values, 0.0, 1.0)
    return np.where(values <= 0.0031308, values * 12.92, 1.055 * np.power(values, 1 / 2.4) - 0.055)


def _chunks(data: bytes, path: str):
    offset = len(PNG_SIGNATURE)
    while offset + 8 <= len(data):
        length, kind = struct.unpack(">I4s", data[offset:offset + 8])
        body = data[offset + 8:offset + 8 + length]
        if len(body) != length or offset + 12 + length > len(data):
            raise InputError(f"{path}: truncated PNG (chunk {kind.decode('latin-1')!r} cut short)")
        yield kind, body
        offset += 12 + length
        if kind == b"IEND":
            return
    raise InputError(f"{path}: truncated PNG (no IEND chunk)")


def _unfilter(raw: np.ndarray, rows: int, stride: int, bpp: int, path: str) -> np.ndarray:
    """PNG's per-row filters undone (None and Up in numpy; Sub, Average and Paeth run along the row)."""
    if raw.size != rows * (stride + 1):
        raise InputError(f"{path}: truncated PNG (image data holds {raw.size} of {rows * (stride + 1)} bytes)")
    lines = raw.reshape(rows, stride + 1)
    out = np.zeros((rows, stride), dtype=np.uint8)
    previous = np.zeros(stride, dtype=np.uint8)
    for r in range(rows):
        kind = int(lines[r, 0])
        if kind == 0:
            out[r] = lines[r, 1:]
        elif kind == 2:
            out[r] = lines[r, 1:] + previous
        elif kind in (1, 3, 4):
            current, up = bytearray(lines[r, 1:].tobytes()), previous.tobytes()
            for i in range(stride):
                left = current[i - bpp] if i >= bpp else 0
                if kind == 1:
                    value = left
                elif kind == 3:
                    value = (left + up[i]) >> 1
                else:
                    corner = up[i - bpp] if i >= bpp else 0
                    p = left + up[i] - corner
                    pa, pb, pc = abs(p - left), abs(p - up[i]), abs(p - corner)
                    value = left if pa <= pb and pa <= pc else (up[i] if pb <= pc else corner)
                current[i] = (current[i] + value) & 0xFF
            out[r] = np.frombuffer(bytes(current), dtype=np.uint8)
        else:
            raise InputError(f"{path}: damaged PNG (row {r} has filter type {kind})")
        previous = out[r]
    return out


def read_png_size(path: str) -> tuple[int, int]:
    """A PNG file's (width, height) from its header, or an InputError naming the file."""
    head = readfile.read_bytes(path, limit=24)
    if not head.startswith(PNG_SIGNATURE) or head[12:16] != b"IHDR":
        raise InputError(f"{path}: not a PNG file (this command reads PNG; other formats are read "
                         "inside Blender: the batch command's --photos or Detect Joints)")
    return struct.unpack(">II", head[16:24])


def read_png(path: str) -> np.ndarray:
    """A PNG file as (H, W, 3) uint8 sRGB (8- or 16-bit, grey, palette, alpha; not interlaced)."""
    data = readfile.read_bytes(path, cap=MAX_BYTES)
    if not data.startswith(PNG_SIGNATURE):
        raise InputError(f"{path}: not a PNG file (this command reads PNG; other formats are read "
                         "inside Blender: the batch command's --photos or Detect Joints)")
    header, palette, parts = None, None, []
    for kind, body in _chunks(data, path):
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"PLTE":
            palette = np.frombuffer(body, dtype=np.uint8).reshape(-1, 3)
        elif kind == b"IDAT":
            parts.append(body)
    if header is None:
        raise InputError(f"{path}: damaged PNG (no IHDR chunk)")
    width, height, depth, colour, _, _, interlace = header
    if colour not in _CHANNELS or depth not in _DEPTHS[colour]:
        raise InputError(f"{path}: damaged PNG (colour type {colour}, bit depth {depth})")
    if interlace:
        raise InputError(f"{path}: interlaced PNG is not supported; save it without interlacing")
    if width * height > MAX_PIXELS or not width or not height:
        raise InputError(f"{path}: {width}x{height} pixels is outside 1..{MAX_PIXELS:,} pixels")
    channels = _CHANNELS[colour]
    bits = depth * channels
    stride = (width * bits + 7) // 8
    try:
        raw = np.frombuffer(zlib.decompress(b"".join(parts)), dtype=np.uint8)
    except zlib.error as error:
        raise InputError(f"{path}: damaged PNG image data ({error})") from None
    rows = _unfilter(raw, height, stride, max(1, bits // 8), path)
    if depth == 16:
        pixels = rows.view(">u2").reshape(height, width, channels).astype(np.uint16)
    elif depth == 8:
        pixels = rows.reshape(height, width, channels)
    else:
        unpacked = np.unpackbits(rows, axis=1).reshape(height, -1, depth)
        weights = 1 << np.arange(depth - 1, -1, -1)
        pixels = (unpacked * weights).sum(axis=2)[:, :width].astype(np.uint8)
        if colour == 0:
            pixels = (pixels * (255 // ((1 << depth) - 1))).astype(np.uint8)
        pixels = pixels[:, :, None]
    if colour == 3:
        if palette is None:
            raise InputError(f"{path}: damaged PNG (a palette image without PLTE)")
        index = pixels[:, :, 0]
        if index.max() >= len(palette):
            raise InputError(f"{path}: damaged PNG (palette index {int(index.max())} of {len(palette)})")
        pixels = palette[index]
    return to_rgb8(pixels, path)


IMAGE_EXTENSIONS = (".png", ".jpg", ".jpeg", ".webp", ".tif", ".tiff", ".bmp", ".exr", ".tga")
MOVIE_EXTENSIONS = (".mp4", ".mov", ".avi", ".mkv", ".webm", ".m4v", ".mpg", ".mpeg")


def photos_in(folder: str) -> list[str]:
    """The image files of ``folder`` in natural order (``frame_2`` before ``frame_10``, as Add Photo and the
    keypoint importers sort a series), or an InputError naming it."""
    if not os.path.isdir(folder):
        raise InputError(f"{folder}: no such folder")
    names = sorted((n for n in os.listdir(folder) if n.lower().endswith(IMAGE_EXTENSIONS)), key=files.natural_key)
    paths = [os.path.join(folder, n) for n in names if os.path.isfile(os.path.join(folder, n))]
    if not paths:
        raise InputError(f"{folder}: no photos in it (looked for {', '.join(IMAGE_EXTENSIONS)})")
    return paths
