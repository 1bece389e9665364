"""The ortho driver: plan the output, then per tile: ground → inverse location → resample → write.

Per tile (``--tile`` px square):

1. coarse pyproj grids of lon/lat and DEM cell coordinates (plan.py);
2. ``tile_geodetic`` (ground.cl): lon, lat, DEM height of every output pixel;
3. ``--mode exact``: ``ortho_exact`` (grid3d.cl + inverse.cl) inverts every pixel;
   ``--mode grid``: the exact inverse on a 3-D grid of nodes (x, y, K heights spanning the tile's
   DEM range), ``ortho_grid`` interpolates per pixel with its own height; the achieved error is
   measured against ``ortho_exact`` at sampled pixels of every tile and the grid refined until it
   is within ``--tolerance``;
4. the source window (bounding box of the coordinates + the resampling kernel's support) is read
   with rasterio in a reader thread while the next tile computes, resampled (resample.cl) and
   written by a writer thread. Memory is bounded by the tile size.

The output is written to a temporary name and renamed at the end: an interrupted run leaves no
output file.
"""

from __future__ import annotations

import concurrent.futures as cf
import json
import math
import os
import threading
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import rasterio
from rasterio.windows import Window

from ..dem import Dem
from ..earth import ecef_to_geodetic, geodetic_to_ecef
from ..errors import OrthorectError
from ..info import describe
from ..model.locate import intersect_dem
from ..model.sensor import SensorModel
from ..model.tables import TableModel, Tables, detector_table, line_table
from ..rasterio_io import atomic_path
from ..scene import load
from .device import get_engine
from .kernels import DeviceTables, TileKernels, inverse_points
from .plan import (
    LONLAT,
    CoarseGrids,
    Geodesy,
    OutputGrid,
    coarse_grids,
    default_resolution,
    parse_crs,
)


class OrthoError(OrthorectError, ValueError):
    pass


@dataclass
class OrthoOptions:
    crs: str = "utm"
    res: float | None = None
    bounds: tuple[float, float, float, float] | None = None  # in the output CRS
    resampling: str = "bilinear"
    mode: str = "grid"  # grid | exact
    tolerance: float = 0.01  # px, grid mode
    nodata: float | None = None
    creation_options: dict = field(default_factory=dict)
    cog: bool = False
    device: str | None = None
    tile: int = 512
    dem_bicubic: bool = False
    error_samples: int = 64  # sampled pixels per tile for the grid error
    gdal_cache_mb: int = 256  # GDAL block cache while writing (MB)
    quiet: bool = True


@dataclass
class TileReport:
    row: int
    col: int
    height: int
    width: int
    grid_step: float | None = None
    levels: int | None = None
    err_max_px: float | None = None
    err_rms_px: float | None = None


def _footprint(model: SensorModel, dem: Dem, n: int = 24) -> tuple[np.ndarray, np.ndarray]:
    """lon/lat of the image border located on the DEM."""
    lm, sm = model.lines - 1.0, model.samples - 1.0
    t = np.linspace(0, 1, n)
    ll = np.concatenate([t * lm, np.full(n, lm), (1 - t) * lm, np.zeros(n)])
    ss = np.concatenate([np.zeros(n), t * sm, np.full(n, sm), (1 - t) * sm])
    p = intersect_dem(model, ll, ss, dem, extrapolate=True)
    if not np.all(np.isfinite(p)):
        bad = int(np.sum(~np.isfinite(p[:, 0])))
        w, s, e, nn = _dem_bounds(dem)
        raise OrthoError(f"{dem.source}: the DEM does not cover the image footprint ({bad} of "
                         f"{ll.size} border rays miss it; DEM spans lon {w:.5f}..{e:.5f}, "
                         f"lat {s:.5f}..{nn:.5f})")
    lon, lat, _ = ecef_to_geodetic(p)
    return lon, lat


def _dem_bounds(dem: Dem) -> tuple[float, float, float, float]:
    t = dem.grid.transform
    ny, nx = dem.grid.data.shape
    x0, x1 = t.c, t.c + t.a * nx
    y0, y1 = t.f + t.e * ny, t.f
    return min(x0, x1), min(y0, y1), max(x0, x1), max(y0, y1)


