"""Seed 001's step 2 for the QDE fit: initial values from the control points and the camera.

Initial values = the prior (the paper's step 2; no attitude or ephemeris data used)
----------------------------------------------------------------------------------
Because the total correction is regularised, the initial values are the Tikhonov prior, and
the paper's "rates zero" start is then a poor prior: an Earth-pointing satellite turns at the
orbital rate, ~1e-3 rad/s, i.e. hundreds of pixels over the strip (measured over 12 scenes,
6 points: 0.75 px median check error from it, one failure; 0.35 px from the default, none;
the same from 13 points on). The default start (see
:func:`initial_values`) is therefore the Earth-pointing frame of a circular orbit placed by an
affine fit of the control points; ``initial="paper"`` gives step 2 literally (zero rates,
Wahba attitude from the control points); ``use_nominal=True`` starts from (and regularises
towards) the nominal ephemeris and attitude, fitted by the linear model over the points' span.

The camera rays are :func:`~orthorect.model.los.focal_plane_vector`'s: a :class:`.Camera` has the
focal-plane fields it reads.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..earth import GM, OMEGA_EARTH
from ..gcps import GcpSet
from ..geometry import matrix_quaternion, rotation_vector
from ..model.los import focal_plane_vector
from ..model.sensor import SensorModel
from ..scene import SceneModel
from .errors import QdeError
from .qde_model import Camera


def _wahba(body: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Rotation ``R`` (ref ← body) minimising ``Σ |ref_i − R body_i|²`` (Kabsch/SVD)."""
    b = ref.T @ body
    u, _, vt = np.linalg.svd(b)
    d = np.sign(np.linalg.det(u @ vt))
    return u @ np.diag([1.0, 1.0, d]) @ vt


@dataclass
class InitialValues:
    x0: np.ndarray
    xdot: np.ndarray
    q0: np.ndarray
    omega: np.ndarray
    slant_range: float
    how: str


INITIAL = ("earth-pointing", "paper")


def initial_values(cam: Camera, gcps: GcpSet, initial: str = "earth-pointing") -> InitialValues:
    """Initial values (= the Tikhonov prior) from the control points and the camera alone.

    An affine fit ``P ≈ G0 + a·Δline + b·Δsample`` of the control points' ground coordinates
    gives ``G0`` (image centre on the ground), the footprint velocity ``Ġ = a·dline/dτ`` and the
    across-track pixel ``|b|``, hence the slant range ``D = |b|·f/pixel``. The body frame has
    ``z`` along the geocentric radial of ``X0``; the camera mounting of the scene applied, the
    projection centre is ``X0 = G0 − D·v`` with ``v`` the centre pixel's direction, and
    ``|Ẋ|`` is the circular orbit speed ``√(GM/|X0|)``; eight passes make these consistent.

    * ``"earth-pointing"`` (default): the frame of an Earth-pointing satellite -- ``y`` along
      the inertial velocity ``Ẋ + Ω_E × X`` (``|Ẋ + Ω_E × X| = √(GM/r)``), turning with the
      orbit: ``ω = (−n, 0, 0) − R0ᵀ Ω_E`` (``n = √(GM/r³)``); the track direction is the
      footprint velocity less the part due to the turning line of sight, ``D·(ω × v)``.
    * ``"paper"``: seed 001 step 2 literally -- ``ω = 0``, ``Ẋ`` along the footprint velocity,
      ``q0`` the attitude that best turns the control points' camera rays onto the directions
      from ``X(τ_i)`` to them (Wahba's problem, by SVD).

    Only ``GM``, Earth's rotation rate and the nominal camera, mounting and line timing are
    used: no attitude, no ephemeris.
    """
    if initial not in INITIAL:
        raise QdeError(f"initial: expected one of {', '.join(INITIAL)}, got {initial!r}")
    earth = initial == "earth-pointing"
    xyz = gcps.xyz
    dl = gcps.line - (cam.lines - 1) / 2.0
    ds = gcps.sample - cam.center_sample
    a = np.stack([np.ones_like(dl), dl, ds], axis=1)
    coef, *_ = np.linalg.lstsq(a, xyz, rcond=None)
    g0, along, across = coef
    slant = float(np.linalg.norm(across) * cam.scale)
    spin = np.array([0.0, 0.0, OMEGA_EARTH])
    u_c = cam.mounting @ focal_plane_vector(cam, np.array(cam.center_sample))
    footprint = along * float(cam.line_rate(np.array(0.0)))  # m/s, ITRF
    x0 = g0 - slant * g0 / np.linalg.norm(g0)
    body = None
    omega = np.zeros(3)
    for _ in range(8):
        r = float(np.linalg.norm(x0))
        up = x0 / r
        speed = np.sqrt(GM / r)  # circular orbit, inertial
        track = footprint
        if earth and body is not None:
            omega = np.array([-speed / r, 0.0, 0.0]) - body.T @ spin
            track = footprint - slant * np.cross(body @ omega, body @ u_c)
        track = track - np.dot(track, up) * up
        track /= np.linalg.norm(track)
        if earth:
            w = np.cross(spin, x0)
            tw = float(np.dot(track, w))
            xdot = (-tw + np.sqrt(tw * tw - float(w @ w) + speed * speed)) * track
            y = xdot + w
        else:
            xdot = speed * track
            y = track.copy()
        y = y - np.dot(y, up) * up
        y /= np.linalg.norm(y)
        body = np.stack([np.cross(y, up), y, up], axis=1)  # columns x, y, z in ITRF
        x0 = g0 - slant * (body @ u_c)
    if earth:
        omega = np.array([-speed / r, 0.0, 0.0]) - body.T @ spin
        return InitialValues(x0, xdot, matrix_quaternion(body), omega, slant,
                             "affine fit of the control points, Earth-pointing body frame "
                             "turning with a circular orbit")
    tau = cam.tau(gcps.line)
    ref = xyz - (x0 + xdot * tau[:, None])
    ref /= np.linalg.norm(ref, axis=1, keepdims=True)
    rays = focal_plane_vector(cam, gcps.sample) @ cam.mounting.T  # M·u, row-wise
    return InitialValues(x0, xdot, matrix_quaternion(_wahba(rays, ref)), np.zeros(3), slant,
                         "affine fit of the control points, circular orbit speed along the "
                         "footprint, Wahba attitude, zero rates (Gong et al. 2012, step 2)")


def nominal_values(cam: Camera, scene: SceneModel, gcps: GcpSet) -> InitialValues:
    """Start from the nominal ephemeris/attitude: the linear model fitted over the span."""
    model = SensorModel(scene)
    tau = cam.tau(gcps.line)
    lo, hi = float(min(tau.min(), -0.5)), float(max(tau.max(), 0.5))
    tt = np.linspace(lo, hi, 41)
    x = model.position(tt + cam.t_ref)
    a = np.stack([np.ones_like(tt), tt], axis=1)
    (x0, xdot), *_ = np.linalg.lstsq(a, x, rcond=None)
    r0 = model.body_rotation(np.array(cam.t_ref))
    rel = np.einsum("ji,njk->nik", r0, model.body_rotation(tt + cam.t_ref))  # R0ᵀ R(τ)
    rv = rotation_vector(rel)
    omega = np.linalg.lstsq(tt[:, None], rv, rcond=None)[0][0]
    slant = float(np.linalg.norm(gcps.xyz.mean(axis=0) - x0))
    return InitialValues(x0, xdot, matrix_quaternion(r0), omega, slant,
                         "nominal ephemeris and attitude, linear fit over the control points")
