"""Quaternions and rotations: the package's one home of them.

Quaternions are scalar first, ``q = (q0, q1, q2, q3)``, multiplied by the Hamilton product (seed
001 eq. 1) and turned into matrices by seed 001 eq. 2, ``v_ref = R(q)·v_body``, so that
``R(p ⊗ q) = R(p)·R(q)``. Every function is vectorised over leading axes. :func:`qmul`,
:func:`normalise`, :func:`pure` and :func:`rotation_matrix` are analytic and keep complex input
complex (the QDE fit takes its derivatives by complex steps through them).
"""

from __future__ import annotations

import numpy as np


def qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a ⊗ b`` (broadcasting; real or complex), seed 001 eq. 1."""
    a0, a1, a2, a3 = np.moveaxis(np.asarray(a), -1, 0)
    b0, b1, b2, b3 = np.moveaxis(np.asarray(b), -1, 0)
    return np.stack([
        a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3,
        a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2,
        a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1,
        a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0,
    ], axis=-1)


def normalise(q: np.ndarray) -> np.ndarray:
    """``q / √(q·q)``: analytic, so that complex-step derivatives go through it."""
    return q / np.sqrt(np.sum(q * q, axis=-1, keepdims=True))


def pure(v: np.ndarray) -> np.ndarray:
    """The pure quaternion ``(0, v)`` of vectors ``(..., 3)``."""
    v = np.asarray(v)
    return np.concatenate([np.zeros(v.shape[:-1] + (1,), v.dtype), v], axis=-1)


def rotation_matrix(q: np.ndarray) -> np.ndarray:
    """Seed 001 eq. 2 for real or complex quaternions (complex input gives complex matrices).

    ``v_ref = R(q) · v_body``; shape ``(..., 3, 3)``.
    """
    q = np.asarray(q)
    q0, q1, q2, q3 = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    r = np.empty(q.shape[:-1] + (3, 3), np.result_type(q.dtype, np.float64))
    r[..., 0, 0] = q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3
    r[..., 0, 1] = 2 * (q1 * q2 - q0 * q3)
    r[..., 0, 2] = 2 * (q1 * q3 + q0 * q2)
    r[..., 1, 0] = 2 * (q2 * q1 + q0 * q3)
    r[..., 1, 1] = q0 * q0 - q1 * q1 + q2 * q2 - q3 * q3
    r[..., 1, 2] = 2 * (q2 * q3 - q0 * q1)
    r[..., 2, 0] = 2 * (q3 * q1 - q0 * q2)
    r[..., 2, 1] = 2 * (q2 * q3 + q0 * q1)
    r[..., 2, 2] = q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3
    return r


def quaternion_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of unit quaternions ``(q0, q1, q2, q3)``, scalar first, seed 001 eq. 2.

    ``v_ref = R(q) · v_body``; shape ``(..., 3, 3)``. The input is taken as float64 (the
    rigorous model's form; :func:`rotation_matrix` is the same for complex input).
    """
    return rotation_matrix(np.asarray(q, dtype=np.float64))


def matrix_quaternion(r: np.ndarray) -> np.ndarray:
    """Unit quaternion (scalar first, q0 >= 0) of rotation matrices, the inverse of eq. 2."""
    r = np.asarray(r, dtype=np.float64)
    m = r.reshape(-1, 3, 3)
    out = np.empty((m.shape[0], 4))
    tr = m[:, 0, 0] + m[:, 1, 1] + m[:, 2, 2]
    # Shepperd's method: pick the largest of 4 q_i^2 for stability.
    cand = np.stack([1 + tr, 1 + 2 * m[:, 0, 0] - tr, 1 + 2 * m[:, 1, 1] - tr,
                     1 + 2 * m[:, 2, 2] - tr], axis=1)
    best = np.argmax(cand, axis=1)
    for i in range(4):
        sel = best == i
        if not np.any(sel):
            continue
        a = m[sel]
        s = 2.0 * np.sqrt(cand[sel, i])
        if i == 0:
            q = [s / 4, (a[:, 2, 1] - a[:, 1, 2]) / s, (a[:, 0, 2] - a[:, 2, 0]) / s,
                 (a[:, 1, 0] - a[:, 0, 1]) / s]
        elif i == 1:
            q = [(a[:, 2, 1] - a[:, 1, 2]) / s, s / 4, (a[:, 0, 1] + a[:, 1, 0]) / s,
                 (a[:, 0, 2] + a[:, 2, 0]) / s]
        elif i == 2:
            q = [(a[:, 0, 2] - a[:, 2, 0]) / s, (a[:, 0, 1] + a[:, 1, 0]) / s, s / 4,
                 (a[:, 1, 2] + a[:, 2, 1]) / s]
        else:
            q = [(a[:, 1, 0] - a[:, 0, 1]) / s, (a[:, 0, 2] + a[:, 2, 0]) / s,
                 (a[:, 1, 2] + a[:, 2, 1]) / s, s / 4]
        out[sel] = np.stack(q, axis=1)
    out *= np.where(out[:, :1] < 0, -1.0, 1.0)
    return out.reshape(r.shape[:-2] + (4,))


def rotation_vector(r: np.ndarray) -> np.ndarray:
    """Rotation vector of rotation matrices (the log map), for small-to-moderate angles."""
    q = matrix_quaternion(r)
    s = np.linalg.norm(q[..., 1:], axis=-1, keepdims=True)
    ang = 2.0 * np.arctan2(s, q[..., :1])
    return np.where(s > 0, q[..., 1:] * ang / np.where(s > 0, s, 1.0), 0.0)


def rotvec_matrix(w: np.ndarray) -> np.ndarray:
    """Rotation matrices of small rotation vectors (Rodrigues), ``(..., 3) -> (..., 3, 3)``."""
    th = np.linalg.norm(w, axis=-1, keepdims=True)
    k = np.where(th > 0, w / np.where(th > 0, th, 1), 0.0)
    kx = np.zeros(w.shape[:-1] + (3, 3))
    kx[..., 0, 1], kx[..., 0, 2] = -k[..., 2], k[..., 1]
    kx[..., 1, 0], kx[..., 1, 2] = k[..., 2], -k[..., 0]
    kx[..., 2, 0], kx[..., 2, 1] = -k[..., 1], k[..., 0]
    th = th[..., None]
    return np.eye(3) + np.sin(th) * kx + (1 - np.cos(th)) * (kx @ kx)
