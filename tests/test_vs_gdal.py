"""RPC ortho against gdalwarp -rpc -et 0 on the same RPC, DEM and grid (coordinate images).

gdalwarp comes from Debian's gdal-bin, installed by .ci/run: a missing gdalwarp fails here.
"""

from __future__ import annotations

import shutil

import numpy as np
import rasterio
from conftest import data_required, shared_data

from orthorect.model.sensor import SensorModel
from orthorect.ortho import OrthoOptions, orthorectify
from orthorect.rpc.fit import fit_rpc
from orthorect.rpc.gdal import attach_rpc, gdalwarp_rpc
from orthorect.scene import load


def test_rpc_ortho_agrees_with_gdalwarp(tmp_path):
    from orthorect.simulate import SimulationOptions, simulate

    assert shutil.which("gdalwarp"), "gdalwarp missing: apt-get install -y gdal-bin"
    simulate(tmp_path, SimulationOptions(sensor="zy3-fore", seed=8, lines=500, samples=400,
                                         n_gcps=0, render=False, jitter=0.0))
    rpc, _ = fit_rpc(SensorModel(load(tmp_path / "truth.json")), -100.0, 3000.0)
    ll, ss = np.mgrid[0:500, 0:400].astype(np.float32)
    with rasterio.open(tmp_path / "c.tif", "w", driver="GTiff", width=400, height=500, count=2,
                       dtype="float32") as ds:
        ds.write(np.stack([ll, ss]))
    attach_rpc(tmp_path / "c.tif", tmp_path / "c_rpc.tif", rpc)
    ours = orthorectify(tmp_path / "c_rpc.tif", rpc, tmp_path / "dem.tif", tmp_path / "o.tif",
                        OrthoOptions(mode="grid"))
    gdalwarp_rpc(tmp_path / "c_rpc.tif", tmp_path / "g.tif", tmp_path / "dem.tif",
                 ours["crs"], tuple(ours["bounds"]), ours["res"])
    with rasterio.open(tmp_path / "o.tif") as a, rasterio.open(tmp_path / "g.tif") as b:
        x, y = a.read(), b.read()
    # valid in both, and away from the image border, where GDAL's bilinear and ours treat the
    # half pixel outside the first and last centres differently (ours replicates the edge)
    valid = np.isfinite(x[0]) & (y[0] != 0) & (x[0] > 1) & (x[0] < 498) & (x[1] > 1) & (
        x[1] < 398)
    assert valid.mean() > 0.4
    d = np.max(np.abs(x - y), axis=0)[valid]
    print("max", d.max(), "median", np.median(d))
    assert d.max() <= 0.05
    assert np.median(d) < 1e-3


@data_required("ventoux/RPC_PHR1B_P_201308051042194_SEN_690908101-001.XML",
               "ventoux/left_image.tif", "dem/N44E005.hgt", "dem/egm96_15.gtx")
def test_ventoux_real_crop_agrees_with_gdalwarp(tmp_path):
    """The real Pléiades crop with its DIMAP RPC, SRTM + EGM96, vs gdalwarp on the same
    ellipsoidal DEM: GDAL applies no geoid to a DEM without a vertical CRS, so GDAL is given
    SRTM + EGM96 summed on the SRTM grid, and we are given SRTM and the geoid grid separately
    (bilinear geoid at the point): the two differ by the geoid's curvature within a 3" cell,
    sub-millimetre."""
    from orthorect.dem import Dem, Grid
    from orthorect.rpc.read import read_rpc

    data = shared_data()
    rpc = read_rpc(data / "ventoux" / "RPC_PHR1B_P_201308051042194_SEN_690908101-001.XML")
    with rasterio.open(data / "ventoux" / "left_image.tif") as ds:
        t = ds.transform
        h, w = ds.shape
    # the crop's geotransform origin is its first pixel's corner in full-sensor coordinates
    rpc.line_off -= t.f
    rpc.samp_off -= t.c
    ll, ss = np.mgrid[0:h, 0:w].astype(np.float32)
    with rasterio.open(tmp_path / "c.tif", "w", driver="GTiff", width=w, height=h, count=2,
                       dtype="float32") as ds:
        ds.write(np.stack([ll, ss]))
    attach_rpc(tmp_path / "c.tif", tmp_path / "c_rpc.tif", rpc)
    srtm, gtx = data / "dem" / "N44E005.hgt", data / "dem" / "egm96_15.gtx"
    g = Grid.open(srtm)
    rows, cols = np.mgrid[0:g.data.shape[0], 0:g.data.shape[1]]
    lon = g.transform.c + g.transform.a * (cols + 0.5)
    lat = g.transform.f + g.transform.e * (rows + 0.5)
    ell = g.data + Grid.open(gtx).sample(lon, lat)
    with rasterio.open(srtm) as ds:
        prof = ds.profile | {"driver": "GTiff", "dtype": "float32", "nodata": None}
    with rasterio.open(tmp_path / "dem_ell.tif", "w", **prof) as ds:
        ds.write(ell.astype(np.float32)[None])
    ours = orthorectify(tmp_path / "c_rpc.tif", rpc, Dem.open(srtm, gtx), tmp_path / "o.tif",
                        OrthoOptions(crs="EPSG:32631", res=0.5))
    assert ours["grid_error_max_px"] <= 0.01
    gdalwarp_rpc(tmp_path / "c_rpc.tif", tmp_path / "g.tif", tmp_path / "dem_ell.tif",
                 ours["crs"], tuple(ours["bounds"]), ours["res"])
    with rasterio.open(tmp_path / "o.tif") as a, rasterio.open(tmp_path / "g.tif") as b:
        x, y = a.read(), b.read()
    valid = np.isfinite(x[0]) & (y[0] != 0) & (x[0] > 1) & (x[0] < h - 2) & (x[1] > 1) & (
        x[1] < w - 2)
    assert valid.mean() > 0.3
    d = np.max(np.abs(x - y), axis=0)[valid]
    print("ventoux max", d.max(), "median", np.median(d))
    assert d.max() <= 0.05
