"""OpenPose JSON: one file per frame, ``{"people": [{"pose_keypoints_2d": [x, y, c, ...]}, ...]}``.

The layout follows from the array length: 75 numbers are BODY_25, 54 are
COCO-18.  OpenPose writes ``(0, 0, 0)`` for an undetected keypoint; those
become missing.  The frame number is the trailing number of the file name
(``video_000000000012_keypoints.json`` -> 12), or the file's index in natural
order when some name has no number.
"""

from __future__ import annotations

from typing import Any

from .. import jsonio
from ..errors import InputError
from . import checks
from .layouts import layout
from .raw import FileResult, RawFrame

LAYOUT_BY_LENGTH = {75: "openpose_body25", 54: "openpose_coco18"}


def _layout_of(values: list, where: str) -> str:
    name = LAYOUT_BY_LENGTH.get(len(values))
    if name is None:
        raise InputError(f"{where}: pose_keypoints_2d has {len(values)} numbers; expected 75 "
                         "(BODY_25: 25 keypoints x [x, y, c]) or 54 (COCO-18: 18 x [x, y, c])")
    return name


def read(path: str, doc: Any, frame: int) -> FileResult:
    """The one frame of the OpenPose file ``path`` (``doc``: its parsed JSON, when already read)."""
    if doc is None:
        doc = jsonio.load(path)
    if not isinstance(doc, dict) or not isinstance(doc.get("people"), list):
        raise InputError(f"{path}: not OpenPose JSON: expected an object with a 'people' list")
    people = []
    found: str | None = None
    for index, person in enumerate(doc["people"]):
        where = f"{path}: person {index}"
        if not isinstance(person, dict) or not isinstance(person.get("pose_keypoints_2d"), list):
            raise InputError(f"{where}: expected an object with a 'pose_keypoints_2d' list")
        values = person["pose_keypoints_2d"]
        name = _layout_of(values, where)
        if found is not None and name != found:
            raise InputError(f"{where}: {layout(name).title} keypoints ({len(values)} numbers) but "
                             f"person 0 has {layout(found).title}; one layout per file")
        found = name
        checks.check_triples(values, where, layout(name).keypoints)
        people.append(values)
    return FileResult(path, found, [RawFrame(frame, path, path, people)], zeros_missing=True,
                      used_name_frame=True)
