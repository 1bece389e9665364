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
from .errors import OrthorectError
from .geomodel import GeoModel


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


def to_ground(model: GeoModel, line: np.ndarray, sample: np.ndarray,
              height: np.ndarray | None = None, dem: Dem | None = None
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """lon, lat, h and a validity mask for image points, at heights or on a DEM; only the
    points the model can locate (:meth:`~orthorect.geomodel.GeoModel.valid`) are located."""
    ok = model.valid(line, sample) & np.isfinite(line) & np.isfinite(sample)
    lon = np.full(line.shape, np.nan)
    lat, h = lon.copy(), lon.copy()
    idx = np.flatnonzero(ok)
    if idx.size:
        if dem is not None:
            lon[idx], lat[idx], h[idx] = model.to_ground_dem(line[idx], sample[idx], dem)
        else:
            lon[idx], lat[idx], h[idx] = model.to_ground(line[idx], sample[idx], height[idx])
    ok &= np.isfinite(lon)
    return lon, lat, h, ok


def to_image(model: GeoModel, lon: np.ndarray, lat: np.ndarray, h: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """line, sample and a validity mask for ground points."""
    good = np.isfinite(lon) & np.isfinite(lat) & np.isfinite(h)
    line = np.full(lon.shape, np.nan)
    sample = line.copy()
    idx = np.flatnonzero(good)
    if idx.size:
        line[idx], sample[idx] = model.to_image(lon[idx], lat[idx], h[idx])
    ok = good & np.isfinite(line) & np.isfinite(sample)
    ok &= model.valid(np.where(ok, line, 0.0), np.where(ok, sample, 0.0))
    return line, sample, ok


def locate_table(model, table: Table, to: str, height: float | None = None,
                 dem: Dem | None = None, geoid=None) -> int:
    """Fill the output columns of ``table`` in place; returns the number of points left empty.

    ``model``: any :class:`~orthorect.geomodel.GeoModel`. ``geoid``: an
    :class:`orthorect.dem.Grid` of undulations: heights in the table (in and out) are then
    orthometric, ``h_ellipsoidal = H + N(lon, lat)`` (N bilinear in the geoid grid); at a given
    height the point's own N is found by iterating (N varies by millimetres over the first
    guess's error).
    """
    def ground(line, sample, h):
        return to_ground(model, line, sample, h, dem)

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
        line, sample, ok = to_image(model, lon, lat, h)
        table.set("line", _fmt(line, ok, 9))
        table.set("sample", _fmt(sample, ok, 9))
    return int(np.sum(~ok))
