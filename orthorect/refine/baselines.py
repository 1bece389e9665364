"""The baselines seed 001 compares QDE with, on the same camera, data and convergence test.

* ``qde-ls`` -- plain least squares: the 12-unknown model of :mod:`.qde`, Gauss-Newton with the
  normal equations ``δ = (CᵀC)⁻¹CᵀL`` (λ = 0), full steps, no line search: what the paper calls
  LS. It fails honestly (singular normal matrix, divergence, no convergence in 100 iterations).
  Measured: with 6 points (no redundancy) it diverges in about half the scenes; with 7 it
  converges slowly (~30 iterations: along the weakest direction, σ² ~ 1e-8 px², the Gauss-Newton
  matrix ``CᵀC`` misses the residual-curvature term ``Σ rᵢ∇²rᵢ``, so steps overshoot).
* ``qde-ridge`` -- generalised ridge estimation (GR, Hoerl & Kennard 1970): in the canonical
  coordinates of ``CᵀC = V Λ Vᵀ`` every direction gets its own ridge parameter
  ``k_i = σ̂² / α̂_i²`` from the least-squares canonical coefficients ``α̂`` and the variance of
  unit weight ``σ̂² = |L − Cα̂|² / (2n − 12)``; like QDE it shrinks the total correction from the
  initial values (``δ = (CᵀC + Γ)⁻¹(CᵀL − Γz)``, ``Γ = V K Vᵀ``), the ``k_i`` re-chosen at each
  linearisation until they settle (or 8 iterations), then frozen. With 6 points the redundancy
  is 0, ``σ̂²`` is undefined and GR cannot be formed: reported as a failure, as in the paper's
  table. Where ``α̂_i`` is noise-inflated (the weakest directions) ``k_i`` is tiny (~1e-8), so
  GR behaves like LS there, and with 7 points it can fail to converge for the same reason.
* ``qde-ym`` -- the 13-unknown quaternion model of seed 001's ref. [14] (Yan et al. 2010): the
  four components of ``q0`` as unknowns with ``|q0|² = 1`` as a condition equation (bordered
  normal equations with a Lagrange multiplier), Gauss-Newton, no regularisation. It needs 7
  points, the count of ref. [14] (13 unknowns, 2 equations per point). Since ``|q0|`` scales
  the camera-frame direction uniformly and drops out of both image coordinates, the fourth
  component is an exact null direction of ``C`` that the condition removes: the solution is
  that of LS (measured identical to 1e-3 px), reached by the same iterations.
"""

from __future__ import annotations

import numpy as np

from ..gcps import GcpSet
from ..scene import SceneModel
from .qde import (
    MAX_ITER,
    MIN_POINTS,
    NOT_CONVERGED,
    TOL,
    Problem,
    QdeError,
    QdeResult,
    Solution,
    _blown,
    line_search,
    make_result,
    regularised_step,
    setup,
)

YM_MIN_POINTS = 7


def solve_least_squares(prob: Problem, max_iter: int = MAX_ITER, tol: float = TOL) -> Solution:
    """Plain Gauss-Newton, ``δ = (CᵀC)⁻¹CᵀL``, full steps."""
    n = prob.param.n
    z = np.zeros(n)
    r, tau = prob.residuals(z)
    lambdas: list[float] = []
    for it in range(1, max_iter + 1):
        if _blown(r, prob.cam):
            return Solution(z, False, it - 1, f"{NOT_CONVERGED}: the iteration diverged "
                            "(control points no longer project)", lambdas)
        c = prob.jacobian(z, tau)
        if not np.all(np.isfinite(c)):
            return Solution(z, False, it, f"{NOT_CONVERGED}: non-finite design matrix", lambdas)
        try:
            step = np.linalg.solve(c.T @ c, c.T @ r)
        except np.linalg.LinAlgError:
            return Solution(z, False, it, f"{NOT_CONVERGED}: singular normal matrix", lambdas)
        lambdas.append(0.0)
        if not np.all(np.isfinite(step)):
            return Solution(z, False, it, f"{NOT_CONVERGED}: non-finite increment", lambdas)
        z = z + step
        r, tau = prob.residuals(z)
        if float(np.max(np.abs(step))) < tol and not _blown(r, prob.cam):
            return Solution(z, True, it, f"converged: max |δ| = {np.max(np.abs(step)):.2e} "
                            f"(scaled) after {it} iterations", lambdas)
    return Solution(z, False, max_iter, f"{NOT_CONVERGED}: {max_iter} iterations without "
                    f"max |δ| < {tol:g}", lambdas)


