"""Seed 001: exterior orientation of a focal-plane pushbroom scene from GCPs alone (QDE).

Gong et al. (2012) solve the exterior orientation of a pushbroom scene without usable attitude or
ephemeris data: 12 unknowns, Gauss-Newton on the collinearity condition, Tikhonov regularisation
with the parameter chosen by generalised cross-validation (GCV).

Model (seed 001 eqs. 2, 4, 5, 6)
--------------------------------
For a line imaged at ``t`` (the scene's ``line_time``; ``τ = t − t_ref``, ``t_ref`` the time of
the scene's centre line)::

    X(τ) = X0 + Ẋ·τ                                  projection centre, ITRF
    q(τ) = normalise(q0 + ½·τ·q0 ⊗ (0, ω))           eq. 5 with eq. 4's matrix (see below)
    d    = M^T · R(q(τ))^T · (P − X(τ))             camera-frame direction to ground point P

``R`` is eq. 2 (body → ITRF, :func:`~orthorect.model.los.quaternion_matrix`), ``M`` the scene's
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

How the regularised Gauss-Newton converges
------------------------------------------
Regularising each increment with its own GCV ``λ`` (``δ_k = (CᵀC + λ_k I)⁻¹CᵀL_k``, the paper
read literally) stalls: once the start's gross errors are gone, ``L_k`` is mostly noise, GCV on
the increment problem calls for full regularisation (λ ≈ 5e3-2.5e4 px² measured) and every
further step is damped by ``σ²/(σ²+λ)``. Measured on nine fits (6/13/27 points, three scenes):
eight still moved by more than 1e-6 after 500 iterations, one met the step test after 4 with a
least-squares gradient of 4e-2 -- a stall, not a solution. We regularise the *total*
correction instead, as Tikhonov does for a linear problem; the estimate minimises

    Φ_λ(z) = |L(z)|² + λ|z|²,      z = S⁻¹(p − p_init)   (scaled correction from the start)

Each Gauss-Newton step is eq. 12 applied to the pseudo-observations ``L_k + C z_k`` of the
linearised problem, i.e. ``δ = (CᵀC + λI)⁻¹(CᵀL_k − λ z_k)``, so a zero step means a zero
gradient of ``Φ_λ``: convergence is real, not a stall. ``λ`` is chosen by GCV on that
linearised problem at every iteration until it settles (relative change < 2 %) or for at most 8
iterations, then frozen and the iteration continued to the 1e-6 tolerance. A backtracking line
search on ``Φ_λ`` guards the far iterations; near the solution, where ``Φ_λ`` is flat to within
its rounding, the full step is taken. Measured: 3-6 iterations typically (up to ~20 when GCV
settles on a small λ; 40-60 on a 9 s strip, where the ~1 px model floor makes the residual
curvature that Gauss-Newton ignores large and convergence linear). The fixed point is a
regularised estimate, not the least-squares one: with 6-7 points that is the point (least
squares interpolates the noise; measured over 12 scenes with 6 points it diverged in 5 and
reached 0.78 px median check error in the others, QDE 0.35 px); with many points GCV's λ is
small and the estimate approaches least squares.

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

Convergence is reported honestly: non-finite values, a singular system, a residual that blows
up or 100 iterations without meeting the tolerance give ``converged=False`` and a message starting
with "不收敛 (did not converge)"; such a result refuses to predict or to become a scene.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field

import numpy as np

from ..errors import OrthorectError
from ..gcps import GcpError, GcpSet
from ..model.los import line_time as _line_time
from ..model.los import matrix_quaternion, mounting_matrix
from ..model.los import time_line as _time_line
from ..scene import (
    Attitude,
    Ephemeris,
    Interpolation,
    LineTime,
    SceneModel,
)

GM = 3.986004418e14  # m³/s², WGS84
OMEGA_EARTH = 7.292115e-5  # rad/s, WGS84
METHODS = ("qde", "qde-ls", "qde-ridge", "qde-ym")
TOL = 1e-6  # max |scaled increment| (≈ pixels) for convergence
MAX_ITER = 100
NOT_CONVERGED = "不收敛 (did not converge)"
MIN_POINTS = 6  # 12 unknowns, 2 equations per point


class QdeError(OrthorectError, ValueError):
    """A QDE fit cannot be made or used (too few points, not converged, wrong camera)."""


# ----------------------------------------------------------------------------------------------
# quaternions (scalar first, Hamilton product: R(p ⊗ q) = R(p)·R(q) with eq. 2's R)
# ----------------------------------------------------------------------------------------------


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


def _normalise(q: np.ndarray) -> np.ndarray:
    """``q / √(q·q)``: analytic, so that complex-step derivatives go through it."""
    return q / np.sqrt(np.sum(q * q, axis=-1, keepdims=True))


def _pure(v: np.ndarray) -> np.ndarray:
    v = np.asarray(v)
    return np.concatenate([np.zeros(v.shape[:-1] + (1,), v.dtype), v], axis=-1)


def rotation_matrix(q: np.ndarray) -> np.ndarray:
    """Eq. 2 for real or complex quaternions (``quaternion_matrix`` is the real-only twin)."""
    q0, q1, q2, q3 = np.moveaxis(np.asarray(q), -1, 0)
    rows = [
        [q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3, 2 * (q1 * q2 - q0 * q3), 2 * (q1 * q3 + q0 * q2)],
        [2 * (q2 * q1 + q0 * q3), q0 * q0 - q1 * q1 + q2 * q2 - q3 * q3, 2 * (q2 * q3 - q0 * q1)],
        [2 * (q3 * q1 - q0 * q2), 2 * (q2 * q3 + q0 * q1), q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3],
    ]
    return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)


def rotation_parameters_quaternion(q_ref: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Eq. 9 closed: ``q0 = normalise(q_ref + ½ q_ref ⊗ (0, w))`` (broadcasting over ``w``)."""
    w = np.asarray(w)
    one = np.ones(w.shape[:-1] + (1,))
    return _normalise(qmul(q_ref, np.concatenate([one, 0.5 * w], axis=-1)))


