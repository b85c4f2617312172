"""Min-sum dynamic programming over a series of frames (Viterbi), batched over chains."""

from __future__ import annotations

import numpy as np

from ..errors import InputError


def viterbi(unary: np.ndarray, pairwise: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The state sequence minimising ``sum_f unary[f, x_f] + sum_f pairwise[f, x_f, x_{f+1}]``.

    ``unary`` is ``(F, B, N)`` (frames, independent chains, states) and
    ``pairwise`` ``(F - 1, B, N, N)``, indexed ``[f, b, previous, next]``.
    ``inf`` forbids a state.  Returns the states ``(F, B)`` and each chain's
    minimal total ``(B,)``; ties go to the lower state index.
    """
    unary = np.asarray(unary, dtype=float)
    pairwise = np.asarray(pairwise, dtype=float)
    if unary.ndim != 3 or pairwise.shape != (max(unary.shape[0] - 1, 0),) + unary.shape[1:] + unary.shape[2:]:
        raise InputError(f"viterbi: unary {unary.shape} and pairwise {pairwise.shape} do not match")
    frames, chains, states = unary.shape
    back = np.zeros((frames, chains, states), dtype=np.intp)
    total = unary[0].copy()
    for f in range(1, frames):
        step = total[:, :, None] + pairwise[f - 1]
        back[f] = step.argmin(axis=1)
        total = step.min(axis=1) + unary[f]
    path = np.empty((frames, chains), dtype=np.intp)
    path[-1] = total.argmin(axis=1)
    best = total[np.arange(chains), path[-1]]
    for f in range(frames - 1, 0, -1):
        path[f - 1] = back[f, np.arange(chains), path[f]]
    return path, best
