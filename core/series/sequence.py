"""A photo series: one reconstruction per frame, near ends chosen jointly across frames.

Per frame the prior scores near-end choices exactly as for a single photo
(:mod:`core.ranking`).  Across frames a continuity term links neighbours: for
each tree segment, ``CONTINUITY_WEIGHT x (1 - cos)`` between its directions in
consecutive frames (the term :func:`core.prior.continuity_terms` adds for one
frame).  A segment's direction depends only on its own near flag, so the
pairwise cost splits per segment; the prior splits into a torso *hub* and
independent limbs (:func:`core.ranking.factor_tables`).  The series is solved
by block-coordinate dynamic programming:

1. the hub's settings by Viterbi over the frames, each limb at its best for
   that hub setting (or at its current choice, after the first sweep);
2. every limb by Viterbi with the hub fixed, all limbs in one batched pass;

and again until nothing changes (each sweep lowers the total or stops).  The
scale comes from a per-frame policy; frames whose joints cannot be inferred are
skipped and reported, never invented.

The scale policies live in :mod:`.scaling`, the result types (:class:`Series`, :class:`Flag`) in
:mod:`.result`, the perspective series in :mod:`.pinhole`; their public names are re-exported here.
"""

from __future__ import annotations

from typing import Any, Iterator, Mapping

import numpy as np

from .dynprog import viterbi
from .pinhole import _perspective
from .progress import run
from .result import Flag, Series  # noqa: F401 - re-exported: the series' result types
from .scaling import OVERRIDE_ROUNDING, SCALE_POLICIES, scales  # noqa: F401 - re-exported: scale policies
from .swaps import fix_swaps
from ..errors import InferenceError, InputError
from ..model import Model
from ..rank.prior import CONTINUITY_WEIGHT
from ..solve import occlusion, perspective, solver
from ..rank import learned, ranking

#: What a series does with left/right labels a detector swapped (:mod:`.swaps`).
SWAP_POLICIES = ("fix", "flag", "off")
#: A segment whose ``|dz|`` is below this fraction of its length barely changes when flipped.
FLIP_MATTERS = ranking.MATTERS
#: The sidebar's "check first" for a frame: a segment that matters chosen with less confidence than
#: this by the frame's own photo (:data:`core.rank.ranking.UNCERTAIN`, as for a single photo) ...
UNCERTAIN = ranking.UNCERTAIN
#: ... and a frame is *flagged* "uncertain" when such a segment's chosen end is even less likely than
#: this on its photo alone: the series chose it against the photo's own evidence (continuity won).
AGAINST_PHOTO = 0.5
_FORBIDDEN = np.inf
_CHUNK = 512  # frames per vectorized block


