"""One call from keypoints to 3D joints: scale policy, near-end policy, hidden joints, perspective."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np

from ..errors import InputError, ScaleError
from ..model import Model
from .. import jsonio
from . import occlusion, perspective, solver
from ..rank import ranking


@dataclass(frozen=True)
class Reconstruction:
    """Joints ``(F, J, 3)`` (camera frame, root at z = 0) with everything that produced them."""

    model: Model
    joints: np.ndarray
    s: np.ndarray
    s_min: np.ndarray
    limiting: np.ndarray           # index into model.tree of the segment setting s_min
    near: np.ndarray               # (F, S) True: segment's b joint nearer
    inferred: np.ndarray           # (F, J) True: joint not seen, inferred
    scores: np.ndarray | None = None  # (F,) prior penalty of the chosen near ends (auto only)
    focal: float | None = None
    #: (F, S) probability that each chosen near end is the right one (:func:`core.rank.ranking.confidence`)
    confidence: np.ndarray | None = None
    #: with a focal length: (F,) the root's distance from the camera, model units (``joints`` minus
    #: ``(0, 0, depth)`` is the camera frame), and the principal point used
    depth: np.ndarray | None = None
    principal: tuple[float, float] | None = None

    def uncertain(self, f: int = 0, below: float = 0.0) -> list[str]:
        """Frame ``f``'s segments to check first: chosen with confidence under ``below`` (default
        :data:`core.rank.ranking.UNCERTAIN`) while clearly foreshortened (a flip visibly changes the pose)."""
        if self.confidence is None:
            return []
        below = below or ranking.UNCERTAIN
        m = self.model
        dz = np.abs(self.joints[f, m.seg_b, 2] - self.joints[f, m.seg_a, 2])
        return [seg.name for k, seg in enumerate(m.tree)
                if self.confidence[f, k] < below and dz[k] > ranking.MATTERS * seg.length]

    def frame(self, f: int = 0) -> dict[str, Any]:
        """A JSON-ready summary of frame ``f`` (the command line's output)."""
        m = self.model
        out: dict[str, Any] = {
            "model": m.name,
            "s": float(self.s[f]),
            "s_min": float(self.s_min[f]),
            "limiting_segment": m.tree[int(self.limiting[f])].name,
            "joints": {name: [float(c) for c in self.joints[f, j]] for j, name in enumerate(m.joints)},
            "near": solver.near_to_dict(m, self.near[f]),
            "inferred": [name for j, name in enumerate(m.joints) if self.inferred[f, j]],
        }
        if self.scores is not None:
            out["plausibility_penalty"] = float(self.scores[f])
        if self.confidence is not None:
            out["confidence"] = {seg.name: round(float(c), 4) for seg, c in zip(m.tree, self.confidence[f])}
            out["check_first"] = self.uncertain(f)
        if self.focal is not None:
            out["focal"] = self.focal
        return out


def parse_points(model: Model, points: Mapping[str, Any], where: str = "points",
                 min_confidence: float | None = None) -> np.ndarray:
    """``{"joint": [u, v] | [u, v, confidence] | null}`` -> ``(n_observed, 2)``, NaN for missing.

    With ``min_confidence``, a point whose confidence is below it counts as
    missing (and is then inferred); a point without a confidence always counts.
    """
    if not isinstance(points, Mapping):
        raise InputError(f"{where}: expected an object mapping joint names to [u, v]")
    if min_confidence is not None:
        min_confidence = jsonio.confidence_threshold(min_confidence, "confidence threshold")
    out = np.full((len(model.observed), 2), np.nan)
    for name, value in points.items():
        if name not in model.observed:
            if name in model.midpoints:
                raise InputError(f"{where}: joint '{name}' is the midpoint of "
                                 f"{' and '.join(model.midpoints[name])}; it is computed, don't give it")
            raise InputError(f"{where}: model '{model.name}' has no joint '{name}' "
                             f"(known: {', '.join(model.observed)})")
        if value is None:
            continue
        if not isinstance(value, (list, tuple)) or len(value) not in (2, 3):
            raise InputError(f"{where}: joint '{name}' must be [u, v], [u, v, confidence] or null, "
                             f"got {value!r}"[:300])
        coords = [jsonio.finite_number(c, f"{where}: joint '{name}' coordinate") for c in value[:2]]
        if len(value) == 3:
            confidence = jsonio.finite_number(value[2], f"{where}: joint '{name}' confidence")
            if min_confidence is not None and confidence < min_confidence:
                continue
        out[model.observed.index(name)] = coords
    return out


def scale_from_height(model: Model, pixels: float) -> float:
    """§3.3: the figure's height in pixels over the model's relative height."""
    if model.height is None:
        raise InputError(f"model '{model.name}' has no relative 'height' to scale from")
    if not np.isfinite(pixels) or pixels <= 0:
        raise InputError(f"height in pixels must be positive, got {pixels!r}")
    return float(pixels) / model.height


def scale_from_parallel(model: Model, plane: np.ndarray, segment: str) -> np.ndarray:
    """The scale at which ``segment`` lies parallel to the image: ``|d| / l`` per frame."""
    k = model.tree_index(segment)
    extent = solver.segment_extents(model, plane)[:, k]
    if not np.isfinite(extent).all():
        raise InputError(f"segment '{segment}' has a missing joint; it cannot set the scale")
    return extent / model.lengths[k]


def reconstruct(model: Model, points: np.ndarray | Sequence, s: Any = "min",
                near: Any = "auto", aspect: float = 1.0, clamp: bool = False,
                focal: float | None = None, principal: Sequence[float] | None = None,
                infer: bool = True, with_confidence: bool = True,
                known_s_min: Sequence[float] | None = None) -> Reconstruction:
    """Reconstruct frames of keypoints ``(F, n, 2)`` (pixels, top-left origin, v down).

    * ``s``: ``"min"`` (per-frame ``s_min``), a number or per-frame array,
      ``("height", pixels)`` or ``("parallel", segment)``.
    * ``near``: ``"auto"`` (most plausible by the prior), a ``{segment: joint}``
      mapping, or booleans ``(S,)`` / ``(F, S)``.
    * ``focal``: the focal length in pixels for the exact perspective solver
      (principal point default: the keypoints' bounding-box centre).
    * ``infer``: infer missing (NaN) joints; otherwise they are errors.
    * ``with_confidence``: also each chosen near end's probability (a full ranking's work;
      callers that only need the joints, such as a viewport overlay, leave it out).
    * ``known_s_min``: with a focal length, the perspective ``s_min`` per frame of these points
      and near ends from an earlier call (``result.s_min``): the scan for it is skipped (a
      slider re-solving at another ``s``).
    """
    pixels = solver.as_points(model, points, allow_missing=infer)
    frames = len(pixels)
    plane = solver.image_plane(model, pixels, aspect)
    if isinstance(s, str) and s == "min":
        # also high enough for every hidden middle joint to reach across its gap
        scale = np.maximum(solver.s_min(model, plane)[0], occlusion.reach_s_min(model, plane))
    elif isinstance(s, tuple) and len(s) == 2 and s[0] == "height":
        scale = scale_from_height(model, s[1])
    elif isinstance(s, tuple) and len(s) == 2 and s[0] == "parallel":
        scale = scale_from_parallel(model, plane, s[1])
    elif isinstance(s, (int, float, np.ndarray, list)) and not isinstance(s, bool):
        scale = s
    else:
        raise InputError(f"s must be 'min', a number, ('height', pixels) or ('parallel', segment); got {s!r}")
    auto = isinstance(near, str) and near == "auto"
    if isinstance(near, str) and not auto:
        raise InputError(f"near must be 'auto', a {{segment: joint}} mapping or booleans; got {near!r}")
    near_b = solver.as_near(model, None if auto else near, frames)
    scores = None

    if focal is not None:
        return _perspective(model, pixels, plane, s, scale, near_b, auto, aspect, clamp, focal, principal,
                            with_confidence, known_s_min)
    scale, low, limiting = solver.check_scale(model, plane, scale, clamp=clamp)

    complete = ~np.isnan(pixels).any(axis=(1, 2))
    confidence = np.empty((frames, len(model.tree))) if with_confidence else None
    joints = np.empty((frames, len(model.joints), 3))
    inferred = np.zeros((frames, len(model.joints)), dtype=bool)
    if complete.any():
        idx = np.flatnonzero(complete)
        if auto:
            best, best_scores = ranking.best_per_frame(model, plane[idx], scale[idx])
            near_b[idx] = best
            scores = np.full(frames, np.nan)
            scores[idx] = best_scores
        joints[idx] = solver.solve(model, plane[idx], scale[idx], near_b[idx])
        if confidence is not None:
            confidence[idx] = ranking.confidence(model, plane[idx], scale[idx], near_b[idx])
    for f in np.flatnonzero(~complete):
        if auto:  # rank the near ends with the inferred joints fixed in the image, then infer again
            pose, near_f, inferred[f], score = occlusion.infer_ranked(model, pixels[f], scale[f], near_b[f], aspect, f)
            if scores is None:
                scores = np.full(frames, np.nan)
            scores[f] = score
        else:
            pose, near_f, inferred[f] = occlusion.infer_frame(model, pixels[f], scale[f], near_b[f], aspect, f)
        joints[f], near_b[f] = pose, near_f
        if confidence is not None:
            seen = solver.image_plane(model, solver.reproject(model, pose[None], scale[f], aspect), aspect)
            confidence[f] = ranking.confidence(model, seen, scale[f:f + 1], near_f[None])[0]
    return _finite(Reconstruction(model, joints, scale, low, limiting, near_b, inferred, scores,
                                  confidence=confidence))


def _perspective(model: Model, pixels: np.ndarray, plane: np.ndarray, s: Any, scale: Any,
                 near_b: np.ndarray, auto: bool, aspect: float, clamp: bool, focal: float,
                 principal: Sequence[float] | None, with_confidence: bool,
                 known_s_min: Sequence[float] | None = None) -> Reconstruction:
    """The perspective branch of :func:`reconstruct`: ``s`` is ``focal / anchor depth`` and
    is checked against the perspective ``s_min``, not the orthographic one."""
    frames = len(pixels)
    centre = principal if principal is not None else perspective.default_principal(pixels)
    focal, centre = perspective.check_camera(focal, centre)
    inferred = np.zeros((frames, len(model.joints)), bool)
    if np.isnan(pixels).any():
        # hidden joints: inferred in the orthographic approximation, then seen through the pinhole
        ortho = reconstruct(model, pixels, s="min", near="auto" if auto else near_b, aspect=aspect,
                            with_confidence=False)
        observed = pixels
        pixels = perspective.complete(model, pixels, ortho.joints, ortho.s, focal, centre, aspect)
        plane = solver.image_plane(model, pixels, aspect)
        inferred, near_b = ortho.inferred, ortho.near.copy()
        auto = False
    soft = perspective.soft_segments(model, inferred) if inferred.any() else None
    ortho_low, limiting = solver.s_min(model, plane)
    scores = None
    if auto:  # rank in the orthographic approximation, at its s_min
        near_b, scores = ranking.best_per_frame(model, plane, ortho_low)
    known = None if known_s_min is None else solver.as_scale(known_s_min, frames)

    def pinhole_s_min() -> np.ndarray:
        return known if known is not None else perspective.s_min(model, pixels, focal, centre, near_b, aspect,
                                                                 soft=soft)

    low = pinhole_s_min()
    scale = low if isinstance(s, str) and s == "min" else solver.as_scale(scale, frames)
    if clamp:
        feasible = perspective.solve(model, pixels, focal, centre, scale, near_b, aspect, strict=False, soft=soft)[1]
        scale = np.where(feasible, scale, low)
    if inferred.any():      # hidden joints again, on the image perspective no longer distorts
        camera, _ = perspective.solve(model, pixels, focal, centre, scale, near_b, aspect, strict=False, soft=soft)
        pixels = occlusion.through_pinhole(model, observed, pixels, camera, near_b, inferred, focal, centre, aspect)
        low = pinhole_s_min()
        scale = low if isinstance(s, str) and s == "min" else scale
    camera, _ = perspective.solve(model, pixels, focal, centre, scale, near_b, aspect, soft=soft)
    joints = perspective.camera_to_model(model, camera)
    confidence = (ranking.confidence(model, plane, ortho_low, near_b)   # in the orthographic approximation
                  if with_confidence else None)
    depth = -camera[:, model.joint_index(model.root), 2]
    return _finite(Reconstruction(model, joints, scale, low, limiting, near_b, inferred, scores, float(focal),
                                  confidence, depth, (float(centre[0]), float(centre[1]))))


def _finite(result: Reconstruction) -> Reconstruction:
    """``result``, or :class:`ScaleError` naming the first frame and joint that is not a finite
    number (no NaN or infinity reaches a rig, a file or JSON)."""
    bad = ~np.isfinite(result.joints).all(-1)
    bad_s = ~np.isfinite(result.s)
    if bad.any() or bad_s.any():
        f = int(np.flatnonzero(bad.any(-1) | bad_s)[0])
        joint = result.model.joints[int(np.flatnonzero(bad[f])[0])] if bad[f].any() else "every joint"
        raise ScaleError(f"frame {f}: joint '{joint}' is not a finite number (s = {result.s[f]:.6g}); the scale, "
                         "focal length or model lengths are out of range for these keypoints")
    return result
