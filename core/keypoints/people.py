"""Choosing one person per frame, and keeping the same person across frames.

Candidates are the people of a frame with at least one valid keypoint.

* ``person`` an int: that index in the file's list of people in every frame
  (no tracking); a frame with fewer people is skipped with a warning.
* ``"largest"`` / ``"confident"``: in the first frame (and whenever tracking
  finds nothing to compare), the person whose valid keypoints have the largest
  bounding-box area / the highest mean confidence; ties go to the first listed.
  After that the same person is kept: the candidate nearest the previous
  frame's choice, by the mean pixel distance over keypoints valid in both.
* Frames where nobody is detected are skipped with a warning naming the file.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from .raw import Notes, RawFrame

PERSON_MODES = ("largest", "confident")
NOBODY = "frames with nobody detected"


def finish(raw: np.ndarray, zeros_missing: bool) -> np.ndarray:
    """Raw ``(..., K, 3)`` -> ``(u, v, confidence)`` with NaN for every component of a missing keypoint."""
    out = np.array(raw, dtype=float)
    missing = np.isnan(out).any(axis=-1)
    if zeros_missing:
        missing |= (out == 0.0).all(axis=-1)
    out[missing] = np.nan
    return out


def _score(points: np.ndarray, mode: str) -> float:
    """``points`` (n, 3), all valid: bounding-box area or mean confidence."""
    if mode == "confident":
        return float(points[:, 2].mean())
    return float(np.ptp(points[:, 0]) * np.ptp(points[:, 1]))


def _nearest(people: np.ndarray, valid: np.ndarray, candidates: list[int], previous: np.ndarray) -> int | None:
    seen = ~np.isnan(previous[:, 0])
    best, best_distance = None, np.inf
    for i in candidates:
        common = valid[i] & seen
        if common.any():
            distance = float(np.linalg.norm(people[i, common, :2] - previous[common, :2], axis=1).mean())
            if distance < best_distance:
                best, best_distance = i, distance
    return best


def _pick(people: Sequence[list[Any]], previous: list[Any] | None, mode: str, zeros_missing: bool,
          count: int) -> int | None:
    """The index of the person to keep among several, None when nobody has a valid keypoint."""
    array = finish(np.array(people, dtype=float).reshape(len(people), count, 3), zeros_missing)
    valid = ~np.isnan(array[..., 0])
    candidates = [i for i in range(len(people)) if valid[i].any()]
    if not candidates:
        return None
    if previous is not None:
        last = finish(np.array(previous, dtype=float).reshape(count, 3), zeros_missing)
        nearest = _nearest(array, valid, candidates, last)
        if nearest is not None:
            return nearest
    scores = [_score(array[i][valid[i]], mode) for i in candidates]
    return candidates[int(np.argmax(scores))]


def choose(frames: Sequence[RawFrame], person: int | str, zeros_missing: bool, count: int,
           notes: Notes) -> tuple[list[RawFrame], list[list[Any]]]:
    """The frames that keep a person (in order) and that person's raw keypoints per frame."""
    kept: list[RawFrame] = []
    rows: list[list[Any]] = []
    previous: list[Any] | None = None
    for frame in frames:
        people = frame.people
        if not people:
            notes.add(NOBODY, f"{frame.where}: frame {frame.frame}: nobody detected; skipped")
            continue
        if isinstance(person, int):
            if person >= len(people):
                notes.add(NOBODY, f"{frame.where}: frame {frame.frame}: no person {person} "
                                  f"({len(people)} detected); skipped")
                continue
            index: int | None = person
        elif len(people) == 1:
            index = 0
        else:
            index = _pick(people, previous, person, zeros_missing, count)
            if index is None:
                notes.add(NOBODY, f"{frame.where}: frame {frame.frame}: nobody detected "
                                  f"({len(people)} people without a keypoint); skipped")
                continue
        kept.append(frame)
        rows.append(people[index])
        previous = people[index]
    return kept, rows
