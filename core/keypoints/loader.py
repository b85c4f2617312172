"""``load``: the files of a series, read by their format's reader, assembled into one series."""

from __future__ import annotations

import operator
import os
from typing import Any, Sequence

from .. import jsonio
from ..errors import InputError, PhotoPoseError
from ..model import Model
from . import assemble, coco, files, mediapipe, checks, openpose, plain_csv
from .detect import ALL_EXTENSIONS, EXTENSIONS, identify, sniff, unknown
from .layouts import Layout, layout, model_layout, resolve_model
from .people import PERSON_MODES
from .raw import FileResult, Notes
from .container import KeypointSeries

FORMATS: tuple[str, ...] = ("openpose", "coco", "mediapipe", "csv")
ON_ERROR = ("stop", "skip")
SKIPPED = "skipped files"
IGNORED = "files of another format"
SKIPPED_ENTRIES = "folder entries that are not files"

PathLike = str | os.PathLike


def _format_argument(value: Any) -> str:
    if value != "auto" and value not in FORMATS:
        raise InputError(f"unknown keypoint format {checks.describe(value)}; known: auto, {', '.join(FORMATS)}")
    return value


def _person_argument(value: Any) -> int | str:
    if isinstance(value, str):
        if value in PERSON_MODES:
            return value
    elif not isinstance(value, bool):
        try:
            index = operator.index(value)
        except TypeError:
            index = -1
        if index >= 0:
            return index
    raise InputError(f"person must be a person index (0, 1, ...), 'largest' or 'confident'; "
                     f"got {checks.describe(value)}")


def _on_error_argument(value: Any) -> bool:
    if value not in ON_ERROR:
        raise InputError(f"on_error must be 'stop' or 'skip', got {checks.describe(value)}")
    return value == "skip"


def _input_name(path: Any, paths: Sequence[str]) -> str:
    if isinstance(path, (str, os.PathLike)):
        return os.fspath(path)
    return f"{len(paths)} keypoint file(s) from {paths[0]}" if paths else "keypoint files"


def detect_format(path: PathLike | Sequence[PathLike]) -> str:
    """The format of a keypoint file; of a list's first file; of a directory's first file (in
    natural order) that is of a known format.

    Raises :class:`~core.errors.InputError` naming the path, with the known
    formats, when there is none (malformed JSON: :class:`~core.errors.JSONFormatError`).
    """
    paths = files.expand(path, ALL_EXTENSIONS)
    if isinstance(path, (str, os.PathLike)) and os.path.isdir(path):
        return _detect(paths, False, Notes(), os.fspath(path), True)[0]
    return sniff(paths[0])[0]


def _detect(paths: list[str], skip: bool, notes: Notes, what: str, directory: bool) -> tuple[str, int, Any]:
    """The format of the first file of a known format: ``(format, its index, its parsed JSON or None)``.

    In a directory, files of no known format are passed over (and later
    ignored); elsewhere the first file must be of one.
    """
    for k, path in enumerate(paths):
        try:
            if not directory:
                found, doc = sniff(path)
                return found, k, doc
            found, doc, _ = identify(path)
            if found is not None:
                return found, k, doc
            notes.add(IGNORED, f"{path}: not keypoints of a known format; ignored")
        except PhotoPoseError as exc:
            if not skip:
                raise
            notes.add(SKIPPED, f"skipped: {exc}")
    if directory:
        raise unknown(what, f"none of its {len(paths)} .json/.csv files is keypoints of a known format")
    raise InputError(f"{what}: no file of a known keypoint format ({len(paths)} skipped)")


def _read(fmt: str, path: str, doc: Any, frame: int, image_size: tuple[int, int] | None,
          csv_model: Model | None) -> FileResult:
    if fmt == "openpose":
        return openpose.read(path, doc, frame)
    if fmt == "coco":
        return coco.read(path, doc)
    if fmt == "mediapipe":
        return mediapipe.read(path, doc, frame, image_size)
    assert csv_model is not None
    return plain_csv.read(path, csv_model)


def _of_format(fmt: str, paths: list[str], first_doc: Any, first_identified: bool, skip: bool,
               notes: Notes) -> list[tuple[str, Any]]:
    """A directory's files of ``fmt`` with their parsed JSON (None for CSV); the others left out
    with a warning (``first_identified``: the first file is known to be of ``fmt``, its JSON ``first_doc``)."""
    out: list[tuple[str, Any]] = []
    for k, path in enumerate(paths):
        if k == 0 and first_identified:
            out.append((path, first_doc))
            continue
        try:
            kind, doc, _ = identify(path)
        except PhotoPoseError as exc:
            if not skip:
                raise
            notes.add(SKIPPED, f"skipped: {exc}")
            continue
        if kind != fmt:
            notes.add(IGNORED, f"{path}: not {fmt} keypoints ({kind or 'no known format'}); ignored")
            continue
        out.append((path, doc))
    return out


