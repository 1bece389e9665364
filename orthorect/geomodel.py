"""The one interface every geometric model implements: image ↔ ground, footprint, GSD.

In the spirit of shareloc's ``GeoModelTemplate`` (``direct_loc_h``, ``direct_loc_dtm``,
``inverse_loc``) and Orekit Rugged's line sensor with a pluggable intersection algorithm. The
engine, ``locate``, ``info``, ``refine`` and ``batch`` take a :class:`GeoModel` and never ask
which kind it is; a new model kind (a CSM line scanner, say) implements these methods, names its
``kind`` and registers its device twin in :mod:`orthorect.engine.models`.

Conventions (the package's): image coordinates ``(line, sample)`` are 0-based with integer values
at pixel centres; ground points are geodetic longitude, latitude (degrees) and height (metres
above the WGS84 ellipsoid). Every method is vectorised over numpy arrays.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from .earth import geodetic_to_ecef
from .errors import OrthoError

if TYPE_CHECKING:  # pragma: no cover
    from .dem import Dem


class FootprintError(OrthoError):
    """The DEM does not cover the image footprint."""


def dem_bounds(dem: Dem) -> tuple[float, float, float, float]:
    """West, south, east, north of a DEM's grid in its own CRS."""
    t = dem.grid.transform
    ny, nx = dem.grid.data.shape
    x0, x1 = t.c, t.c + t.a * nx
    y0, y1 = t.f + t.e * ny, t.f
    return min(x0, x1), min(y0, y1), max(x0, x1), max(y0, y1)


def dem_extent(dem: Dem) -> str:
    """The DEM's extent in words: ``lon W..E, lat S..N`` for a lon/lat DEM, else ``x W..E,
    y S..N in <CRS>`` (a UTM DSM's metres were once labelled lon/lat)."""
    w, s, e, n = dem_bounds(dem)
    crs = dem.grid.crs
    if crs.is_geographic:
        return f"lon {w:.5f}..{e:.5f}, lat {s:.5f}..{n:.5f}"
    return f"x {w:.1f}..{e:.1f}, y {s:.1f}..{n:.1f} in {crs.to_string()}"


def border_points(lines: int, samples: int, n: int = 24) -> tuple[np.ndarray, np.ndarray]:
    """``4 n`` image points along the border of the pixel-centre rectangle, clockwise."""
    lm, sm = lines - 1.0, samples - 1.0
    t = np.linspace(0, 1, n)
    ll = np.concatenate([t * lm, np.full(n, lm), (1 - t) * lm, np.zeros(n)])
    ss = np.concatenate([np.zeros(n), t * sm, np.full(n, sm), (1 - t) * sm])
    return ll, ss


def corner_points(lines: int, samples: int) -> dict[str, tuple[float, float]]:
    """Image points (line, sample) of the four corner pixel centres and the centre."""
    lmax, smax = lines - 1.0, samples - 1.0
    return {
        "first-line-first-sample": (0.0, 0.0),
        "first-line-last-sample": (0.0, smax),
        "last-line-last-sample": (lmax, smax),
        "last-line-first-sample": (lmax, 0.0),
        "centre": (lmax / 2, smax / 2),
    }


class GeoModel(ABC):
    """A geometric sensor model of one image (see the module docstring)."""

    #: the model's kind: the key of its device twin in :mod:`orthorect.engine.models`
    kind: ClassVar[str]

    # -- what the model is ------------------------------------------------------------------

    @property
    @abstractmethod
    def lines(self) -> int:
        """Image height (px)."""

    @property
    @abstractmethod
    def samples(self) -> int:
        """Image width (px)."""

    @property
    @abstractmethod
    def name(self) -> str:
        """Where the model came from (a file path, or ``<memory>``)."""

    # -- location ---------------------------------------------------------------------------

    @abstractmethod
    def to_ground(self, line, sample, h) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """lon, lat, h of image points at ellipsoidal heights ``h``; NaN where not located."""

    @abstractmethod
    def to_ground_dem(self, line, sample, dem: Dem, extrapolate: bool = False
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """lon, lat, h where the lines of sight of image points meet the DEM; NaN where not.

        ``extrapolate``: also locate points whose line the model covers only by extrapolation
        (the image border of a scene whose samples end at its last line).
        """

    @abstractmethod
    def to_image(self, lon, lat, h) -> tuple[np.ndarray, np.ndarray]:
        """Image (line, sample) of ground points; NaN where the inverse does not converge.

        Points outside the image are returned as they are (see :meth:`valid`).
        """

    def for_image(self, lines: int, samples: int) -> GeoModel:
        """This model for an image of ``lines`` x ``samples``: a model that does not know its
        image's size (an RPC file alone) takes it; one that does is returned as it is (the
        caller compares)."""
        return self

    def crop(self, line0: int, sample0: int, lines: int, samples: int) -> GeoModel:
        """The model of a window of this model's image: ``lines`` x ``samples`` pixels whose
        first is pixel ``(line0, sample0)`` of the full image (a sensor crop)."""
        raise OrthoError(f"{self.name}: models of kind {self.kind!r} cannot describe a crop "
                         "of their image yet; give the full image")

    def valid(self, line, sample) -> np.ndarray:
        """Image points the model can locate: within the pixel area of the image
        (``-0.5 <= line <= lines - 0.5``, same for samples) and finite."""
        line, sample = np.asarray(line, float), np.asarray(sample, float)
        with np.errstate(invalid="ignore"):
            return ((line >= -0.5) & (line <= self.lines - 0.5)
                    & (sample >= -0.5) & (sample <= self.samples - 0.5))

    # -- what the planning of an output needs -----------------------------------------------

    def footprint(self, dem: Dem, n: int = 24) -> tuple[np.ndarray, np.ndarray]:
        """lon/lat of ``4 n`` points of the image border located on the DEM.

        Raises :class:`FootprintError` naming the DEM's extent when a border point misses it.
        """
        ll, ss = border_points(self.lines, self.samples, n)
        lon, lat, _ = self.to_ground_dem(ll, ss, dem, extrapolate=True)
        if not np.all(np.isfinite(lon) & np.isfinite(lat)):
            bad = int(np.sum(~(np.isfinite(lon) & np.isfinite(lat))))
            raise FootprintError(
                f"{dem.source}: the DEM does not cover the image footprint ({bad} of "
                f"{ll.size} border rays miss it or end in its holes; DEM spans "
                f"{dem_extent(dem)}; --dem-fill H gives a height where it has none)")
        return lon, lat

    def gsd(self, h: float = 0.0) -> tuple[float, float]:
        """Ground sample distance (m) across and along at the image centre at height ``h``:
        the ground distance between the centre pixel and its neighbours."""
        lc, sc = (self.lines - 1) / 2.0, (self.samples - 1) / 2.0
        lon, lat, hh = self.to_ground(np.array([lc, lc + 1, lc]), np.array([sc, sc, sc + 1]),
                                      np.full(3, float(h)))
        p = geodetic_to_ecef(lon, lat, hh)
        return float(np.linalg.norm(p[2] - p[0])), float(np.linalg.norm(p[1] - p[0]))

    def describe(self, h: float = 0.0) -> dict:
        """What ``orthorect info`` says of the model beyond size, footprint and GSD (the
        model kind's own facts: times, attitude, view angles ...)."""
        return {}
