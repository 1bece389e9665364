"""Host wrapper of the DEM ray intersection kernel (kernels/ray.cl): image points → ECEF on the DEM.

The numpy twin is :func:`orthorect.model.locate.intersect_dem` on a
:class:`~orthorect.model.tables.TableModel`: the same first crossing of the same bilinear DEM
surface, found by the kernel either with the twin's safe march and bisection (``"march"``) or,
by default, by a march down a max-height pyramid of the DEM (``"pyramid"``: Tevs, Ihrke &
Seidel, I3D 2008; no step size, first-hit exact; the pyramid is
:func:`~orthorect.engine.occlusion.max_pyramid` of the DEM's dilated maxima, built with the
upload), the safe march kept for the rays that path leaves (see ray.cl). The DEM goes to the
device once per :class:`~orthorect.dem.Dem` object and context (float32, ellipsoidal: the
geoid, when the DEM has one, is sampled at the DEM cell centres on the host and added before
the upload).
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np

from ..dem import Dem, DemError
from .inverse import DeviceTables

_LOCAL = 64  # the global size is padded to a multiple of this (the kernels bounds-check)
#: ``method`` of :func:`intersect_dem_device`: the safe march by the DEM's max slope, or the
#: max-height pyramid march (the safe march kept for the rays it does not model)
METHODS = ("march", "pyramid", "pyramid-only")  # the last: NaN where the safe march would go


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
    pyramid: tuple | None = None  # (dmax, pyramid levels, level table, level count) buffers

    def ref_args(self) -> list:
        """The ray kernel's reference point: the window's centre, lon, lat in radians, their
        cosines and sines (ray_dem's ref_*: the rays' middle points as small angles from it)."""
        lon = np.radians(self.lon0 + 0.5 * self.cols * self.dlon)
        lat = np.radians(self.lat0 + 0.5 * self.rows * self.dlat)
        return [np.float64(x) for x in (lon, lat, np.cos(lon), np.sin(lon), np.cos(lat),
                                        np.sin(lat))]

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


def dilated_max(z: np.ndarray) -> np.ndarray:
    """``out[i, j]`` = the largest of ``z[i-1 .. i+2, j-1 .. j+2]`` (clipped at the borders):
    the bound of the bilinear surface over quad ``(i, j)`` and its 8 neighbours (float32).

    The pyramid march (ray.cl) follows the ray's chord; the true ray lies within half a cell
    of it, so a quad's bound must cover its neighbours. Separable running maxima of 4.
    """
    a = np.asarray(z, dtype=np.float32)

    def run4(x: np.ndarray, axis: int) -> np.ndarray:
        n = x.shape[axis]
        out = x.copy()
        for k in (-1, 1, 2):  # rows i-1, i+1, i+2 into row i
            dst = [slice(None)] * 2
            src = [slice(None)] * 2
            if k < 0:
                dst[axis], src[axis] = slice(-k, n), slice(0, n + k)
            else:
                dst[axis], src[axis] = slice(0, n - k), slice(k, n)
            np.maximum(out[tuple(dst)], x[tuple(src)], out=out[tuple(dst)])
        return out

    return run4(run4(a, 0), 1)


def upload_pyramid(dd: DeviceDem, ctx, z: np.ndarray) -> None:
    """The dilated maxima and their max pyramid (engine.occlusion.max_pyramid) on the device;
    none when the DEM has holes (the pyramid march then leaves every ray to the safe march)."""
    import pyopencl as cl

    from .occlusion import max_pyramid

    if not np.isfinite(z).all():
        return
    d = dilated_max(z)
    pyr, lv = max_pyramid(d)
    mf = cl.mem_flags
    bufs = [cl.Buffer(ctx, mf.READ_ONLY | mf.COPY_HOST_PTR, hostbuf=np.ascontiguousarray(a))
            for a in (d, pyr, lv)]
    dd.pyramid = (*bufs, lv.shape[0] + 1)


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
    upload_pyramid(out, ctx, z)
    per_ctx[ctx] = out
    return out


def _global_size(n: int) -> tuple[int]:
    return (-(-n // _LOCAL) * _LOCAL,)


def intersect_dem_device(tables: DeviceTables, line, sample, dem: Dem, tol: float = 1e-4,
                         min_step: float = 0.01, max_iter: int = 20000,
                         method: str = "pyramid", geodetic: bool = False) -> np.ndarray:
    """ECEF points (m), shape ``(..., 3)``, where the lines of sight first meet the DEM
    (``geodetic``: lon, lat in degrees and the ellipsoidal height instead).

    ``line``, ``sample`` broadcast together; NaN where the ray misses the DEM (or the point is
    not finite). ``tol`` (m along the ray) ends the bisection, ``min_step`` (m) is the shortest
    march step, ``max_iter`` bounds the march -- as in
    :func:`orthorect.model.locate.intersect_rays`. ``method``: ``"pyramid"`` (the max-height
    pyramid march, Tevs et al. 2008, no step size) or ``"march"`` (the safe march); see ray.cl.
    """
    return intersect_dem_device_start(tables, line, sample, dem, tol, min_step, max_iter,
                                      method, geodetic)()


def intersect_dem_device_start(tables: DeviceTables, line, sample, dem: Dem, tol: float = 1e-4,
                               min_step: float = 0.01, max_iter: int = 20000,
                               method: str = "pyramid", geodetic: bool = False):
    """:func:`intersect_dem_device` started on the device, not waited for: returns a function
    that waits and returns its array (the host works meanwhile: the simulator's renderer
    samples the previous block's texture while the next block's rays run)."""
    import pyopencl as cl

    line, sample = np.broadcast_arrays(np.asarray(line, np.float64),
                                       np.asarray(sample, np.float64))
    shape = line.shape
    pts = np.ascontiguousarray(np.stack([line.ravel(), sample.ravel()], axis=1))
    n = pts.shape[0]
    out = np.empty((n, 3))
    if n == 0:
        return lambda: out.reshape(shape + (3,))
    if method not in METHODS:
        raise ValueError(f"unknown ray method {method!r} (known: {', '.join(METHODS)})")
    dd = upload_dem(tables, dem)
    eng = tables.engine
    mf = cl.mem_flags
    b_in = cl.Buffer(eng.context, mf.READ_ONLY | mf.COPY_HOST_PTR, hostbuf=pts)
    b_out = cl.Buffer(eng.context, mf.WRITE_ONLY, out.nbytes)
    use = method != "march" and dd.pyramid is not None
    if use:
        b_d, b_pyr, b_lv, levels = dd.pyramid
    else:  # unused by the safe march: the DEM and a one-row level table
        b_d = b_pyr = dd.buffer
        b_lv = cl.Buffer(eng.context, mf.READ_ONLY | mf.COPY_HOST_PTR,
                         hostbuf=np.zeros(3, np.int32))
        levels = 1
    _kernel(eng, "ray_dem")(eng.queue, _global_size(n), None, b_in, b_out, np.int32(n),
                        *tables.args(), *dd.args(), np.float64(tol), np.float64(min_step),
                        np.int32(max_iter), np.int32(METHODS.index(method) if use else 0),
                        b_d, b_pyr, b_lv, np.int32(levels), np.int32(1 if geodetic else 0),
                        *dd.ref_args())
    done = cl.enqueue_copy(eng.queue, out, b_out, is_blocking=False)
    eng.queue.flush()

    def result() -> np.ndarray:
        done.wait()
        keep.clear()  # the buffers lived until here
        return out.reshape(shape + (3,))

    keep = [b_in, b_out]

    return result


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
