"""Seed 000's line-of-sight vector correction fitted from ground control points (eqs. 13-14).

For each control point, the direction from the projection centre at its *measured* line to its
ground point, taken into the camera frame with the nominal attitude, gives the look angles the
detector should have had (eq. 13): ``ψx_obs = atan(y / −z)``, ``ψy_obs = atan(x / z)`` (the inverse
of eq. 3). Their differences from the model's look angles at the measured sample are the
residuals ``f1, f2``; eq. 14 fits them by ``g = a + b·line + c·sample`` for both components
(``los-affine``, ≥ 3 points) or by a constant (``los-shift``, ≥ 1 point). Eq. 14 multiplies the
residuals by the range ``K``, so that the fit minimises the ground error: the least squares are
weighted by ``K²`` here.

The correction goes to the scene model's ``correction`` block (``ψ' = ψ + a + b·line + c·sample``).
A ``focal_plane`` or ``look_vectors`` camera is first converted to the equivalent per-detector
look-angle table (exactly the same lines of sight at integer detectors), since the spec applies
the correction to look angles only.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..gcps import GcpSet
from ..model.los import look_angles, look_direction
from ..model.sensor import SensorModel
from ..scene import Correction, LookAngles, SceneModel
from .errors import RefineError

METHODS = {"los-affine": 3, "los-shift": 1}


def as_look_angle_scene(scene: SceneModel) -> SceneModel:
    """The scene with its camera as a ``psi_x``/``psi_y`` table (same rays at integer detectors)."""
    out = scene.copy()
    la = scene.look_angles
    if la.kind in ("table", "polynomial"):
        return out
    s = np.arange(scene.samples, dtype=np.float64)
    u = look_direction(la, None, np.zeros_like(s), s)
    # u = (-tan psi_y, tan psi_x, -1) * k  ->  tan psi_y = x / z, tan psi_x = y / -z
    out.look_angles = LookAngles("table", psi_x=np.arctan(u[:, 1] / -u[:, 2]),
                                 psi_y=np.arctan(u[:, 0] / u[:, 2]))
    out.extra = dict(out.extra, look_angles_converted_from=la.kind)
    return out


def observed_angles(model: SensorModel, g: GcpSet) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(ψx_obs, ψy_obs, range K) of the GCPs at their measured image coordinates (eq. 13)."""
    d = model.camera_frame(g.line, g.xyz)
    rng = np.linalg.norm(d, axis=-1)
    return np.arctan(d[:, 1] / -d[:, 2]), np.arctan(d[:, 0] / d[:, 2]), rng


def model_angles(scene: SceneModel, g: GcpSet) -> tuple[np.ndarray, np.ndarray]:
    """The model's look angles at the GCPs' samples, with the scene's current correction."""
    px, py = look_angles(scene.look_angles, g.sample)
    c = scene.correction
    if c is not None:
        px = px + c.psi_x[0] + c.psi_x[1] * g.line + c.psi_x[2] * g.sample
        py = py + c.psi_y[0] + c.psi_y[1] * g.line + c.psi_y[2] * g.sample
    return px, py


@dataclass
class LosFit:
    method: str
    psi_x: np.ndarray  # fitted increments [a, b, c] (added to the scene's correction)
    psi_y: np.ndarray
    used: np.ndarray  # ids of the control points the fit used
    rejected: list[dict] = field(default_factory=list)  # robust mode: id, residual (m)
    scene: SceneModel | None = None


def _design(g: GcpSet, method: str, l0: float, s0: float, scale: float) -> np.ndarray:
    """Columns 1, (line − l0)/scale, (sample − s0)/scale: centred and scaled for conditioning."""
    one = np.ones(len(g))
    if method == "los-shift":
        return one[:, None]
    return np.stack([one, (g.line - l0) / scale, (g.sample - s0) / scale], axis=1)


def _solve(a: np.ndarray, y: np.ndarray, w: np.ndarray) -> np.ndarray:
    sw = np.sqrt(w)
    sol, *_ = np.linalg.lstsq(a * sw[:, None], y * sw, rcond=None)
    return sol


def _to_abc(sol: np.ndarray, l0: float, s0: float, scale: float) -> np.ndarray:
    """[a, b, c] of ``a + b·line + c·sample`` from the centred, scaled solution."""
    if sol.size == 1:
        return np.array([sol[0], 0.0, 0.0])
    b, c = sol[1] / scale, sol[2] / scale
    return np.array([sol[0] - b * l0 - c * s0, b, c])


