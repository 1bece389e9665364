"""Attitude and ephemeris interpolation, exactly as ``orthorect-scene/1`` defines the names.

``k`` is the index of the last sample with time <= t (clamped so that a segment ``k, k+1``
exists):

* ``linear``  -- between samples k and k+1 (a quaternion is normalised after);
* ``slerp``   -- spherical linear between k and k+1 (shortest arc);
* ``lagrangeN`` -- the Lagrange polynomial through the N samples starting at
  ``clamp(k - N/2 + 1, 0, n - N)``, per component (a quaternion is normalised after);
* ``hermite`` -- cubic Hermite between k and k+1 using the velocities.

Times outside the samples raise :class:`~orthorect.errors.OutOfRangeError` unless
``extrapolate=True`` (then the end segment / window is used).
"""

from __future__ import annotations

import numpy as np

from ..errors import OutOfRangeError
from ..scene import Interpolation


def segment_index(times: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Index k of the last sample with ``times[k] <= t``, clamped to ``[0, n-2]``."""
    k = np.searchsorted(times, t, side="right") - 1
    return np.clip(k, 0, len(times) - 2)


def check_range(times: np.ndarray, t: np.ndarray, what: str, extrapolate: bool) -> None:
    """Raise if any ``t`` lies outside ``[times[0], times[-1]]`` (unless extrapolating)."""
    if extrapolate:
        return
    t = np.asarray(t)
    bad = (t < times[0]) | (t > times[-1]) | ~np.isfinite(t)
    if np.any(bad):
        i = int(np.flatnonzero(bad.ravel())[0])
        raise OutOfRangeError(
            f"time {t.ravel()[i]:.6f} s is outside the {what} samples "
            f"[{times[0]:.6f}, {times[-1]:.6f}] s"
        )


def lagrange(times: np.ndarray, values: np.ndarray, t: np.ndarray, order: int) -> np.ndarray:
    """Lagrange interpolation of ``values (n, d)`` at ``t`` through ``order`` samples."""
    n = len(times)
    k = segment_index(times, t)
    start = np.clip(k - order // 2 + 1, 0, n - order)
    idx = start[..., None] + np.arange(order)  # (..., N)
    tw = times[idx]
    out = np.zeros(np.shape(t) + values.shape[1:])
    tt = np.asarray(t, dtype=np.float64)[..., None]
    for j in range(order):
        w = np.ones(np.shape(t))
        for m in range(order):
            if m != j:
                w = w * (tt[..., 0] - tw[..., m]) / (tw[..., j] - tw[..., m])
        out += w[..., None] * values[idx[..., j]]
    return out


def linear(times: np.ndarray, values: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Linear interpolation between samples k and k+1 (extrapolates the end segments)."""
    k = segment_index(times, t)
    f = ((t - times[k]) / (times[k + 1] - times[k]))[..., None]
    return values[k] * (1.0 - f) + values[k + 1] * f


def hermite(times: np.ndarray, positions: np.ndarray, velocities: np.ndarray,
            t: np.ndarray) -> np.ndarray:
    """Cubic Hermite between samples k and k+1 from positions and velocities."""
    k = segment_index(times, t)
    h = (times[k + 1] - times[k])[..., None]
    s = ((t - times[k]) / (times[k + 1] - times[k]))[..., None]
    s2, s3 = s * s, s * s * s
    h00 = 2 * s3 - 3 * s2 + 1
    h10 = s3 - 2 * s2 + s
    h01 = -2 * s3 + 3 * s2
    h11 = s3 - s2
    return (h00 * positions[k] + h10 * h * velocities[k]
            + h01 * positions[k + 1] + h11 * h * velocities[k + 1])


def slerp(times: np.ndarray, quats: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Spherical linear interpolation of unit quaternions between samples k and k+1."""
    k = segment_index(times, t)
    f = (t - times[k]) / (times[k + 1] - times[k])
    q0, q1 = quats[k], quats[k + 1]
    dot = np.sum(q0 * q1, axis=-1)
    q1 = np.where((dot < 0)[..., None], -q1, q1)
    dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    sin_t = np.sin(theta)
    small = sin_t < 1e-12
    safe = np.where(small, 1.0, sin_t)
    w0 = np.where(small, 1.0 - f, np.sin((1.0 - f) * theta) / safe)
    w1 = np.where(small, f, np.sin(f * theta) / safe)
    q = w0[..., None] * q0 + w1[..., None] * q1
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def interpolate_positions(times: np.ndarray, positions: np.ndarray,
                          velocities: np.ndarray | None, method: Interpolation,
                          t: np.ndarray, extrapolate: bool = False) -> np.ndarray:
    """Ephemeris positions at ``t`` with the scene's interpolation ``method``."""
    t = np.asarray(t, dtype=np.float64)
    check_range(times, t, "ephemeris", extrapolate)
    if method.method == "lagrange":
        return lagrange(times, positions, t, method.order)
    if method.method == "hermite":
        return hermite(times, positions, velocities, t)
    return linear(times, positions, t)


def interpolate_quaternions(times: np.ndarray, quats: np.ndarray, method: Interpolation,
                            t: np.ndarray, extrapolate: bool = False) -> np.ndarray:
    """Attitude quaternions at ``t`` (unit, scalar first) with the scene's ``method``."""
    t = np.asarray(t, dtype=np.float64)
    check_range(times, t, "attitude", extrapolate)
    if method.method == "slerp":
        return slerp(times, quats, t)
    q = lagrange(times, quats, t, method.order) if method.method == "lagrange" else linear(
        times, quats, t)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)
