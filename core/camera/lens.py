"""A photo's lens as the solver needs it: a focal length in pixels, and where it came from.

A lens is given one of three ways, each a :class:`Lens`:

* a 35 mm-equivalent focal length (what phones write as EXIF ``FocalLengthIn35mmFilm`` and what
  their camera apps show: "26 mm").  It is defined over the frame's diagonal (CIPA DC-008: the
  focal length a 36 x 24 mm frame would need for the same angle of view), so
  ``focal_px = f35 / 43.27 mm x diagonal_px``;
* a real focal length with the sensor's width, both in mm: ``focal_px = focal / sensor x W``
  where ``W`` is the image's longer side in pixels (the sensor width Blender's camera uses with
  ``sensor_fit = 'AUTO'``);
* nothing known: orthographic (Taylor's scaled orthography), said plainly.

``source`` says where the lens came from: ``"exif"``, ``"typed"`` or ``"none"``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import InputError
from . import exif

#: The diagonal of a 36 x 24 mm frame, in mm.
FULL_FRAME_DIAGONAL_MM = math.hypot(36.0, 24.0)
#: Blender's default sensor width; with ``sensor_fit = 'AUTO'`` it spans the image's longer side.
BLENDER_SENSOR_MM = 36.0
SOURCES = ("exif", "typed", "none")
#: A focal length (mm) outside this range is refused as a typing or EXIF mistake.
FOCAL_RANGE_MM = (0.5, 5000.0)
SENSOR_RANGE_MM = (0.5, 500.0)


@dataclass(frozen=True)
class Lens:
    """One lens setting; every field in mm.  ``focal_35mm`` wins over ``focal_mm`` + ``sensor_mm``."""

    focal_35mm: float | None = None
    focal_mm: float | None = None
    sensor_mm: float | None = None
    source: str = "none"

    def __post_init__(self) -> None:
        if self.source not in SOURCES:
            raise InputError(f"lens source must be one of {', '.join(SOURCES)}, got {self.source!r}")
        for name, value, (low, high) in (("35 mm-equivalent focal length", self.focal_35mm, FOCAL_RANGE_MM),
                                         ("focal length", self.focal_mm, FOCAL_RANGE_MM),
                                         ("sensor width", self.sensor_mm, SENSOR_RANGE_MM)):
            if value is not None and not (isinstance(value, (int, float)) and math.isfinite(value)
                                          and low <= value <= high):
                raise InputError(f"{name} must be between {low:g} and {high:g} mm, got {value!r}"[:200])
        if self.focal_35mm is None and (self.focal_mm is None) != (self.sensor_mm is None):
            raise InputError("a focal length in mm needs the sensor's width too (or give the "
                             "35 mm-equivalent focal length)")

    @property
    def known(self) -> bool:
        return self.focal_35mm is not None or self.focal_mm is not None

    def focal_px(self, width: int, height: int) -> float | None:
        """The focal length in pixels for a ``width x height`` image; None when unknown."""
        if not (width > 0 and height > 0):
            raise InputError(f"image size must be positive, got {width} x {height}")
        if self.focal_35mm is not None:
            return self.focal_35mm / FULL_FRAME_DIAGONAL_MM * math.hypot(width, height)
        if self.focal_mm is not None and self.sensor_mm is not None:
            return self.focal_mm / self.sensor_mm * max(width, height)
        return None

    def describe(self) -> str:
        """What the panel and the batch say: "26 mm (35 mm equiv., from EXIF)", "orthographic"."""
        if self.focal_35mm is not None:
            what = f"{self.focal_35mm:g} mm (35 mm equiv.)"
        elif self.focal_mm is not None:
            what = f"{self.focal_mm:g} mm on a {self.sensor_mm:g} mm sensor"
        else:
            return "unknown: orthographic (scaled orthography, no perspective)"
        return what + {"exif": ", from the photo's EXIF", "typed": ", typed", "none": ""}[self.source]


ORTHOGRAPHIC = Lens()


def parse_lens(text: str, source: str = "typed") -> Lens:
    """``"26"`` (35 mm-equivalent mm) or ``"4.25:5.6"`` (focal mm : sensor width mm) -> :class:`Lens`."""
    parts = str(text).strip().split(":")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        values = []
    if len(values) not in (1, 2) or not all(math.isfinite(v) for v in values):
        raise InputError(f"lens must be MM (35 mm-equivalent) or MM:SENSOR_MM, got {text!r}"[:200])
    if len(values) == 1:
        return Lens(focal_35mm=values[0], source=source)
    return Lens(focal_mm=values[0], sensor_mm=values[1], source=source)


def blender_lens_mm(focal_px: float, width: int, height: int) -> float:
    """The Blender camera's ``lens`` (mm) for ``focal_px`` with :data:`BLENDER_SENSOR_MM` over the
    longer side (``sensor_fit = 'AUTO'``)."""
    return focal_px * BLENDER_SENSOR_MM / max(width, height)


def from_exif(found: "exif.ExifLens | None", width: int, height: int) -> Lens:
    """The lens a photo's EXIF gives (``width x height``: the image as stored): its 35 mm
    equivalent, else its focal length with the sensor width from the focal-plane resolution, else
    :data:`ORTHOGRAPHIC`.  Values outside the plausible ranges count as unknown."""
    if found is None:
        return ORTHOGRAPHIC
    try:
        if found.focal_35mm is not None:
            return Lens(focal_35mm=float(found.focal_35mm), source="exif")
        sensor_x = exif.sensor_width_mm(found, width)
        if found.focal_mm is not None and sensor_x is not None and width > 0:
            return Lens(focal_mm=float(found.focal_mm), sensor_mm=sensor_x * max(width, height) / width,
                        source="exif")
    except InputError:       # an implausible value: the lens is unknown, as if not written
        pass
    return ORTHOGRAPHIC


def read_photo_lens(path: str, width: int, height: int) -> Lens:
    """:func:`from_exif` of the photo at ``path`` (an :class:`core.camera.exif.ExifError` on a
    malformed file)."""
    return from_exif(exif.read_lens(path), width, height)
