"""The solvers of seed 001's QDE fit: GCV for λ, the regularised Gauss-Newton iteration.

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

The iteration (:func:`regularised_gauss_newton`) is shared with the generalised ridge baseline
(:mod:`.baselines`): a *penalty rule* says how each iteration's ``Γ`` (here ``λI``) is chosen
and when it is frozen.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .qde_model import NOT_CONVERGED, Camera, Problem

TOL = 1e-6  # max |scaled increment| (≈ pixels) for convergence
MAX_ITER = 100


@dataclass
class Solution:
    """What a solver returns: the scaled correction ``z`` from the start, whether and after how
    many iterations it converged, the message, the regularisation of every iteration."""

    z: np.ndarray
    converged: bool
    iterations: int
    message: str
    lambdas: list[float]
    extra: dict = field(default_factory=dict)


def failed(reason: str) -> str:
    """The message of a fit that did not converge."""
    return f"{NOT_CONVERGED}: {reason}"


def converged_message(step: np.ndarray, it: int, more: str = "") -> str:
    return f"converged: max |δ| = {np.max(np.abs(step)):.2e} (scaled) after {it} iterations{more}"


def too_many_iterations(max_iter: int, tol: float) -> str:
    return failed(f"{max_iter} iterations without max |δ| < {tol:g}")


def blown_up(r: np.ndarray, cam: Camera) -> bool:
    """Residuals that are not finite or larger than ten image sizes: the iteration diverged."""
    return not np.all(np.isfinite(r)) or float(np.max(np.abs(r))) > 10 * max(cam.lines,
                                                                               cam.samples)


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
        if not blown_up(rt, prob.cam):
            if predicted <= 1e-9 * max(phi, 1e-30):
                return t, zt, rt, taut
            if float(rt @ rt + zt @ penalty @ zt) <= phi - 1e-4 * t * predicted:
                return t, zt, rt, taut
        t *= 0.5
    return 0.0, z, r, np.full(len(prob.line), np.nan)


class GcvPenalty:
    """Seed 001's rule: ``Γ = λI``, λ by GCV on the linearised problem at every iteration until
    it settles (relative change < 2 %) or for ``free_iterations``, then frozen."""

    def __init__(self, n: int, free_iterations: int = 8):
        self.n = n
        self.free_iterations = free_iterations
        self.lam: float | None = None
        self.frozen = False
        self.lambdas: list[float] = []

    def penalty(self, it: int, c: np.ndarray, y: np.ndarray) -> np.ndarray:
        if not self.frozen:
            new, _ = gcv_lambda(c, y)
            late = it > self.free_iterations
            if self.lam is not None and (abs(np.log(new / self.lam)) < 0.02 or late):
                self.frozen = True
                new = self.lam if late else new
            self.lam = new
        self.lambdas.append(self.lam)
        return self.lam * np.eye(self.n)

    def extra(self) -> dict:
        return {}

    def at_solution(self, prob: Problem, z: np.ndarray, r: np.ndarray, tau: np.ndarray
                    ) -> tuple[str, dict]:
        """The message's tail and the extra facts of a converged fit: what GCV would choose at
        the solution itself (reported, not used)."""
        c = prob.jacobian(z, tau)
        at_solution, _ = gcv_lambda(c, r + c @ z)
        return f", λ = {self.lam:.4g} px²", {"lambda_gcv_at_solution": at_solution}


def regularised_gauss_newton(prob: Problem, rule, max_iter: int = MAX_ITER, tol: float = TOL
                             ) -> Solution:
    """Gauss-Newton on ``|L|² + zᵀΓz`` from ``z = 0``, ``Γ`` from ``rule`` at every iteration
    (:class:`GcvPenalty` or the ridge baselines'), a line search on the same objective; it has
    converged once ``Γ`` is frozen and a full step is below ``tol``."""
    z = np.zeros(prob.param.n)
    r, tau = prob.residuals(z)
    if blown_up(r, prob.cam):
        return Solution(z, False, 0, failed("the initial values do not project the control "
                                            "points"), [])
    for it in range(1, max_iter + 1):
        c = prob.jacobian(z, tau)
        y = r + c @ z
        penalty = rule.penalty(it, c, y)
        step = regularised_step(c, r, z, penalty)
        if step is None:
            return Solution(z, False, it, failed("singular normal matrix"), rule.lambdas,
                            rule.extra())
        t, zt, rt, taut = line_search(prob, z, r, y, c, penalty, z + step)
        if t == 0.0:
            return Solution(z, False, it, failed("no step decreases the objective"),
                            rule.lambdas, rule.extra())
        z, r, tau = zt, rt, taut
        if rule.frozen and t == 1.0 and float(np.max(np.abs(step))) < tol:
            more, extra = rule.at_solution(prob, z, r, tau)
            return Solution(z, True, it, converged_message(step, it, more), rule.lambdas, extra)
    return Solution(z, False, max_iter, too_many_iterations(max_iter, tol), rule.lambdas,
                    rule.extra())


def solve_tikhonov_gcv(prob: Problem, max_iter: int = MAX_ITER, tol: float = TOL,
                       free_iterations: int = 8) -> Solution:
    """Seed 001's QDE solution: Gauss-Newton on ``|L|² + λ|z|²``, λ by GCV (module docstring)."""
    return regularised_gauss_newton(prob, GcvPenalty(prob.param.n, free_iterations), max_iter,
                                    tol)
