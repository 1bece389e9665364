"""Point location with the rigorous model: image → ground at a height or on a DEM, ground → image.

* :func:`ground_at_height` -- seed 000 eq. 11 (ray ∩ ellipsoid inflated by ``h``) as the first
  guess, then Newton along the ray on the geodetic height until it is within 0.1 mm of ``h``.
* :func:`intersect_dem` -- march along the ray from above the DEM's maximum to below its minimum
  in safe steps (never past a crossing), take the first sign
  change of ``h_ray − h_dem`` (the visible surface), refine by bisection to 0.1 mm along the ray.
* :func:`image_from_ground` -- Newton on the two angle residuals (camera-frame direction of the
  ground point vs. the detector's look direction), 2×2 finite-difference Jacobian, started from an
  affine fit of the scene; converges to 1e-8 px in 3-5 iterations whichever axis is along-track.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

import numpy as np

from ..earth import WGS84_A, WGS84_B, ecef_to_geodetic, up_vector

if TYPE_CHECKING:  # pragma: no cover
    from ..dem import Dem


class LineSensor(Protocol):
    """What these algorithms need of a line sensor (Orekit Rugged's split of sensor and
    intersection algorithm): the rigorous :class:`~orthorect.model.sensor.SensorModel` and its
    table twin :class:`~orthorect.model.tables.TableModel` both offer it."""

    lines: int
    samples: int
    covered_lines: tuple[float, float]

    def los(self, line: np.ndarray, sample: np.ndarray, extrapolate: bool = False
            ) -> tuple[np.ndarray, np.ndarray]: ...

    def camera_frame(self, line: np.ndarray, xyz: np.ndarray) -> np.ndarray: ...

    def camera_direction(self, line: np.ndarray, sample: np.ndarray) -> np.ndarray: ...


def ellipsoid_scale(position: np.ndarray, direction: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Scale ``m`` where the ray ``S + m·v`` meets the ellipsoid ``a+h, b+h``: seed 000 eq. 11.

    ``[(vx²+vy²)/A² + vz²/B²]·m² + 2[(Sx·vx+Sy·vy)/A² + Sz·vz/B²]·m
    + [(Sx²+Sy²)/A² + Sz²/B²] = 1`` with ``A = a + h``, ``B = b + h``; the nearer root. NaN where
    the ray misses.
    """
    h = np.asarray(h, dtype=np.float64)
    a2, b2 = (WGS84_A + h) ** 2, (WGS84_B + h) ** 2
    s, v = position, direction
    qa = (v[..., 0] ** 2 + v[..., 1] ** 2) / a2 + v[..., 2] ** 2 / b2
    qb = (s[..., 0] * v[..., 0] + s[..., 1] * v[..., 1]) / a2 + s[..., 2] * v[..., 2] / b2
    qc = (s[..., 0] ** 2 + s[..., 1] ** 2) / a2 + s[..., 2] ** 2 / b2 - 1.0
    disc = qb * qb - qa * qc
    with np.errstate(invalid="ignore"):
        m = (-qb - np.sqrt(disc)) / qa
    return np.where(disc >= 0, m, np.nan)