def ridge_parameters(c: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Hoerl-Kennard generalised ridge: ``(V, k, σ̂²)`` for ``min |Cz − y|² + zᵀ V K Vᵀ z``."""
    m, n = c.shape
    u, sig, vt = np.linalg.svd(c, full_matrices=False)
    b = u.T @ y
    alpha = b / sig  # LS canonical coefficients
    rss = max(float(y @ y - b @ b), 0.0)
    s2 = rss / (m - n)
    with np.errstate(divide="ignore"):
        k = s2 / alpha**2
    k = np.minimum(k, 1e30)
    return vt.T, k, s2


def solve_generalised_ridge(prob: Problem, max_iter: int = MAX_ITER, tol: float = TOL,
                            free_iterations: int = 8) -> Solution:
    """GR on the total correction from the initial values (see the module docstring)."""
    n = prob.param.n
    z = np.zeros(n)
    if prob.m <= n:
        return Solution(z, False, 0, f"{NOT_CONVERGED}: generalised ridge needs redundancy "
                        f"(2n - 12 > 0) to estimate σ̂²; {prob.m // 2} points give "
                        f"{prob.m - n}", [])
    r, tau = prob.residuals(z)
    if _blown(r, prob.cam):
        return Solution(z, False, 0, f"{NOT_CONVERGED}: the initial values do not project the "
                        "control points", [])
    lambdas: list[float] = []
    ks: list[list[float]] = []
    gamma = None
    k_prev = None
    frozen = False
    for it in range(1, max_iter + 1):
        c = prob.jacobian(z, tau)
        y = r + c @ z
        if not frozen:
            v, k, _ = ridge_parameters(c, y)
            if k_prev is not None and (
                    np.all(np.abs(np.log(k / k_prev)) < 0.02) or it > free_iterations):
                frozen = True
            if not (frozen and it > free_iterations):
                gamma = (v * k) @ v.T
                k_prev = k
        ks.append(k_prev.tolist())
        lambdas.append(float(np.exp(np.mean(np.log(k_prev)))))
        step = regularised_step(c, r, z, gamma)
        if step is None:
            return Solution(z, False, it, f"{NOT_CONVERGED}: singular normal matrix", lambdas,
                            {"ridge_k": ks})
        z_new = z + step
        t, zt, rt, taut = line_search(prob, z, r, y, c, gamma, z_new)
        if t == 0.0:
            return Solution(z, False, it, f"{NOT_CONVERGED}: no step decreases the objective",
                            lambdas, {"ridge_k": ks})
        z, r, tau = zt, rt, taut
        if frozen and t == 1.0 and float(np.max(np.abs(step))) < tol:
            return Solution(z, True, it, f"converged: max |δ| = {np.max(np.abs(step)):.2e} "
                            f"(scaled) after {it} iterations", lambdas, {"ridge_k": ks})
    return Solution(z, False, max_iter, f"{NOT_CONVERGED}: {max_iter} iterations without "
                    f"max |δ| < {tol:g}", lambdas, {"ridge_k": ks})


def solve_quaternion_condition(prob: Problem, max_iter: int = MAX_ITER, tol: float = TOL
                               ) -> Solution:
    """YM: Gauss-Newton with the condition ``|q0|² = 1`` (bordered normal equations)."""
    n = prob.param.n
    z = np.zeros(n)
    r, tau = prob.residuals(z)
    lambdas: list[float] = []
    sq = prob.scales[6:10]
    for it in range(1, max_iter + 1):
        if _blown(r, prob.cam):
            return Solution(z, False, it - 1, f"{NOT_CONVERGED}: the iteration diverged "
                            "(control points no longer project)", lambdas)
        c = prob.jacobian(z, tau)
        q = prob.params(z)[6:10]
        grad = np.zeros(n)
        grad[6:10] = 2.0 * q * sq
        cond = 1.0 - float(q @ q)
        kkt = np.zeros((n + 1, n + 1))
        kkt[:n, :n] = c.T @ c
        kkt[:n, n] = grad
        kkt[n, :n] = grad
        rhs = np.concatenate([c.T @ r, [cond]])
        try:
            sol = np.linalg.solve(kkt, rhs)
        except np.linalg.LinAlgError:
            return Solution(z, False, it, f"{NOT_CONVERGED}: singular bordered normal matrix",
                            lambdas)
        lambdas.append(0.0)
        step = sol[:n]
        if not np.all(np.isfinite(step)):
            return Solution(z, False, it, f"{NOT_CONVERGED}: non-finite increment", lambdas)
        z = z + step
        r, tau = prob.residuals(z)
        if float(np.max(np.abs(step))) < tol and not _blown(r, prob.cam):
            q = prob.params(z)[6:10]
            return Solution(z, True, it, f"converged: max |δ| = {np.max(np.abs(step)):.2e} "
                            f"(scaled) after {it} iterations, |q0| - 1 = "
                            f"{np.linalg.norm(q) - 1:.1e}", lambdas)
    return Solution(z, False, max_iter, f"{NOT_CONVERGED}: {max_iter} iterations without "
                    f"max |δ| < {tol:g}", lambdas)


def fit(scene: SceneModel, gcps: GcpSet, method: str, use_nominal: bool = False, *,
        initial: str = "earth-pointing") -> QdeResult:
    """Dispatch of :func:`~orthorect.refine.qde.fit_qde` for the baselines."""
    if method == "qde-ls":
        _, prob, init = setup(scene, gcps, "w", use_nominal, MIN_POINTS, method, initial)
        sol = solve_least_squares(prob)
    elif method == "qde-ridge":
        _, prob, init = setup(scene, gcps, "w", use_nominal, MIN_POINTS, method, initial)
        sol = solve_generalised_ridge(prob)
    elif method == "qde-ym":
        _, prob, init = setup(scene, gcps, "ym", use_nominal, YM_MIN_POINTS, method, initial)
        sol = solve_quaternion_condition(prob)
    else:
        raise QdeError(f"unknown baseline {method!r}")
    return make_result(method, prob, sol, init)
