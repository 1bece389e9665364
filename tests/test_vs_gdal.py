"""RPC ortho against gdalwarp -rpc -et 0 on the same RPC, DEM and grid (coordinate images).

gdalwarp comes from Debian's gdal-bin, installed by .ci/run: a missing gdalwarp fails here.
"""

from __future__ import annotations

import shutil

import numpy as np
import rasterio

from orthorect.engine.ortho import OrthoOptions, orthorectify
from orthorect.model.sensor import SensorModel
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
