"""The baselines seed 001 compares QDE with, on the same camera, data and convergence test.

* ``qde-ls`` -- plain least squares: the 12-unknown model of :mod:`.qde_model`, Gauss-Newton
  with the normal equations ``δ = (CᵀC)⁻¹CᵀL`` (λ = 0), full steps, no line search: what the
  paper calls LS. It fails honestly (singular normal matrix, divergence, no convergence in 100
  iterations). Measured: with 6 points (no redundancy) it diverges in about half the scenes;
  with 7 it converges slowly (~30 iterations: along the weakest direction, σ² ~ 1e-8 px², the
  Gauss-Newton matrix ``CᵀC`` misses the residual-curvature term ``Σ rᵢ∇²rᵢ``, so steps
  overshoot).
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

LS and YM share one full-step iteration (:func:`full_step_gauss_newton`); GR shares QDE's
regularised one (:func:`~orthorect.refine.qde_solvers.regularised_gauss_newton`).
"""

from __future__ import annotations

import numpy as np

from .qde_model import Problem
from .qde_solvers import (
    MAX_ITER,
    TOL,
    Solution,
    blown_up,
    converged_message,
    failed,
    regularised_gauss_newton,
    too_many_iterations,
)


def full_step_gauss_newton(prob: Problem, solve_step, max_iter: int = MAX_ITER,
                           tol: float = TOL, tail=lambda prob, z: "") -> Solution:
    """Unregularised Gauss-Newton from ``z = 0``, full steps, no line search.

    ``solve_step(prob, z, C, L) -> (δ, "")``, or ``(None, why)`` when the system cannot be
    solved; ``tail(prob, z)``: what the message of a converged fit adds.
    """
    z = np.zeros(prob.param.n)
    r, tau = prob.residuals(z)
    lambdas: list[float] = []
    for it in range(1, max_iter + 1):
        if blown_up(r, prob.cam):
            return Solution(z, False, it - 1, failed("the iteration diverged (control points "
                                                     "no longer project)"), lambdas)
        c = prob.jacobian(z, tau)
        step, why = solve_step(prob, z, c, r)
        if step is None:
            return Solution(z, False, it, failed(why), lambdas)
        lambdas.append(0.0)
        if not np.all(np.isfinite(step)):
            return Solution(z, False, it, failed("non-finite increment"), lambdas)
        z = z + step
        r, tau = prob.residuals(z)
        if float(np.max(np.abs(step))) < tol and not blown_up(r, prob.cam):
            return Solution(z, True, it, converged_message(step, it, tail(prob, z)), lambdas)
    return Solution(z, False, max_iter, too_many_iterations(max_iter, tol), lambdas)


def _normal_step(prob: Problem, z: np.ndarray, c: np.ndarray, r: np.ndarray):
    """LS: ``δ = (CᵀC)⁻¹CᵀL``."""
    if not np.all(np.isfinite(c)):
        return None, "non-finite design matrix"
    try:
        return np.linalg.solve(c.T @ c, c.T @ r), ""
    except np.linalg.LinAlgError:
        return None, "singular normal matrix"


def solve_least_squares(prob: Problem, max_iter: int = MAX_ITER, tol: float = TOL) -> Solution:
    """Plain Gauss-Newton, ``δ = (CᵀC)⁻¹CᵀL``, full steps."""
    return full_step_gauss_newton(prob, _normal_step, max_iter, tol)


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


class RidgePenalty:
    """GR's rule: ``Γ = V K Vᵀ`` from :func:`ridge_parameters` at every iteration until the
    ``k_i`` settle (relative change < 2 %) or for ``free_iterations``, then frozen."""

    def __init__(self, free_iterations: int = 8):
        self.free_iterations = free_iterations
        self.gamma: np.ndarray | None = None
        self.k: np.ndarray | None = None
        self.frozen = False
        self.lambdas: list[float] = []
        self.ks: list[list[float]] = []

    def penalty(self, it: int, c: np.ndarray, y: np.ndarray) -> np.ndarray:
        if not self.frozen:
            v, k, _ = ridge_parameters(c, y)
            late = it > self.free_iterations
            if self.k is not None and (np.all(np.abs(np.log(k / self.k)) < 0.02) or late):
                self.frozen = True
            if not (self.frozen and late):
                self.gamma = (v * k) @ v.T
                self.k = k
        self.ks.append(self.k.tolist())
        self.lambdas.append(float(np.exp(np.mean(np.log(self.k)))))
        return self.gamma

    def extra(self) -> dict:
        return {"ridge_k": self.ks}

    def at_solution(self, prob: Problem, z: np.ndarray, r: np.ndarray, tau: np.ndarray
                    ) -> tuple[str, dict]:
        return "", self.extra()


def solve_generalised_ridge(prob: Problem, max_iter: int = MAX_ITER, tol: float = TOL,
                            free_iterations: int = 8) -> Solution:
    """GR on the total correction from the initial values (see the module docstring)."""
    n = prob.param.n
    if prob.m <= n:
        return Solution(np.zeros(n), False, 0, failed(
            f"generalised ridge needs at least {n // 2 + 1} control points (redundancy "
            f"2n - {n} > 0 to estimate σ̂²); {prob.m // 2} given"), [])
    return regularised_gauss_newton(prob, RidgePenalty(free_iterations), max_iter, tol)


def _bordered_step(prob: Problem, z: np.ndarray, c: np.ndarray, r: np.ndarray):
    """YM: the normal equations bordered by the linearised condition ``|q0|² = 1``."""
    n = prob.param.n
    q = prob.params(z)[6:10]
    grad = np.zeros(n)
    grad[6:10] = 2.0 * q * prob.scales[6:10]
    kkt = np.zeros((n + 1, n + 1))
    kkt[:n, :n] = c.T @ c
    kkt[:n, n] = grad
    kkt[n, :n] = grad
    rhs = np.concatenate([c.T @ r, [1.0 - float(q @ q)]])
    try:
        return np.linalg.solve(kkt, rhs)[:n], ""
    except np.linalg.LinAlgError:
        return None, "singular bordered normal matrix"


def _unit_norm_error(prob: Problem, z: np.ndarray) -> str:
    return f", |q0| - 1 = {np.linalg.norm(prob.params(z)[6:10]) - 1:.1e}"


def solve_quaternion_condition(prob: Problem, max_iter: int = MAX_ITER, tol: float = TOL
                               ) -> Solution:
    """YM: Gauss-Newton with the condition ``|q0|² = 1`` (bordered normal equations)."""
    return full_step_gauss_newton(prob, _bordered_step, max_iter, tol, _unit_norm_error)
