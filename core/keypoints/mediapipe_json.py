"""MediaPipe Pose landmarks as JSON, in the shapes its Python API's results are usually saved:

* a list of frames, each a list of 33 ``{"x", "y", "z", "visibility"}``;
* a list of ``{"frame": n, "landmarks": [...]}`` (or ``"pose_landmarks"``);
* ``{"frames": [...], "image_width": w, "image_height": h}`` holding either;
* one frame per file: a bare list of 33 landmarks or ``{"landmarks": [...]}``;
* per frame, several people: ``"pose_landmarks": [[...33...], [...33...]]``
  (PoseLandmarker), and protobuf's ``{"landmark": [...]}`` for a person.

Frame numbers: a frame's ``"frame"``, else its index in the list; a
one-frame file without ``"frame"`` takes its number from the file name.
"""

from __future__ import annotations

from typing import Any

from .. import jsonio
from ..errors import InputError
from . import checks
from .mediapipe_landmarks import COUNT, LAYOUT, landmark_names, pixel_size, to_pixels
from .csvtable import SIZE_COLUMNS
from .raw import FileResult, RawFrame

_LANDMARK_KEYS = ("landmarks", "pose_landmarks")


def _own_size(obj: dict, where: str) -> tuple[int, int] | None:
    for width, height in SIZE_COLUMNS:
        if width in obj or height in obj:
            return checks.image_size(obj.get(width), obj.get(height), where)
    return None


def _is_landmark(value: Any) -> bool:
    return isinstance(value, dict) and "x" in value


def _people(value: Any, where: str) -> list[Any]:
    """A frame's landmark value as a list of people (each a list of landmarks)."""
    if isinstance(value, dict) and "landmark" in value:
        return [value["landmark"]]
    if not isinstance(value, list):
        raise InputError(f"{where}: landmarks must be a list, got {checks.describe(value)}")
    if value and _is_landmark(value[0]):
        return [value]
    return [p["landmark"] if isinstance(p, dict) and "landmark" in p else p for p in value]


def _person(landmarks: Any, where: str, size: tuple[int, int]) -> list[float]:
    if not isinstance(landmarks, list) or len(landmarks) != COUNT:
        raise InputError(f"{where}: expected a list of {COUNT} landmarks, got {checks.describe(landmarks)}")
    names = landmark_names()
    out: list[float] = []
    for k, landmark in enumerate(landmarks):
        what = f"{where}: landmark '{names[k]}'"
        if not isinstance(landmark, dict):
            raise InputError(f"{what}: expected an object with x, y, visibility, got {checks.describe(landmark)}")
        x = checks.number(landmark.get("x"), f"{what} x")
        y = checks.number(landmark.get("y"), f"{what} y")
        visibility = landmark.get("visibility")
        confidence = 1.0 if visibility is None else checks.number(visibility, f"{what} visibility")
        out.extend(to_pixels(x, y, size, what))
        out.append(confidence)
    return out


def _frame(entry: Any, where: str, path: str, default: int, file_size: tuple[int, int] | None,
           argument: tuple[int, int] | None) -> RawFrame:
    frame, size, value = default, file_size, entry
    if isinstance(entry, dict):
        if "frame" in entry:
            frame = checks.frame_number(entry["frame"], f"{where}: 'frame'")
        size = _own_size(entry, where) or file_size
        keys = [k for k in _LANDMARK_KEYS if k in entry]
        if not keys:
            raise InputError(f"{where}: a frame object needs 'landmarks' or 'pose_landmarks'")
        value = entry[keys[0]]
    elif not isinstance(entry, list):
        raise InputError(f"{where}: a frame must be a list of landmarks or an object, got {checks.describe(entry)}")
    pixels = pixel_size(size, argument, path)
    people = [_person(p, f"{where}: person {k}", pixels) for k, p in enumerate(_people(value, where))]
    return RawFrame(frame, path, where, people, size)


def _entries(doc: Any, path: str) -> tuple[list[Any], tuple[int, int] | None, bool]:
    """The frame entries, the file-wide image size, and whether the file is a single frame."""
    if isinstance(doc, dict):
        size = _own_size(doc, path)
        if "frames" in doc:
            if not isinstance(doc["frames"], list):
                raise InputError(f"{path}: 'frames' must be a list")
            return doc["frames"], size, False
        if any(k in doc for k in _LANDMARK_KEYS):
            return [doc], size, True
    elif isinstance(doc, list):
        if doc and _is_landmark(doc[0]):
            return [doc], None, True
        return doc, None, False
    raise InputError(f"{path}: not MediaPipe Pose JSON: expected a list of frames, "
                     "{\"frames\": [...]} or {\"landmarks\": [...]}")


def read(path: str, doc: Any, frame: int, image_size: tuple[int, int] | None) -> FileResult:
    """The frames of a MediaPipe JSON file; ``frame`` numbers a one-frame file without its own."""
    if doc is None:
        doc = jsonio.load(path)
    entries, file_size, single = _entries(doc, path)
    if not entries:
        raise InputError(f"{path}: no frames in the file")
    frames = [_frame(entry, path if single else f"{path}: frames[{k}]", path, frame if single else k,
                     file_size, image_size)
              for k, entry in enumerate(entries)]
    used_name = single and not (isinstance(entries[0], dict) and "frame" in entries[0])
    return FileResult(path, LAYOUT, frames, used_name_frame=used_name)