def _directions(model: Model, plane: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Unit direction of every tree segment for both near flags: ``(F, S, 2, 3)``."""
    magnitude = solver.depth_magnitudes(model, plane, s)
    d2 = solver.apply_rows(model.incidence, plane)  # (F, S, 2) image-plane steps b - a
    xy = d2 / s[:, None, None]
    out = np.empty(xy.shape[:2] + (2, 3))
    out[..., :2] = xy[:, :, None, :]
    out[:, :, 0, 2] = -magnitude
    out[:, :, 1, 2] = magnitude
    return out / model.lengths[None, :, None, None]


def _segment_costs(model: Model, directions: np.ndarray, frames: np.ndarray, weight: float) -> np.ndarray:
    """Pairwise continuity ``(F - 1, S, 2, 2)`` ``[f, k, flag at f, flag at f + 1]``."""
    cos = np.einsum("fkai,fkbi->fkab", directions[:-1], directions[1:])
    gaps = np.diff(frames).astype(float)
    step = max(float(np.median(gaps)), 1.0) if len(gaps) else 1.0
    scale = weight / len(model.tree) / np.maximum(gaps / step, 1.0)
    return scale[:, None, None, None] * (1.0 - cos)


def _bits(count: int) -> np.ndarray:
    """``(2^count, count)`` flags of each state, as in :func:`core.ranking.combinations`."""
    return ranking.combinations(count)


def _chain_pairwise(costs: np.ndarray, segments: tuple[int, ...]) -> np.ndarray:
    """``(F - 1, N, N)`` pairwise cost of a block of ``segments`` from per-segment costs."""
    bits = _bits(len(segments)).astype(np.intp)
    out = np.zeros((costs.shape[0], len(bits), len(bits)))
    for i, k in enumerate(segments):
        out += costs[:, k][:, bits[:, i][:, None], bits[:, i][None, :]]
    return out


def _allowed(rows: np.ndarray, segments: tuple[int, ...], fixed: np.ndarray, value: np.ndarray) -> np.ndarray:
    """``(F, N)`` False where a state contradicts a user's fixed near flag."""
    if not len(segments):
        return np.ones((fixed.shape[0], len(rows)), dtype=bool)
    sub_fixed = fixed[:, list(segments)]            # (F, g)
    sub_value = value[:, list(segments)]
    clash = sub_fixed[:, None, :] & (rows[None, :, :] != sub_value[:, None, :])
    return ~clash.any(-1)


def choose_near(model: Model, plane: np.ndarray, s: np.ndarray, frames: np.ndarray,
                continuity: float = 1.0, fixed: np.ndarray | None = None,
                value: np.ndarray | None = None, max_sweeps: int = 4,
                ) -> Iterator[tuple[int, int]]:
    """Generator: near ends ``(F, S)`` of complete image planes, jointly over the series.

    Yields ``(frames done, total)`` while scoring; returns ``(near, scores, sweeps, marginals)``,
    ``marginals`` ``(F, S)`` each frame's own ``P(b nearer)`` (:func:`core.rank.ranking.marginals`).
    ``continuity`` scales :data:`core.prior.CONTINUITY_WEIGHT` (0: frames independent).
    ``fixed``/``value`` ``(F, S)``: the user's overrides, which are kept.
    """
    count, segs = plane.shape[0], len(model.tree)
    fixed = np.zeros((count, segs), bool) if fixed is None else fixed
    value = np.ones((count, segs), bool) if value is None else value
    hub_only, tables, factors, marginals = [], [], None, []
    for start in range(0, count, _CHUNK):
        stop = min(count, start + _CHUNK)
        factors = ranking.factor_tables(model, plane[start:stop], s[start:stop])
        marginals.append(ranking.factor_marginals(factors, segs))
        hub_only.append(factors.hub_only)
        tables.append(factors.tables)
        yield stop, count
    assert factors is not None
    hub, hub_rows = factors.hub, factors.hub_rows
    hub_only_all = np.concatenate(hub_only)
    groups = list(factors.groups) + [(k,) for k in factors.free]
    group_rows = list(factors.group_rows) + [_bits(1)] * len(factors.free)
    zero = np.zeros((count, len(hub_rows), 2))
    group_tables = [np.concatenate([t[g] for t in tables]) for g in range(len(factors.groups))]
    group_tables += [zero] * len(factors.free)
    frame_axis = np.arange(count)

    weight = CONTINUITY_WEIGHT * continuity * learned.continuity_scale(model)
    costs = (_segment_costs(model, _directions(model, plane, s), frames, weight)
             if continuity and count > 1 else np.zeros((max(count - 1, 0), segs, 2, 2)))
    hub_pair = _chain_pairwise(costs, hub)[:, None]
    states = max(len(r) for r in group_rows) if groups else 1
    limb_pair = np.full((max(count - 1, 0), len(groups), states, states), _FORBIDDEN)
    for g, group in enumerate(groups):
        n = len(group_rows[g])
        limb_pair[:, g, :n, :n] = _chain_pairwise(costs, group)
    hub_ok = _allowed(hub_rows, hub, fixed, value)
    limb_ok = [_allowed(rows, group, fixed, value) for rows, group in zip(group_rows, groups)]
    for g, ok in enumerate(limb_ok):
        if not ok.any(-1).all() or not hub_ok.any(-1).all():
            raise InputError("near-end overrides contradict each other")  # one flag per segment: unreachable

    def total(h: np.ndarray, x: np.ndarray) -> float:
        value = hub_only_all[frame_axis, h].sum()
        value += sum(group_tables[g][frame_axis, h, x[:, g]].sum() for g in range(len(groups)))
        if count > 1:
            value += hub_pair[np.arange(count - 1), 0, h[:-1], h[1:]].sum()
            for g in range(len(groups)):
                value += limb_pair[np.arange(count - 1), g, x[:-1, g], x[1:, g]].sum()
        return float(value)

    def limbs_for(h: np.ndarray) -> np.ndarray:
        limb_unary = np.full((count, len(groups), states), _FORBIDDEN)
        for g, table in enumerate(group_tables):
            n = len(group_rows[g])
            limb_unary[:, g, :n] = np.where(limb_ok[g], table[frame_axis, h], _FORBIDDEN)
        return viterbi(limb_unary, limb_pair)[0] if groups else np.zeros((count, 0), np.intp)

    # Start from every frame's own best (the independent choice), keep whatever lowers the total.
    independent = np.where(hub_ok, hub_only_all + sum(
        np.where(limb_ok[g][:, None, :], t, _FORBIDDEN).min(-1) for g, t in enumerate(group_tables)),
        _FORBIDDEN).argmin(-1)
    hub_state = independent
    limb_state = np.stack([np.where(limb_ok[g], t[frame_axis, hub_state], _FORBIDDEN).argmin(-1)
                           for g, t in enumerate(group_tables)], -1) if groups else np.zeros((count, 0), np.intp)
    best = total(hub_state, limb_state)
    sweeps = 0
    for sweeps in range(1, max_sweeps + 1):
        unary = hub_only_all.copy()
        for g, table in enumerate(group_tables):
            masked = np.where(limb_ok[g][:, None, :], table, _FORBIDDEN)
            if sweeps > 1 and count > 1:
                # the limb at its best for each hub setting, given its neighbours' current states
                n = len(group_rows[g])
                pair = limb_pair[:, g, :n, :n]
                around = np.zeros((count, n))
                around[1:] += pair[np.arange(count - 1), limb_state[:-1, g]]
                around[:-1] += pair[np.arange(count - 1), :, limb_state[1:, g]]
                masked = masked + around[:, None, :]
            unary += masked.min(-1)
        new_hub = viterbi(np.where(hub_ok, unary, _FORBIDDEN)[:, None, :], hub_pair)[0][:, 0]
        new_limb = limbs_for(new_hub)
        value = total(new_hub, new_limb)
        if not value < best - 1e-12 * max(1.0, abs(best)):
            break
        hub_state, limb_state, best = new_hub, new_limb, value

    near = np.ones((count, segs), dtype=bool)
    near[:, list(hub)] = hub_rows[hub_state]
    scores = hub_only_all[frame_axis, hub_state].copy()
    for g, (group, rows) in enumerate(zip(groups, group_rows)):
        near[:, list(group)] = rows[limb_state[:, g]]
        scores += group_tables[g][frame_axis, hub_state, limb_state[:, g]]
    return near, scores, sweeps, np.concatenate(marginals)


def _usable(model: Model, plane: np.ndarray) -> np.ndarray:
    """Frames with at least one segment of non-zero image length seen."""
    d2 = solver.squared_extents(model, plane)
    return (np.nan_to_num(d2, nan=0.0) > 0).any(-1)


def steps(model: Model, pixels: np.ndarray, frames: np.ndarray | None = None, s: Any = "min",
          aspect: float = 1.0, continuity: float = 1.0, window: int = 9,
          near_overrides: Mapping[int, Mapping[str, str]] | None = None,
          s_overrides: Mapping[int, float] | None = None,
          confidence: np.ndarray | None = None, confidence_drop: float = 0.25, swaps: str = "fix",
          focal: float | None = None, principal: Any = None,
          ) -> Iterator[tuple[str, int, int]]:
    """Generator reconstructing a series; yields ``(stage, done, total)``, returns a :class:`Series`.

    ``pixels`` ``(F, n, 2)`` (NaN: missing, inferred), ``frames`` their numbers
    (default ``0..F-1``, strictly increasing).  ``near_overrides`` maps a frame
    number to ``{segment: nearer joint}`` kept as given.  ``confidence``
    ``(F, n)`` flags frames whose mean confidence falls ``confidence_drop``
    below the series' median.  ``swaps`` (:data:`SWAP_POLICIES`): left/right labels a detector
    exchanged are put back (``"fix"``, flagged), only flagged, or left alone.  Dropping the
    generator early changes nothing.

    With ``focal`` (pixels; ``principal`` default: the keypoints' bounding-box centre) the
    camera is a pinhole: near ends, hidden joints and flags are chosen in the orthographic
    approximation, then every frame is solved exactly through the pinhole
    (:func:`core.solve.perspective.solve`) with those near ends, ``s`` (the image scale at the
    solver's anchor, ``focal / s`` its depth) from the scale policy over the perspective
    ``s_min``.  The root's depth per frame is the result's ``depth``: root motion toward and away
    from the camera.
    """
    pixels = solver.as_points(model, pixels, allow_missing=True)
    count = len(pixels)
    frames = np.arange(count) if frames is None else np.asarray(frames)
    if frames.shape != (count,) or not np.issubdtype(frames.dtype, np.integer):
        raise InputError(f"frames must be {count} whole frame numbers, got shape {frames.shape}")
    if count and (np.diff(frames) <= 0).any():
        f = int(np.flatnonzero(np.diff(frames) <= 0)[0])
        raise InputError(f"frame numbers must increase: frame {frames[f + 1]} follows frame {frames[f]}")
    if not (isinstance(continuity, (int, float)) and np.isfinite(continuity) and continuity >= 0):
        raise InputError(f"continuity weight must be a finite number >= 0, got {continuity!r}")
    if swaps not in SWAP_POLICIES:
        raise InputError(f"swaps must be one of {', '.join(SWAP_POLICIES)}, got {swaps!r}"[:200])
    if focal is not None:
        centre = perspective.default_principal(pixels) if principal is None else principal
        focal, centre = perspective.check_camera(focal, centre)
    swap_flags: list[Flag] = []
    if swaps != "off":
        order, found = fix_swaps(model, pixels)
        for swap in found:
            what = "put back" if swaps == "fix" else "not changed"
            swap_flags.append(Flag(int(frames[swap.f]), "swap", f"left/right labels of {', '.join(swap.pairs)} "
                                   f"exchanged by the detector ({what})"))
        if swaps == "fix" and found:
            pixels = np.take_along_axis(pixels, order[..., None], 1)
            if confidence is not None:
                confidence = np.take_along_axis(np.asarray(confidence, float), order, 1)
    options = dict(s=s, aspect=aspect, continuity=continuity, window=window, near_overrides=near_overrides,
                   s_overrides=s_overrides, confidence=confidence, confidence_drop=confidence_drop)
    if focal is None:
        return (yield from _solve(model, pixels, frames, swap_flags, **options))
    # the orthographic approximation picks near ends and hidden joints at its own s_min; the scale
    # policy and the user's s apply to the pinhole's s_min (:func:`_perspective`)
    result = yield from _solve(model, pixels, frames, swap_flags, **dict(options, s="min", s_overrides=None))
    return (yield from _perspective(model, pixels[np.searchsorted(frames, result.frames)], result, s, window,
                                    s_overrides, focal, centre, aspect))


def _solve(model: Model, pixels: np.ndarray, frames: np.ndarray, swap_flags: list[Flag], s: Any,
           aspect: float, continuity: float, window: int,
           near_overrides: Mapping[int, Mapping[str, str]] | None, s_overrides: Mapping[int, float] | None,
           confidence: np.ndarray | None, confidence_drop: float) -> Iterator[tuple[str, int, int]]:
    """The orthographic series of :func:`steps` on checked, swap-fixed ``pixels``."""
    plane = solver.image_plane(model, pixels, aspect)
    skipped: list[Flag] = []
    keep = _usable(model, plane)
    for f in np.flatnonzero(~keep):
        skipped.append(Flag(int(frames[f]), "skipped", "no segment with both joints located; frame skipped"))
    index = np.flatnonzero(keep)
    if not len(index):
        raise InputError("no frame of the series has a segment with both joints located")
    frames, pixels, plane = frames[index], pixels[index], plane[index]
    if confidence is not None:
        confidence = np.asarray(confidence, float)[index]
    scale, low, limiting = scales(model, plane, frames, s, window, s_overrides)

    # Hidden joints first (per frame, as for one photo); the completed image plane goes to the DP.
    fixed = np.zeros((len(frames), len(model.tree)), dtype=bool)
    value = np.ones_like(fixed)
    where = {int(n): f for f, n in enumerate(frames)}
    for number, mapping in (near_overrides or {}).items():
        if int(number) not in where:
            raise InputError(f"near-end override for frame {number}: the series has no such frame")
        f = where[int(number)]
        row = solver.as_near(model, mapping, 1)[0]
        for name in mapping:
            k = model.tree_index(name)
            fixed[f, k], value[f, k] = True, row[k]
    inferred = np.zeros((len(frames), len(model.joints)), dtype=bool)
    incomplete = np.flatnonzero(np.isnan(pixels).any(axis=(1, 2)))
    completed = plane.copy()
    lost: list[int] = []
    results = yield from occlusion.infer_ranked_frames(model, pixels[incomplete], scale[incomplete],
                                                       value[incomplete], aspect, frames[incomplete],
                                                       fixed[incomplete])
    for f, result in zip(incomplete, results):
        if isinstance(result, InferenceError):
            lost.append(f)
            skipped.append(Flag(int(frames[f]), "skipped", f"{result}; frame skipped"))
            continue
        pose, _, inferred[f], _ = result
        completed[f] = solver.image_plane(model, solver.reproject(model, pose[None], scale[f], aspect), aspect)[0]
    if lost:
        keep = np.setdiff1d(np.arange(len(frames)), lost)
        if not len(keep):
            raise InputError("no frame of the series could be reconstructed: " + "; ".join(map(str, skipped))[:500])
        frames, pixels, completed = frames[keep], pixels[keep], completed[keep]
        scale, low, limiting = scale[keep], low[keep], limiting[keep]
        fixed, value, inferred = fixed[keep], value[keep], inferred[keep]
        confidence = None if confidence is None else confidence[keep]
    # The inferred joints' pixels can reach a little past s_min: keep every segment feasible.
    scale = np.maximum(scale, solver.s_min(model, completed)[0])

    chooser = choose_near(model, completed, scale, frames, continuity, fixed, value)
    while True:
        try:
            done, total = next(chooser)
        except StopIteration as stop:
            near, scores, sweeps, marginals = stop.value
            break
        yield "near ends", done, total
    joints = solver.solve(model, completed, scale, near)
    sure = np.where(near, marginals, 1.0 - marginals)
    matters = solver.depth_magnitudes(model, completed, scale) / model.lengths > FLIP_MATTERS
    doubt = matters & (sure < UNCERTAIN) & ~fixed
    flags = _flags(model, frames, matters, near, inferred, fixed, confidence, confidence_drop, sure, doubt)
    kept = set(frames.tolist())
    flags = sorted(flags + [f for f in swap_flags if f.frame in kept], key=lambda x: (x.frame, x.kind))
    yield "solved", len(frames), len(frames)
    return Series(model, frames, joints, pixels, scale, low, limiting, near, inferred, scores,
                  tuple(flags), tuple(sorted(skipped, key=lambda x: x.frame)), sweeps, sure, doubt)


def reconstruct_series(model: Model, pixels: np.ndarray, frames: np.ndarray | None = None,
                       **options: Any) -> Series:
    """:func:`steps` run to the end."""
    return run(steps(model, pixels, frames, **options))


def _flags(model: Model, frames: np.ndarray, matters: np.ndarray, near: np.ndarray,
           inferred: np.ndarray, fixed: np.ndarray, confidence: np.ndarray | None,
           drop: float, sure: np.ndarray, doubt: np.ndarray) -> list[Flag]:
    out: list[Flag] = []
    against = doubt & (sure < AGAINST_PHOTO)
    for f in np.flatnonzero(against.any(-1)):
        names = [f"{model.tree[k].name} ({sure[f, k]:.0%} on this photo alone)" for k in np.flatnonzero(against[f])]
        out.append(Flag(int(frames[f]), "uncertain", "near ends to check: " + ", ".join(names)))
    flipped = (near[1:] != near[:-1]) & matters[1:] & matters[:-1]
    for f, k in zip(*np.nonzero(flipped)):
        seg = model.tree[int(k)]
        was = seg.b if near[f, k] else seg.a
        now = seg.b if near[f + 1, k] else seg.a
        out.append(Flag(int(frames[f + 1]), "flip",
                        f"segment '{seg.name}' flips: nearer end {was} -> {now}"))
    for f in np.flatnonzero(inferred.any(-1)):
        names = [model.joints[j] for j in np.flatnonzero(inferred[f])]
        out.append(Flag(int(frames[f]), "inferred", "inferred " + ", ".join(names)))
    for f in np.flatnonzero(fixed.any(-1)):
        names = [model.tree[k].name for k in np.flatnonzero(fixed[f])]
        out.append(Flag(int(frames[f]), "override", "near ends set by hand: " + ", ".join(names)))
    if confidence is not None and len(confidence):
        seen = np.where(np.isfinite(confidence), confidence, np.nan)
        counts = np.isfinite(seen).sum(-1)
        mean = np.where(counts > 0, np.nansum(seen, -1) / np.maximum(counts, 1), 0.0)
        median = float(np.median(mean))
        for f in np.flatnonzero(mean < median - drop):
            out.append(Flag(int(frames[f]), "confidence",
                            f"mean confidence {mean[f]:.2f} (series median {median:.2f})"))
    out.sort(key=lambda x: (x.frame, x.kind))
    return out
