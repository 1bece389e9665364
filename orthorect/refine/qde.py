"""Seed 001: exterior orientation of a focal-plane pushbroom scene from GCPs alone (QDE).

Gong et al. (2012) solve the exterior orientation of a pushbroom scene without usable attitude or
ephemeris data: 12 unknowns, Gauss-Newton on the collinearity condition, Tikhonov regularisation
with the parameter chosen by generalised cross-validation (GCV).

This module is the fit, :func:`fit_qde`: it sets up a method's problem and runs its solver
(:data:`METHODS`). The parts, whose public names are importable from here too:

* :mod:`.qde_model` -- the model: camera, pose, parametrisations, observation equations
  (eqs. 1-9, the scaling of the unknowns);
* :mod:`.qde_initial` -- the initial values, which are also the prior (step 2);
* :mod:`.qde_solvers` -- GCV for λ and the regularised Gauss-Newton iteration (eq. 12);
* :mod:`.baselines` -- the LS, GR and YM solvers the paper compares QDE with;
* :mod:`.qde_result` -- the fitted orientation, its residuals and its scene model.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..gcps import GcpError, GcpSet
from ..scene import SceneModel
from .baselines import solve_generalised_ridge, solve_least_squares, solve_quaternion_condition
from .errors import QdeError
from .qde_initial import INITIAL, InitialValues, initial_values, nominal_values
from .qde_model import (
    NOT_CONVERGED,
    Camera,
    Parametrisation,
    Pose,
    Problem,
    QuaternionParameters,
    RotationParameters,
    camera_directions,
    focal_coordinates,
    project,
    qde_quaternion,
    rotation_parameters_quaternion,
    solve_lines,
)
from .qde_result import QdeResult, check_residuals, rmse, to_scene
from .qde_solvers import MAX_ITER, TOL, Solution, failed, gcv_lambda, solve_tikhonov_gcv

__all__ = [
    "INITIAL", "MAX_ITER", "METHODS", "MIN_POINTS", "NOT_CONVERGED", "TOL", "YM_MIN_POINTS",
    "Camera", "InitialValues", "Pose", "Problem", "QdeError", "QdeResult", "Solution",
    "camera_directions", "check_residuals", "fit_qde", "focal_coordinates", "gcv_lambda",
    "initial_values", "make_result", "nominal_values", "project", "qde_quaternion", "rmse",
    "rotation_parameters_quaternion", "setup", "solve_lines", "solve_tikhonov_gcv", "to_scene",
]

MIN_POINTS = 6  # 12 unknowns, 2 equations per point
YM_MIN_POINTS = 7  # 13 unknowns


@dataclass(frozen=True)
class QdeMethod:
    """A way of fitting the QDE model: its unknowns (``"w"``: seed 001's 12, ``"ym"``: the 13
    of ref. [14]), the control points it needs and its solver."""

    parameters: str
    min_points: int
    solve: Callable[[Problem], Solution]


METHODS = {
    "qde": QdeMethod("w", MIN_POINTS, solve_tikhonov_gcv),
    "qde-ls": QdeMethod("w", MIN_POINTS, solve_least_squares),
    "qde-ridge": QdeMethod("w", MIN_POINTS, solve_generalised_ridge),
    "qde-ym": QdeMethod("ym", YM_MIN_POINTS, solve_quaternion_condition),
}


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
            converged, message = False, failed("control points do not project")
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
    exception; too few control points raise :class:`~orthorect.gcps.GcpError`
    (6 for the 12-unknown methods, 7 for ``qde-ym``).
    """
    if method not in METHODS:
        raise QdeError(f"unknown method {method!r} (expected one of {', '.join(METHODS)})")
    how = METHODS[method]
    _, prob, init = setup(scene, gcps, how.parameters, use_nominal, how.min_points, method,
                          initial)
    return make_result(method, prob, how.solve(prob), init)
