"""COCO keypoint JSON: ground-truth annotation files and detector result lists.

* Annotations ``{"images": [...], "annotations": [...], "categories": [...]}``:
  ``[x, y, v] * 17`` with visibility ``v = 0`` missing and ``v = 1, 2``
  confidence 1.0.  Each image is a frame, each annotation with keypoints a
  person.  Frame numbers: the trailing number of every image's ``file_name``
  when every image has one and no two share it; otherwise the image's index
  in ``id`` order (with a warning).  Image sizes come from ``width``/``height``.
* Results ``[{"image_id", "category_id", "keypoints": [x, y, score] * 17, "score"}]``:
  the score is the confidence, ``(0, 0, 0)`` is missing, and the frame is the
  image's index in ``image_id`` order.
"""

from __future__ import annotations

import math
from typing import Any

from .. import jsonio
from ..errors import InputError
from . import checks
from .files import trailing_number
from .layouts import layout
from .raw import FileResult, RawFrame

LAYOUT = "coco17"
_NAN = math.nan


def _keypoints(item: Any, where: str) -> list | None:
    """An annotation's or result's keypoint list, checked; None when it has no ``keypoints``."""
    if not isinstance(item, dict):
        raise InputError(f"{where}: expected an object")
    values = item.get("keypoints")
    if values is None:
        return None
    names = layout(LAYOUT).keypoints
    if not isinstance(values, list) or len(values) != 3 * len(names):
        size = len(values) if isinstance(values, list) else type(values).__name__
        raise InputError(f"{where}: 'keypoints' has {size} numbers; expected 51 (17 COCO keypoints x [x, y, v])")
    checks.check_triples(values, where, names)
    return values


def _visible(values: list) -> list[float]:
    """Ground truth ``[x, y, v]`` -> ``[u, v, 1.0]``, NaN where ``v <= 0`` (not labelled)."""
    out: list[float] = []
    for i in range(0, len(values), 3):
        if values[i + 2] > 0:
            out += [values[i], values[i + 1], 1.0]
        else:
            out += [_NAN, _NAN, _NAN]
    return out


def _scored(values: list) -> list[float]:
    """Results ``[x, y, score]``: ``(0, 0, 0)`` -> NaN, the score kept as the confidence."""
    out: list[float] = []
    for i in range(0, len(values), 3):
        x, y, c = values[i:i + 3]
        out += [_NAN, _NAN, _NAN] if x == 0 and y == 0 and c == 0 else [x, y, c]
    return out


def _image_id(value: Any, where: str) -> int:
    number = checks.whole(value)
    if number is None:
        raise InputError(f"{where}: 'image_id' {checks.describe(value)} is not an integer")
    return number


def _check_categories(doc: dict, path: str) -> None:
    names = list(layout(LAYOUT).keypoints)
    categories = doc.get("categories", [])
    if not isinstance(categories, list):
        raise InputError(f"{path}: 'categories' must be a list")
    for k, category in enumerate(categories):
        if not isinstance(category, dict) or "keypoints" not in category:
            continue
        given = category["keypoints"]
        if not isinstance(given, list) or not all(isinstance(n, str) for n in given) or given != names:
            raise InputError(f"{path}: categories[{k}] 'keypoints' is not the 17 COCO keypoint names "
                             f"({', '.join(names)})")


def _images(doc: dict, path: str) -> list[dict]:
    images = doc.get("images")
    if images is None:
        return []
    if not isinstance(images, list):
        raise InputError(f"{path}: 'images' must be a list")
    out, seen = [], set()
    for k, image in enumerate(images):
        where = f"{path}: images[{k}]"
        if not isinstance(image, dict):
            raise InputError(f"{where}: expected an object with 'id'")
        image_id = checks.whole(image.get("id"))
        if image_id is None:
            raise InputError(f"{where}: 'id' {checks.describe(image.get('id'))} is not an integer")
        if image_id in seen:
            raise InputError(f"{where}: image id {image_id} appears twice")
        seen.add(image_id)
        size = None
        if "width" in image or "height" in image:
            size = checks.image_size(image.get("width"), image.get("height"), where)
        name = image.get("file_name")
        out.append({"id": image_id, "name": name if isinstance(name, str) else None, "size": size})
    return sorted(out, key=lambda im: im["id"])


def _frame_numbers(images: list[dict], path: str, warnings: list[str]) -> list[int]:
    named = [trailing_number(im["name"]) if im["name"] else None for im in images]
    if images and all(n is not None for n in named) and len(set(named)) == len(named):
        return [int(n) for n in named]  # type: ignore[arg-type]
    if images:
        warnings.append(f"{path}: not every image file_name ends in a distinct frame number; "
                        "frames are numbered by image id order (0, 1, ...)")
    return list(range(len(images)))


def _annotations(doc: dict, path: str) -> FileResult:
    _check_categories(doc, path)
    annotations = doc.get("annotations")
    if not isinstance(annotations, list):
        raise InputError(f"{path}: 'annotations' must be a list")
    images = _images(doc, path)
    known = {im["id"] for im in images}
    people: dict[int, list[list[float]]] = {}
    without = 0
    for k, item in enumerate(annotations):
        where = f"{path}: annotations[{k}]"
        values = _keypoints(item, where)
        if values is None:
            without += 1
            continue
        image_id = _image_id(item.get("image_id"), where)
        if images and image_id not in known:
            raise InputError(f"{where}: image_id {image_id} is not in 'images'")
        people.setdefault(image_id, []).append(_visible(values))
    if not images:
        images = [{"id": i, "name": None, "size": None} for i in sorted(people)]
    warnings: list[str] = []
    if without:
        warnings.append(f"{path}: {without} annotation(s) without 'keypoints' ignored")
    frames = [RawFrame(n, path, f"{path}: image {checks.describe(im['name'])} (id {checks.describe(im['id'])})",
                       people.get(im["id"], []), im["size"])
              for n, im in zip(_frame_numbers(images, path, warnings), images)]
    return FileResult(path, LAYOUT, frames, warnings)


def _results(doc: list, path: str) -> FileResult:
    people: dict[int, list[list[float]]] = {}
    for k, item in enumerate(doc):
        where = f"{path}: [{k}]"
        values = _keypoints(item, where)
        if values is None:
            raise InputError(f"{where}: a detection result needs 'keypoints'")
        people.setdefault(_image_id(item.get("image_id"), where), []).append(_scored(values))
    frames = [RawFrame(n, path, f"{path}: image_id {checks.describe(image_id)}", people[image_id])
              for n, image_id in enumerate(sorted(people))]
    return FileResult(path, LAYOUT, frames)


def read(path: str, doc: Any) -> FileResult:
    """The frames of the COCO file ``path`` (``doc``: its parsed JSON, when already read)."""
    if doc is None:
        doc = jsonio.load(path)
    if isinstance(doc, dict) and "annotations" in doc:
        return _annotations(doc, path)
    if isinstance(doc, list) and doc:
        return _results(doc, path)
    raise InputError(f"{path}: not COCO keypoint JSON: expected an object with 'annotations' "
                     "or a non-empty list of detection results")
