"""Ground control point files: ``id,line,sample,lon,lat,height[,role]``.

Image coordinates are 0-based with integer values at pixel centres; lon/lat in degrees; heights
metres above the WGS84 ellipsoid, or orthometric when a geoid grid is given. ``role`` is
``control`` (the default) or ``check``. Every bad row is reported by its id, all at once.

Also read, into the same rows and checks:

- GeoJSON (RFC 7946): a FeatureCollection of Point features whose coordinates are lon, lat,
  height and whose properties give the image position, either ``line`` and ``sample`` (ours)
  or ``ji`` = ``[column, row]`` (Orthority's GCP format, whose pixel coordinates have their
  origin on the centre of the top-left pixel: ours); ``id`` and ``role`` optional;
- the GCPs of a raster, as GDAL reads them (GeoTIFF tags, NITF, .aux.xml: ``rasterio``'s
  ``dataset.gcps``), GDAL's pixel/line being 0 at the top-left pixel's corner: line =
  GCPLine - 0.5, sample = GCPPixel - 0.5; transformed to lon/lat/height from the GCPs' CRS.
  (The QuickBird sample of ../shared/data carries the same numbers in its GeoJSON ``ji`` and
  in its GDAL GCPs: one of the two is half a pixel off its own convention.)
"""

from __future__ import annotations

import csv
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .earth import geodetic_to_ecef
from .errors import OrthorectError

COLUMNS = ("id", "line", "sample", "lon", "lat", "height")
ROLES = ("control", "check")
#: heights a ground control point can have (m): the Dead Sea shore to above Everest, with room
HEIGHT_RANGE = (-1000.0, 10000.0)


class GcpError(OrthorectError, ValueError):
    pass


@dataclass
class GcpSet:
    """Arrays of one GCP file (or a subset of it)."""

    ids: np.ndarray  # str
    line: np.ndarray
    sample: np.ndarray
    lon: np.ndarray
    lat: np.ndarray
    height: np.ndarray  # ellipsoidal
    role: np.ndarray  # str: control | check
    source: str = "<memory>"

    def __len__(self) -> int:
        return int(self.ids.size)

    @property
    def xyz(self) -> np.ndarray:
        """ECEF coordinates (m), shape (n, 3)."""
        return geodetic_to_ecef(self.lon, self.lat, self.height)

    def subset(self, mask: np.ndarray) -> GcpSet:
        return GcpSet(self.ids[mask], self.line[mask], self.sample[mask], self.lon[mask],
                      self.lat[mask], self.height[mask], self.role[mask], self.source)

    @property
    def control(self) -> GcpSet:
        return self.subset(self.role == "control")

    @property
    def check(self) -> GcpSet:
        return self.subset(self.role == "check")

    def need(self, n: int, method: str) -> None:
        """Raise unless there are at least ``n`` control points for ``method``."""
        k = int(np.sum(self.role == "control"))
        if k < n:
            raise GcpError(f"{self.source}: {method} needs at least {n} control points, the file "
                           f"has {k}")


def read_gcps(path: str | os.PathLike, lines: int | None = None, samples: int | None = None,
              geoid=None) -> GcpSet:
    """Read and validate a GCP CSV. ``lines``/``samples``: the image size, to reject points
    outside it. ``geoid``: an :class:`orthorect.dem.Grid` of undulations (heights orthometric)."""
    path = Path(path)
    if _is_raster(path):
        return _checked(_gdal_rows(path), list(COLUMNS), path, lines, samples, geoid)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise GcpError(f"{path}: cannot read: {exc}") from None
    if text.lstrip().startswith(("{", "[")):
        rows = _geojson_rows(text, path)
        header = list(COLUMNS) + ["role"]
    else:
        try:
            reader = csv.DictReader(line for line in text.splitlines() if line.strip())
            rows = list(reader)
        except csv.Error as exc:  # a NUL byte, a field beyond csv's size limit
            raise GcpError(f"{path}: not a CSV file: {exc}") from None
        if not rows:
            raise GcpError(f"{path}: no GCP rows (expected a header {','.join(COLUMNS)}"
                           "[,role])")
        header = [h.strip() for h in reader.fieldnames]
    return _checked(rows, header, path, lines, samples, geoid)


