"""Seed 000's line-of-sight model, one function per equation.

Image coordinates ``(line, sample)`` are 0-based with integer values at pixel centres. The
attitude quaternions (seed 001 eq. 2, :func:`quaternion_matrix`, and its inverse
:func:`matrix_quaternion`) are :mod:`orthorect.geometry`'s, named here too.
"""

from __future__ import annotations

import numpy as np

from ..geometry import matrix_quaternion as matrix_quaternion
from ..geometry import quaternion_matrix as quaternion_matrix
from ..scene import Correction, LineTime, LookAngles, Mounting


def line_time(lt: LineTime, line: np.ndarray) -> np.ndarray:
    """Acquisition time of image lines, seconds since the scene epoch.

    Seed 000 eq. 1: ``t = t0 + Δt · (l − l0)``; or, for a line-time table, piecewise linear
    through ``(lines, times)`` with the end segments extended.
    """
    line = np.asarray(line, dtype=np.float64)
    if not lt.is_table:
        return lt.reference_time + lt.line_period * (line - lt.reference_line)
    return _piecewise(lt.lines, lt.times, line)


def time_line(lt: LineTime, t: np.ndarray) -> np.ndarray:
    """The inverse of :func:`line_time`: the (fractional) line imaged at time ``t``."""
    t = np.asarray(t, dtype=np.float64)
    if not lt.is_table:
        return lt.reference_line + (t - lt.reference_time) / lt.line_period
    return _piecewise(lt.times, lt.lines, t)


def _piecewise(x: np.ndarray, y: np.ndarray, q: np.ndarray) -> np.ndarray:
    k = np.clip(np.searchsorted(x, q, side="right") - 1, 0, len(x) - 2)
    return y[k] + (q - x[k]) * (y[k + 1] - y[k]) / (x[k + 1] - x[k])


def look_angles(la: LookAngles, sample: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Look angles ``(ψx(s), ψy(s))`` in radians for the ``table`` and ``polynomial`` forms.

    Table form: linear between integer detectors, the end segments extended. Polynomial form:
    ``ψ(s) = Σ c_i ((s − s0)/k)^i``.
    """
    s = np.asarray(sample, dtype=np.float64)
    if la.kind == "table":
        n = la.psi_x.size
        idx = np.arange(n, dtype=np.float64)
        if n == 1:
            return np.full(s.shape, la.psi_x[0]), np.full(s.shape, la.psi_y[0])
        return _piecewise(idx, la.psi_x, s), _piecewise(idx, la.psi_y, s)
    if la.kind == "polynomial":
        x = (s - la.center) / la.scale
        return (np.polynomial.polynomial.polyval(x, la.coeffs_x),
                np.polynomial.polynomial.polyval(x, la.coeffs_y))
    raise ValueError(f"look_angles form {la.kind!r} has no look angles")


def corrected_angles(psi_x: np.ndarray, psi_y: np.ndarray, corr: Correction | None,
                     line: np.ndarray, sample: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Seed 000's linear LOS-vector correction (eq. 14 with ``g = a + b·i + c·j``).

    ``ψ' = ψ + a + b·line + c·sample`` for both components.
    """
    if corr is None:
        return psi_x, psi_y
    ax, bx, cx = corr.psi_x
    ay, by, cy = corr.psi_y
    return psi_x + ax + bx * line + cx * sample, psi_y + ay + by * line + cy * sample


def camera_vector(psi_x: np.ndarray, psi_y: np.ndarray) -> np.ndarray:
    """Unit line of sight in the camera frame, seed 000 eqs. 2-3.

    ``U = (−tan ψy, tan ψx, −1)ᵀ · K`` with ``K = 1/√(1 + tan²ψy + tan²ψx)``; shape ``(..., 3)``.
    """
    dx, dy = np.tan(psi_y), np.tan(psi_x)
    u = np.stack([-dx, dy, -np.ones_like(dx)], axis=-1)
    return u / np.sqrt(1.0 + dx * dx + dy * dy)[..., None]


def focal_plane_vector(la: LookAngles, sample: np.ndarray) -> np.ndarray:
    """Seed 001's frame camera row: ``u = normalise((s − c)·pixel, 0, −f)``."""
    s = np.asarray(sample, dtype=np.float64)
    x = (s - la.center_sample) * la.pixel_size
    u = np.stack([x, np.zeros_like(x), np.full_like(x, -la.focal_length)], axis=-1)
    return u / np.linalg.norm(u, axis=-1, keepdims=True)


def table_vector(la: LookAngles, sample: np.ndarray) -> np.ndarray:
    """``look_vectors`` form: linear between integer detectors, then normalised."""
    s = np.asarray(sample, dtype=np.float64)
    n = la.vectors.shape[0]
    if n == 1:
        u = np.broadcast_to(la.vectors[0], s.shape + (3,))
    else:
        k = np.clip(np.floor(s).astype(np.int64), 0, n - 2)
        f = (s - k)[..., None]
        u = la.vectors[k] * (1.0 - f) + la.vectors[k + 1] * f
    return u / np.linalg.norm(u, axis=-1, keepdims=True)


def look_direction(la: LookAngles, corr: Correction | None, line: np.ndarray,
                   sample: np.ndarray) -> np.ndarray:
    """Camera-frame unit look direction of image points, whichever form the scene uses."""
    line, sample = np.broadcast_arrays(np.asarray(line, np.float64),
                                       np.asarray(sample, np.float64))
    if la.kind == "focal_plane":
        return focal_plane_vector(la, sample)
    if la.kind == "look_vectors":
        return table_vector(la, sample)
    psi_x, psi_y = look_angles(la, sample)
    psi_x, psi_y = corrected_angles(psi_x, psi_y, corr, line, sample)
    return camera_vector(psi_x, psi_y)


def mounting_matrix(m: Mounting) -> np.ndarray:
    """``R_body←camera``, seed 000 eq. 4, with the signs exactly as printed there.

    ``R = Rx(r) · Ry(p) · Rz(y)`` where ``Rx = [[1,0,0],[0,cos r,−sin r],[0,sin r,cos r]]``,
    ``Ry = [[cos p,0,−sin p],[0,1,0],[sin p,0,cos p]]`` and
    ``Rz = [[cos y,−sin y,0],[sin y,cos y,0],[0,0,1]]``.
    """
    cr, sr = np.cos(m.roll), np.sin(m.roll)
    cp, sp = np.cos(m.pitch), np.sin(m.pitch)
    cy, sy = np.cos(m.yaw), np.sin(m.yaw)
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    ry = np.array([[cp, 0.0, -sp], [0.0, 1.0, 0.0], [sp, 0.0, cp]])
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    return rx @ ry @ rz


def ground_point(position: np.ndarray, rotation: np.ndarray, u_cam: np.ndarray,
                 m: np.ndarray) -> np.ndarray:
    """Seed 000 eqs. 10/12: ``P = S + m · R_ITRF←cam · u``."""
    return position + m[..., None] * np.einsum("...ij,...j->...i", rotation, u_cam)
