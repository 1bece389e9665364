"""Host of kernels/ground.cl and kernels/grid3d.cl: per-tile geometry with the DEM on the device.

For one output tile: the lon, lat and DEM height of every pixel (ground.cl, from the coarse
grids of :mod:`orthorect.engine.grids`), the 3-D inverse grid interpolated per pixel
(grid3d.cl) and the exact image coordinates through the model's device twin
(:mod:`orthorect.engine.models`). Numpy twins: :mod:`orthorect.engine.reference_ortho`.
"""

from __future__ import annotations

import numpy as np

from .device import Engine, get_engine
from .launch import const_buffer, launch, read_back, work_buffer


class TileKernels:
    """The per-tile geometry kernels with the DEM resident on the device.

    ``model``: the device twin of the model (:func:`orthorect.engine.models.device_model`),
    or None for the kernels that need no model (heights, grid interpolation).
    """

    def __init__(self, model, dem_values: np.ndarray, bicubic: bool = False,
                 engine: Engine | None = None):
        import pyopencl as cl

        self.model = model
        self.eng = engine or get_engine()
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
        return const_buffer(self.eng, a, dtype)

    def ground_args(self, cg) -> list:
        """The ground arguments of a tile's coarse grids, uploaded once per tile (a tile's
        error measure and grid refinement launch several kernels on the same grids)."""
        held = self.__dict__.get("_ground")
        if held is not None and held[0] is cg:
            return held[1]
        args = [self._buf(cg.lon), self._buf(cg.lat), self._buf(cg.drow), self._buf(cg.dcol),
                self._buf(cg.geoid), np.int32(cg.cols), np.int32(cg.rows),
                np.float64(cg.step), self.dem_buf, np.int32(self.dem_shape[0]),
                np.int32(self.dem_shape[1]), np.int32(1 if self.bicubic else 0)]
        self._ground = (cg, args)
        return args

    def grid_args(self, nodes: np.ndarray, gstep: float, h0: float, dh: float) -> list:
        """The grid arguments (``GRID_ARGS`` of grid3d.cl) of nodes (K, gy, gx, 2) at levels
        ``h0 + k dh``, the nodes uploaded."""
        k, gy, gx, _ = nodes.shape
        return [self._buf(nodes), np.int32(gx), np.int32(gy), np.int32(k), np.float64(gstep),
                np.float64(h0), np.float64(dh)]

    def heights(self, cg, height: int, width: int) -> tuple[object, np.ndarray]:
        """Ellipsoidal height of every tile pixel: (device buffer, host (height, width))."""
        n = height * width
        buf = work_buffer(self.eng, n * 8)
        launch(self.eng, "tile_heights", n, buf, np.int32(width), np.int32(height),
               *self.ground_args(cg))
        return buf, read_back(self.eng, buf, (height, width))

    def exact_buffer(self, cg, height: int, width: int, idx: np.ndarray | None = None,
                     start=None, grid: tuple | None = None):
        """Exact (line, sample) of every tile pixel (or of the flat pixel indices ``idx``)
        through the model's device twin, left on the device (n x 2 doubles).

        First guesses (used by twins that iterate, ignored by closed forms): ``grid``, the
        tile's 3-D grid ``(nodes, gstep, h0, dh)`` as :meth:`grid_args` takes it, interpolated
        in the exact kernel itself; or ``start``, a device buffer of them per pixel (n x 2).
        """
        n = height * width if idx is None else idx.size
        buf = work_buffer(self.eng, n * 16)
        ib = self._buf(np.zeros(1) if idx is None else idx, dtype=np.int32)
        sb = start if start is not None else self._buf(np.zeros(2))
        has = 2 if grid is not None else int(start is not None)
        ga = self.grid_args(*(grid or (np.zeros((1, 2, 2, 2)), 1.0, 0.0, 1.0)))
        launch(self.eng, self.model.exact_kernel, n, buf, np.int32(width), np.int32(height),
               ib, np.int32(0 if idx is None else n), sb, np.int32(has),
               *self.ground_args(cg), *ga, *self.model.args())
        return buf

    def exact(self, cg, height: int, width: int, idx: np.ndarray | None = None,
              start=None, grid: tuple | None = None) -> np.ndarray:
        """:meth:`exact_buffer` on the host: ``(n, 2)`` for ``idx``, else
        ``(height, width, 2)``."""
        n = height * width if idx is None else idx.size
        out = read_back(self.eng, self.exact_buffer(cg, height, width, idx, start, grid),
                        (n, 2))
        return out if idx is not None else out.reshape(height, width, 2)

    def grid_at(self, cg, width: int, idx: np.ndarray, nodes: np.ndarray, gstep: float,
                h0: float, dh: float) -> np.ndarray:
        """Grid coordinates at the flat pixel indices ``idx`` (heights computed there)."""
        buf = work_buffer(self.eng, idx.size * 16)
        launch(self.eng, "ortho_grid_at", idx.size, buf, np.int32(width),
               self._buf(idx, dtype=np.int32), np.int32(idx.size), *self.ground_args(cg),
               *self.grid_args(nodes, gstep, h0, dh))
        return read_back(self.eng, buf, (idx.size, 2))

    def grid_buffer(self, cg, height: int, width: int, nodes: np.ndarray, gstep: float,
                    h0: float, dh: float):
        """Grid coordinates of every tile pixel (heights computed in the same pass), left on
        the device (n x 2 doubles)."""
        n = height * width
        buf = work_buffer(self.eng, n * 16)
        launch(self.eng, "ortho_grid_fused", n, buf, np.int32(width), np.int32(height),
               *self.ground_args(cg), *self.grid_args(nodes, gstep, h0, dh))
        return buf

    def grid(self, h_buf, height: int, width: int, nodes: np.ndarray, gstep: float,
             h0: float, dh: float, keep: bool = False):
        """(line, sample) of every tile pixel from the 3-D grid ``nodes`` (K, gy, gx, 2) and
        the heights ``h_buf``. With ``keep`` also returns the device buffer."""
        n = height * width
        buf = work_buffer(self.eng, n * 16)
        launch(self.eng, "ortho_grid", n, buf, np.int32(width), np.int32(height), h_buf,
               *self.grid_args(nodes, gstep, h0, dh))
        coords = read_back(self.eng, buf, (n, 2)).reshape(height, width, 2)
        return (coords, buf) if keep else coords
