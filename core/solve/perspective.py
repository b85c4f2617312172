"""The exact perspective version (beyond the paper), for a known focal length in pixels.

Each observed joint lies on its viewing ray ``t * r_j`` (camera at the origin,
looking down ``-z``).  One joint (the *anchor*: the root, or the first joint a
midpoint root is built from) is placed at depth ``t = focal / s``, so ``s``
keeps its meaning as the image scale at the anchor and the family is still
one scalar.  Each tree segment from a placed joint to an observed joint is a
quadratic along the child's ray whose two roots are the near/far choice (the
segment's near flag picks the nearer root; in weak perspective that is the
child with the larger ``z``).  A segment ending at a midpoint whose two
defining joints are joined by a segment (Taylor's spine reaching the shoulder
girdle) leaves one unknown, the depth of one girdle joint: its residual is
scanned and bisected, keeping the root whose spine direction matches the
spine's near flag.
As ``focal`` grows the result tends to :func:`core.solver.solve`'s.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..errors import InputError, ModelError, ScaleError
from ..model import Model
from .. import jsonio
from . import solver



@dataclass(frozen=True)
class _Plan:
    anchor: int
    steps: tuple[tuple, ...]


@lru_cache(maxsize=64)
def _plan(model: Model) -> _Plan:
    index = {name: i for i, name in enumerate(model.joints)}
    observed = set(range(len(model.observed)))
    mids = {index[m]: (index[p], index[q]) for m, (p, q) in model.midpoints.items()}
    anchor = index[model.root]
    while anchor in mids:
        anchor = mids[anchor][0]
    tree = [(k, index[s.a], index[s.b]) for k, s in enumerate(model.tree)]
    known = {anchor}
    steps: list[tuple] = []
    while len(known) < len(model.joints):
        progress = False
        for m, (p, q) in mids.items():
            if m not in known and p in known and q in known:
                steps.append(("mid", m, p, q))
                known.add(m)
                progress = True
        for k, a, b in tree:
            for have, want, sign in ((a, b, 1), (b, a, -1)):
                if have in known and want not in known and want in observed:
                    steps.append(("quad", k, have, want, sign))
                    known.add(want)
                    progress = True
                elif have in known and want not in known and want in mids:
                    p, q = mids[want]
                    girdle = [g for g, ga, gb in tree if {ga, gb} == {p, q}]
                    if p not in known and q not in known and girdle:
                        steps.append(("midchild", k, have, want, sign, p, q, girdle[0]))
                        known.update((want, p, q))
                        progress = True
        if not progress:
            missing = [model.joints[j] for j in range(len(model.joints)) if j not in known]
            raise ModelError(f"the perspective solver cannot place joint(s) {', '.join(missing)} of "
                             f"model '{model.name}'")
    return _Plan(anchor, tuple(steps))


def rays(pixels: np.ndarray, focal: float, principal: np.ndarray, aspect: float = 1.0) -> np.ndarray:
    """Viewing rays ``(F, n, 3)`` with ``z = -1`` through pixels ``(F, n, 2)``."""
    out = np.empty(pixels.shape[:-1] + (3,))
    out[..., 0] = (pixels[..., 0] - principal[0]) * aspect / focal
    out[..., 1] = -(pixels[..., 1] - principal[1]) / focal
    out[..., 2] = -1.0
    return out


#: The focal lengths (pixels) the pinhole solver accepts: squares of rays stay far from overflow.
MIN_FOCAL, MAX_FOCAL = 1e-3, 1e9


def check_camera(focal: float, principal) -> tuple[float, np.ndarray]:
    """A focal length (px, positive, finite) and a principal point (two finite numbers), checked."""
    focal = jsonio.finite_number(focal, "focal length")
    if not MIN_FOCAL <= focal <= MAX_FOCAL:
        raise InputError(f"focal length must be from {MIN_FOCAL:g} to {MAX_FOCAL:g} pixels, got {focal!r}")
    try:
        centre = np.asarray(principal, dtype=float)
    except (TypeError, ValueError, OverflowError):
        centre = np.zeros(0)
    if centre.shape != (2,) or not np.isfinite(centre).all():
        raise InputError(f"principal point must be two finite numbers, got {principal!r}"[:200])
    return focal, centre


def solve(model: Model, pixels: np.ndarray, focal: float, principal, s: np.ndarray, near: np.ndarray,
          aspect: float = 1.0, strict: bool = True, soft: np.ndarray | None = None
          ) -> tuple[np.ndarray, np.ndarray]:
    """Perspective reconstruction of fully observed frames.

    Returns ``(joints (F, J, 3) in the camera frame, feasible (F,))``.  With
    ``strict`` an infeasible frame (a segment too short to reach its ray at
    this depth) raises :class:`ScaleError` naming the segment.  ``soft`` ``(F, S)``: segments
    that need not reach (an inferred joint's pixel is a guess): too short, they take the ray's
    closest point, as segments that do not set the scale always do.
    """
    focal, centre = check_camera(focal, principal)
    s = solver.as_scale(s, len(pixels))
    plan = _plan(model)
    r = rays(pixels, focal, centre, aspect)
    frames = len(pixels)
    out = np.full((frames, len(model.joints), 3), np.nan)
    ok = np.ones(frames, dtype=bool)
    failed = np.full(frames, -1)  # first tree segment that could not be placed, per frame
    t0 = focal / s
    out[:, plan.anchor] = t0[:, None] * r[:, plan.anchor]
    lengths = model.lengths
    for step in plan.steps:
        kind = step[0]
        if kind == "mid":
            _, m, p, q = step
            out[:, m] = 0.5 * (out[:, p] + out[:, q])
        elif kind == "quad":
            _, k, have, want, sign = step
            ray = r[:, want]
            base = out[:, have]
            # near[k]: joint b nearer (the nearer root).  sign=-1 when solving for a.
            want_nearer = near[:, k] if sign > 0 else ~near[:, k]
            t, reachable = _ray_point_at(ray, base, lengths[k], want_nearer)
            if not model.scale_mask[k]:     # too short to reach: the ray's closest point (Segment.scale)
                reachable = np.ones_like(reachable)
            elif soft is not None:
                reachable = reachable | soft[:, k]
            placed = reachable & (t > 0)
            failed = np.where(ok & ~placed, k, failed)
            ok &= placed
            out[:, want] = t[:, None] * ray
        else:
            _, k, have, want, sign, p, q, g = step
            placed = _midchild(model, pixels, out, r, s, near, aspect, plan.anchor, t0,
                               k, have, p, q, g)
            failed = np.where(ok & ~placed, k, failed)
            ok &= placed
            out[:, want] = 0.5 * (out[:, p] + out[:, q])
    if strict and not ok.all():
        f = int(np.flatnonzero(~ok)[0])
        seg = model.tree[int(failed[f])]
        try:
            low = f"{float(s_min(model, pixels[f:f + 1], focal, centre, near[f:f + 1], aspect)[0]):.6g}"
        except ScaleError:
            low = "none found"
        raise ScaleError(f"frame {f}: at s = {s[f]:.6g} (anchor depth {t0[f]:.4g}) segment '{seg.name}' "
                         f"({seg.a}–{seg.b}) cannot reach its joint's viewing ray with these near ends "
                         f"(perspective s_min = {low})", segment=seg.name)
    return out, ok


def _ray_point_at(ray: np.ndarray, base: np.ndarray, length: float, nearer: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Depth ``t`` on ``ray`` at ``length`` from ``base`` (the nearer root where ``nearer``),
    and whether the ray reaches that far.  Works on any leading axes."""
    rr = (ray * ray).sum(-1)
    foot = (ray * base).sum(-1) / rr
    gap = base - foot[..., None] * ray
    disc = (length ** 2 - (gap * gap).sum(-1)) / rr
    root = np.sqrt(np.maximum(disc, 0.0))
    return foot + np.where(nearer, -root, root), disc >= -1e-9 * length ** 2 / rr


_SCAN = 512
_BISECT = 40


def _midchild(model, pixels, out, r, s, near, aspect, anchor, t0, k, have, p, q, g) -> np.ndarray:
    """Place ``p`` and ``q`` on their rays so that ``|P_p - P_q| = l_g`` (the girdle, root
    chosen by its near flag) and their midpoint is ``l_k`` from ``P_have`` (the spine).

    One unknown remains, the depth of ``p``: the spine residual is scanned over
    every depth where ``p`` can be within reach and its roots refined by
    bisection.  Among roots whose spine direction matches the spine's near flag
    (``z`` of the midpoint above or below ``P_have``'s) the one closest to the
    orthographic pose is taken.
    """
    frames = len(pixels)
    lg, lk = model.lengths[g], model.lengths[k]
    seg_g, seg_k = model.tree[g], model.tree[k]
    q_is_b = model.joint_index(seg_g.b) == q
    q_nearer = near[:, g] if q_is_b else ~near[:, g]                  # (F,)
    mid_is_b = model.joint_index(seg_k.b) != have
    mid_nearer = near[:, k] if mid_is_b else ~near[:, k]
    base = out[:, have]
    rp_, rq_ = r[:, p], r[:, q]

    # Orthographic guess for the depth of p (for choosing among several roots).
    plane = solver.image_plane(model, pixels, aspect)
    ortho = solver.solve(model, plane, np.maximum(s, solver.s_min(model, plane)[0]), near)
    guess = t0 - (ortho[:, p, 2] - ortho[:, anchor, 2])

    reach = lk + lg / 2
    rr = (rp_ * rp_).sum(-1)
    foot = (rp_ * base).sum(-1) / rr
    gap = base - foot[:, None] * rp_
    half = np.sqrt(np.maximum((reach ** 2 - (gap * gap).sum(-1)) / rr, 0.0))
    steps = np.linspace(-1.0, 1.0, _SCAN)
    tp = foot[:, None] + half[:, None] * steps[None, :]                  # (F, G)

    def residual(tp_: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        Pp = tp_[..., None] * rp_[:, None, :]
        tq, reachable = _ray_point_at(rq_[:, None, :], Pp, lg, q_nearer[:, None])
        Pq = tq[..., None] * rq_[:, None, :]
        M = 0.5 * (Pp + Pq) - base[:, None, :]
        return (M * M).sum(-1) - lk ** 2, reachable, tq, M[..., 2]

    value, reachable, _, _ = residual(tp)
    bracket = reachable[:, :-1] & reachable[:, 1:] & (np.sign(value[:, :-1]) != np.sign(value[:, 1:]))
    rows, cols = np.nonzero(bracket)            # refine only the brackets that exist
    lo, hi = tp[rows, cols], tp[rows, cols + 1]
    f_lo = value[rows, cols]

    def at(depth: np.ndarray) -> tuple[np.ndarray, ...]:
        Pp = depth[:, None] * rp_[rows]
        tq, ok_q = _ray_point_at(rq_[rows], Pp, lg, q_nearer[rows])
        M = 0.5 * (Pp + tq[:, None] * rq_[rows]) - base[rows]
        return (M * M).sum(-1) - lk ** 2, ok_q, tq, M[:, 2]

    for _ in range(_BISECT):
        mid = 0.5 * (lo + hi)
        f_mid = at(mid)[0]
        left = np.sign(f_mid) == np.sign(f_lo)
        lo, f_lo = np.where(left, mid, lo), np.where(left, f_mid, f_lo)
        hi = np.where(left, hi, mid)
    root = 0.5 * (lo + hi)
    f_root, reach_root, tq_root, dz_mid = at(root)
    valid = reach_root & (np.abs(f_root) < 1e-8 * lk ** 2) & (root > 0) & (tq_root > 0)
    valid &= (dz_mid > 0) == mid_nearer[rows]
    distance = np.full(bracket.shape, np.inf)
    distance[rows, cols] = np.where(valid, np.abs(root - guess[rows]), np.inf)
    pick = distance.argmin(-1)
    ok = np.isfinite(distance[np.arange(frames), pick])
    roots = np.zeros(bracket.shape)
    roots[rows, cols] = root
    partners = np.zeros(bracket.shape)
    partners[rows, cols] = tq_root
    tp_best = roots[np.arange(frames), pick]
    tq_best = partners[np.arange(frames), pick]
    out[:, p] = tp_best[:, None] * rp_
    out[:, q] = tq_best[:, None] * rq_
    return ok


#: Depths scanned for the perspective ``s_min``, as factors of the orthographic one: first the
#: usual range finely, then, for frames whose smallest feasible scale lies outside it, a wide one.
NEAR_FACTORS = np.geomspace(0.7, 2.0, 24)
_WAYS = 9
WIDE_FACTORS = np.geomspace(0.3, 10.0, 80)


def _first_feasible(model: Model, pixels: np.ndarray, focal: float, principal, near: np.ndarray,
                    aspect: float, soft: np.ndarray | None, ortho: np.ndarray, factors: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray]:
    """``(grid (F, G), feasible (F, G))`` of a scan of ``ortho * factors``."""
    frames = len(pixels)
    grid = ortho[:, None] * factors[None, :]
    flat_soft = None if soft is None else np.repeat(soft, len(factors), axis=0)
    ok = solve(model, np.repeat(pixels, len(factors), axis=0), focal, principal, grid.ravel(),
               np.repeat(near, len(factors), axis=0), aspect, strict=False,
               soft=flat_soft)[1].reshape(frames, len(factors))
    return grid, ok


def s_min(model: Model, pixels: np.ndarray, focal: float, principal, near: np.ndarray,
          aspect: float = 1.0, iterations: int = 11, soft: np.ndarray | None = None) -> np.ndarray:
    """Smallest feasible ``s`` per frame (the largest anchor depth where every segment
    reaches its ray), by a geometric scan around the orthographic ``s_min`` and bisection.

    Feasible scales form an interval, not a half-line: too close to the camera a
    near root falls behind it (and a narrow pocket between scan steps can be missed).  Raises
    :class:`ScaleError` when the scan finds none.
    """
    plane = solver.image_plane(model, pixels, aspect)
    ortho = solver.s_min(model, plane)[0]
    frames = len(pixels)
    grid, ok = _first_feasible(model, pixels, focal, principal, near, aspect, soft, ortho, NEAR_FACTORS)
    wide = ok[:, 0] | ~ok.any(axis=1)        # feasible at the range's start, or nowhere in it
    if wide.any():
        rows = np.flatnonzero(wide)
        wide_grid, wide_ok = _first_feasible(model, pixels[rows], focal, principal, near[rows], aspect,
                                             None if soft is None else soft[rows], ortho[rows], WIDE_FACTORS)
        if not wide_ok.any(axis=1).all():
            f = int(rows[np.flatnonzero(~wide_ok.any(axis=1))[0]])
            raise ScaleError(f"frame {f}: no depth found where every segment reaches its joint's viewing "
                             f"ray (s from {ortho[f] * WIDE_FACTORS[0]:.4g} to {ortho[f] * WIDE_FACTORS[-1]:.4g}); "
                             "check the focal length and the near ends")
        first_wide = wide_ok.argmax(axis=1)
        hi_wide = wide_grid[np.arange(len(rows)), first_wide]
        lo_wide = np.where(first_wide > 0, wide_grid[np.arange(len(rows)), np.maximum(first_wide - 1, 0)], hi_wide)
    first = ok.argmax(axis=1)
    hi = grid[np.arange(frames), first]
    lo = np.where(first > 0, grid[np.arange(frames), np.maximum(first - 1, 0)], hi)
    if wide.any():
        hi[rows], lo[rows] = hi_wide, lo_wide
    # a 9-way search: each pass solves 8 depths between lo (infeasible) and hi (feasible) at once
    steps = np.arange(1, _WAYS) / _WAYS
    for _ in range(iterations):
        points = lo[:, None] + (hi - lo)[:, None] * steps[None, :]            # (F, 8)
        _, good = solve(model, np.repeat(pixels, len(steps), axis=0), focal, principal, points.ravel(),
                        np.repeat(near, len(steps), axis=0), aspect, strict=False,
                        soft=None if soft is None else np.repeat(soft, len(steps), axis=0))
        good = good.reshape(frames, len(steps))
        found = good.any(axis=1)
        k = good.argmax(axis=1)
        new_hi = np.where(found, points[np.arange(frames), k], hi)
        lo = np.where(found & (k > 0), points[np.arange(frames), np.maximum(k - 1, 0)],
                      np.where(found, lo, points[:, -1]))
        hi = new_hi
    return hi


def camera_to_model(model: Model, joints: np.ndarray) -> np.ndarray:
    """Shift camera-frame joints so the root has ``z = 0`` (x, y kept)."""
    root = model.joint_index(model.root)
    shifted = joints.copy()
    shifted[..., 2] -= joints[..., root:root + 1, 2]
    return shifted


# ---------------------------------------------------------------- the camera of a series
def project(camera: np.ndarray, focal: float, principal: np.ndarray, aspect: float = 1.0) -> np.ndarray:
    """Pixels ``(..., 2)`` of camera-frame points ``(..., 3)`` (camera at the origin looking down ``-z``)."""
    depth = -camera[..., 2]
    return np.stack([principal[0] + focal * camera[..., 0] / depth / aspect,
                     principal[1] - focal * camera[..., 1] / depth], -1)


def soft_segments(model: Model, inferred: np.ndarray) -> np.ndarray:
    """``(F, S)``: the segments touching an inferred joint (``inferred`` ``(F, J)``), for ``soft``."""
    return inferred[:, model.seg_a] | inferred[:, model.seg_b]


def complete(model: Model, pixels: np.ndarray, ortho_joints: np.ndarray, ortho_s: np.ndarray, focal: float,
             principal: np.ndarray, aspect: float = 1.0) -> np.ndarray:
    """``pixels`` ``(F, n, 2)`` with every missing (NaN) joint filled in: the orthographic pose
    ``ortho_joints`` (its hidden joints inferred) placed at depth ``focal / s`` and seen through the
    pinhole.  The located joints keep their pixels."""
    camera = camera_frame(ortho_joints, ortho_s, focal, principal, aspect)
    seen = project(camera[:, :len(model.observed)], focal, principal, aspect)
    return np.where(np.isnan(pixels), seen, pixels)


def default_principal(pixels: np.ndarray, image_size: tuple[int, int] | None = None) -> np.ndarray:
    """The principal point: the image's centre when its size is known, else the centre of the
    keypoints' bounding box over every frame."""
    if image_size is not None:
        return np.array([image_size[0] / 2.0, image_size[1] / 2.0])
    finite = pixels[np.isfinite(pixels).all(-1)]
    if not len(finite):
        raise InputError("no located joint to centre the camera on")
    return 0.5 * (finite.min(0) + finite.max(0))



def camera_frame(joints: np.ndarray, s: np.ndarray, focal: float, principal: np.ndarray,
                 aspect: float = 1.0) -> np.ndarray:
    """Joints ``(F, J, 3)`` as the orthographic solver gives them (root at ``z = 0``, ``x, y`` the
    image plane ``(u * aspect, -v)`` over ``s``) moved into the pinhole camera's frame (camera at
    the origin looking down ``-z``, ``x`` right, ``y`` up): the root at depth ``focal / s``."""
    s = np.asarray(s, dtype=float).reshape(-1)
    out = joints.astype(float).copy()
    out[..., 0] -= principal[0] * aspect / s[:, None]
    out[..., 1] += principal[1] / s[:, None]
    out[..., 2] -= (focal / s)[:, None]
    return out


def near_of(model: Model, camera: np.ndarray) -> np.ndarray:
    """The near flags ``(F, S)`` with which :func:`solve` rebuilds the camera-frame poses ``camera``
    ``(F, J, 3)`` (camera at the origin looking down ``-z``): for each segment the solver places
    from one end, whether the other end is the *nearer* of the two points of its viewing ray at the
    segment's length (the continuous extension of the orthographic "``b`` has the larger ``z``",
    which the two differ from when both points lie on one side of the placed end); a spine ending
    at a girdle midpoint keeps the sign of its ``z`` step, as :func:`solve` reads it."""
    plan = _plan(model)
    camera = np.asarray(camera, dtype=float)
    near = camera[:, model.seg_b, 2] > camera[:, model.seg_a, 2]
    for step in plan.steps:
        if step[0] == "quad":
            _, k, have, want, sign = step
            ray = camera[:, want] / -camera[:, want, 2:3]
            foot = (ray * camera[:, have]).sum(-1) / (ray * ray).sum(-1)
            nearer = -camera[:, want, 2] < foot
            near[:, k] = nearer if sign > 0 else ~nearer
        elif step[0] == "midchild":
            _, k, have, want, sign, p, q, g = step
            ray = camera[:, q] / -camera[:, q, 2:3]
            foot = (ray * camera[:, p]).sum(-1) / (ray * ray).sum(-1)
            q_nearer = -camera[:, q, 2] < foot
            near[:, g] = q_nearer if model.joint_index(model.tree[g].b) == q else ~q_nearer
    return near


def orthographic_pixels(pixels: np.ndarray, camera: np.ndarray, focal: float, principal: np.ndarray,
                        anchor_depth: np.ndarray) -> np.ndarray:
    """The pixels ``(F, n, 2)`` a scaled-orthographic camera of scale ``focal / anchor_depth`` would
    see of the camera-frame poses ``camera`` ``(F, J, 3)`` that the pinhole saw at ``pixels``: each
    joint's offset from the principal point scaled by its depth over ``anchor_depth``.  The image
    perspective no longer distorts, for choosing near ends and estimating lengths on it."""
    n = pixels.shape[1]
    factor = -camera[:, :n, 2] / np.asarray(anchor_depth, dtype=float).reshape(-1, 1)
    return principal + (pixels - principal) * factor[..., None]
