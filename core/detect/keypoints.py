"""Detected poses as keypoints: the MediaPipe JSON the importers read back, and a model's joints.

:func:`document` writes the documented detector output (``python3 -m core detect --out``): a
MediaPipe Pose JSON file, ``{"frames": [{"frame", "image", "image_width", "image_height",
"pose_landmarks": [[33 × {"x", "y", "z", "visibility", "presence"}]], "box", "score"}], ...}``,
``x``/``y`` normalised to the image as MediaPipe writes them; a frame where nobody was found has
an empty ``pose_landmarks`` list. :func:`joints` maps one pose onto any human preset through the
``mediapipe_pose33`` layout (its maps and derived midpoints), as every imported file is mapped.
"""

from __future__ import annotations

import dataclasses
import os
from typing import Sequence

import numpy as np

from ..model import Model
from ..keypoints.layouts import joint_map, layout, with_derived
from ..solve.occlusion import inferable
from .blazepose import Pose

LAYOUT = "mediapipe_pose33"
DETECTOR = "BlazePose full (MediaPipe 0.10.21 weights) run in numpy by Photo Pose"


def landmarks(pose: Pose, size: tuple[int, int]) -> list[dict]:
    width, height = size
    return [{"x": float(p[0] / width), "y": float(p[1] / height), "z": float(z / width),
             "visibility": float(v), "presence": float(q)}
            for p, z, v, q in zip(pose.points, pose.depth, pose.visibility, pose.presence)]


def frame_entry(frame: int, image: str, size: tuple[int, int], pose: Pose | None) -> dict:
    entry: dict = {"frame": int(frame), "image": os.path.basename(image),
                   "image_width": int(size[0]), "image_height": int(size[1]),
                   "pose_landmarks": [] if pose is None else [landmarks(pose, size)]}
    if pose is not None:
        entry["box"] = [round(float(v), 3) for v in pose.box]
        entry["score"] = round(pose.score, 6)
    return entry


def document(entries: Sequence[dict]) -> dict:
    return {"detector": DETECTOR, "layout": LAYOUT, "frames": list(entries)}


def joints(pose: Pose, model: Model) -> dict[str, tuple[float, float, float]]:
    """``{joint: (u, v, confidence)}`` of ``model``'s observed joints the detector gives (pixels)."""
    grid = layout(LAYOUT)
    raw = np.concatenate([pose.points, pose.visibility[:, None]], axis=1)[None]
    columns = dict(zip(grid.columns, with_derived(grid, raw)[0]))
    return {j: (float(columns[k][0]), float(columns[k][1]), float(columns[k][2]))
            for j, k in joint_map(grid, model).items() if j in model.observed}


def hidden(model: Model, confidence: np.ndarray, min_confidence: float) -> np.ndarray:
    """Which of ``model``'s observed joints to leave hidden (inferred): those under ``min_confidence``,
    as far as the core can infer them.

    BlazePose gives every landmark a position, sure or not, so where hiding every unsure joint would
    leave a frame the core cannot solve (the root hidden, an ankle hidden between a shin and a seen
    heel), the most confident of them are shown again, one at a time, until it can. ``confidence``
    ``(n_observed,)``, NaN for joints the detector does not give (always hidden).
    """
    given = ~np.isnan(confidence)
    missing = ~given | (confidence < min_confidence)
    order = [j for j in np.argsort(-np.nan_to_num(confidence, nan=-1.0), kind="stable") if given[j]]
    for j in order:
        if inferable(model, missing):
            break
        missing[j] = False
    return missing


def series(doc: dict, model: Model, min_confidence: float | None = None, what: str = "the detected joints"):
    """The detector's document as a :class:`core.keypoints.KeypointSeries` of ``model``'s joints.

    The same reading, mapping and checks as importing the file written by ``python3 -m core detect``;
    joints under ``min_confidence`` are hidden per frame as far as they can be inferred (:func:`hidden`).
    """
    from ..keypoints import assemble, mediapipe_json
    from ..keypoints.raw import Notes

    result = mediapipe_json.read(what, doc, 0, None)
    loaded = assemble.build(result.frames, layout(LAYOUT), model, zeros_missing=False, person="confident",
                            min_confidence=None, image_size=None, skip=False, fmt="mediapipe",
                            notes=Notes(), what=what)
    if min_confidence:
        points = loaded.points.copy()
        for f in range(len(points)):
            points[f, hidden(model, loaded.confidence[f], min_confidence)] = np.nan
        loaded = dataclasses.replace(loaded, points=points)
    # the landmarks a model has no joint for (face, hands) are expected here, not worth a warning
    kept = tuple(w for w in loaded.warnings if not w.startswith(f"{layout(LAYOUT).title} keypoint(s)"))
    return dataclasses.replace(loaded, warnings=kept)
