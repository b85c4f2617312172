"""core.detect.images: photos as 8-bit RGB (to_rgb8, linear_to_srgb), the numpy PNG reader, photos_in.

The PNG reader is checked against Pillow (files Pillow writes, every colour type it writes) and
against PNG files built here byte by byte with zlib (every colour type and bit depth of the PNG
specification, explicit filter bytes 0..4 per row so None, Sub, Up, Average and Paeth are all
undone), and on damaged files, which must be refused with an InputError naming the file.
"""

from __future__ import annotations

import io
import math
import struct
import zlib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from helpers import FEW, ROOT, SOME, seeds
from core.errors import InputError, PhotoPoseError
from core.detect import blazepose, images

Image = pytest.importorskip("PIL.Image")


# ====================================================================== a PNG writer for the tests
def _chunk(kind: bytes, body: bytes) -> bytes:
    return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF)


def _paeth(a: int, b: int, c: int) -> int:
    p = a + b - c
    pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
    return a if pa <= pb and pa <= pc else (b if pb <= pc else c)


def _filtered(kind: int, row: bytes, prior: bytes, bpp: int) -> bytes:
    """One scanline encoded with PNG filter ``kind`` (the specification's section 9)."""
    out = bytearray()
    for i, x in enumerate(row):
        a = row[i - bpp] if i >= bpp else 0
        b = prior[i]
        c = prior[i - bpp] if i >= bpp else 0
        predictor = (0, a, b, (a + b) // 2, _paeth(a, b, c))[kind]
        out.append((x - predictor) % 256)
    return bytes([kind]) + bytes(out)


def _scanlines(samples: np.ndarray, depth: int) -> list[bytes]:
    """``samples`` (H, W, C) as packed scanlines of ``depth`` bits a sample, most significant first."""
    rows = []
    for line in samples:
        if depth == 16:
            rows.append(line.astype(">u2").tobytes())
        elif depth == 8:
            rows.append(line.astype(np.uint8).tobytes())
        else:
            bits = np.unpackbits(line.reshape(-1, 1).astype(np.uint8), axis=1)[:, 8 - depth:]
            rows.append(np.packbits(bits.ravel()).tobytes())
    return rows


def make_png(samples: np.ndarray, colour: int, depth: int, filters=None, palette=None, interlace=0,
             image_data: bytes | None = None) -> bytes:
    samples = samples if samples.ndim == 3 else samples[:, :, None]
    height, width, channels = samples.shape
    bpp = max(1, channels * depth // 8)
    lines, prior, raw = _scanlines(samples, depth), None, b""
    for r, line in enumerate(lines):
        prior = prior or bytes(len(line))
        raw += _filtered(0 if filters is None else filters[r % len(filters)], line, prior, bpp)
        prior = line
    out = images.PNG_SIGNATURE + _chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, depth, colour, 0, 0, interlace))
    if palette is not None:
        out += _chunk(b"PLTE", np.asarray(palette, np.uint8).tobytes())
    data = zlib.compress(raw) if image_data is None else image_data
    for k in range(0, len(data), 97):                      # several IDAT chunks
        out += _chunk(b"IDAT", data[k:k + 97])
    return out + _chunk(b"IEND", b"")


def _grey(values: np.ndarray) -> np.ndarray:
    return np.repeat(values[:, :, None], 3, axis=2).astype(np.uint8)


def _from16(values: np.ndarray) -> np.ndarray:
    return np.round(values / 257.0).astype(np.uint8)      # 65535 -> 255, the nearest 8-bit level


