# SPDX-License-Identifier: GPL-3.0-or-later
"""The figure's lens: read from the photo's EXIF when it is added, typed in the Photo panel, or
unknown (orthographic); turned into the focal length in pixels the core solves with.

The panel's *Lens* setting (``fig.lens_mode``): ``PHOTO`` uses the lens the photo's EXIF gives
(orthographic when it gives none), ``EQUIVALENT`` a typed 35 mm-equivalent focal length,
``SENSOR`` a typed focal length and sensor width, ``NONE`` scaled orthography.
"""

from __future__ import annotations

import os
from typing import Any

import bpy

from ..core.camera import exif
from ..core.camera import lens as core_lens
from ..core.errors import InputError
from . import figure
from . import photo as photo_io


def read_photo(fig: Any, image: bpy.types.Image) -> str:
    """Read the lens from ``image``'s file into the figure; returns what to tell the user
    (a malformed EXIF is said, never raised: the photo itself is fine)."""
    path = bpy.path.abspath(image.filepath) if image.filepath else ""
    width, height = (int(v) for v in image.size)
    found = core_lens.ORTHOGRAPHIC
    if not path or not os.path.isfile(path):
        note = "no file to read a lens from"
    else:
        try:
            found = core_lens.read_photo_lens(path, width, height)
            note = "" if found.known else f"{os.path.basename(path)} gives no focal length in its EXIF"
        except InputError as exc:            # ExifError: a malformed EXIF block
            note = f"EXIF not read: {exc}"
    values = {}
    if found.focal_35mm is not None:
        values = {"focal_35mm": found.focal_35mm}
    elif found.focal_mm is not None and found.sensor_mm is not None:
        values = {"focal_mm": found.focal_mm, "sensor_mm": found.sensor_mm}
    figure.set_photo_lens(fig, values, note)
    return note


def lens_of(fig: Any) -> core_lens.Lens:
    """The figure's lens as the panel sets it."""
    mode = fig.lens_mode
    if mode == "EQUIVALENT":
        return core_lens.Lens(focal_35mm=float(fig.lens_35mm), source="typed")
    if mode == "SENSOR":
        return core_lens.Lens(focal_mm=float(fig.lens_mm), sensor_mm=float(fig.sensor_mm), source="typed")
    if mode == "PHOTO":
        found = figure.photo_lens(fig)
        if "focal_35mm" in found:
            return core_lens.Lens(focal_35mm=found["focal_35mm"], source="exif")
        if "focal_mm" in found and "sensor_mm" in found:
            return core_lens.Lens(focal_mm=found["focal_mm"], sensor_mm=found["sensor_mm"], source="exif")
    return core_lens.ORTHOGRAPHIC


def focal_px(fig: Any) -> float | None:
    """The focal length in pixels of the figure's photo, None for orthographic (or no photo)."""
    photo = fig.photo
    if photo is None or photo.data is None or 0 in tuple(photo.data.size):
        return None
    return lens_of(fig).focal_px(*photo_io.image_size(photo))


def describe(fig: Any) -> str:
    """What the Photo panel says about the lens in use."""
    lens = lens_of(fig)
    text = lens.describe()
    focal = focal_px(fig)
    if focal is not None:
        text += f" = {focal:.0f} px"
    note = figure.photo_lens_note(fig)
    if fig.lens_mode == "PHOTO" and not lens.known and note:
        text += f" ({note})"
    return text
