"""Seed 001's QDE model of a focal-plane pushbroom scene: camera, pose, parametrisations and
the observation equations (the fit: :mod:`.qde`; its solvers: :mod:`.qde_solvers`).

Model (seed 001 eqs. 2, 4, 5, 6)
--------------------------------
For a line imaged at ``t`` (the scene's ``line_time``; ``τ = t − t_ref``, ``t_ref`` the time of
the scene's centre line)::

    X(τ) = X0 + Ẋ·τ                                  projection centre, ITRF
    q(τ) = normalise(q0 + ½·τ·q0 ⊗ (0, ω))           eq. 5 with eq. 4's matrix (see below)
    d    = M^T · R(q(τ))^T · (P − X(τ))             camera-frame direction to ground point P

``R`` is eq. 2 (body → ITRF, :func:`~orthorect.geometry.quaternion_matrix`), ``M`` the scene's
fixed camera mounting ``R_body←cam``. The camera is seed 001's focal plane,
``u = normalise((s − c)·pixel, 0, −f)``, so the collinearity condition (eq. 6) reads::

    sample = c + (f/pixel) · d_x / (−d_z)        0 = (f/pixel) · d_y / (−d_z) =: η

and the line of a ground point is the line whose time solves ``η(τ) = 0``. Eq. 4's matrix is that
of ``q ⊗ (0, ω)`` (its second row is ``ωx q0 + ωz q2 − ωy q3``), i.e. ``ω`` is the angular rate
in the *body* frame; eqs. 3 and 5 print it as "ω q". Both are the same model (``ω_ITRF = R(q0)
ω_body``); we follow the matrices. The first-order, normalised path is a rotation about the fixed
body axis ``ω`` by ``2·atan(|ω|τ/2)``, within 1e-8 rad of a uniform rotation over a 9 s scene.

Eq. 9: three independent rotation parameters
--------------------------------------------
Eq. 9 (garbled in the OCR) is, from its legible second form, ``Δq = ½·q ⊗ (0, w)``: the vector
part ``(w1 q0 − w2 q3 + w3 q2, w1 q3 + w2 q0 − w3 q1, −w1 q2 + w2 q1 + w3 q0)`` is exactly
``q0 w − w × q_v``, the differential of ``R`` in the body frame (``dR·R^T`` skew-symmetric with
the three parameters, as the text derives). The paper then re-normalises the updated quaternion
(it recomputes q0 from ``√(1 − q1² − q2² − q3²)``). We use the closed form of the same thing::

    q0(w) = normalise(q_ref + ½·q_ref ⊗ (0, w)) = q_ref ⊗ (1, w/2) / √(1 + |w|²/4)

a rotation of ``q_ref`` by ``2·atan(|w|/2)`` about the body axis ``w`` (``w/2`` is the
Gibbs/Rodrigues vector; ``w`` equals the rotation vector to first order). It is exactly unit for
every ``w`` (the paper's ``√(1 − |q_v|²)`` fails when ``|q_v| > 1`` after a large update), has
no singularity short of 180°, and needs no trigonometric function. ``q_ref`` is the initial
attitude, held fixed, so ``w`` is the total correction to it and ``w = 0`` is the initial value.
The unknowns are ``(X0, Ẋ, w, ω)``: 12, so at least 6 points (2 equations each).

Observation equations and scaling
---------------------------------
Residuals are image coordinates, ``L = (line, sample)_observed − (line, sample)_model`` in pixels
with unit weights (``P = I``). The design matrix ``C = ∂(line, sample)/∂parameters`` is exact:
at each point's solved ``τ*``, ``∂line/∂p = −(dl/dτ)·η_p/η_τ`` and ``∂sample/∂p = σ_p −
σ_τ·η_p/η_τ`` (implicit function theorem), the partials at fixed ``τ`` by complex steps (no
difference quotient, so no truncation or cancellation error; central differences left a
3e-8 relative noise that, amplified by the weakest direction, kept increments at 1e-5 and the
1e-6 test out of reach). Parameters are scaled so that one unit moves the image by about one
pixel (position ``D·pixel/f`` metres, ``D`` the slant range; velocity that over ``T``, the
control points' half time span; angles ``pixel/f`` rad; rates that over ``T``): ``K = I``, ``λ``
is in pixels², and the convergence test ``max|δ| < 1e-6`` is in these units.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..gcps import GcpSet
from ..geometry import normalise, pure, qmul, rotation_matrix
from ..model.los import line_time as _line_time
from ..model.los import mounting_matrix
from ..model.los import time_line as _time_line
from ..scene import LineTime, SceneModel
from .errors import QdeError

NOT_CONVERGED = "不收敛 (did not converge)"


def rotation_parameters_quaternion(q_ref: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Eq. 9 closed: ``q0 = normalise(q_ref + ½ q_ref ⊗ (0, w))`` (broadcasting over ``w``)."""
    w = np.asarray(w)
    one = np.ones(w.shape[:-1] + (1,))
    return normalise(qmul(q_ref, np.concatenate([one, 0.5 * w], axis=-1)))