def _checked(rows: list[dict], header: list[str], path: Path, lines: int | None,
             samples: int | None, geoid) -> GcpSet:
    """The rows (strings by column) validated into a :class:`GcpSet` (every problem named)."""
    missing = [c for c in COLUMNS if c not in header]
    if missing:
        raise GcpError(f"{path}: missing column(s) {', '.join(missing)} (header: "
                       f"{', '.join(header)})")
    problems: list[str] = []
    seen: dict[str, int] = {}
    vals = {c: [] for c in COLUMNS[1:]}
    ids, roles = [], []
    for k, row in enumerate(rows, start=2):
        extra = row.pop(None, None)  # cells beyond the header's columns
        row = {(a or "").strip(): (b or "").strip() for a, b in row.items()}
        gid = row.get("id") or f"<row {k}>"
        if extra:
            problems.append(f"{gid}: {len(extra)} cell(s) beyond the header's "
                            f"{len(header)} columns (row {k})")
        if gid in seen:
            problems.append(f"{gid}: duplicate id (rows {seen[gid]} and {k})")
        seen[gid] = k
        for c in COLUMNS[1:]:
            text_v = row.get(c, "")
            try:
                v = float(text_v)
                if not np.isfinite(v):
                    raise ValueError
            except ValueError:
                problems.append(f"{gid}: {c} is not a number: {text_v!r}")
                v = np.nan
            vals[c].append(v)
        role = row.get("role", "") or "control"
        if role not in ROLES:
            problems.append(f"{gid}: role {role!r} (expected control or check)")
        if lines is not None and np.isfinite(vals["line"][-1]) and np.isfinite(
                vals["sample"][-1]):
            ln, sm = vals["line"][-1], vals["sample"][-1]
            if not (-0.5 <= ln <= lines - 0.5 and -0.5 <= sm <= samples - 0.5):
                problems.append(f"{gid}: ({ln:g}, {sm:g}) is outside the {lines} x {samples} "
                                "image")
        ids.append(gid)
        roles.append(role)
    lat = np.asarray(vals["lat"])
    bad_lat = np.flatnonzero(np.abs(lat) > 90)
    problems += [f"{ids[i]}: lat {float(lat[i])!r} outside [-90, 90]" for i in bad_lat]
    lon_ = np.asarray(vals["lon"])
    bad_lon = np.flatnonzero(~((lon_ >= -180) & (lon_ <= 360)))
    problems += [f"{ids[i]}: lon {float(lon_[i])!r} outside [-180, 360]" for i in bad_lon]
    h_ = np.asarray(vals["height"])
    lo, hi = HEIGHT_RANGE
    bad_h = np.flatnonzero(~((h_ >= lo) & (h_ <= hi)))
    problems += [f"{ids[i]}: height {float(h_[i])!r} m outside [{lo:g}, {hi:g}] (no ground "
                 "point is there)" for i in bad_h]
    if problems:
        raise GcpError(f"{path}: {len(problems)} bad GCP row(s):\n  " + "\n  ".join(problems))
    h = np.asarray(vals["height"])
    lon = np.asarray(vals["lon"])
    if geoid is not None:
        n = geoid.sample(lon, lat)
        bad = np.flatnonzero(~np.isfinite(n))
        if bad.size:
            raise GcpError(f"{path}: geoid {geoid.source} has no value at "
                           + ", ".join(ids[i] for i in bad))
        h = h + n
    return GcpSet(np.asarray(ids), np.asarray(vals["line"]), np.asarray(vals["sample"]), lon,
                  lat, h, np.asarray(roles), str(path))


def _is_raster(path: Path) -> bool:
    """A file GDAL reads as a raster (TIFF, NITF, JPEG 2000 ... by their magic bytes)."""
    try:
        with open(path, "rb") as fh:
            head = fh.read(8)
    except OSError:
        return False
    return head[:4] in (b"II*\x00", b"MM\x00*", b"II+\x00", b"MM\x00+", b"NITF", b"NSIF") or (
        head[:4] == b"\x00\x00\x00\x0c")


