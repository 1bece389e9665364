"""numpy twins of ground.cl, dem.cl and grid3d.cl: readable first, fast second.

Each function computes what its kernel computes, from the same inputs (coarse grids, the DEM
as float32 with NaN for nodata, the line + detector tables through :class:`TableModel`).
"""

from __future__ import annotations

import numpy as np

from .grids import CoarseGrids


def coarse_bilinear(g: np.ndarray, step: float, px: np.ndarray, py: np.ndarray) -> np.ndarray:
    """Bilinear interpolation of a coarse grid (node (i, j) at pixel (j·step, i·step)); ``g``
    may hold several grids on its leading axes (``(..., rows, cols)``: ``(...,) + px.shape``
    out, the same values as one at a time)."""
    rows, cols = g.shape[-2:]
    fx, fy = px / step, py / step
    ix = np.clip(np.floor(fx).astype(int), 0, cols - 2)
    iy = np.clip(np.floor(fy).astype(int), 0, rows - 2)
    ax, ay = fx - ix, fy - iy
    return ((g[..., iy, ix] * (1 - ax) + g[..., iy, ix + 1] * ax) * (1 - ay)
            + (g[..., iy + 1, ix] * (1 - ax) + g[..., iy + 1, ix + 1] * ax) * ay)


def keys(x: np.ndarray, a: float = -0.5) -> np.ndarray:
    """Keys' cubic convolution kernel."""
    x = np.abs(x)
    return np.where(x < 1, ((a + 2) * x - (a + 3)) * x * x + 1,
                    np.where(x < 2, ((a * x - 5 * a) * x + 8 * a) * x - 4 * a, 0.0))


def dem_sample(z: np.ndarray, row: np.ndarray, col: np.ndarray, bicubic: bool = False
               ) -> np.ndarray:
    """Twin of ``dem_sample`` (dem.cl): bilinear or Keys bicubic; NaN outside or near holes."""
    z = z.astype(np.float64)
    rows, cols = z.shape
    with np.errstate(invalid="ignore"):
        inside = (row >= 0) & (col >= 0) & (row <= rows - 1) & (col <= cols - 1)
    row = np.where(inside, row, 0.0)
    col = np.where(inside, col, 0.0)
    r = np.clip(np.floor(row).astype(int), 0, rows - 2)
    c = np.clip(np.floor(col).astype(int), 0, cols - 2)
    fr, fc = row - r, col - c
    bil = ((z[r, c] * (1 - fc) + z[r, c + 1] * fc) * (1 - fr)
           + (z[r + 1, c] * (1 - fc) + z[r + 1, c + 1] * fc) * fr)
    out = bil
    if bicubic:
        r0, c0 = np.floor(row).astype(int), np.floor(col).astype(int)
        full = (r0 >= 1) & (c0 >= 1) & (r0 <= rows - 3) & (c0 <= cols - 3)
        rr = np.clip(r0, 1, rows - 3)
        cc = np.clip(c0, 1, cols - 3)
        fr, fc = row - rr, col - cc
        acc = np.zeros(row.shape)
        for i in range(4):
            wr = keys(fr - (i - 1))
            for j in range(4):
                acc += wr * keys(fc - (j - 1)) * z[rr - 1 + i, cc - 1 + j]
        out = np.where(full, acc, bil)
    return np.where(inside, out, np.nan)


def dem_sample_points(z: np.ndarray, row: np.ndarray, col: np.ndarray,
                      bicubic: bool = False) -> np.ndarray:
    """:func:`dem_sample` of a few points, reading only the DEM cells around them: the same
    values (the window has a 2-cell margin and is clipped to the DEM, so a point is inside
    it, and has its full bicubic support, exactly when it has them in the whole DEM; the
    shift by whole cells is exact)."""
    row, col = np.asarray(row, dtype=np.float64), np.asarray(col, dtype=np.float64)
    out = np.full(row.shape, np.nan)
    ok = np.isfinite(row) & np.isfinite(col)
    if not np.any(ok):
        return out
    r0 = max(0, int(np.floor(row[ok].min())) - 2)
    r1 = min(z.shape[0], int(np.ceil(row[ok].max())) + 3)
    c0 = max(0, int(np.floor(col[ok].min())) - 2)
    c1 = min(z.shape[1], int(np.ceil(col[ok].max())) + 3)
    if r1 - r0 < 2 or c1 - c0 < 2:  # every point outside the DEM
        return out
    w = np.asarray(z[r0:r1, c0:c1], dtype=np.float32)
    out[ok] = dem_sample(w, row[ok] - r0, col[ok] - c0, bicubic)
    return out


