"""A QDE fit's result: the fitted exterior orientation, its residuals and its scene model.

Convergence is reported honestly: non-finite values, a singular system, a residual that blows
up or 100 iterations without meeting the tolerance give ``converged=False`` and a message starting
with "不收敛 (did not converge)"; such a result refuses to predict or to become a scene.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field

import numpy as np

from ..gcps import GcpSet
from ..scene import Attitude, Ephemeris, Interpolation, SceneModel
from .errors import QdeError
from .qde_initial import InitialValues
from .qde_model import Camera, Pose, project, qde_quaternion


def _pose_field(name: str) -> property:
    """``result.<name>`` is ``result.pose.<name>``."""
    return property(lambda self: getattr(self.pose, name), doc=f"``pose.{name}``")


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

    x0 = _pose_field("x0")
    xdot = _pose_field("xdot")
    q0 = _pose_field("q0")
    omega = _pose_field("omega")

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
