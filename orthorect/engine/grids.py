"""The output grid and its tiles: CRS, resolution, bounds; coarse pyproj grids per tile.

Output pixel centres of row ``r``, column ``c`` are at ``x = west + (c + 0.5)·res`` and
``y = north − (r + 0.5)·yres`` (a north-up grid, GDAL's convention; ``yres`` is ``res``
unless the pixels are rectangular, ``gdalwarp -tr XRES YRES``). Coarse grids hold, every
``step`` pixels of a tile (node ``(i, j)`` at tile pixel ``(j·step, i·step)``), the geodetic
longitude/latitude from pyproj and the DEM cell coordinates of those points; the kernels
interpolate them bilinearly (the projection is smooth: micrometres at 16 px).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from affine import Affine
from pyproj import CRS, Transformer
from pyproj.exceptions import CRSError

from ..dem import Dem
from ..errors import UsageError

LONLAT = CRS.from_epsg(4326)


class PlanError(UsageError):
    """An output grid option that cannot be used (``--crs`` ...)."""


def parse_crs(text: str, lon: float, lat: float) -> CRS:
    """``utm`` (the zone of lon/lat, Norway and Svalbard exceptions included:
    :func:`orthorect.utm.utm_crs`), or anything pyproj understands (EPSG:32631, WKT, PROJ)."""
    if text.lower() == "utm":
        from ..utm import utm_crs

        return utm_crs(lon, lat)
    try:
        return CRS.from_user_input(text)
    except CRSError as exc:
        raise PlanError(f"--crs {text!r}: pyproj cannot parse it ({exc})") from None


def default_resolution(gsd_across: float, gsd_along: float) -> float:
    """The scene's ground sample distance, rounded: 0.1 m below 10 m, 1 m above."""
    g = math.sqrt(gsd_across * gsd_along)
    return round(g, 1) if g < 10 else float(round(g))


@dataclass
class OutputGrid:
    crs: CRS
    west: float
    north: float
    res: float
    width: int
    height: int
    res_y: float | None = None  # the pixels' height when not res (rectangular pixels)

    @property
    def yres(self) -> float:
        """The pixels' height in CRS units (``res`` for square pixels)."""
        return self.res if self.res_y is None else self.res_y

    @property
    def transform(self) -> Affine:
        return Affine(self.res, 0.0, self.west, 0.0, -self.yres, self.north)

    @classmethod
    def from_bounds(cls, crs: CRS, bounds: tuple[float, float, float, float],
                    res: float, res_y: float | None = None) -> OutputGrid:
        """Snap ``(west, south, east, north)`` outward to multiples of ``res`` (x) and
        ``res_y`` (y; None: ``res``)."""
        w, s, e, n = bounds
        if not (e > w and n > s):
            raise PlanError(f"empty output bounds {bounds}")
        ry = res if res_y is None else res_y
        eps = 1e-6  # of a pixel: bounds already on the grid stay there
        w = math.floor(w / res + eps) * res
        n = math.ceil(n / ry - eps) * ry
        width = int(math.ceil((e - w) / res - eps))
        height = int(math.ceil((n - s) / ry - eps))
        return cls(crs, w, n, res, width, height, res_y)

    def pixel_xy(self, rows: np.ndarray, cols: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Map coordinates of pixel centres."""
        return self.west + (cols + 0.5) * self.res, self.north - (rows + 0.5) * self.yres

    def tiles(self, size: int) -> list[tuple[int, int, int, int]]:
        """``(row0, col0, height, width)`` of tiles covering the grid, row-major."""
        return [(r, c, min(size, self.height - r), min(size, self.width - c))
                for r in range(0, self.height, size) for c in range(0, self.width, size)]


class Geodesy:
    """pyproj transforms of one output grid: to lon/lat, and to the DEM's CRS."""

    def __init__(self, grid: OutputGrid, dem: Dem):
        self.grid = grid
        self.dem = dem
        self.to_lonlat = Transformer.from_crs(grid.crs, LONLAT, always_xy=True)
        dcrs = dem.grid.crs
        self.dem_geographic = dcrs.equals(LONLAT, ignore_axis_order=True)
        self.to_dem = None if self.dem_geographic else Transformer.from_crs(
            grid.crs, dcrs, always_xy=True)

    def lonlat(self, rows: np.ndarray, cols: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x, y = self.grid.pixel_xy(rows, cols)
        return self.to_lonlat.transform(x, y)

    def dem_cells(self, rows: np.ndarray, cols: np.ndarray, lon: np.ndarray,
                  lat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """DEM cell coordinates (row, col), 0 at the first cell centre."""
        if self.dem_geographic:
            x, y = lon, lat
        else:
            x, y = self.to_dem.transform(*self.grid.pixel_xy(rows, cols))
        t = self.dem.grid.transform
        return (y - t.f) / t.e - 0.5, (x - t.c) / t.a - 0.5


@dataclass
class CoarseGrids:
    """pyproj-computed coarse grids of one tile (node (i, j) at tile pixel (j·step, i·step))."""

    step: int
    rows: int
    cols: int
    lon: np.ndarray
    lat: np.ndarray
    drow: np.ndarray
    dcol: np.ndarray
    geoid: np.ndarray


def coarse_grids(geo: Geodesy, row0: int, col0: int, height: int, width: int,
                 step: int = 16) -> CoarseGrids:
    nc = max(2, int(math.ceil((width - 1) / step)) + 1)
    nr = max(2, int(math.ceil((height - 1) / step)) + 1)
    jj, ii = np.meshgrid(np.arange(nc) * step, np.arange(nr) * step)
    rows, cols = row0 + ii.astype(float), col0 + jj.astype(float)
    lon, lat = geo.lonlat(rows, cols)
    drow, dcol = geo.dem_cells(rows, cols, lon, lat)
    dem = geo.dem
    geoid = dem.geoid.sample(lon, lat) if dem.geoid is not None else np.zeros_like(lon)
    if not np.all(np.isfinite(geoid)):
        raise PlanError(f"{dem.geoid.source}: the geoid grid does not cover the output")
    return CoarseGrids(step, nr, nc, lon, lat, drow, dcol, geoid)