def geodetic_points(cg: CoarseGrids, dem: np.ndarray, px: np.ndarray, py: np.ndarray,
                    bicubic: bool = False) -> np.ndarray:
    """Twin of ``pixel_geodetic`` (ground.cl) at tile pixels (px, py): lon, lat, h, shape
    ``px.shape + (3,)``; h NaN where the DEM has no value."""
    lon, lat, r, c, n = coarse_bilinear(np.stack([cg.lon, cg.lat, cg.drow, cg.dcol, cg.geoid]),
                                        cg.step, px, py)  # (the five at once)
    h = dem_sample_points(dem, r, c, bicubic) + n
    return np.stack([lon, lat, h], axis=-1)


def pixel_geodetic(cg: CoarseGrids, dem: np.ndarray, height: int, width: int,
                   bicubic: bool = False) -> np.ndarray:
    """Twin of ``tile_geodetic``: lon, lat, h per tile pixel, shape (height, width, 3)."""
    py, px = np.mgrid[0:height, 0:width].astype(np.float64)
    return geodetic_points(cg, dem, px, py, bicubic)


def ortho_exact(tm, cg: CoarseGrids, dem: np.ndarray, height: int, width: int,
                bicubic: bool = False) -> np.ndarray:
    """Twin of ``ortho_exact``: (line, sample) per tile pixel, NaN where there is no height.
    ``tm``: a :class:`~orthorect.model.tables.TableModel`."""
    # (imported here: the pipeline uses this module's point twins, and an RPC job then needs
    # neither the rigorous model nor ERFA)
    from ..earth import geodetic_to_ecef
    from ..model.locate import image_from_ground

    g = pixel_geodetic(cg, dem, height, width, bicubic)
    ok = np.isfinite(g[..., 2])
    out = np.full((height, width, 2), np.nan)
    xyz = geodetic_to_ecef(g[..., 0][ok], g[..., 1][ok], g[..., 2][ok])
    line, sample = image_from_ground(tm, xyz)
    out[ok] = np.stack([line, sample], axis=-1)
    return out


def ortho_grid(h: np.ndarray, nodes: np.ndarray, gstep: float, h0: float, dh: float
               ) -> np.ndarray:
    """Twin of ``ortho_grid``: bilinear in x, y of the node grid, Lagrange through K levels.

    ``h``: the pixels' heights (height, width), as ``tile_heights`` gives them.
    """
    height, width = h.shape
    py, px = np.mgrid[0:height, 0:width].astype(np.float64)
    return grid_points(h, px, py, nodes, gstep, h0, dh)


def grid_points(h: np.ndarray, px: np.ndarray, py: np.ndarray, nodes: np.ndarray,
                gstep: float, h0: float, dh: float) -> np.ndarray:
    """Twin of ``grid_coords`` (grid3d.cl) at tile pixels (px, py) of heights ``h`` (any one
    shape): (line, sample), shape ``h.shape + (2,)``, NaN where ``h`` is not finite."""
    k = nodes.shape[0]
    t = (h - h0) / dh if k > 1 else np.zeros_like(h)
    out = np.zeros(h.shape + (2,))
    at = coarse_bilinear(np.moveaxis(nodes, -1, 1), gstep, px, py)  # (K, 2) + h.shape
    for lev in range(k):
        w = np.ones_like(t)
        for m in range(k):
            if m != lev:
                w = w * (t - m) / (lev - m)
        for c in range(2):
            out[..., c] += w * at[lev, c]
    out[~np.isfinite(h)] = np.nan
    return out
