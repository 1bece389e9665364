"""Stereo forward intersection: the ground point seen at given image points in 2+ scenes.

Each image point gives a line of sight ``S_i + m·v_i``; the point minimising the sum of squared
distances to all rays solves ``Σ (I − v_i v_iᵀ) P = Σ (I − v_i v_iᵀ) S_i`` (3×3 per point).
"""

from __future__ import annotations

import numpy as np

from ..model.sensor import SensorModel


def forward_intersection(models: list[SensorModel], lines: list[np.ndarray],
                         samples: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """ECEF points (n, 3) and their largest ray miss distance (m), from 2+ views."""
    if len(models) < 2:
        raise ValueError("forward intersection needs at least two views")
    n = np.asarray(lines[0]).size
    a = np.zeros((n, 3, 3))
    b = np.zeros((n, 3))
    rays = []
    for m, ln, sm in zip(models, lines, samples, strict=True):
        s, v = m.los(np.asarray(ln, float), np.asarray(sm, float), extrapolate=True)
        proj = np.eye(3) - v[:, :, None] * v[:, None, :]
        a += proj
        b += np.einsum("nij,nj->ni", proj, s)
        rays.append((s, v))
    p = np.linalg.solve(a, b[..., None])[..., 0]
    miss = np.zeros(n)
    for s, v in rays:
        d = p - s
        miss = np.maximum(miss, np.linalg.norm(d - np.sum(d * v, -1, keepdims=True) * v, axis=-1))
    return p, miss
