"""Telling a keypoint file's format from its contents (the extension only picks JSON or CSV)."""

from __future__ import annotations

import csv
from typing import Any

from .. import jsonio
from ..errors import InputError
from .files import extension, header_line, read_text

#: The formats and what each reads, for messages.
DESCRIPTIONS = {
    "openpose": "OpenPose JSON, one file per frame ({\"people\": [{\"pose_keypoints_2d\": [...]}]})",
    "coco": "COCO keypoint JSON (annotations with images, or a list of detection results)",
    "mediapipe": "MediaPipe Pose landmarks, JSON or CSV (frame,landmark,x,y,z,visibility or frame,x0,y0,...)",
    "csv": "plain CSV frame,joint,u,v[,confidence] in pixels",
}
#: File extensions each format is read from when a directory is given.
EXTENSIONS = {"openpose": (".json",), "coco": (".json",), "mediapipe": (".json", ".csv"), "csv": (".csv",)}
ALL_EXTENSIONS = (".json", ".csv")


def unknown(path: str, why: str) -> InputError:
    known = "; ".join(f"{name}: {text}" for name, text in DESCRIPTIONS.items())
    return InputError(f"{path}: unknown keypoint format ({why}); known formats: {known}")


def classify_json(doc: Any) -> str | None:
    """The format of a parsed JSON document, None when it is none of them."""
    if isinstance(doc, dict):
        if isinstance(doc.get("people"), list):
            return "openpose"
        if "annotations" in doc:
            return "coco"
        if any(k in doc for k in _LANDMARK_KEYS) or (
                isinstance(doc.get("frames"), list) and all(map(_mediapipe_frame, doc["frames"][:1]))):
            return "mediapipe"
        return None
    if isinstance(doc, list) and doc:
        first = doc[0]
        if isinstance(first, dict) and "image_id" in first and "keypoints" in first:
            return "coco"
        if _mediapipe_frame(first):
            return "mediapipe"
    return None


_LANDMARK_KEYS = ("landmarks", "pose_landmarks")


def _mediapipe_frame(value: Any) -> bool:
    """A MediaPipe frame (a landmark list, a frame object) or a landmark, by its outside."""
    return isinstance(value, list) or (isinstance(value, dict) and (
        "x" in value or any(k in value for k in _LANDMARK_KEYS)))


def classify_header(line: str) -> str | None:
    """The format of a CSV file from its header line, None when it is neither CSV format."""
    try:
        cells = next(csv.reader([line]), [])
    except csv.Error:
        return None
    names = {c.strip().lower() for c in cells}
    if {"frame", "landmark", "x", "y"} <= names or ("frame" in names and names & {"x0", "x_0"}):
        return "mediapipe"
    if {"frame", "joint", "u", "v"} <= names:
        return "csv"
    return None


def identify(path: str) -> tuple[str | None, Any, bool]:
    """``(format or None, parsed JSON or None, whether the file is JSON)`` for one file.

    Malformed JSON raises (JSONFormatError naming file, line and column).
    """
    ext = extension(path)
    if ext == ".json" or (ext != ".csv" and read_text(path).lstrip()[:1] in ("{", "[")):
        doc = jsonio.load(path)
        return classify_json(doc), doc, True
    return classify_header(header_line(path)), None, False


def sniff(path: str) -> tuple[str, Any]:
    """``(format, parsed JSON or None)`` for one file; InputError naming the file when unknown."""
    found, doc, is_json = identify(path)
    if found is None:
        raise unknown(path, "a JSON document of no known shape" if is_json
                      else "not JSON, and no known CSV header line")
    return found, doc