def _read_all(fmt: str, inputs: list[tuple[str, Any]], image_size: tuple[int, int] | None,
              csv_model: Model | None, skip: bool, notes: Notes) -> tuple[list[FileResult], str | None]:
    """Every file's result (a bad one raises, or with ``skip`` is left out) and their common layout.

    ``inputs``: the files with their parsed JSON when already read (else None).
    """
    defaults, by_index = files.frame_numbers([path for path, _ in inputs])
    results: list[FileResult] = []
    found: tuple[str, str] | None = None   # (layout, the file that set it)
    for k, (path, doc) in enumerate(inputs):
        try:
            result = _read(fmt, path, doc, defaults[k], image_size, csv_model)
            if result.layout is not None and found is not None and result.layout != found[0]:
                raise InputError(f"{path}: {layout(result.layout).title} keypoints but {found[1]} has "
                                 f"{layout(found[0]).title}; one layout per series")
        except PhotoPoseError as exc:
            if not skip:
                raise
            notes.add(SKIPPED, f"skipped: {exc}")
            continue
        if result.layout is not None and found is None:
            found = (result.layout, path)
        notes.extend("file warnings", result.warnings)
        results.append(result)
    if by_index and any(r.used_name_frame for r in results):
        notes.add("frame numbers", "not every file name ends in a frame number; frames are numbered "
                                   "by the files' natural order (0, 1, ...)")
    return results, found[0] if found else None


def load(path: PathLike | Sequence[PathLike], format: str = "auto", model: Model | str | None = None,
         min_confidence: float | None = None, person: int | str = "largest", on_error: str = "stop",
         image_size: tuple[int, int] | None = None) -> KeypointSeries:
    """Load a keypoint series: a file, a directory (its files of the format, natural order) or a list.

    ``format``: ``"auto"`` (from the contents) or one of :data:`FORMATS`.
    ``model``: None for the format's native preset (``csv``: ``taylor_human``),
    a preset name or model file, or a :class:`~core.model.Model`.
    ``min_confidence``: points below it become missing.  ``person``: an index,
    ``"largest"`` or ``"confident"`` (see :mod:`core.keypoints.people`).
    ``on_error``: ``"stop"`` raises at the first bad file, ``"skip"`` leaves it
    out with a warning.  ``image_size``: ``(width, height)`` for normalised
    coordinates and the outside-the-image check when the files have none.
    """
    fmt = _format_argument(format)
    person_choice = _person_argument(person)
    skip = _on_error_argument(on_error)
    threshold = jsonio.confidence_threshold(min_confidence)
    size = checks.image_size_argument(image_size)
    target = resolve_model(model, plain_csv.DEFAULT_MODEL) if model is not None or fmt == "csv" else None
    notes = Notes()
    from_directory = isinstance(path, (str, os.PathLike)) and os.path.isdir(path)
    skipped: list[str] = []
    paths = files.expand(path, EXTENSIONS.get(fmt, ALL_EXTENSIONS), skipped)
    notes.extend(SKIPPED_ENTRIES, skipped)
    what = _input_name(path, paths)
    first_doc, identified = None, False
    if fmt == "auto":
        fmt, first, first_doc = _detect(paths, skip, notes, what, from_directory)
        paths = [p for p in paths[first:] if not from_directory or files.extension(p) in EXTENSIONS[fmt]]
        identified = True
        if fmt == "csv" and target is None:
            target = resolve_model(None, plain_csv.DEFAULT_MODEL)
    if from_directory:
        inputs = _of_format(fmt, paths, first_doc, identified, skip, notes)
    else:
        inputs = [(p, first_doc if k == 0 else None) for k, p in enumerate(paths)]
    results, layout_name = _read_all(fmt, inputs, size, target, skip, notes)
    if not results:
        first = notes.lines()[0] if notes.lines() else "none given"
        raise InputError(f"{what}: no file could be read (the first problem: {first})")
    if layout_name is None:
        raise InputError(f"{what}: nobody detected in any frame")
    chosen: Layout = model_layout(target) if fmt == "csv" and target is not None else layout(layout_name)
    target = resolve_model(target, chosen.native)
    frames = [frame for result in results for frame in result.frames]
    return assemble.build(frames, chosen, target, zeros_missing=any(r.zeros_missing for r in results),
                          person=person_choice, min_confidence=threshold, image_size=size, skip=skip,
                          fmt=fmt, notes=notes, what=what)
