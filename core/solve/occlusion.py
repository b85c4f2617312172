"""Inferring occluded joints (the paper's future work, §4).

A joint may be missing from the photo (NaN).  Two cases are inferred, one
frame at a time, with the same prior that ranks near ends:

* a missing *middle* joint (one parent side, one child) whose child was seen:
  for every depth of the child relative to the parent, the joint lies on the
  circle where the spheres of the two segment lengths meet.  Child depth and
  angle on the circle are searched on a grid and the most plausible pose wins
  (ties go to the smallest depth offset);
* a missing *end* joint (nothing seen beyond it) is placed by the prior: along
  the segment's rest direction in the torso frame, else straight on from the
  parent segment, else hanging down.

Anything else (a missing root, a joint that defines a midpoint, two missing
joints in a row with a seen joint beyond) is an :class:`InferenceError`
naming the joint.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Generator

import numpy as np

from ..vectors import unit
from ..errors import InferenceError
from ..model import Model
from ..rank.prior import penalty, torso_frame
from ..rank import ranking
from . import solver

DEPTH_STEPS = 41
ANGLE_STEPS = 72
_TIE_WEIGHT = 1e-3


@dataclass(frozen=True)
class _Topology:
    parent: tuple[int, ...]          # parent joint index (-1 for the root)
    via: tuple[int, ...]             # tree segment to the parent (-1: root or midpoint link)
    children: tuple[tuple[int, ...], ...]
    defines_midpoint: frozenset[int]


@lru_cache(maxsize=64)
def _topology(model: Model) -> _Topology:
    n = len(model.joints)
    index = {name: i for i, name in enumerate(model.joints)}
    links: list[list[tuple[int, int]]] = [[] for _ in range(n)]
    for k, seg in enumerate(model.tree):
        a, b = index[seg.a], index[seg.b]
        links[a].append((b, k))
        links[b].append((a, k))
    defines = set()
    for m, (p, q) in model.midpoints.items():
        for end in (p, q):
            links[index[m]].append((index[end], -1))
            links[index[end]].append((index[m], -1))
            defines.add(index[end])
    parent, via = [-1] * n, [-1] * n
    root = index[model.root]
    seen, queue = {root}, [root]
    while queue:
        j = queue.pop(0)
        for other, k in links[j]:
            if other not in seen:
                seen.add(other)
                parent[other], via[other] = j, k
                queue.append(other)
    children = tuple(tuple(c for c in range(n) if parent[c] == j) for j in range(n))
    return _Topology(tuple(parent), tuple(via), children, frozenset(defines))


def _descendants(topo: _Topology, j: int) -> list[int]:
    out, stack = [], list(topo.children[j])
    while stack:
        c = stack.pop()
        out.append(c)
        stack.extend(topo.children[c])
    return out


def _oriented(model: Model, k: int, start: int) -> float:
    """+1 when tree segment ``k`` runs from joint ``start`` (its ``a``) to the other end."""
    return 1.0 if model.seg_a[k] == start else -1.0



_DOWN = np.array([0.0, -1.0, 0.0])


def infer_ranked(model: Model, pixels: np.ndarray, s: float, near: np.ndarray, aspect: float = 1.0,
                 frame: int = 0, fixed: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Infer the hidden joints from ``near``, rank the near ends with the inferred joints fixed in the
    image, then infer again from the top choice (segments ``fixed`` keep ``near``).

    Returns ``(pose (J, 3), near (S,), inferred (J,), the top choice's penalty)``; ``inferred`` is the
    first inference's.  Raises :class:`InferenceError` as :func:`infer_frame` does."""
    pose, _, inferred = infer_frame(model, pixels, s, near, aspect, frame)
    seen = solver.image_plane(model, solver.reproject(model, pose[None], s, aspect), aspect)
    ranked = ranking.rank(model, seen[0], s, top=1)
    start = ranked.near[0] if fixed is None else np.where(fixed, near, ranked.near[0])
    pose, near_f, _ = infer_frame(model, pixels, s, start, aspect, frame)
    return pose, near_f, inferred, float(ranked.scores[0])


Inferred = tuple[np.ndarray, np.ndarray, np.ndarray, float]


