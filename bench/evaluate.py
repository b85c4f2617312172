"""Comparing reconstructions with the truth (§3.1, §3.3)."""

from __future__ import annotations

import numpy as np

from core.errors import InputError
from core.model import Model


def _pair(recon: np.ndarray, truth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    a, b = np.asarray(recon, dtype=float), np.asarray(truth, dtype=float)
    try:
        a, b = np.broadcast_arrays(a, b)
    except ValueError:
        raise InputError(f"point sets must be (..., N, 3) alike; got {a.shape} and {b.shape}") from None
    if a.shape[-1] != 3 or a.ndim < 2:
        raise InputError(f"point sets must be (..., N, 3); got {a.shape}")
    return a, b


def rms(recon: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Root mean square distance between corresponding points, over the last two axes."""
    a, b = _pair(recon, truth)
    return np.sqrt(((a - b) ** 2).sum(-1).mean(-1))


def align_translation_scale(recon: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """``c * recon + t`` closest to ``truth`` (§3.1: best translation and scaling)."""
    a, b = _pair(recon, truth)
    ca = a - a.mean(-2, keepdims=True)
    cb = b - b.mean(-2, keepdims=True)
    c = (ca * cb).sum((-1, -2)) / np.maximum((ca * ca).sum((-1, -2)), 1e-300)
    return c[..., None, None] * ca + b.mean(-2, keepdims=True)


def align_similarity(recon: np.ndarray, truth: np.ndarray, scale: bool = True) -> np.ndarray:
    """Rotation (no reflection), translation and optional scale taking ``recon`` closest to ``truth``.

    Umeyama's closed form, vectorized over leading axes (§3.3's alignment).
    """
    a, b = _pair(recon, truth)
    ma, mb = a.mean(-2, keepdims=True), b.mean(-2, keepdims=True)
    ca, cb = a - ma, b - mb
    cov = np.einsum("...ni,...nj->...ij", cb, ca)
    u, sig, vt = np.linalg.svd(cov)
    d = np.sign(np.linalg.det(u @ vt))
    fix = np.ones(sig.shape)
    fix[..., -1] = d
    rot = (u * fix[..., None, :]) @ vt
    var = (ca * ca).sum((-1, -2))
    c = (sig * fix).sum(-1) / np.maximum(var, 1e-300) if scale else np.ones(var.shape)
    return c[..., None, None] * np.einsum("...ij,...nj->...ni", rot, ca) + mb


def joint_angles(model: Model, poses: np.ndarray) -> tuple[list[tuple[str, str]], np.ndarray]:
    """Angles (degrees) between every two segments sharing a joint: names and ``(..., P)``."""
    pairs, a_vec, b_vec = [], [], []
    segs = list(model.segments)
    for i, s1 in enumerate(segs):
        for s2 in segs[i + 1:]:
            shared = {s1.a, s1.b} & {s2.a, s2.b}
            if not shared:
                continue
            j = shared.pop()
            o1 = s1.b if s1.a == j else s1.a
            o2 = s2.b if s2.a == j else s2.a
            pairs.append((s1.name, s2.name))
            a_vec.append((model.joint_index(j), model.joint_index(o1)))
            b_vec.append((model.joint_index(j), model.joint_index(o2)))
    if not pairs:
        return [], np.zeros(poses.shape[:-2] + (0,))
    ja, oa = np.array(a_vec).T
    jb, ob = np.array(b_vec).T
    v1 = poses[..., oa, :] - poses[..., ja, :]
    v2 = poses[..., ob, :] - poses[..., jb, :]
    cos = (v1 * v2).sum(-1) / np.maximum(np.linalg.norm(v1, axis=-1) * np.linalg.norm(v2, axis=-1), 1e-300)
    return pairs, np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def angle_disparity(model: Model, recon: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Absolute joint-angle differences in degrees, ``(..., P)`` (§3.3)."""
    _, a = joint_angles(model, np.asarray(recon, float))
    _, b = joint_angles(model, np.asarray(truth, float))
    return np.abs(a - b)
