"""One output tile's geometry: the 3-D inverse grid with its measured error, or the exact
inverse per pixel, and the source window the resampling reads.

Per tile: the DEM height range under it (no pixel pass), grid nodes at K heights spanning it
(exact inverse through the model's device twin), the grid's error measured against the exact
inverse at ``error_samples`` random pixels and the grid refined until within ``tolerance``
(height levels first, then the x, y step); exact mode runs the per-pixel kernel (from the grid's
coordinates when the model iterates).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..dem import Dem
from ..engine import reference_ortho as refo
from ..engine.fused import grid_resample
from ..engine.grids import CoarseGrids, Geodesy
from ..engine.tile import TileKernels
from .options import OrthoOptions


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
    hidden_px: int | None = None  # --occlusion: pixels the DEM hides, and those it does not
    visible_px: int | None = None


@dataclass
class TileGrid:
    """Grid mode: the tile's 3-D inverse grid, from which its coordinates are interpolated (by
    ``ortho_grid_fused``, or inside the fused pass that also resamples, engine/fused.py)."""

    kern: TileKernels
    cg: CoarseGrids
    height: int
    width: int
    nodes: np.ndarray  # (K, gy, gx, 2) (line, sample)
    step: float
    h0: float
    dh: float

    def coords(self):
        """The coordinates of every pixel on the device (n x 2 doubles)."""
        return self.kern.grid_buffer(self.cg, self.height, self.width, self.nodes, self.step,
                                     self.h0, self.dh)

    def resample(self, src: np.ndarray, window: tuple[int, int, int, int],
                 size: tuple[int, int], method: int, src_nodata: float | None,
                 nodata: float, queue=None):
        """The resampled tile in ``src``'s type, in one pass, in flight on ``queue``: a
        :class:`~orthorect.engine.launch.InFlight` (:func:`grid_resample`)."""
        return grid_resample(self.kern, self.cg, self.height, self.width, self.nodes,
                             self.step, self.h0, self.dh, src, window[0], window[2], size[0],
                             size[1], method, src_nodata, nodata, queue=queue, wait=False)


@dataclass
class TileGeometry:
    """What a tile's resampling needs: coordinates on the device and the source window.

    In grid mode the coordinates are computed when first asked for (:attr:`coords`): the fused
    pass (``grid.resample``) computes them in the resampling kernel instead."""

    coords_buf: object | None  # device buffer (n x 2 doubles), None: the tile is all nodata
    window: tuple[int, int, int, int] | None  # line0, line1, sample0, sample1 (half-open)
    report: TileReport
    grid: TileGrid | None = None

    @property
    def coords(self):
        """Device buffer of the (line, sample) of every pixel (n x 2 doubles), or None."""
        if self.coords_buf is None and self.grid is not None:
            self.coords_buf = self.grid.coords()
        return self.coords_buf


def grid_nodes(kern: TileKernels, geo: Geodesy, row0: int, col0: int, height: int,
               width: int, step: float, heights: np.ndarray, also=None):
    """Exact inverse at the grid nodes: (K, gy, gx, 2) (line, sample).

    ``also``: ground points ``(n, 3)`` (lon, lat, h; h NaN for none) whose exact coordinates
    are wanted too, in the same evaluation (one launch for a model whose inverse runs on the
    device): then returns ``(nodes, (n, 2) coordinates)``, NaN where h is."""
    gx = max(2, int(math.ceil((width - 1) / step)) + 1)
    gy = max(2, int(math.ceil((height - 1) / step)) + 1)
    jj, ii = np.meshgrid(np.arange(gx) * step, np.arange(gy) * step)
    lon, lat = geo.lonlat(row0 + ii, col0 + jj)
    if also is None:
        return kern.model.nodes(lon[None], lat[None], heights[:, None, None])
    k = heights.size
    lo = np.concatenate([np.broadcast_to(lon, (k, gy, gx)).ravel(), also[:, 0]])
    la = np.concatenate([np.broadcast_to(lat, (k, gy, gx)).ravel(), also[:, 1]])
    hh = np.concatenate([np.broadcast_to(heights[:, None, None], (k, gy, gx)).ravel(),
                         also[:, 2]])
    with np.errstate(invalid="ignore"):
        both = kern.model.nodes(lo, la, hh)
    m = k * gy * gx
    return both[:m].reshape(k, gy, gx, 2), both[m:]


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


def source_window(nodes: np.ndarray, lines: int, samples: int, margin: int
                  ) -> tuple[int, int, int, int] | None:
    """Source window from the grid nodes (the interpolation stays within a few px of them)."""
    ok = np.all(np.isfinite(nodes), axis=-1)
    if not np.any(ok):
        return None
    ln, sn = nodes[..., 0][ok], nodes[..., 1][ok]
    a0 = max(0, int(np.floor(ln.min())) - margin)
    a1 = min(lines, int(np.ceil(ln.max())) + margin + 1)
    b0 = max(0, int(np.floor(sn.min())) - margin)
    b1 = min(samples, int(np.ceil(sn.max())) + margin + 1)
    if a1 <= a0 or b1 <= b0:
        return None
    return a0, a1, b0, b1


def tile_geometry(kern: TileKernels, geo: Geodesy, cg: CoarseGrids,
                  tile: tuple[int, int, int, int], opts: OrthoOptions, rng: np.random.Generator,
                  margin: int, size: tuple[int, int]) -> TileGeometry:
    """Source coordinates of every pixel of a tile, kept on the device, and the grid's error.

    Grid mode: the 3-D grid is refined until its error, measured against the exact inverse at
    ``opts.error_samples`` random pixels, is within ``opts.tolerance``. Exact mode: the exact
    kernel per pixel (Newton from the grid's coordinates for models that iterate). ``size``:
    the image's (lines, samples).
    """
    row0, col0, height, width = tile
    rep = TileReport(row0, col0, height, width)
    hr = dem_range(geo.dem, cg, opts.dem_bicubic)
    if hr is None:
        return TileGeometry(None, None, rep)
    h0, h1 = hr
    step = float(min(64, max(height, width) - 1 or 1))
    levels = 2 if h1 - h0 < 50 else 3

    def nodes_for(also=None):
        hs = np.linspace(h0, h1, levels)
        return grid_nodes(kern, geo, row0, col0, height, width, step, hs, also)

    if opts.mode == "grid":
        n = min(error_sample_count(opts.error_samples, height, width), height * width)
        idx = rng.choice(height * width, size=n, replace=False).astype(np.int32)
        # the samples' ground and grid coordinates on the host (numpy twins of ortho_grid_at,
        # tests/test_speed.py), their exact coordinates with the nodes' (the host's own
        # evaluation for a closed form, one launch for the rigorous inverse): one round trip
        # at most to a device that is busy with the tile before
        px, py = (idx % width).astype(np.float64), (idx // width).astype(np.float64)
        g = refo.geodetic_points(cg, geo.dem.grid.data, px, py, opts.dem_bicubic)
        nodes, exact = nodes_for(g)
        ok = np.all(np.isfinite(exact), axis=1)
        for _ in range(8):
            got = refo.grid_points(g[:, 2], px, py, nodes, step, h0, (h1 - h0) / (levels - 1))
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
    else:
        nodes = nodes_for()
    win = source_window(nodes, size[0], size[1], margin + 8)
    if win is None:
        return TileGeometry(None, None, rep)
    if opts.mode == "exact" and not kern.model.newton:
        return TileGeometry(kern.exact_buffer(cg, height, width), win, rep)
    grid = TileGrid(kern, cg, height, width, nodes, step, h0, (h1 - h0) / (levels - 1))
    if opts.mode == "exact":  # Newton from the grid, interpolated in the exact kernel
        return TileGeometry(kern.exact_buffer(cg, height, width, grid=(
            nodes, step, h0, grid.dh)), win, rep)
    return TileGeometry(None, win, rep, grid)


def error_sample_count(per_512: int, height: int, width: int) -> int:
    """How many pixels a tile's grid error is measured at: ``per_512`` per 512 x 512 px of
    tile, at least ``per_512`` (the same density whatever ``--tile``)."""
    return max(per_512, int(round(per_512 * height * width / 512.0 ** 2)))


def tile_rng(tile: tuple[int, int, int, int]) -> np.random.Generator:
    """The random pixels a tile's grid error is measured at: seeded by the tile's place only, so
    a tile computes the same wherever and in whatever order it runs (tile tasks on a cluster
    give the same bytes as one ``ortho``)."""
    return np.random.default_rng([0, tile[0], tile[1]])
