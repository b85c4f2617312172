# SPDX-License-Identifier: GPL-3.0-or-later
"""Detect Joints: Blender images and movies in, the core's BlazePose detector, markers and series out.

Blender keeps an image's pixels as float RGBA, bottom row first; 8-bit images hold their sRGB
bytes / 255 and float images (EXR, 16-bit PNG) linear light. :func:`image_pixels` turns either into
the top-down 8-bit sRGB array the detector reads. ``Image.pixels`` of a movie is always its first
frame, so :class:`MovieReader` has Blender's own sequencer decode each frame (a temporary scene
with the movie as its only strip, rendered to an uncompressed BMP with the Standard view
transform, so the bytes are the movie's) and removes that scene and its file afterwards.
"""

from __future__ import annotations

import os
import tempfile
from typing import Any, Iterator

import bpy
import numpy as np

from ..core.detect import images as core_images
from ..core.detect import keypoints as detected
from ..core.detect.blazepose import Pose
from ..core.errors import InputError
from ..core.keypoints import KeypointSeries
from ..core.model import Model
from . import figure, single
from . import photo as photo_io

#: Joints whose detection confidence (BlazePose visibility) is below this are left hidden (inferred).
MIN_CONFIDENCE = 0.5


def image_pixels(image: bpy.types.Image) -> np.ndarray:
    """``image`` as (H, W, 3) uint8 sRGB, top row first, or an InputError naming it."""
    width, height = image.size
    if not width or not height:
        raise InputError(f"the image '{image.name}' has no pixels (missing from disk? '{image.filepath}')")
    flat = np.empty(width * height * image.channels, dtype=np.float32)
    image.pixels.foreach_get(flat)
    pixels = flat.reshape(height, width, image.channels)[::-1]
    pixels = pixels[:, :, :3] if image.channels >= 3 else pixels[:, :, :1]   # alpha is not the photo
    if image.is_float and image.colorspace_settings.name != "Non-Color":       # float buffers are scene linear
        pixels = core_images.linear_to_srgb(pixels)
    return core_images.to_rgb8(pixels, f"the image '{image.name}'")