def qde_quaternion(q0: np.ndarray, omega: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Eq. 5 (with eq. 4's matrix), normalised: ``q(τ) = normalise(q0 + ½ τ q0 ⊗ (0, ω))``.

    ``q0`` ``(..., 4)`` and ``omega`` ``(..., 3)`` broadcast against ``τ[..., None]``.
    """
    tau = np.asarray(tau)[..., None]
    return _normalise(q0 + 0.5 * tau * qmul(q0, _pure(omega)))


def _rotvec(r: np.ndarray) -> np.ndarray:
    """Rotation vector of a rotation matrix (log map), for small-to-moderate angles."""
    q = matrix_quaternion(r)
    s = np.linalg.norm(q[..., 1:], axis=-1, keepdims=True)
    ang = 2.0 * np.arctan2(s, q[..., :1])
    return np.where(s > 0, q[..., 1:] * ang / np.where(s > 0, s, 1.0), 0.0)


# ----------------------------------------------------------------------------------------------
# the camera and the parametrisations
# ----------------------------------------------------------------------------------------------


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
        return Pose(p[..., 0:3], p[..., 3:6], _normalise(p[..., 6:10]), p[..., 10:13])

    def scales(self, metres_per_px: float, ifov: float, half_span: float) -> np.ndarray:
        return np.concatenate([np.repeat([metres_per_px, metres_per_px / half_span], 3),
                               np.full(4, ifov / 2.0), np.full(3, ifov / half_span)])


# ----------------------------------------------------------------------------------------------
# collinearity: camera-frame directions, the line solve, the design matrix
# ----------------------------------------------------------------------------------------------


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


# ----------------------------------------------------------------------------------------------
# initial values (the paper's step 2)
# ----------------------------------------------------------------------------------------------


def _wahba(body: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Rotation ``R`` (ref ← body) minimising ``Σ |ref_i − R body_i|²`` (Kabsch/SVD)."""
    b = ref.T @ body
    u, _, vt = np.linalg.svd(b)
    d = np.sign(np.linalg.det(u @ vt))
    return u @ np.diag([1.0, 1.0, d]) @ vt


def _camera_rays(cam: Camera, sample: np.ndarray) -> np.ndarray:
    x = (np.asarray(sample, np.float64) - cam.center_sample) * cam.pixel_size
    u = np.stack([x, np.zeros_like(x), np.full_like(x, -cam.focal_length)], axis=-1)
    return u / np.linalg.norm(u, axis=-1, keepdims=True)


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
    u_c = cam.mounting @ _camera_rays(cam, np.array(cam.center_sample))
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
    rays = _camera_rays(cam, gcps.sample) @ cam.mounting.T  # M·u, row-wise
    return InitialValues(x0, xdot, matrix_quaternion(_wahba(rays, ref)), np.zeros(3), slant,
                         "affine fit of the control points, circular orbit speed along the "
                         "footprint, Wahba attitude, zero rates (seed 001 step 2)")


def nominal_values(cam: Camera, scene: SceneModel, gcps: GcpSet) -> InitialValues:
    """Start from the nominal ephemeris/attitude: the linear model fitted over the span."""
    from ..model.sensor import SensorModel

    model = SensorModel(scene)
    tau = cam.tau(gcps.line)
    lo, hi = float(min(tau.min(), -0.5)), float(max(tau.max(), 0.5))
    tt = np.linspace(lo, hi, 41)
    x = model.position(tt + cam.t_ref)
    a = np.stack([np.ones_like(tt), tt], axis=1)
    (x0, xdot), *_ = np.linalg.lstsq(a, x, rcond=None)
    r0 = model.body_rotation(np.array(cam.t_ref))
    rel = np.einsum("ji,njk->nik", r0, model.body_rotation(tt + cam.t_ref))  # R0ᵀ R(τ)
    rv = _rotvec(rel)
    omega = np.linalg.lstsq(tt[:, None], rv, rcond=None)[0][0]
    slant = float(np.linalg.norm(gcps.xyz.mean(axis=0) - x0))
    return InitialValues(x0, xdot, matrix_quaternion(r0), omega, slant,
                         "nominal ephemeris and attitude, linear fit over the control points")


# ----------------------------------------------------------------------------------------------
# result
# ----------------------------------------------------------------------------------------------


@dataclass
class QdeResult:
    """A fitted exterior orientation (or an honest failure: ``converged`` False).

    ``parameters`` is the method's own vector, named by ``names``: ``X0`` (m, ITRF, at
    ``t_ref``), ``Ẋ`` (m/s), ``w`` (eq. 9, relative to ``initial.q0``; YM: the four ``q0``
    components), ``ω`` (rad/s, body frame). ``pose`` is the same as ``X0, Ẋ, q0 (unit), ω``.
    ``lambdas``: the regularisation of every iteration (px²; GR: the geometric mean of its
    ``k_i``, all of them in ``extra["ridge_k"]``; 0 for LS and YM). ``control_residuals``:
    observed − fitted (line, sample) of the control points in ``control_ids`` order, px.
    """

    method: str
    converged: bool
    iterations: int
    message: str
    pose: Pose
    parameters: np.ndarray  # the method's own vector (12 or 13 unknowns)
    names: tuple[str, ...]
    camera: Camera
    lambdas: list[float] = field(default_factory=list)  # regularisation per iteration
    control_ids: np.ndarray = field(default_factory=lambda: np.array([], str))
    control_residuals: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # px
    initial: InitialValues | None = None
    extra: dict = field(default_factory=dict)

    @property
    def x0(self) -> np.ndarray:
        return self.pose.x0

    @property
    def xdot(self) -> np.ndarray:
        return self.pose.xdot

    @property
    def q0(self) -> np.ndarray:
        return self.pose.q0

    @property
    def omega(self) -> np.ndarray:
        return self.pose.omega

    @property
    def t_ref(self) -> float:
        return self.camera.t_ref

    @property
    def lam(self) -> float:
        """The regularisation parameter at the solution (0 for unregularised methods)."""
        return self.lambdas[-1] if self.lambdas else 0.0

    def require(self) -> None:
        if not self.converged:
            raise QdeError(f"{self.method}: {self.message}; the fit cannot be used")

    def position(self, tau: np.ndarray) -> np.ndarray:
        tau = np.asarray(tau, np.float64)
        return self.pose.x0 + self.pose.xdot * tau[..., None]

    def quaternion(self, tau: np.ndarray) -> np.ndarray:
        return qde_quaternion(self.pose.q0, self.pose.omega, tau)

    def predict(self, xyz: np.ndarray, lines: np.ndarray | None = None
                ) -> tuple[np.ndarray, np.ndarray]:
        """Image ``(line, sample)`` of ECEF points ``(..., 3)`` under the fitted model.

        ``lines`` (optional): a first guess of the points' lines (any guess converges; the
        observed lines make it quicker).
        """
        self.require()
        xyz = np.asarray(xyz, np.float64)
        shape = xyz.shape[:-1]
        tau0 = None if lines is None else self.camera.tau(np.asarray(lines, np.float64).ravel())
        line, sample, _ = project(self.camera, self.pose, xyz.reshape(-1, 3), tau0)
        return line.reshape(shape), sample.reshape(shape)

    def rmse(self) -> tuple[float, float, float]:
        """Control-point RMSE (line, sample, 2-D) in pixels."""
        return rmse(self.control_residuals)

    def summary(self) -> dict:
        rl, rs, r2 = self.rmse() if len(self.control_residuals) else (np.nan,) * 3
        return {"method": self.method, "converged": self.converged,
                "iterations": self.iterations, "message": self.message,
                "lambda": self.lam, "control_points": int(len(self.control_ids)),
                "control_rmse_px": {"line": rl, "sample": rs, "2d": r2}}


def rmse(res: np.ndarray) -> tuple[float, float, float]:
    """``(line, sample, 2-D)`` RMSE of residuals ``(n, 2)``."""
    res = np.asarray(res, np.float64).reshape(-1, 2)
    if res.size == 0:
        return (np.nan, np.nan, np.nan)
    ms = np.mean(res**2, axis=0)
    return float(np.sqrt(ms[0])), float(np.sqrt(ms[1])), float(np.sqrt(ms.sum()))


def check_residuals(result: QdeResult, scene: SceneModel, gcps: GcpSet) -> np.ndarray:
    """Image residuals ``(line, sample)`` observed − fitted (px), shape ``(n, 2)``, of ``gcps``.

    Meant for check points (``gcps.check``), which never enter the fit; ``scene`` must be the
    scene the fit was made for (its camera is compared).
    """
    result.require()
    if not result.camera.same_as(Camera.from_scene(scene)):
        raise QdeError(f"{scene.source}: not the camera/line timing this {result.method} fit was "
                       "made with")
    if len(gcps) == 0:
        return np.zeros((0, 2))
    line, sample = result.predict(gcps.xyz, gcps.line)
    return np.stack([gcps.line - line, gcps.sample - sample], axis=1)


# ----------------------------------------------------------------------------------------------
# the scene model of a fit
# ----------------------------------------------------------------------------------------------


def to_scene(result: QdeResult, nominal: SceneModel, margin_lines: float | None = None,
             attitude_step: float = 0.05, ephemeris_step: float = 1.0) -> SceneModel:
    """An ``orthorect-scene/1`` model that reproduces the fitted QDE model.

    Ephemeris (ITRF, ``hermite``, velocities ``Ẋ``) and attitude (ITRF, ``slerp``) are sampled
    from ``X(τ)`` and ``q(τ)`` over the image lines plus ``margin_lines`` (default 5 % of the
    lines, at least 200) either side. Cubic Hermite reproduces a linear ``X(τ)`` exactly; the
    QDE attitude path is a rotation about a fixed body axis, which slerp follows exactly except
    for the non-uniform angle ``2·atan(|ω|τ/2)``: below 1e-11 rad between samples 0.05 s apart.
    Camera, mounting and line timing are the nominal scene's; ``extra.qde`` records the fit.
    """
    result.require()
    cam = Camera.from_scene(nominal)
    if not result.camera.same_as(cam):
        raise QdeError(f"{nominal.source}: not the camera/line timing this fit was made with")
    margin = max(200.0, 0.05 * nominal.lines) if margin_lines is None else margin_lines
    ta, tb = cam.tau(np.array([-0.5 - margin, nominal.lines - 0.5 + margin]))
    lo, hi = min(ta, tb), max(ta, tb)

    def grid(step: float) -> np.ndarray:
        n = max(2, int(np.ceil((hi - lo) / step)) + 1)
        return np.linspace(lo, hi, n)

    te = grid(ephemeris_step)
    ta_ = grid(attitude_step)
    out = nominal.copy()
    out.ephemeris = Ephemeris("ITRF", te + cam.t_ref, result.position(te),
                              np.broadcast_to(result.xdot, (te.size, 3)).copy(),
                              Interpolation("hermite"))
    q = result.quaternion(ta_)
    q *= np.where(q[:, :1] < 0, -1.0, 1.0)
    for i in range(1, len(q)):  # sign-consistent (the parser would do the same)
        if np.dot(q[i], q[i - 1]) < 0:
            q[i] = -q[i]
    out.attitude = Attitude("ITRF", ta_ + cam.t_ref, q, Interpolation("slerp"))
    out.correction = None
    extra = copy.deepcopy(nominal.extra)
    extra["qde"] = {
        "method": result.method, "iterations": result.iterations,
        "lambda": float(result.lam), "t_ref": cam.t_ref,
        "x0": result.x0.tolist(), "xdot": result.xdot.tolist(), "q0": result.q0.tolist(),
        "omega_body": result.omega.tolist(),
        "control_points": [str(i) for i in result.control_ids],
        "control_rmse_px": list(result.rmse()),
    }
    out.extra = extra
    out.source = f"{nominal.source} (QDE fit, {result.method})"
    return out


# ----------------------------------------------------------------------------------------------
# solvers
# ----------------------------------------------------------------------------------------------


GCV_MIN_DOF = 2.0  # residual degrees of freedom GCV needs: one point's worth


def gcv_lambda(c: np.ndarray, y: np.ndarray, min_dof: float = GCV_MIN_DOF, n_grid: int = 321
               ) -> tuple[float, float]:
    """Tikhonov parameter minimising GCV (seed 001 eq. 12's λ) for ``min |Cz − y|² + λ|z|²``.

    ``GCV(λ) = m·|(I − A_λ)y|² / tr(I − A_λ)²`` with ``A_λ = C(CᵀC + λI)⁻¹Cᵀ``, evaluated
    through the SVD on a log grid over ``[1e-16, 1e2]·σ_max²`` and refined by golden section.
    Only λ with ``tr(I − A_λ) ≥ min_dof`` are admitted: with as many equations as unknowns
    (6 points) both the residual and ``tr(I − A_λ)`` vanish as ``λ → 0`` and GCV tends to
    ``m·Σ(b_i²/σ_i⁴)/(Σσ_i⁻²)²``, set by the single weakest direction alone -- not an estimate of
    prediction error (measured: it picks λ ≈ 1e-11 and 1-3 px check errors on some scenes).
    Two residual degrees of freedom are what 7 points have without regularisation, so from
    7 points on this is plain GCV. Returns ``(λ, GCV(λ))``.
    """
    m, n = c.shape
    u, sig, _ = np.linalg.svd(c, full_matrices=False)
    b = u.T @ y
    rss_perp = max(float(y @ y - b @ b), 0.0)
    s2 = sig**2

    def g(log_lam: float) -> float:
        lam = 10.0**log_lam
        f = lam / (s2 + lam)
        rss = float(np.sum((f * b) ** 2)) + rss_perp
        dof = m - float(np.sum(1.0 - f))  # tr(I - A)
        return m * rss / dof**2 if dof >= min_dof else np.inf

    top = np.log10(s2[0])
    grid = np.linspace(top - 16.0, top + 2.0, n_grid)
    vals = np.array([g(x) for x in grid])
    k = int(np.argmin(vals))
    a, bnd = grid[max(k - 1, 0)], grid[min(k + 1, n_grid - 1)]
    ratio = (np.sqrt(5.0) - 1) / 2
    x1, x2 = bnd - ratio * (bnd - a), a + ratio * (bnd - a)
    f1, f2 = g(x1), g(x2)
    for _ in range(40):
        if f1 < f2:
            bnd, x2, f2 = x2, x1, f1
            x1 = bnd - ratio * (bnd - a)
            f1 = g(x1)
        else:
            a, x1, f1 = x1, x2, f2
            x2 = a + ratio * (bnd - a)
            f2 = g(x2)
    best = min((vals[k], grid[k]), (f1, x1), (f2, x2))
    return float(10.0 ** best[1]), float(best[0])


@dataclass
class Solution:
    z: np.ndarray
    converged: bool
    iterations: int
    message: str
    lambdas: list[float]
    extra: dict = field(default_factory=dict)


def _blown(r: np.ndarray, cam: Camera) -> bool:
    return not np.all(np.isfinite(r)) or float(np.max(np.abs(r))) > 10 * max(cam.lines,
                                                                               cam.samples)


def regularised_step(c: np.ndarray, r: np.ndarray, z: np.ndarray, penalty: np.ndarray
                     ) -> np.ndarray | None:
    """Gauss-Newton step of ``|L|² + zᵀΓz``: ``δ = (CᵀC + Γ)⁻¹(CᵀL − Γz)``.

    Solved for the increment (not for ``z + δ``, whose rounding would be ``cond·|z|``) as the
    least-squares problem ``[C; Γ½] δ ≈ [L; −Γ½ z]`` (QR via ``lstsq``: the condition number
    of ``C``, not its square). ``None`` if it is not finite.
    """
    w, v = np.linalg.eigh(penalty)
    half = (v * np.sqrt(np.maximum(w, 0.0))) @ v.T
    a = np.vstack([c, half])
    b = np.concatenate([r, -half @ z])
    try:
        step = np.linalg.lstsq(a, b, rcond=None)[0]
    except np.linalg.LinAlgError:
        return None
    return step if np.all(np.isfinite(step)) else None


def line_search(prob: Problem, z: np.ndarray, r: np.ndarray, y: np.ndarray, c: np.ndarray,
                penalty: np.ndarray, z_new: np.ndarray
                ) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    """Backtracking (Armijo) on ``Φ(z) = |L(z)|² + zᵀΓz`` along the Gauss-Newton step.

    When the linear model predicts a decrease below 1e-9 of ``Φ`` the step is taken as it is:
    ``Φ`` is then flat to within its own rounding (residuals carry ~1e-10 px of noise) and the
    iteration is in its quadratic region, where the full step is right. Returns
    ``(t, z_t, L(z_t), τ(z_t))``, ``t = 0`` if no step of at least 2⁻³⁰ decreases ``Φ``.
    """
    step = z_new - z
    phi = float(r @ r + z @ penalty @ z)
    res_lin = y - c @ z_new
    predicted = phi - float(res_lin @ res_lin + z_new @ penalty @ z_new)
    t = 1.0
    for _ in range(31):
        zt = z + t * step
        rt, taut = prob.residuals(zt)
        if not _blown(rt, prob.cam):
            if predicted <= 1e-9 * max(phi, 1e-30):
                return t, zt, rt, taut
            if float(rt @ rt + zt @ penalty @ zt) <= phi - 1e-4 * t * predicted:
                return t, zt, rt, taut
        t *= 0.5
    return 0.0, z, r, np.full(len(prob.line), np.nan)


def solve_tikhonov_gcv(prob: Problem, max_iter: int = MAX_ITER, tol: float = TOL,
                       free_iterations: int = 8) -> Solution:
    """Seed 001's QDE solution: Gauss-Newton on ``|L|² + λ|z|²``, λ by GCV (module docstring)."""
    n = prob.param.n
    z = np.zeros(n)
    r, tau = prob.residuals(z)
    if _blown(r, prob.cam):
        return Solution(z, False, 0, f"{NOT_CONVERGED}: the initial values do not project the "
                        "control points", [])
    lambdas: list[float] = []
    lam = None
    frozen = False
    for it in range(1, max_iter + 1):
        c = prob.jacobian(z, tau)
        y = r + c @ z
        if not frozen:
            new, _ = gcv_lambda(c, y)
            if lam is not None and (abs(np.log(new / lam)) < 0.02 or it > free_iterations):
                frozen = True
                new = lam if it > free_iterations else new
            lam = new
        lambdas.append(lam)
        penalty = lam * np.eye(n)
        step = regularised_step(c, r, z, penalty)
        if step is None:
            return Solution(z, False, it, f"{NOT_CONVERGED}: singular normal matrix", lambdas)
        z_new = z + step
        t, zt, rt, taut = line_search(prob, z, r, y, c, penalty, z_new)
        if t == 0.0:
            return Solution(z, False, it, f"{NOT_CONVERGED}: no step decreases the objective",
                            lambdas)
        z, r, tau = zt, rt, taut
        if frozen and t == 1.0 and float(np.max(np.abs(step))) < tol:
            # what GCV would choose at the solution itself (reported, not used)
            c = prob.jacobian(z, tau)
            at_solution, _ = gcv_lambda(c, r + c @ z)
            return Solution(z, True, it, f"converged: max |δ| = {np.max(np.abs(step)):.2e} "
                            f"(scaled) after {it} iterations, λ = {lam:.4g} px²", lambdas,
                            {"lambda_gcv_at_solution": at_solution})
    return Solution(z, False, max_iter, f"{NOT_CONVERGED}: {max_iter} iterations without "
                    f"max |δ| < {tol:g}", lambdas)


# ----------------------------------------------------------------------------------------------
# public API
# ----------------------------------------------------------------------------------------------


def setup(scene: SceneModel, gcps: GcpSet, param_kind: str, use_nominal: bool,
          min_points: int, method: str, initial: str = "earth-pointing"
          ) -> tuple[Camera, Problem, InitialValues]:
    """Camera, control points, initial values and the scaled problem for a method."""
    cam = Camera.from_scene(scene)
    control = gcps.control
    control.need(min_points, f"{method} ({'13' if param_kind == 'ym' else '12'} unknowns)")
    if not np.all(np.isfinite(control.xyz)) or not np.all(np.isfinite(control.line)):
        raise GcpError(f"{gcps.source}: non-finite control point coordinates")
    init = (nominal_values(cam, scene, control) if use_nominal
            else initial_values(cam, control, initial))
    tau = cam.tau(control.line)
    half_span = max(float(np.max(np.abs(tau))), 10 * float(np.abs(cam.tau(1.0) - cam.tau(0.0))))
    metres_per_px = init.slant_range / cam.scale
    ifov = 1.0 / cam.scale
    if param_kind == "ym":
        param: Parametrisation = QuaternionParameters()
        p0 = np.concatenate([init.x0, init.xdot, init.q0, init.omega])
    else:
        param = RotationParameters(init.q0)
        p0 = np.concatenate([init.x0, init.xdot, np.zeros(3), init.omega])
    prob = Problem(cam, param, control, p0, param.scales(metres_per_px, ifov, half_span))
    return cam, prob, init


def make_result(method: str, prob: Problem, sol: Solution, init: InitialValues) -> QdeResult:
    p = prob.params(sol.z)
    pose = prob.param.pose(p)
    res = np.full((len(prob.line), 2), np.nan)
    converged = sol.converged
    message = sol.message
    if converged:
        r, _ = prob.residuals(sol.z)
        if not np.all(np.isfinite(r)):
            converged, message = False, f"{NOT_CONVERGED}: control points do not project"
        else:
            res = r.reshape(-1, 2)
    return QdeResult(method, converged, sol.iterations, message, pose, p, prob.param.names,
                     prob.cam, list(sol.lambdas), prob.ids.copy(), res, init, dict(sol.extra))


def fit_qde(scene: SceneModel, gcps: GcpSet, method: str = "qde", use_nominal: bool = False,
            *, initial: str = "earth-pointing") -> QdeResult:
    """Exterior orientation of a focal-plane pushbroom scene from its control points.

    ``method``: ``"qde"`` (seed 001: 12 unknowns, Tikhonov + GCV), ``"qde-ls"`` (plain least
    squares, same model), ``"qde-ridge"`` (generalised ridge estimation) or ``"qde-ym"`` (13
    unknowns, unit-quaternion condition). Only the points whose role is ``control`` are used.
    The start (which is also the prior the regularised methods shrink towards) is built from the
    control points and the scene's camera, mounting and line timing: ``initial`` is
    ``"earth-pointing"`` (default) or ``"paper"`` (seed 001 step 2: zero rates), see
    :func:`initial_values`; ``use_nominal=True`` starts from the nominal ephemeris/attitude
    instead. Non-convergence is a result (``converged`` False, message "不收敛 ..."), not an
    exception; too few control points raise :class:`~orthorect.refine.gcps.GcpError`
    (6 for the 12-unknown methods, 7 for ``qde-ym``).
    """
    if method not in METHODS:
        raise QdeError(f"unknown method {method!r} (expected one of {', '.join(METHODS)})")
    if method != "qde":
        from . import baselines

        return baselines.fit(scene, gcps, method, use_nominal, initial=initial)
    cam, prob, init = setup(scene, gcps, "w", use_nominal, MIN_POINTS, method, initial)
    sol = solve_tikhonov_gcv(prob)
    return make_result(method, prob, sol, init)