def infer_ranked_frames(model: Model, pixels: np.ndarray, s: np.ndarray, near: np.ndarray,
                        aspect: float, frames: np.ndarray, fixed: np.ndarray | None = None
                        ) -> Generator[tuple[str, int, int], None, list[Inferred | InferenceError]]:
    """:func:`infer_ranked` on every frame of ``pixels`` ``(F, n, 2)`` (scales ``s``, near ends and
    ``fixed`` ``(F, S)``, frame numbers ``frames``), with the ranking between the two inferences done
    for all frames at once.  Yields ``("infer", done, total)`` per frame and inference; returns, per
    frame, :func:`infer_ranked`'s result or the :class:`InferenceError` that frame raised."""
    count = len(pixels)
    out: list[Inferred | InferenceError] = [InferenceError("not inferred")] * count
    first: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    for f in range(count):
        try:
            pose, _, inferred = infer_frame(model, pixels[f], float(s[f]), near[f], aspect, int(frames[f]))
            first[f] = pose, inferred
        except InferenceError as error:
            out[f] = error
        yield "infer", f + 1, 2 * count
    done = sorted(first)
    if done:
        poses = np.stack([first[f][0] for f in done])
        scale = np.asarray(s, float)[done]
        seen = solver.image_plane(model, solver.reproject(model, poses, scale, aspect), aspect)
        ranked, score = ranking.top_choices(model, seen, scale)
    for i, f in enumerate(done):
        start = ranked[i] if fixed is None else np.where(fixed[f], near[f], ranked[i])
        try:
            pose, near_f, _ = infer_frame(model, pixels[f], float(s[f]), start, aspect, int(frames[f]))
            out[f] = pose, near_f, first[f][1], float(score[i])
        except InferenceError as error:
            out[f] = error
        yield "infer", count + i + 1, 2 * count
    return out


def _plan(model: Model, topo: _Topology, missing: np.ndarray, where: str) -> tuple[list[int], list[int]]:
    """The missing joints inferred between two seen ones and those at the end of a chain; an
    InferenceError naming the first that cannot be inferred."""
    n = len(model.observed)
    plan_middle, plan_end = [], []
    for j in missing:
        name = model.observed[j]
        if topo.parent[j] < 0:
            raise InferenceError(f"{where} '{name}' is missing and is the skeleton's root; "
                                 "it cannot be inferred")
        if j in topo.defines_midpoint:
            raise InferenceError(f"{where} '{name}' is missing and defines a midpoint joint the "
                                 "skeleton hangs from; it cannot be inferred")
        if topo.via[j] < 0 or topo.parent[j] in missing:
            if topo.parent[j] in missing and not any(d < n and d not in missing for d in _descendants(topo, j)):
                plan_end.append(j)
                continue
            raise InferenceError(f"{where} '{name}' is missing next to another missing joint "
                                 "with seen joints beyond; only one hidden joint in a row can be inferred")
        seen_beyond = [c for c in topo.children[j]
                       if any(d < n and d not in missing for d in [c] + _descendants(topo, c))]
        if not seen_beyond:
            plan_end.append(j)
        elif len(seen_beyond) == 1 and len(topo.children[j]) == 1 and seen_beyond[0] not in missing \
                and topo.via[seen_beyond[0]] >= 0:
            plan_middle.append(j)
        else:
            raise InferenceError(f"{where} '{name}' is missing and carries more than one seen branch "
                                 "(or a missing joint right after it); it cannot be inferred")
    return plan_middle, plan_end


def inferable(model: Model, missing: np.ndarray) -> bool:
    """Whether the observed joints flagged in ``missing`` ``(n_observed,)`` could all be inferred."""
    try:
        _plan(model, _topology(model), np.flatnonzero(missing), "joint")
    except InferenceError:
        return False
    return True


