"""Small vector helpers shared across the core (a leaf: imports only numpy)."""

from __future__ import annotations

import numpy as np

#: Below this length a vector has no direction; :func:`unit` keeps it (near) zero.
EPS = 1e-12


def unit(v: np.ndarray) -> np.ndarray:
    """``v`` over its length along the last axis (a zero vector stays zero)."""
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), EPS)
