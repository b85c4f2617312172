"""core.camera.lens: lens settings to a focal length in pixels, from EXIF facts or typed; refused
values are typed errors naming what is wrong."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from helpers import SOME
from core.camera import lens
from core.camera.exif import ExifLens
from core.errors import InputError, PhotoPoseError


def test_a_35mm_equivalent_spans_the_frame_s_diagonal():
    # a 36 x 24 mm frame at 36 mm equivalent sees its own width at the focal distance
    assert lens.Lens(focal_35mm=36.0).focal_px(3600, 2400) == pytest.approx(3600.0, rel=1e-12)
    # a phone's 26 mm on a 1080 x 1920 portrait: 26 / 43.267 of the 2202.9 px diagonal
    assert lens.parse_lens("26").focal_px(1080, 1920) == pytest.approx(26 / math.hypot(36, 24) * math.hypot(1080, 1920))


def test_a_focal_length_with_its_sensor_spans_the_longer_side():
    assert lens.parse_lens("4.25:5.6").focal_px(4000, 3000) == pytest.approx(4.25 / 5.6 * 4000)
    assert lens.parse_lens("4.25:5.6").focal_px(3000, 4000) == pytest.approx(4.25 / 5.6 * 4000)


@SOME
@given(f=st.floats(1.0, 4000.0), w=st.integers(16, 8000), h=st.integers(16, 8000))
def test_blender_s_lens_on_a_36mm_sensor_gives_the_same_focal_back(f, w, h):
    focal = lens.Lens(focal_35mm=f).focal_px(w, h)
    blender = lens.blender_lens_mm(focal, w, h)
    # Blender: sensor_fit AUTO, sensor_width 36 mm over the longer side
    assert blender / 36.0 * max(w, h) == pytest.approx(focal, rel=1e-12)


def test_unknown_is_orthographic_and_says_so():
    assert lens.ORTHOGRAPHIC.focal_px(100, 100) is None and not lens.ORTHOGRAPHIC.known
    assert lens.ORTHOGRAPHIC.describe().startswith("unknown: orthographic")
    assert lens.parse_lens("26").describe() == "26 mm (35 mm equiv.), typed"
    assert lens.Lens(focal_35mm=26.0, source="exif").describe() == "26 mm (35 mm equiv.), from the photo's EXIF"


@pytest.mark.parametrize("text, words", [("", "MM (35 mm-equivalent)"), ("abc", "MM (35 mm-equivalent)"),
                                         ("26:", "MM:SENSOR_MM"), ("1:2:3", "MM:SENSOR_MM"),
                                         ("nan", "MM:SENSOR_MM"), ("inf", "MM:SENSOR_MM"),
                                         ("0", "between 0.5 and 5000"), ("-26", "between 0.5 and 5000"),
                                         ("26:0", "sensor width must be between"), ("1e9", "between")])
def test_bad_lens_text_is_an_input_error_naming_it(text, words):
    with pytest.raises(InputError) as info:
        lens.parse_lens(text)
    assert words in str(info.value)


def test_a_focal_length_without_its_sensor_is_refused():
    with pytest.raises(InputError, match="needs the sensor's width"):
        lens.Lens(focal_mm=4.25)
    with pytest.raises(InputError, match="image size must be positive"):
        lens.parse_lens("26").focal_px(0, 100)
    with pytest.raises(InputError, match="source"):
        lens.Lens(source="guess")


def test_from_exif_prefers_the_35mm_equivalent_then_the_focal_plane():
    both = ExifLens(focal_mm=4.25, focal_35mm=26.0, plane_x_resolution=1000.0, plane_resolution_unit=4,
                    pixel_x_dimension=4000)
    assert lens.from_exif(both, 4000, 3000) == lens.Lens(focal_35mm=26.0, source="exif")
    plane = ExifLens(focal_mm=4.25, plane_x_resolution=1000.0, plane_resolution_unit=4, pixel_x_dimension=4000)
    got = lens.from_exif(plane, 4000, 3000)
    assert got.source == "exif" and got.sensor_mm == pytest.approx(4.0) and got.focal_mm == 4.25
    # a portrait image stored 3000 wide: the sensor over its longer side
    portrait = ExifLens(focal_mm=4.25, plane_x_resolution=1000.0, plane_resolution_unit=4, pixel_x_dimension=3000)
    assert lens.from_exif(portrait, 3000, 4000).sensor_mm == pytest.approx(4.0)
    assert lens.from_exif(None, 10, 10) is lens.ORTHOGRAPHIC
    assert lens.from_exif(ExifLens(focal_mm=4.25), 100, 100) is lens.ORTHOGRAPHIC      # no sensor size
    assert lens.from_exif(ExifLens(focal_35mm=0.1), 100, 100) is lens.ORTHOGRAPHIC     # implausible: unknown


def test_a_photo_file_s_lens(tmp_path):
    path = tmp_path / "photo.bmp"
    path.write_bytes(b"BM" + bytes(60))
    assert lens.read_photo_lens(str(path), 10, 10) is lens.ORTHOGRAPHIC
    with pytest.raises(PhotoPoseError, match="photo.jpg"):
        lens.read_photo_lens(str(tmp_path / "photo.jpg"), 10, 10)