def _num(v: object) -> str:
    return repr(float(v)) if isinstance(v, int | float) and not isinstance(v, bool) else str(v)


def _geojson_rows(text: str, path: Path) -> list[dict]:
    """Rows of a GeoJSON FeatureCollection of GCP points (see the module docstring)."""
    import json

    try:
        doc = json.loads(text)
    except ValueError as exc:
        raise GcpError(f"{path}: not JSON: {exc}") from None
    feats = doc.get("features") if isinstance(doc, dict) else None
    if not isinstance(feats, list) or doc.get("type") != "FeatureCollection":
        raise GcpError(f"{path}: a JSON document but not a GeoJSON FeatureCollection of GCP "
                       "points (nor a GCP CSV with the header "
                       f"{','.join(COLUMNS)}[,role])")
    if not feats:
        raise GcpError(f"{path}: a GeoJSON FeatureCollection without features (no GCPs)")
    rows = []
    for k, f in enumerate(feats, start=1):
        props = f.get("properties") if isinstance(f, dict) else None
        geom = f.get("geometry") if isinstance(f, dict) else None
        props = props if isinstance(props, dict) else {}
        geom = geom if isinstance(geom, dict) else {}
        fid = f.get("id") if isinstance(f, dict) else None
        gid = str(props.get("id") or fid or f"<point {k}>")
        c = geom.get("coordinates") if geom.get("type") == "Point" else None
        if not (isinstance(c, list) and len(c) == 3):  # named by the checks: not numbers
            c = ["<not a Point of lon, lat, height>"] * 3
        if "ji" in props and isinstance(props["ji"], list) and len(props["ji"]) == 2:
            sample, line = props["ji"]
        else:
            line, sample = props.get("line", ""), props.get("sample", "")
        rows.append({"id": gid, "lon": _num(c[0]), "lat": _num(c[1]), "height": _num(c[2]),
                     "line": _num(line), "sample": _num(sample),
                     "role": str(props.get("role") or "control")})
    return rows


def _gdal_rows(path: Path) -> list[dict]:
    """Rows of the GCPs GDAL reads in a raster (see the module docstring)."""
    import rasterio
    import rasterio.errors
    from pyproj import CRS, Transformer

    try:
        with rasterio.open(path) as ds:
            gcps, crs = ds.gcps
    except rasterio.errors.RasterioIOError as exc:
        raise GcpError(f"{path}: not a raster GDAL can read ({exc})") from None
    if not gcps:
        raise GcpError(f"{path}: a raster without GCPs (GDAL finds none); give a GCP CSV or "
                       "GeoJSON")
    x = np.array([g.x for g in gcps], dtype=float)
    y = np.array([g.y for g in gcps], dtype=float)
    z = np.array([g.z or 0.0 for g in gcps], dtype=float)
    src = CRS.from_user_input(crs.to_wkt()) if crs else CRS.from_epsg(4326)
    if not src.equals(CRS.from_epsg(4326), ignore_axis_order=True):
        x, y, z = Transformer.from_crs(src, "EPSG:4979", always_xy=True).transform(x, y, z)
    return [{"id": str(g.id or f"gcp{i + 1}"), "line": _num(g.row - 0.5),
             "sample": _num(g.col - 0.5), "lon": _num(x[i]), "lat": _num(y[i]),
             "height": _num(z[i]), "role": "control"} for i, g in enumerate(gcps)]


def write_gcps(path: str | os.PathLike, g: GcpSet) -> None:
    from .io.raster import atomic_path

    with atomic_path(path) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow([*COLUMNS, "role"])
        for i in range(len(g)):
            w.writerow([g.ids[i], f"{g.line[i]:.4f}", f"{g.sample[i]:.4f}", f"{g.lon[i]:.10f}",
                        f"{g.lat[i]:.10f}", f"{g.height[i]:.4f}", g.role[i]])
