"""RPC fitted to a rigorous model (terrain-independent, Tao & Hu 2001).

A grid of image points × ``n_heights`` (≥ 10) heights over the terrain's range is located with the
rigorous model; the 78 RPC00B unknowns are solved by the iterative denominator method: each
iteration solves the linearised ``l·(1 + Σ b_j t_j) = Σ a_j t_j`` by least squares weighted with
the previous denominator (so that the residual minimised is the image residual), regularised by
a small Tikhonov term against the ill-conditioning of the cubic terms. Residuals are reported on
the fitting grid and on an independent check grid (offset by half a cell, heights in between).
"""

from __future__ import annotations

import numpy as np

from ..earth import ecef_to_geodetic
from ..model.locate import ground_at_height
from ..model.sensor import SensorModel
from .model import Rpc, RpcError, rpc_terms


def _grid(model: SensorModel, n_xy: int, heights: np.ndarray, offset: float = 0.0):
    lines = np.linspace(0, model.lines - 1, n_xy)
    samples = np.linspace(0, model.samples - 1, n_xy)
    if offset:
        lines = (lines[:-1] + lines[1:]) / 2
        samples = (samples[:-1] + samples[1:]) / 2
    ll, ss, hh = np.meshgrid(lines, samples, heights, indexing="ij")
    p = ground_at_height(model, ll.ravel(), ss.ravel(), hh.ravel(), extrapolate=True)
    lon, lat, h = ecef_to_geodetic(p)
    return ll.ravel(), ss.ravel(), lon, lat, hh.ravel()


def _solve(t: np.ndarray, y: np.ndarray, reg: float, iterations: int
           ) -> tuple[np.ndarray, np.ndarray]:
    """Numerator and denominator (b0 = 1) of ``y ≈ (t·a)/(t·b)`` by the iterative method.

    Starts from the cubic polynomial (denominator 1), then re-solves the linearised rational
    problem weighted by the previous denominator; the iterate with the smallest largest
    residual is kept (the unconstrained denominator can grow a pole at the grid's edge).
    """
    def lsq(design: np.ndarray, rhs: np.ndarray) -> np.ndarray:
        scale = np.linalg.norm(design, axis=0)
        scale[scale == 0] = 1.0
        d = design / scale
        lhs = d.T @ d + reg * np.eye(d.shape[1])
        return np.linalg.solve(lhs, d.T @ rhs) / scale

    a_num = lsq(t, y)
    b_den = np.zeros(20)
    b_den[0] = 1.0
    best = (np.max(np.abs(t @ a_num - y)), a_num, b_den)
    for _ in range(iterations):
        w = t @ b_den
        if np.min(np.abs(w)) < 1e-3:
            break
        sol = lsq(np.hstack([t, -y[:, None] * t[:, 1:]]) / w[:, None], y / w)
        a_num, b_den = sol[:20], np.concatenate([[1.0], sol[20:]])
        den = t @ b_den
        if np.min(np.abs(den)) < 1e-3:
            break
        err = np.max(np.abs((t @ a_num) / den - y))
        if err < best[0]:
            best = (err, a_num, b_den)
    return best[1], best[2]


def fit_rpc(model: SensorModel, h_min: float, h_max: float, n_xy: int = 21,
            n_heights: int = 11, reg: float = 1e-12, iterations: int = 6
            ) -> tuple[Rpc, dict]:
    """An RPC00B of ``model`` over heights ``h_min .. h_max`` and its residual report (px)."""
    if n_heights < 10:
        raise RpcError("a terrain-independent RPC fit needs at least 10 heights")
    if not (np.isfinite(h_min) and np.isfinite(h_max) and h_max > h_min):
        raise RpcError(f"--heights {h_min:g} {h_max:g}: an empty height range (MIN < MAX)")
    heights = np.linspace(h_min, h_max, n_heights)
    line, samp, lon, lat, h = _grid(model, n_xy, heights)
    miss = int(np.sum(~(np.isfinite(lon) & np.isfinite(lat))))
    if miss:
        raise RpcError(f"{model.name}: {miss} of {lon.size} lines of sight of the fit grid do "
                       "not reach the ground (they miss the Earth): no RPC can represent this "
                       "model")
    off = {"line": (model.lines - 1) / 2.0, "samp": (model.samples - 1) / 2.0,
           "lat": float(np.mean(lat)), "lon": float(np.mean(lon)), "h": (h_min + h_max) / 2.0}
    sc = {"line": max(model.lines / 2.0, 1.0), "samp": max(model.samples / 2.0, 1.0),
          "lat": float(np.max(np.abs(lat - off["lat"]))) or 1e-3,
          "lon": float(np.max(np.abs(lon - off["lon"]))) or 1e-3,
          "h": max((h_max - h_min) / 2.0, 1.0)}
    t = rpc_terms((lon - off["lon"]) / sc["lon"], (lat - off["lat"]) / sc["lat"],
                  (h - off["h"]) / sc["h"])
    ln, ld = _solve(t, (line - off["line"]) / sc["line"], reg, iterations)
    sn, sd = _solve(t, (samp - off["samp"]) / sc["samp"], reg, iterations)
    rpc = Rpc(ln, ld, sn, sd, off["line"], off["samp"], off["lat"], off["lon"], off["h"],
              sc["line"], sc["samp"], sc["lat"], sc["lon"], sc["h"],
              source=f"fit of {model.scene.source}", size=(model.lines, model.samples))
    report = {"heights": [h_min, h_max, n_heights], "grid": n_xy,
              "fit": _residuals(rpc, line, samp, lon, lat, h)}
    check_h = (heights[:-1] + heights[1:]) / 2
    report["check"] = _residuals(rpc, *_grid(model, n_xy, check_h, offset=0.5))
    return rpc, report


def _residuals(rpc: Rpc, line, samp, lon, lat, h) -> dict:
    pl, ps = rpc.project(lon, lat, h)
    e = np.hypot(pl - line, ps - samp)
    return {"points": int(e.size), "max_px": float(e.max()),
            "rms_px": float(np.sqrt(np.mean(e * e)))}


def check_fit(report: dict, max_error_px: float) -> None:
    """Refuse a fit whose independent check grid misses the model by more than
    ``max_error_px`` (or by NaN): an RPC that far off is no model of the scene."""
    err = report["check"]["max_px"]
    if not err <= max_error_px:
        raise RpcError(f"the RPC misses the rigorous model by {err:.3g} px at its check grid, "
                       f"more than --max-error {max_error_px:g} px; nothing was written (fit a "
                       "smaller height range, or raise --max-error)")