def infer_frame(model: Model, pixels: np.ndarray, s: float, near: np.ndarray,
                aspect: float = 1.0, frame: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Reconstruct one frame whose observed pixels ``(n, 2)`` contain NaN rows.

    Returns ``(joints (J, 3), near (S,), inferred joint mask (J,))``.  ``s`` must
    be at least the ``s_min`` of the seen segments.
    """
    topo = _topology(model)
    n = len(model.observed)
    missing = np.flatnonzero(np.isnan(pixels[:, 0]))
    plan_middle, plan_end = _plan(model, topo, missing, f"frame {frame}: joint")

    # Provisional image points for the missing joints: middle joints halfway, ends on the parent.
    filled = pixels.copy()
    inferred = np.zeros(len(model.joints), dtype=bool)
    for j in plan_middle:
        filled[j] = 0.5 * (pixels[topo.parent[j]] + pixels[topo.children[j][0]]) \
            if topo.parent[j] < n else pixels[topo.children[j][0]]
    order = sorted(plan_end, key=lambda j: _depth(topo, j))
    for j in order:
        p = topo.parent[j]
        filled[j] = filled[p] if p < n else np.nanmean(pixels, axis=0)
    inferred[missing] = True
    inferred[n:] = np.isnan(solver.image_plane(model, pixels[None], aspect)[0, n:, 0])

    unknown = np.zeros(len(model.tree), dtype=bool)
    for j in missing:
        unknown[topo.via[j]] = True
        for c in topo.children[j]:
            if topo.via[c] >= 0:
                unknown[topo.via[c]] = True
    s_arr = np.array([float(s)])
    plane = solver.image_plane(model, filled[None], aspect)
    with np.errstate(invalid="ignore"):  # provisional spans of the unknown segments may not fit
        magnitude = np.where(unknown, 0.0, solver.depth_magnitudes(model, plane, s_arr)[0])
    dz = np.where(near, magnitude, -magnitude)

    for j in plan_middle:
        filled, dz = _middle(model, topo, j, filled, dz, s, aspect)
    for j in order:
        filled, dz = _end(model, topo, j, filled, dz, s, aspect)
    plane = solver.image_plane(model, filled[None], aspect)
    pose = solver.assemble(model, plane, s_arr, dz[None])[0]
    return pose, dz > 0, inferred


def reach_s_min(model: Model, plane: np.ndarray) -> np.ndarray:
    """Per frame, the smallest ``s`` at which every hidden middle joint can be placed:
    its two neighbours' image distance over the sum of the two segment lengths."""
    topo = _topology(model)
    out = np.zeros(plane.shape[0])
    n = len(model.observed)
    missing = np.isnan(plane[:, :n, 0])
    for j in np.flatnonzero(missing.any(axis=0)):
        p, kids = topo.parent[j], topo.children[j]
        if p < 0 or topo.via[j] < 0 or len(kids) != 1 or topo.via[kids[0]] < 0:
            continue
        c = kids[0]
        reach = model.lengths[topo.via[j]] + model.lengths[topo.via[c]]
        gap = np.linalg.norm(plane[:, c] - plane[:, p], axis=-1) / reach
        out = np.where(missing[:, j] & np.isfinite(gap), np.maximum(out, gap), out)
    return out


def _depth(topo: _Topology, j: int) -> int:
    depth = 0
    while topo.parent[j] >= 0:
        j, depth = topo.parent[j], depth + 1
    return depth


def _middle(model, topo, j, filled, dz, s, aspect):
    p, c = topo.parent[j], topo.children[j][0]
    k1, k2 = topo.via[j], topo.via[c]
    l1, l2 = model.lengths[k1], model.lengths[k2]
    s_arr = np.array([float(s)])
    pose = solver.assemble(model, solver.image_plane(model, filled[None], aspect), s_arr, dz[None])[0]
    Pp = pose[p]
    xy_c = np.array([filled[c, 0] * aspect, -filled[c, 1]]) / s
    flat = xy_c - Pp[:2]
    reach = l1 + l2
    span = np.sqrt(max(reach ** 2 - flat @ flat, 0.0))
    depths = np.linspace(-span, span, DEPTH_STEPS)
    angles = np.linspace(0, 2 * np.pi, ANGLE_STEPS, endpoint=False)
    dzpc, theta = (a.ravel() for a in np.meshgrid(depths, angles, indexing="ij"))
    Pc = np.column_stack([np.broadcast_to(xy_c, (len(dzpc), 2)), Pp[2] + dzpc])
    axis = Pc - Pp
    dist = np.maximum(np.linalg.norm(axis, axis=-1), 1e-12)
    ok = (dist <= reach * (1 + 1e-9)) & (dist >= abs(l1 - l2) * (1 - 1e-9))
    if not ok.any():
        raise InferenceError(f"joint '{model.joints[j]}' cannot be inferred: at s = {s:.6g} its neighbours "
                             f"'{model.joints[p]}' and '{model.joints[c]}' are {np.sqrt(flat @ flat):.4g} "
                             f"model units apart across the image, beyond the {reach:.4g} the two "
                             "segments reach; raise s")
    dzpc, theta, Pc, axis, dist = dzpc[ok], theta[ok], Pc[ok], axis[ok], dist[ok]
    ax = axis / dist[:, None]
    along = (dist ** 2 + l1 ** 2 - l2 ** 2) / (2 * dist)
    radius = np.sqrt(np.maximum(l1 ** 2 - along ** 2, 0.0))
    helper = np.where(np.abs(ax[:, 2:3]) < 0.9, [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]])
    e1 = unit(np.cross(ax, helper))
    e2 = np.cross(ax, e1)
    Pj = Pp + along[:, None] * ax + radius[:, None] * (np.cos(theta)[:, None] * e1 + np.sin(theta)[:, None] * e2)
    count = len(Pj)
    cand_filled = np.repeat(filled[None], count, axis=0)
    cand_filled[:, j, 0] = Pj[:, 0] * s / aspect
    cand_filled[:, j, 1] = -Pj[:, 1] * s
    cand_dz = np.repeat(dz[None], count, axis=0)
    cand_dz[:, k1] = _oriented(model, k1, p) * (Pj[:, 2] - Pp[2])
    cand_dz[:, k2] = _oriented(model, k2, j) * (Pc[:, 2] - Pj[:, 2])
    planes = solver.image_plane(model, cand_filled, aspect)
    poses = solver.assemble(model, planes, np.full(count, float(s)), cand_dz)
    score = penalty(model, poses) + _TIE_WEIGHT * (dzpc / reach) ** 2
    best = int(np.argmin(score))
    return cand_filled[best], cand_dz[best]


