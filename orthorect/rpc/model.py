"""The RPC00B model: ground → image by the rational polynomials, image → ground by iteration.

Image coordinates are ours (0-based, integers at pixel centres): RPC00B's own ``LINE``/``SAMP``
are pixel-centre coordinates with 0 at the first pixel's centre (GDAL adds 0.5 to reach its
corner-based raster space), so the readers of the GDAL family pass them through unchanged and
each other reader converts its own origin. Heights are metres above the WGS84 ellipsoid.

Term order (RPC00B, ``L`` longitude, ``P`` latitude, ``H`` height, all normalised):
``1 L P H LP LH PH L² P² H² PLH L³ LP² LH² L²P P³ PH² L²H P²H H³``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import OrthorectError
from ..geomodel import FootprintError, GeoModel, border_points, dem_extent


class RpcError(OrthorectError, ValueError):
    pass


def rpc_terms(x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
    """The 20 RPC00B monomials of normalised (lon x, lat y, height z), shape (..., 20)."""
    one = np.ones_like(x)
    return np.stack([
        one, x, y, z, x * y, x * z, y * z, x * x, y * y, z * z,
        x * y * z, x * x * x, x * y * y, x * z * z, x * x * y, y * y * y, y * z * z,
        x * x * z, y * y * z, z * z * z,
    ], axis=-1)


@dataclass
class Rpc(GeoModel):
    """An RPC00B model (coefficients as in the files; image coordinates ours): a
    :class:`~orthorect.geomodel.GeoModel`.

    ``size`` (lines, samples) is the image's when the RPC came with one (read from an image,
    fitted to a model, or set by the caller with :meth:`with_size`); an RPC file alone states
    none, and none is invented: :attr:`lines` then raises, :meth:`valid` accepts every line.
    ``tol_px`` and ``max_iter`` are the image → ground
    iteration's settings (GDAL's ``RPC_PIXEL_ERROR_THRESHOLD`` and ``RPC_MAX_ITERATIONS``).
    """

    kind = "rpc"

    line_num: np.ndarray
    line_den: np.ndarray
    samp_num: np.ndarray
    samp_den: np.ndarray
    line_off: float
    samp_off: float
    lat_off: float
    lon_off: float
    h_off: float
    line_scale: float
    samp_scale: float
    lat_scale: float
    lon_scale: float
    h_scale: float
    source: str = "<memory>"
    extra: dict = field(default_factory=dict)
    # image-space bias compensation (Grodecki & Dial 2003): line' = line + a0 + a1 line + a2
    # sample, sample' = sample + b0 + b1 line + b2 sample; rows (a, b)
    bias: np.ndarray = field(default_factory=lambda: np.zeros((2, 3)))
    size: tuple[int, int] | None = field(default=None, compare=False)
    tol_px: float = field(default=1e-8, compare=False)
    max_iter: int = field(default=50, compare=False)

    def __post_init__(self) -> None:
        self.bias = np.asarray(self.bias, dtype=np.float64).reshape(2, 3)
        for name in ("line_num", "line_den", "samp_num", "samp_den"):
            a = np.asarray(getattr(self, name), dtype=np.float64).ravel()
            if a.size != 20 or not np.all(np.isfinite(a)):
                raise RpcError(f"{self.source}: {name} must hold 20 finite coefficients, got "
                               f"{a.size}")
            setattr(self, name, a)
        for name in ("line_scale", "samp_scale", "lat_scale", "lon_scale", "h_scale"):
            v = float(getattr(self, name))
            if not np.isfinite(v) or v == 0:
                raise RpcError(f"{self.source}: {name} must be a non-zero number, got {v!r}")

    # -- the GeoModel interface ------------------------------------------------------------

    @property
    def lines(self) -> int:
        return self._size()[0]

    @property
    def samples(self) -> int:
        return self._size()[1]

    def _size(self) -> tuple[int, int]:
        if self.size is None:  # an RPC file alone does not say its image's size
            raise RpcError(f"{self.source}: the RPC states no image size; give the image it "
                           "belongs to (a raster with the RPC, or the image beside the RPC)")
        return self.size

    def valid(self, line, sample) -> np.ndarray:
        """Inside the image when its size is known; else every finite point (an RPC covers
        any line)."""
        if self.size is None:
            return np.isfinite(np.asarray(line, float)) & np.isfinite(np.asarray(sample, float))
        return super().valid(line, sample)

    @property
    def name(self) -> str:
        return self.source

    def with_size(self, lines: int, samples: int) -> Rpc:
        """A copy of this RPC for an image of ``lines`` x ``samples`` pixels."""
        return replace(self, size=(int(lines), int(samples)))

    def for_image(self, lines: int, samples: int) -> Rpc:
        return self.with_size(lines, samples) if self.size is None else self

    def crop(self, line0: int, sample0: int, lines: int, samples: int) -> Rpc:
        """The RPC of a crop: its image coordinates are the full image's minus the crop's
        offset, a shift folded into the bias compensation (exact, and evaluated on the device
        as the bias is)."""
        if self.size is not None and not (0 <= line0 and 0 <= sample0
                                           and line0 + lines <= self.size[0]
                                           and sample0 + samples <= self.size[1]):
            raise RpcError(f"{self.source}: a crop of {lines} x {samples} at line {line0}, "
                           f"sample {sample0} is not inside its {self.size[0]} x "
                           f"{self.size[1]} image")
        bias = self.bias.copy()
        bias[0, 0] -= line0
        bias[1, 0] -= sample0
        return replace(self, bias=bias, size=(int(lines), int(samples)))

    def to_ground(self, line, sample, h) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        lon, lat = self.localize(line, sample, h, tol_px=self.tol_px,
                                 max_iter=max(self.max_iter, 20))
        return lon, lat, np.broadcast_to(np.asarray(h, float), np.shape(lon)).copy()

    def to_ground_dem(self, line, sample, dem, extrapolate: bool = False
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The height iterated from the DEM (:func:`localize_dem`); ``extrapolate`` is
        meaningless for an RPC (it covers every line)."""
        return localize_dem(self, line, sample, dem, max_iter=self.max_iter)

    def to_image(self, lon, lat, h) -> tuple[np.ndarray, np.ndarray]:
        return self.project(lon, lat, h)

    def footprint(self, dem, n: int = 24) -> tuple[np.ndarray, np.ndarray]:
        """Image border on the DEM: the height iterated from the DEM's median, 8 times (a
        border point on a steep slope may not converge the way :func:`localize_dem` asks)."""
        ll, ss = border_points(self.lines, self.samples, n)
        h = np.full(ll.size, dem.median_height)
        for _ in range(8):
            lon, lat = self.localize(ll, ss, h)
            hn = dem.sample(lon, lat)
            h = np.where(np.isfinite(hn), hn, h)
        if not np.all(np.isfinite(dem.sample(lon, lat))):
            raise FootprintError(f"{dem.source}: the DEM does not cover the image footprint "
                                 f"(DEM spans {dem_extent(dem)})")
        return lon, lat

    # -- ground -> image -------------------------------------------------------------------

    def normalise(self, lon, lat, h):
        lon, lat, h = np.broadcast_arrays(np.asarray(lon, float), np.asarray(lat, float),
                                          np.asarray(h, float))
        return ((lon - self.lon_off) / self.lon_scale, (lat - self.lat_off) / self.lat_scale,
                (h - self.h_off) / self.h_scale)

    def project(self, lon, lat, h) -> tuple[np.ndarray, np.ndarray]:
        """Image (line, sample) of geodetic lon, lat (degrees), ellipsoidal height (m)."""
        t = rpc_terms(*self.normalise(lon, lat, h))
        line = (t @ self.line_num) / (t @ self.line_den) * self.line_scale + self.line_off
        samp = (t @ self.samp_num) / (t @ self.samp_den) * self.samp_scale + self.samp_off
        if np.any(self.bias):
            (a0, a1, a2), (b0, b1, b2) = self.bias
            line, samp = (line + a0 + a1 * line + a2 * samp, samp + b0 + b1 * line + b2 * samp)
        return line, samp

    # -- image -> ground -------------------------------------------------------------------

    def localize(self, line, sample, h, tol_px: float = 1e-8, max_iter: int = 20
                 ) -> tuple[np.ndarray, np.ndarray]:
        """lon, lat (degrees) of image points at height ``h``: Newton on :meth:`project`.

        ``tol_px`` and ``max_iter`` play the roles of GDAL's ``RPC_PIXEL_ERROR_THRESHOLD`` and
        ``RPC_MAX_ITERATIONS``. Points that do not converge get NaN.
        """
        line, sample, h = np.broadcast_arrays(np.asarray(line, float),
                                              np.asarray(sample, float),
                                              np.asarray(h, float))
        lon = np.full(line.shape, self.lon_off, dtype=float)
        lat = np.full(line.shape, self.lat_off, dtype=float)
        done = np.zeros(line.shape, dtype=bool)
        el, es = self.lon_scale * 1e-6, self.lat_scale * 1e-6
        for _ in range(max_iter):
            l0, s0 = self.project(lon, lat, h)
            rl, rs = line - l0, sample - s0
            done = (np.abs(rl) < tol_px) & (np.abs(rs) < tol_px)
            if np.all(done):
                break
            l1, s1 = self.project(lon + el, lat, h)
            l2, s2 = self.project(lon, lat + es, h)
            a, b = (l1 - l0) / el, (l2 - l0) / es
            c, d = (s1 - s0) / el, (s2 - s0) / es
            det = a * d - b * c
            with np.errstate(divide="ignore", invalid="ignore"):
                dlon = (d * rl - b * rs) / det
                dlat = (a * rs - c * rl) / det
            lon = np.where(done, lon, lon + dlon)
            lat = np.where(done, lat, lat + dlat)
        l0, s0 = self.project(lon, lat, h)
        bad = ~((np.abs(line - l0) < max(tol_px, 1e-6)) & (np.abs(sample - s0) < max(tol_px,
                                                                                    1e-6)))
        return np.where(bad, np.nan, lon), np.where(bad, np.nan, lat)

    def as_dict(self) -> dict:
        """GDAL's RPC metadata keys (as rasterio's ``RPC`` takes them), our origin = RPC's.

        A shift bias folds into the offsets exactly; an affine bias has no RPC00B form.
        """
        if np.any(self.bias[:, 1:]):
            raise RpcError(f"{self.source}: an affine bias compensation cannot be written as "
                           "RPC00B (only a shift can); keep the refined model as JSON")
        return {
            "LINE_OFF": self.line_off + self.bias[0, 0],
            "SAMP_OFF": self.samp_off + self.bias[1, 0], "LAT_OFF": self.lat_off,
            "LONG_OFF": self.lon_off, "HEIGHT_OFF": self.h_off,
            "LINE_SCALE": self.line_scale, "SAMP_SCALE": self.samp_scale,
            "LAT_SCALE": self.lat_scale, "LONG_SCALE": self.lon_scale,
            "HEIGHT_SCALE": self.h_scale,
            "LINE_NUM_COEFF": self.line_num.tolist(), "LINE_DEN_COEFF": self.line_den.tolist(),
            "SAMP_NUM_COEFF": self.samp_num.tolist(), "SAMP_DEN_COEFF": self.samp_den.tolist(),
        }


def localize_dem(rpc: Rpc, line, sample, dem, tol_m: float = 1e-3, max_iter: int = 50,
                 h0: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """lon, lat, h of image points on a DEM: height iterated from the DEM until it moves less
    than ``tol_m`` (GDAL's RPC DEM iteration; it may not converge on steep slopes seen
    obliquely, where those points get NaN)."""
    line, sample = np.broadcast_arrays(np.asarray(line, float), np.asarray(sample, float))
    h = np.full(line.shape, dem.median_height if h0 is None else h0)
    done = np.zeros(line.shape, dtype=bool)
    lon = lat = None
    for _ in range(max_iter):
        lon, lat = rpc.localize(line, sample, h)
        hn = dem.sample(lon, lat)
        done = np.abs(hn - h) < tol_m
        h = np.where(np.isfinite(hn), hn, h)
        if np.all(done | ~np.isfinite(hn)):
            break
    bad = ~done
    return (np.where(bad, np.nan, lon), np.where(bad, np.nan, lat), np.where(bad, np.nan, h))