# ====================================================================== the reader against Pillow
def _pillow_images(seed: int, width: int, height: int) -> dict[str, "Image.Image"]:
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:height, 0:width]
    smooth = np.stack([x * 7 + y, y * 5, (x + 2 * y) * 3], axis=-1) % 256
    noise = rng.integers(0, 256, (height, width, 3))
    rgb = np.where(rng.random((height, width, 1)) < 0.3, noise, smooth).astype(np.uint8)
    rgba = np.concatenate([rgb, rng.integers(0, 256, (height, width, 1), dtype=np.uint8)], axis=2)
    base = Image.fromarray(rgb)
    out = {mode: base.convert(mode) for mode in ("RGB", "L", "1", "P")}
    out["RGBA"] = Image.fromarray(rgba)
    out["LA"] = Image.fromarray(rgba).convert("LA")
    for colours in (2, 4, 16):                             # 1-, 2- and 4-bit palettes
        p = Image.new("P", (width, height))
        p.putpalette(rng.integers(0, 256, 3 * colours).tolist())
        p.putdata(rng.integers(0, colours, width * height).tolist())
        out[f"P{colours}"] = p
    return out


def _header(data: bytes) -> tuple:
    return struct.unpack(">IIBBBBB", data[16:29])


@FEW
@given(seed=seeds, width=st.integers(1, 40), height=st.integers(1, 30))
def test_read_png_matches_pillow_for_every_mode(tmp_path_factory, seed, width, height):
    folder = tmp_path_factory.mktemp("png")
    depths = {"RGB": 8, "L": 8, "1": 1, "P": 8, "RGBA": 8, "LA": 8, "P2": 1, "P4": 2, "P16": 4}
    for mode, picture in _pillow_images(seed, width, height).items():
        path = folder / f"{mode}.png"
        picture.save(path)
        assert _header(path.read_bytes())[2] == depths[mode], mode   # the bit depth meant
        got = images.read_png(str(path))
        want = np.asarray(Image.open(path).convert("RGB"))
        assert got.dtype == np.uint8 and got.shape == (height, width, 3), mode
        np.testing.assert_array_equal(got, want, err_msg=mode)


def test_read_png_16_bit_grey_from_pillow(tmp_path):
    rng = np.random.default_rng(5)
    values = rng.integers(0, 65536, (23, 31)).astype(np.uint16)
    values[0, :4] = [0, 65535, 128, 129]                   # 128 / 257 rounds down, 129 / 257 up
    path = tmp_path / "grey16.png"
    Image.fromarray(values).save(path)
    assert _header(path.read_bytes())[2:4] == (16, 0)
    got = images.read_png(str(path))
    np.testing.assert_array_equal(got, _grey(_from16(values)))
    np.testing.assert_array_equal(got[0, :4, 0], [0, 255, 0, 1])


def test_read_png_reads_the_walk_renders_as_pillow_does():
    for frame in (0, 7):
        path = ROOT / "samples" / "walk" / f"walk_{frame:012d}.png"
        np.testing.assert_array_equal(images.read_png(str(path)), np.asarray(Image.open(path).convert("RGB")))


# ====================================================================== hand-made PNG files
#: (colour type, bit depth) of the PNG specification, and how they read as 8-bit RGB
KINDS = [(0, 1), (0, 2), (0, 4), (0, 8), (0, 16), (2, 8), (2, 16), (3, 1), (3, 2), (3, 4), (3, 8),
         (4, 8), (4, 16), (6, 8), (6, 16)]
CHANNELS = {0: 1, 2: 3, 3: 1, 4: 2, 6: 4}


