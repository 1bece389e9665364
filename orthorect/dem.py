"""DEM (and geoid) access on the host: read with rasterio, sample in the DEM's own grid and CRS.

Heights inside the engine are ellipsoidal (WGS84). A DEM is taken as ellipsoidal unless a geoid
grid is given, in which case ``h = H + N`` (orthometric height plus geoid undulation).
Sampling is bilinear between DEM cell centres; nodata, and points outside the grid, give NaN.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import rasterio
from pyproj import CRS, Transformer

from .errors import OrthorectError

_LONLAT = CRS.from_epsg(4326)


class DemError(OrthorectError, ValueError):
    """A DEM or geoid file cannot be used."""


class Grid:
    """A single-band raster held in memory with NaN for nodata, sampled by lon/lat."""

    def __init__(self, data: np.ndarray, transform, crs: CRS, source: str = "<memory>"):
        self.data = np.asarray(data, dtype=np.float64)
        self.transform = transform
        crs = self._crs_in = CRS.from_user_input(crs)
        #: the vertical part of a compound CRS (``EGM96 height`` ...), None when it has none
        self.vertical = next((c for c in crs.sub_crs_list if c.is_vertical), None)
        self.crs = crs.sub_crs_list[0] if crs.is_compound else crs  # the cells' plane
        self.source = source
        if transform.b != 0 or transform.d != 0:
            raise DemError(f"{source}: rotated geotransforms are not supported")
        self._to_grid = None
        if not self.crs.equals(_LONLAT, ignore_axis_order=True):
            self._to_grid = Transformer.from_crs(_LONLAT, self.crs, always_xy=True)

    @classmethod
    def open(cls, path: str | os.PathLike, band: int = 1) -> Grid:
        path = Path(path)
        try:
            with rasterio.open(path) as ds:
                data = _read_nan(ds, band)
                crs = ds.crs
                transform = ds.transform
        except rasterio.errors.RasterioIOError as exc:
            raise DemError(f"{path}: cannot open: {exc}") from None
        if crs is None:
            raise DemError(f"{path}: no coordinate reference system")
        return cls(data, transform, CRS.from_wkt(crs.to_wkt()), str(path))

    def pixel(self, lon: np.ndarray, lat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Fractional (row, col) of lon/lat, 0 at the centre of the first cell."""
        x, y = np.asarray(lon, np.float64), np.asarray(lat, np.float64)
        if self._to_grid is not None:
            x, y = self._to_grid.transform(x, y)
        t = self.transform
        col = (x - t.c) / t.a - 0.5
        row = (y - t.f) / t.e - 0.5
        return row, col

    def sample(self, lon: np.ndarray, lat: np.ndarray) -> np.ndarray:
        """Bilinear value at lon/lat (degrees); NaN outside the grid or next to nodata."""
        row, col = self.pixel(lon, lat)
        inside, ri, ci, fr, fc = bilinear_cells(row, col, *self.data.shape)
        d = self.data
        v = ((d[ri, ci] * (1 - fc) + d[ri, ci + 1] * fc) * (1 - fr)
             + (d[ri + 1, ci] * (1 - fc) + d[ri + 1, ci + 1] * fc) * fr)
        return np.where(inside, v, np.nan)


def bilinear_cells(row: np.ndarray, col: np.ndarray, ny: int, nx: int):
    """The cells and weights of bilinear interpolation at fractional (row, col) of an
    ``ny`` x ``nx`` grid (0 at the first cell's centre): ``(inside, ri, ci, fr, fc)``, the
    value ``(v[ri, ci] (1 - fc) + v[ri, ci + 1] fc) (1 - fr) + (v[ri + 1, ci] (1 - fc) +
    v[ri + 1, ci + 1] fc) fr`` where ``inside`` (the points outside: cell (0, 0))."""
    with np.errstate(invalid="ignore"):
        inside = (row >= 0) & (row <= ny - 1) & (col >= 0) & (col <= nx - 1)
    row = np.where(inside, row, 0.0)
    col = np.where(inside, col, 0.0)
    ri = np.clip(np.floor(row), 0, max(ny - 2, 0)).astype(np.intp)
    ci = np.clip(np.floor(col), 0, max(nx - 2, 0)).astype(np.intp)
    return inside, ri, ci, row - ri, col - ci