def fit_los(scene: SceneModel, gcps: GcpSet, method: str = "los-affine",
            robust: bool = False, threshold_m: float | None = None,
            seed: int = 0) -> LosFit:
    """Fit seed 000's LOS correction on the control points of ``gcps``; check points are ignored.

    ``robust``: least median of squares over random minimal sets (3 points, or 1 for the
    shift), inliers within ``threshold_m`` metres on the ground (default 2.5 robust sigmas of
    the best minimal model, at least 0.5 m), then least squares on the inliers; the rejected
    points are named with their residuals.
    """
    if method not in METHODS:
        raise RefineError(f"unknown method {method!r} (expected one of {', '.join(METHODS)})")
    ctrl = gcps.control
    gcps.need(METHODS[method], method)
    base = as_look_angle_scene(scene)
    model = SensorModel(base)
    ox, oy, rng = observed_angles(model, ctrl)
    mx, my = model_angles(base, ctrl)
    fx, fy = ox - mx, oy - my  # eq. 13 residuals f1, f2 (radians)
    w = rng**2  # eq. 14: K·f is the ground error; weight K²
    l0, s0 = base.lines / 2.0, base.samples / 2.0
    scale = float(max(base.lines, base.samples))
    a = _design(ctrl, method, l0, s0, scale)
    keep = np.ones(len(ctrl), dtype=bool)
    rejected: list[dict] = []
    if robust and len(ctrl) > METHODS[method]:
        keep = _ransac(a, fx, fy, w, rng, METHODS[method], threshold_m, seed)
        sol_x, sol_y = _solve(a[keep], fx[keep], w[keep]), _solve(a[keep], fy[keep], w[keep])
        res = rng * np.hypot(a @ sol_x - fx, a @ sol_y - fy)
        rejected = [{"id": str(ctrl.ids[i]), "residual_m": float(res[i])}
                    for i in np.flatnonzero(~keep)]
    if keep.sum() < METHODS[method]:
        raise RefineError(f"{gcps.source}: {method} needs {METHODS[method]} control points, "
                          f"{int(keep.sum())} are left after rejecting outliers")
    sol_x = _solve(a[keep], fx[keep], w[keep])
    sol_y = _solve(a[keep], fy[keep], w[keep])
    dx, dy = _to_abc(sol_x, l0, s0, scale), _to_abc(sol_y, l0, s0, scale)
    out = base.copy()
    old = base.correction or Correction()
    out.correction = Correction(old.psi_x + dx, old.psi_y + dy)
    out.extra = dict(out.extra, refined={"method": method, "control_points": [
        str(i) for i in ctrl.ids[keep]], "rejected": rejected})
    return LosFit(method, dx, dy, ctrl.ids[keep], rejected, out)


def _ransac(a: np.ndarray, fx: np.ndarray, fy: np.ndarray, w: np.ndarray, rng: np.ndarray,
            k: int, threshold_m: float | None, seed: int, trials: int = 500) -> np.ndarray:
    """Inliers by least median of squares over random minimal sets (Rousseeuw's LMedS).

    The minimal-set model with the smallest median ground residual wins; points within
    ``threshold_m`` of it (default 2.5 robust sigmas, ``1.4826·(1 + 5/(n − k))·median``, at
    least 0.5 m) are inliers.
    """
    gen = np.random.default_rng(seed)
    n = a.shape[0]
    best_res, best_med = None, np.inf
    for _ in range(trials):
        pick = gen.choice(n, size=k, replace=False)
        if np.linalg.matrix_rank(a[pick]) < a.shape[1]:
            continue
        sx, sy = _solve(a[pick], fx[pick], w[pick]), _solve(a[pick], fy[pick], w[pick])
        res = rng * np.hypot(a @ sx - fx, a @ sy - fy)
        med = float(np.median(res))
        if med < best_med:
            best_res, best_med = res, med
    if best_res is None:
        return np.ones(n, dtype=bool)
    sigma = 1.4826 * (1 + 5 / max(n - k, 1)) * best_med
    thr = threshold_m if threshold_m is not None else max(0.5, 2.5 * sigma)
    return best_res <= thr