def _expected(samples: np.ndarray, colour: int, depth: int, palette: np.ndarray | None) -> np.ndarray:
    if colour == 3:
        return palette[samples[:, :, 0]]
    colourful = samples[:, :, :3] if colour in (2, 6) else samples[:, :, :1]
    if depth == 16:
        colourful = _from16(colourful)
    elif depth < 8:
        colourful = colourful * (255 // (2 ** depth - 1))   # 1 -> 255, 2 -> 85, 4 -> 17 a level
    return np.repeat(colourful, 3, axis=2).astype(np.uint8) if colourful.shape[2] == 1 else colourful.astype(np.uint8)


@SOME
@given(seed=seeds, kind=st.sampled_from(KINDS), width=st.integers(1, 19), height=st.integers(1, 12),
       order=st.permutations([0, 1, 2, 3, 4]))
def test_read_png_undoes_every_filter_for_every_colour_type(tmp_path_factory, seed, kind, width, height, order):
    colour, depth = kind
    rng = np.random.default_rng(seed)
    top = 2 ** depth
    samples = rng.integers(0, top, (height, width, CHANNELS[colour]))
    samples[rng.random((height, width)) < 0.3] = top - 1       # long runs of high values: wraps in Sub/Up
    palette = None
    if colour == 3:
        palette = rng.integers(0, 256, (min(top, 256), 3), dtype=np.uint8)
    filters = list(order) * (height // 5 + 1)                  # every filter within five rows
    path = tmp_path_factory.mktemp("png") / "made.png"
    path.write_bytes(make_png(samples, colour, depth, filters, palette))
    got = images.read_png(str(path))
    np.testing.assert_array_equal(got, _expected(samples, colour, depth, palette))


def test_hand_made_filters_are_what_pillow_reads_too(tmp_path):
    """The test's own PNG writer is right: Pillow decodes its files to the same pixels."""
    rng = np.random.default_rng(11)
    samples = rng.integers(0, 256, (10, 9, 3))
    path = tmp_path / "filters.png"
    path.write_bytes(make_png(samples, 2, 8, [0, 1, 2, 3, 4]))
    np.testing.assert_array_equal(np.asarray(Image.open(path).convert("RGB")), samples)
    np.testing.assert_array_equal(images.read_png(str(path)), samples)


# ====================================================================== refused files
def _refused(path: Path, match: str) -> InputError:
    with pytest.raises(InputError, match=match) as info:
        images.read_png(str(path))
    assert str(path) in str(info.value)
    assert isinstance(info.value, PhotoPoseError)
    return info.value


def test_damaged_and_unsupported_png_files_are_refused(tmp_path):
    rng = np.random.default_rng(2)
    samples = rng.integers(0, 256, (20, 20, 3))
    good = make_png(samples, 2, 8, [1, 2, 3, 4])
    for k, cut in enumerate((len(good) - 1, len(good) - 12, len(good) // 2, 40, 30, 9)):
        path = tmp_path / f"cut{k}.png"
        path.write_bytes(good[:cut])
        _refused(path, "truncated|damaged")

    jpeg = tmp_path / "photo.png"                                 # a JPEG under a PNG name
    Image.fromarray(samples.astype(np.uint8)).save(jpeg, format="JPEG")
    assert "PNG" in str(_refused(jpeg, "not a PNG"))

    interlaced = tmp_path / "interlaced.png"
    interlaced.write_bytes(make_png(samples, 2, 8, interlace=1))
    _refused(interlaced, "interlaced")

    garbage = tmp_path / "zlib.png"
    garbage.write_bytes(make_png(samples, 2, 8, image_data=b"\x78\x9c" + bytes(range(200))))
    _refused(garbage, "damaged PNG image data")

    short = tmp_path / "short.png"                                 # valid zlib, too few bytes for the rows
    short.write_bytes(make_png(samples, 2, 8, image_data=zlib.compress(bytes(20 * 61 - 5))))
    _refused(short, "truncated")

    raw = b"".join(bytes([5]) + bytes(60) for _ in range(20))      # filter type 5 does not exist
    bad_filter = tmp_path / "filter5.png"
    bad_filter.write_bytes(make_png(samples, 2, 8, image_data=zlib.compress(raw)))
    _refused(bad_filter, "filter type 5")

    no_palette = tmp_path / "no_plte.png"
    no_palette.write_bytes(make_png(samples[:, :, :1], 3, 8))
    _refused(no_palette, "PLTE")

    small_palette = tmp_path / "index.png"
    small_palette.write_bytes(make_png(np.full((4, 4, 1), 9), 3, 8, palette=np.zeros((4, 3))))
    _refused(small_palette, "palette index")

    bad_depth = tmp_path / "depth.png"
    bad_depth.write_bytes(make_png(samples[:, :, :1], 0, 8)[:24] + b"\x03" + make_png(samples[:, :, :1], 0, 8)[25:])
    _refused(bad_depth, "bit depth")

    huge = tmp_path / "huge.png"
    huge.write_bytes(images.PNG_SIGNATURE + _chunk(b"IHDR", struct.pack(">IIBBBBB", 20000, 20000, 8, 2, 0, 0, 0))
                     + _chunk(b"IDAT", zlib.compress(b"")) + _chunk(b"IEND", b""))
    _refused(huge, "pixels")

    _refused(tmp_path / "missing.png", "no such")


# ====================================================================== to_rgb8
shapes = st.tuples(st.integers(1, 6), st.integers(1, 6))


@SOME
@given(data=st.data(), shape=shapes, channels=st.sampled_from([None, 1, 2, 3, 4]),
       dtype=st.sampled_from([np.uint8, np.uint16]))
def test_to_rgb8_integer_layouts(data, shape, channels, dtype):
    full = shape if channels is None else shape + (channels,)
    pixels = data.draw(hnp.arrays(dtype, full))
    out = images.to_rgb8(pixels)
    assert out.dtype == np.uint8 and out.shape == shape + (3,) and out.flags.c_contiguous
    levels = pixels.astype(np.int64) if dtype == np.uint8 else _from16(pixels).astype(np.int64)
    levels = levels.reshape(shape + (-1,))
    if levels.shape[2] in (1, 2):                                  # grey (and alpha): grey in R, G and B
        np.testing.assert_array_equal(out, np.repeat(levels[:, :, :1], 3, axis=2))
    else:                                                          # RGB (and alpha): alpha dropped
        np.testing.assert_array_equal(out, levels[:, :, :3])


@SOME
@given(data=st.data(), shape=shapes, channels=st.sampled_from([1, 3, 4]),
       dtype=st.sampled_from([np.float32, np.float64]))
def test_to_rgb8_float_rounds_to_the_nearest_level(data, shape, channels, dtype):
    # values with 11 significant bits: 255 v is exact in float32, so "nearest" is unambiguous
    pixels = data.draw(hnp.arrays(dtype, shape + (channels,), elements=st.floats(-0.5, 1.5, width=16)))
    out = images.to_rgb8(pixels)
    expected = np.clip(pixels[:, :, :3] if channels > 1 else np.repeat(pixels, 3, axis=2), 0, 1).astype(float) * 255
    assert out.dtype == np.uint8 and out.shape == shape + (3,)
    assert (np.abs(out - expected) <= 0.5).all()


def test_to_rgb8_known_values_and_refusals():
    np.testing.assert_array_equal(images.to_rgb8(np.array([[0.0, 1.0, 0.5, -2.0, 7.0]]))[0, :, 0],
                                  [0, 255, 128, 0, 255])
    np.testing.assert_array_equal(images.to_rgb8(np.array([[0, 65535, 32896]], np.uint16))[0, :, 0], [0, 255, 128])
    grey_alpha = np.array([[[10, 99]]], np.uint8)
    np.testing.assert_array_equal(images.to_rgb8(grey_alpha), [[[10, 10, 10]]])
    rgba = np.array([[[1, 2, 3, 4]]], np.uint8)
    np.testing.assert_array_equal(images.to_rgb8(rgba), [[[1, 2, 3]]])
    refused = [np.zeros((4, 4, 5), np.uint8), np.zeros((4,), np.uint8), np.zeros((0, 4), np.uint8),
               np.zeros((4, 4, 3, 1), np.uint8), np.zeros((4, 4, 3), np.int32), np.zeros((4, 4), bool),
               np.array([[0.5, np.nan]]), np.array([[np.inf, 0.5]], np.float32)]
    for pixels in refused:
        with pytest.raises(InputError) as info:
            images.to_rgb8(pixels)
        assert str(info.value).startswith("the photo:")
        with pytest.raises(PhotoPoseError, match=r"^frame 3 of the movie:"):
            images.to_rgb8(pixels, "frame 3 of the movie")
    with pytest.raises(InputError, match="NaN"):
        images.to_rgb8(np.full((4, 4, 3), np.nan, np.float32))


def test_to_rgb8_half_floats_round_to_the_nearest_level():
    # scaled in float64: in float16, 0.5625 * 255 = 143.4375 became 143.5 and rounded to 144
    halves = (np.arange(0, 4096, dtype=np.float64) / 4096).astype(np.float16)
    out = images.to_rgb8(halves[None, :])[0, :, 0]
    assert np.abs(out - halves.astype(np.float64) * 255).max() <= 0.5      # the nearest level of each half float


def test_to_rgb8_output_is_what_the_detector_takes():
    out = images.to_rgb8(np.random.default_rng(0).random((40, 30)))
    assert blazepose.check_image(out) is not None


# ====================================================================== linear_to_srgb
def _srgb_to_linear(v):
    """The sRGB decoding curve (IEC 61966-2-1), written the other way round."""
    v = np.asarray(v, dtype=float)
    return np.where(v <= 0.04045, v / 12.92, ((v + 0.055) / 1.055) ** 2.4)


@SOME
@given(value=st.floats(0.0, 1.0))
def test_linear_to_srgb_inverts_the_srgb_curve(value):
    encoded = float(images.linear_to_srgb(np.array(value)))
    assert 0.0 <= encoded <= 1.0
    assert float(_srgb_to_linear(encoded)) == pytest.approx(value, abs=1e-6)


def test_linear_to_srgb_known_values():
    got = images.linear_to_srgb(np.array([0.0, 0.001, 0.18, 0.5, 1.0, -0.5, 3.0]))
    np.testing.assert_allclose(got, [0.0, 0.01292, 0.4613561, 0.7353570, 1.0, 0.0, 1.0], atol=1e-6)
    ramp = images.linear_to_srgb(np.linspace(0, 1, 1001))
    assert (np.diff(ramp) > 0).all()                                    # monotonic, no jump at the knee
    knee = 0.0031308
    assert float(images.linear_to_srgb(np.array(knee))) == pytest.approx(
        float(images.linear_to_srgb(np.array(knee + 1e-9))), abs=1e-6)


# ====================================================================== photos_in
def test_photos_in_lists_image_files_in_name_order(tmp_path):
    for name in ("b.png", "a.JPG", "c.txt", "d.tiff", "notes.json"):
        (tmp_path / name).write_bytes(b"x")
    (tmp_path / "e.png").mkdir()                                        # a folder, not a photo
    assert images.photos_in(str(tmp_path)) == [str(tmp_path / n) for n in ("a.JPG", "b.png", "d.tiff")]
    series = tmp_path / "series"
    series.mkdir()
    for name in ("frame_10.png", "frame_2.png", "frame_1.png"):
        (series / name).write_bytes(b"x")
    # natural order, as Add Photo and the keypoint importers sort a series
    assert images.photos_in(str(series)) == [str(series / n) for n in ("frame_1.png", "frame_2.png", "frame_10.png")]
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "readme.txt").write_text("nothing")
    with pytest.raises(InputError, match="no photos") as info:
        images.photos_in(str(empty))
    assert str(empty) in str(info.value)
    with pytest.raises(InputError, match="no such folder"):
        images.photos_in(str(tmp_path / "nowhere"))


def test_png_colour_types_refuse_bit_depths_the_specification_forbids(tmp_path):
    # e.g. RGB at 4 bits: the PNG specification allows only 8 and 16 bits for colour type 2
    header = struct.pack(">IIBBBBB", 4, 4, 4, 2, 0, 0, 0)

    def chunk(tag: bytes, body: bytes) -> bytes:
        return struct.pack(">I", len(body)) + tag + body + struct.pack(">I", zlib.crc32(tag + body) & 0xFFFFFFFF)

    path = tmp_path / "rgb4.png"
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(bytes(4 * 7)))
                     + chunk(b"IEND", b""))
    with pytest.raises(InputError, match="rgb4.png: damaged PNG .colour type 2, bit depth 4"):
        images.read_png(str(path))