def _read_nan(ds, band: int) -> np.ndarray:
    """Band ``band`` of ``ds`` as float64 with NaN where it has no value (nodata, mask band,
    alpha, +-inf), read straight into the float64 array: no masked-array copies, so a DEM of
    N cells costs 8 N bytes (+ N for a mask band) at its peak, not 25 N."""
    from rasterio.enums import MaskFlags

    data = ds.read(band, out_dtype=np.float64)
    flags = ds.mask_flag_enums[band - 1]
    if MaskFlags.nodata in flags:
        nd = ds.nodatavals[band - 1]
        if nd is not None and not np.isnan(nd):
            data[data == float(np.asarray(nd, dtype=ds.dtypes[band - 1]))] = np.nan
    elif MaskFlags.all_valid not in flags:  # an internal mask band or an alpha band
        data[ds.read_masks(band) == 0] = np.nan
    data[np.isinf(data)] = np.nan
    return data


def _strided_median(a: np.ndarray, cells: int = 1_000_000) -> float:
    """Median ignoring NaN of ``a`` sampled with an even stride to about ``cells`` cells."""
    import warnings

    k = max(1, int(np.ceil(np.sqrt(a.size / cells))))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN: NaN
        return float(np.nanmedian(a[::k, ::k]))


def _nan_range(a: np.ndarray) -> tuple[float, float]:
    """(min, max) ignoring NaN, without copying ``a``; (nan, nan) when all NaN."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN: reported by the caller
        return float(np.nanmin(a)), float(np.nanmax(a))


def _ellipsoidal(v: CRS) -> bool:
    """Whether a vertical CRS measures heights above the ellipsoid (rare, but it exists)."""
    return "ellipsoid" in v.name.lower()


class Dem:
    """Ellipsoidal heights from a DEM grid, optionally converted with a geoid grid."""

    filled_cells = 0  # holes given the --dem-fill height (:meth:`filled`)
    added_cells = 0  # cells of the --dem-fill height added beyond the DEM's ends

    def __init__(self, grid: Grid, geoid: Grid | None = None):
        self.grid = grid
        self.geoid = geoid
        v = grid.vertical
        if v is not None and geoid is None and not _ellipsoidal(v):
            raise DemError(
                f"{grid.source}: its CRS says the heights are {v.name} (orthometric), not "
                "above the ellipsoid; give the geoid grid of that datum with --geoid (e.g. "
                "egm96_15.gtx for EGM96, egm08_25.gtx for EGM2008) — using them as "
                "ellipsoidal heights would misplace the image by tens of metres")
        lo, hi = _nan_range(grid.data)
        if not np.isfinite(lo):
            raise DemError(f"{grid.source}: the DEM holds no valid height")
        if geoid is not None:
            glo, ghi = _nan_range(geoid.data)
            lo, hi = lo + glo, hi + ghi
        self.min_height, self.max_height = lo, hi

    @classmethod
    def flat(cls, height: float, bounds: tuple[float, float, float, float], cells: int = 16
             ) -> Dem:
        """A constant ellipsoidal ``height`` (m) over lon/lat ``bounds`` (west, south, east,
        north, degrees): the surface of ``--height`` (OTB's ``elev.default``, GDAL's
        ``RPC_HEIGHT``)."""
        from affine import Affine

        if not np.isfinite(height):
            raise DemError(f"--height {height!r}: not a finite number")
        w, so, e, n = bounds
        dx, dy = (e - w) / cells, (n - so) / cells
        grid = Grid(np.full((cells, cells), float(height)), Affine(dx, 0, w, 0, -dy, n),
                    _LONLAT, f"<constant height {height:g} m>")
        return cls(grid)

    @classmethod
    def open(cls, path: str | os.PathLike, geoid: str | os.PathLike | None = None) -> Dem:
        return cls(Grid.open(path), Grid.open(geoid) if geoid else None)

    @property
    def source(self) -> str:
        return self.grid.source

    @property
    def median_height(self) -> float:
        """The median of the DEM's values (its own datum), from at most ~10^6 cells evenly
        strided over the grid (a full ``nanmedian`` of a 2 m DSM under a 10k scene took 7-11 s
        of an ortho run); NaN when it has none."""
        return _strided_median(self.grid.data)

    @property
    def median_ellipsoidal(self) -> float:
        """:attr:`median_height` plus the geoid's median undulation when there is a geoid."""
        h = self.median_height
        return h + _strided_median(self.geoid.data) if self.geoid is not None else h

    def cell_window(self, lonlat_bounds: tuple[float, float, float, float], pad: int = 2
                    ) -> tuple[int, int, int, int]:
        """``(row0, row1, col0, col1)`` of the cells covering lon/lat ``lonlat_bounds`` (W S E N,
        degrees) plus ``pad`` cells, in this grid's indices (may reach beyond the grid)."""
        w, s, e, n = lonlat_bounds
        if self.grid._to_grid is not None:
            w, s, e, n = self.grid._to_grid.transform_bounds(w, s, e, n, densify_pts=21)
        t = self.grid.transform
        cols = sorted(((w - t.c) / t.a, (e - t.c) / t.a))
        rows = sorted(((n - t.f) / t.e, (s - t.f) / t.e))
        return (int(np.floor(rows[0])) - pad, int(np.ceil(rows[1])) + pad,
                int(np.floor(cols[0])) - pad, int(np.ceil(cols[1])) + pad)

    def filled(self, fill: float, lonlat_bounds: tuple[float, float, float, float]) -> Dem:
        """This DEM with ``fill`` (m, in the DEM's own datum) in its holes and, beyond its ends,
        over lon/lat ``lonlat_bounds``: ``--dem-fill`` (OTB's ``elev.default`` where the DEM has
        no value). The counts are in :attr:`filled_cells` (holes) and :attr:`added_cells`."""
        from affine import Affine

        if not np.isfinite(fill):
            raise DemError(f"--dem-fill {fill!r}: not a finite number")
        g = self.grid
        ny, nx = g.data.shape
        r0, r1, c0, c1 = self.cell_window(lonlat_bounds)
        r0, c0 = min(r0, 0), min(c0, 0)
        r1, c1 = max(r1, ny), max(c1, nx)
        if (r1 - r0) * (c1 - c0) > 4 * max(ny * nx, 1 << 22):
            raise DemError(f"{g.source}: the scene reaches far beyond the DEM "
                           f"({r1 - r0} x {c1 - c0} cells would be needed for {ny} x {nx}); "
                           "--dem-fill fills holes and ends, give a DEM of the scene")
        holes = int(np.count_nonzero(np.isnan(g.data)))
        data = np.full((r1 - r0, c1 - c0), float(fill))
        inner = g.data
        data[-r0:-r0 + ny, -c0:-c0 + nx] = np.where(np.isnan(inner), float(fill), inner)
        t = g.transform
        tr = t @ Affine.translation(c0, r0)
        crs = g.crs if g.vertical is None else CRS.from_user_input(g._crs_in)
        out = Dem(Grid(data, tr, crs, g.source), self.geoid)
        out.filled_cells, out.added_cells = holes, data.size - ny * nx
        return out

    @property
    def max_slope(self) -> float:
        """Steepest slope (m/m) of the bilinear DEM surface: a bound for safe ray marching.

        Within a cell the bilinear surface's gradient is bounded by its edge differences, so
        the largest neighbour difference per axis over the cell size bounds it everywhere.
        """
        if getattr(self, "_max_slope", None) is None:
            z = self.grid.data
            dx_m, dy_m = self._cell_sides_m()
            gx = gy = 0.0
            for r0 in range(0, z.shape[0], 512):  # by row blocks: no scene-sized temporaries
                blk = z[r0:r0 + 513]  # one row of overlap for the row differences
                gx = max(gx, float(np.nanmax(np.abs(np.diff(blk[:512], axis=1)), initial=0.0)))
                gy = max(gy, float(np.nanmax(np.abs(np.diff(blk, axis=0)), initial=0.0)))
            gx, gy = gx / dx_m, gy / dy_m
            self._max_slope = float(np.hypot(gx, gy)) + (
                1e-3 if self.geoid is not None else 0.0)  # geoid slopes are below 1e-3 m/m
        return self._max_slope

    def _cell_sides_m(self) -> tuple[float, float]:
        """Smallest cell sides (m) over the grid (for degrees: at the latitude nearest a pole)."""
        t = self.grid.transform
        dx, dy = abs(t.a), abs(t.e)
        if self.grid.crs.is_geographic:
            ny = self.grid.data.shape[0]
            lat = max(abs(t.f), abs(t.f + t.e * ny))
            return dx * 111320.0 * np.cos(np.radians(min(lat, 89.9))), dy * 110574.0
        return dx, dy

    @property
    def cell_size_m(self) -> float:
        """The smallest side of a DEM cell in metres."""
        return float(min(self._cell_sides_m()))

    def sample(self, lon: np.ndarray, lat: np.ndarray) -> np.ndarray:
        """Ellipsoidal height (m) at lon/lat; NaN outside the DEM or in its holes."""
        h = self.grid.sample(lon, lat)
        if self.geoid is not None:
            h = h + self.geoid.sample(lon, lat)
        return h
