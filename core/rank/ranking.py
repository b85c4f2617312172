"""Ranked near-end choices (the paper's future work, §4).

For one frame at a given ``s``, all ``2^S`` near-end combinations (2,048 for the
human) are reconstructed at once and scored by :func:`core.prior.penalty`;
the ranked list lets the UI offer the next most plausible pose.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..model import Model
from . import learned
from .prior import frame_dependencies, term_dependencies, term_values
from ..solve.solver import assemble, assemble_components, depth_magnitudes

#: A chosen near end less likely than this to be right is worth a look ("check first") ...
UNCERTAIN = 0.8
#: ... when its segment is at least this foreshortened (``|dz| / length``): a flip then shows.
MATTERS = 0.2
#: Enumerating 2^S combinations beyond this many segments is refused.
MAX_ENUMERATED = 16
_CHUNK_CELLS = 4_000_000  # frames x combinations x joints per vectorized batch


def combinations(count: int) -> np.ndarray:
    """All ``2^count`` boolean near-end rows, ``(2^count, count)``; row 0 is all ``False``."""
    if count > MAX_ENUMERATED:
        raise InputError(f"{count} segments give 2^{count} near-end combinations; "
                         f"enumeration is limited to {MAX_ENUMERATED} segments")
    codes = np.arange(1 << count)[:, None]
    return ((codes >> np.arange(count)) & 1).astype(bool)


@dataclass(frozen=True)
class Ranked:
    """Near-end combinations best first: ``near`` ``(K, S)`` and their ``scores`` ``(K,)``."""

    near: np.ndarray
    scores: np.ndarray


def combination_poses(model: Model, plane: np.ndarray, s: np.ndarray,
                      near: np.ndarray) -> np.ndarray:
    """Poses ``(F, C, J, 3)`` of ``F`` frames for ``C`` near-end rows ``near`` ``(C, S)``."""
    magnitude = depth_magnitudes(model, plane, s)[:, None, :]
    dz = np.where(near[None], magnitude, -magnitude)
    return assemble(model, plane, s, dz)


def _pose_components(model: Model, plane: np.ndarray, s: np.ndarray, near: np.ndarray) -> np.ndarray:
    """:func:`combination_poses` component-first, ``(3, F, C, J)`` (what the prior's terms read)."""
    magnitude = depth_magnitudes(model, plane, s)[:, None, :]
    dz = np.where(near[None], magnitude, -magnitude)
    return assemble_components(model, plane, s, dz)


def _gather(cost: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """Sum over segments of per-flag costs ``(F, S, 2)`` for near-end ``rows`` ``(C, S)``: ``(F, C)``."""
    return cost[:, :, 0].sum(-1)[:, None] + (cost[:, :, 1] - cost[:, :, 0]) @ rows.T.astype(float)


def scores(model: Model, plane: np.ndarray, s: np.ndarray, rows: np.ndarray,
           previous: np.ndarray | None = None) -> np.ndarray:
    """Prior penalty of near-end ``rows`` ``(C, S)`` for ``F`` frames: ``(F, C)``.

    Equal to ``penalty(combination_poses(...))`` (plus the learned prior's
    ``-log P``, with the hand-made terms weighted, when the model has one) but
    factorized: each prior term depends on a few segments only
    (:func:`core.prior.term_dependencies`), so it is evaluated on the ``2^d``
    settings of those and gathered, instead of on every full combination.
    """
    deps = term_dependencies(model, previous is not None)
    learnt = learned.unary(model, plane)
    hand = 1.0 if learnt is None else learnt[1]
    total = np.zeros((plane.shape[0], len(rows))) if learnt is None else _gather(learnt[0], rows)
    if not deps:
        return total
    prior_terms = len(deps) - (len(model.tree) if previous is not None else 0)
    blocks, codes = [], []
    for dep in deps:
        sub = np.zeros((1 << len(dep), rows.shape[1]), dtype=bool)
        sub[:, dep] = combinations(len(dep))
        blocks.append(sub)
        codes.append(rows[:, dep].astype(np.intp) @ (1 << np.arange(len(dep))))
    probes = np.concatenate(blocks)
    values = term_values(model, None, previous, components=_pose_components(model, plane, s, probes))
    start = 0
    for t, (block, code) in enumerate(zip(blocks, codes)):
        weight = hand if t < prior_terms else 1.0
        total += weight * values[:, start:start + len(block), t][:, code]
        start += len(block)
    return total


#: Models with more tree segments are ranked by decomposition, not full enumeration.
RANK_ENUMERATED = 12
#: Length of the ranked list for models too large to enumerate in full.
DEFAULT_TOP = 64


def rank(model: Model, plane: np.ndarray, s: float, previous: np.ndarray | None = None,
         top: int | None = None) -> Ranked:
    """Rank near-end combinations of one frame (image plane ``(J, 2)``) at scale ``s``.

    Up to :data:`RANK_ENUMERATED` segments every one of the ``2^S`` combinations
    is scored (``top`` truncates the list).  Larger models (body25, hands,
    quadrupeds) are ranked exactly by decomposition (:func:`_decomposed`),
    returning the ``top`` best (default :data:`DEFAULT_TOP`).
    ``previous`` (``(J, 3)``, a neighbouring frame's pose) adds a continuity term.
    """
    if top is not None and top < 1:
        raise InputError(f"top must be at least 1, got {top}")
    if len(model.tree) > RANK_ENUMERATED:
        return _decomposed(model, plane, float(s), previous, top or DEFAULT_TOP)
    rows = combinations(len(model.tree))
    values = scores(model, plane[None], np.array([float(s)]), rows, previous)[0]
    order = np.argsort(values, kind="stable")
    if top is not None:
        order = order[:top]
    return Ranked(rows[order], values[order])


def _components(model: Model, hub: set[int], deps: tuple[np.ndarray, ...]) -> list[list[int]]:
    """Groups of non-hub segments linked by sharing a prior term."""
    parent = list(range(len(model.tree)))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    touched: set[int] = set()
    for dep in deps:
        local = [int(k) for k in dep if k not in hub]
        touched.update(local)
        for k in local[1:]:
            parent[find(k)] = find(local[0])
    groups: dict[int, list[int]] = {}
    for k in sorted(touched):
        groups.setdefault(find(k), []).append(k)
    return list(groups.values())


@dataclass(frozen=True)
class Factors:
    """The prior split into a torso *hub* and independent limb *groups*, per frame.

    ``hub`` (tree segments that move the torso frame) and each group in
    ``groups`` are enumerated on their own: ``hub_rows`` ``(2^h, h)`` and
    ``group_rows[g]`` ``(2^g, g)`` give the settings (column ``i`` is segment
    ``hub[i]`` / ``groups[g][i]``).  For ``F`` frames, ``hub_only`` ``(F, 2^h)``
    sums the terms on the hub alone and ``tables[g]`` ``(F, 2^h, 2^g)`` the
    terms of group ``g`` for every hub setting, so the penalty of a full
    combination is ``hub_only[h] + sum_g tables[g][h, x_g]``.  ``free`` lists
    the segments no term depends on.
    """

    hub: tuple[int, ...]
    groups: tuple[tuple[int, ...], ...]
    free: tuple[int, ...]
    hub_rows: np.ndarray
    group_rows: tuple[np.ndarray, ...]
    hub_only: np.ndarray
    tables: tuple[np.ndarray, ...]


def factor_tables(model: Model, plane: np.ndarray, s: np.ndarray,
                  previous: np.ndarray | None = None) -> Factors:
    """:class:`Factors` of ``F`` frames (image planes ``(F, J, 2)``, scales ``(F,)``)."""
    count = len(model.tree)
    deps = term_dependencies(model, previous is not None)
    learnt = learned.unary(model, plane)
    hand = 1.0 if learnt is None else learnt[1]
    scored = () if learnt is None else tuple(np.array([k]) for k in learned.binding(model).segments)
    hub = [int(k) for k in frame_dependencies(model)]
    groups = _components(model, set(hub), deps + scored)
    if len(hub) > MAX_ENUMERATED or any(len(hub) + len(g) > MAX_ENUMERATED for g in groups):
        raise InputError(f"model '{model.name}': its prior links too many segments to rank exactly")
    group_of_term = []
    for dep in deps:
        local = [int(k) for k in dep if k not in hub]
        group_of_term.append(next((i for i, g in enumerate(groups) if local and local[0] in g), -1))
    group_of_term = np.array(group_of_term, dtype=np.intp)
    hub_rows = combinations(len(hub))
    base = np.ones(count, dtype=bool)   # segments outside hub and group keep b nearer
    rows = np.repeat(base[None], len(hub_rows), axis=0)
    rows[:, hub] = hub_rows
    probes, group_rows = [rows], []
    for group in groups:
        local = combinations(len(group))
        grid = np.repeat(rows[:, None, :], len(local), axis=1)
        grid[:, :, group] = local[None]
        probes.append(grid.reshape(-1, count))
        group_rows.append(local)
    frames = plane.shape[0]
    s = np.asarray(s, float)
    prior_terms = len(deps) - (len(model.tree) if previous is not None else 0)

    def block_sum(rows: np.ndarray, group: int) -> np.ndarray:
        """Sum of the terms of ``group`` (-1: the hub's own) over probe ``rows``: ``(F, P)``."""
        mask = group_of_term == group
        out = np.zeros((frames, len(rows)))
        if learnt is not None:   # the learned prior's cost of the block's own segments
            own = np.array([k in hub for k in range(count)]) if group < 0 else \
                np.isin(np.arange(count), groups[group])
            out += _gather(np.where(own[None, :, None], learnt[0], 0.0), rows)
        if not mask.any():
            return out
        components = _pose_components(model, plane, s, rows)
        weight = np.where(np.arange(len(deps)) < prior_terms, hand, 1.0)[mask]
        if previous is not None:  # continuity terms: evaluate everything, keep the block's
            return out + (term_values(model, None, previous, components=components)[..., mask] * weight).sum(-1)
        return out + hand * term_values(model, None, None, mask[:prior_terms], components=components).sum(-1)

    hub_only = block_sum(probes[0], -1)
    tables = [block_sum(block, i).reshape(frames, len(hub_rows), len(local))
              for i, (block, local) in enumerate(zip(probes[1:], group_rows))]
    touched = set(hub).union(*groups) if groups else set(hub)
    free = tuple(k for k in range(count) if k not in touched)
    return Factors(tuple(hub), tuple(tuple(g) for g in groups), free, hub_rows, tuple(group_rows),
                   hub_only, tuple(tables))


def _decomposed(model: Model, plane: np.ndarray, s: float, previous: np.ndarray | None,
                top: int) -> Ranked:
    """Exact top-``top`` ranking when ``2^S`` is too many to enumerate.

    Every prior term depends on the torso-frame segments (the *hub*) plus a few
    segments of one limb (:func:`factor_tables`).  For each of the ``2^hub``
    torso settings the limbs are independent: each limb group's sorted list is
    merged keeping the ``top`` best sums.  Segments no term depends on do not
    change the score; they keep their default (``b`` nearer) and are not varied.
    """
    f = factor_tables(model, plane[None], np.array([s]), previous)
    base = np.ones(len(model.tree), dtype=bool)
    best_values, best_rows = [], []
    for h in range(len(f.hub_rows)):
        total = np.array([f.hub_only[0, h]])
        picks = np.zeros((1, 0), dtype=np.intp)
        for table in f.tables:
            values = table[0, h]
            order = np.argsort(values, kind="stable")[:top]
            sums = (total[:, None] + values[order][None, :]).ravel()
            keep = np.argsort(sums, kind="stable")[:top]
            picks = np.column_stack([picks[keep // len(order)], order[keep % len(order)]])
            total = sums[keep]
        chosen = np.repeat(base[None], len(total), axis=0)
        chosen[:, list(f.hub)] = f.hub_rows[h]
        for g, (group, local) in enumerate(zip(f.groups, f.group_rows)):
            chosen[:, list(group)] = local[picks[:, g]]
        best_values.append(total)
        best_rows.append(chosen)
    values = np.concatenate(best_values)
    order = np.argsort(values, kind="stable")[:top]
    return Ranked(np.concatenate(best_rows)[order], values[order])


#: Frames of one batch in :func:`top_choices` (bounds the factor tables held at once).
_TOP_BATCH = 256


def top_choices(model: Model, plane: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every frame's first choice of :func:`rank` (``top=1``), all frames at once:
    ``(near (F, S), score (F,))``, ties broken as :func:`rank` breaks them (the first best)."""
    frames, count = plane.shape[0], len(model.tree)
    s = np.asarray(s, float)
    near = np.empty((frames, count), dtype=bool)
    score = np.empty(frames)
    if count <= RANK_ENUMERATED:
        rows = combinations(count)
        chunk = max(1, _CHUNK_CELLS // (len(rows) * 8))
        for start in range(0, frames, chunk):
            stop = min(frames, start + chunk)
            values = scores(model, plane[start:stop], s[start:stop], rows)
            k = values.argmin(-1)
            near[start:stop], score[start:stop] = rows[k], values[np.arange(stop - start), k]
        return near, score
    for start in range(0, frames, _TOP_BATCH):
        stop = min(frames, start + _TOP_BATCH)
        f = factor_tables(model, plane[start:stop], s[start:stop])
        total = f.hub_only.copy()                          # (F, 2^hub), summed table by table as _decomposed does
        picks = []
        for table in f.tables:                             # (F, 2^hub, 2^group)
            k = table.argmin(-1)
            picks.append(k)
            total = total + np.take_along_axis(table, k[..., None], -1)[..., 0]
        h = total.argmin(-1)
        frame = np.arange(stop - start)
        chosen = np.ones((stop - start, count), dtype=bool)
        chosen[:, list(f.hub)] = f.hub_rows[h]
        for group, local, k in zip(f.groups, f.group_rows, picks):
            chosen[:, list(group)] = local[k[frame, h]]
        near[start:stop], score[start:stop] = chosen, total[frame, h]
    return near, score


def best_per_frame(model: Model, plane: np.ndarray, s: np.ndarray,
                   continuity: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """The most plausible near ends of every frame: ``(near (F, S), score (F,))``.

    Without ``continuity`` frames are scored independently, all at once
    (:func:`top_choices`); with it each frame after the first is also scored
    against the previous frame's chosen pose (greedy, in order).
    """
    if not continuity:
        return top_choices(model, plane, s)
    frames = plane.shape[0]
    best = np.empty((frames, len(model.tree)), dtype=bool)
    value = np.empty(frames)
    previous = None
    rows = None if len(model.tree) > RANK_ENUMERATED else combinations(len(model.tree))
    for f in range(frames):
        if rows is None:
            ranked = _decomposed(model, plane[f], float(s[f]), previous, 1)
            best[f], value[f] = ranked.near[0], ranked.scores[0]
        else:
            frame_scores = scores(model, plane[f:f + 1], s[f:f + 1], rows, previous)[0]
            k = int(np.argmin(frame_scores))
            best[f], value[f] = rows[k], frame_scores[k]
        previous = combination_poses(model, plane[f:f + 1], s[f:f + 1], best[f:f + 1])[0, 0]
    return best, value


def _logsumexp(values: np.ndarray, axis: int) -> np.ndarray:
    top = np.max(values, axis=axis, keepdims=True)
    top = np.where(np.isfinite(top), top, 0.0)
    return (top + np.log(np.exp(values - top).sum(axis=axis, keepdims=True))).squeeze(axis)


def _posterior(f: Factors) -> tuple[list[np.ndarray], np.ndarray]:
    """Each limb group's ``log sum exp(-table)`` per hub setting, and the hub's log weights."""
    group_log = [_logsumexp(-t, -1) for t in f.tables]                  # (F, 2^h) each
    hub_log = -f.hub_only + (sum(group_log) if group_log else 0.0)
    return group_log, hub_log


def log_partition(model: Model, plane: np.ndarray, s: np.ndarray) -> np.ndarray:
    """``log sum exp(-score)`` over all ``2^S`` combinations of each frame ``(F,)``: the
    probability of a combination is ``exp(-score - log_partition)``."""
    f = factor_tables(model, plane, np.asarray(s, float))
    return _logsumexp(_posterior(f)[1], -1) + len(f.free) * np.log(2.0)


def marginals(model: Model, plane: np.ndarray, s: np.ndarray) -> np.ndarray:
    """``P(b nearer)`` of every frame and tree segment ``(F, S)``, the score read as ``-log`` of a
    probability over all ``2^S`` combinations (``exp(-score)``, normalized), computed exactly
    from :func:`factor_tables`.

    With a learned prior the scores are the network's negative log-likelihoods
    plus the weighted hand-made terms, so these are probabilities (about right
    on the corpus's people, over-confident on others: ``python3 -m bench
    priorbench`` measures it).  With the hand-made
    prior alone they only say how strongly its terms separate the two choices.
    A segment no term or network reads gets 0.5.
    """
    s = np.asarray(s, float)
    if len(model.tree) > RANK_ENUMERATED:
        return factor_marginals(factor_tables(model, plane, s), len(model.tree))
    # Small models: one scoring pass over every combination (what rank() does) costs less than the tables.
    rows = combinations(len(model.tree))
    out = np.empty((plane.shape[0], len(model.tree)))
    chunk = max(1, _CHUNK_CELLS // (len(rows) * 8))
    for start in range(0, plane.shape[0], chunk):
        stop = min(plane.shape[0], start + chunk)
        values = scores(model, plane[start:stop], s[start:stop], rows)
        weight = np.exp(-(values - values.min(-1, keepdims=True)))
        out[start:stop] = (weight @ rows) / weight.sum(-1, keepdims=True)
    return out


def factor_marginals(f: Factors, segments: int) -> np.ndarray:
    """:func:`marginals` from already computed :class:`Factors` (``segments``: the tree's size)."""
    group_log, hub_log = _posterior(f)
    out = np.full((f.hub_only.shape[0], segments), 0.5)
    hub_p = np.exp(hub_log - _logsumexp(hub_log, -1)[:, None])          # (F, 2^h)
    if f.hub:
        out[:, list(f.hub)] = hub_p @ f.hub_rows.astype(float)
    for table, log_z, group, rows in zip(f.tables, group_log, f.groups, f.group_rows):
        within = np.exp(-table - log_z[..., None])                      # (F, 2^h, 2^g)
        out[:, list(group)] = np.einsum("fh,fhx,xi->fi", hub_p, within, rows.astype(float))
    return np.clip(out, 0.0, 1.0)


def confidence(model: Model, plane: np.ndarray, s: np.ndarray, near: np.ndarray) -> np.ndarray:
    """Probability that each chosen near end (``near`` ``(F, S)``) is the right one, ``(F, S)``."""
    p = marginals(model, plane, s)
    return np.where(near, p, 1.0 - p)
