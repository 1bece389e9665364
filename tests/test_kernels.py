"""The exact inverse kernel against its numpy twin; device choice; a projected DEM."""

from __future__ import annotations

import numpy as np
import pytest
import rasterio
from foreign_scenes import KINDS, make_scene
from rasterio.warp import Resampling, calculate_default_transform, reproject

from orthorect.engine.device import DeviceError, choose_device, list_devices
from orthorect.engine.inverse import DeviceTables, inverse_points
from orthorect.model.locate import ground_at_height, image_from_ground
from orthorect.model.sensor import SensorModel
from orthorect.model.tables import TableModel
from orthorect.open_model import open_model
from orthorect.ortho import OrthoOptions, orthorectify
from orthorect.scene import from_dict


@pytest.mark.parametrize("kind", KINDS)
def test_inverse_kernel_against_twin(kind):
    model = SensorModel(from_dict(make_scene(kind, 31)))
    tm = TableModel(model)
    rng = np.random.default_rng(3)
    n = 5000
    line = rng.uniform(-20, model.lines + 20, n)  # a little outside the image too
    sample = rng.uniform(-20, model.samples + 20, n)
    h = rng.uniform(-100, 3000, n)
    p = ground_at_height(model, line, sample, h, extrapolate=True)
    dev = DeviceTables.upload(tm)
    got = inverse_points(dev, p)
    rl, rs = image_from_ground(tm, p)
    assert np.max(np.abs(got[:, 0] - rl)) < 1e-6
    assert np.max(np.abs(got[:, 1] - rs)) < 1e-6
    inside = (line > 0) & (line < model.lines - 1) & (sample > 0) & (sample < model.samples - 1)
    # and against the direct model: the tables' own error (slerp kinks: < 1e-3 px)
    assert np.max(np.abs(got[inside, 0] - line[inside])) < 2e-3
    assert np.max(np.abs(got[inside, 1] - sample[inside])) < 2e-3


def test_device_choice_errors():
    assert list_devices()
    with pytest.raises(DeviceError, match="no OpenCL device matches 'no-such-device'"):
        choose_device("no-such-device")
    with pytest.raises(DeviceError, match="no OpenCL device matches '9:9'"):
        choose_device("9:9")
    # "0:0" is pyopencl's first device of its first platform (and listed first)
    import pyopencl as cl

    first = cl.get_platforms()[0].get_devices()[0]
    assert choose_device("0:0") == first
    assert list_devices()[0].startswith("0:0 ") and first.name.strip() in list_devices()[0]


def test_projected_dem_gives_the_same_ortho(simulated, tmp_path):
    """A DEM in UTM works like the same DEM in lon/lat (pyproj maps the pixels into it)."""
    out = simulated("zy3-nadir", seed=5, lines=128, samples=128)
    src = out / "dem.tif"
    with rasterio.open(src) as ds:
        lon = ds.transform.c + ds.transform.a * ds.width / 2
        lat = ds.transform.f + ds.transform.e * ds.height / 2
        zone = int((lon + 180) // 6) + 1
        dst_crs = f"EPSG:{(32600 if lat >= 0 else 32700) + zone}"
        tr, w, h = calculate_default_transform(ds.crs, dst_crs, ds.width, ds.height,
                                               *ds.bounds, resolution=5.0)
        prof = ds.profile | {"crs": dst_crs, "transform": tr, "width": w, "height": h}
        with rasterio.open(tmp_path / "dem_utm.tif", "w", **prof) as dd:
            reproject(rasterio.band(ds, 1), rasterio.band(dd, 1), resampling=Resampling.cubic)
    ll, ss = np.mgrid[0:128, 0:128].astype(np.float32)
    with rasterio.open(tmp_path / "c.tif", "w", driver="GTiff", width=128, height=128, count=2,
                       dtype="float32") as ds:
        ds.write(np.stack([ll, ss]))
    opts = OrthoOptions(crs=dst_crs, res=2.0)
    a = orthorectify(tmp_path / "c.tif", open_model(out / "truth.json"),
                     src, tmp_path / "a.tif", opts)
    b = orthorectify(tmp_path / "c.tif", open_model(out / "truth.json"), tmp_path / "dem_utm.tif",
                     tmp_path / "b.tif", OrthoOptions(crs=dst_crs, res=2.0,
                                                      bounds=tuple(a["bounds"])))
    assert (b["width"], b["height"]) == (a["width"], a["height"])
    with rasterio.open(tmp_path / "a.tif") as da, rasterio.open(tmp_path / "b.tif") as db:
        x, y = da.read(), db.read()
    both = np.isfinite(x[0]) & np.isfinite(y[0])
    assert both.mean() > 0.5
    # the two DEMs differ by the 5 m resampling of the terrain only: centimetres of height,
    # far below a pixel at nadir
    assert np.median(np.abs(x - y)[:, both]) < 0.01
    assert np.max(np.abs(x - y)[:, both]) < 0.1
