"""Host of kernels/inverse.cl: the rigorous model's line + detector tables on the device and the
exact inverse location of ground points; the device twin of the rigorous model.

Numpy twin: :func:`orthorect.model.locate.image_from_ground` on a
:class:`~orthorect.model.tables.TableModel`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..earth import geodetic_to_ecef
from ..model.locate import affine_guess
from ..model.tables import TableModel, Tables, detector_table, line_table
from .device import Engine, get_engine
from .launch import const_buffer, launch, read_back, work_buffer

# Newton stops when its step is below this (px). Convergence is quadratic, so the point after
# such a step is far closer: measured against a 1e-10 px solution, 4e-10 px (and 3x fewer
# iterations than a 1e-8 px step criterion from the grid's first guess).
EXACT_STEP_TOL = 1e-4


@dataclass
class DeviceTables:
    """The line + detector tables and the affine first guess, resident on the device."""

    engine: Engine
    line_pos: object
    line_rot: object
    first_line: int
    n_lines: int
    psi: object
    n_det: int
    corr: object
    guess: object
    limit: float
    lines: int = 0  # image size, for the callers' window checks
    samples: int = 0

    @classmethod
    def upload(cls, tm: TableModel, engine: Engine | None = None) -> DeviceTables:
        eng = engine or get_engine()
        lt, dt = tm.tables.lines, tm.tables.detectors
        corr = np.zeros(6)
        if dt.correction is not None:
            corr[:3], corr[3:] = dt.correction.psi_x, dt.correction.psi_y
        centre, sol = affine_guess(tm)
        guess = np.concatenate([centre, sol.ravel()])
        # rows n..2n-1: tan of each detector's corrected angle (psi + a + c k), the per-pixel
        # Newton's tangent table (inverse.cl detector_tangents_d); kernels reading psi alone
        # use rows 0..n-1
        k = np.arange(dt.psi_x.size)
        psi = np.stack([dt.psi_x, dt.psi_y], axis=1)
        tan_k = np.tan(np.stack([dt.psi_x + corr[0] + corr[2] * k,
                                 dt.psi_y + corr[3] + corr[5] * k], axis=1))
        return cls(eng, const_buffer(eng, lt.positions),
                   const_buffer(eng, lt.rotations.reshape(-1, 9)), lt.first_line, lt.n,
                   const_buffer(eng, np.concatenate([psi, tan_k])), dt.psi_x.size,
                   const_buffer(eng, corr), const_buffer(eng, guess),
                   float(max(tm.lines, tm.samples)), tm.lines, tm.samples)

    def args(self, tol: float = 1e-8, max_iter: int = 30) -> list:
        return [self.line_pos, self.line_rot, np.int32(self.first_line),
                np.int32(self.n_lines), self.psi, np.int32(self.n_det), self.corr, self.guess,
                np.float64(tol), np.int32(max_iter), np.float64(self.limit)]


def inverse_points(dev: DeviceTables, xyz: np.ndarray, tol: float = 1e-8,
                   start: np.ndarray | None = None, fast: bool = False) -> np.ndarray:
    """Exact inverse of ECEF points ``(n, 3)`` on the device: ``(n, 2)`` (line, sample).

    ``fast=False``: the twin's Newton (forward-difference Jacobian) from the affine guess, as
    the grid nodes are computed. ``fast=True``: the per-pixel Newton of ``ortho_exact``
    (analytic Jacobian, polynomial trigonometry, inverse.cl), from ``start`` ``(n, 2)`` where
    given and finite, else from the affine guess.
    """
    eng = dev.engine
    pts = np.ascontiguousarray(xyz.reshape(-1, 3), dtype=np.float64)
    n = pts.shape[0]
    b_out = work_buffer(eng, n * 16)
    has_start = start is not None
    sb = const_buffer(eng, np.reshape(start, (n, 2)) if has_start else np.zeros(2))
    launch(eng, "inverse_points", n, const_buffer(eng, pts), b_out, np.int32(n), sb,
           np.int32(has_start), np.int32(fast), *dev.args(tol))
    return read_back(eng, b_out, (n, 2)).reshape(xyz.shape[:-1] + (2,))


def arith_points(x: np.ndarray, engine: Engine | None = None) -> np.ndarray:
    """The fast Newton's polynomial sin, cos and tan (inverse.cl ``sincos_arith``,
    ``tan_arith``) at ``x`` (radians): ``(n, 3)``; the tests hold them to numpy's."""
    eng = engine or get_engine()
    x = np.ascontiguousarray(np.ravel(x), dtype=np.float64)
    out = work_buffer(eng, x.size * 24)
    launch(eng, "trig_arith_points", x.size, const_buffer(eng, x), out, np.int32(x.size))
    return read_back(eng, out, (x.size, 3))


def arith_ecef(lon: np.ndarray, lat: np.ndarray, h: np.ndarray,
               engine: Engine | None = None) -> np.ndarray:
    """inverse.cl ``geodetic_to_ecef_arith`` of (lon, lat) in radians and h in metres:
    ``(n, 3)``; the tests hold it to :func:`orthorect.earth.geodetic_to_ecef`."""
    eng = engine or get_engine()
    llh = np.ascontiguousarray(np.stack(np.broadcast_arrays(lon, lat, h), axis=-1).reshape(-1, 3),
                               dtype=np.float64)
    n = llh.shape[0]
    out = work_buffer(eng, n * 24)
    launch(eng, "ecef_arith_points", n, const_buffer(eng, llh), out, np.int32(n))
    return read_back(eng, out, (n, 3))


class RigorousDevice:
    """The rigorous model's device twin (see :mod:`orthorect.engine.models`): tables with a
    256-line margin, grid nodes by :func:`inverse_points`, per-pixel Newton (``ortho_exact``,
    grid3d.cl) from a first guess."""

    exact_kernel = "ortho_exact"
    newton = True  # the exact coordinates need a first guess (the grid's) to be fast

    def __init__(self, tables: DeviceTables):
        self.tables = tables

    @classmethod
    def for_model(cls, model, engine: Engine) -> RigorousDevice:
        tm = TableModel(model, Tables(line_table(model, margin=256), detector_table(model)))
        return cls(DeviceTables.upload(tm, engine))

    def nodes(self, lon: np.ndarray, lat: np.ndarray, h: np.ndarray) -> np.ndarray:
        """Exact (line, sample) of ground points (any broadcastable shapes): ``(..., 2)``."""
        return inverse_points(self.tables, geodetic_to_ecef(lon, lat, h))

    def args(self, tol: float = EXACT_STEP_TOL) -> list:
        return self.tables.args(tol)
