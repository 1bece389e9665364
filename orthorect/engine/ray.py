"""Host wrapper of the DEM ray intersection kernel (kernels/ray.cl): image points → ECEF on the DEM.

The numpy twin is :func:`orthorect.model.locate.intersect_dem` on a
:class:`~orthorect.model.tables.TableModel`: the same safe march and bisection, the same start
and end heights, the same bilinear DEM surface. The DEM goes to the device once per
:class:`~orthorect.dem.Dem` object and context (float32, ellipsoidal: the geoid, when the DEM has
one, is sampled at the DEM cell centres on the host and added before the upload).
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np

from ..dem import Dem, DemError
from .inverse import DeviceTables

_LOCAL = 64  # the global size is padded to a multiple of this (the kernels bounds-check)


@dataclass
class DeviceDem:
    """A DEM window resident on the device, with what the ray kernel needs to march on it."""

    buffer: object
    rows: int
    cols: int
    lon0: float
    dlon: float
    lat0: float
    dlat: float
    h_min: float
    h_max: float
    max_slope: float
    cell_m: float

    def args(self) -> list:
        return [self.buffer, np.int32(self.rows), np.int32(self.cols), np.float64(self.lon0),
                np.float64(self.dlon), np.float64(self.lat0), np.float64(self.dlat),
                np.float64(self.h_min), np.float64(self.h_max), np.float64(self.max_slope),
                np.float64(self.cell_m)]


# Dem -> {OpenCL context -> DeviceDem}; an entry goes with its Dem (no stale id() reuse)
_UPLOADS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
# program -> {kernel name -> cl.Kernel}: retrieve each kernel once (pyopencl warns otherwise)
_KERNELS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _kernel(engine, name: str):
    import pyopencl as cl

    per_prg = _KERNELS.setdefault(engine.program, {})
    if name not in per_prg:
        per_prg[name] = cl.Kernel(engine.program, name)
    return per_prg[name]


def _check_lonlat(dem: Dem) -> None:
    """The kernel's grid is WGS84 lon/lat in degrees: refuse anything else, clearly."""
    grid = dem.grid
    if not grid.crs.is_geographic:
        raise DemError(
            f"{grid.source}: the DEM ray kernel needs a lon/lat (geographic, EPSG:4326) DEM; "
            f"this one is in {grid.crs.name!r}. Reproject it to EPSG:4326 first (host-side "
            "reprojection for the ray kernel is not implemented yet).")
    # a geographic CRS on another datum would be transformed by the host sampler: check that
    # the kernel's plain affine lon/lat -> (row, col) is what the host does over the window
    t = grid.transform
    ny, nx = grid.data.shape
    cc, rr = np.meshgrid([0.0, nx / 2.0, nx - 1.0], [0.0, ny / 2.0, ny - 1.0])
    lon, lat = t.c + (cc + 0.5) * t.a, t.f + (rr + 0.5) * t.e
    row, col = grid.pixel(lon, lat)
    if not (np.allclose(row, rr, rtol=0, atol=1e-6) and np.allclose(col, cc, rtol=0, atol=1e-6)):
        raise DemError(
            f"{grid.source}: the DEM ray kernel needs a WGS84 lon/lat DEM (EPSG:4326); "
            f"{grid.crs.name!r} differs from it. Reproject it to EPSG:4326 first.")


def _heights(dem: Dem) -> np.ndarray:
    """Ellipsoidal heights of the DEM cells (float32, NaN = nodata): DEM + geoid at the centres."""
    z = dem.grid.data
    if dem.geoid is not None:
        t = dem.grid.transform
        ny, nx = z.shape
        lon = t.c + (np.arange(nx) + 0.5) * t.a
        lat = t.f + (np.arange(ny) + 0.5) * t.e
        lon, lat = np.meshgrid(lon, lat)
        z = z + dem.geoid.sample(lon, lat)
    return np.ascontiguousarray(z, dtype=np.float32)