def _rpc_footprint(rpc, lines: int, samples: int, dem: Dem, n: int = 24
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Image border on the DEM through an RPC (height iterated from the DEM, 8 times)."""
    lm, sm_ = lines - 1.0, samples - 1.0
    t = np.linspace(0, 1, n)
    ll = np.concatenate([t * lm, np.full(n, lm), (1 - t) * lm, np.zeros(n)])
    ss = np.concatenate([np.zeros(n), t * sm_, np.full(n, sm_), (1 - t) * sm_])
    h = np.full(ll.size, float(np.nanmedian(dem.grid.data)))
    for _ in range(8):
        lon, lat = rpc.localize(ll, ss, h)
        hn = dem.sample(lon, lat)
        h = np.where(np.isfinite(hn), hn, h)
    if not np.all(np.isfinite(dem.sample(lon, lat))):
        w, s_, e, nn = _dem_bounds(dem)
        raise OrthoError(f"{dem.source}: the DEM does not cover the image footprint (DEM spans "
                         f"lon {w:.5f}..{e:.5f}, lat {s_:.5f}..{nn:.5f})")
    return lon, lat


def _rpc_gsd(rpc, lines: int, samples: int, h: float) -> tuple[float, float]:
    lc, sc = (lines - 1) / 2.0, (samples - 1) / 2.0
    lon, lat = rpc.localize(np.array([lc, lc + 1, lc]), np.array([sc, sc, sc + 1]), h)
    p = geodetic_to_ecef(lon, lat, np.full(3, h))
    return float(np.linalg.norm(p[2] - p[0])), float(np.linalg.norm(p[1] - p[0]))


def plan_output(model, dem: Dem, opts: OrthoOptions, size: tuple[int, int] | None = None
                ) -> OutputGrid:
    """Output grid: CRS (utm by default), resolution (the GSD rounded), bounds (footprint).

    ``model``: a SensorModel, or an Rpc with the image ``size`` (lines, samples).
    """
    from ..rpc import Rpc

    is_rpc = isinstance(model, Rpc)
    if is_rpc:
        lon, lat = _rpc_footprint(model, size[0], size[1], dem)
    else:
        lon, lat = _footprint(model, dem)
    crs = parse_crs(opts.crs, float(np.mean(lon)), float(np.mean(lat)))
    if opts.res is not None:
        if not opts.res > 0:
            raise OrthoError(f"--res must be > 0, got {opts.res}")
        res = float(opts.res)
    else:
        h_ref = float(np.nanmedian(dem.grid.data))
        if is_rpc:
            gx, gy = _rpc_gsd(model, size[0], size[1], h_ref)
        else:
            d = describe(model, height=h_ref)
            gx, gy = d["gsd_across_m"], d["gsd_along_m"]
        res = default_resolution(gx, gy)
        if crs.is_geographic:
            res = res / 111320.0
    if opts.bounds is not None:
        bounds = opts.bounds
    else:
        from pyproj import Transformer

        x, y = Transformer.from_crs(LONLAT, crs, always_xy=True).transform(lon, lat)
        bounds = (float(np.min(x)), float(np.min(y)), float(np.max(x)), float(np.max(y)))
    return OutputGrid.from_bounds(crs, bounds, res)


class _Source:
    """The raw image, read (all bands, by windows) in one reader thread of its own that lives as
    long as the scene: the dataset is opened, read and closed in that thread, never torn down
    while another thread writes the output (GDAL's shared block cache)."""

    def __init__(self, path: str):
        self.path = path
        self._ds = None
        self._pool: cf.ThreadPoolExecutor | None = None

    def _read(self, row0: int, col0: int, rows: int, cols: int) -> np.ndarray:
        if self._ds is None:
            self._ds = rasterio.open(self.path)
        return self._ds.read(window=Window(col0, row0, cols, rows))

    def _close(self) -> None:
        if self._ds is not None:
            self._ds.close()
            self._ds = None

    def submit(self, row0: int, col0: int, rows: int, cols: int) -> cf.Future:
        """Read a window in the reader thread (a future of the array)."""
        if self._pool is None:
            self._pool = cf.ThreadPoolExecutor(1, thread_name_prefix="orthorect-read")
        return self._pool.submit(self._read, row0, col0, rows, cols)

    def close(self) -> None:
        """Close the dataset in its thread, then end the thread."""
        if self._pool is not None:
            self._pool.submit(self._close).result()
            self._pool.shutdown(wait=True)
            self._pool = None


def _grid_nodes(kern: TileKernels, geo: Geodesy, row0: int, col0: int, height: int,
                width: int, step: float, heights: np.ndarray) -> np.ndarray:
    """Exact inverse at the grid nodes: (K, gy, gx, 2) (line, sample)."""
    gx = max(2, int(math.ceil((width - 1) / step)) + 1)
    gy = max(2, int(math.ceil((height - 1) / step)) + 1)
    jj, ii = np.meshgrid(np.arange(gx) * step, np.arange(gy) * step)
    lon, lat = geo.lonlat(row0 + ii, col0 + jj)
    if kern.rpc is not None:
        lo, la, hh = np.broadcast_arrays(lon[None], lat[None], heights[:, None, None])
        line, samp = kern.rpc_model.project(lo, la, hh)
        return np.stack([line, samp], axis=-1)
    xyz = geodetic_to_ecef(lon[None], lat[None], heights[:, None, None])
    return inverse_points(kern.t, xyz)


def dem_range(dem: Dem, cg: CoarseGrids, bicubic: bool) -> tuple[float, float] | None:
    """Ellipsoidal height range under a tile from the DEM cells it covers (no pixel pass).

    Bilinear values lie within their cells' values; bicubic may overshoot, so its range is
    widened by 10 %. None when the tile has no DEM value.
    """
    z = dem.grid.data
    r0 = max(0, int(np.floor(np.nanmin(cg.drow))) - 2)
    r1 = min(z.shape[0], int(np.ceil(np.nanmax(cg.drow))) + 3)
    c0 = max(0, int(np.floor(np.nanmin(cg.dcol))) - 2)
    c1 = min(z.shape[1], int(np.ceil(np.nanmax(cg.dcol))) + 3)
    if r1 <= r0 or c1 <= c0:
        return None
    w = z[r0:r1, c0:c1]
    if not np.any(np.isfinite(w)):
        return None
    lo, hi = float(np.nanmin(w)), float(np.nanmax(w))
    if bicubic:
        pad = 0.1 * (hi - lo)
        lo, hi = lo - pad, hi + pad
    return lo + float(cg.geoid.min()) - 1.0, hi + float(cg.geoid.max()) + 1.0


@dataclass
class TileGeometry:
    """What a tile's resampling needs: coordinates on the device and the source window."""

    coords: object | None  # device buffer (n x 2 doubles), None: the tile is all nodata
    window: tuple[int, int, int, int] | None  # line0, line1, sample0, sample1 (half-open)
    report: TileReport


def _window(nodes: np.ndarray, model_lines: int, model_samples: int, margin: int
            ) -> tuple[int, int, int, int] | None:
    """Source window from the grid nodes (the interpolation stays within a few px of them)."""
    ok = np.all(np.isfinite(nodes), axis=-1)
    if not np.any(ok):
        return None
    ln, sn = nodes[..., 0][ok], nodes[..., 1][ok]
    a0 = max(0, int(np.floor(ln.min())) - margin)
    a1 = min(model_lines, int(np.ceil(ln.max())) + margin + 1)
    b0 = max(0, int(np.floor(sn.min())) - margin)
    b1 = min(model_samples, int(np.ceil(sn.max())) + margin + 1)
    if a1 <= a0 or b1 <= b0:
        return None
    return a0, a1, b0, b1


def tile_geometry(kern: TileKernels, geo: Geodesy, cg: CoarseGrids,
                  tile: tuple[int, int, int, int], opts: OrthoOptions, rng: np.random.Generator,
                  margin: int) -> TileGeometry:
    """Source coordinates of every pixel of a tile, kept on the device, and the grid's error.

    Grid mode: the 3-D grid is refined until its error, measured against the exact inverse at
    ``opts.error_samples`` random pixels, is within ``opts.tolerance``. Exact mode: Newton per
    pixel from the grid's coordinates.
    """
    row0, col0, height, width = tile
    rep = TileReport(row0, col0, height, width)
    hr = dem_range(geo.dem, cg, opts.dem_bicubic)
    if hr is None:
        return TileGeometry(None, None, rep)
    h0, h1 = hr
    step = float(min(64, max(height, width) - 1 or 1))
    levels = 2 if h1 - h0 < 50 else 3

    def nodes_for() -> np.ndarray:
        hs = np.linspace(h0, h1, levels)
        return _grid_nodes(kern, geo, row0, col0, height, width, step, hs)

    nodes = nodes_for()
    if opts.mode == "grid":
        n = min(opts.error_samples, height * width)
        idx = rng.choice(height * width, size=n, replace=False).astype(np.int32)
        exact = (kern.rpc_coords(cg, height, width, idx=idx) if kern.rpc is not None
                 else kern.exact(cg, height, width, idx=idx))
        ok = np.all(np.isfinite(exact), axis=1)
        for _ in range(8):
            got = kern.grid_at(cg, width, idx, nodes, step, h0, (h1 - h0) / (levels - 1))
            e = np.hypot(*(got[ok] - exact[ok]).T) if np.any(ok) else np.zeros(1)
            rep.grid_step, rep.levels = step, levels
            rep.err_max_px = float(np.max(e))
            rep.err_rms_px = float(np.sqrt(np.mean(e * e)))
            if rep.err_max_px <= opts.tolerance or step <= 4:
                break
            # height levels are cheap, refine them first, then the x, y step
            if levels < 5:
                levels += 1
            else:
                step = max(4.0, step / 2)
            nodes = nodes_for()
    win = _window(nodes, kern.lines, kern.samples, margin + 8)
    if win is None:
        return TileGeometry(None, None, rep)
    if opts.mode == "exact" and kern.rpc is not None:
        return TileGeometry(kern.rpc_coords(cg, height, width, keep=True), win, rep)
    coords = kern.grid_buffer(cg, height, width, nodes, step, h0, (h1 - h0) / (levels - 1))
    if opts.mode == "exact":
        coords = kern.exact_buffer(cg, height, width, coords)
    return TileGeometry(coords, win, rep)


def tile_coords(kern: TileKernels, geo: Geodesy, cg: CoarseGrids,
                tile: tuple[int, int, int, int], opts: OrthoOptions, rng: np.random.Generator
                ) -> tuple[np.ndarray, TileReport]:
    """Source (line, sample) of every pixel of a tile on the host (tests, diagnostics)."""
    import pyopencl as cl

    g = tile_geometry(kern, geo, cg, tile, opts, rng, margin=0)
    out = np.full((tile[2], tile[3], 2), np.nan)
    if g.coords is not None:
        cl.enqueue_copy(kern.eng.queue, out, g.coords)
    return out, g.report


def tile_rng(tile: tuple[int, int, int, int]) -> np.random.Generator:
    """The random pixels a tile's grid error is measured at: seeded by the tile's place only, so
    a tile computes the same wherever and in whatever order it runs (tile tasks on a cluster
    give the same bytes as one ``ortho``)."""
    return np.random.default_rng([0, tile[0], tile[1]])


@dataclass
class OutputPlan:
    """What the writer of an output needs (picklable: it travels from a worker to the writer)."""

    profile: dict
    tiles: list[tuple[int, int, int, int]]
    crs: str
    res: float
    width: int
    height: int
    bounds: list[float]
    meta: dict  # model, dem, device: the file's ORTHORECT tag


def _abs(path: str) -> str:
    """A file path as the output's tag records it: absolute, so that ``ortho`` run from any
    folder and ``batch`` (absolute paths) write the same bytes."""
    return str(Path(path).resolve()) if path and os.path.exists(path) else path


class PreparedScene:
    """One scene ready to compute tiles in this process: model tables and DEM on the device, the
    output grid and the source reader. Building one costs the set-up of a whole ``ortho``; a
    cluster worker keeps it for the scene's next tile tasks (:func:`prepared`)."""

    def __init__(self, image: str | os.PathLike, model, dem: str | os.PathLike | Dem,
                 opts: OrthoOptions, geoid: str | None = None):
        from ..rpc import Rpc
        from .resample import METHODS, support_margin

        if opts.mode not in ("grid", "exact"):
            raise OrthoError(f"--mode must be grid or exact, got {opts.mode!r}")
        if opts.resampling not in METHODS:
            raise OrthoError(f"--resampling {opts.resampling!r}: expected one of "
                             f"{list(METHODS)}")
        self.opts = opts
        d = self.dem = dem if isinstance(dem, Dem) else Dem.open(dem, geoid)
        with rasterio.open(image) as src:
            self.bands, self.dtype, self.src_nodata = src.count, src.dtypes[0], src.nodata
            size = self.size = (src.height, src.width)
        eng = self.eng = get_engine(opts.device)
        if isinstance(model, Rpc):
            grid = plan_output(model, d, opts, size=size)
            kern = TileKernels(None, d.grid.data, bicubic=opts.dem_bicubic, engine=eng,
                               rpc=model)
            kern.rpc_model = model
            model_name = model.source
        else:
            sm = model if isinstance(model, SensorModel) else SensorModel(load(model))
            if size != (sm.lines, sm.samples):
                raise OrthoError(f"{image}: image is {size[0]} lines x {size[1]} samples but "
                                 f"the model {sm.scene.source} says {sm.lines} x {sm.samples}")
            grid = plan_output(sm, d, opts)
            tm = TableModel(sm, Tables(line_table(sm, margin=256), detector_table(sm)))
            kern = TileKernels(DeviceTables.upload(tm, eng), d.grid.data,
                               bicubic=opts.dem_bicubic)
            model_name = str(sm.scene.source)
        kern.lines, kern.samples = size
        self.kern, self.grid = kern, grid
        nodata = opts.nodata
        if nodata is None:
            nodata = float("nan") if np.issubdtype(np.dtype(self.dtype), np.floating) else 0.0
        self.nodata = nodata
        self.geo = Geodesy(grid, d)
        self.code = METHODS[opts.resampling]
        self.margin = support_margin(opts.resampling) + 1
        self.source = _Source(str(image))
        profile = {
            "driver": "GTiff", "width": grid.width, "height": grid.height,
            "count": self.bands, "dtype": self.dtype, "crs": grid.crs.to_wkt(),
            "transform": grid.transform, "nodata": nodata, "tiled": True,
            "blockxsize": 512, "blockysize": 512, "BIGTIFF": "IF_SAFER",
        }
        profile.update({k.lower() if k.lower() in ("compress", "tiled") else k: v
                        for k, v in opts.creation_options.items()})
        self.plan = OutputPlan(
            profile=profile, tiles=grid.tiles(opts.tile), crs=grid.crs.to_string(),
            res=grid.res, width=grid.width, height=grid.height,
            bounds=[grid.west, grid.north - grid.height * grid.res,
                    grid.west + grid.width * grid.res, grid.north],
            meta={"model": _abs(model_name), "dem": _abs(d.source), "device": eng.name})

    def compute(self, tiles, progress=None):
        """``(tile, block, TileReport)`` for each of ``tiles`` in order; the source window of a
        tile is read in a thread while the tile before it is resampled."""
        from .resample import DEVICE_INT_TYPES, check_nodata, to_dtype

        kern, opts = self.kern, self.opts
        bands, nodata, size = self.bands, self.nodata, self.size
        # integer outputs are converted on the device (same rule as to_dtype, tested equal)
        on_device = self.dtype in DEVICE_INT_TYPES
        if on_device:
            check_nodata(np.dtype(self.dtype), nodata)

        def finish(job):
            (r0, c0, hh, ww), tg, fut = job
            data = fut.result() if fut is not None else None
            if data is None:
                vals = np.full((bands, hh * ww), nodata, dtype=np.float32)
                block = to_dtype(vals, self.dtype, nodata)
            else:
                vals = kern.resample_buffer(tg.coords, hh * ww, data, tg.window[0],
                                            tg.window[2], size[0], size[1], self.code,
                                            self.src_nodata, nodata,
                                            out_dtype=self.dtype if on_device else None)
                block = vals if on_device else to_dtype(vals, self.dtype, nodata)
            return (r0, c0, hh, ww), block.reshape(bands, hh, ww), tg.report

        pending = None
        for done, tile in enumerate(tiles, start=1):
            r0, c0, hh, ww = tile
            cg = coarse_grids(self.geo, r0, c0, hh, ww)
            tg = tile_geometry(kern, self.geo, cg, tile, opts, tile_rng(tile), self.margin)
            fut = None
            if tg.window is not None:
                a0, a1, b0, b1 = tg.window
                fut = self.source.submit(a0, b0, a1 - a0, b1 - b0)
            if pending is not None:
                yield finish(pending)
            pending = (tile, tg, fut)
            if progress is not None:
                progress(done, len(tiles))
        if pending is not None:
            yield finish(pending)

    def close(self) -> None:
        """End the source reader (its thread and dataset); the scene can compute again after."""
        self.source.close()


_PREPARED: dict[str, PreparedScene] = {}
PREPARED_MAX = 4  # scenes kept per process (batch writes up to 4 split scenes at once)
# one scene computes at a time per process: the OpenCL kernels of an Engine hold their
# arguments, so two threads (a Dask worker with several threads) must not interleave them
DEVICE_LOCK = threading.RLock()


def prepared(key: str, build) -> PreparedScene:
    """This process's :class:`PreparedScene` for ``key`` (``build()`` makes it the first time);
    the last :data:`PREPARED_MAX` are kept. Call with :data:`DEVICE_LOCK` held."""
    ps = _PREPARED.pop(key, None)
    if ps is None:
        ps = build()
    _PREPARED[key] = ps
    while len(_PREPARED) > PREPARED_MAX:
        _PREPARED.pop(next(iter(_PREPARED))).close()
    return ps


def forget_prepared(key: str) -> bool:
    """Drop this process's prepared scene ``key`` (its DEM and device buffers); True if held."""
    with DEVICE_LOCK:
        ps = _PREPARED.pop(key, None)
        if ps is not None:
            ps.close()
        return ps is not None


def write_output(plan: OutputPlan, out: str | os.PathLike, opts: OrthoOptions, blocks,
                 t_start: float | None = None) -> dict:
    """Write the tiles ``blocks`` yields (``(tile, block, TileReport)``, in ``plan.tiles``
    order) into the GeoTIFF ``out`` (COG with ``opts.cog``): a temporary name renamed when
    complete, one writer per file. Returns the ``ortho`` report."""
    t_start = time.perf_counter() if t_start is None else t_start
    reports: list[TileReport] = []
    out = Path(out)
    final = out
    # GDAL's block cache defaults to 5 % of the RAM and holds written blocks until it is full:
    # bound it so that memory follows the tile size, not the scene size
    with atomic_path(out) as tmp, rasterio.Env(GDAL_CACHEMAX=opts.gdal_cache_mb):
        with rasterio.open(tmp, "w", **plan.profile) as dst, \
                cf.ThreadPoolExecutor(1) as writer:
            writes = []
            try:
                for (r0, c0, hh, ww), block, rep in blocks:
                    reports.append(rep)
                    writes.append(writer.submit(dst.write, block,
                                                window=Window(c0, r0, ww, hh)))
                    if len(writes) > 4:  # the writer keeps up; bound what waits for it
                        writes.pop(0).result()
            finally:  # a failed write: stop the producer now
                close = getattr(blocks, "close", None)
                if close is not None:
                    close()
            for w in writes:
                w.result()
            if len(reports) != len(plan.tiles):
                raise OrthoError(f"{out}: {len(reports)} tiles written of {len(plan.tiles)}")
            errs = [r.err_max_px for r in reports if r.err_max_px is not None]
            rms = [r.err_rms_px for r in reports if r.err_rms_px is not None]
            summary = {
                "mode": opts.mode, "resampling": opts.resampling,
                "tolerance_px": opts.tolerance if opts.mode == "grid" else None,
                "grid_error_max_px": max(errs) if errs else None,
                "grid_error_rms_px": float(np.sqrt(np.mean(np.square(rms)))) if rms else None,
                **plan.meta,
            }
            dst.update_tags(ORTHORECT=json.dumps(summary),
                            ORTHORECT_GRID_ERROR_MAX_PX=str(summary["grid_error_max_px"]))
        if opts.cog:
            from rasterio.shutil import copy as rio_copy

            cog_tmp = tmp.with_name(tmp.name + ".cog")
            try:
                rio_copy(tmp, cog_tmp, driver="COG", **{k: v for k, v in
                                                         opts.creation_options.items()})
                os.replace(cog_tmp, tmp)
            finally:
                if cog_tmp.exists():
                    cog_tmp.unlink()
    elapsed = time.perf_counter() - t_start
    npx = plan.width * plan.height
    return {
        "output": str(final), "crs": plan.crs, "res": plan.res, "width": plan.width,
        "height": plan.height, "bounds": list(plan.bounds),
        "tiles": len(plan.tiles), "seconds": elapsed, "mpx_per_s": npx / elapsed / 1e6,
        **summary,
        "tile_reports": [asdict(r) for r in reports],
    }


def orthorectify(image: str | os.PathLike, model: str | os.PathLike | SensorModel,
                 dem: str | os.PathLike | Dem, out: str | os.PathLike,
                 opts: OrthoOptions | None = None, geoid: str | None = None,
                 progress=None) -> dict:
    """Orthorectify ``image`` through ``model`` onto ``dem`` into the GeoTIFF ``out``.

    Returns a report: output grid, timings, throughput, grid error per tile and overall.
    """
    opts = opts or OrthoOptions()
    t_start = time.perf_counter()
    with DEVICE_LOCK:
        ps = PreparedScene(image, model, dem, opts, geoid)
        try:
            return write_output(ps.plan, out, opts, ps.compute(ps.plan.tiles, progress), t_start)
        finally:  # after the writer is done: the reader's dataset closes in its own thread
            ps.close()