def qde_quaternion(q0: np.ndarray, omega: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Eq. 5 (with eq. 4's matrix), normalised: ``q(τ) = normalise(q0 + ½ τ q0 ⊗ (0, ω))``.

    ``q0`` ``(..., 4)`` and ``omega`` ``(..., 3)`` broadcast against ``τ[..., None]``.
    """
    tau = np.asarray(tau)[..., None]
    return normalise(q0 + 0.5 * tau * qmul(q0, pure(omega)))


@dataclass(frozen=True)
class Camera:
    """What the fit takes from the scene model: focal plane, mounting, line timing."""

    focal_length: float
    pixel_size: float
    center_sample: float
    mounting: np.ndarray  # R_body<-cam (3, 3)
    line_time: LineTime
    t_ref: float  # seconds since the scene epoch: time of the centre line
    lines: int
    samples: int

    @classmethod
    def from_scene(cls, scene: SceneModel) -> Camera:
        la = scene.look_angles
        if la.kind != "focal_plane":
            raise QdeError(f"{scene.source}: QDE exterior orientation needs a focal_plane camera "
                           f"(seed 001's u = normalise((s - c)*pixel, 0, -f)), the scene has "
                           f"look_angles of kind {la.kind!r}")
        t_ref = float(_line_time(scene.line_time, (scene.lines - 1) / 2.0))
        return cls(la.focal_length, la.pixel_size, la.center_sample,
                   mounting_matrix(scene.mounting), scene.line_time, t_ref, scene.lines,
                   scene.samples)

    @property
    def scale(self) -> float:
        """Focal length in pixels."""
        return self.focal_length / self.pixel_size

    def tau(self, line: np.ndarray) -> np.ndarray:
        return _line_time(self.line_time, line) - self.t_ref

    def line(self, tau: np.ndarray) -> np.ndarray:
        return _time_line(self.line_time, np.asarray(tau) + self.t_ref)

    def line_rate(self, tau: np.ndarray) -> np.ndarray:
        """``d line / d τ`` (lines per second)."""
        lt = self.line_time
        tau = np.asarray(tau, np.float64)
        if not lt.is_table:
            return np.full(tau.shape, 1.0 / lt.line_period)
        h = 1e-3
        return (self.line(tau + h) - self.line(tau - h)) / (2 * h)

    def same_as(self, other: Camera) -> bool:
        return (self.focal_length == other.focal_length and self.pixel_size == other.pixel_size
                and self.center_sample == other.center_sample
                and np.array_equal(self.mounting, other.mounting) and self.t_ref == other.t_ref)


@dataclass(frozen=True)
class Pose:
    """The QDE exterior orientation: ``X(τ) = X0 + Ẋτ``, ``q(τ)`` from ``q0`` and body ``ω``."""

    x0: np.ndarray  # (..., 3) m, ITRF
    xdot: np.ndarray  # (..., 3) m/s
    q0: np.ndarray  # (..., 4) unit, body -> ITRF
    omega: np.ndarray  # (..., 3) rad/s, body frame


class Parametrisation:
    """Parameter vector ↔ :class:`Pose`. Subclasses: 12 (QDE) and 13 (YM) unknowns."""

    n: int = 12
    names: tuple[str, ...] = ()

    def pose(self, p: np.ndarray) -> Pose:  # p: (..., n)
        raise NotImplementedError

    def scales(self, metres_per_px: float, ifov: float, half_span: float) -> np.ndarray:
        raise NotImplementedError


class RotationParameters(Parametrisation):
    """Seed 001: ``(X0, Ẋ, w, ω)``, ``q0 = q_ref ⊗ (1, w/2)`` normalised (eq. 9)."""

    n = 12
    names = ("X0", "Y0", "Z0", "Xdot", "Ydot", "Zdot", "w1", "w2", "w3", "wx", "wy", "wz")

    def __init__(self, q_ref: np.ndarray):
        self.q_ref = np.asarray(q_ref, np.float64)

    def pose(self, p: np.ndarray) -> Pose:
        p = np.asarray(p)
        return Pose(p[..., 0:3], p[..., 3:6],
                    rotation_parameters_quaternion(self.q_ref, p[..., 6:9]), p[..., 9:12])

    def scales(self, metres_per_px: float, ifov: float, half_span: float) -> np.ndarray:
        return np.repeat([metres_per_px, metres_per_px / half_span, ifov, ifov / half_span], 3)


class QuaternionParameters(Parametrisation):
    """YM (seed 001 ref. [14]): ``(X0, Ẋ, q0 (4 components), ω)``, ``|q0| = 1`` a condition."""

    n = 13
    names = ("X0", "Y0", "Z0", "Xdot", "Ydot", "Zdot", "q0", "q1", "q2", "q3", "wx", "wy",
             "wz")

    def pose(self, p: np.ndarray) -> Pose:
        p = np.asarray(p)
        return Pose(p[..., 0:3], p[..., 3:6], normalise(p[..., 6:10]), p[..., 10:13])

    def scales(self, metres_per_px: float, ifov: float, half_span: float) -> np.ndarray:
        return np.concatenate([np.repeat([metres_per_px, metres_per_px / half_span], 3),
                               np.full(4, ifov / 2.0), np.full(3, ifov / half_span)])


# -- collinearity: camera-frame directions, the line solve, the design matrix ----------------


def camera_directions(cam: Camera, pose: Pose, tau: np.ndarray, xyz: np.ndarray) -> np.ndarray:
    """``d = Mᵀ R(q(τ))ᵀ (P − X(τ))``; pose arrays broadcast against the points' axis."""
    tau = np.asarray(tau)
    q = qde_quaternion(pose.q0[..., None, :], pose.omega[..., None, :], tau)
    x = pose.x0[..., None, :] + pose.xdot[..., None, :] * tau[..., None]
    rel = xyz - x
    body = np.einsum("...ji,...j->...i", rotation_matrix(q), rel)
    return body @ cam.mounting  # row vector times M == Mᵀ·v


def focal_coordinates(cam: Camera, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(η, sample)``: along-track focal-plane coordinate (pixels, 0 on the line) and sample."""
    k = cam.scale / -d[..., 2]
    return d[..., 1] * k, cam.center_sample + d[..., 0] * k


def solve_lines(cam: Camera, pose: Pose, xyz: np.ndarray, tau0: np.ndarray | None = None,
                tol: float = 1e-9, max_iter: int = 60) -> np.ndarray:
    """Times ``τ`` (s from ``t_ref``) at which ground points lie in the scan plane (η = 0).

    Newton, ``dη/dτ`` by a complex step, until the step is below ``tol`` lines (η itself
    carries ~1e-10 px of rounding noise); NaN where it fails.
    """
    xyz = np.asarray(xyz, np.float64).reshape(-1, 3)
    tol = tol / float(cam.line_rate(np.array(0.0)))
    tau = np.zeros(len(xyz)) if tau0 is None else np.array(tau0, np.float64).ravel()
    h = 1e-30
    done = ~np.isfinite(tau) | ~np.all(np.isfinite(xyz), axis=1)
    tau[done] = np.nan
    for _ in range(max_iter):
        act = np.flatnonzero(~done)
        if act.size == 0:
            break
        t = tau[act]
        eta = focal_coordinates(cam, camera_directions(cam, pose, t + 1j * h, xyz[act]))[0]
        with np.errstate(divide="ignore", invalid="ignore"):
            step = -eta.real / (eta.imag / h)
        step = np.clip(step, -60.0, 60.0)
        tau[act] = t + step
        bad = ~np.isfinite(step)
        tau[act[bad]] = np.nan
        done[act[(np.abs(step) < tol) | bad]] = True
    tau[~done] = np.nan
    return tau


def project(cam: Camera, pose: Pose, xyz: np.ndarray, tau0: np.ndarray | None = None
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Image ``(line, sample)`` of ECEF points under the QDE model, and their ``τ``."""
    xyz = np.asarray(xyz, np.float64).reshape(-1, 3)
    tau = solve_lines(cam, pose, xyz, tau0)
    sample = focal_coordinates(cam, camera_directions(cam, pose, tau, xyz))[1]
    return cam.line(tau), sample, tau


class Problem:
    """The observation equations of one set of control points under one parametrisation."""

    def __init__(self, cam: Camera, param: Parametrisation, gcps: GcpSet, p_init: np.ndarray,
                 scales: np.ndarray):
        self.cam = cam
        self.param = param
        self.line = np.asarray(gcps.line, np.float64)
        self.sample = np.asarray(gcps.sample, np.float64)
        self.xyz = gcps.xyz
        self.ids = np.asarray(gcps.ids)
        self.p_init = np.asarray(p_init, np.float64)
        self.scales = np.asarray(scales, np.float64)
        self.tau_obs = cam.tau(self.line)
        self.m = 2 * len(self.line)

    def params(self, z: np.ndarray) -> np.ndarray:
        return self.p_init + z * self.scales

    def residuals(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``L`` (2n,) = observed − model, interleaved (line, sample) per point; and ``τ*``."""
        pose = self.param.pose(self.params(z))
        line, sample, tau = project(self.cam, pose, self.xyz, self.tau_obs)
        r = np.stack([self.line - line, self.sample - sample], axis=1).ravel()
        return r, tau

    def jacobian(self, z: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """``C = ∂(line, sample)/∂z`` (2n, n) at the points' solved times ``τ``.

        Partials at fixed ``τ`` by complex steps (exact to rounding: no difference quotient),
        then the implicit line solve: ``dτ/dz = −η_z/η_τ``.
        """
        n = self.param.n
        h = 1e-30
        pz = self.params(z)[None, :] + 1j * h * np.diag(self.scales)  # (n, n)
        d = camera_directions(self.cam, self.param.pose(pz), tau, self.xyz)  # (n, pts, 3)
        eta, samp = focal_coordinates(self.cam, d)
        eta_p = eta.imag.T / h  # (pts, n)
        samp_p = samp.imag.T / h
        pose = self.param.pose(self.params(z))
        e_t, s_t = focal_coordinates(self.cam, camera_directions(self.cam, pose, tau + 1j * h,
                                                                 self.xyz))
        dtau = -eta_p / (e_t.imag / h)[:, None]
        jl = self.cam.line_rate(tau)[:, None] * dtau
        js = samp_p + (s_t.imag / h)[:, None] * dtau
        return np.stack([jl, js], axis=1).reshape(self.m, n)