def upload_dem(tables: DeviceTables, dem: Dem) -> DeviceDem:
    """The DEM on the device of ``tables`` (uploaded on first use, then cached per Dem object
    and context: a Dem whose heights are changed in place afterwards is not uploaded again)."""
    import pyopencl as cl

    ctx = tables.engine.context
    per_ctx = _UPLOADS.setdefault(dem, {})
    hit = per_ctx.get(ctx)
    if hit is not None:
        return hit
    _check_lonlat(dem)
    z = _heights(dem)
    ny, nx = z.shape
    if ny < 2 or nx < 2:
        raise DemError(f"{dem.source}: the DEM needs at least 2 x 2 cells, has {ny} x {nx}")
    buf = cl.Buffer(ctx, cl.mem_flags.READ_ONLY | cl.mem_flags.COPY_HOST_PTR, hostbuf=z)
    t = dem.grid.transform
    out = DeviceDem(buf, ny, nx, t.c, t.a, t.f, t.e, dem.min_height, dem.max_height,
                    dem.max_slope, dem.cell_size_m)
    per_ctx[ctx] = out
    return out


def _global_size(n: int) -> tuple[int]:
    return (-(-n // _LOCAL) * _LOCAL,)


def intersect_dem_device(tables: DeviceTables, line, sample, dem: Dem, tol: float = 1e-4,
                         min_step: float = 0.01, max_iter: int = 20000) -> np.ndarray:
    """ECEF points (m), shape ``(..., 3)``, where the lines of sight first meet the DEM.

    ``line``, ``sample`` broadcast together; NaN where the ray misses the DEM (or the point is
    not finite). ``tol`` (m along the ray) ends the bisection, ``min_step`` (m) is the shortest
    march step, ``max_iter`` bounds the march -- as in
    :func:`orthorect.model.locate.intersect_rays`.
    """
    import pyopencl as cl

    line, sample = np.broadcast_arrays(np.asarray(line, np.float64),
                                       np.asarray(sample, np.float64))
    shape = line.shape
    pts = np.ascontiguousarray(np.stack([line.ravel(), sample.ravel()], axis=1))
    n = pts.shape[0]
    out = np.empty((n, 3))
    if n == 0:
        return out.reshape(shape + (3,))
    dd = upload_dem(tables, dem)
    eng = tables.engine
    mf = cl.mem_flags
    b_in = cl.Buffer(eng.context, mf.READ_ONLY | mf.COPY_HOST_PTR, hostbuf=pts)
    b_out = cl.Buffer(eng.context, mf.WRITE_ONLY, out.nbytes)
    _kernel(eng, "ray_dem")(eng.queue, _global_size(n), None, b_in, b_out, np.int32(n),
                        *tables.args(), *dd.args(), np.float64(tol), np.float64(min_step),
                        np.int32(max_iter))
    cl.enqueue_copy(eng.queue, out, b_out)
    return out.reshape(shape + (3,))


def ecef_to_geodetic_device(engine, xyz: np.ndarray, common: bool = False) -> np.ndarray:
    """ECEF → ``(..., 3)`` lon, lat (rad), h (m) on the device, as the ray kernel computes it
    (``ray_ecef_to_geodetic``), or with common.h's ``ecef_to_geodetic`` when ``common``."""
    import pyopencl as cl

    xyz = np.asarray(xyz, dtype=np.float64)
    pts = np.ascontiguousarray(xyz.reshape(-1, 3))
    n = pts.shape[0]
    out = np.empty((n, 3))
    if n == 0:
        return out.reshape(xyz.shape)
    mf = cl.mem_flags
    b_in = cl.Buffer(engine.context, mf.READ_ONLY | mf.COPY_HOST_PTR, hostbuf=pts)
    b_out = cl.Buffer(engine.context, mf.WRITE_ONLY, out.nbytes)
    _kernel(engine, "ray_geodetic")(engine.queue, _global_size(n), None, b_in, b_out, np.int32(n),
                                np.int32(1 if common else 0))
    cl.enqueue_copy(engine.queue, out, b_out)
    return out.reshape(xyz.shape)
