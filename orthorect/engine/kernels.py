"""Host wrappers of the kernels: upload the tables, run, read back. One function per kernel."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..model.locate import affine_guess
from ..model.tables import TableModel
from .device import Engine, get_engine

# Newton stops when its step is below this (px). Convergence is quadratic, so the point after
# such a step is far closer: measured against a 1e-10 px solution, 4e-10 px (and 3x fewer
# iterations than a 1e-8 px step criterion from the grid's first guess).
EXACT_STEP_TOL = 1e-4


def launch(eng: Engine, name: str, n: int, *args) -> None:
    """Run a 1-D per-item kernel over ``n`` items (the kernels ignore ids >= n).

    On CPU devices work-groups of 128 items let PoCL vectorise across work-items (measured:
    2x the throughput of the implementation's default choice); elsewhere the driver chooses.
    """
    import pyopencl as cl

    local = None
    if eng.device.type & cl.device_type.CPU:
        local = (128,)
        n = -(-n // 128) * 128
    timings = eng.__dict__.get("timings")
    if timings is None:
        eng.kernel(name)(eng.queue, (max(n, 1),), local, *args)
        return
    eng.queue.finish()  # benchmarks: time each kernel alone (engine.timings = {})
    t0 = time.perf_counter()
    eng.kernel(name)(eng.queue, (max(n, 1),), local, *args)
    eng.queue.finish()
    timings[name] = timings.get(name, 0.0) + time.perf_counter() - t0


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
                   buf(corr), buf(guess), float(max(tm.lines, tm.samples)), tm.lines,
                   tm.samples)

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
    launch(eng, "inverse_points", n, b_in, b_out, np.int32(n), *dev.args(tol))
    cl.enqueue_copy(eng.queue, out, b_out)
    return out.reshape(xyz.shape[:-1] + (2,))


class TileKernels:
    """The per-tile geometry kernels (ground.cl, grid3d.cl) with the DEM resident on the device."""

    def __init__(self, tables: DeviceTables | None, dem_values: np.ndarray,
                 bicubic: bool = False, engine: Engine | None = None, rpc=None):
        """``tables``: the rigorous model on the device; or ``rpc`` (an RPC00B model) instead."""
        import pyopencl as cl

        self.t = tables
        self.eng = tables.engine if tables is not None else (engine or get_engine())
        self.rpc = None
        if rpc is not None:
            coef = np.concatenate([rpc.line_num, rpc.line_den, rpc.samp_num, rpc.samp_den])
            norm = np.array([rpc.line_off, rpc.samp_off, rpc.lat_off, rpc.lon_off, rpc.h_off,
                             rpc.line_scale, rpc.samp_scale, rpc.lat_scale, rpc.lon_scale,
                             rpc.h_scale, *np.asarray(rpc.bias, float).ravel()])
            self.rpc = (self._buf(coef), self._buf(norm))
        z = np.asarray(dem_values)
        self.dem_shape = z.shape
        # float32 on the device, copied by blocks of rows: no DEM-sized float32 copy on the host
        self.dem_buf = cl.Buffer(self.eng.context, cl.mem_flags.READ_ONLY,
                                 size=max(4, z.size * 4))
        rows = max(1, (16 << 20) // max(1, 4 * z.shape[1])) if z.ndim == 2 else 1
        for r0 in range(0, z.shape[0], rows):
            part = np.ascontiguousarray(z[r0:r0 + rows], dtype=np.float32)
            cl.enqueue_copy(self.eng.queue, self.dem_buf, part,
                            dst_offset=r0 * z.shape[1] * 4, is_blocking=True)
        self.bicubic = bicubic

    def _buf(self, a: np.ndarray, dtype=np.float64):
        import pyopencl as cl

        a = np.ascontiguousarray(a, dtype=dtype)
        return cl.Buffer(self.eng.context, cl.mem_flags.READ_ONLY | cl.mem_flags.COPY_HOST_PTR,
                         hostbuf=a)

    def ground_args(self, cg) -> list:
        return [self._buf(cg.lon), self._buf(cg.lat), self._buf(cg.drow), self._buf(cg.dcol),
                self._buf(cg.geoid), np.int32(cg.cols), np.int32(cg.rows),
                np.float64(cg.step), self.dem_buf, np.int32(self.dem_shape[0]),
                np.int32(self.dem_shape[1]), np.int32(1 if self.bicubic else 0)]

    def rpc_coords(self, cg, height: int, width: int, idx: np.ndarray | None = None,
                   keep: bool = False):
        """RPC image coordinates of every tile pixel (or of ``idx``): rpc.cl."""
        import pyopencl as cl

        n = height * width if idx is None else idx.size
        out = np.empty((n, 2))
        buf = cl.Buffer(self.eng.context, cl.mem_flags.READ_WRITE, out.nbytes)
        ib = self._buf(np.zeros(1) if idx is None else idx, dtype=np.int32)
        launch(self.eng, "ortho_rpc", n, buf, np.int32(width), np.int32(height), ib,
               np.int32(0 if idx is None else n), *self.ground_args(cg), *self.rpc)
        if keep:
            return buf
        cl.enqueue_copy(self.eng.queue, out, buf)
        return out if idx is not None else out.reshape(height, width, 2)

    def heights(self, cg, height: int, width: int) -> tuple[object, np.ndarray]:
        """Ellipsoidal height of every tile pixel: (device buffer, host (height, width))."""
        import pyopencl as cl

        n = height * width
        out = np.empty(n)
        buf = cl.Buffer(self.eng.context, cl.mem_flags.READ_WRITE, out.nbytes)
        launch(self.eng, "tile_heights", n, buf, np.int32(width), np.int32(height),
               *self.ground_args(cg))
        cl.enqueue_copy(self.eng.queue, out, buf)
        return buf, out.reshape(height, width)

    def exact(self, cg, height: int, width: int, idx: np.ndarray | None = None,
              start=None, tol: float = EXACT_STEP_TOL) -> np.ndarray:
        """(line, sample) of every tile pixel (or of the flat pixel indices ``idx``).

        ``start``: a device buffer of first guesses per pixel (n x 2), e.g. the grid's result.
        """
        import pyopencl as cl

        n = height * width if idx is None else idx.size
        out = np.empty((n, 2))
        buf = cl.Buffer(self.eng.context, cl.mem_flags.WRITE_ONLY, out.nbytes)
        ib = self._buf(np.zeros(1) if idx is None else idx, dtype=np.int32)
        sb = start if start is not None else self._buf(np.zeros(2))
        launch(self.eng, "ortho_exact", n, buf, np.int32(width), np.int32(height), ib,
               np.int32(0 if idx is None else n), sb, np.int32(start is not None),
               *self.ground_args(cg), *self.t.args(tol))
        cl.enqueue_copy(self.eng.queue, out, buf)
        return out if idx is not None else out.reshape(height, width, 2)

    def grid_at(self, cg, width: int, idx: np.ndarray, nodes: np.ndarray, gstep: float,
                h0: float, dh: float) -> np.ndarray:
        """Grid coordinates at the flat pixel indices ``idx`` (heights computed there)."""
        import pyopencl as cl

        k, gy, gx, _ = nodes.shape
        out = np.empty((idx.size, 2))
        buf = cl.Buffer(self.eng.context, cl.mem_flags.WRITE_ONLY, out.nbytes)
        launch(self.eng, "ortho_grid_at", idx.size, buf, np.int32(width),
               self._buf(idx, dtype=np.int32), np.int32(idx.size), *self.ground_args(cg),
               self._buf(nodes), np.int32(gx), np.int32(gy), np.int32(k), np.float64(gstep),
               np.float64(h0), np.float64(dh))
        cl.enqueue_copy(self.eng.queue, out, buf)
        return out

    def heights_buffer(self, cg, height: int, width: int):
        """Heights of every tile pixel, left on the device."""
        import pyopencl as cl

        n = height * width
        buf = cl.Buffer(self.eng.context, cl.mem_flags.READ_WRITE, n * 8)
        launch(self.eng, "tile_heights", n, buf, np.int32(width), np.int32(height),
               *self.ground_args(cg))
        return buf

    def grid_buffer(self, cg, height: int, width: int, nodes: np.ndarray, gstep: float,
                    h0: float, dh: float):
        """Grid coordinates of every tile pixel (heights computed in the same pass), left on
        the device (n x 2 doubles)."""
        import pyopencl as cl

        k, gy, gx, _ = nodes.shape
        n = height * width
        buf = cl.Buffer(self.eng.context, cl.mem_flags.READ_WRITE, n * 16)
        launch(self.eng, "ortho_grid_fused", n, buf, np.int32(width), np.int32(height),
               *self.ground_args(cg), self._buf(nodes), np.int32(gx), np.int32(gy),
               np.int32(k), np.float64(gstep), np.float64(h0), np.float64(dh))
        return buf

    def exact_buffer(self, cg, height: int, width: int, start, tol: float = EXACT_STEP_TOL):
        """Exact coordinates of every tile pixel (Newton from ``start``), left on the device."""
        import pyopencl as cl

        n = height * width
        buf = cl.Buffer(self.eng.context, cl.mem_flags.READ_WRITE, n * 16)
        launch(self.eng, "ortho_exact", n, buf, np.int32(width), np.int32(height),
               self._buf(np.zeros(1), dtype=np.int32), np.int32(0), start, np.int32(1),
               *self.ground_args(cg), *self.t.args(tol))
        return buf

    def resample_buffer(self, coords_buf, n: int, src: np.ndarray, row0: int, col0: int,
                        img_lines: int, img_samples: int, method: int,
                        src_nodata: float | None, dst_nodata: float,
                        out_dtype: str | None = None) -> np.ndarray:
        """resample.cl on device-resident coordinates: (bands, n) float32, or ``out_dtype`` (an
        integer type of :data:`~orthorect.engine.resample.DEVICE_INT_TYPES`) converted on the
        device exactly as :func:`~orthorect.engine.resample.to_dtype` converts on the host."""
        import pyopencl as cl

        from .resample import DEVICE_INT_TYPES

        src = np.ascontiguousarray(src, dtype=np.float32)
        bands, rows, cols = src.shape
        out = np.empty((bands, n), dtype=np.float32)
        mf = cl.mem_flags
        b_src = cl.Buffer(self.eng.context, mf.READ_ONLY | mf.COPY_HOST_PTR, hostbuf=src)
        b_out = cl.Buffer(self.eng.context, mf.WRITE_ONLY, out.nbytes)
        has_nd = src_nodata is not None
        launch(self.eng, "resample", n, b_src, np.int32(bands), np.int32(rows), np.int32(cols),
               np.int32(row0), np.int32(col0), np.int32(img_lines), np.int32(img_samples),
               coords_buf, b_out, np.int32(n), np.int32(method),
               np.float32(src_nodata if has_nd else 0.0), np.int32(has_nd),
               np.float32(dst_nodata))
        if out_dtype is not None:
            typed = np.empty((bands, n), dtype=out_dtype)
            b_typed = cl.Buffer(self.eng.context, mf.WRITE_ONLY, max(typed.nbytes, 1))
            launch(self.eng, DEVICE_INT_TYPES[out_dtype], bands * n, b_out, b_typed,
                   np.int32(bands * n), np.float64(dst_nodata))
            cl.enqueue_copy(self.eng.queue, typed, b_typed)
            return typed
        cl.enqueue_copy(self.eng.queue, out, b_out)
        return out

    def grid(self, h_buf, height: int, width: int, nodes: np.ndarray, gstep: float,
             h0: float, dh: float, keep: bool = False):
        """(line, sample) of every tile pixel from the 3-D grid ``nodes`` (K, gy, gx, 2).

        With ``keep`` also returns the device buffer (a first guess for ``exact``).
        """
        import pyopencl as cl

        k, gy, gx, _ = nodes.shape
        n = height * width
        out = np.empty((n, 2))
        buf = cl.Buffer(self.eng.context, cl.mem_flags.READ_WRITE, out.nbytes)
        launch(self.eng, "ortho_grid", n, buf, np.int32(width), np.int32(height), h_buf,
               self._buf(nodes), np.int32(gx), np.int32(gy), np.int32(k), np.float64(gstep),
               np.float64(h0), np.float64(dh))
        cl.enqueue_copy(self.eng.queue, out, buf)
        coords = out.reshape(height, width, 2)
        return (coords, buf) if keep else coords
