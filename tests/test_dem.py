"""DEM reading: every way a raster says "no value" becomes NaN; min/max and slope ignore it."""

from __future__ import annotations

import numpy as np
import pytest
import rasterio
from rasterio.transform import from_origin

from orthorect.dem import Dem, DemError, Grid


def _write(path, data, **kw):
    prof = {"driver": "GTiff", "width": data.shape[1], "height": data.shape[0], "count": 1,
            "dtype": data.dtype, "crs": "EPSG:4326",
            "transform": from_origin(5.0, 45.0, 0.001, 0.001), **kw}
    with rasterio.open(path, "w", **prof) as ds:
        ds.write(data, 1)
    return path


def _heights(shape=(40, 50)) -> np.ndarray:
    r, c = np.mgrid[0:shape[0], 0:shape[1]]
    return (100.0 + 3.0 * r + 2.0 * c).astype(np.float32)


@pytest.mark.parametrize("dtype, nodata", [("int16", -32768), ("float32", -9999.0),
                                           ("float32", float("nan")), ("float32", -3.4028235e38)])
def test_nodata_values_become_nan(tmp_path, dtype, nodata):
    z = _heights().astype(dtype)
    z[5, 7] = nodata
    z[30:, 40:] = nodata
    g = Grid.open(_write(tmp_path / "d.tif", z, nodata=nodata))
    assert g.data.dtype == np.float64
    hole = np.zeros(z.shape, bool)
    hole[5, 7] = True
    hole[30:, 40:] = True
    assert np.array_equal(np.isnan(g.data), hole)
    assert np.array_equal(g.data[~hole], z[~hole].astype(np.float64))
    d = Dem(g)
    want = z[~hole].astype(np.float64)
    assert (d.min_height, d.max_height) == (want.min(), want.max())


def test_internal_mask_band_and_inf(tmp_path):
    z = _heights()
    z[3, 3] = np.inf
    path = tmp_path / "m.tif"
    prof = {"driver": "GTiff", "width": z.shape[1], "height": z.shape[0], "count": 1,
            "dtype": "float32", "crs": "EPSG:4326",
            "transform": from_origin(5.0, 45.0, 0.001, 0.001)}
    with rasterio.Env(GDAL_TIFF_INTERNAL_MASK=True), rasterio.open(path, "w", **prof) as ds:
        ds.write(z, 1)
        mask = np.full(z.shape, 255, np.uint8)
        mask[10:12, 20:30] = 0
        ds.write_mask(mask)
    g = Grid.open(path)
    assert np.all(np.isnan(g.data[10:12, 20:30])) and np.isnan(g.data[3, 3])
    assert np.isfinite(g.data).sum() == z.size - 20 - 1


def test_all_nodata_is_an_error(tmp_path):
    z = np.full((10, 10), -9999.0, np.float32)
    with pytest.raises(DemError, match=r"a\.tif: the DEM holds no valid height"):
        Dem.open(_write(tmp_path / "a.tif", z, nodata=-9999.0))


def test_max_slope_by_blocks_equals_the_whole_grid(tmp_path):
    """The row-block maximum (blocks of 512 rows, one row of overlap) equals the maximum over
    the whole grid, with the steepest step placed across a block boundary."""
    rng = np.random.default_rng(3)
    z = rng.normal(0.0, 1.0, (1100, 60)).astype(np.float32)
    z[512, 30] = 500.0  # a spike on the first row of the second block: its row difference
    g = Grid.open(_write(tmp_path / "s.tif", z))  # with row 511 crosses the boundary
    d = Dem(g)
    dx, dy = d._cell_sides_m()
    zz = g.data
    want = np.hypot(np.nanmax(np.abs(np.diff(zz, axis=1))) / dx,
                    np.nanmax(np.abs(np.diff(zz, axis=0))) / dy)
    assert d.max_slope == pytest.approx(want, rel=1e-15)
