"""``orthorect locate``: CSV in, CSV out, other columns passed through.

Image coordinates are 0-based with integer values at pixel centres. Ground coordinates are
geodetic longitude/latitude in degrees and height in metres above the WGS84 ellipsoid. A point
outside the image, or whose line time is outside the attitude/ephemeris samples, gets empty
values and is counted, never a crash.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass

import numpy as np

from .dem import Dem
from .earth import ecef_to_geodetic, geodetic_to_ecef
from .errors import OrthorectError
from .model.locate import ground_at_height, image_from_ground, intersect_dem
from .model.sensor import SensorModel


class CsvError(OrthorectError, ValueError):
    pass


@dataclass
class Table:
    header: list[str]
    rows: list[list[str]]
    source: str

    def column(self, name: str) -> np.ndarray:
        if name not in self.header:
            raise CsvError(f"{self.source}: no column {name!r} (columns: {', '.join(self.header)})")
        j = self.header.index(name)
        out = np.empty(len(self.rows))
        for i, row in enumerate(self.rows):
            text = row[j].strip() if j < len(row) else ""
            try:
                out[i] = float(text)
            except ValueError:
                raise CsvError(f"{self.source}: row {i + 2}, column {name!r}: not a number: "
                               f"{text!r}") from None
        return out

    def set(self, name: str, values: list[str]) -> None:
        if name not in self.header:
            self.header.append(name)
            for row in self.rows:
                row.append("")
        j = self.header.index(name)
        for row, v in zip(self.rows, values, strict=True):
            while len(row) <= j:
                row.append("")
            row[j] = v


def read_table(text: str, source: str) -> Table:
    reader = csv.reader(io.StringIO(text))
    try:
        header = [h.strip() for h in next(reader)]
    except StopIteration:
        raise CsvError(f"{source}: empty file, expected a header line") from None
    rows = [r for r in reader if any(c.strip() for c in r)]
    return Table(header, rows, source)


def write_table(t: Table) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(t.header)
    w.writerows(t.rows)
    return buf.getvalue()


def _fmt(values: np.ndarray, ok: np.ndarray, digits: int) -> list[str]:
    return [f"{v:.{digits}f}" if good else "" for v, good in zip(values, ok, strict=True)]


def inside_image(model: SensorModel, line: np.ndarray, sample: np.ndarray) -> np.ndarray:
    """Within the pixel area of the image: ``-0.5 <= line <= lines - 0.5``, same for samples."""
    with np.errstate(invalid="ignore"):
        return ((line >= -0.5) & (line <= model.lines - 0.5)
                & (sample >= -0.5) & (sample <= model.samples - 0.5))


def to_ground(model: SensorModel, line: np.ndarray, sample: np.ndarray,
              height: np.ndarray | None = None, dem: Dem | None = None
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """lon, lat, h and a validity mask for image points, at heights or on a DEM."""
    ok = inside_image(model, line, sample) & np.isfinite(line) & np.isfinite(sample)
    ok &= model.line_covered(np.where(ok, line, 0.0))
    lon = np.full(line.shape, np.nan)
    lat, h = lon.copy(), lon.copy()
    idx = np.flatnonzero(ok)
    if idx.size:
        if dem is not None:
            p = intersect_dem(model, line[idx], sample[idx], dem)
        else:
            p = ground_at_height(model, line[idx], sample[idx], height[idx])
        lon[idx], lat[idx], h[idx] = ecef_to_geodetic(p)
    ok &= np.isfinite(lon)
    return lon, lat, h, ok


def to_image(model: SensorModel, lon: np.ndarray, lat: np.ndarray, h: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """line, sample and a validity mask for ground points."""
    good = np.isfinite(lon) & np.isfinite(lat) & np.isfinite(h)
    line = np.full(lon.shape, np.nan)
    sample = line.copy()
    idx = np.flatnonzero(good)
    if idx.size:
        xyz = geodetic_to_ecef(lon[idx], lat[idx], h[idx])
        line[idx], sample[idx] = image_from_ground(model, xyz)
    ok = good & inside_image(model, line, sample) & np.isfinite(line)
    ok &= model.line_covered(np.where(ok, line, 0.0))
    return line, sample, ok


class RpcLocator:
    """An RPC behind the same interface as the rigorous model for ``locate`` (image size from
    the image the RPC came from, when there is one; else twice the RPC's offsets)."""

    def __init__(self, rpc, source: str, tol_px: float = 1e-8, max_iter: int = 50):
        self.rpc, self.tol, self.max_iter = rpc, tol_px, max_iter
        self.lines = int(round(2 * rpc.line_off + 1))
        self.samples = int(round(2 * rpc.samp_off + 1))
        try:
            import rasterio

            with rasterio.open(source) as ds:
                self.lines, self.samples = ds.height, ds.width
        except Exception:  # noqa: BLE001 - not an image: keep the RPC's own extent
            pass

    def to_ground(self, line, sample, height, dem):
        from .rpc.model import localize_dem

        ok = inside_image(self, line, sample)
        if dem is not None:
            lon, lat, h = localize_dem(self.rpc, line, sample, dem, max_iter=self.max_iter)
        else:
            lon, lat = self.rpc.localize(line, sample, height, tol_px=self.tol,
                                         max_iter=max(self.max_iter, 20))
            h = np.asarray(height, float)
        ok &= np.isfinite(lon)
        return lon, lat, h, ok

    def to_image(self, lon, lat, h):
        line, sample = self.rpc.project(lon, lat, h)
        return line, sample, inside_image(self, line, sample) & np.isfinite(line)


def locate_table(model, table: Table, to: str, height: float | None = None,
                 dem: Dem | None = None, geoid=None) -> int:
    """Fill the output columns of ``table`` in place; returns the number of points left empty.

    ``model``: a SensorModel, or an :class:`RpcLocator`. ``geoid``: an
    :class:`orthorect.dem.Grid` of undulations: heights in the table (in and out) are then
    orthometric, ``h_ellipsoidal = H + N(lon, lat)`` (N bilinear in the geoid grid); at a given
    height the point's own N is found by iterating (N varies by millimetres over the first
    guess's error).
    """
    rpc = isinstance(model, RpcLocator)

    def ground(line, sample, h):
        return (model.to_ground(line, sample, h, dem) if rpc
                else to_ground(model, line, sample, h, dem))

    def undulation(lon, lat):
        n = geoid.sample(lon, lat)
        return np.where(np.isfinite(n), n, 0.0)

    if to == "ground":
        line, sample = table.column("line"), table.column("sample")
        h = None
        if dem is None:
            h = np.full(line.shape, height) if height is not None else table.column("height")
        if geoid is not None and h is not None:
            n = np.zeros_like(h)
            for _ in range(4):
                lon, lat, hh, ok = ground(line, sample, h + n)
                n = undulation(np.where(ok, lon, 0.0), np.where(ok, lat, 0.0))
            lon, lat, hh, ok = ground(line, sample, h + n)
        else:
            lon, lat, hh, ok = ground(line, sample, h)
        if geoid is not None:
            hh = hh - undulation(np.where(ok, lon, 0.0), np.where(ok, lat, 0.0))
        table.set("lon", _fmt(lon, ok, 11))
        table.set("lat", _fmt(lat, ok, 11))
        table.set("height", _fmt(hh, ok, 4))
    else:
        lon, lat, h = table.column("lon"), table.column("lat"), table.column("height")
        if geoid is not None:
            h = h + geoid.sample(lon, lat)
        line, sample, ok = model.to_image(lon, lat, h) if rpc else to_image(model, lon, lat, h)
        table.set("line", _fmt(line, ok, 9))
        table.set("sample", _fmt(sample, ok, 9))
    return int(np.sum(~ok))
