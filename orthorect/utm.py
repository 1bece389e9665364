"""The UTM zone of a point (``--crs utm``): the 6° zone of Snyder (1987, *Map Projections -- A
Working Manual*, p. 62), ``floor((lon + 180) / 6) + 1``, north from the equator on, checked
against pyproj's EPSG database, plus the exceptions of the UTM/MGRS grid that the database does
not carry.

- The zone's WGS 84 / UTM CRS (EPSG:326zz, 327zz) must hold the point in its EPSG area of use
  (``CRS.area_of_use``, 2 ms); where it does not, the zones of
  ``pyproj.database.query_utm_crs_info`` for the point are taken instead (the eastern one, the
  northern hemisphere at the equator). That query costs 0.2-0.3 s a call here, against 2 ms
  (measured), so it is the fall-back, not the rule; the tests hold the rule to it.
- Norway and Svalbard (DMA TM 8358.1, *Datums, Ellipsoids, Grids and Grid Reference Systems*,
  sec. 2-6): zone 32 is widened west to 3°E between 56°N and 64°N (32V); between 72°N and
  84°N zones 32, 34 and 36 are not used and 31, 33, 35, 37 are widened (31X 0–9°E, 33X
  9–21°E, 35X 21–33°E, 37X 33–42°E). EPSG's areas of use for 32631..32637 follow the plain
  6° zones (measured: ``query_utm_crs_info`` at 4.5°E 60.5°N gives only 32631).
- Beyond 84°N and 80°S UTM is not defined (UPS is): refused, naming a polar CRS.
"""

from __future__ import annotations

import functools
import math

from .errors import UsageError

#: Svalbard (72°N <= lat < 84°N): (first lon, end lon, zone)
_SVALBARD = ((0.0, 9.0, 31), (9.0, 21.0, 33), (21.0, 33.0, 35), (33.0, 42.0, 37))


class UtmError(UsageError):
    """``--crs utm`` for a point UTM does not cover."""


@functools.lru_cache(maxsize=256)
def utm_zone(lon: float, lat: float) -> tuple[int, bool]:
    """``(zone, north)`` of a point (see the module docstring)."""
    from pyproj import CRS

    if not (math.isfinite(lon) and math.isfinite(lat)):
        raise UtmError(f"--crs utm: the scene centre ({lon}, {lat}) is not a point")
    if not -80.0 <= lat <= 84.0:
        raise UtmError(f"--crs utm: latitude {lat:.4f} is beyond UTM (80°S..84°N); give a "
                       "polar stereographic --crs (EPSG:3413 or EPSG:3031, UPS EPSG:32661 / "
                       "EPSG:32761)")
    lon = (lon + 180.0) % 360.0 - 180.0
    if 56.0 <= lat < 64.0 and 3.0 <= lon < 12.0:
        return 32, True
    if 72.0 <= lat < 84.0 and 0.0 <= lon < 42.0:
        return next(z for a, b, z in _SVALBARD if a <= lon < b), True
    zone, north = int(math.floor((lon + 180.0) / 6.0)) % 60 + 1, lat >= 0.0
    a = CRS.from_epsg((32600 if north else 32700) + zone).area_of_use
    if a is not None and a.west <= lon <= a.east and a.south <= lat <= a.north:
        return zone, north
    return query_zone(lon, lat)


def query_zone(lon: float, lat: float) -> tuple[int, bool]:
    """``(zone, north)`` from the zones pyproj's database gives for the point (the eastern
    one at a boundary, north at the equator), without the Norway/Svalbard exceptions."""
    from pyproj.aoi import AreaOfInterest
    from pyproj.database import query_utm_crs_info

    zones = sorted({(int(c.code[-2:]), c.code[2] == "6") for c in query_utm_crs_info(
        datum_name="WGS 84", area_of_interest=AreaOfInterest(lon, lat, lon, lat))
        if c.code.startswith(("326", "327"))})
    if not zones:
        raise UtmError(f"--crs utm: no WGS 84 / UTM zone holds ({lon:.4f}, {lat:.4f})")
    north = any(n for _, n in zones) and lat >= 0.0
    numbers = sorted({z for z, n in zones if n == north}) or sorted({z for z, _ in zones})
    return (1 if numbers[0] == 1 and numbers[-1] == 60 else numbers[-1]), north


def utm_crs(lon: float, lat: float):
    """The pyproj CRS WGS 84 / UTM of a point (EPSG:326zz north, EPSG:327zz south)."""
    from pyproj import CRS

    zone, north = utm_zone(lon, lat)
    return CRS.from_epsg((32600 if north else 32700) + zone)