def ray_at_height(position: np.ndarray, direction: np.ndarray, h: np.ndarray,
                  tol: float = 1e-4, max_iter: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """Point of the ray at geodetic height ``h`` (to ``tol`` m) and its scale ``m``.

    Eq. 11 gives the first guess (its error is up to metres away from the equator and the
    poles); Newton on ``h(S + m·v) − h`` with ``dh/dm = v·n`` (``n`` the ellipsoid normal) makes
    it exact.
    """
    h = np.broadcast_to(np.asarray(h, dtype=np.float64), position.shape[:-1])
    m = ellipsoid_scale(position, direction, h)
    for _ in range(max_iter):
        p = position + m[..., None] * direction
        lon, lat, hp = ecef_to_geodetic(p)
        err = h - hp
        if np.all(~(np.abs(err) > tol)):
            break
        rate = np.sum(direction * up_vector(lon, lat), axis=-1)
        m = m + err / rate
    p = position + m[..., None] * direction
    return p, m


def ground_at_height(model: LineSensor, line: np.ndarray, sample: np.ndarray, h: np.ndarray,
                     extrapolate: bool = False) -> np.ndarray:
    """ECEF ground point (m) of image points at geodetic height ``h`` (m above WGS84)."""
    s, v = model.los(line, sample, extrapolate=extrapolate)
    p, _ = ray_at_height(s, v, h)
    return p


def intersect_dem(model: LineSensor, line: np.ndarray, sample: np.ndarray, dem: Dem,
                  extrapolate: bool = False, chunk: int = 65536) -> np.ndarray:
    """ECEF point (m) where the lines of sight first meet the DEM surface; NaN where they miss.

    Robust on steep slopes seen obliquely: no fixed-point iteration, a march then bisection.
    """
    line, sample = np.broadcast_arrays(np.asarray(line, np.float64),
                                       np.asarray(sample, np.float64))
    shape = line.shape
    line, sample = line.ravel(), sample.ravel()
    out = np.full((line.size, 3), np.nan)
    for i in range(0, line.size, chunk):
        sl = slice(i, i + chunk)
        s, v = model.los(line[sl], sample[sl], extrapolate=extrapolate)
        out[sl] = intersect_rays(s, v, dem)
    return out.reshape(shape + (3,))


def intersect_rays(position: np.ndarray, direction: np.ndarray, dem: Dem,
                   tol: float = 1e-4, min_step: float = 0.01, max_iter: int = 20000
                   ) -> np.ndarray:
    """First crossing of rays ``S + m·v`` with the DEM surface (see :func:`intersect_dem`).

    The march is *safe*: from a point whose height above the DEM is ``d``, the ray cannot meet
    the surface before ``d / L`` further along, where ``L = cos θ + G sin θ`` bounds how fast the
    height excess can shrink (``θ`` the ray's angle from the vertical, ``G`` the steepest slope
    of the bilinear DEM surface). Steps are ``max(d / L, min_step)``, so no crossing is stepped
    over unless the ray dips under the surface for less than ``min_step`` (1 cm) -- a fixed step
    of one cell misses ridges grazed at ±22°. Where the ray is outside the DEM (no height) it
    steps one cell. The bracketed crossing is then bisected to
    ``tol`` along the ray.
    """
    n = position.shape[0]
    h_top, h_bot = dem.max_height + 1.0, dem.min_height - 1.0
    _, m_top = ray_at_height(position, direction, np.full(n, h_top), tol=0.01)
    _, m_bot = ray_at_height(position, direction, np.full(n, h_bot), tol=0.01)
    cell = dem.cell_size_m

    def excess(m: np.ndarray, sel: np.ndarray | slice = slice(None)) -> np.ndarray:
        p = position[sel] + m[..., None] * direction[sel]
        lon, lat, hp = ecef_to_geodetic(p)
        return hp - dem.sample(lon, lat)

    p_top = position + m_top[:, None] * direction
    lon, lat, _ = ecef_to_geodetic(p_top)
    cos_t = np.clip(-np.sum(direction * up_vector(lon, lat), axis=-1), 0.0, 1.0)
    sin_t = np.sqrt(1.0 - cos_t * cos_t)
    rate = 1.05 * (cos_t + dem.max_slope * sin_t) + 1e-9  # 5 % for curvature and cell shape

    lo = np.full(n, np.nan)
    hi = np.full(n, np.nan)
    m = m_top.copy()
    d = excess(m)
    active = np.flatnonzero(np.isfinite(m_top) & np.isfinite(m_bot))
    for _ in range(max_iter):
        if active.size == 0:
            break
        da = d[active]
        step = np.where(np.isfinite(da), np.maximum(da / rate[active], min_step), cell)
        m_new = m[active] + step
        d_new = excess(m_new, active)
        hit = d_new <= 0
        lo[active[hit]] = m[active[hit]]
        hi[active[hit]] = m_new[hit]
        m[active], d[active] = m_new, d_new
        active = active[~hit & (m_new <= m_bot[active])]
    idx = np.flatnonzero(np.isfinite(lo))
    a, b = lo[idx], hi[idx]
    # bisection keeps the first crossing bracketed
    while idx.size and np.max(b - a) > tol:
        mid = 0.5 * (a + b)
        above = excess(mid, idx) > 0
        a = np.where(above, mid, a)
        b = np.where(above, b, mid)
    out = np.full(position.shape, np.nan)
    out[idx] = position[idx] + (0.5 * (a + b))[:, None] * direction[idx]
    return out


# ----------------------------------------------------------------------------------------------
# ground → image
# ----------------------------------------------------------------------------------------------


def _tangents(d: np.ndarray) -> np.ndarray:
    """Camera-frame direction as ``(x/−z, y/−z)`` = ``(−tan ψy, tan ψx)`` for a look direction."""
    return d[..., :2] / -d[..., 2:3]


def angle_residual(model: LineSensor, line: np.ndarray, sample: np.ndarray,
                   xyz: np.ndarray) -> np.ndarray:
    """Residual of seed 000 eq. 13 in tangent form: direction to ``xyz`` minus look direction."""
    d = model.camera_frame(line, xyz)
    u = model.camera_direction(line, sample)
    return _tangents(d) - _tangents(u)


def affine_guess(model: LineSensor) -> np.ndarray:
    """Least-squares affine map ``[x, y, z, 1] → (line, sample)`` of the scene (first guess).

    Fitted on a 9 × 9 grid of image points located at 0 m and 3000 m; cached on the model.
    """
    coef = getattr(model, "_affine_guess", None)
    if coef is not None:
        return coef
    lo, hi = model.covered_lines
    l0, l1 = max(0.0, lo), min(model.lines - 1.0, hi)
    ll, ss = np.meshgrid(np.linspace(l0, l1, 9), np.linspace(0, model.samples - 1, 9),
                         indexing="ij")
    pts, img = [], []
    for h in (0.0, 3000.0):
        p = ground_at_height(model, ll.ravel(), ss.ravel(), np.full(ll.size, h))
        pts.append(p)
        img.append(np.stack([ll.ravel(), ss.ravel()], axis=1))
    p = np.concatenate(pts)
    centre = p.mean(axis=0)
    a = np.hstack([p - centre, np.ones((p.shape[0], 1))])
    sol, *_ = np.linalg.lstsq(a, np.concatenate(img), rcond=None)
    model._affine_guess = (centre, sol)
    return model._affine_guess


def image_from_ground(model: LineSensor, xyz: np.ndarray, tol: float = 1e-8,
                      max_iter: int = 30, guess: tuple[np.ndarray, np.ndarray] | None = None,
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Image coordinates ``(line, sample)`` of ECEF ground points: the inverse location.

    Newton on the two angle residuals with a forward-difference 2×2 Jacobian. Points whose
    iteration does not converge get NaN. Points outside the image are returned as they are: the
    caller decides (``line`` may be outside ``[-0.5, lines-0.5]``).
    """
    xyz = np.asarray(xyz, dtype=np.float64)
    shape = xyz.shape[:-1]
    p = xyz.reshape(-1, 3)
    if guess is None:
        centre, sol = affine_guess(model)
        x = np.hstack([p - centre, np.ones((p.shape[0], 1))]) @ sol
        line, sample = x[:, 0].copy(), x[:, 1].copy()
    else:
        line = np.asarray(guess[0], np.float64).ravel().copy()
        sample = np.asarray(guess[1], np.float64).ravel().copy()
    done = ~np.all(np.isfinite(p), axis=1)
    line[done], sample[done] = np.nan, np.nan
    eps = 1e-3
    for _ in range(max_iter):
        act = np.flatnonzero(~done)
        if act.size == 0:
            break
        la, sa, pa = line[act], sample[act], p[act]
        f0 = angle_residual(model, la, sa, pa)
        fl = (angle_residual(model, la + eps, sa, pa) - f0) / eps
        fs = (angle_residual(model, la, sa + eps, pa) - f0) / eps
        det = fl[:, 0] * fs[:, 1] - fs[:, 0] * fl[:, 1]
        with np.errstate(divide="ignore", invalid="ignore"):
            dl = -(fs[:, 1] * f0[:, 0] - fs[:, 0] * f0[:, 1]) / det
            ds = -(fl[:, 0] * f0[:, 1] - fl[:, 1] * f0[:, 0]) / det
        # keep a wild first step from leaving the covered time range by far
        lim = max(model.lines, model.samples)
        dl = np.clip(dl, -lim, lim)
        ds = np.clip(ds, -lim, lim)
        line[act] = la + dl
        sample[act] = sa + ds
        conv = (np.abs(dl) < tol) & (np.abs(ds) < tol)
        bad = ~np.isfinite(dl) | ~np.isfinite(ds)
        line[act[bad]] = np.nan
        sample[act[bad]] = np.nan
        done[act[conv | bad]] = True
    line[~done], sample[~done] = np.nan, np.nan
    return line.reshape(shape), sample.reshape(shape)
