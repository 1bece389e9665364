"""Host wrappers of the kernels: upload the tables, run, read back. One function per kernel."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.locate import affine_guess
from ..model.tables import TableModel
from .device import Engine, get_engine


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

    @classmethod
    def upload(cls, tm: TableModel, engine: Engine | None = None) -> DeviceTables:
        import pyopencl as cl

        eng = engine or get_engine()
        mf = cl.mem_flags
        lt, dt = tm.tables.lines, tm.tables.detectors

        def buf(a: np.ndarray, flags=mf.READ_ONLY):
            a = np.ascontiguousarray(a, dtype=np.float64)
            return cl.Buffer(eng.context, flags | mf.COPY_HOST_PTR, hostbuf=a)

        corr = np.zeros(6)
        if dt.correction is not None:
            corr[:3], corr[3:] = dt.correction.psi_x, dt.correction.psi_y
        centre, sol = affine_guess(tm)
        guess = np.concatenate([centre, sol.ravel()])
        return cls(eng, buf(lt.positions), buf(lt.rotations.reshape(-1, 9)), lt.first_line,
                   lt.n, buf(np.stack([dt.psi_x, dt.psi_y], axis=1)), dt.psi_x.size,
                   buf(corr), buf(guess), float(max(tm.lines, tm.samples)))

    def args(self, tol: float = 1e-8, max_iter: int = 30) -> list:
        return [self.line_pos, self.line_rot, np.int32(self.first_line),
                np.int32(self.n_lines), self.psi, np.int32(self.n_det), self.corr, self.guess,
                np.float64(tol), np.int32(max_iter), np.float64(self.limit)]


def inverse_points(dev: DeviceTables, xyz: np.ndarray, tol: float = 1e-8) -> np.ndarray:
    """Exact inverse of ECEF points ``(n, 3)`` on the device: ``(n, 2)`` (line, sample)."""
    import pyopencl as cl

    eng = dev.engine
    pts = np.ascontiguousarray(xyz.reshape(-1, 3), dtype=np.float64)
    n = pts.shape[0]
    out = np.empty((n, 2))
    mf = cl.mem_flags
    b_in = cl.Buffer(eng.context, mf.READ_ONLY | mf.COPY_HOST_PTR, hostbuf=pts)
    b_out = cl.Buffer(eng.context, mf.WRITE_ONLY, out.nbytes)
    eng.program.inverse_points(eng.queue, (n,), None, b_in, b_out, np.int32(n),
                               *dev.args(tol))
    cl.enqueue_copy(eng.queue, out, b_out)
    return out.reshape(xyz.shape[:-1] + (2,))