def read_bmp(path: str) -> np.ndarray:
    """An uncompressed 24/32-bit BMP (what :class:`MovieReader` renders) as (H, W, 3) uint8, top row first."""
    with open(path, "rb") as handle:
        data = handle.read()
    if data[:2] != b"BM" or len(data) < 54:
        raise InputError(f"{path}: Blender did not write a BMP frame")
    offset = int.from_bytes(data[10:14], "little")
    width = int.from_bytes(data[18:22], "little", signed=True)
    height = int.from_bytes(data[22:26], "little", signed=True)
    bits = int.from_bytes(data[28:30], "little")
    if bits not in (24, 32) or width <= 0 or height == 0:
        raise InputError(f"{path}: unexpected BMP frame ({bits} bits, {width}x{height})")
    stride = (width * bits // 8 + 3) & ~3
    rows = np.frombuffer(data, np.uint8, count=stride * abs(height), offset=offset).reshape(abs(height), stride)
    pixels = rows[:, :width * bits // 8].reshape(abs(height), width, bits // 8)[:, :, 2::-1]
    return np.ascontiguousarray(pixels[::-1] if height > 0 else pixels)


class MovieReader:
    """The frames of a movie, decoded by Blender's sequencer; use as a context manager."""

    def __init__(self, image: bpy.types.Image):
        self.image = image
        self.path = bpy.path.abspath(image.filepath)
        if not os.path.isfile(self.path):
            raise InputError(f"the movie '{image.name}' is not on disk at '{self.path}'")
        self.frames = int(image.frame_duration)
        self.scene: Any = None
        self.folder: str | None = None

    def __enter__(self) -> "MovieReader":
        self.folder = tempfile.mkdtemp(prefix="photo_pose_movie_", dir=bpy.app.tempdir or None)
        scene = self.scene = bpy.data.scenes.new("Photo Pose movie frames")
        editor = scene.sequence_editor_create()
        strips = editor.strips if hasattr(editor, "strips") else editor.sequences  # 4.4+: strips
        strips.new_movie("movie", self.path, channel=1, frame_start=1)
        width, height = self.image.size
        render = scene.render
        render.resolution_x, render.resolution_y, render.resolution_percentage = int(width), int(height), 100
        render.use_sequencer, render.use_compositing = True, False
        if hasattr(render.image_settings, "media_type"):  # 5.0+
            render.image_settings.media_type = "IMAGE"
        render.image_settings.file_format = "BMP"
        render.image_settings.color_mode = "RGB"
        view = scene.view_settings
        view.view_transform, view.look, view.exposure, view.gamma = "Standard", "None", 0.0, 1.0
        scene.sequencer_colorspace_settings.name = "sRGB"
        render.filepath = os.path.join(self.folder, "frame.bmp")
        return self

    def frame(self, number: int) -> np.ndarray:
        """Movie frame ``number`` (from 0) as (H, W, 3) uint8."""
        if not 0 <= number < self.frames:
            raise InputError(f"frame {number} is outside the movie '{self.image.name}' (0-{self.frames - 1})")
        self.scene.frame_current = number + 1
        with bpy.context.temp_override(scene=self.scene):
            bpy.ops.render.render(write_still=True)
        return read_bmp(self.scene.render.filepath)

    def __exit__(self, *exc: Any) -> None:
        if self.scene is not None:
            bpy.data.scenes.remove(self.scene)
            self.scene = None
        if self.folder is not None:
            for name in os.listdir(self.folder):
                os.unlink(os.path.join(self.folder, name))
            os.rmdir(self.folder)
            self.folder = None


def series_sources(fig: Any) -> tuple[str, int]:
    """What a whole-series detection reads: ("photos", count) or ("movie", frames); InputError otherwise."""
    photo = figure.photo_of(fig)
    if photo.data.source == "MOVIE":
        return "movie", int(photo.data.frame_duration)
    if len(fig.photos) > 1:
        return "photos", len(fig.photos)
    raise InputError("the figure has one photo: use Detect Joints on it, or add several photos or a movie")


def series_frames(fig: Any) -> Iterator[tuple[int, str, np.ndarray]]:
    """``(frame number, source name, pixels)`` of every photo of the series or frame of the movie."""
    photo = figure.photo_of(fig)
    kind, count = series_sources(fig)
    if kind == "movie":
        with MovieReader(photo.data) as movie:
            for number in range(count):
                yield number, f"{photo.data.name} frame {number}", movie.frame(number)
        return
    for number, item in enumerate(fig.photos):
        if item.image is None:
            raise InputError(f"photo {number + 1} of the series has no image")
        yield number, item.image.name, image_pixels(item.image)


def current_pixels(context: bpy.types.Context, fig: Any) -> tuple[np.ndarray, str]:
    """The pixels of the photo shown now (a movie's current frame) and its name."""
    photo = figure.photo_of(fig)
    image = photo.data
    if image.source == "MOVIE":
        user = photo.image_user
        number = min(max(context.scene.frame_current - user.frame_start + user.frame_offset, 0),
                     int(image.frame_duration) - 1)
        with MovieReader(image) as movie:
            return movie.frame(number), f"{image.name} frame {number}"
    return image_pixels(image), image.name


def place(context: bpy.types.Context, fig: Any, photo: bpy.types.Object, model: Model, pose: Pose,
          min_confidence: float) -> tuple[int, list[str]]:
    """Markers where the detector found ``model``'s joints; the less confident ones removed (hidden).

    Returns how many were placed and the hidden joints. Everything is checked before a marker moves.
    """
    found = detected.joints(pose, model)
    width, height = photo_io.image_size(photo)
    pixels = np.full((len(model.observed), 2), np.nan)
    confidence = np.full(len(model.observed), np.nan)
    for j, joint in enumerate(model.observed):
        if joint in found:
            u, v, c = found[joint]
            inside = -0.5 <= u <= width + 0.5 and -0.5 <= v <= height + 0.5
            pixels[j], confidence[j] = (u, v), (c if inside else np.nan)
    missing = detected.hidden(model, confidence, min_confidence)
    pixels[missing] = np.nan
    hidden = [joint for j, joint in enumerate(model.observed) if missing[j]]
    if len(hidden) == len(model.observed):
        raise InputError(f"the person was found but none of model '{model.name}''s joints is on the photo")
    single.check_on_photo(photo, model, pixels, "detected joint")
    for j, joint in enumerate(model.observed):
        if np.isnan(pixels[j, 0]):
            photo_io.remove_marker(photo, joint)
        else:
            photo_io.set_marker(context, photo, joint, float(pixels[j, 0]), float(pixels[j, 1]),
                                confidence=float(np.nan_to_num(confidence[j])))
    figure.set_person_box(fig, (*pose.box, pose.score))
    return len(model.observed) - len(hidden), hidden


def as_series(fig: Any, model: Model, entries: list[dict], min_confidence: float) -> KeypointSeries:
    """The detected frames as the figure's keypoint series (the importers' reading and checks)."""
    if not any(e["pose_landmarks"] for e in entries):
        raise InputError(f"nobody was found in any of the {len(entries)} frames")
    return detected.series(detected.document(entries), model, min_confidence, "detected joints")


def _load_image(path: str) -> bpy.types.Image:
    try:
        return bpy.data.images.load(os.path.abspath(path), check_existing=False)
    except RuntimeError as exc:
        raise InputError(f"{path}: Blender cannot read it as an image or movie ({exc})") from None


def file_frames(path: str) -> tuple[int, Iterator[tuple[int, str, np.ndarray]]]:
    """The frames of a folder of photos (name order) or a movie file: their count and an iterator of
    ``(frame number, source name, pixels)``; each image is read by Blender and removed again."""
    if os.path.isdir(path):
        photos = core_images.photos_in(path)

        def from_photos():
            for number, each in enumerate(photos):
                image = _load_image(each)
                try:
                    yield number, os.path.basename(each), image_pixels(image)
                finally:
                    bpy.data.images.remove(image)
        return len(photos), from_photos()
    if not os.path.isfile(path):
        raise InputError(f"--photos {path}: no such folder or movie file")
    image = _load_image(path)
    if image.source != "MOVIE":
        bpy.data.images.remove(image)
        raise InputError(f"--photos {path}: a single image; give a folder of photos or a movie "
                         f"({', '.join(core_images.MOVIE_EXTENSIONS)})")

    def from_movie():
        try:
            with MovieReader(image) as movie:
                for number in range(movie.frames):
                    yield number, f"{os.path.basename(path)} frame {number}", movie.frame(number)
        finally:
            bpy.data.images.remove(image)
    return int(image.frame_duration), from_movie()


def detect_files(path: str, model: Model, box: tuple[float, float, float, float] | None, fps: float,
                 min_confidence: float | None, smooth: bool, progress) -> tuple[KeypointSeries, int]:
    """Photos or a movie -> the tracked person's keypoint series of ``model``, and how often the person
    detector ran. ``progress(stage, done, total)`` is called per frame (it may raise to cancel)."""
    from ..core.detect import tracking

    total, frames = file_frames(path)
    tracker = tracking.Tracker(box, fps=fps)
    poses, meta = [], []
    try:
        for number, name, pixels in frames:
            poses.append(tracker.step(pixels, name))
            meta.append((number, name, (pixels.shape[1], pixels.shape[0])))
            progress("detect", len(poses), total)
    finally:
        frames.close()
    if smooth:
        poses = tracking.smooth(poses, fps)
    entries = [detected.frame_entry(n, name, size, pose) for (n, name, size), pose in zip(meta, poses)]
    if not any(e["pose_landmarks"] for e in entries):
        raise InputError(f"--photos {path}: nobody was found in any of its {len(entries)} frames")
    return detected.series(detected.document(entries), model, min_confidence, path), tracker.detections
