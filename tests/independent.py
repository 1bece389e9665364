"""Independent samplers for the tests (scipy, not orthorect's own code)."""

from __future__ import annotations

import numpy as np
import rasterio
from scipy.interpolate import RegularGridInterpolator


def lonlat_raster_sampler(path, bounds_error: bool = False):
    """Bilinear sampler ``f(lon, lat)`` of band 1 of a lon/lat GeoTIFF, between cell centres."""
    with rasterio.open(path) as ds:
        z = ds.read(1).astype(float)
        t = ds.transform
    lon = t.c + t.a * (np.arange(z.shape[1]) + 0.5)
    lat = t.f + t.e * (np.arange(z.shape[0]) + 0.5)
    f = RegularGridInterpolator((lat[::-1], lon), z[::-1], method="linear",
                                bounds_error=bounds_error)
    return lambda lo, la: f(np.stack([la, lo], axis=-1))
