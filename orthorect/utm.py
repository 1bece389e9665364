"""The UTM zone of a point (``--crs utm``): pyproj's database of the WGS 84 / UTM CRSs
(``pyproj.database.query_utm_crs_info``, the zones whose EPSG area of use holds the point),
plus the exceptions of the UTM/MGRS grid that those areas of use do not carry.

- At a zone boundary (a multiple of 6° of longitude) or on the equator two or four zones hold
  the point: the eastern zone and the northern hemisphere are taken, the zone number
  ``floor((lon + 180) / 6) + 1`` (Snyder 1987, *Map Projections -- A Working Manual*, p. 62).
- Norway and Svalbard (DMA TM 8358.1, *Datums, Ellipsoids, Grids and Grid Reference Systems*,
  sec. 2-6): zone 32 is widened west to 3°E between 56°N and 64°N (32V); between 72°N and
  84°N zones 32, 34 and 36 are not used and 31, 33, 35, 37 are widened (31X 0–9°E, 33X
  9–21°E, 35X 21–33°E, 37X 33–42°E). EPSG's areas of use for 32631..32637 follow the plain
  6° zones (measured: ``query_utm_crs_info`` at 4.5°E 60.5°N gives only 32631).
- Beyond 84°N and 80°S UTM is not defined (UPS is): refused, naming a polar CRS.
"""

from __future__ import annotations

import math

from .errors import UsageError

#: Svalbard (72°N <= lat < 84°N): (first lon, end lon, zone)
_SVALBARD = ((0.0, 9.0, 31), (9.0, 21.0, 33), (21.0, 33.0, 35), (33.0, 42.0, 37))


class UtmError(UsageError):
    """``--crs utm`` for a point UTM does not cover."""


def utm_zone(lon: float, lat: float) -> tuple[int, bool]:
    """``(zone, north)`` of a point (see the module docstring)."""
    from pyproj.aoi import AreaOfInterest
    from pyproj.database import query_utm_crs_info

    if not (math.isfinite(lon) and math.isfinite(lat)):
        raise UtmError(f"--crs utm: the scene centre ({lon}, {lat}) is not a point")
    if not -80.0 <= lat <= 84.0:
        raise UtmError(f"--crs utm: latitude {lat:.4f} is beyond UTM (80°S..84°N); give a "
                       "polar stereographic --crs (EPSG:3413 or EPSG:3031, UPS EPSG:32661 / "
                       "EPSG:32761)")
    lon = (lon + 180.0) % 360.0 - 180.0
    zones = sorted({(int(c.code[-2:]), c.code[2] == "6") for c in query_utm_crs_info(
        datum_name="WGS 84", area_of_interest=AreaOfInterest(lon, lat, lon, lat))
        if c.code.startswith(("326", "327"))})
    if not zones:  # (EPSG's areas cover 80°S..84°N whole; kept for another database)
        raise UtmError(f"--crs utm: no WGS 84 / UTM zone holds ({lon:.4f}, {lat:.4f})")
    north = any(n for _, n in zones) and lat >= 0.0
    numbers = sorted({z for z, n in zones if n == north}) or sorted({z for z, _ in zones})
    zone = numbers[-1] if not (numbers[0] == 1 and numbers[-1] == 60) else 1  # the east one
    if 56.0 <= lat < 64.0 and 3.0 <= lon < 12.0:
        zone = 32
    elif 72.0 <= lat < 84.0:
        zone = next((z for a, b, z in _SVALBARD if a <= lon < b), zone)
    return zone, north


def utm_crs(lon: float, lat: float):
    """The pyproj CRS WGS 84 / UTM of a point (EPSG:326zz north, EPSG:327zz south)."""
    from pyproj import CRS

    zone, north = utm_zone(lon, lat)
    return CRS.from_epsg((32600 if north else 32700) + zone)
