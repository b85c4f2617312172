"""BlazePose (MediaPipe Pose, full model) in plain numpy: a person's 33 landmarks from an 8-bit RGB photo.

Two networks, as in MediaPipe's ``pose_landmark_cpu`` graph:

1. the **detector** looks at the whole photo (or a box the user drew), letterboxed to 224×224, and
   returns candidate people as 2,254 anchor-relative boxes with four keypoints each (hip centre,
   a point giving the body's size and rotation, shoulder centre, a head point); weighted
   non-maximum suppression keeps the best;
2. the **landmark model** sees a 256×256 crop rotated upright around the hips (the region of
   interest, 1.25 × the detector's body size) and returns 39 landmarks (33 body points and two
   auxiliary ones that give the next frame's region) with visibility and presence, refined on a
   64×64 heatmap.

Constants follow MediaPipe 0.10.21's graphs. Pixels are (column, row) with the origin at the
photo's top-left corner, as every keypoint format reads them.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np

from ..errors import InputError
from . import crop
from .crop import Rect
from .network import Graph, NetworkError, load_graph

DATA = os.path.join(os.path.dirname(__file__), "data", "blazepose.npz")

DETECTOR_SIZE = 224
LANDMARK_SIZE = 256
HEATMAP_SIZE = 64
#: MediaPipe's thresholds: a person's detection score, a tracked pose's presence, heatmap refinement.
MIN_DETECTION_SCORE = 0.5
MIN_PRESENCE = 0.5
MIN_REFINE = 0.5
NMS_IOU = 0.3
ROI_SCALE = 1.25
REFINE_KERNEL = 9
SCORE_CLIP = 100.0
LANDMARKS = 33
#: Smallest photo side the detector is given (a 16×16 crop of a person carries no pose).
MIN_SIDE = 16
#: Larger photos are averaged down by a whole factor to at most this many pixels a side first.
WORK_SIDE = 1280


@dataclass(frozen=True)
class Person:
    """One detected person: the detector's box (pixels: x0, y0, x1, y1), a score and its four keypoints.

    BlazePose's detector finds people by their head: its box is around the face, and the keypoints
    (hip centre, a point giving the body's size and rotation, shoulder centre, a head point) give the body.
    """

    box: tuple[float, float, float, float]
    score: float
    keypoints: np.ndarray  # (4, 2) pixels


@dataclass(frozen=True)
class Pose:
    """The 33 BlazePose landmarks of one person in one photo.

    ``points`` (33, 2) in pixels, ``depth`` (33,) relative depth in pixels (smaller is nearer, MediaPipe's
    ``z`` scaled like x), ``visibility`` and ``presence`` (33,) in [0, 1], ``score`` the pose's presence
    from the landmark model, ``region`` the crop the landmarks came from and ``aux`` (2, 2) the
    auxiliary points MediaPipe tracks the next frame's region with.
    """

    points: np.ndarray
    depth: np.ndarray
    visibility: np.ndarray
    presence: np.ndarray
    score: float
    region: Rect
    aux: np.ndarray
    person: Person | None = None

    @property
    def box(self) -> tuple[float, float, float, float]:
        """The person's box: the extent of the landmarks seen (visibility >= 0.5; all when none is)."""
        seen = self.points[self.visibility >= 0.5] if np.any(self.visibility >= 0.5) else self.points
        (x0, y0), (x1, y1) = seen.min(axis=0), seen.max(axis=0)
        return float(x0), float(y0), float(x1), float(y1)


class Networks:
    """The two graphs, loaded once from the data file shipped with the extension."""

    def __init__(self, path: str = DATA):
        if not os.path.isfile(path):
            raise NetworkError(f"{path}: the detector's data file is missing; reinstall the extension")
        try:
            with np.load(path, allow_pickle=False) as archive:
                self.detector: Graph = load_graph(archive, "detector")
                self.landmarks: Graph = load_graph(archive, "landmarks")
        except (OSError, ValueError) as error:
            raise NetworkError(f"{path}: the detector's data file cannot be read ({error})") from None
        self.anchors = anchors()


@lru_cache(maxsize=1)
def networks() -> Networks:
    return Networks()


def anchors() -> np.ndarray:
    """The detector's 2,254 anchor centres (x, y) in [0, 1], in its output order (SSD anchors, fixed size)."""
    centres = []
    for stride, per_cell in ((8, 2), (16, 2), (32, 6)):
        cells = math.ceil(DETECTOR_SIZE / stride)
        grid = (np.arange(cells) + 0.5) / cells
        y, x = np.meshgrid(grid, grid, indexing="ij")
        centres.append(np.repeat(np.stack([x.ravel(), y.ravel()], axis=1), per_cell, axis=0))
    return np.concatenate(centres)


def check_image(image: np.ndarray, what: str = "the photo") -> np.ndarray:
    """``image`` as contiguous (H, W, 3) uint8, or an InputError naming what is wrong with it."""
    image = np.asarray(image)
    if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
        raise InputError(f"{what}: expected an 8-bit RGB image (height, width, 3), got "
                         f"{image.dtype} of shape {image.shape}")
    if min(image.shape[:2]) < MIN_SIDE:
        raise InputError(f"{what}: {image.shape[1]}x{image.shape[0]} pixels is too small to find a person "
                         f"in (at least {MIN_SIDE} pixels a side)")
    return np.ascontiguousarray(image)


def _sigmoid(x: np.ndarray) -> np.ndarray:
    return 1.0 / (1.0 + np.exp(-np.clip(x, -80.0, 80.0)))


def _iou(box: np.ndarray, others: np.ndarray) -> np.ndarray:
    x0 = np.maximum(box[0], others[:, 0])
    y0 = np.maximum(box[1], others[:, 1])
    x1 = np.minimum(box[2], others[:, 2])
    y1 = np.minimum(box[3], others[:, 3])
    inter = np.clip(x1 - x0, 0, None) * np.clip(y1 - y0, 0, None)
    area = (box[2] - box[0]) * (box[3] - box[1])
    areas = (others[:, 2] - others[:, 0]) * (others[:, 3] - others[:, 1])
    union = area + areas - inter
    return np.where((inter > 0) & (union > 0), inter / np.where(union > 0, union, 1), 0.0)


def weighted_nms(boxes: np.ndarray, keypoints: np.ndarray, scores: np.ndarray
                 ) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """MediaPipe's weighted non-maximum suppression: each kept box is the score-weighted mean of its cluster."""
    sized = (boxes[:, 2] > boxes[:, 0]) & (boxes[:, 3] > boxes[:, 1])  # MediaPipe drops boxes without area
    order = [i for i in np.argsort(-scores, kind="stable") if sized[i]]
    kept = []
    while order:
        best = order[0]
        rest = np.array(order)
        overlap = _iou(boxes[best], boxes[rest]) > NMS_IOU
        overlap[0] = True  # the best box is always in its own cluster
        cluster = rest[overlap]
        weights = scores[cluster][:, None]
        total = float(weights.sum())
        box = (boxes[cluster] * weights).sum(axis=0) / total
        points = (keypoints[cluster] * weights[:, :, None]).sum(axis=0) / total
        kept.append((box, points, float(scores[best])))
        order = [i for i, o in zip(order, overlap) if not o]
    return kept


def detect_people(image: np.ndarray, within: tuple[float, float, float, float] | None = None,
                  nets: Networks | None = None) -> list[Person]:
    """People the detector finds in ``image`` (or in the box ``within`` = x0, y0, x1, y1), best first."""
    nets = nets or networks()
    rows, cols = image.shape[:2]
    if within is None:
        area = Rect(cols / 2.0, rows / 2.0, float(cols), float(rows))
    else:
        x0, y0, x1, y1 = within
        area = Rect((x0 + x1) / 2.0, (y0 + y1) / 2.0, float(x1 - x0), float(y1 - y0))
    grown, (pad_x, pad_y) = crop.letterbox(area, (DETECTOR_SIZE, DETECTOR_SIZE))
    pixels = crop.warp(image, grown, (DETECTOR_SIZE, DETECTOR_SIZE), replicate=False)
    tensor = pixels.astype(np.float32) * np.float32(2.0 / 255.0) - np.float32(1.0)
    out = nets.detector(tensor[None])
    raw, logits = out["Identity"], out["Identity_1"][:, 0]
    scores = _sigmoid(np.clip(logits, -SCORE_CLIP, SCORE_CLIP))
    chosen = np.flatnonzero(scores >= MIN_DETECTION_SCORE)
    if not len(chosen):
        return []
    anchor = nets.anchors[chosen]
    raw = raw[chosen] / DETECTOR_SIZE
    centre = raw[:, 0:2] + anchor
    half = raw[:, 2:4] / 2.0
    boxes = np.concatenate([centre - half, centre + half], axis=1)
    points = raw[:, 4:12].reshape(-1, 4, 2) + anchor[:, None, :]
    people = []
    for box, kps, score in weighted_nms(boxes, points, scores[chosen]):
        # tensor [0, 1] -> the letterboxed area -> the area -> image pixels
        scale = np.array([1.0 - 2 * pad_x, 1.0 - 2 * pad_y])
        pad = np.array([pad_x, pad_y])
        origin = np.array([area.cx - area.width / 2.0, area.cy - area.height / 2.0])
        size = np.array([area.width, area.height])

        def to_pixels(p: np.ndarray) -> np.ndarray:
            return origin + (p - pad) / scale * size

        corners = to_pixels(box.reshape(2, 2)).ravel()
        people.append(Person(tuple(float(v) for v in corners), score, to_pixels(kps)))
    return people


def region(centre: np.ndarray, scale_point: np.ndarray) -> Rect:
    """The landmark model's crop: centred on ``centre``, upright along centre→scale point, 1.25 × twice their distance."""
    dx, dy = float(scale_point[0] - centre[0]), float(scale_point[1] - centre[1])
    size = 2.0 * math.hypot(dx, dy) * ROI_SCALE
    rotation = math.pi / 2.0 - math.atan2(-dy, dx)
    rotation -= 2.0 * math.pi * math.floor((rotation + math.pi) / (2.0 * math.pi))
    return Rect(float(centre[0]), float(centre[1]), size, size, rotation)


def _refine(x: np.ndarray, y: np.ndarray, heatmap: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Landmarks moved to the confidence-weighted centre of their heatmap window (MediaPipe's refinement)."""
    x, y = x.copy(), y.copy()
    offset = (REFINE_KERNEL - 1) // 2
    size = heatmap.shape[0]
    for i in range(len(x)):
        col, row = int(x[i] * size), int(y[i] * size)  # truncation toward zero, as C++ does
        if not (0 <= col < size and 0 <= row < size):
            continue
        r0, r1 = max(0, row - offset), min(size, row + offset + 1)
        c0, c1 = max(0, col - offset), min(size, col + offset + 1)
        confidence = _sigmoid(heatmap[r0:r1, c0:c1, i].astype(np.float64))
        total = confidence.sum()
        if confidence.max() >= MIN_REFINE and total > 0:
            rows, cols = np.mgrid[r0:r1, c0:c1]
            x[i] = (cols * confidence).sum() / size / total
            y[i] = (rows * confidence).sum() / size / total
    return x, y


def landmarks(image: np.ndarray, area: Rect, nets: Networks | None = None,
              person: Person | None = None) -> Pose:
    """The landmark model on the crop ``area`` of ``image``: the pose in image pixels."""
    nets = nets or networks()
    pixels = crop.warp(image, area, (LANDMARK_SIZE, LANDMARK_SIZE), replicate=True)
    tensor = pixels.astype(np.float32) * np.float32(1.0 / 255.0)
    out = nets.landmarks(tensor[None])
    raw = out["Identity"].reshape(-1, 5).astype(np.float64)
    x, y = raw[:, 0] / LANDMARK_SIZE, raw[:, 1] / LANDMARK_SIZE
    x, y = _refine(x, y, out["Identity_3"])
    cos, sin = math.cos(area.rotation), math.sin(area.rotation)
    u, v = x - 0.5, y - 0.5
    points = np.stack([area.cx + (cos * u - sin * v) * area.width,
                       area.cy + (sin * u + cos * v) * area.height], axis=1)
    depth = raw[:, 2] / LANDMARK_SIZE * area.width
    return Pose(points=points[:LANDMARKS], depth=depth[:LANDMARKS],
                visibility=_sigmoid(raw[:LANDMARKS, 3]), presence=_sigmoid(raw[:LANDMARKS, 4]),
                score=float(out["Identity_1"].ravel()[0]), region=area, aux=points[LANDMARKS:LANDMARKS + 2],
                person=person)


def find(image: np.ndarray, within: tuple[float, float, float, float] | None = None,
         nets: Networks | None = None) -> Pose | None:
    """MediaPipe's pipeline on ``image`` as it is: the best person's pose, None when nobody is found."""
    nets = nets or networks()
    people = detect_people(image, within, nets)
    if not people:
        return None
    person = people[0]
    pose = landmarks(image, region(person.keypoints[0], person.keypoints[1]), nets, person)
    return pose if pose.score >= MIN_PRESENCE else None


def reduced(image: np.ndarray) -> tuple[np.ndarray, int]:
    """``image`` shrunk by a whole factor ``k`` (box filter) to at most :data:`WORK_SIDE` a side, and ``k``.

    The networks see 224- and 256-pixel crops resampled with four taps per pixel, as MediaPipe's are; from a
    photo many times larger that sampling aliases, so a phone photo is first averaged down. Photos up to
    :data:`WORK_SIDE` are left as they are (``k = 1``), exactly what MediaPipe sees.
    """
    rows, cols = image.shape[:2]
    k = -(-max(rows, cols) // WORK_SIDE)
    if k <= 1:
        return image, 1
    h, w = rows // k, cols // k
    blocks = image[:h * k, :w * k].reshape(h, k, w, k, image.shape[2])
    total = blocks.sum(axis=(1, 3), dtype=np.uint32)
    return ((total + (k * k) // 2) // (k * k)).astype(np.uint8), k


def to_reduced(value: np.ndarray | float, k: int) -> np.ndarray | float:
    """Pixel coordinates of the photo -> of its reduction by ``k`` (pixel centres at whole numbers)."""
    return (np.asarray(value, dtype=float) - (k - 1) / 2.0) / k if k > 1 else value


def from_reduced(pose: Pose, k: int) -> Pose:
    """A pose found in the reduction by ``k`` in the photo's own pixels."""
    if k == 1:
        return pose

    def back(p: np.ndarray) -> np.ndarray:
        return np.asarray(p, dtype=float) * k + (k - 1) / 2.0

    r = pose.region
    area = Rect(float(back(r.cx)), float(back(r.cy)), r.width * k, r.height * k, r.rotation)
    person = pose.person
    if person is not None:
        x0, y0, x1, y1 = person.box
        corners = back(np.array([[x0, y0], [x1, y1]]))
        person = Person(tuple(float(v) for v in corners.ravel()), person.score, back(person.keypoints))
    return replace(pose, points=back(pose.points), depth=pose.depth * k, region=area, aux=back(pose.aux),
                   person=person)


def detect(image: np.ndarray, within: tuple[float, float, float, float] | None = None,
           what: str = "the photo", nets: Networks | None = None) -> Pose | None:
    """The pose of the best person in ``image`` (or in the box ``within``), None when no person is found.

    Photos larger than :data:`WORK_SIDE` are reduced first (:func:`reduced`); the pose is in the photo's pixels.
    """
    image = check_image(image, what)
    small, k = reduced(image)
    box = None if within is None else tuple(float(v) for v in to_reduced(np.array(within), k))
    pose = find(small, box, nets)
    return None if pose is None else from_reduced(pose, k)