def _end(model, topo, j, filled, dz, s, aspect):
    p, k = topo.parent[j], topo.via[j]
    s_arr = np.array([float(s)])
    pose = solver.assemble(model, solver.image_plane(model, filled[None], aspect), s_arr, dz[None])[0]
    direction = None
    seg = model.tree[k]
    if model.prior is not None and seg.name in model.prior.rest:
        frame = torso_frame(model, pose[None])
        if frame is not None:
            candidate = frame[model.prior.rest[seg.name]][0]
            if np.isfinite(candidate).all():
                direction = candidate
    if direction is None and topo.via[p] >= 0:
        direction = unit(pose[p] - pose[topo.parent[p]])
    if direction is None:
        direction = _DOWN
    Pj = pose[p] + model.lengths[k] * direction
    filled = filled.copy()
    filled[j] = (Pj[0] * s / aspect, -Pj[1] * s)
    dz = dz.copy()
    dz[k] = _oriented(model, k, p) * (Pj[2] - pose[p, 2])
    return filled, dz


def through_pinhole(model: Model, observed: np.ndarray, completed: np.ndarray, camera: np.ndarray,
                    near: np.ndarray, inferred: np.ndarray, focal: float, principal: np.ndarray,
                    aspect: float = 1.0, frames: np.ndarray | None = None) -> np.ndarray:
    """Pixels ``(F, n, 2)`` for the hidden joints (NaN in ``observed``) of frames solved through a
    pinhole (``camera`` ``(F, J, 3)``, from the pixels ``completed`` in the orthographic
    approximation): each such frame is inferred again, with ``near``, on the pixels a
    scaled-orthographic camera would have seen of ``camera`` (:func:`core.solve.perspective.orthographic_pixels`,
    where perspective no longer distorts the image), and its hidden joints are seen through the
    pinhole.  Located joints keep their pixels; a frame the pinhole could not solve, or that cannot
    be inferred again, keeps ``completed``."""
    from . import perspective

    out = np.array(completed, dtype=float)
    root = model.joint_index(model.root)     # the orthographic pose's z = 0, at depth focal / s
    for f in np.flatnonzero(inferred.any(-1)):
        if not np.isfinite(camera[f]).all():
            continue
        depth = -camera[f, root, 2]
        flat = perspective.orthographic_pixels(observed[f:f + 1], camera[f:f + 1], focal, principal,
                                               np.array([depth]))[0]
        plane = solver.image_plane(model, flat[None], aspect)
        s = max(focal / depth, float(solver.s_min(model, plane)[0][0]), float(reach_s_min(model, plane)[0]))
        try:
            pose, _, _ = infer_frame(model, flat, s, near[f], aspect, int(frames[f]) if frames is not None else f)
        except InferenceError:
            continue
        seen = perspective.project(perspective.camera_frame(pose[None], np.array([s]), focal, principal, aspect),
                                   focal, principal, aspect)[0, :len(model.observed)]
        out[f] = np.where(np.isnan(observed[f]), seen, observed[f])
    return out
